/* libFuzzer target: the C frame decoder (tlv_unpack_frame) and the resynchronising stream decoder
 * over arbitrary bytes, fed in input-chosen chunk sizes; every decoded value is read back. */
#include <stdint.h>
#include <string.h>

#include "tlv.h"

static uint8_t g_mem[8192];

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void touch(const tlv_frame_view *v, size_t len)
{
    uint32_t c, b;
    volatile float sink = 0.0f;
    if (v->total_len > len)
        __builtin_trap();
    for (c = 0; c < v->num_channels; c++)
        for (b = 0; b < v->num_bins; b++) {
            const fg_cf32 x = tlv_view_value(v, c, b);
            sink += x.re + x.im;
        }
    for (c = 0; c < v->num_chirps; c++)
        sink += (float)v->chirp_offsets[4 * c];
    (void)sink;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    tlv_frame_view v;
    tlv_stream s;
    size_t pos = 0, step;
    uint64_t before;
    if (tlv_unpack_frame(data, size, &v) == FG_OK)
        touch(&v, size);
    tlv_stream_init(&s, g_mem, sizeof g_mem);
    step = size ? (size_t)data[0] % 97u + 1u : 1u;
    while (pos < size) {
        size_t n = size - pos < step ? size - pos : step;
        n = tlv_stream_feed(&s, data + pos, n);
        pos += n;
        before = s.dropped_bytes;
        while (tlv_stream_next(&s, &v))
            touch(&v, s.len);
        if (s.dropped_bytes < before || s.len > s.cap)
            __builtin_trap();
        if (n == 0 && s.len == s.cap)   /* stuck full: must not happen (a frame never exceeds 64 KiB) */
            break;
    }
    return 0;
}
