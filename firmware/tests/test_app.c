/* The whole firmware application on a fake board: the .cfg through the CLI, ADC frames in, data-port
 * bytes out; compared with the NumPy reference of the same chain (gen_vectors.py: fgref.py). */
#include <math.h>
#include <string.h>

#include "app.h"
#include "fg_test.h"

static fg_app g_app;
static uint8_t g_data[65536];
static size_t g_data_len;
static char g_cli_out[32768];
static size_t g_cli_len;
static uint32_t g_ticks;
static int g_fail_next_write;
static uint32_t g_baud_set;
static int g_adc_started, g_adc_stopped;

static uint32_t f_ticks(void *ctx) { (void)ctx; return g_ticks += 1000; }
static void f_cli(void *ctx, const uint8_t *d, size_t n)
{
    (void)ctx;
    if (g_cli_len + n >= sizeof g_cli_out)
        g_cli_len = 0;   /* keep the tail only */
    memcpy(g_cli_out + g_cli_len, d, n);
    g_cli_len += n;
    g_cli_out[g_cli_len] = '\0';
}
static int f_data(void *ctx, const uint8_t *d, size_t n)
{
    (void)ctx;
    if (g_fail_next_write) {
        g_fail_next_write = 0;
        return -1;
    }
    if (g_data_len + n > sizeof g_data)
        g_data_len = 0;
    memcpy(g_data + g_data_len, d, n);
    g_data_len += n;
    return 0;
}
static int f_baud(void *ctx, uint32_t b) { (void)ctx; g_baud_set = b; return 0; }
static int f_start(void *ctx, const fg_adc_layout *l) { (void)ctx; (void)l; g_adc_started++; return 0; }
static void f_stop(void *ctx) { (void)ctx; g_adc_stopped++; }

static const fg_board_port k_port = {"test", "00.00.00.00", NULL, 200000000u, f_ticks, f_cli, f_data,
                                     f_baud, f_start, f_stop};

static void reset_app(void)
{
    g_data_len = g_cli_len = 0;
    g_ticks = 0xFFF00000u;   /* close to a wrap */
    g_fail_next_write = 0;
    g_adc_started = g_adc_stopped = 0;
    fg_app_init(&g_app, &k_port);
}

static void send_cfg_text(const char *text)
{
    fg_app_cli_input(&g_app, (const uint8_t *)text, strlen(text));
}

static char g_text[8192];
static int16_t g_adc[300000];
static double g_ref[2 * 3 * 12 * 64];
static fg_cf32 g_got[3 * 12 * 64];
static fg_cf32 g_wire[3 * 12 * 64];

static bool load(const char *name, const char *ext, void *buf, size_t cap, long *n)
{
    char path[256], file[96];
    fg_strbuf sb;
    fg_sb_init(&sb, file, sizeof file);
    fg_sb_puts(&sb, "chain_");
    fg_sb_puts(&sb, name);
    fg_sb_puts(&sb, ext);
    *n = tp_read_file(t_path(path, sizeof path, g_t->vec_dir, file), buf, cap);
    return *n > 0;
}

