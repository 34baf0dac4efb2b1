/* Where the IWR6843's ADC buffer holds each RX channel's samples (SDK-free arithmetic, tested on the
 * host): non-interleaved mode (adcbufCfg ChanInterleave 1), complex 16-bit samples of 4 bytes,
 * ``chirp_threshold`` chirps per ping/pong half, each RX channel's block starting on a 16-byte boundary
 * (the ADCBUF channel address granularity). Within a channel: chirp after chirp, sample after sample;
 * within a sample: the two int16 words in adcbufCfg SampleSwap order (1: Q in the low half-word). */
#ifndef ADCBUF_LAYOUT_H
#define ADCBUF_LAYOUT_H

#include "fg_types.h"

#define ADCBUF_CHAN_ALIGN 16u
#define ADCBUF_MAX_RX 4u

typedef struct {
    uint32_t num_samples;
    uint32_t num_rx;
    uint32_t chirp_threshold;
    uint32_t chan_offset[ADCBUF_MAX_RX];   /**< byte offset of each RX channel's block */
    uint32_t bytes;                        /**< bytes of one ping (or pong) half */
} adcbuf_layout;

fg_status adcbuf_layout_init(adcbuf_layout *l, uint32_t num_samples, uint32_t num_rx, uint32_t chirp_threshold,
                             uint32_t half_bytes);

/** Copy chirp ``k`` (0 .. chirp_threshold-1) of a buffer half into ``out`` (num_rx x num_samples
 *  complex int16, RX-major: what fg_app_adc_chirp takes). Words keep the buffer's order. */
void adcbuf_gather_chirp(const adcbuf_layout *l, const volatile uint8_t *half, uint32_t k, int16_t *out);

#endif /* ADCBUF_LAYOUT_H */
