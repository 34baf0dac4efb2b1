#include "adcbuf_layout.h"

fg_status adcbuf_layout_init(adcbuf_layout *l, uint32_t num_samples, uint32_t num_rx, uint32_t chirp_threshold,
                             uint32_t half_bytes)
{
    uint32_t r, chan_bytes;
    if (!l || num_samples == 0 || num_rx == 0 || num_rx > ADCBUF_MAX_RX || chirp_threshold == 0)
        return FG_ERR_ARG;
    chan_bytes = num_samples * 4u * chirp_threshold;
    chan_bytes = (chan_bytes + ADCBUF_CHAN_ALIGN - 1u) / ADCBUF_CHAN_ALIGN * ADCBUF_CHAN_ALIGN;
    if ((uint64_t)chan_bytes * num_rx > half_bytes)
        return FG_ERR_SIZE;
    l->num_samples = num_samples;
    l->num_rx = num_rx;
    l->chirp_threshold = chirp_threshold;
    for (r = 0; r < ADCBUF_MAX_RX; r++)
        l->chan_offset[r] = r < num_rx ? r * chan_bytes : 0;
    l->bytes = chan_bytes * num_rx;
    return FG_OK;
}

void adcbuf_gather_chirp(const adcbuf_layout *l, const volatile uint8_t *half, uint32_t k, int16_t *out)
{
    uint32_t r, i;
    for (r = 0; r < l->num_rx; r++) {
        const volatile uint32_t *src =
            (const volatile uint32_t *)(half + l->chan_offset[r] + (size_t)k * l->num_samples * 4u);
        uint32_t *dst = (uint32_t *)(void *)(out + (size_t)r * l->num_samples * 2u);
        for (i = 0; i < l->num_samples; i++)
            dst[i] = src[i];   /* one 32-bit read per sample: the ADCBUF is word-addressed */
    }
}
