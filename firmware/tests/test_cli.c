/* Every CLI command, valid and invalid; the SDK's replies and state machine; validation against the
 * limits table (with figures); the stock TI demo .cfg accepted with warnings. */
#include <string.h>

#include "cli.h"
#include "fg_test.h"
#include "iwr6843_limits.h"

static char g_out[16384];
static size_t g_len;
static int g_started, g_stopped, g_acks;
static long g_baud;

static void cap_write(void *ctx, const char *s, size_t n)
{
    (void)ctx;
    if (g_len + n >= sizeof g_out)
        n = sizeof g_out - 1 - g_len;
    memcpy(g_out + g_len, s, n);
    g_len += n;
    g_out[g_len] = '\0';
}

static int stub_start(void *ctx, const fg_radar_cfg *cfg, fg_strbuf *err)
{
    fg_cfg_caps caps;
    fg_cfg_derived d;
    (void)ctx;
    caps.accumulator_bytes = 65536;
    if (fg_cfg_check(cfg, &caps, &d, err) != FG_OK)
        return -1;
    g_started++;
    return 0;
}
static void stub_stop(void *ctx) { (void)ctx; g_stopped++; }
static int stub_baud(void *ctx, long baud, fg_strbuf *err)
{
    (void)ctx;
    if (baud == 3125000) {
        fg_sb_puts(err, "the bridge of this test board cannot do 3125000");
        return -1;
    }
    g_baud = baud;
    return 0;
}
static void stub_ack(void *ctx) { (void)ctx; g_acks++; }

static const fg_cli_hooks k_hooks = {stub_start, stub_stop, stub_baud, stub_ack, NULL, "test", "00.00.00.00"};
static fg_cli g_cli;

/* run one line; the reply (without the prompt) must end with ``tail`` and contain ``has`` */
static const char *run(const char *line)
{
    g_len = 0;
    g_out[0] = '\0';
    fg_cli_run_line(&g_cli, line);
    return g_out;
}

static bool ends_with(const char *s, const char *tail)
{
    const size_t a = strlen(s), b = strlen(tail);
    return a >= b && strcmp(s + a - b, tail) == 0;
}

static bool done(const char *line) { return ends_with(run(line), "Done\r\nmmwDemo:/>"); }
static bool error1(const char *line) { return ends_with(run(line), "Error -1\r\nmmwDemo:/>"); }
static bool has(const char *s) { return strstr(g_out, s) != NULL; }

#define T_DONE(line) t_check(done(line), __FILE__, __LINE__, "Done: " line)
#define T_ERR(line) t_check(error1(line), __FILE__, __LINE__, "Error -1: " line)
#define T_HAS(s) t_check(has(s), __FILE__, __LINE__, "reply has: " s)

static const char *const k_good[] = {
    "sensorStop",
    "flushCfg",
    "dfeDataOutputMode 1",
    "channelCfg 15 5 0",
    "adcCfg 2 1",
    "adcbufCfg -1 0 1 1 1",
    "lowPower 0 0",
    "profileCfg 0 60 7 3 62 0 0 61.875 1 256 4400 0 0 30",
    "chirpCfg 0 0 0 0 0 0 0 1",
    "chirpCfg 1 1 0 0 0 0 0 4",
    "frameCfg 0 1 1 0 10 1 0",
    "guiMonitor -1 0 0 0 0 0 0",
    "compRangeBiasAndRxChanPhase 0.0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0",
    "configDataPort 921600 0",
    "rangeGateCfg 4 16",
    "sgFilterCfg 7 2",
    "rangeWindowCfg 1",
};

static void fresh(void)
{
    fg_cli_init(&g_cli, &k_hooks, NULL, cap_write, NULL);
    g_started = g_stopped = g_acks = 0;
    g_baud = 0;
}

static void configure(void)
{
    size_t i;
    for (i = 0; i < FG_ARRAY_LEN(k_good); i++)
        t_check(done(k_good[i]), __FILE__, __LINE__, k_good[i]);
}

