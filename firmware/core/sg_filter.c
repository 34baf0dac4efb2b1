#include "sg_filter.h"

#include <math.h>
#include <string.h>

/* Least-squares fit as a projection: with Q an orthonormal basis (columns q_0..q_order) of the
 * polynomials of degree <= order sampled at the window's positions, the fit evaluated at sample ``pos``
 * is  sum_i x_i sum_k q_k[i] q_k[pos],  so the dot-form coefficient of sample i is sum_k q_k[i] q_k[pos].
 * Q comes from Arnoldi on the positions (q_{k+1} ~ u * q_k, orthogonalised twice against all earlier q),
 * which stays accurate for every order up to window-1 (the normal equations and the plain three-term
 * recurrence do not). Positions are scaled to [-1, 1]; scaling does not change the span. */
fg_status sg_coeffs_f64(uint32_t window, uint32_t order, uint32_t pos, double *out)
{
    double q[SG_MAX_WINDOW][SG_MAX_WINDOW];
    double u[SG_MAX_WINDOW];
    uint32_t i, j, k, pass;
    if (!out || window < 1 || window > SG_MAX_WINDOW || order >= window || pos >= window)
        return FG_ERR_ARG;
    for (i = 0; i < window; i++) {
        u[i] = window > 1 ? (2.0 * (double)i - (double)(window - 1)) / (double)(window - 1) : 0.0;
        q[0][i] = 1.0 / sqrt((double)window);
    }
    for (k = 1; k <= order; k++) {
        double norm = 0.0;
        for (i = 0; i < window; i++)
            q[k][i] = u[i] * q[k - 1][i];
        for (pass = 0; pass < 2; pass++) {
            for (j = 0; j < k; j++) {
                double d = 0.0;
                for (i = 0; i < window; i++)
                    d += q[j][i] * q[k][i];
                for (i = 0; i < window; i++)
                    q[k][i] -= d * q[j][i];
            }
        }
        for (i = 0; i < window; i++)
            norm += q[k][i] * q[k][i];
        norm = sqrt(norm);
        for (i = 0; i < window; i++)
            q[k][i] /= norm;
    }
    for (i = 0; i < window; i++) {
        double c = 0.0;
        for (k = 0; k <= order; k++)
            c += q[k][i] * q[k][pos];
        out[i] = c;
    }
    return FG_OK;
}

fg_status sg_filter_init_f32(sg_filter_instance_f32 *s, uint32_t window, uint32_t order, void *mem,
                             size_t mem_bytes)
{
    double c[SG_MAX_WINDOW];
    float *centre, *edges;
    uint32_t half, r, i;
    if (!s)
        return FG_ERR_ARG;
    memset(s, 0, sizeof *s);
    if (window == 0)
        return order == 0 ? FG_OK : FG_ERR_ARG;
    if (window < 3 || window > SG_MAX_WINDOW || !(window & 1u) || order >= window)
        return FG_ERR_ARG;
    if (!mem || mem_bytes < SG_FILTER_MEM_BYTES(window) || ((uintptr_t)mem & 3u))
        return FG_ERR_SIZE;
    half = window / 2;
    centre = (float *)mem;
    edges = centre + window;
    if (sg_coeffs_f64(window, order, half, c) != FG_OK)
        return FG_ERR_ARG;
    for (i = 0; i < window; i++)
        centre[i] = (float)c[i];
    for (r = 0; r < half; r++) {                 /* left edge: outputs 0..half-1 */
        sg_coeffs_f64(window, order, r, c);
        for (i = 0; i < window; i++)
            edges[r * window + i] = (float)c[i];
    }
    for (r = 0; r < half; r++) {                 /* right edge: window positions half+1..window-1 */
        sg_coeffs_f64(window, order, half + 1 + r, c);
        for (i = 0; i < window; i++)
            edges[(half + r) * window + i] = (float)c[i];
    }
    s->window = window;
    s->order = order;
    s->half = half;
    s->centre = centre;
    s->edges = edges;
    return FG_OK;
}

static inline void put(fg_cf32 *y, uint32_t n, float re, float im)
{
    y[n].re = re;
    y[n].im = im;
}

static inline void dot(const float *c, const fg_cf32 *x, uint32_t w, float *re, float *im)
{
    float ar = 0.0f, ai = 0.0f;
    uint32_t k;
    for (k = 0; k < w; k++) {
        ar += c[k] * x[k].re;
        ai += c[k] * x[k].im;
    }
    *re = ar;
    *im = ai;
}

void sg_filter_cf32(const sg_filter_instance_f32 *s, const fg_cf32 *x, fg_cf32 *y, uint32_t n)
{
    uint32_t i;
    float re, im;
    if (s->window == 0) {
        for (i = 0; i < n; i++)
            put(y, i, x[i].re, x[i].im);
        return;
    }
    {
        const uint32_t w = s->window, h = s->half;
        for (i = 0; i < h; i++) {
            dot(s->edges + i * w, x, w, &re, &im);
            put(y, i, re, im);
        }
        for (i = h; i + h < n; i++) {
            dot(s->centre, x + i - h, w, &re, &im);
            put(y, i, re, im);
        }
        for (i = 0; i < h; i++) {
            dot(s->edges + (h + i) * w, x + n - w, w, &re, &im);
            put(y, n - h + i, re, im);
        }
    }
}
