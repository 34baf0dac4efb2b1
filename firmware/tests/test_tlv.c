/* TLV packing against the shared wire vectors (tests/vectors/frame_*.txt -> .bin, byte for byte),
 * padding, the C decoder and its resynchronising stream. */
#include <math.h>
#include <string.h>

#include "fg_test.h"
#include "tlv.h"
#include "version.h"

#define MAXV (8 * 64)
static char g_txt[64000];
static uint8_t g_bin[4096], g_out[4096 + 4];
static fg_cf32 g_prof[MAXV];
static uint32_t g_off[64];

typedef struct {
    tlv_frame_info fi;
    unsigned long long ticks;
} vec_t;

static void put_le32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static char *next_line(char **p)
{
    char *l = *p;
    if (!*l)
        return NULL;
    while (**p && **p != '\n')
        (*p)++;
    if (**p)
        *(*p)++ = '\0';
    return l;
}

static int split(char *l, char **tok, int max)
{
    int n = 0;
    while (*l && n < max) {
        while (*l == ' ')
            l++;
        if (!*l)
            break;
        tok[n++] = l;
        while (*l && *l != ' ')
            l++;
        if (*l)
            *l++ = '\0';
    }
    return n;
}

static bool parse_u64(const char *s, unsigned long long *out)
{
    unsigned long long v = 0;
    if (!*s)
        return false;
    for (; *s; s++) {
        if (*s < '0' || *s > '9')
            return false;
        v = v * 10u + (unsigned)(*s - '0');
    }
    *out = v;
    return true;
}

/* frame_<name>.txt: "key value..." lines, then C*M lines "re im" */
static bool load_vector(const char *name, vec_t *v, long *bin_len)
{
    char path[256], file[64];
    char *p = g_txt, *l, *tok[70];
    long n;
    size_t idx = 0;
    fg_strbuf sb;
    memset(v, 0, sizeof *v);
    fg_sb_init(&sb, file, sizeof file);
    fg_sb_puts(&sb, "frame_");
    fg_sb_puts(&sb, name);
    fg_sb_puts(&sb, ".txt");
    n = tp_read_file(t_path(path, sizeof path, g_t->wire_dir, file), g_txt, sizeof g_txt - 1);
    if (n <= 0)
        return false;
    g_txt[n] = '\0';
    while ((l = next_line(&p)) != NULL) {
        int nt = split(l, tok, 70);
        unsigned long long u = 0;
        double re, im;
        if (nt == 0)
            continue;
        if (strcmp(tok[0], "frame_number") == 0 && parse_u64(tok[1], &u))
            v->fi.frame_number = (uint32_t)u;
        else if (strcmp(tok[0], "frame_start_ticks") == 0 && parse_u64(tok[1], &u))
            v->fi.frame_start_ticks = u;
        else if (strcmp(tok[0], "tick_rate_hz") == 0 && parse_u64(tok[1], &u))
            v->fi.tick_rate_hz = (uint32_t)u;
        else if (strcmp(tok[0], "chirp_offsets") == 0) {
            int k;
            parse_u64(tok[1], &u);
            v->fi.num_chirps = (uint32_t)u;
            for (k = 0; k < (int)u && k + 2 < nt; k++) {
                unsigned long long o = 0;
                parse_u64(tok[2 + k], &o);
                g_off[k] = (uint32_t)o;
            }
        } else if (strcmp(tok[0], "first_bin") == 0 && parse_u64(tok[1], &u))
            v->fi.first_bin = (uint32_t)u;
        else if (strcmp(tok[0], "saturation_mask") == 0 && parse_u64(tok[1], &u))
            v->fi.saturation_mask = (uint32_t)u;
        else if (strcmp(tok[0], "shape") == 0) {
            unsigned long long c = 0, m = 0;
            parse_u64(tok[1], &c);
            parse_u64(tok[2], &m);
            v->fi.num_channels = (uint32_t)c;
            v->fi.num_bins = (uint32_t)m;
        } else if (nt == 2 && fg_parse_double(tok[0], &re) && fg_parse_double(tok[1], &im) && idx < MAXV) {
            g_prof[idx].re = (float)re;   /* "%.9g" of a float32: parses back to the same float */
            g_prof[idx].im = (float)im;
            idx++;
        }
    }
    v->fi.version = FG_FIRMWARE_VERSION;
    v->fi.profiles = g_prof;
    v->fi.chirp_offsets = g_off;
    if (idx != (size_t)v->fi.num_channels * v->fi.num_bins)
        return false;
    fg_sb_reset(&sb);
    fg_sb_puts(&sb, "frame_");
    fg_sb_puts(&sb, name);
    fg_sb_puts(&sb, ".bin");
    *bin_len = tp_read_file(t_path(path, sizeof path, g_t->wire_dir, file), g_bin, sizeof g_bin);
    return *bin_len > 0;
}