static void replies_and_framing(void)
{
    fresh();
    g_len = 0;
    fg_cli_banner(&g_cli);
    T_CHECK(ends_with(g_out, "mmwDemo:/>") && has("xWR68xx"));
    run("dfeDataOutputMode 1");
    T_CHECK(strcmp(g_out, "dfeDataOutputMode 1\r\nDone\r\nmmwDemo:/>") == 0);   /* echo, Done, prompt */
    run("% a comment line");
    T_CHECK(strcmp(g_out, "% a comment line\r\nSkipped\r\nmmwDemo:/>") == 0);
    run("");
    T_CHECK(strcmp(g_out, "\r\nmmwDemo:/>") == 0);
    run("   ");
    T_CHECK(ends_with(g_out, "\r\nmmwDemo:/>") && !has("Done") && !has("Error"));
    run("fooBar 1 2");
    T_CHECK(strcmp(g_out, "fooBar 1 2\r\n'fooBar' is not recognized as a CLI command\r\nmmwDemo:/>") == 0);
    /* CR LF, LF and CR line ends; several lines in one burst; tabs separate arguments */
    g_len = 0;
    {
        static const char burst[] = "adcCfg 2 1\r\nadcCfg\t2\t1\nadcCfg 2 1\r";
        fg_cli_input(&g_cli, (const uint8_t *)burst, sizeof burst - 1);
    }
    {
        const char *p = g_out;
        int n = 0;
        while ((p = strstr(p, "Done\r\nmmwDemo:/>")) != NULL) {
            n++;
            p++;
        }
        T_EQ_INT(n, 3);
    }
    /* binary garbage is refused, echoed harmlessly */
    {
        const uint8_t junk[] = {0x01, 0xFF, 0x7F, 0x20, 0x33, '\n'};
        g_len = 0;
        fg_cli_input(&g_cli, junk, sizeof junk);
        T_HAS("is not recognized as a CLI command");
        T_CHECK(!memchr(g_out, 0xFF, g_len));
    }
    /* version */
    T_DONE("version");
    T_HAS("Platform                : xWR68xx");
    T_HAS("mmWave SDK Version      : 00.00.00.00");
    T_HAS("FuseGrasp FW Version    : 00.01.00.00");
    T_DONE("help");
    T_HAS("profileCfg");
    T_HAS("rangeGateCfg");
    T_DONE("help sgFilterCfg");
    T_DONE("queryDemoStatus");
    T_HAS("Sensor State: 0");
    T_HAS("Data port baud rate: 921600");
}

static void lines_too_long_or_lost(void)
{
    char big[400];
    fresh();
    memset(big, 'a', sizeof big - 1);
    big[sizeof big - 1] = '\0';
    T_CHECK(error1(big));
    T_HAS("399 characters is longer than 255");
    memcpy(big, "dfeDataOutputMode 1", 19);
    memset(big + 19, ' ', 300);
    big[319] = '\0';
    T_CHECK(error1(big));   /* long even if it would parse: never run a truncated line */
    /* an overrun inside a line refuses that line only */
    g_len = 0;
    fg_cli_input(&g_cli, (const uint8_t *)"profileCfg 0 60 7", 17);
    fg_cli_input_lost(&g_cli, 12);
    fg_cli_input(&g_cli, (const uint8_t *)" 3 62\n", 6);
    T_CHECK(ends_with(g_out, "Error -1\r\nmmwDemo:/>"));
    T_HAS("CLI input overrun: 12 byte(s)");
    T_CHECK(!(g_cli.pending & FG_HAVE_PROFILE));
    T_DONE("adcCfg 2 1");   /* the next line is fine again */
    T_EQ_INT(g_cli.overrun_bytes, 12);
}

