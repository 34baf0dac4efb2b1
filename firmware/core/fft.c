#include "fft.h"

#include <math.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

fg_status fft_init_cf32(fft_instance_cf32 *s, uint32_t n, void *mem, size_t mem_bytes)
{
    fg_cf32 *tw;
    uint16_t *br;
    uint32_t k, log2n = 0;
    if (!s || !mem)
        return FG_ERR_ARG;
    if (n < 2 || n > FFT_CF32_MAX_N || (n & (n - 1)))
        return FG_ERR_ARG;
    if (mem_bytes < FFT_CF32_MEM_BYTES(n) || ((uintptr_t)mem & 3u))
        return FG_ERR_SIZE;
    while ((1u << log2n) < n)
        log2n++;
    tw = (fg_cf32 *)mem;
    br = (uint16_t *)(tw + n / 2);
    for (k = 0; k < n / 2; k++) {
        /* exact values on the axes so that trivial twiddles stay trivial */
        if (k == 0) {
            tw[k].re = 1.0f;
            tw[k].im = 0.0f;
        } else if (4 * k == n) {
            tw[k].re = 0.0f;
            tw[k].im = -1.0f;
        } else {
            double a = 2.0 * M_PI * (double)k / (double)n;
            tw[k].re = (float)cos(a);
            tw[k].im = (float)-sin(a);
        }
    }
    for (k = 0; k < n; k++) {
        uint32_t r = 0, v = k, b;
        for (b = 0; b < log2n; b++) {
            r = (r << 1) | (v & 1u);
            v >>= 1;
        }
        br[k] = (uint16_t)r;
    }
    s->n = n;
    s->log2n = log2n;
    s->twiddle = tw;
    s->bitrev = br;
    return FG_OK;
}

void fft_cf32_bitrev_input(const fft_instance_cf32 *s, fg_cf32 *x)
{
    const uint32_t n = s->n;
    uint32_t half, i, j;
    /* stages 1 and 2 together (twiddles 1 and -j): a radix-4 pass without multiplies */
    if (n >= 4) {
        for (i = 0; i < n; i += 4) {
            float ar = x[i].re + x[i + 1].re, ai = x[i].im + x[i + 1].im;
            float br = x[i].re - x[i + 1].re, bi = x[i].im - x[i + 1].im;
            float cr = x[i + 2].re + x[i + 3].re, ci = x[i + 2].im + x[i + 3].im;
            float dr = x[i + 2].re - x[i + 3].re, di = x[i + 2].im - x[i + 3].im;
            x[i].re = ar + cr;
            x[i].im = ai + ci;
            x[i + 2].re = ar - cr;
            x[i + 2].im = ai - ci;
            /* b + (-j) d and b - (-j) d */
            x[i + 1].re = br + di;
            x[i + 1].im = bi - dr;
            x[i + 3].re = br - di;
            x[i + 3].im = bi + dr;
        }
        half = 4;
    } else {
        half = 1;
    }
    for (; half < n; half <<= 1) {
        const uint32_t step = n / (2 * half);
        for (j = 0; j < half; j++) {
            const float wr = s->twiddle[j * step].re, wi = s->twiddle[j * step].im;
            for (i = j; i < n; i += 2 * half) {
                fg_cf32 *a = &x[i], *b = &x[i + half];
                const float tr = b->re * wr - b->im * wi;
                const float ti = b->re * wi + b->im * wr;
                b->re = a->re - tr;
                b->im = a->im - ti;
                a->re = a->re + tr;
                a->im = a->im + ti;
            }
        }
    }
}

void fft_cf32(const fft_instance_cf32 *s, fg_cf32 *x)
{
    uint32_t k;
    for (k = 0; k < s->n; k++) {
        const uint32_t r = s->bitrev[k];
        if (r > k) {
            const fg_cf32 t = x[k];
            x[k] = x[r];
            x[r] = t;
        }
    }
    fft_cf32_bitrev_input(s, x);
}