static void vectors(void)
{
    static const char *names[] = {"basic", "max_gate", "small", "zeros"};
    size_t i;
    for (i = 0; i < FG_ARRAY_LEN(names); i++) {
        vec_t v;
        long bin_len = 0;
        size_t written = 0;
        tlv_frame_view view;
        bool ok = load_vector(names[i], &v, &bin_len);
        T_CHECK(ok);
        if (!ok)
            continue;
        memcpy(g_out + bin_len, &(uint32_t){T_GUARD}, 4);
        T_CHECK(tlv_pack_frame(&v.fi, g_out, (size_t)bin_len, &written) == FG_OK);
        T_EQ_INT(written, bin_len);
        T_EQ_INT(written, TLV_FRAME_BYTES(v.fi.num_channels, v.fi.num_bins, v.fi.num_chirps));
        T_CHECK(memcmp(g_out, g_bin, (size_t)bin_len) == 0);
        T_CHECK(memcmp(g_out + bin_len, &(uint32_t){T_GUARD}, 4) == 0);
        T_EQ_INT(written % 32, 0);
        T_CHECK(tlv_pack_frame(&v.fi, g_out, (size_t)bin_len - 1, &written) == FG_ERR_SIZE);
        /* decode what the Python encoder wrote */
        T_CHECK(tlv_unpack_frame(g_bin, (size_t)bin_len, &view) == FG_OK);
        T_EQ_INT(view.frame_number, v.fi.frame_number);
        T_CHECK(view.frame_start_ticks == v.fi.frame_start_ticks);
        T_EQ_INT(view.time_cpu_cycles, (uint32_t)v.fi.frame_start_ticks);
        T_EQ_INT(view.tick_rate_hz, v.fi.tick_rate_hz);
        T_EQ_INT(view.num_chirps, v.fi.num_chirps);
        T_EQ_INT(view.num_bins, v.fi.num_bins);
        T_EQ_INT(view.first_bin, v.fi.first_bin);
        T_EQ_INT(view.saturation_mask, v.fi.saturation_mask);
        T_EQ_INT(view.num_tlvs, 3);
        T_EQ_INT(view.version, FG_FIRMWARE_VERSION);
        {
            const fg_cf32 a = tlv_view_value(&view, 3, 2), b = g_prof[3 * v.fi.num_bins + 2];
            const float tol = (float)(1 << (view.block_exponent + 1 > 0 ? view.block_exponent + 1 : 0));
            T_CHECK(a.re - b.re <= tol && b.re - a.re <= tol);
        }
    }
}

static void block_exponent_rule(void)
{
    fg_cf32 v[2] = {{32767.0f, 0.0f}, {0.0f, -1.0f}};
    T_EQ_INT(tlv_block_exponent(v, 2), 0);
    v[0].re = 32767.25f;   /* > 32767: needs e = 1 */
    T_EQ_INT(tlv_block_exponent(v, 2), 1);
    v[0].re = 65534.0f;
    T_EQ_INT(tlv_block_exponent(v, 2), 1);
    v[0].re = 65534.5f;
    T_EQ_INT(tlv_block_exponent(v, 2), 2);
    v[0].re = 0.5f;
    v[1].im = -0.25f;
    T_EQ_INT(tlv_block_exponent(v, 2), -15);   /* 0.5 <= 32767 * 2^-15 */
    v[0].re = 0.0f;
    v[1].im = 0.0f;
    T_EQ_INT(tlv_block_exponent(v, 2), 0);
    v[0].re = 1e30f;
    T_EQ_INT(tlv_block_exponent(v, 2), 85);
    v[0].re = 1e-40f;      /* subnormal: clamped */
    T_EQ_INT(tlv_block_exponent(v, 1), -128);
    v[0].re = 3e38f;       /* needs 114: clamped to the largest exponent whose int16 values stay finite */
    T_EQ_INT(tlv_block_exponent(v, 1), TLV_BLOCK_EXPONENT_MAX);
    T_CHECK(isfinite(ldexpf(-32768.0f, TLV_BLOCK_EXPONENT_MAX)));
    T_CHECK(!isfinite(ldexpf(-32768.0f, TLV_BLOCK_EXPONENT_MAX + 1)));
}

static void crc32_rule(void)
{
    static const uint8_t check[] = "123456789";
    /* the standard CRC-32 check value (zlib.crc32(b"123456789")), in one piece and continued */
    T_EQ_INT(tlv_crc32(0, check, 9), 0xCBF43926u);
    T_EQ_INT(tlv_crc32(tlv_crc32(0, check, 4), check + 4, 5), 0xCBF43926u);
    T_EQ_INT(tlv_crc32(0, check, 0), 0);
}