static void every_command_invalid(void)
{
    fresh();
    /* wrong argument counts: the SDK's message */
    T_ERR("dfeDataOutputMode");
    T_HAS("Error: Invalid usage of the CLI command");
    T_ERR("channelCfg 15 5");
    T_ERR("adcCfg 2");
    T_ERR("adcbufCfg -1 0 1 1");
    T_ERR("profileCfg 0 60 7 3 62 0 0 61.875 1 256 4400 0 0");
    T_ERR("profileCfg 0 60 7 3 62 0 0 61.875 1 256 4400 0 0 30 1");
    T_ERR("chirpCfg 0 0 0 0 0 0 0");
    T_ERR("frameCfg 0 1 1 0 10 1");
    T_ERR("lowPower 0");
    T_ERR("guiMonitor -1 0 0 0 0 0");
    T_ERR("compRangeBiasAndRxChanPhase 0.0 1 0 1 0");
    T_ERR("configDataPort 921600");
    T_ERR("rangeGateCfg 4");
    T_ERR("sgFilterCfg 7");
    T_ERR("rangeWindowCfg");
    T_ERR("sensorStop now");
    T_ERR("sensorStart 1 2");
    T_ERR("flushCfg 1");
    T_ERR("version 2");
    /* malformed numbers */
    T_ERR("dfeDataOutputMode one");
    T_HAS("argument 1 (modeType) 'one' is not a number");
    T_ERR("profileCfg 0 60 7 3 62 0 0 61.875 1 25x6 4400 0 0 30");
    T_HAS("argument 10 (numAdcSamples) '25x6' is not a number");
    T_ERR("profileCfg 0 60 7 3 62 0 0 61.875 1 256.5 4400 0 0 30");
    T_HAS("is not an integer");
    T_ERR("chirpCfg 0 0 0 0 0 0 0 1.5");
    /* an integer argument is digits with an optional '-': a number in another spelling is refused */
    T_ERR("channelCfg 15.0 5 0");
    T_HAS("argument 1 (rxChannelEn) '15.0' is not an integer");
    T_ERR("channelCfg 1.5e1 5 0");
    T_HAS("'1.5e1' is not an integer");
    T_ERR("channelCfg +15 5 0");
    T_HAS("'+15' is not an integer");
    T_ERR("profileCfg 0 60 7 3 62 0 0 61.875 1 256.0 4400 0 0 30");
    T_HAS("'256.0' is not an integer");
    /* values beyond the 64-bit (host) and 32-bit (R4F) long are out of range, never converted */
    T_ERR("channelCfg 1e19 5 0");
    T_HAS("'1e19' is not an integer");
    T_ERR("channelCfg 4294967311 5 0");
    T_HAS("'4294967311' is outside [");
    T_ERR("channelCfg 99999999999999999999999 5 0");
    T_HAS("is outside [");
    T_ERR("channelCfg -99999999999999999999999 5 0");
    T_HAS("is outside [");
    T_ERR("frameCfg 0 1 1 0 ten 1 0");
    T_ERR("compRangeBiasAndRxChanPhase 0.0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 nan");
    /* out of range, each with the figures */
    T_ERR("dfeDataOutputMode 2");
    T_HAS("only frame mode (1)");
    T_ERR("dfeDataOutputMode 4");
    T_ERR("channelCfg 7 5 0");
    T_HAS("needs all 4 RX");
    T_ERR("channelCfg 15 8 0");
    T_ERR("channelCfg 15 5 1");
    T_ERR("adcCfg 1 1");
    T_ERR("adcCfg 2 2");
    T_ERR("adcbufCfg 1 0 1 1 1");
    T_ERR("adcbufCfg -1 1 1 1 1");
    T_ERR("adcbufCfg -1 0 2 1 1");
    T_ERR("adcbufCfg -1 0 1 0 1");
    T_HAS("non-interleaved");
    T_ERR("adcbufCfg -1 0 1 1 0");
    T_ERR("profileCfg 0 59 7 3 62 0 0 61.875 1 256 4400 0 0 30");
    T_HAS("profileCfg startFreq 59 GHz is outside the IWR6843 range [60, 64] GHz");
    T_ERR("profileCfg 0 60 7 3 62 0 0 70 1 256 4400 0 0 30");
    T_HAS("ramp ends at 64.340 GHz = 60 GHz + 70 MHz/us x 62 us, above the IWR6843 limit 64 GHz");
    T_ERR("profileCfg 0 60 7 3 62 0 0 260 1 256 4400 0 0 30");
    T_HAS("freqSlopeConst 260 MHz/us is outside the IWR6843 range [0.1, 250] MHz/us");
    T_ERR("profileCfg 0 60 7 3 62 0 0 61.875 1 256 1500 0 0 30");
    T_HAS("digOutSampleRate 1500 ksps is outside the IWR6843 range [2000, 12500] ksps");
    T_ERR("profileCfg 0 60 7 3 62 0 0 61.875 1 256 13000 0 0 30");
    T_ERR("profileCfg 0 60 7 3 62 0 0 10 1 2048 12500 0 0 30");
    T_HAS("numAdcSamples 2048 samples is outside the IWR6843 range [64, 1024] samples");
    T_ERR("profileCfg 0 60 7 3 62 0 0 10 1 200 4400 0 0 30");
    T_HAS("not a power of two");
    T_ERR("profileCfg 0 60 7 3 62 0 0 10 1 512 4400 0 0 30");
    T_HAS("sampling ends at 119.36 us");
    T_ERR("profileCfg 0 60 7 3 62 0 0 61.875 1 256 4400 0 0 60");
    T_HAS("rxGain");
    T_ERR("profileCfg 0 60 7 3 62 40 0 61.875 1 256 4400 0 0 30");
    T_ERR("profileCfg 4 60 7 3 62 0 0 61.875 1 256 4400 0 0 30");
    T_ERR("profileCfg 0 60 1 3 62 0 0 61.875 1 256 4400 0 0 30");
    T_HAS("idleTime 1 us is outside the IWR6843 range [2, 1000000] us");
    T_ERR("chirpCfg 1 0 0 0 0 0 0 1");
    T_ERR("chirpCfg 40 40 0 0 0 0 0 1");
    T_ERR("chirpCfg 0 0 4 0 0 0 0 1");
    T_ERR("chirpCfg 0 0 0 0 0 0 0 8");
    T_ERR("frameCfg 1 0 1 0 10 1 0");
    T_ERR("frameCfg 0 1 0 0 10 1 0");
    T_ERR("frameCfg 0 1 256 0 10 1 0");
    T_ERR("frameCfg 0 1 1 -1 10 1 0");
    T_ERR("frameCfg 0 1 1 0 10 2 0");
    T_HAS("software trigger");
    T_ERR("lowPower 0 1");
    T_ERR("lowPower 2 0");
    T_ERR("guiMonitor -2 0 0 0 0 0 0");
    T_ERR("guiMonitor -1 0 0 0 0 0 9");
    T_ERR("compRangeBiasAndRxChanPhase 0.0 1.5 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0");
    T_HAS("is outside [-1, 1]");
    T_ERR("compRangeBiasAndRxChanPhase 1000 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0");
    T_ERR("configDataPort 1000000 0");
    T_HAS("data port baud rate 1000000 is not supported (115200, 230400, 460800, 921600, 1843200, 3125000");
    T_ERR("configDataPort 921600 2");
    T_ERR("configDataPort 3125000 0");
    T_HAS("cannot do 3125000");
    T_ERR("rangeGateCfg 0 16");
    T_HAS("DC bin");
    T_ERR("rangeGateCfg 4 0");
    T_ERR("rangeGateCfg 4 65");
    T_ERR("sgFilterCfg 6 2");
    T_HAS("must be odd, in 3..31");
    T_ERR("sgFilterCfg 33 2");
    T_ERR("sgFilterCfg 7 7");
    T_HAS("polyOrder 7 must be in 0..6");
    T_ERR("sgFilterCfg 0 1");
    T_ERR("rangeWindowCfg 2");
    T_ERR("sensorStart x");
    /* nothing was applied by any of these */
    T_EQ_INT(g_cli.pending, 0);
    T_EQ_INT(g_cli.staged.sg_window, 7);
    T_EQ_INT(g_cli.staged.gate_first_bin, 4);
    T_EQ_INT(g_cli.staged.data_baud, 921600);
    T_CHECK(!g_cli.staged.profiles[0].defined);
}

