#include "cli.h"

#include <string.h>

#include "version.h"

/* ------------------------------------------------------------------------------ output */

static void flush(fg_cli *cli)
{
    if (cli->out.len && cli->write)
        cli->write(cli->write_ctx, cli->out.buf, cli->out.len);
    fg_sb_reset(&cli->out);
}

static void say(fg_cli *cli, const char *s)
{
    if (cli->out.len + strlen(s) + 8 >= cli->out.cap)
        flush(cli);
    fg_sb_puts(&cli->out, s);
}

static void endl(fg_cli *cli) { say(cli, "\r\n"); }

/* ------------------------------------------------------------------------------ arguments */

typedef struct {
    fg_cli *cli;
    const char *cmd;
    int argc;
    char **argv;
    const char *const *names;   /* argument names for messages, argv[1..] */
} args_t;

static int bad_arg(args_t *a, int i, const char *why)
{
    fg_strbuf *o = &a->cli->out;
    fg_sb_puts(o, "Error: ");
    fg_sb_puts(o, a->cmd);
    fg_sb_puts(o, " argument ");
    fg_sb_int(o, i);
    if (a->names && a->names[i - 1]) {
        fg_sb_puts(o, " (");
        fg_sb_puts(o, a->names[i - 1]);
        fg_sb_puts(o, ")");
    }
    fg_sb_puts(o, " '");
    fg_sb_puts(o, a->argv[i]);
    fg_sb_puts(o, "' ");
    fg_sb_puts(o, why);
    endl(a->cli);
    return -1;
}

static int arg_num(args_t *a, int i, double lo, double hi, double *out)
{
    double v;
    if (!fg_parse_double(a->argv[i], &v))
        return bad_arg(a, i, "is not a number");
    if (!(v >= lo && v <= hi)) {
        char tmp[96];
        fg_strbuf t;
        fg_sb_init(&t, tmp, sizeof tmp);
        fg_sb_puts(&t, "is outside [");
        fg_sb_num(&t, lo, 9);
        fg_sb_puts(&t, ", ");
        fg_sb_num(&t, hi, 9);
        fg_sb_puts(&t, "]");
        return bad_arg(a, i, tmp);
    }
    *out = v;
    return 0;
}

/* The range is checked on the token's digits (fg_parse_int) before anything is converted, so no value
 * reaches a cast it does not fit; a number that is not written as an integer is refused as such. */
static int arg_int(args_t *a, int i, long lo, long hi, long *out)
{
    double v;
    const fg_status st = fg_parse_int(a->argv[i], lo, hi, out);
    if (st == FG_OK)
        return 0;
    if (st == FG_ERR_FORMAT)
        return bad_arg(a, i, fg_parse_double(a->argv[i], &v) ? "is not an integer" : "is not a number");
    {
        char tmp[96];
        fg_strbuf t;
        fg_sb_init(&t, tmp, sizeof tmp);
        fg_sb_puts(&t, "is outside [");
        fg_sb_int(&t, lo);
        fg_sb_puts(&t, ", ");
        fg_sb_int(&t, hi);
        fg_sb_puts(&t, "]");
        return bad_arg(a, i, tmp);
    }
}

static int err_line(fg_cli *cli, const char *msg)
{
    say(cli, "Error: ");
    say(cli, msg);
    endl(cli);
    return -1;
}

static int err_sb(fg_cli *cli, const fg_strbuf *msg) { return err_line(cli, msg->buf); }

/* ------------------------------------------------------------------------------ commands */

typedef struct cmd_s cmd_t;
typedef int (*handler_fn)(fg_cli *cli, const cmd_t *cmd, int argc, char **argv);

enum { F_CFG = 1u, F_IGNORED = 2u };

struct cmd_s {
    const char *name;
    handler_fn fn;
    int argc_min, argc_max;     /* including the command name */
    unsigned flags;
    uint32_t have;              /* FG_HAVE_* bit it sets */
    const char *help;
    const char *const *names;   /* argument names */
};

static int usage(fg_cli *cli, const cmd_t *c)
{
    say(cli, "Error: Invalid usage of the CLI command");
    endl(cli);
    say(cli, "Usage: ");
    say(cli, c->name);
    if (c->help && c->help[0]) {
        say(cli, " ");
        say(cli, c->help);
    }
    endl(cli);
    return -1;
}

