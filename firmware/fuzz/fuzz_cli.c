/* libFuzzer target: the CLI parser and everything a command line can reach — configuration checks,
 * sensorStart building the range chain for the fuzzed configuration, and (while running) a frame
 * through the chain and the TLV packer. Input: bytes as the CLI UART would deliver them; a 0xFE byte
 * reports an input overrun, 0xFD delivers an ADC frame derived from the input.
 *
 *   make -C firmware fuzz-short   (bounded, in make test)     make -C firmware fuzz   (long run) */
#include <stdint.h>
#include <string.h>

#include "app.h"

static fg_app g_app;
static uint32_t g_ticks;
static int16_t g_frame[FG_APP_MAX_CHIRPS * 4 * 64 * 2];   /* frames up to 512 chirps x 64 samples */
static size_t g_cli_bytes, g_data_bytes;

static uint32_t f_ticks(void *c) { (void)c; return g_ticks += 12345; }
static void f_cli(void *c, const uint8_t *p, size_t n)
{
    (void)c;
    (void)p;
    g_cli_bytes += n;
}
static int f_data(void *c, const uint8_t *p, size_t n)
{
    (void)c;
    /* what the firmware sends must always be a frame its own decoder accepts (or the 16-byte ack) */
    if (n != 16) {
        tlv_frame_view v;
        if (tlv_unpack_frame(p, n, &v) != FG_OK || v.total_len != n)
            __builtin_trap();
    }
    g_data_bytes += n;
    return 0;
}
static int f_baud(void *c, uint32_t b) { (void)c; return b == 3125000u ? -1 : 0; }
static int f_start(void *c, const fg_adc_layout *l) { (void)c; return l->num_samples ? 0 : -1; }
static void f_stop(void *c) { (void)c; }

static const fg_board_port k_port = {"fuzz", "00.00.00.00", NULL, 200000000u, f_ticks, f_cli, f_data,
                                     f_baud, f_start, f_stop};

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t i, start = 0;
    fg_app_init(&g_app, &k_port);
    for (i = 0; i <= size; i++) {
        if (i < size && data[i] != 0xFE && data[i] != 0xFD)
            continue;
        fg_app_cli_input(&g_app, data + start, i - start);
        if (i < size && data[i] == 0xFE)
            fg_app_cli_lost(&g_app, 1);
        if (i < size && data[i] == 0xFD && fg_app_running(&g_app)) {
            const fg_adc_layout *l = fg_app_layout(&g_app);
            const size_t words = (size_t)l->chirps_per_frame * l->num_rx * l->num_samples * 2u;
            if (words <= sizeof g_frame / sizeof g_frame[0]) {
                size_t k;
                for (k = 0; k < words; k++)
                    g_frame[k] = (int16_t)((data[(k * 7u) % size] << 8) | data[(k * 13u + 1u) % size]);
                (void)fg_app_adc_frame(&g_app, g_frame, (fg_iq_order)(data[i / 2] & 1u), g_ticks);
            }
        }
        start = i + 1;
    }
    if (g_app.cli.state > FG_SENSOR_STARTED || g_app.cli.line_len > FG_CLI_LINE_MAX)
        __builtin_trap();
    return 0;
}
