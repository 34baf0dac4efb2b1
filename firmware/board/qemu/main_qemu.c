/* The firmware on QEMU's versatilepb (-cpu cortex-r5f running the Cortex-R4F build).
 *
 *   UART0 (PL011 0x101f1000): the CLI            UART1 (PL011 0x101f2000): the data port
 *   PMU cycle counter: the tick counter, 1 GHz   semihosting: recorded ADC frames, the exit code
 *
 * Command line (qemu -append): --adc PATH [--adc-format iq|dca1000] [--loop] [--exit-on-eof]
 * After sensorStart one frame is read from PATH (host file, via semihosting) per frame period of the
 * PMU clock; its frame-start tick is the scheduled one. At the end of the file the source stops (the
 * CLI stays up), or starts over with --loop, or the run ends with --exit-on-eof (exit code 0). */
#include <string.h>

#include "adc_format.h"
#include "app.h"
#include "armv7r_pmu.h"
#include "pl011.h"
#include "semihost.h"

#define QEMU_TICK_RATE_HZ 1000000000u   /* QEMU's ARM PMU: virtual nanoseconds at 1 GHz */
#define ADC_BUF_BYTES (2u * 1024u * 1024u)

typedef struct {
    int fd;
    adc_format fmt;
    int loop, exit_on_eof, on, eof;
    uint64_t next_tick, period;
    unsigned long frames;
    timing_ext64 clock;
} qemu_ctx;

static fg_app g_app;
static qemu_ctx g_q;
static union { uint32_t a; int16_t s[ADC_BUF_BYTES / 2]; } g_adc;
static char g_cmdline[512];
static char g_adc_path[400];

static uint32_t q_ticks(void *ctx)
{
    (void)ctx;
    return armv7r_pmu_cycles();
}

static void q_cli(void *ctx, const uint8_t *p, size_t n)
{
    (void)ctx;
    pl011_write(PL011_UART0, p, n);
}

static int q_data(void *ctx, const uint8_t *p, size_t n)
{
    (void)ctx;
    pl011_write(PL011_UART1, p, n);   /* QEMU's PL011 does not pace at the baud rate */
    return 0;
}

static int q_baud(void *ctx, uint32_t baud)
{
    (void)ctx;
    (void)baud;   /* the model has no baud rate to set: accepted */
    return 0;
}

static int q_adc_start(void *ctx, const fg_adc_layout *l)
{
    qemu_ctx *q = (qemu_ctx *)ctx;
    if (q->fd < 0 || ADC_FRAME_BYTES(l->chirps_per_frame, l->num_rx, l->num_samples) > ADC_BUF_BYTES)
        return -1;
    q->period = l->frame_period_ticks;
    q->next_tick = timing_ext64_update(&q->clock, armv7r_pmu_cycles()) + q->period;
    q->on = 1;
    return 0;
}

static void q_adc_stop(void *ctx) { ((qemu_ctx *)ctx)->on = 0; }

static const fg_board_port k_port = {"qemu", "00.00.00.00", &g_q, QEMU_TICK_RATE_HZ, q_ticks, q_cli, q_data,
                                     q_baud, q_adc_start, q_adc_stop};

static void next_frame(qemu_ctx *q)
{
    const fg_adc_layout *l = fg_app_layout(&g_app);
    const size_t bytes = ADC_FRAME_BYTES(l->chirps_per_frame, l->num_rx, l->num_samples);
    long got = sh_read(q->fd, g_adc.s, bytes);
    if (got != (long)bytes && q->loop && q->frames > 0) {
        sh_close(q->fd);
        q->fd = sh_open(g_adc_path, 1);
        got = q->fd >= 0 ? sh_read(q->fd, g_adc.s, bytes) : -1;
    }
    if (got != (long)bytes) {
        q->eof = 1;
        sh_write0("qemu: ADC input ended\n");
        if (q->exit_on_eof)
            sh_exit(0);
        return;
    }
    adc_to_iq_inplace(g_adc.s, bytes / 4u, q->fmt);
    fg_app_adc_frame(&g_app, g_adc.s, FG_IQ_I_FIRST, (uint32_t)q->next_tick);
    q->frames++;
}

static void parse_cmdline(qemu_ctx *q)
{
    char *tok[16];
    const int n = sh_cmdline_args(g_cmdline, sizeof g_cmdline, tok, 16);
    int i;
    for (i = 1; i < n; i++) {   /* tok[0] is the kernel's path */
        if (strcmp(tok[i], "--adc") == 0 && i + 1 < n) {
            strncpy(g_adc_path, tok[++i], sizeof g_adc_path - 1);
        } else if (strcmp(tok[i], "--adc-format") == 0 && i + 1 < n) {
            const int f = adc_format_from_name(tok[++i]);
            q->fmt = f < 0 ? ADC_FORMAT_IQ : (adc_format)f;
        } else if (strcmp(tok[i], "--loop") == 0) {
            q->loop = 1;
        } else if (strcmp(tok[i], "--exit-on-eof") == 0) {
            q->exit_on_eof = 1;
        }
    }
}

int main(void)
{
    static uint8_t rx[256];
    memset(&g_q, 0, sizeof g_q);
    g_q.fd = -1;
    parse_cmdline(&g_q);
    if (g_adc_path[0]) {
        g_q.fd = sh_open(g_adc_path, 1);
        if (g_q.fd < 0)
            sh_write0("qemu: cannot open the --adc file\n");
    }
    armv7r_pmu_enable();
    timing_ext64_init(&g_q.clock);
    pl011_init(PL011_UART0);
    pl011_init(PL011_UART1);
    fg_app_init(&g_app, &k_port);
    fg_app_banner(&g_app);
    for (;;) {
        uint32_t lost = 0;
        const size_t n = pl011_read(PL011_UART0, rx, sizeof rx, &lost);
        uint64_t now;
        if (lost)
            fg_app_cli_lost(&g_app, lost);
        if (n)
            fg_app_cli_input(&g_app, rx, n);
        now = timing_ext64_update(&g_q.clock, armv7r_pmu_cycles());
        fg_app_idle(&g_app);
        if (g_q.on && !g_q.eof && fg_app_running(&g_app) && now >= g_q.next_tick) {
            next_frame(&g_q);
            g_q.next_tick += g_q.period;
        }
    }
}