static int h_sensor_stop(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    (void)c;
    (void)argc;
    (void)argv;
    if (cli->state != FG_SENSOR_STARTED) {
        say(cli, "Ignored: Sensor is already stopped");
        endl(cli);
        return 0;
    }
    if (cli->hooks && cli->hooks->stop)
        cli->hooks->stop(cli->hook_ctx);
    cli->state = FG_SENSOR_STOPPED;
    return 0;
}

static int do_start(fg_cli *cli, const fg_radar_cfg *cfg)
{
    char tmp[320];
    fg_strbuf e;
    int rc;
    fg_sb_init(&e, tmp, sizeof tmp);
    rc = cli->hooks && cli->hooks->start ? cli->hooks->start(cli->hook_ctx, cfg, &e) : 0;
    if (rc < 0) {
        if (!e.len)
            fg_sb_puts(&e, "the sensor could not be started");
        return err_sb(cli, &e);
    }
    if (cfg != &cli->active)
        cli->active = *cfg;
    cli->pending = 0;
    cli->state = FG_SENSOR_STARTED;
    return 0;
}

static const char k_partial[] =
    "You have provided partial configuration between stop and this command and partial configuration "
    "cannot be undone.Issue the full configuration and do \"sensorStart\" ";

static int h_sensor_start(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    long reconfig = 1;
    const bool full = (cli->pending & FG_HAVE_MANDATORY) == FG_HAVE_MANDATORY;
    if (argc == 2) {
        args_t a = {cli, c->name, argc, argv, c->names};
        if (arg_int(&a, 1, 0, 1, &reconfig) < 0)
            return -1;
    }
    if (cli->state == FG_SENSOR_INIT && !full)
        return err_line(cli, "Full configuration must be provided before sensor can be started the first time");
    if (cli->state == FG_SENSOR_STARTED) {
        say(cli, "Ignored: Sensor is already started");
        endl(cli);
        return 0;
    }
    if (cli->state == FG_SENSOR_INIT)
        return do_start(cli, &cli->staged);
    if (!reconfig) {
        if (cli->pending) {
            if (full)
                return err_line(cli, "You have provided complete new configuration, issue \"sensorStart\" "
                                     "(without argument) if you want it to take effect");
            return err_line(cli, k_partial);
        }
        return do_start(cli, &cli->active);
    }
    if (!cli->pending)
        return err_line(cli, "You have provided no configuration, issue \"sensorStart 0\" OR provide full "
                             "configuration and issue \"sensorStart\"");
    if (!full)
        return err_line(cli, k_partial);
    return do_start(cli, &cli->staged);
}

static int h_flush(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    (void)c;
    (void)argc;
    (void)argv;
    fg_cfg_defaults(&cli->staged);
    cli->staged.data_baud = cli->active.data_baud;   /* the UART keeps its rate */
    cli->pending = FG_HAVE_FLUSH;
    return 0;
}

static const char *const n_dfe[] = {"modeType"};
static int h_dfe(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    args_t a = {cli, c->name, argc, argv, c->names};
    long m;
    if (arg_int(&a, 1, 1, 3, &m) < 0)
        return -1;
    if (m != 1)
        return err_line(cli, "dfeDataOutputMode: only frame mode (1) is supported by this firmware");
    cli->staged.dfe_output_mode = m;
    return 0;
}

static const char *const n_channel[] = {"rxChannelEn", "txChannelEn", "cascading"};
static int h_channel(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    args_t a = {cli, c->name, argc, argv, c->names};
    long rx, tx, cas;
    if (arg_int(&a, 1, 1, 15, &rx) < 0 || arg_int(&a, 2, 1, 7, &tx) < 0 || arg_int(&a, 3, 0, 2, &cas) < 0)
        return -1;
    if (rx != 15)
        return err_line(cli, "channelCfg rxChannelEn must be 15: the imaging chain needs all 4 RX");
    if (cas != 0)
        return err_line(cli, "channelCfg cascading must be 0 (single chip)");
    cli->staged.rx_channel_en = rx;
    cli->staged.tx_channel_en = tx;
    cli->staged.cascading = cas;
    return 0;
}

