/* FFT and Savitzky–Golay against the NumPy/SciPy vectors of gen_vectors.py; guard words after every
 * output buffer. */
#include <math.h>
#include <string.h>

#include "fft.h"
#include "fg_test.h"
#include "sg_filter.h"

static fg_cf32 g_in[1024 + 4];
static double g_ref[2 * 1024];
static union { uint32_t align; uint8_t b[FFT_CF32_MEM_BYTES(1024) + 16]; } g_mem;
static char g_text[600000];

static void set_guard(void *p) { memcpy(p, &(uint32_t){T_GUARD}, 4); }
static bool guard_ok(const void *p)
{
    uint32_t v;
    memcpy(&v, p, 4);
    return v == T_GUARD;
}

static void fft_known_answers(void)
{
    fft_instance_cf32 s;
    fg_cf32 x[64];
    uint32_t k;
    T_CHECK(fft_init_cf32(&s, 64, g_mem.b, sizeof g_mem.b) == FG_OK);
    T_CHECK(fft_init_cf32(&s, 48, g_mem.b, sizeof g_mem.b) == FG_ERR_ARG);
    T_CHECK(fft_init_cf32(&s, 64, g_mem.b, FFT_CF32_MEM_BYTES(64) - 1) == FG_ERR_SIZE);
    T_CHECK(fft_init_cf32(&s, 64, g_mem.b + 1, sizeof g_mem.b - 4) == FG_ERR_SIZE);
    /* impulse at 0 -> all ones; tone exp(+j 2 pi 5 n / 64) -> 64 at bin 5 (NumPy's sign) */
    memset(x, 0, sizeof x);
    x[0].re = 1.0f;
    fft_init_cf32(&s, 64, g_mem.b, sizeof g_mem.b);
    fft_cf32(&s, x);
    for (k = 0; k < 64; k++)
        if (fabsf(x[k].re - 1.0f) > 1e-6f || fabsf(x[k].im) > 1e-6f)
            break;
    T_EQ_INT(k, 64);
    for (k = 0; k < 64; k++) {
        x[k].re = (float)cos(2.0 * 3.14159265358979323846 * 5.0 * k / 64.0);
        x[k].im = (float)sin(2.0 * 3.14159265358979323846 * 5.0 * k / 64.0);
    }
    fft_cf32(&s, x);
    T_CHECK(fabsf(x[5].re - 64.0f) < 1e-3f && fabsf(x[5].im) < 1e-3f);
    T_CHECK(fabsf(x[59].re) < 1e-3f && fabsf(x[4].re) < 1e-3f);
}

static void fft_vectors(void)
{
    static const uint32_t sizes[] = {64, 256, 1024};
    size_t i;
    for (i = 0; i < FG_ARRAY_LEN(sizes); i++) {
        const uint32_t n = sizes[i];
        char path[256], name[32];
        fg_strbuf sb;
        fft_instance_cf32 s;
        double snr;
        fg_sb_init(&sb, name, sizeof name);
        fg_sb_puts(&sb, "fft_");
        fg_sb_uint(&sb, n);
        fg_sb_puts(&sb, ".in");
        T_CHECK(tp_read_file(t_path(path, sizeof path, g_t->vec_dir, name), g_in, sizeof g_in) == (long)(n * 8));
        name[sb.len - 2] = 'r';
        name[sb.len - 1] = 'e';
        fg_sb_puts(&sb, "f");
        T_CHECK(tp_read_file(t_path(path, sizeof path, g_t->vec_dir, name), g_ref, sizeof g_ref) == (long)(n * 16));
        set_guard(&g_in[n]);
        set_guard(g_mem.b + FFT_CF32_MEM_BYTES(n));
        T_CHECK(fft_init_cf32(&s, n, g_mem.b, FFT_CF32_MEM_BYTES(n)) == FG_OK);
        fft_cf32(&s, g_in);
        snr = t_snr_db(g_in, g_ref, n);
        T_GE(snr, 120.0);   /* float32 vs float64: ~130 dB expected */
        T_CHECK(guard_ok(&g_in[n]));
        T_CHECK(guard_ok(g_mem.b + FFT_CF32_MEM_BYTES(n)));
        if (n == 256)
            t_notef("FFT 256 SNR vs numpy.fft.fft (dB): ", snr, 1);
    }
}

