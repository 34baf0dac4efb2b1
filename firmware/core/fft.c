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

/* One radix-2 stage of span ``half`` (butterflies between x[i] and x[i + half], twiddle W_(2 half)^j). */
static void stage2(const fft_instance_cf32 *s, fg_cf32 *x, uint32_t half)
{
    const uint32_t n = s->n, step = n / (2u * half);
    uint32_t i, j;
    for (j = 0; j < half; j++) {
        const float wr = s->twiddle[j * step].re, wi = s->twiddle[j * step].im;
        for (i = j; i < n; i += 2u * half) {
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

/* Two radix-2 stages in one pass (spans L and 2L): the same butterflies and rounding as two stage2()
 * calls, half the loads and stores. For a, b, c, d = x[i], x[i+L], x[i+2L], x[i+3L]:
 *   stage L:   a +- w1 b,  c +- w1 d           w1 = W_(2L)^j
 *   stage 2L:  a' +- w2 c',  b' +- (-j w2) d'   w2 = W_(4L)^j  (W_(4L)^(j+L) = -j W_(4L)^j) */
static void stage22(const fft_instance_cf32 *s, fg_cf32 *x, uint32_t l)
{
    const uint32_t n = s->n, step1 = n / (2u * l), step2 = n / (4u * l);
    uint32_t i, j;
    for (j = 0; j < l; j++) {
        const float w1r = s->twiddle[j * step1].re, w1i = s->twiddle[j * step1].im;
        const float w2r = s->twiddle[j * step2].re, w2i = s->twiddle[j * step2].im;
        for (i = j; i < n; i += 4u * l) {
            fg_cf32 *pa = &x[i], *pb = pa + l, *pc = pb + l, *pd = pc + l;
            const float br = pb->re * w1r - pb->im * w1i, bi = pb->re * w1i + pb->im * w1r;
            const float dr = pd->re * w1r - pd->im * w1i, di = pd->re * w1i + pd->im * w1r;
            const float a1r = pa->re + br, a1i = pa->im + bi, b1r = pa->re - br, b1i = pa->im - bi;
            const float c1r = pc->re + dr, c1i = pc->im + di, d1r = pc->re - dr, d1i = pc->im - di;
            /* w2 c1 and (w2 d1) * (-j) */
            const float cr = c1r * w2r - c1i * w2i, ci = c1r * w2i + c1i * w2r;
            const float er = d1r * w2r - d1i * w2i, ei = d1r * w2i + d1i * w2r;   /* w2 d1; -j (er, ei) = (ei, -er) */
            pa->re = a1r + cr;
            pa->im = a1i + ci;
            pc->re = a1r - cr;
            pc->im = a1i - ci;
            pb->re = b1r + ei;
            pb->im = b1i - er;
            pd->re = b1r - ei;
            pd->im = b1i + er;
        }
    }
}

void fft_cf32_bitrev_input(const fft_instance_cf32 *s, fg_cf32 *x)
{
    const uint32_t n = s->n;
    uint32_t half, i;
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
    for (; 4u * half <= n; half <<= 2)
        stage22(s, x, half);
    if (half < n)
        stage2(s, x, half);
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