static void chain_case(const char *name, long frames, long channels, long bins, long sat_expect)
{
    long n_text, n_adc, n_ref, f;
    size_t frame_words, count = (size_t)(frames * channels * bins), off = 0;
    double snr_float, snr_wire;
    tlv_stream s;
    static uint8_t smem[65536 + 64];
    tlv_frame_view v;
    int got_frames = 0;
    uint64_t last_ticks = 0;
    char msg[200];
    fg_strbuf sb;
    if (!load(name, ".cfg", g_text, sizeof g_text - 1, &n_text) || !load(name, ".adc", g_adc, sizeof g_adc, &n_adc)
        || !load(name, ".ref", g_ref, sizeof g_ref, &n_ref)) {
        T_CHECK(0);
        return;
    }
    g_text[n_text] = '\0';
    reset_app();
    send_cfg_text(g_text);
    t_check(strstr(g_cli_out, "Error") == NULL, __FILE__, __LINE__, name);
    if (strstr(g_cli_out, "Error"))
        t_note(g_cli_out);
    T_CHECK(fg_app_running(&g_app));
    T_EQ_INT(g_adc_started, 1);
    T_EQ_INT((long)n_ref, (long)(count * 16));
    frame_words = (size_t)n_adc / 2 / (size_t)frames;
    T_EQ_INT(frame_words * 2, (size_t)fg_app_layout(&g_app)->chirps_per_frame * 4u * fg_app_layout(&g_app)->num_samples * 4u);
    for (f = 0; f < frames; f++) {
        const uint32_t start = (uint32_t)(0xFFF00000u + (uint32_t)f * 2000000u);   /* wraps after the first */
        T_CHECK(fg_app_adc_frame(&g_app, g_adc + (size_t)f * frame_words, FG_IQ_I_FIRST, start) == FG_OK);
        memcpy(g_got + (size_t)f * channels * bins, g_app.profiles, (size_t)(channels * bins) * sizeof(fg_cf32));
    }
    snr_float = t_snr_db(g_got, g_ref, count);
    T_GE(snr_float, 100.0);
    /* the bytes the data port carried */
    tlv_stream_init(&s, smem, sizeof smem);
    T_EQ_INT(tlv_stream_feed(&s, g_data, g_data_len), g_data_len);
    while (tlv_stream_next(&s, &v)) {
        long c, b;
        T_EQ_INT(v.frame_number, got_frames);
        T_EQ_INT(v.num_channels, channels);
        T_EQ_INT(v.num_bins, bins);
        T_EQ_INT(v.tick_rate_hz, 200000000u);
        T_EQ_INT(v.num_chirps, fg_app_layout(&g_app)->chirps_per_frame);
        T_EQ_INT(v.saturation_mask, sat_expect);
        T_EQ_INT(v.total_len % 32, 0);
        T_CHECK(v.frame_start_ticks == 0xFFF00000ull + (uint64_t)got_frames * 2000000u);
        T_CHECK(got_frames == 0 || v.frame_start_ticks > last_ticks);
        last_ticks = v.frame_start_ticks;
        if (v.num_chirps > 1) {   /* chirp k at k * (idle + ramp end) */
            const uint32_t o1 = (uint32_t)v.chirp_offsets[4] | ((uint32_t)v.chirp_offsets[5] << 8)
                                | ((uint32_t)v.chirp_offsets[6] << 16) | ((uint32_t)v.chirp_offsets[7] << 24);
            T_CHECK(fabs((double)o1 - g_app.d.chirp_period_us * 200.0) <= 0.5);
        }
        for (c = 0; c < channels && off < count; c++)
            for (b = 0; b < bins && off < count; b++)
                g_wire[off++] = tlv_view_value(&v, (uint32_t)c, (uint32_t)b);
        got_frames++;
    }
    T_EQ_INT(got_frames, frames);
    T_EQ_INT(s.corrupt, 0);
    T_EQ_INT(off, count);
    snr_wire = t_snr_db(g_wire, g_ref, count);
    T_GE(snr_wire, 70.0);
    fg_sb_init(&sb, msg, sizeof msg);
    fg_sb_puts(&sb, "chain ");
    fg_sb_puts(&sb, name);
    fg_sb_puts(&sb, ": SNR vs NumPy ");
    fg_sb_fixed(&sb, snr_float, 1);
    fg_sb_puts(&sb, " dB (float32 chain), ");
    fg_sb_fixed(&sb, snr_wire, 1);
    fg_sb_puts(&sb, " dB (int16 + block exponent, as sent)");
    t_note(msg);
}