static void every_command_valid(void)
{
    fresh();
    configure();
    T_EQ_INT(g_cli.pending & FG_HAVE_MANDATORY, FG_HAVE_MANDATORY);
    T_CHECK(g_cli.staged.profiles[0].defined && g_cli.staged.profiles[0].num_adc_samples == 256);
    T_CHECK(g_cli.staged.profiles[0].freq_slope_mhz_per_us == 61.875);
    T_EQ_INT(g_cli.staged.chirps[1].tx_enable, 4);
    T_EQ_INT(g_cli.staged.comp_q15[0], 32767);
    T_EQ_INT(g_baud, 921600);
    T_DONE("sgFilterCfg 0 0");
    T_DONE("rangeWindowCfg 0");
    T_DONE("rangeGateCfg 5 19");
    T_DONE("configDataPort 460800 1");
    T_EQ_INT(g_acks, 1);
    T_EQ_INT(g_baud, 460800);
    T_DONE("configDataPort 921600 0");
    T_DONE("compRangeBiasAndRxChanPhase 0.035 0.5 -0.5 1 0 -1 0 0.70711 0.70711 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0");
    T_EQ_INT(g_cli.staged.comp_q15[0], 16384);
    T_EQ_INT(g_cli.staged.comp_q15[1], -16384);
    T_EQ_INT(g_cli.staged.comp_q15[4], -32768);
    T_EQ_INT(g_cli.staged.comp_q15[6], 23171);   /* 0.70711 * 32768 = 23170.6 */
    T_CHECK(g_cli.staged.range_bias_m == 0.035);
    T_DONE("profileCfg 1 60.5 10 4 40 0 0 40 1 128 5000 0 0 30");
    T_DONE("chirpCfg 2 5 1 0 0 0 0 2");
    T_EQ_INT(g_cli.staged.chirps[5].profile_id, 1);
    T_DONE("lowPower 1 0");
    T_DONE("guiMonitor 0 1 1 0 0 0 1");
    T_DONE("cfarCfg -1 0 2 8 4 3 0 15.0 0");
    T_HAS("Ignored: cfarCfg has no effect");
    T_DONE("sensorStart");
    T_EQ_INT(g_started, 1);
    T_EQ_INT(g_cli.state, FG_SENSOR_STARTED);
    T_DONE("sensorStop");
    T_EQ_INT(g_stopped, 1);
}

