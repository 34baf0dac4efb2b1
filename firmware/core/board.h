/* The board port: one const struct of function pointers each board (host, qemu, iwr6843) supplies.
 * The core never includes a board header; a board never reaches into the core's state except through
 * fg_app_* (app.h). */
#ifndef FG_BOARD_H
#define FG_BOARD_H

#include "fg_types.h"

/** What the ADC source must deliver once the sensor starts (from the validated configuration). */
typedef struct {
    uint32_t num_samples;           /**< complex samples per chirp and RX */
    uint32_t num_rx;                /**< 4 */
    uint32_t chirps_per_frame;      /**< loops x chirps per loop, frame order */
    uint32_t num_frames;            /**< 0 = until sensorStop */
    double frame_period_ms;
    uint64_t frame_period_ticks;    /**< the same in the port's ticks */
    fg_iq_order iq_order;           /**< word order the core expects (adcbufCfg SampleSwap) */
} fg_adc_layout;

typedef struct {
    const char *name;               /**< "host", "qemu", "iwr6843" (the `version` reply) */
    const char *sdk_version;        /**< "03.06.02.00"-style, "00.00.00.00" without the SDK */
    void *ctx;
    uint32_t tick_rate_hz;          /**< rate of ticks32 (R4F PMU 200 MHz; QEMU's PMU 1 GHz) */
    /** Free-running 32-bit tick counter. */
    uint32_t (*ticks32)(void *ctx);
    /** CLI UART output (blocking is fine: the CLI is not on the frame path). */
    void (*cli_write)(void *ctx, const uint8_t *data, size_t n);
    /** Data UART output of one whole frame: 0 sent or queued, <0 dropped (the port is still busy). */
    int (*data_write)(void *ctx, const uint8_t *data, size_t n);
    /** Change the data UART's baud rate: 0, or <0 when this board/bridge cannot. */
    int (*data_set_baud)(void *ctx, uint32_t baud);
    /** Start delivering frames (the board calls fg_app_adc_chirp / fg_app_adc_frame_end). */
    int (*adc_start)(void *ctx, const fg_adc_layout *layout);
    void (*adc_stop)(void *ctx);
} fg_board_port;

#endif /* FG_BOARD_H */
