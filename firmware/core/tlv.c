#include "tlv.h"

#include <math.h>
#include <string.h>

const uint8_t tlv_magic[TLV_MAGIC_BYTES] = {0x02, 0x01, 0x04, 0x03, 0x06, 0x05, 0x08, 0x07};

static void put16(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static uint32_t get16(const uint8_t *p) { return (uint32_t)p[0] | ((uint32_t)p[1] << 8); }

static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* CRC-32 (zlib's) four bits at a time: k_crc_nibble[n] is the CRC register after shifting the 4-bit value n
 * through the reflected polynomial 0xEDB88320, so two look-ups advance one byte (64 bytes of table, about
 * a quarter of the bitwise loop's work). */
static const uint32_t k_crc_nibble[16] = {
    0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u, 0x4DB26158u, 0x5005713Cu,
    0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu, 0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu};

uint32_t tlv_crc32(uint32_t crc, const uint8_t *p, size_t n)
{
    uint32_t c = ~crc;
    size_t i;
    for (i = 0; i < n; i++) {
        c ^= p[i];
        c = (c >> 4) ^ k_crc_nibble[c & 15u];
        c = (c >> 4) ^ k_crc_nibble[c & 15u];
    }
    return ~c;
}

uint32_t tlv_frame_crc(const uint8_t *buf, size_t total, size_t value_at)
{
    const size_t after = value_at + TLV_CRC_BYTES;
    return tlv_crc32(tlv_crc32(0, buf, value_at), buf + after, total - after);
}

int tlv_block_exponent(const fg_cf32 *v, size_t count)
{
    float peak = 0.0f;
    size_t i;
    int e, x;
    for (i = 0; i < count; i++) {
        const float a = fabsf(v[i].re), b = fabsf(v[i].im);
        peak = a > peak ? a : peak;
        peak = b > peak ? b : peak;
    }
    if (!(peak > 0.0f))
        return 0;
    /* smallest e with peak <= 32767 * 2^e; ldexp of 32767 is exact, so the comparisons are exact */
    (void)frexp((double)peak, &x);
    e = x - 15;
    while (e > -200 && (double)peak <= ldexp(32767.0, e - 1))
        e--;
    while ((double)peak > ldexp(32767.0, e))
        e++;
    /* (fusegrasp.wire bumps e while the rounded peak exceeds 32767; with peak * 2^-e <= 32767 it never
     * does, so there is nothing more to do) */
    if (e < TLV_BLOCK_EXPONENT_MIN)
        e = TLV_BLOCK_EXPONENT_MIN;
    if (e > TLV_BLOCK_EXPONENT_MAX)
        e = TLV_BLOCK_EXPONENT_MAX;
    return e;
}

/* v * 2^-e in float (exact: a power-of-two scale; ``scale`` = 2^-e, 0 when it is not a normal float),
 * rounded half away from zero in float as NumPy does it (np.sign(v) * np.floor(np.abs(v) + 0.5) on
 * float32), then clipped. For a >= 0, truncating a + 0.5 is its floor. */
static int16_t quant(float v, int e, float scale)
{
    const float s = scale != 0.0f ? v * scale : ldexpf(v, -e);
    const float a = (s < 0.0f ? -s : s) + 0.5f;
    int32_t q = a < 32768.0f ? (int32_t)a : 32768;
    if (s < 0.0f)
        q = -q;
    if (q > 32767)
        q = 32767;
    return (int16_t)q;
}

fg_status tlv_pack_frame(const tlv_frame_info *fi, uint8_t *out, size_t cap, size_t *written)
{
    size_t total, body, prof_len, tim_len, pos, i, count, crc_at;
    int e;
    if (!fi || !out || (!fi->profiles && fi->num_channels * fi->num_bins != 0)
        || (!fi->chirp_offsets && fi->num_chirps))
        return FG_ERR_ARG;
    if (fi->num_channels > 255 || fi->num_bins > 0xFFFF || fi->first_bin > 0xFFFF || fi->num_chirps > 0xFFFF)
        return FG_ERR_ARG;
    count = (size_t)fi->num_channels * fi->num_bins;
    prof_len = TLV_PROFILES_FIXED_BYTES + 4u * count;
    tim_len = TLV_TIMING_FIXED_BYTES + 4u * (size_t)fi->num_chirps;
    body = TLV_HEADER_BYTES + TLV_TL_BYTES + prof_len + TLV_TL_BYTES + tim_len + TLV_TL_BYTES + TLV_CRC_BYTES;
    total = (body + TLV_ALIGN - 1u) / TLV_ALIGN * TLV_ALIGN;
    if (total > cap)
        return FG_ERR_SIZE;
    e = tlv_block_exponent(fi->profiles, count);
    memcpy(out, tlv_magic, TLV_MAGIC_BYTES);
    put32(out + 8, fi->version);
    put32(out + 12, (uint32_t)total);
    put32(out + 16, TLV_PLATFORM_XWR6843);
    put32(out + 20, fi->frame_number);
    put32(out + 24, (uint32_t)fi->frame_start_ticks);
    put32(out + 28, 0);
    put32(out + 32, 3);
    put32(out + 36, fi->subframe_number);
    pos = TLV_HEADER_BYTES;
    put32(out + pos, TLV_TYPE_GATED_PROFILES);
    put32(out + pos + 4, (uint32_t)prof_len);
    pos += TLV_TL_BYTES;
    put16(out + pos, fi->first_bin);
    put16(out + pos + 2, fi->num_bins);
    out[pos + 4] = (uint8_t)fi->num_channels;
    out[pos + 5] = (uint8_t)(int8_t)e;
    out[pos + 6] = (uint8_t)fi->saturation_mask;
    out[pos + 7] = 0;
    pos += TLV_PROFILES_FIXED_BYTES;
    {
        const float scale = (e > -126 && e < 126) ? ldexpf(1.0f, -e) : 0.0f;
        for (i = 0; i < count; i++) {
            put16(out + pos, (uint16_t)quant(fi->profiles[i].re, e, scale));
            put16(out + pos + 2, (uint16_t)quant(fi->profiles[i].im, e, scale));
            pos += 4;
        }
    }
    put32(out + pos, TLV_TYPE_TIMING);
    put32(out + pos + 4, (uint32_t)tim_len);
    pos += TLV_TL_BYTES;
    put32(out + pos, (uint32_t)fi->frame_start_ticks);
    put32(out + pos + 4, (uint32_t)(fi->frame_start_ticks >> 32));
    put32(out + pos + 8, fi->tick_rate_hz);
    put16(out + pos + 12, fi->num_chirps);
    put16(out + pos + 14, 0);
    pos += TLV_TIMING_FIXED_BYTES;
    for (i = 0; i < fi->num_chirps; i++, pos += 4)
        put32(out + pos, fi->chirp_offsets[i]);
    put32(out + pos, TLV_TYPE_CRC);
    put32(out + pos + 4, TLV_CRC_BYTES);
    crc_at = pos + TLV_TL_BYTES;
    memset(out + crc_at, 0, total - crc_at);
    put32(out + crc_at, tlv_frame_crc(out, total, crc_at));
    if (written)
        *written = total;
    return FG_OK;
}

fg_status tlv_unpack_frame(const uint8_t *buf, size_t len, tlv_frame_view *v)
{
    size_t pos, end, crc_at = 0;
    uint32_t i;
    if (!buf || !v)
        return FG_ERR_ARG;
    memset(v, 0, sizeof *v);
    if (len < TLV_HEADER_BYTES)
        return FG_ERR_SIZE;
    if (memcmp(buf, tlv_magic, TLV_MAGIC_BYTES) != 0)
        return FG_ERR_FORMAT;
    v->version = get32(buf + 8);
    v->total_len = get32(buf + 12);
    v->platform = get32(buf + 16);
    v->frame_number = get32(buf + 20);
    v->time_cpu_cycles = get32(buf + 24);
    v->num_detected = get32(buf + 28);
    v->num_tlvs = get32(buf + 32);
    v->subframe = get32(buf + 36);
    if (v->total_len < TLV_HEADER_BYTES || v->total_len > TLV_MAX_PACKET_BYTES || v->total_len % TLV_ALIGN)
        return FG_ERR_FORMAT;
    if (len < v->total_len)
        return FG_ERR_SIZE;
    if (v->platform != TLV_PLATFORM_XWR6843 || v->num_tlvs > TLV_MAX_TLVS)
        return FG_ERR_FORMAT;
    pos = TLV_HEADER_BYTES;
    end = v->total_len;
    for (i = 0; i < v->num_tlvs; i++) {
        uint32_t type, tlen;
        const uint8_t *p;
        if (pos + TLV_TL_BYTES > end)
            return FG_ERR_FORMAT;
        type = get32(buf + pos);
        tlen = get32(buf + pos + 4);
        pos += TLV_TL_BYTES;
        if (tlen > end - pos)
            return FG_ERR_FORMAT;
        p = buf + pos;
        pos += tlen;
        if (type == TLV_TYPE_GATED_PROFILES) {
            if (tlen < TLV_PROFILES_FIXED_BYTES)
                return FG_ERR_FORMAT;
            v->first_bin = get16(p);
            v->num_bins = get16(p + 2);
            v->num_channels = p[4];
            v->block_exponent = (int8_t)p[5];
            v->saturation_mask = p[6];
            v->flags = p[7];
            if ((size_t)tlen != TLV_PROFILES_FIXED_BYTES + 4u * (size_t)v->num_channels * v->num_bins
                || v->block_exponent < TLV_BLOCK_EXPONENT_MIN || v->block_exponent > TLV_BLOCK_EXPONENT_MAX)
                return FG_ERR_FORMAT;
            v->iq = p + TLV_PROFILES_FIXED_BYTES;
            v->has_profiles = 1;
        } else if (type == TLV_TYPE_TIMING) {
            if (tlen < TLV_TIMING_FIXED_BYTES)
                return FG_ERR_FORMAT;
            v->frame_start_ticks = (uint64_t)get32(p) | ((uint64_t)get32(p + 4) << 32);
            v->tick_rate_hz = get32(p + 8);
            v->num_chirps = get16(p + 12);
            if ((size_t)tlen != TLV_TIMING_FIXED_BYTES + 4u * (size_t)v->num_chirps)
                return FG_ERR_FORMAT;
            v->chirp_offsets = p + TLV_TIMING_FIXED_BYTES;
            v->has_timing = 1;
        } else if (type == TLV_TYPE_CRC) {
            if (tlen != TLV_CRC_BYTES || crc_at)
                return FG_ERR_FORMAT;
            crc_at = (size_t)(p - buf);
        } else {
            v->unknown_tlvs++;
        }
    }
    if (!crc_at || get32(buf + crc_at) != tlv_frame_crc(buf, end, crc_at))
        return FG_ERR_FORMAT;
    return v->has_profiles ? FG_OK : FG_ERR_FORMAT;
}

fg_cf32 tlv_view_value(const tlv_frame_view *v, uint32_t channel, uint32_t bin)
{
    fg_cf32 r = {0.0f, 0.0f};
    if (v->iq && channel < v->num_channels && bin < v->num_bins) {
        const uint8_t *p = v->iq + 4u * ((size_t)channel * v->num_bins + bin);
        r.re = ldexpf((float)(int16_t)get16(p), v->block_exponent);
        r.im = ldexpf((float)(int16_t)get16(p + 2), v->block_exponent);
    }
    return r;
}

/* ---------------------------------------------------------------- streaming decoder */

static size_t find_magic(const uint8_t *b, size_t from, size_t to)
{
    size_t i;
    for (i = from; i + TLV_MAGIC_BYTES <= to; i++)
        if (b[i] == tlv_magic[0] && memcmp(b + i, tlv_magic, TLV_MAGIC_BYTES) == 0)
            return i;
    return (size_t)-1;
}

static void drop(tlv_stream *s, size_t n, int counted)
{
    if (n > s->len)
        n = s->len;
    memmove(s->buf, s->buf + n, s->len - n);
    s->len -= n;
    if (counted)
        s->dropped_bytes += n;
}

void tlv_stream_init(tlv_stream *s, uint8_t *mem, size_t cap)
{
    memset(s, 0, sizeof *s);
    s->buf = mem;
    s->cap = cap;
}

size_t tlv_stream_feed(tlv_stream *s, const uint8_t *data, size_t n)
{
    size_t room = s->cap - s->len;
    if (n > room)
        n = room;
    memcpy(s->buf + s->len, data, n);
    s->len += n;
    return n;
}

int tlv_stream_next(tlv_stream *s, tlv_frame_view *view)
{
    if (s->pending) { /* the frame handed out by the previous call */
        drop(s, s->pending, 0);
        s->pending = 0;
    }
    memset(view, 0, sizeof *view);
    for (;;) {
        size_t idx = find_magic(s->buf, 0, s->len), nxt, total;
        fg_status st;
        if (idx == (size_t)-1) {
            if (s->len > TLV_MAGIC_BYTES - 1)
                drop(s, s->len - (TLV_MAGIC_BYTES - 1), 1);
            if (s->len == s->cap) /* cannot happen with cap >= 8, kept for safety */
                drop(s, s->len, 1);
            return 0;
        }
        if (idx)
            drop(s, idx, 1);
        if (s->len < TLV_HEADER_BYTES)
            return 0;
        total = get32(s->buf + 12);
        if (total < TLV_HEADER_BYTES || total > TLV_MAX_PACKET_BYTES) {
            s->corrupt++;
            drop(s, 1, 1);
            continue;
        }
        nxt = find_magic(s->buf, TLV_MAGIC_BYTES, total < s->len ? total : s->len);
        if (nxt != (size_t)-1) {
            s->corrupt++;
            drop(s, nxt, 1);
            continue;
        }
        if (s->len < total) {
            if (total > s->cap) { /* a frame larger than the buffer can never complete */
                s->corrupt++;
                drop(s, 1, 1);
                continue;
            }
            return 0;
        }
        st = tlv_unpack_frame(s->buf, total, view);
        if (st != FG_OK) {
            s->corrupt++;
            drop(s, 1, 1);
            memset(view, 0, sizeof *view);
            continue;
        }
        s->frames++;
        s->pending = total;
        return 1;
    }
}