static const char *const n_adc[] = {"numADCBits", "adcOutputFmt"};
static int h_adc(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    args_t a = {cli, c->name, argc, argv, c->names};
    long bits, fmt;
    if (arg_int(&a, 1, 0, 2, &bits) < 0 || arg_int(&a, 2, 0, 2, &fmt) < 0)
        return -1;
    if (bits != 2 || fmt != 1)
        return err_line(cli, "adcCfg must be 2 1 (16-bit ADC, complex 1x output)");
    cli->staged.adc_bits = bits;
    cli->staged.adc_output_fmt = fmt;
    return 0;
}

static const char *const n_adcbuf[] = {"subFrameIdx", "adcOutputFmt", "SampleSwap", "ChanInterleave",
                                       "ChirpThreshold"};
static int h_adcbuf(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    args_t a = {cli, c->name, argc, argv, c->names};
    long sf, fmt, swap, il, thr;
    if (arg_int(&a, 1, -1, 0, &sf) < 0 || arg_int(&a, 2, 0, 1, &fmt) < 0 || arg_int(&a, 3, 0, 1, &swap) < 0
        || arg_int(&a, 4, 0, 1, &il) < 0 || arg_int(&a, 5, 1, 8, &thr) < 0)
        return -1;
    if (fmt != 0)
        return err_line(cli, "adcbufCfg adcOutputFmt must be 0 (complex)");
    if (il != 1)
        return err_line(cli, "adcbufCfg ChanInterleave must be 1 (non-interleaved; the xWR68xx has no "
                             "interleaved mode)");
    cli->staged.adcbuf_subframe = sf;
    cli->staged.adcbuf_output_fmt = fmt;
    cli->staged.adcbuf_sample_swap = swap;
    cli->staged.adcbuf_chan_interleave = il;
    cli->staged.adcbuf_chirp_threshold = thr;
    return 0;
}

static const char *const n_profile[] = {"profileId", "startFreq", "idleTime", "adcStartTime", "rampEndTime",
                                        "txOutPower", "txPhaseShifter", "freqSlopeConst", "txStartTime",
                                        "numAdcSamples", "digOutSampleRate", "hpfCornerFreq1",
                                        "hpfCornerFreq2", "rxGain"};
static int h_profile(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    args_t a = {cli, c->name, argc, argv, c->names};
    fg_profile_cfg p;
    char tmp[320];
    fg_strbuf e;
    memset(&p, 0, sizeof p);
    if (arg_int(&a, 1, 0, (long)FG_CFG_MAX_PROFILES - 1, &p.id) < 0
        || arg_num(&a, 2, 0.0, 1e3, &p.start_freq_ghz) < 0 || arg_num(&a, 3, 0.0, 1e6, &p.idle_time_us) < 0
        || arg_num(&a, 4, 0.0, 1e6, &p.adc_start_time_us) < 0 || arg_num(&a, 5, 0.0, 1e6, &p.ramp_end_time_us) < 0
        || arg_int(&a, 6, 0, 255, &p.tx_out_power) < 0 || arg_int(&a, 7, 0, 255, &p.tx_phase_shifter) < 0
        || arg_num(&a, 8, -1e4, 1e4, &p.freq_slope_mhz_per_us) < 0 || arg_num(&a, 9, -1e6, 1e6, &p.tx_start_time_us) < 0
        || arg_int(&a, 10, 1, 65535, &p.num_adc_samples) < 0
        || arg_num(&a, 11, 1.0, 1e6, &p.dig_out_sample_rate_ksps) < 0
        || arg_int(&a, 12, 0, 3, &p.hpf_corner_freq1) < 0 || arg_int(&a, 13, 0, 3, &p.hpf_corner_freq2) < 0
        || arg_int(&a, 14, 0, 255, &p.rx_gain) < 0)
        return -1;
    fg_sb_init(&e, tmp, sizeof tmp);
    if (fg_cfg_check_profile(&p, &e) != FG_OK)
        return err_sb(cli, &e);
    p.defined = true;
    cli->staged.profiles[p.id] = p;
    return 0;
}

static const char *const n_chirp[] = {"startIdx", "endIdx", "profileId", "startFreqVar", "freqSlopeVar",
                                      "idleTimeVar", "adcStartTimeVar", "txEnable"};
