/* rangeproc: the firmware's chain over a recorded capture, offline.
 *
 *   rangeproc --cfg FILE.cfg --adc FILE --out FILE [--adc-format dca1000|iq] [--tick-rate HZ]
 *             [--cli-log FILE] [--max-frames N]
 *
 * The .cfg goes through the firmware's CLI exactly as over the UART (it must end in sensorStart); each
 * ADC frame then goes through the same application code as on the radar, and --out receives the exact
 * bytes the data UART would carry. The device clock is virtual: frame k starts at tick
 * k * framePeriodicity * tick rate (default 200 MHz, the R4F PMU's rate), low 32 bits as the counter. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_port.h"

typedef struct {
    FILE *out;
    FILE *cli_log;
    uint32_t now;
    unsigned long bytes;
} rp_ctx;

static uint32_t rp_ticks(void *ctx) { return ((rp_ctx *)ctx)->now; }

static void rp_cli(void *ctx, const uint8_t *d, size_t n)
{
    rp_ctx *c = (rp_ctx *)ctx;
    if (c->cli_log)
        fwrite(d, 1, n, c->cli_log);
}

static int rp_data(void *ctx, const uint8_t *d, size_t n)
{
    rp_ctx *c = (rp_ctx *)ctx;
    if (fwrite(d, 1, n, c->out) != n)
        return -1;
    c->bytes += (unsigned long)n;
    return 0;
}

static int rp_baud(void *ctx, uint32_t b)
{
    (void)ctx;
    (void)b;
    return 0;
}

static void usage(void)
{
    fprintf(stderr, "usage: rangeproc --cfg FILE.cfg --adc FILE|- --out FILE [--adc-format dca1000|iq] "
                    "[--tick-rate HZ] [--cli-log FILE] [--max-frames N]\n");
}

int main(int argc, char **argv)
{
    const char *cfg_path = NULL, *adc_path = NULL, *out_path = NULL, *log_path = NULL;
    int fmt = ADC_FORMAT_DCA1000, i, rc = 0;
    unsigned long tick_rate = 200000000ul, max_frames = 0, k = 0;
    static fg_app app;
    rp_ctx ctx;
    fg_board_port port;
    host_adc_reader rd;
    char *text;
    size_t len;
    memset(&ctx, 0, sizeof ctx);
    for (i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!v) {
            usage();
            return 2;
        }
        if (strcmp(a, "--cfg") == 0)
            cfg_path = v;
        else if (strcmp(a, "--adc") == 0)
            adc_path = v;
        else if (strcmp(a, "--out") == 0)
            out_path = v;
        else if (strcmp(a, "--cli-log") == 0)
            log_path = v;
        else if (strcmp(a, "--adc-format") == 0) {
            fmt = adc_format_from_name(v);
            if (fmt < 0) {
                fprintf(stderr, "rangeproc: --adc-format must be dca1000 or iq, not %s\n", v);
                return 2;
            }
        } else if (strcmp(a, "--tick-rate") == 0)
            tick_rate = strtoul(v, NULL, 10);
        else if (strcmp(a, "--max-frames") == 0)
            max_frames = strtoul(v, NULL, 10);
        else {
            usage();
            return 2;
        }
        i++;
    }
    if (!cfg_path || !adc_path || !out_path || tick_rate == 0 || tick_rate > 0xFFFFFFFFul) {
        usage();
        return 2;
    }
    text = host_read_text(cfg_path, &len);
    if (!text) {
        fprintf(stderr, "rangeproc: cannot read %s: %s\n", cfg_path, strerror(errno));
        return 2;
    }
    ctx.out = fopen(out_path, "wb");
    if (!ctx.out) {
        fprintf(stderr, "rangeproc: cannot write %s: %s\n", out_path, strerror(errno));
        return 2;
    }
    ctx.cli_log = log_path ? fopen(log_path, "wb") : NULL;
    memset(&port, 0, sizeof port);
    port.name = "host";
    port.sdk_version = "00.00.00.00";
    port.ctx = &ctx;
    port.tick_rate_hz = (uint32_t)tick_rate;
    port.ticks32 = rp_ticks;
    port.cli_write = rp_cli;
    port.data_write = rp_data;
    port.data_set_baud = rp_baud;
    fg_app_init(&app, &port);
    fg_app_banner(&app);
    host_feed_cli(&app, text, len);
    free(text);
    if (app.cli.errors) {
        fprintf(stderr, "rangeproc: %u command(s) of %s failed (see --cli-log for the replies)\n", app.cli.errors,
                cfg_path);
        return 2;
    }
    if (!fg_app_running(&app)) {
        fprintf(stderr, "rangeproc: %s did not start the sensor (no sensorStart line?)\n", cfg_path);
        return 2;
    }
    if (host_adc_open(&rd, adc_path, (adc_format)fmt) < 0) {
        fprintf(stderr, "rangeproc: cannot read %s: %s\n", adc_path, strerror(errno));
        return 2;
    }
    for (;;) {
        const fg_adc_layout *l = fg_app_layout(&app);
        int got;
        uint32_t start;
        if (!fg_app_running(&app) || (max_frames && k >= max_frames))
            break;
        got = host_adc_next(&rd, l, 0);
        if (got < 0) {
            fprintf(stderr, "rangeproc: reading %s failed\n", adc_path);
            rc = 1;
            break;
        }
        if (got == 0)
            break;
        start = (uint32_t)((uint64_t)k * l->frame_period_ticks);
        ctx.now = start;
        if (fg_app_adc_frame(&app, rd.buf, FG_IQ_I_FIRST, start) != FG_OK) {
            fprintf(stderr, "rangeproc: frame %lu could not be processed\n", k);
            rc = 1;
            break;
        }
        k++;
    }
    host_adc_close(&rd);
    if (fclose(ctx.out) != 0)
        rc = 1;
    if (ctx.cli_log)
        fclose(ctx.cli_log);
    fprintf(stderr, "rangeproc: %lu frame(s) in, %u sent, %lu bytes to %s\n", k, fg_app_get_stats(&app)->frames_sent,
            ctx.bytes, out_path);
    return rc;
}
