#include "fg_test.h"

#include <math.h>
#include <string.h>

fg_test_ctx *g_t;

static void put_line(const char *a, const char *b)
{
    tp_puts(a);
    tp_puts(b);
    tp_puts("\n");
}

static void fail_line(const char *file, int line, const char *what, const double *value, double limit)
{
    char tmp[512];
    fg_strbuf sb;
    g_t->failures++;
    fg_sb_init(&sb, tmp, sizeof tmp);
    fg_sb_puts(&sb, file);
    fg_sb_putc(&sb, ':');
    fg_sb_int(&sb, line);
    fg_sb_puts(&sb, ": FAIL [");
    fg_sb_puts(&sb, g_t->current ? g_t->current : "?");
    fg_sb_puts(&sb, "] ");
    fg_sb_puts(&sb, what);
    if (value) {
        fg_sb_puts(&sb, "  (got ");
        fg_sb_num(&sb, *value, 10);
        fg_sb_puts(&sb, ", limit ");
        fg_sb_num(&sb, limit, 10);
        fg_sb_puts(&sb, ")");
    }
    put_line(tmp, "");
}

void t_check(bool ok, const char *file, int line, const char *what)
{
    g_t->checks++;
    if (!ok)
        fail_line(file, line, what, NULL, 0.0);
}

void t_checkf(bool ok, const char *file, int line, const char *what, double value, double limit)
{
    g_t->checks++;
    if (!ok)
        fail_line(file, line, what, &value, limit);
}

void t_eq_int(const char *file, int line, const char *what, long long a, long long b)
{
    t_checkf(a == b, file, line, what, (double)a, (double)b);
}

void t_cmp(const char *file, int line, const char *what, double v, double lim, int ge)
{
    t_checkf(ge ? v >= lim : v <= lim, file, line, what, v, lim);
}

void t_note(const char *s) { put_line("  ", s); }

void t_notef(const char *label, double v, int decimals)
{
    char tmp[256];
    fg_strbuf sb;
    fg_sb_init(&sb, tmp, sizeof tmp);
    fg_sb_puts(&sb, label);
    fg_sb_fixed(&sb, v, decimals);
    put_line("  ", tmp);
}

const char *t_path(char *buf, size_t cap, const char *dir, const char *name)
{
    fg_strbuf sb;
    fg_sb_init(&sb, buf, cap);
    fg_sb_puts(&sb, dir);
    fg_sb_putc(&sb, '/');
    fg_sb_puts(&sb, name);
    return buf;
}

double t_snr_db(const fg_cf32 *out, const double *ref, size_t count)
{
    double s = 0.0, e = 0.0;
    size_t i;
    for (i = 0; i < count; i++) {
        const double dr = (double)out[i].re - ref[2 * i], di = (double)out[i].im - ref[2 * i + 1];
        s += ref[2 * i] * ref[2 * i] + ref[2 * i + 1] * ref[2 * i + 1];
        e += dr * dr + di * di;
    }
    if (e == 0.0)
        return 400.0;
    if (s == 0.0)
        return -400.0;
    return 10.0 * log10(s / e);
}

typedef struct {
    const char *name;
    void (*fn)(void);
} suite_t;

int fg_run_all_tests(fg_test_ctx *ctx)
{
    static const suite_t suites[] = {
        {"str", test_str},   {"timing", test_timing}, {"fft", test_fft}, {"sg", test_sg},
        {"rangeproc", test_rangeproc}, {"tlv", test_tlv}, {"cfg", test_cfg}, {"cli", test_cli},
        {"app", test_app},   {"board", test_board},
    };
    size_t i;
    g_t = ctx;
    for (i = 0; i < FG_ARRAY_LEN(suites); i++) {
        char tmp[128];
        fg_strbuf sb;
        const int before = ctx->failures, checks = ctx->checks;
        ctx->current = suites[i].name;
        suites[i].fn();
        fg_sb_init(&sb, tmp, sizeof tmp);
        fg_sb_puts(&sb, ctx->failures == before ? "ok   " : "FAIL ");
        fg_sb_puts(&sb, suites[i].name);
        fg_sb_puts(&sb, " (");
        fg_sb_int(&sb, ctx->checks - checks);
        fg_sb_puts(&sb, " checks)");
        put_line(tmp, "");
    }
    {
        char tmp[128];
        fg_strbuf sb;
        fg_sb_init(&sb, tmp, sizeof tmp);
        fg_sb_int(&sb, ctx->checks);
        fg_sb_puts(&sb, " checks, ");
        fg_sb_int(&sb, ctx->failures);
        fg_sb_puts(&sb, " failures");
        put_line(tmp, "");
    }
    return ctx->failures;
}
