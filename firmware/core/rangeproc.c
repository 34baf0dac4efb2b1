#include "rangeproc.h"

#include <math.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

fg_status rangeproc_init_cf32(rangeproc_instance *s, const rangeproc_config *cfg, void *tables,
                              size_t table_bytes)
{
    uint8_t *p = (uint8_t *)tables;
    fg_cf32 *resp;
    uint32_t n, j, k;
    fg_status st;
    if (!s || !cfg || !tables)
        return FG_ERR_ARG;
    memset(s, 0, sizeof *s);
    n = cfg->num_samples;
    if (n < RANGEPROC_MIN_N || n > RANGEPROC_MAX_N || (n & (n - 1)))
        return FG_ERR_ARG;
    if (cfg->num_tx < 1 || cfg->num_tx > RANGEPROC_MAX_TX || cfg->num_rx < 1 || cfg->num_rx > RANGEPROC_MAX_RX
        || cfg->num_loops < 1)
        return FG_ERR_ARG;
    if (cfg->num_bins < 1 || cfg->num_bins > RANGEPROC_MAX_BINS || cfg->first_bin + cfg->num_bins > n)
        return FG_ERR_ARG;
    if (cfg->sg_window > n || cfg->window > RANGEPROC_WINDOW_HANN)
        return FG_ERR_ARG;
    if (table_bytes < RANGEPROC_TABLE_BYTES(n, cfg->sg_window) || ((uintptr_t)tables & 3u))
        return FG_ERR_SIZE;
    st = fft_init_cf32(&s->fft, n, p, FFT_CF32_MEM_BYTES(n));
    if (st != FG_OK)
        return st;
    /* FFT_CF32_MEM_BYTES(n) is a multiple of 4 for every power of two n >= 2: p stays aligned */
    p += FFT_CF32_MEM_BYTES(n);
    st = sg_filter_init_f32(&s->sg, cfg->sg_window, cfg->sg_order, p, SG_FILTER_MEM_BYTES(cfg->sg_window));
    if (st != FG_OK)
        return st;
    p += SG_FILTER_MEM_BYTES(cfg->sg_window);
    /* H[m] = sum_k c_k e^(+j 2 pi m (k - h) / N) at the bins the gate and the window need */
    resp = (fg_cf32 *)p;
    for (j = 0; j < cfg->num_bins + 2; j++) {
        const uint32_t m = (cfg->first_bin + n - 1u + j) % n;
        double re = 1.0, im = 0.0;
        if (s->sg.window) {
            re = 0.0;
            for (k = 0; k < s->sg.window; k++) {
                const double a = 2.0 * M_PI * (double)m * ((double)k - (double)s->sg.half) / (double)n;
                re += (double)s->sg.centre[k] * cos(a);
                im += (double)s->sg.centre[k] * sin(a);
            }
        }
        resp[j].re = (float)re;
        resp[j].im = (float)im;
    }
    s->sg_response = resp;
    s->cfg = *cfg;
    return FG_OK;
}

fg_status rangeproc_frame_init(const rangeproc_instance *s, rangeproc_frame *f, void *mem, size_t mem_bytes)
{
    if (!s || !f || !mem)
        return FG_ERR_ARG;
    if (mem_bytes < RANGEPROC_FRAME_BYTES(s->cfg.num_samples, s->cfg.num_tx, s->cfg.num_rx)
        || ((uintptr_t)mem & 3u))
        return FG_ERR_SIZE;
    f->acc = (int32_t *)mem;
    f->acc_bytes = RANGEPROC_FRAME_BYTES(s->cfg.num_samples, s->cfg.num_tx, s->cfg.num_rx);
    rangeproc_frame_reset(f);
    return FG_OK;
}

void rangeproc_frame_reset(rangeproc_frame *f)
{
    f->chirps = 0;
    f->sat_mask = 0;
}

/* A sample component on (or past) the int16 rails: |v| >= 32767, i.e. v + 32766 outside [0, 65532]. */
#define RAIL(v) ((uint32_t)((v) + (RANGEPROC_ADC_FULL_SCALE - 1)) > 2u * (RANGEPROC_ADC_FULL_SCALE - 1))

fg_status rangeproc_add_chirp(const rangeproc_instance *s, rangeproc_frame *f, uint32_t chirp,
                              const int16_t *samples, fg_iq_order order)
{
    const uint32_t n = s->cfg.num_samples, tx = s->cfg.num_tx, rx = s->cfg.num_rx;
    const uint32_t slot = chirp % tx;
    const int io = order == FG_IQ_Q_FIRST ? 1 : 0;   /* index of I within a sample's two words */
    uint32_t r, k;
    if (!samples || chirp >= tx * s->cfg.num_loops || chirp != f->chirps)
        return FG_ERR_STATE;   /* chirps must come in frame order */
    for (r = 0; r < rx; r++) {
        const int16_t *in_i = samples + (size_t)r * n * 2u + io, *in_q = samples + (size_t)r * n * 2u + (1 - io);
        int32_t *acc = f->acc + ((size_t)slot * rx + r) * n * 2u;
        uint32_t rail = 0;
        if (chirp < tx) {          /* the first loop of the frame sets the accumulators */
            for (k = 0; k < n; k++) {
                const int32_t i_ = in_i[2 * k], q_ = in_q[2 * k];
                rail |= RAIL(i_) | RAIL(q_);
                acc[2 * k] = i_;
                acc[2 * k + 1] = q_;
            }
        } else {
            for (k = 0; k < n; k++) {
                const int32_t i_ = in_i[2 * k], q_ = in_q[2 * k];
                rail |= RAIL(i_) | RAIL(q_);
                acc[2 * k] += i_;
                acc[2 * k + 1] += q_;
            }
        }
        if (rail)
            f->sat_mask |= 1u << (slot * rx + r);
    }
    f->chirps++;
    return FG_OK;
}

