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
    float *w;
    uint32_t n, i;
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
    p += FFT_CF32_MEM_BYTES(n);
    /* FFT_CF32_MEM_BYTES(n) is a multiple of 4 for every power of two n >= 2: p stays aligned */
    st = sg_filter_init_f32(&s->sg, cfg->sg_window, cfg->sg_order, p, SG_FILTER_MEM_BYTES(cfg->sg_window));
    if (st != FG_OK)
        return st;
    p += SG_FILTER_MEM_BYTES(cfg->sg_window);
    w = (float *)p;
    for (i = 0; i < n; i++)
        w[i] = cfg->window == RANGEPROC_WINDOW_HANN
                   ? (float)(0.5 - 0.5 * cos(2.0 * M_PI * (double)i / (double)n))
                   : 1.0f;
    s->window = w;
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

fg_status rangeproc_add_chirp(const rangeproc_instance *s, rangeproc_frame *f, uint32_t chirp,
                              const int16_t *samples, fg_iq_order order)
{
    const uint32_t n = s->cfg.num_samples, tx = s->cfg.num_tx, rx = s->cfg.num_rx;
    const uint32_t slot = chirp % tx, first_loop = chirp < tx;
    const int io = order == FG_IQ_Q_FIRST ? 1 : 0;   /* index of I within a sample's two words */
    uint32_t r, k;
    if (!samples || chirp >= tx * s->cfg.num_loops || chirp != f->chirps)
        return FG_ERR_STATE;   /* chirps must come in frame order */
    for (r = 0; r < rx; r++) {
        const int16_t *in = samples + (size_t)r * n * 2u;
        int32_t *acc = f->acc + ((size_t)slot * rx + r) * n * 2u;
        int32_t lo = 0, hi = 0;
        for (k = 0; k < n; k++) {
            const int32_t i_ = in[2 * k + io], q_ = in[2 * k + 1 - io];
            lo = i_ < lo ? i_ : lo;
            lo = q_ < lo ? q_ : lo;
            hi = i_ > hi ? i_ : hi;
            hi = q_ > hi ? q_ : hi;
            if (first_loop) {
                acc[2 * k] = i_;
                acc[2 * k + 1] = q_;
            } else {
                acc[2 * k] += i_;
                acc[2 * k + 1] += q_;
            }
        }
        if (hi >= RANGEPROC_ADC_FULL_SCALE || lo <= -RANGEPROC_ADC_FULL_SCALE)
            f->sat_mask |= 1u << (slot * rx + r);
    }
    f->chirps++;
    return FG_OK;
}

fg_status rangeproc_process_cf32(const rangeproc_instance *s, const rangeproc_frame *f, void *work,
                                 size_t work_bytes, fg_cf32 *out, uint32_t *sat_mask)
{
    const rangeproc_config *c = &s->cfg;
    const uint32_t n = c->num_samples, nch = c->num_tx * c->num_rx;
    fg_cf32 *x = (fg_cf32 *)work, *y = x + n;
    uint32_t ch, k;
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
            x[k].re = (float)acc[2 * k] - mr;
            x[k].im = (float)acc[2 * k + 1] - mi;
        }
        /* S-G, window and the FFT's input permutation in one pass, then the butterflies */
        sg_filter_cf32(&s->sg, x, y, n, s->window, s->fft.bitrev);
        fft_cf32_bitrev_input(&s->fft, y);
        {
            const fg_cf32 g = c->gains[ch];
            fg_cf32 *o = out + (size_t)ch * c->num_bins;
            for (k = 0; k < c->num_bins; k++) {
                const fg_cf32 v = y[c->first_bin + k];
                o[k].re = v.re * g.re - v.im * g.im;
                o[k].im = v.re * g.im + v.im * g.re;
            }
        }
    }
    if (sat_mask)
        *sat_mask = f->sat_mask;
    return FG_OK;
}