static int h_chirp(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    args_t a = {cli, c->name, argc, argv, c->names};
    fg_chirp_cfg ch;
    long s, e, k;
    memset(&ch, 0, sizeof ch);
    if (arg_int(&a, 1, 0, (long)FG_CFG_MAX_CHIRPS - 1, &s) < 0
        || arg_int(&a, 2, 0, (long)FG_CFG_MAX_CHIRPS - 1, &e) < 0
        || arg_int(&a, 3, 0, (long)FG_CFG_MAX_PROFILES - 1, &ch.profile_id) < 0
        || arg_num(&a, 4, -1e4, 1e4, &ch.start_freq_var_mhz) < 0
        || arg_num(&a, 5, -1e4, 1e4, &ch.freq_slope_var_khz_per_us) < 0
        || arg_num(&a, 6, -1e4, 1e4, &ch.idle_time_var_us) < 0
        || arg_num(&a, 7, -1e4, 1e4, &ch.adc_start_time_var_us) < 0 || arg_int(&a, 8, 0, 7, &ch.tx_enable) < 0)
        return -1;
    if (e < s)
        return err_line(cli, "chirpCfg endIdx is smaller than startIdx");
    ch.defined = true;
    for (k = s; k <= e; k++)
        cli->staged.chirps[k] = ch;
    return 0;
}

static const char *const n_frame[] = {"chirpStartIdx", "chirpEndIdx", "numLoops", "numFrames",
                                      "framePeriodicity", "triggerSelect", "frameTriggerDelay"};
static int h_frame(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    args_t a = {cli, c->name, argc, argv, c->names};
    long s, e, loops, frames, trig;
    double period, delay;
    if (arg_int(&a, 1, 0, (long)FG_CFG_MAX_CHIRPS - 1, &s) < 0
        || arg_int(&a, 2, 0, (long)FG_CFG_MAX_CHIRPS - 1, &e) < 0 || arg_int(&a, 3, 1, 255, &loops) < 0
        || arg_int(&a, 4, 0, 65535, &frames) < 0 || arg_num(&a, 5, 1e-3, 1e5, &period) < 0
        || arg_int(&a, 6, 1, 2, &trig) < 0 || arg_num(&a, 7, 0.0, 1e5, &delay) < 0)
        return -1;
    if (e < s)
        return err_line(cli, "frameCfg chirpEndIdx is smaller than chirpStartIdx");
    if (trig != 1)
        return err_line(cli, "frameCfg triggerSelect must be 1 (software trigger)");
    cli->staged.frame_chirp_start = s;
    cli->staged.frame_chirp_end = e;
    cli->staged.frame_loops = loops;
    cli->staged.frame_count = frames;
    cli->staged.frame_period_ms = period;
    cli->staged.frame_trigger_select = trig;
    cli->staged.frame_trigger_delay_ms = delay;
    return 0;
}

static const char *const n_lowpower[] = {"dontCare", "adcMode"};
static int h_lowpower(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    args_t a = {cli, c->name, argc, argv, c->names};
    long dc, mode;
    if (arg_int(&a, 1, 0, 1, &dc) < 0 || arg_int(&a, 2, 0, 1, &mode) < 0)
        return -1;
    if (mode != 0)
        return err_line(cli, "lowPower adcMode must be 0 (regular ADC mode)");
    cli->staged.low_power_dont_care = dc;
    cli->staged.low_power_adc_mode = mode;
    return 0;
}

static const char *const n_gui[] = {"subFrameIdx", "detectedObjects", "logMagRange", "noiseProfile",
                                    "rangeAzimuthHeatMap", "rangeDopplerHeatMap", "statsInfo"};
static int h_gui(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    args_t a = {cli, c->name, argc, argv, c->names};
    long v[7];
    int i;
    if (arg_int(&a, 1, -1, 0, &v[0]) < 0)
        return -1;
    for (i = 1; i < 7; i++)
        if (arg_int(&a, i + 1, 0, 2, &v[i]) < 0)
            return -1;
    memcpy(cli->staged.gui_monitor, v, sizeof v);
    return 0;
}

