/* fg_str and timing */
#include <string.h>

#include "fg_test.h"
#include "timing.h"

static bool sb_is(void (*fill)(fg_strbuf *), const char *want)
{
    char tmp[64];
    fg_strbuf sb;
    fg_sb_init(&sb, tmp, sizeof tmp);
    fill(&sb);
    return strcmp(tmp, want) == 0;
}

static void f_fixed(fg_strbuf *sb) { fg_sb_fixed(sb, -63.8375, 3); }
static void f_fixed0(fg_strbuf *sb) { fg_sb_fixed(sb, 73728.4, 0); }
static void f_num(fg_strbuf *sb) { fg_sb_num(sb, 61.875, 7); }
static void f_num2(fg_strbuf *sb) { fg_sb_num(sb, 0.000125, 4); }
static void f_int(fg_strbuf *sb) { fg_sb_int(sb, -2147483647LL - 1); }
static void f_pad(fg_strbuf *sb) { fg_sb_uint_pad(sb, 3, 2); }

void test_str(void)
{
    double v;
    long i;
    char tiny[5];
    fg_strbuf sb;
    T_CHECK(sb_is(f_fixed, "-63.838") || sb_is(f_fixed, "-63.837"));
    T_CHECK(sb_is(f_fixed0, "73728"));
    T_CHECK(sb_is(f_num, "61.875"));
    T_CHECK(sb_is(f_num2, "0.000125"));
    T_CHECK(sb_is(f_int, "-2147483648"));
    T_CHECK(sb_is(f_pad, "03"));
    fg_sb_init(&sb, tiny, sizeof tiny);
    fg_sb_puts(&sb, "overflowing");
    T_CHECK(sb.overflow && strcmp(tiny, "over") == 0);

    T_CHECK(fg_parse_double("61.875", &v) && v == 61.875);
    T_CHECK(fg_parse_double("-0.5", &v) && v == -0.5);
    T_CHECK(fg_parse_double(".25", &v) && v == 0.25);
    T_CHECK(fg_parse_double("1e3", &v) && v == 1000.0);
    T_CHECK(fg_parse_double("2.5E-2", &v) && v == 0.025);
    T_CHECK(fg_parse_double("4400", &v) && v == 4400.0);
    T_CHECK(fg_parse_double("0.99997", &v) && v > 0.99996 && v < 0.99998);
    T_CHECK(fg_parse_double("-1.06955358e-05", &v) && (float)v == -1.06955358e-05f);
    T_CHECK(!fg_parse_double("", &v));
    T_CHECK(!fg_parse_double("abc", &v));
    T_CHECK(!fg_parse_double("1.2.3", &v));
    T_CHECK(!fg_parse_double("12x", &v));
    T_CHECK(!fg_parse_double("1e", &v));
    T_CHECK(!fg_parse_double("inf", &v));
    T_CHECK(!fg_parse_double("nan", &v));
    T_CHECK(!fg_parse_double("0x10", &v));
    T_CHECK(!fg_parse_double("-", &v));
    T_CHECK(!fg_parse_double("1e999", &v));
    T_CHECK(fg_parse_double("1e-999", &v) && v == 0.0);
    T_CHECK(fg_parse_int("-1", -1, 0, &i) == FG_OK && i == -1);
    T_CHECK(fg_parse_int("2", -1, 0, &i) == FG_ERR_ARG);
    /* integers are written as digits with an optional '-': no fraction, exponent, '+' or hex */
    T_CHECK(fg_parse_int("4.0", 0, 10, &i) == FG_ERR_FORMAT);
    T_CHECK(fg_parse_int("1.6e1", 0, 100, &i) == FG_ERR_FORMAT);
    T_CHECK(fg_parse_int("+4", 0, 10, &i) == FG_ERR_FORMAT);
    T_CHECK(fg_parse_int("0x4", 0, 10, &i) == FG_ERR_FORMAT);
    T_CHECK(fg_parse_int("-", 0, 10, &i) == FG_ERR_FORMAT);
    T_CHECK(fg_parse_int("", 0, 10, &i) == FG_ERR_FORMAT);
    /* the range is decided on the digits: values beyond 32 and 64 bits are out of range, not wrapped */
    i = 7;
    T_CHECK(fg_parse_int("99999999999999999999", 0, 10, &i) == FG_ERR_ARG && i == 7);
    T_CHECK(fg_parse_int("4294967311", 0, 15, &i) == FG_ERR_ARG && i == 7);
    T_CHECK(fg_parse_int("-99999999999999999999", -1, 10, &i) == FG_ERR_ARG && i == 7);
    T_CHECK(fg_parse_int("2147483647", 0, 2147483647L, &i) == FG_OK && i == 2147483647L);
    T_CHECK(fg_parse_int("-2147483647", -2147483647L, 0, &i) == FG_OK && i == -2147483647L);
}

void test_timing(void)
{
    timing_ext64 t;
    uint32_t off[4];
    timing_ext64_init(&t);
    T_CHECK(timing_ext64_update(&t, 0xFFFFFF00u) == 0xFFFFFF00ull);
    T_CHECK(timing_ext64_update(&t, 0xFFFFFFF0u) == 0xFFFFFFF0ull);
    T_CHECK(timing_ext64_update(&t, 0x00000010u) == 0x100000010ull);        /* wrapped */
    T_CHECK(timing_ext64_update(&t, 0xFFFFFFF8u) == 0x0FFFFFFF8ull);        /* just before: no new wrap */
    T_CHECK(timing_ext64_update(&t, 0x00000020u) == 0x100000020ull);
    T_CHECK(timing_ext64_update(&t, 0x80000000u) == 0x180000000ull);
    T_CHECK(timing_ext64_update(&t, 0xF0000000u) == 0x1F0000000ull);
    T_CHECK(timing_ext64_update(&t, 0x00000001u) == 0x200000001ull);        /* second wrap */
    T_CHECK(timing_ext64_update(&t, 0xFFFFFFF0u) == 0x1FFFFFFF0ull);        /* a frame start just before it */
    {   /* many wraps in steps of 2^30 */
        uint64_t want = 0x200000001ull;
        int k;
        for (k = 0; k < 40; k++) {
            want += 1ull << 30;
            if (timing_ext64_update(&t, (uint32_t)want) != want)
                break;
        }
        T_EQ_INT(k, 40);
    }
    T_CHECK(timing_chirp_offsets(69.0, 4, 200000000u, off) == FG_OK);
    T_CHECK(off[0] == 0 && off[1] == 13800 && off[2] == 27600 && off[3] == 41400);
    T_CHECK(timing_chirp_offsets(69.0, 2, 1000000000u, off) == FG_OK && off[1] == 69000);
    T_CHECK(timing_chirp_offsets(1e7, 2, 1000000000u, off) == FG_ERR_ARG);   /* 10 s: past 2^32 ticks */
    T_CHECK(timing_ms_to_ticks(10.0, 200000000u) == 2000000u);
}
