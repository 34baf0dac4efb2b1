/* SDK-free image of the MSS firmware: the whole application (CLI, chain, TLV) linked for the R4F's
 * TCMs with the board's SDK-free parts (PMU ticks, ADCBUF layout), so CI checks that it compiles, links
 * and fits, and scripts/bench_firmware.py reports its code and data size.
 *
 * It has no UART or ADC driver (those come from TI's SDK: port_iwr6843.c), so on a board it would run
 * but stay silent: it is a build and size check, not a firmware to flash. */
#include <string.h>

#include "adcbuf_layout.h"
#include "app.h"
#include "r4f_pmu.h"

static fg_app g_app;

static void no_cli(void *ctx, const uint8_t *p, size_t n)
{
    (void)ctx;
    (void)p;
    (void)n;
}

static int no_data(void *ctx, const uint8_t *p, size_t n)
{
    (void)ctx;
    (void)p;
    (void)n;
    return -1;
}

static const fg_board_port k_port = {"iwr6843-nosdk", "00.00.00.00", NULL, R4F_TICK_RATE_HZ, r4f_ticks32, no_cli,
                                     no_data, NULL, NULL, NULL};

int main(void)
{
    static int16_t chirp[4 * 1024 * 2];
    adcbuf_layout l;
    r4f_ticks_init();
    fg_app_init(&g_app, &k_port);
    fg_app_banner(&g_app);
    (void)adcbuf_layout_init(&l, 256, 4, 1, 16384);
    for (;;) {
        fg_app_idle(&g_app);
        if (fg_app_running(&g_app)) {   /* never without a driver: keeps the chain linked in */
            adcbuf_gather_chirp(&l, (const volatile uint8_t *)0x52080000u, 0, chirp);
            (void)fg_app_adc_chirp(&g_app, 0, chirp, FG_IQ_Q_FIRST);
            (void)fg_app_adc_frame_end(&g_app, r4f_ticks32(NULL));
        }
    }
}