static int h_comp(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    args_t a = {cli, c->name, argc, argv, c->names};
    int16_t q[2 * FG_CFG_COMP_ENTRIES];
    double bias, v;
    int i;
    if (arg_num(&a, 1, -100.0, 100.0, &bias) < 0)
        return -1;
    for (i = 0; i < (int)(2 * FG_CFG_COMP_ENTRIES); i++) {
        long r;
        if (arg_num(&a, i + 2, -1.0, 1.0, &v) < 0)
            return -1;
        /* Q15, rounded to nearest and saturated to int16 (1.0 -> 32767 as in the SDK) */
        r = (long)(v * 32768.0 + (v < 0 ? -0.5 : 0.5));
        if (r > 32767)
            r = 32767;
        if (r < -32768)
            r = -32768;
        q[i] = (int16_t)r;
    }
    cli->staged.range_bias_m = bias;
    memcpy(cli->staged.comp_q15, q, sizeof q);
    return 0;
}

static const char *const n_dataport[] = {"baudrate", "ackPing"};
static int h_dataport(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    args_t a = {cli, c->name, argc, argv, c->names};
    long baud, ack;
    char tmp[200];
    fg_strbuf e;
    if (arg_int(&a, 1, 1, 100000000, &baud) < 0 || arg_int(&a, 2, 0, 1, &ack) < 0)
        return -1;
    fg_sb_init(&e, tmp, sizeof tmp);
    if (fg_cfg_check_data_baud(baud, &e) != FG_OK)
        return err_sb(cli, &e);
    if (cli->hooks && cli->hooks->set_data_baud && cli->hooks->set_data_baud(cli->hook_ctx, baud, &e) < 0) {
        if (!e.len)
            fg_sb_puts(&e, "the data port cannot change its baud rate");
        return err_sb(cli, &e);
    }
    /* applied to the UART now, so it holds for a restart with the old configuration too */
    cli->staged.data_baud = baud;
    cli->active.data_baud = baud;
    cli->staged.data_ack_ping = ack;
    if (ack && cli->hooks && cli->hooks->data_ack_ping)
        cli->hooks->data_ack_ping(cli->hook_ctx);
    return 0;
}

static const char *const n_gate[] = {"firstBin", "numBins"};
static int h_gate(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    args_t a = {cli, c->name, argc, argv, c->names};
    long first, num;
    if (arg_int(&a, 1, 0, 1023, &first) < 0 || arg_int(&a, 2, 1, 64, &num) < 0)
        return -1;
    if (first < 1)
        return err_line(cli, "rangeGateCfg firstBin must be >= 1 (bin 0 is the DC bin)");
    cli->staged.gate_first_bin = first;
    cli->staged.gate_num_bins = num;
    return 0;
}

static const char *const n_sg[] = {"windowLength", "polyOrder"};
static int h_sg(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    args_t a = {cli, c->name, argc, argv, c->names};
    long w, o;
    char tmp[160];
    fg_strbuf e;
    if (arg_int(&a, 1, 0, 31, &w) < 0 || arg_int(&a, 2, 0, 30, &o) < 0)
        return -1;
    fg_sb_init(&e, tmp, sizeof tmp);
    if (fg_cfg_check_sg(w, o, &e) != FG_OK)
        return err_sb(cli, &e);
    cli->staged.sg_window = w;
    cli->staged.sg_order = o;
    return 0;
}

static const char *const n_window[] = {"type"};
static int h_window(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    args_t a = {cli, c->name, argc, argv, c->names};
    long t;
    if (arg_int(&a, 1, 0, 1, &t) < 0)
        return -1;
    cli->staged.range_window = t;
    return 0;
}

static int h_ignored(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    (void)argc;
    (void)argv;
    say(cli, "Ignored: ");
    say(cli, c->name);
    say(cli, " has no effect in this firmware (no detection chain)");
    endl(cli);
    cli->warnings++;
    return 0;
}