static void decoder_rejects(void)
{
    vec_t v;
    long n = 0;
    size_t k;
    tlv_frame_view view;
    uint8_t bad[1024];
    T_CHECK(load_vector("basic", &v, &n));
    memcpy(bad, g_bin, (size_t)n);
    T_CHECK(tlv_unpack_frame(bad, (size_t)n - 1, &view) == FG_ERR_SIZE);
    T_CHECK(tlv_unpack_frame(bad, 39, &view) == FG_ERR_SIZE);
    bad[0] ^= 1;
    T_CHECK(tlv_unpack_frame(bad, (size_t)n, &view) == FG_ERR_FORMAT);
    memcpy(bad, g_bin, (size_t)n);
    bad[16] = 0x44;   /* platform */
    T_CHECK(tlv_unpack_frame(bad, (size_t)n, &view) == FG_ERR_FORMAT);
    memcpy(bad, g_bin, (size_t)n);
    bad[12] = 0x61;   /* total length not a multiple of 32 */
    T_CHECK(tlv_unpack_frame(bad, (size_t)n, &view) == FG_ERR_FORMAT);
    memcpy(bad, g_bin, (size_t)n);
    bad[44] = 0xFF;   /* profiles TLV length */
    T_CHECK(tlv_unpack_frame(bad, (size_t)n, &view) == FG_ERR_FORMAT);
    memcpy(bad, g_bin, (size_t)n);
    bad[32] = 33;     /* numTLVs */
    T_CHECK(tlv_unpack_frame(bad, (size_t)n, &view) == FG_ERR_FORMAT);
    memcpy(bad, g_bin, (size_t)n);
    bad[50] = 17;     /* num_bins no longer matches the TLV length */
    T_CHECK(tlv_unpack_frame(bad, (size_t)n, &view) == FG_ERR_FORMAT);
    memcpy(bad, g_bin, (size_t)n);
    bad[53] += 17;    /* the block exponent: every other check passes, the CRC does not */
    T_CHECK(tlv_unpack_frame(bad, (size_t)n, &view) == FG_ERR_FORMAT);
    /* an exponent beyond the packer's range is refused even with the CRC recomputed over it */
    for (k = 0; k < 3; k++) {
        static const int8_t e[] = {TLV_BLOCK_EXPONENT_MAX + 1, 127, TLV_BLOCK_EXPONENT_MAX};
        const size_t crc_at = TLV_HEADER_BYTES + 8 + 8 + 8 * 16 * 4 + 8 + 16 + 8 + TLV_TL_BYTES;
        memcpy(bad, g_bin, (size_t)n);
        bad[53] = (uint8_t)e[k];
        put_le32(bad + crc_at, tlv_frame_crc(bad, (size_t)n, crc_at));
        T_CHECK(tlv_unpack_frame(bad, (size_t)n, &view) == (k < 2 ? FG_ERR_FORMAT : FG_OK));
    }
    /* any one flipped bit anywhere in the packet (header, TLVs, CRC, padding) is refused */
    for (k = 0; k < (size_t)n; k++) {
        int bit;
        for (bit = 0; bit < 8; bit++) {
            memcpy(bad, g_bin, (size_t)n);
            bad[k] ^= (uint8_t)(1u << bit);
            if (tlv_unpack_frame(bad, (size_t)n, &view) == FG_OK) {
                T_EQ_INT(k, -1); /* names the byte that got through */
                return;
            }
        }
    }
    T_CHECK(tlv_unpack_frame(g_bin, (size_t)n, &view) == FG_OK);
}

static void stream_resync(void)
{
    vec_t v;
    long n = 0;
    static uint8_t mem[8192], stream[8192];
    size_t pos = 0, i;
    tlv_stream s;
    tlv_frame_view view;
    int frames = 0;
    T_CHECK(load_vector("basic", &v, &n));
    /* garbage, frame, frame cut short, frame, a corrupt platform, frame, trailing half magic */
    memcpy(stream + pos, "\x07\x08garbage\x02\x01\x04", 12);
    pos += 12;
    memcpy(stream + pos, g_bin, (size_t)n);
    pos += (size_t)n;
    memcpy(stream + pos, g_bin, 100);
    pos += 100;
    memcpy(stream + pos, g_bin, (size_t)n);
    pos += (size_t)n;
    memcpy(stream + pos, g_bin, (size_t)n);
    stream[pos + 16] = 0x00;
    pos += (size_t)n;
    memcpy(stream + pos, g_bin, (size_t)n);
    pos += (size_t)n;
    memcpy(stream + pos, g_bin, 4);
    pos += 4;
    tlv_stream_init(&s, mem, sizeof mem);
    for (i = 0; i < pos; i += 37) {   /* in odd-sized chunks */
        const size_t chunk = pos - i < 37 ? pos - i : 37;
        T_EQ_INT(tlv_stream_feed(&s, stream + i, chunk), chunk);
        while (tlv_stream_next(&s, &view)) {
            T_EQ_INT(view.frame_number, 42);
            frames++;
        }
    }
    T_EQ_INT(frames, 3);
    T_EQ_INT(s.corrupt, 2);
    T_EQ_INT(s.dropped_bytes, 12 + 100 + (uint64_t)n);
}

void test_tlv(void)
{
    vectors();
    crc32_rule();
    block_exponent_rule();
    decoder_rejects();
    stream_resync();
}
