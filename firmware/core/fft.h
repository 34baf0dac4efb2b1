/* N-point complex float FFT, radix-2 decimation in time, in place.
 *
 * Sign convention (docs/design.md §3, NumPy's): X[m] = sum_n x[n] e^(-j 2 pi m n / N), no scaling.
 * N is a power of two, 2..FFT_CF32_MAX_N. The caller owns the twiddle and bit-reversal tables:
 * fft_init_cf32() writes them into ``mem`` of at least FFT_CF32_MEM_BYTES(n) bytes (4-byte
 * aligned); the instance only points into it, so ``mem`` must outlive the instance. */
#ifndef FFT_H
#define FFT_H

#include "fg_types.h"

#define FFT_CF32_MAX_N 4096u
/** Bytes of caller memory fft_init_cf32() needs for an n-point transform. */
#define FFT_CF32_MEM_BYTES(n) ((size_t)(n) / 2u * sizeof(fg_cf32) + (size_t)(n) * sizeof(uint16_t))

typedef struct {
    uint32_t n;
    uint32_t log2n;
    const fg_cf32 *twiddle;     /**< n/2 entries, W^k = e^(-j 2 pi k / n) */
    const uint16_t *bitrev;     /**< n entries, bit-reversed index of k */
} fft_instance_cf32;

fg_status fft_init_cf32(fft_instance_cf32 *s, uint32_t n, void *mem, size_t mem_bytes);

/** Forward transform of ``data`` (n values) in place. */
void fft_cf32(const fft_instance_cf32 *s, fg_cf32 *data);

/** The butterflies alone, on data already in bit-reversed order (rangeproc writes its windowed
 *  samples straight into bit-reversed positions and skips the permutation pass). */
void fft_cf32_bitrev_input(const fft_instance_cf32 *s, fg_cf32 *data);

#endif /* FFT_H */