static void state_machine(void)
{
    size_t i;
    fresh();
    /* first start needs the full configuration */
    T_ERR("sensorStart");
    T_HAS("Error: Full configuration must be provided before sensor can be started the first time");
    T_DONE("sensorStop");
    T_HAS("Ignored: Sensor is already stopped");
    for (i = 0; i < 6; i++)
        done(k_good[i]);
    T_ERR("sensorStart");
    T_HAS("Full configuration must be provided");
    configure();
    T_DONE("sensorStart");
    T_EQ_INT(g_started, 1);
    T_DONE("sensorStart");
    T_HAS("Ignored: Sensor is already started");
    T_EQ_INT(g_started, 1);
    /* changes while running are refused, and do not change anything */
    T_DONE("rangeGateCfg 8 12");
    T_HAS("Ignored: This command is not allowed after sensor has started");
    T_EQ_INT(g_cli.staged.gate_first_bin, 4);
    T_DONE("profileCfg 0 61 7 3 62 0 0 40 1 256 4400 0 0 30");
    T_HAS("not allowed after sensor has started");
    T_CHECK(g_cli.staged.profiles[0].start_freq_ghz == 60.0);
    T_DONE("flushCfg");
    T_HAS("not allowed after sensor has started");
    T_DONE("configDataPort 115200 0");
    T_HAS("not allowed after sensor has started");
    T_EQ_INT(g_cli.active.data_baud, 921600);
    T_DONE("version");
    T_DONE("queryDemoStatus");
    T_HAS("Sensor State: 2");
    T_DONE("sensorStop");
    T_EQ_INT(g_stopped, 1);
    /* restart without a new configuration */
    T_ERR("sensorStart");
    T_HAS("You have provided no configuration, issue \"sensorStart 0\"");
    T_DONE("sensorStart 0");
    T_EQ_INT(g_started, 2);
    T_DONE("sensorStop");
    /* a partial configuration cannot be undone */
    T_DONE("rangeGateCfg 8 12");
    T_ERR("sensorStart 0");
    T_HAS("partial configuration cannot be undone");
    T_ERR("sensorStart");
    T_HAS("partial configuration cannot be undone");
    configure();
    T_ERR("sensorStart 0");
    T_HAS("You have provided complete new configuration");
    T_DONE("sensorStart");
    T_EQ_INT(g_started, 3);
    T_DONE("sensorStop");
    /* a start refused by validation leaves the sensor stopped and the configuration pending */
    configure();
    T_DONE("rangeGateCfg 4 40");
    T_ERR("sensorStart");
    T_HAS("40 bins make 1408 B frames; at 100 fps that is 140800 B/s = 152.8% of the 921600 baud line rate, "
          "over the 80% budget (at most 19 bins; link.budget_fraction)");
    T_EQ_INT(g_cli.state, FG_SENSOR_STOPPED);
    T_DONE("rangeGateCfg 4 19");
    T_DONE("sensorStart");
    T_EQ_INT(g_started, 4);
}

