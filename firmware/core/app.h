/* The firmware application, identical on every board: the CLI, the configuration, the per-frame
 * chain and the data-port frames, over a board port (board.h). All memory is inside fg_app, sized by
 * the FG_APP_* maxima below; a board declares one (static) fg_app and drives it:
 *
 *   fg_app_init(&app, &port);  fg_app_banner(&app);
 *   loop:  fg_app_cli_input(&app, bytes, n)          whatever the CLI UART received
 *          fg_app_adc_chirp(&app, k, samples, order) each chirp of a frame, in frame order
 *          fg_app_adc_frame_end(&app, start_ticks32) the frame's chirps are all in: process and send
 *          fg_app_idle(&app)                         now and then (keeps the 64-bit tick extension fed)
 */
#ifndef FG_APP_H
#define FG_APP_H

#include "board.h"
#include "cli.h"
#include "rangeproc.h"
#include "timing.h"
#include "tlv.h"

#define FG_APP_MAX_N RANGEPROC_MAX_N
#define FG_APP_MAX_CHANNELS RANGEPROC_MAX_CHANNELS
#define FG_APP_MAX_BINS RANGEPROC_MAX_BINS
#define FG_APP_MAX_CHIRPS 512u
/** Frame accumulators: 64 KiB = 8 channels x 1024 samples or 12 channels x 512 samples. */
#define FG_APP_ACC_BYTES 65536u
#define FG_APP_TABLE_BYTES RANGEPROC_TABLE_BYTES(FG_APP_MAX_N, SG_MAX_WINDOW)
#define FG_APP_WORK_BYTES RANGEPROC_WORK_BYTES(FG_APP_MAX_N)
#define FG_APP_TX_BYTES TLV_FRAME_BYTES(FG_APP_MAX_CHANNELS, FG_APP_MAX_BINS, FG_APP_MAX_CHIRPS)

typedef struct {
    uint32_t frames_sent;
    uint32_t frames_dropped_link;       /**< the data port was still busy */
    uint32_t frames_dropped_overrun;    /**< chirps of a new frame arrived while one was in flight, or
                                             a frame came incomplete */
    uint32_t proc_ticks_last, proc_ticks_max;   /**< ticks of processing + packing of one frame */
    uint32_t chirp_ticks_last, chirp_ticks_max; /**< ticks of accumulating one frame's chirps (the board's
                                                     chirp handler on the radar) */
} fg_app_stats;

typedef struct {
    const fg_board_port *port;
    fg_cli_hooks hooks;
    fg_cli cli;
    fg_cfg_derived d;
    rangeproc_instance rp;
    rangeproc_frame frame;
    timing_ext64 clock;
    fg_adc_layout layout;
    int running;                        /**< frames are being produced */
    uint32_t frame_number;
    uint32_t chirp_offsets[FG_APP_MAX_CHIRPS];
    uint32_t sat_mask;
    uint32_t chirp_ticks;                   /**< accumulation ticks of the frame in flight */
    fg_app_stats stats;
    /* memory of the chain (4-byte aligned through the union) */
    union { uint32_t align; uint8_t b[FG_APP_TABLE_BYTES]; } tables;
    union { uint32_t align; uint8_t b[FG_APP_ACC_BYTES]; } acc;
    union { uint32_t align; uint8_t b[FG_APP_WORK_BYTES]; } work;
    fg_cf32 profiles[FG_APP_MAX_CHANNELS * FG_APP_MAX_BINS];
    union { uint32_t align; uint8_t b[FG_APP_TX_BYTES]; } tx;
} fg_app;

void fg_app_init(fg_app *app, const fg_board_port *port);
void fg_app_banner(fg_app *app);
void fg_app_cli_input(fg_app *app, const uint8_t *data, size_t n);
/** The CLI UART lost bytes (overrun): the line they belonged to is refused. */
void fg_app_cli_lost(fg_app *app, uint32_t n);
int fg_app_running(const fg_app *app);
const fg_adc_layout *fg_app_layout(const fg_app *app);
/** Chirp ``k`` (frame order) of the current frame: num_rx x num_samples complex int16, RX-major, the two
 *  words of a sample in ``order`` (the iwr6843 port passes the layout's iq_order, from adcbufCfg
 *  SampleSwap; recorded files are I first). */
fg_status fg_app_adc_chirp(fg_app *app, uint32_t k, const int16_t *samples, fg_iq_order order);
/** All chirps of the frame are in: process, pack, send. ``start_ticks32``: the counter at the frame-start
 *  event. Returns FG_OK when the frame was sent. */
fg_status fg_app_adc_frame_end(fg_app *app, uint32_t start_ticks32);
/** A whole frame at once (chirps_per_frame chirps, contiguous): chirps then frame end. */
fg_status fg_app_adc_frame(fg_app *app, const int16_t *frame, fg_iq_order order, uint32_t start_ticks32);
void fg_app_idle(fg_app *app);
const fg_app_stats *fg_app_get_stats(const fg_app *app);

#endif /* FG_APP_H */