/* lines "w o pos c0 .. c(w-1)": compare sg_coeffs_f64 */
static void sg_coeff_file(const char *file, double tol, const char *label)
{
    char path[256];
    long n = tp_read_file(t_path(path, sizeof path, g_t->vec_dir, file), g_text, sizeof g_text - 1);
    char *p = g_text, *line;
    double worst = 0.0;
    int rows = 0;
    T_CHECK(n > 0);
    if (n <= 0)
        return;
    g_text[n] = '\0';
    while ((line = p) && *p) {
        char *tok[40];
        int nt = 0;
        double c[SG_MAX_WINDOW];
        long w, o, pos;
        int k;
        while (*p && *p != '\n')
            p++;
        if (*p)
            *p++ = '\0';
        for (; *line && nt < 40;) {
            while (*line == ' ')
                line++;
            if (!*line)
                break;
            tok[nt++] = line;
            while (*line && *line != ' ')
                line++;
            if (*line)
                *line++ = '\0';
        }
        if (nt < 4)
            continue;
        if (fg_parse_int(tok[0], 1, 31, &w) != FG_OK || fg_parse_int(tok[1], 0, 30, &o) != FG_OK
            || fg_parse_int(tok[2], 0, 30, &pos) != FG_OK
            || nt != 3 + w) {
            T_CHECK(0);
            continue;
        }
        T_CHECK(sg_coeffs_f64((uint32_t)w, (uint32_t)o, (uint32_t)pos, c) == FG_OK);
        for (k = 0; k < w; k++) {
            double ref, e;
            fg_parse_double(tok[3 + k], &ref);
            e = fabs(c[k] - ref);
            worst = e > worst ? e : worst;
        }
        rows++;
    }
    T_GE(rows, 100);
    T_LE(worst, tol);
    {
        char msg[160];
        fg_strbuf sb;
        fg_sb_init(&sb, msg, sizeof msg);
        fg_sb_puts(&sb, label);
        fg_sb_int(&sb, rows);
        fg_sb_puts(&sb, " rows, max abs error ");
        {   /* d.dd e-x */
            int ex = 0;
            double m = worst;
            while (m != 0.0 && m < 1.0 && ex < 30) {
                m *= 10.0;
                ex++;
            }
            fg_sb_fixed(&sb, m, 2);
            fg_sb_puts(&sb, "e-");
            fg_sb_int(&sb, ex);
        }
        t_note(msg);
    }
}

static void sg_filter_vectors(void)
{
    static const uint32_t cases[][2] = {{7, 2}, {5, 4}, {31, 4}, {3, 0}, {15, 6}};
    static union { uint32_t align; uint8_t b[SG_FILTER_MEM_BYTES(31) + 4]; } mem;
    static fg_cf32 y[256 + 1];
    size_t i;
    for (i = 0; i < FG_ARRAY_LEN(cases); i++) {
        sg_filter_instance_f32 s;
        char path[256], name[32];
        fg_strbuf sb;
        double snr;
        fg_sb_init(&sb, name, sizeof name);
        fg_sb_puts(&sb, "sg_");
        fg_sb_uint(&sb, cases[i][0]);
        fg_sb_putc(&sb, '_');
        fg_sb_uint(&sb, cases[i][1]);
        fg_sb_puts(&sb, ".in");
        T_CHECK(tp_read_file(t_path(path, sizeof path, g_t->vec_dir, name), g_in, sizeof g_in) == 256 * 8);
        name[sb.len - 2] = 'r';
        name[sb.len - 1] = 'e';
        fg_sb_puts(&sb, "f");
        T_CHECK(tp_read_file(t_path(path, sizeof path, g_t->vec_dir, name), g_ref, sizeof g_ref) == 256 * 16);
        set_guard(mem.b + SG_FILTER_MEM_BYTES(cases[i][0]));
        set_guard(&y[256]);
        T_CHECK(sg_filter_init_f32(&s, cases[i][0], cases[i][1], mem.b, SG_FILTER_MEM_BYTES(cases[i][0])) == FG_OK);
        sg_filter_cf32(&s, g_in, y, 256);
        snr = t_snr_db(y, g_ref, 256);
        T_GE(snr, 120.0);
        T_CHECK(guard_ok(mem.b + SG_FILTER_MEM_BYTES(cases[i][0])));
        T_CHECK(guard_ok(&y[256]));
        if (i == 0)
            t_notef("S-G 7/2 (mode='interp') SNR vs scipy.signal.savgol_filter (dB): ", snr, 1);
    }
    {
        sg_filter_instance_f32 s;
        T_CHECK(sg_filter_init_f32(&s, 4, 2, mem.b, sizeof mem.b) == FG_ERR_ARG);
        T_CHECK(sg_filter_init_f32(&s, 33, 2, mem.b, sizeof mem.b) == FG_ERR_ARG);
        T_CHECK(sg_filter_init_f32(&s, 7, 7, mem.b, sizeof mem.b) == FG_ERR_ARG);
        T_CHECK(sg_filter_init_f32(&s, 7, 2, mem.b, SG_FILTER_MEM_BYTES(7) - 4) == FG_ERR_SIZE);
        T_CHECK(sg_filter_init_f32(&s, 0, 0, NULL, 0) == FG_OK && s.window == 0);
        T_CHECK(sg_filter_init_f32(&s, 0, 1, NULL, 0) == FG_ERR_ARG);
    }
}

void test_fft(void)
{
    fft_known_answers();
    fft_vectors();
}

void test_sg(void)
{
    sg_coeff_file("sg_coeffs_scipy.txt", 1e-9, "S-G coefficients vs scipy.signal.savgol_coeffs: ");
    sg_coeff_file("sg_coeffs_exact.txt", 1e-9, "S-G coefficients vs exact rational least squares (all orders): ");
    sg_filter_vectors();
}
