/* Savitzky–Golay smoothing (deriv 0) along fast time, complex float data.
 *
 * Design: the coefficients equal scipy.signal.savgol_coeffs(window, order) (least-squares fit of a
 * degree-``order`` polynomial to ``window`` samples, evaluated at the centre). Edges follow SciPy's
 * savgol_filter(mode='interp'): the first and last window//2 outputs come from the polynomial fitted
 * to the first / last ``window`` samples, evaluated at their positions (no padding). The filter is
 * real and linear, so re and im are filtered alike.
 *
 * window 0 means "off" (the instance copies input to output); otherwise window is odd, 3..SG_MAX_WINDOW,
 * and 0 <= order < window. The caller owns the coefficient memory: SG_FILTER_MEM_BYTES(window). */
#ifndef SG_FILTER_H
#define SG_FILTER_H

#include "fg_types.h"

#define SG_MAX_WINDOW 31u
/** Bytes of caller memory for a window: centre taps (window) + edge rows (window-1 rows of window). */
#define SG_FILTER_MEM_BYTES(window) ((size_t)(window) * (size_t)(window) * sizeof(float))

typedef struct {
    uint32_t window;        /**< 0 = off */
    uint32_t order;
    uint32_t half;          /**< window / 2 */
    const float *centre;    /**< [window]: y[n] = sum_k centre[k] x[n - half + k] */
    const float *edges;     /**< [2*half][window]: rows for y[0..half-1] on x[0..window-1], then
                                 y[N-half..N-1] on x[N-window..N-1] */
} sg_filter_instance_f32;

/** Dot-form coefficients for evaluating the fit at position ``pos`` (0..window-1) of the window:
 *  savgol_coeffs(window, order, pos=pos, use='dot'). Double precision, into ``out[window]``. */
fg_status sg_coeffs_f64(uint32_t window, uint32_t order, uint32_t pos, double *out);

fg_status sg_filter_init_f32(sg_filter_instance_f32 *s, uint32_t window, uint32_t order, void *mem,
                             size_t mem_bytes);

/** y = S-G(x) in the time domain, n samples (n >= window when on); ``x`` and ``y`` must not overlap.
 *  (rangeproc applies the same filter in the frequency domain from the instance's tables.) */
void sg_filter_cf32(const sg_filter_instance_f32 *s, const fg_cf32 *x, fg_cf32 *y, uint32_t n);

#endif /* SG_FILTER_H */
