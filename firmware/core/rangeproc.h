/* The per-frame range processing chain of one radar frame (docs/design.md §3–§4):
 *
 *   for each virtual channel c = 4 t + r (chirp slot t of the loop, RX r):
 *     x[n]  = sum over loops of the ADC samples (int32, exact)
 *     x[n] -= mean_n x[n]                          DC removal over the chirp's samples
 *     x     = S-G(x)                               sg_filter.h: SciPy's savgol_filter(mode='interp')
 *     x[n] *= w[n]                                 rect or periodic Hann 0.5 - 0.5 cos(2 pi n / N)
 *     X[m]  = sum_n x[n] e^(-j 2 pi m n / N)       N-point FFT (fft.h), NumPy's sign
 *     P[c][i] = X[b0 + i] * g_c,  i < M            gate, then complex calibration gain
 *
 * How it is computed (the same linear operator, cheaper on the R4F): the DC-removed samples go through
 * the N-point FFT; the S-G filter is applied to the bins the gate needs as the spectrum of its circular
 * convolution, H[m] X[m] with H[m] = sum_k c_k e^(+j 2 pi m (k - h) / N), plus the spectrum of its edge
 * correction (the first and last h outputs, where mode='interp' fits a polynomial instead of wrapping:
 * 2h samples, so a short sum); the periodic Hann window, whose DFT has three taps, becomes
 * P[m] = Y[m]/2 - (Y[m-1] + Y[m+1])/4. So the time-domain passes over all N samples reduce to one (DC
 * removal, written straight into the FFT's bit-reversed input order). The tests compare with the
 * time-domain NumPy/SciPy chain (firmware/tests/fgref.py).
 *
 * Float32 arithmetic (the R4F's VFPv3-D16 does it in hardware; see firmware/README.md for why not
 * fixed point). Saturation: bit c of the mask is set when a sample component of channel c reaches
 * the int16 rails (|v| >= RANGEPROC_ADC_FULL_SCALE) in any loop of the frame.
 *
 * Memory, all the caller's:
 *   tables   RANGEPROC_TABLE_BYTES(n, sg_window)      written by rangeproc_init_cf32, read-only after
 *   frame    RANGEPROC_FRAME_BYTES(n, tx, rx)         int32 accumulators of one frame
 *   work     RANGEPROC_WORK_BYTES(n)                  scratch of rangeproc_process_cf32
 *   output   num_channels * num_bins fg_cf32, channel-major */
#ifndef RANGEPROC_H
#define RANGEPROC_H

#include "fft.h"
#include "sg_filter.h"

#define RANGEPROC_MAX_TX 3u
#define RANGEPROC_MAX_RX 4u
#define RANGEPROC_MAX_CHANNELS (RANGEPROC_MAX_TX * RANGEPROC_MAX_RX)
#define RANGEPROC_MIN_N 64u
#define RANGEPROC_MAX_N 1024u
#define RANGEPROC_MAX_BINS 64u
#define RANGEPROC_ADC_FULL_SCALE 32767

typedef enum { RANGEPROC_WINDOW_RECT = 0, RANGEPROC_WINDOW_HANN = 1 } rangeproc_window;

typedef struct {
    uint32_t num_samples;       /**< N: ADC samples per chirp = FFT size, power of two */
    uint32_t num_tx;            /**< chirps per loop (TDM TX slots), 1..3 */
    uint32_t num_rx;            /**< 1..4 */
    uint32_t num_loops;         /**< loops summed per frame, >= 1 */
    uint32_t first_bin;         /**< b0 */
    uint32_t num_bins;          /**< M, 1..64, b0 + M <= N */
    uint32_t sg_window;         /**< 0 = off, else odd 3..31 and <= N */
    uint32_t sg_order;
    rangeproc_window window;
    fg_cf32 gains[RANGEPROC_MAX_CHANNELS];  /**< calibration per virtual channel c = rx * t + r */
} rangeproc_config;

#define RANGEPROC_TABLE_BYTES(n, sg_window) \
    (FFT_CF32_MEM_BYTES(n) + SG_FILTER_MEM_BYTES(sg_window) + (RANGEPROC_MAX_BINS + 2u) * sizeof(fg_cf32))
#define RANGEPROC_FRAME_BYTES(n, tx, rx) ((size_t)(n) * (size_t)(tx) * (size_t)(rx) * 2u * sizeof(int32_t))
#define RANGEPROC_WORK_BYTES(n) \
    (((size_t)(n) + 2u * SG_MAX_WINDOW + SG_MAX_WINDOW + RANGEPROC_MAX_BINS + 2u) * sizeof(fg_cf32))

typedef struct {
    rangeproc_config cfg;
    fft_instance_cf32 fft;
    sg_filter_instance_f32 sg;
    const fg_cf32 *sg_response; /**< [M + 2]: H[m] of the S-G filter at m = b0 - 1 .. b0 + M */
} rangeproc_instance;

/** Accumulation state of one frame (the caller's int32 buffer). */
typedef struct {
    int32_t *acc;               /**< [tx][rx][N][2] */
    size_t acc_bytes;
    uint32_t chirps;            /**< chirps added since the reset */
    uint32_t sat_mask;
} rangeproc_frame;

fg_status rangeproc_init_cf32(rangeproc_instance *s, const rangeproc_config *cfg, void *tables,
                              size_t table_bytes);
fg_status rangeproc_frame_init(const rangeproc_instance *s, rangeproc_frame *f, void *mem, size_t mem_bytes);
void rangeproc_frame_reset(rangeproc_frame *f);

/** Add chirp ``chirp`` of the frame (0 .. num_loops*num_tx - 1, frame order: slot = chirp % num_tx):
 *  ``samples`` holds num_rx * N complex int16 samples, RX-major, each as two int16 in ``order``. */
fg_status rangeproc_add_chirp(const rangeproc_instance *s, rangeproc_frame *f, uint32_t chirp,
                              const int16_t *samples, fg_iq_order order);

/** Process the accumulated frame into ``out`` (num_tx*num_rx rows of num_bins). Needs all chirps of
 *  the frame (FG_ERR_STATE otherwise). ``work``: RANGEPROC_WORK_BYTES(N). Returns the saturation mask
 *  in *sat_mask. */
fg_status rangeproc_process_cf32(const rangeproc_instance *s, const rangeproc_frame *f, void *work,
                                 size_t work_bytes, fg_cf32 *out, uint32_t *sat_mask);

#endif /* RANGEPROC_H */