/* e^(-j 2 pi k / N) for any k, from the FFT's half-circle table */
static inline fg_cf32 twiddle(const fft_instance_cf32 *f, uint32_t k)
{
    const uint32_t half = f->n / 2u;
    fg_cf32 w;
    k &= f->n - 1u;
    if (k < half)
        return f->twiddle[k];
    w = f->twiddle[k - half];
    w.re = -w.re;
    w.im = -w.im;
    return w;
}

fg_status rangeproc_process_cf32(const rangeproc_instance *s, const rangeproc_frame *f, void *work,
                                 size_t work_bytes, fg_cf32 *out, uint32_t *sat_mask)
{
    const rangeproc_config *c = &s->cfg;
    const uint32_t n = c->num_samples, nch = c->num_tx * c->num_rx, w = s->sg.window, h = s->sg.half;
    const uint32_t nb = c->num_bins;
    fg_cf32 *y = (fg_cf32 *)work;        /* [N] the FFT, bit-reversed input order */
    fg_cf32 *edge = y + n;                /* [2W] first W and last W DC-removed samples */
    fg_cf32 *corr = edge + 2u * SG_MAX_WINDOW;   /* [2h] S-G edge correction e[n] */
    fg_cf32 *z = corr + SG_MAX_WINDOW;    /* [M + 2] S-G output spectrum around the gate */
    const uint16_t *br = s->fft.bitrev;
    uint32_t ch, k, j;
    if (!work || !out || work_bytes < RANGEPROC_WORK_BYTES(n) || ((uintptr_t)work & 3u))
        return FG_ERR_SIZE;
    if (f->chirps != c->num_tx * c->num_loops)
        return FG_ERR_STATE;
    for (ch = 0; ch < nch; ch++) {
        const int32_t *acc = f->acc + (size_t)ch * n * 2u;
        int64_t sr = 0, si = 0;
        float mr, mi;
        for (k = 0; k < n; k++) {
            sr += acc[2 * k];
            si += acc[2 * k + 1];
        }
        /* the mean of exact integer sums: one rounding */
        mr = (float)((double)sr / (double)n);
        mi = (float)((double)si / (double)n);
        for (k = 0; k < n; k++) {
            fg_cf32 *d = &y[br[k]];
            d->re = (float)acc[2 * k] - mr;
            d->im = (float)acc[2 * k + 1] - mi;
        }
        if (w) {
            /* e[n] = S-G output - circular convolution output, at the 2h edge samples */
            for (k = 0; k < w; k++) {
                edge[k] = y[br[k]];
                edge[w + k] = y[br[n - w + k]];
            }
            for (j = 0; j < 2u * h; j++) {
                const uint32_t pos = j < h ? j : n - 2u * h + j;      /* output sample index */
                const float *row = s->sg.edges + (size_t)j * w;
                const fg_cf32 *src = j < h ? edge : edge + w;          /* x[0..W) or x[N-W..N) */
                float er = 0.0f, ei = 0.0f;
                for (k = 0; k < w; k++) {
                    er += row[k] * src[k].re;
                    ei += row[k] * src[k].im;
                }
                for (k = 0; k < w; k++) {   /* minus sum_k c_k x[(pos - h + k) mod N] */
                    const uint32_t idx = (pos + n - h + k) & (n - 1u);
                    const fg_cf32 x = idx < w ? edge[idx] : edge[w + idx - (n - w)];
                    er -= s->sg.centre[k] * x.re;
                    ei -= s->sg.centre[k] * x.im;
                }
                corr[j].re = er;
                corr[j].im = ei;
            }
        }
        fft_cf32_bitrev_input(&s->fft, y);
        /* the S-G output's spectrum at m = b0 - 1 .. b0 + M: H[m] X[m] + E[m] */
        for (j = 0; j < nb + 2u; j++) {
            const uint32_t m = (c->first_bin + n - 1u + j) & (n - 1u);
            const fg_cf32 x = y[m];
            if (w) {
                const fg_cf32 hm = s->sg_response[j];
                float er = x.re * hm.re - x.im * hm.im, ei = x.re * hm.im + x.im * hm.re;
                for (k = 0; k < 2u * h; k++) {
                    const uint32_t pos = k < h ? k : n - 2u * h + k;
                    const fg_cf32 t = twiddle(&s->fft, m * pos);
                    er += corr[k].re * t.re - corr[k].im * t.im;
                    ei += corr[k].re * t.im + corr[k].im * t.re;
                }
                z[j].re = er;
                z[j].im = ei;
            } else {
                z[j] = x;
            }
        }
        {
            const fg_cf32 g = c->gains[ch];
            fg_cf32 *o = out + (size_t)ch * nb;
            for (k = 0; k < nb; k++) {
                fg_cf32 v = z[k + 1u];
                if (c->window == RANGEPROC_WINDOW_HANN) {   /* periodic Hann: 1/2, -1/4, -1/4 */
                    v.re = 0.5f * v.re - 0.25f * (z[k].re + z[k + 2u].re);
                    v.im = 0.5f * v.im - 0.25f * (z[k].im + z[k + 2u].im);
                }
                o[k].re = v.re * g.re - v.im * g.im;
                o[k].im = v.re * g.im + v.im * g.re;
            }
        }
    }
    if (sat_mask)
        *sat_mask = f->sat_mask;
    return FG_OK;
}