static void chains(void)
{
    char path[256];
    static char list[4096];
    long n = tp_read_file(t_path(path, sizeof path, g_t->vec_dir, "chain_list.txt"), list, sizeof list - 1);
    char *p = list;
    int cases = 0;
    T_CHECK(n > 0);
    if (n <= 0)
        return;
    list[n] = '\0';
    while (*p) {
        char *tok[5], *l = p;
        int nt = 0;
        long v[4];
        while (*p && *p != '\n')
            p++;
        if (*p)
            *p++ = '\0';
        while (*l && nt < 5) {
            while (*l == ' ')
                l++;
            if (!*l)
                break;
            tok[nt++] = l;
            while (*l && *l != ' ')
                l++;
            if (*l)
                *l++ = '\0';
        }
        if (nt != 5)
            continue;
        fg_parse_int(tok[1], 1, 100, &v[0]);
        fg_parse_int(tok[2], 1, 12, &v[1]);
        fg_parse_int(tok[3], 1, 64, &v[2]);
        fg_parse_int(tok[4], 0, 4095, &v[3]);
        chain_case(tok[0], v[0], v[1], v[2], v[3]);
        cases++;
    }
    T_GE(cases, 4);
}

static const char k_cfg[] =
    "sensorStop\nflushCfg\ndfeDataOutputMode 1\nchannelCfg 15 5 0\nadcCfg 2 1\nadcbufCfg -1 0 1 1 1\n"
    "lowPower 0 0\nprofileCfg 0 60 7 3 62 0 0 61.875 1 256 4400 0 0 30\nchirpCfg 0 0 0 0 0 0 0 1\n"
    "chirpCfg 1 1 0 0 0 0 0 4\nframeCfg 0 1 1 3 10 1 0\nrangeGateCfg 4 16\nsensorStart\n";

static void run_control(void)
{
    static int16_t frame[2 * 4 * 256 * 2];
    const fg_app_stats *st;
    reset_app();
    g_data_len = 0;
    send_cfg_text(k_cfg);
    T_CHECK(fg_app_running(&g_app));
    T_EQ_INT(g_baud_set, 921600);
    T_EQ_INT(fg_app_layout(&g_app)->frame_period_ticks, 2000000u);
    T_EQ_INT(fg_app_layout(&g_app)->num_frames, 3);
    memset(frame, 0, sizeof frame);
    /* a frame the data port cannot take is counted, and numbered (the host sees the gap) */
    g_fail_next_write = 1;
    T_CHECK(fg_app_adc_frame(&g_app, frame, FG_IQ_I_FIRST, 100) == FG_OK);
    /* a frame whose chirps stop short is dropped when the next one begins */
    T_CHECK(fg_app_adc_chirp(&g_app, 0, frame, FG_IQ_I_FIRST) == FG_OK);
    T_CHECK(fg_app_adc_frame(&g_app, frame, FG_IQ_I_FIRST, 200) == FG_OK);
    T_CHECK(fg_app_adc_frame(&g_app, frame, FG_IQ_I_FIRST, 300) == FG_OK);
    /* numFrames 3 reached: the source stops, the CLI still says started (the SDK's behaviour) */
    T_CHECK(!fg_app_running(&g_app));
    T_EQ_INT(g_adc_stopped, 1);
    T_CHECK(fg_app_adc_frame(&g_app, frame, FG_IQ_I_FIRST, 400) == FG_ERR_STATE);
    st = fg_app_get_stats(&g_app);
    T_EQ_INT(st->frames_sent, 2);
    T_EQ_INT(st->frames_dropped_link, 1);
    T_EQ_INT(st->frames_dropped_overrun, 1);
    T_GE(st->proc_ticks_max, 1);
    g_cli_len = 0;
    send_cfg_text("queryDemoStatus\n");
    T_CHECK(strstr(g_cli_out, "Frames sent: 2") && strstr(g_cli_out, "Frames dropped (data port busy): 1"));
    T_CHECK(strstr(g_cli_out, "Sensor State: 2") != NULL);
    send_cfg_text("sensorStop\nsensorStart 0\n");
    T_CHECK(fg_app_running(&g_app));
    T_EQ_INT(g_adc_started, 2);
    /* the data port's ack ping */
    send_cfg_text("sensorStop\n");
    g_data_len = 0;
    send_cfg_text("configDataPort 460800 1\n");
    T_EQ_INT(g_data_len, 16);
    T_EQ_INT(g_data[0], 0xFF);
    T_EQ_INT(g_baud_set, 460800);
}

void test_app(void)
{
    chains();
    run_control();
}