static void start_validation(void)
{
    /* cross-command checks at sensorStart, each with its figures */
    struct {
        const char *line, *expect;
    } cases[] = {
        {"rangeGateCfg 4 20", "20 bins make 768 B frames; at 100 fps that is 76800 B/s = 83.3% of the 921600 "
                              "baud line rate, over the 80% budget (at most 19 bins"},
        {"rangeGateCfg 4 21", "21 bins make 800 B frames; at 100 fps that is 80000 B/s = 86.8% of the 921600 "
                              "baud line rate, over the 80% budget (at most 19 bins"},
        {"rangeGateCfg 250 10", "bins 250..259 must lie in 1..255"},
        {"frameCfg 0 1 1 0 0.1 1 0", "2 chirps x 69 us = 138 us plus the 50 us inter-frame minimum exceed the "
                                      "frame period 0.1 ms"},
        {"frameCfg 0 1 200 0 10 1 0", "400 chirps x 69 us = 27600 us"},
        {"frameCfg 0 1 1 0 2000 1 0", "framePeriodicity 2000 ms is outside the IWR6843 range [0.1, 1342] ms"},
        {"frameCfg 0 2 1 0 10 1 0", "frameCfg uses chirp 2, which no chirpCfg defines"},
        {"chirpCfg 1 1 0 0 0 0 0 2", "uses TX2, which channelCfg txChannelEn 5 does not enable"},
        {"chirpCfg 1 1 0 0 0 0 0 5", "TDM needs exactly one TX per chirp"},
        {"chirpCfg 1 1 1 0 0 0 0 4", "uses profile 1, which no profileCfg defines"},
        {"chirpCfg 1 1 0 1 0 0 0 4", "per-chirp variations must be 0"},
        {"configDataPort 115200 0", "at most 0 bins"},
        {"rangeGateCfg 240 16", "the gate reaches bin 256, a beat frequency of 4.40 MHz, above the usable IF "
                                "bandwidth 3.96 MHz"},
        {"sgFilterCfg 31 2", NULL},
        /* 1024 samples x 8 channels: exactly the 64 KiB of accumulators */
        {"profileCfg 0 60 7 3 90 0 0 30 1 1024 12500 0 0 30", NULL},
    };
    size_t i;
    for (i = 0; i < FG_ARRAY_LEN(cases); i++) {
        fresh();
        configure();
        t_check(done(cases[i].line), __FILE__, __LINE__, cases[i].line);
        if (!cases[i].expect) {
            T_DONE("sensorStart");
            continue;
        }
        t_check(error1("sensorStart"), __FILE__, __LINE__, cases[i].line);
        t_check(has(cases[i].expect), __FILE__, __LINE__, cases[i].expect);
        if (!has(cases[i].expect))
            t_note(g_out);
    }
    /* 19 bins are the most the 80% budget holds at 921600 baud and 100 fps: 736 B frames (the CRC TLV's
     * 12 bytes push 20 bins to 768 B) */
    fresh();
    configure();
    T_DONE("rangeGateCfg 4 19");
    T_DONE("sensorStart");
    T_EQ_INT(IWR6843_GATE_MAX_BINS, 64);
}