static int h_version(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    fg_strbuf *o = &cli->out;
    (void)c;
    (void)argc;
    (void)argv;
    say(cli, "Platform                : xWR68xx\r\n");
    say(cli, "mmWave SDK Version      : ");
    say(cli, cli->hooks && cli->hooks->sdk_version ? cli->hooks->sdk_version : "00.00.00.00");
    endl(cli);
    say(cli, "FuseGrasp FW Version    : ");
    fg_sb_uint_pad(o, FG_VERSION_MAJOR, 2);
    fg_sb_putc(o, '.');
    fg_sb_uint_pad(o, FG_VERSION_MINOR, 2);
    fg_sb_putc(o, '.');
    fg_sb_uint_pad(o, FG_VERSION_PATCH, 2);
    fg_sb_putc(o, '.');
    fg_sb_uint_pad(o, FG_VERSION_BUILD, 2);
    endl(cli);
    say(cli, "Board                   : ");
    say(cli, cli->hooks && cli->hooks->board_name ? cli->hooks->board_name : "unknown");
    endl(cli);
    return 0;
}

static int h_status(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    (void)c;
    (void)argc;
    (void)argv;
    say(cli, "Sensor State: ");
    fg_sb_int(&cli->out, (long long)cli->state);
    endl(cli);
    say(cli, "Data port baud rate: ");
    fg_sb_int(&cli->out, cli->active.data_baud);
    endl(cli);
    if (cli->hooks && cli->hooks->status) {
        flush(cli);
        cli->hooks->status(cli->hook_ctx, &cli->out);
    }
    return 0;
}

static int h_help(fg_cli *cli, const cmd_t *c, int argc, char **argv);

#define CMD(name, fn, amin, amax, flags, have, help, names) {name, fn, amin, amax, flags, have, help, names}
static const cmd_t k_cmds[] = {
    CMD("sensorStop", h_sensor_stop, 1, 1, 0, 0, "No arguments", NULL),
    CMD("sensorStart", h_sensor_start, 1, 2, 0, 0, "[doReconfig(optional, default:enabled)]", NULL),
    CMD("flushCfg", h_flush, 1, 1, F_CFG, 0, "No arguments", NULL),
    CMD("dfeDataOutputMode", h_dfe, 2, 2, F_CFG, FG_HAVE_DFE, "<modeType>   1-Chirp and 2-Continuous", n_dfe),
    CMD("channelCfg", h_channel, 4, 4, F_CFG, FG_HAVE_CHANNEL, "<rxChannelEn> <txChannelEn> <cascading>", n_channel),
    CMD("adcCfg", h_adc, 3, 3, F_CFG, FG_HAVE_ADC, "<numADCBits> <adcOutputFmt>", n_adc),
    CMD("adcbufCfg", h_adcbuf, 6, 6, F_CFG, FG_HAVE_ADCBUF,
        "<subFrameIdx> <adcOutputFmt> <SampleSwap> <ChanInterleave> <ChirpThreshold>", n_adcbuf),
    CMD("profileCfg", h_profile, 15, 15, F_CFG, FG_HAVE_PROFILE,
        "<profileId> <startFreq> <idleTime> <adcStartTime> <rampEndTime> <txOutPower> <txPhaseShifter> "
        "<freqSlopeConst> <txStartTime> <numAdcSamples> <digOutSampleRate> <hpfCornerFreq1> "
        "<hpfCornerFreq2> <rxGain>",
        n_profile),
    CMD("chirpCfg", h_chirp, 9, 9, F_CFG, FG_HAVE_CHIRP,
        "<startIdx> <endIdx> <profileId> <startFreqVar> <freqSlopeVar> <idleTimeVar> <adcStartTimeVar> "
        "<txEnable>",
        n_chirp),
    CMD("frameCfg", h_frame, 8, 8, F_CFG, FG_HAVE_FRAME,
        "<chirpStartIdx> <chirpEndIdx> <numLoops> <numFrames> <framePeriodicity> <triggerSelect> "
        "<frameTriggerDelay>",
        n_frame),
    CMD("lowPower", h_lowpower, 3, 3, F_CFG, FG_HAVE_LOWPOWER, "<reserved> <adcMode>", n_lowpower),
    CMD("guiMonitor", h_gui, 8, 8, F_CFG, FG_HAVE_GUI,
        "<subFrameIdx> <detectedObjects> <logMagRange> <noiseProfile> <rangeAzimuthHeatMap> "
        "<rangeDopplerHeatMap> <statsInfo>",
        n_gui),
    CMD("compRangeBiasAndRxChanPhase", h_comp, 26, 26, F_CFG, FG_HAVE_COMP,
        "<rangeBias> <Re00> <Im00> <Re01> <Im01> <Re02> <Im02> <Re03> <Im03> <Re10> <Im10> <Re11> <Im11> "
        "<Re12> <Im12> <Re13> <Im13> <Re20> <Im20> <Re21> <Im21> <Re22> <Im22> <Re23> <Im23>",
        NULL),
    CMD("configDataPort", h_dataport, 3, 3, F_CFG, 0, "<baudrate> <ackPing>", n_dataport),
    CMD("rangeGateCfg", h_gate, 3, 3, F_CFG, FG_HAVE_GATE, "<firstBin> <numBins>", n_gate),
    CMD("sgFilterCfg", h_sg, 3, 3, F_CFG, FG_HAVE_SG, "<windowLength> <polyOrder>   (0 0 = off)", n_sg),
    CMD("rangeWindowCfg", h_window, 2, 2, F_CFG, FG_HAVE_WINDOW, "<type>   0-rectangular 1-periodic Hann", n_window),
    CMD("version", h_version, 1, 1, 0, 0, "No arguments", NULL),
    CMD("queryDemoStatus", h_status, 1, 1, 0, 0, "No arguments", NULL),
    CMD("help", h_help, 1, 2, 0, 0, "[command]", NULL),
    /* SDK demo commands of the detection chain: accepted, no effect (fusegrasp.config.ticfg.IGNORED_COMMANDS) */
    CMD("cfarCfg", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
    CMD("cfarFovCfg", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
    CMD("multiObjBeamForming", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
    CMD("clutterRemoval", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
    CMD("calibDcRangeSig", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
    CMD("extendedMaxVelocity", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
    CMD("lvdsStreamCfg", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
    CMD("measureRangeBiasAndRxChanPhase", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
    CMD("CQRxSatMonitor", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
    CMD("CQSigImgMonitor", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
    CMD("analogMonitor", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
    CMD("aoaFovCfg", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
    CMD("calibData", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
    CMD("bpmCfg", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
    CMD("nearFieldCfg", h_ignored, 1, FG_CLI_MAX_ARGS, F_IGNORED, 0, "", NULL),
};

static int h_help(fg_cli *cli, const cmd_t *c, int argc, char **argv)
{
    size_t i;
    (void)c;
    for (i = 0; i < FG_ARRAY_LEN(k_cmds); i++) {
        const cmd_t *k = &k_cmds[i];
        if (argc == 2 && strcmp(argv[1], k->name) != 0)
            continue;
        say(cli, k->name);
        say(cli, k->flags & F_IGNORED ? "  (accepted, no effect)" : "  ");
        if (!(k->flags & F_IGNORED))
            say(cli, k->help);
        endl(cli);
        flush(cli);
    }
    return 0;
}

/* ------------------------------------------------------------------------------ lines */

static void run_tokens(fg_cli *cli, int argc, char **argv)
{
    size_t i;
    const cmd_t *c = NULL;
    int rc;
    for (i = 0; i < FG_ARRAY_LEN(k_cmds); i++) {
        if (strcmp(k_cmds[i].name, argv[0]) == 0) {
            c = &k_cmds[i];
            break;
        }
    }
    if (!c) {
        say(cli, "'");
        say(cli, argv[0]);
        say(cli, "' is not recognized as a CLI command");
        endl(cli);
        cli->errors++;
        return;
    }
    if ((c->flags & F_CFG) && cli->state == FG_SENSOR_STARTED) {
        say(cli, "Ignored: This command is not allowed after sensor has started");
        endl(cli);
        rc = 0;
        cli->warnings++;
    } else if (argc < c->argc_min || argc > c->argc_max) {
        rc = usage(cli, c);
    } else {
        rc = c->fn(cli, c, argc, argv);
        if (rc == 0) {
            cli->staged.have |= c->have;
            cli->pending |= c->have;
        }
    }
    if (rc == 0) {
        say(cli, "Done");
    } else {
        say(cli, "Error ");
        fg_sb_int(&cli->out, rc);
        cli->errors++;
    }
    endl(cli);
}

static void prompt(fg_cli *cli)
{
    say(cli, FG_CLI_PROMPT);
    flush(cli);
}

static void sanitize(char *s, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        if ((unsigned char)s[i] < 0x20 || (unsigned char)s[i] > 0x7E)
            s[i] = '?';
}

static void end_of_line(fg_cli *cli)
{
    char *argv[FG_CLI_MAX_ARGS + 1];
    int argc = 0;
    char *p;
    const size_t chars = cli->line_chars;
    const uint32_t lost = cli->line_lost;
    cli->line[cli->line_len] = '\0';
    /* tabs separate arguments too; anything else unprintable becomes '?' (echoed, never executed as is) */
    for (p = cli->line; *p; p++)
        if (*p == '\t')
            *p = ' ';
    sanitize(cli->line, cli->line_len);
    cli->line_len = 0;
    cli->line_chars = 0;
    cli->line_lost = 0;
    cli->lines++;
    if (cli->echo) {
        say(cli, cli->line);
        endl(cli);
    }
    if (lost) {
        say(cli, "Error: CLI input overrun: ");
        fg_sb_uint(&cli->out, lost);
        say(cli, " byte(s) of this line were lost; the line was not executed");
        endl(cli);
        say(cli, "Error -1");
        endl(cli);
        cli->errors++;
        prompt(cli);
        return;
    }
    if (chars > FG_CLI_LINE_MAX) {
        say(cli, "Error: CLI line of ");
        fg_sb_uint(&cli->out, chars);
        say(cli, " characters is longer than 255; the line was not executed");
        endl(cli);
        say(cli, "Error -1");
        endl(cli);
        cli->errors++;
        prompt(cli);
        return;
    }
    if (cli->line[0] == '%') {
        say(cli, "Skipped");
        endl(cli);
        prompt(cli);
        return;
    }
    p = cli->line;
    for (;;) {
        while (*p == ' ')
            p++;
        if (!*p)
            break;
        if (argc == (int)FG_CLI_MAX_ARGS) {
            argc++;   /* one more than any command takes: its argument count check refuses the line */
            break;
        }
        argv[argc++] = p;
        while (*p && *p != ' ')
            p++;
        if (*p)
            *p++ = '\0';
    }
    if (argc > 0) {
        argv[argc > (int)FG_CLI_MAX_ARGS ? (int)FG_CLI_MAX_ARGS : argc] = NULL;
        run_tokens(cli, argc, argv);
    }
    prompt(cli);
}

void fg_cli_init(fg_cli *cli, const fg_cli_hooks *hooks, void *hook_ctx, fg_cli_write_fn write, void *write_ctx)
{
    memset(cli, 0, sizeof *cli);
    cli->hooks = hooks;
    cli->hook_ctx = hook_ctx;
    cli->write = write;
    cli->write_ctx = write_ctx;
    cli->echo = true;
    fg_cfg_defaults(&cli->staged);
    cli->active = cli->staged;
    cli->state = FG_SENSOR_INIT;
    fg_sb_init(&cli->out, cli->out_mem, sizeof cli->out_mem);
}

void fg_cli_banner(fg_cli *cli)
{
    say(cli, "******************************************\r\n");
    say(cli, "xWR68xx FuseGrasp edge radar firmware (");
    say(cli, cli->hooks && cli->hooks->board_name ? cli->hooks->board_name : "unknown");
    say(cli, ")\r\n");
    say(cli, "******************************************\r\n");
    prompt(cli);
}

void fg_cli_input(fg_cli *cli, const uint8_t *data, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        const char ch = (char)data[i];
        if (ch == '\n' && cli->last_cr) {   /* the LF of a CR LF pair */
            cli->last_cr = false;
            continue;
        }
        cli->last_cr = (ch == '\r');
        if (ch == '\r' || ch == '\n') {
            end_of_line(cli);
            continue;
        }
        if (cli->line_len < FG_CLI_LINE_MAX)
            cli->line[cli->line_len++] = ch;
        cli->line_chars++;
    }
}

void fg_cli_input_lost(fg_cli *cli, uint32_t n)
{
    cli->line_lost += n;
    cli->overrun_bytes += n;
}

void fg_cli_run_line(fg_cli *cli, const char *line)
{
    fg_cli_input(cli, (const uint8_t *)line, strlen(line));
    fg_cli_input(cli, (const uint8_t *)"\n", 1);
}

void fg_cli_sensor_stopped(fg_cli *cli)
{
    if (cli->state == FG_SENSOR_STARTED)
        cli->state = FG_SENSOR_STOPPED;
}