static void stock_ti_cfg(void)
{
    static char text[8192];
    char path[256];
    long n;
    char *p = text, *line;
    int warnings = 0, dones = 0, lines = 0;
    if (!g_t->data_dir) {
        t_note("stock TI cfg: no data dir given, skipped");
        return;
    }
    n = tp_read_file(t_path(path, sizeof path, g_t->data_dir, "ti-oob-demo-2d.cfg"), text, sizeof text - 1);
    T_CHECK(n > 0);
    if (n <= 0)
        return;
    text[n] = '\0';
    fresh();
    while (*p) {
        line = p;
        while (*p && *p != '\n')
            p++;
        if (*p)
            *p++ = '\0';
        run(line);
        lines++;
        if (has("Ignored: "))
            warnings++;
        if (ends_with(g_out, "Done\r\nmmwDemo:/>"))
            dones++;
        t_check(!has("Error"), __FILE__, __LINE__, line);
    }
    T_EQ_INT(g_cli.state, FG_SENSOR_STARTED);
    T_EQ_INT(g_started, 1);
    T_GE(warnings, 14);     /* the detection-chain commands, and sensorStop of a stopped sensor */
    T_EQ_INT(dones, lines - 3);   /* every line but the 3 comments */
    {
        char msg[96];
        fg_strbuf sb;
        fg_sb_init(&sb, msg, sizeof msg);
        fg_sb_puts(&sb, "stock TI demo cfg: ");
        fg_sb_int(&sb, lines);
        fg_sb_puts(&sb, " lines, ");
        fg_sb_int(&sb, dones);
        fg_sb_puts(&sb, " Done, ");
        fg_sb_int(&sb, warnings);
        fg_sb_puts(&sb, " with an Ignored: warning, sensor started");
        t_note(msg);
    }
}

void test_cli(void)
{
    replies_and_framing();
    lines_too_long_or_lost();
    every_command_invalid();
    every_command_valid();
    state_machine();
    start_validation();
    stock_ti_cfg();
}

/* configuration checks without the CLI */
void test_cfg(void)
{
    fg_radar_cfg c;
    fg_cfg_derived d;
    char tmp[320];
    fg_strbuf e;
    fg_cfg_caps caps;
    fresh();
    configure();
    c = g_cli.staged;
    caps.accumulator_bytes = 65536;
    fg_sb_init(&e, tmp, sizeof tmp);
    T_CHECK(fg_cfg_check(&c, &caps, &d, &e) == FG_OK);
    T_EQ_INT(d.num_channels, 8);
    T_EQ_INT(d.chirps_per_frame, 2);
    T_EQ_INT(d.tx_of_slot[0], 1);
    T_EQ_INT(d.tx_of_slot[1], 3);
    T_EQ_INT(d.frame_bytes, 640);
    T_EQ_INT(d.max_gate_bins, 19);
    T_EQ_INT(d.iq_order, FG_IQ_Q_FIRST);
    T_CHECK(d.chirp_period_us == 69.0);
    T_EQ_INT(fg_cfg_frame_bytes(8, 19, 2), 736);
    T_EQ_INT(fg_cfg_frame_bytes(8, 20, 2), 768);
    T_EQ_INT(fg_cfg_frame_bytes(8, 16, 2), 640);
    /* a board with smaller accumulators refuses with the figures */
    caps.accumulator_bytes = 8192;
    fg_sb_reset(&e);
    T_CHECK(fg_cfg_check(&c, &caps, &d, &e) == FG_ERR_ARG);
    T_CHECK(strstr(tmp, "8 channels x 256 samples need 16384 bytes of frame accumulators; this board has 8192") != NULL);
    {
        float re, im;
        c.comp_q15[2 * 8] = 16384;   /* TX3 RX0 */
        fg_cfg_channel_gain(&c, 3, 0, &re, &im);
        T_CHECK(re == 0.5f && im == 0.0f);
    }
}
