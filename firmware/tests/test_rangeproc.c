/* Known answers of the range chain (the NumPy comparison of whole frames is in test_app.c). */
#include <math.h>
#include <string.h>

#include "fg_test.h"
#include "rangeproc.h"

#define N 256
static union { uint32_t a; uint8_t b[RANGEPROC_TABLE_BYTES(N, 31) + 4]; } g_tab;
static union { uint32_t a; uint8_t b[RANGEPROC_FRAME_BYTES(N, 2, 4) + 4]; } g_acc;
static union { uint32_t a; uint8_t b[RANGEPROC_WORK_BYTES(N)]; } g_work;
static int16_t g_chirp[4 * N * 2];
static fg_cf32 g_out[8 * 64 + 1];

static void base_cfg(rangeproc_config *c)
{
    uint32_t i;
    memset(c, 0, sizeof *c);
    c->num_samples = N;
    c->num_tx = 2;
    c->num_rx = 4;
    c->num_loops = 1;
    c->first_bin = 4;
    c->num_bins = 16;
    c->sg_window = 7;
    c->sg_order = 2;
    c->window = RANGEPROC_WINDOW_HANN;
    for (i = 0; i < RANGEPROC_MAX_CHANNELS; i++)
        c->gains[i].re = 1.0f;
}

/* tone at integer bin m on every RX, amplitude a, plus DC d; I first */
static void make_chirp(int m, double a, int dc, fg_iq_order order)
{
    int r, k;
    for (r = 0; r < 4; r++)
        for (k = 0; k < N; k++) {
            const double ph = 2.0 * 3.14159265358979323846 * m * k / N + 0.5 * r;
            const int16_t i_ = (int16_t)lrint(a * cos(ph) + dc), q_ = (int16_t)lrint(a * sin(ph) - dc);
            g_chirp[(r * N + k) * 2 + (order == FG_IQ_Q_FIRST)] = i_;
            g_chirp[(r * N + k) * 2 + (order != FG_IQ_Q_FIRST)] = q_;
        }
}

static int peak_bin(const fg_cf32 *row, uint32_t m)
{
    uint32_t k, best = 0;
    float bv = -1.0f;
    for (k = 0; k < m; k++) {
        const float v = row[k].re * row[k].re + row[k].im * row[k].im;
        if (v > bv) {
            bv = v;
            best = k;
        }
    }
    return (int)best;
}

void test_rangeproc(void)
{
    rangeproc_config c;
    rangeproc_instance s;
    rangeproc_frame f;
    uint32_t sat = 0;
    fg_cf32 first[8 * 16];
    base_cfg(&c);
    T_CHECK(rangeproc_init_cf32(&s, &c, g_tab.b, RANGEPROC_TABLE_BYTES(N, 7)) == FG_OK);
    T_CHECK(rangeproc_init_cf32(&s, &c, g_tab.b, RANGEPROC_TABLE_BYTES(N, 7) - 1) == FG_ERR_SIZE);
    c.num_samples = 200;
    T_CHECK(rangeproc_init_cf32(&s, &c, g_tab.b, sizeof g_tab.b) == FG_ERR_ARG);
    base_cfg(&c);
    c.first_bin = 250;
    T_CHECK(rangeproc_init_cf32(&s, &c, g_tab.b, sizeof g_tab.b) == FG_ERR_ARG);
    base_cfg(&c);
    c.num_bins = 65;
    T_CHECK(rangeproc_init_cf32(&s, &c, g_tab.b, sizeof g_tab.b) == FG_ERR_ARG);
    base_cfg(&c);
    T_CHECK(rangeproc_init_cf32(&s, &c, g_tab.b, sizeof g_tab.b) == FG_OK);
    T_CHECK(rangeproc_frame_init(&s, &f, g_acc.b, RANGEPROC_FRAME_BYTES(N, 2, 4) - 4) == FG_ERR_SIZE);
    T_CHECK(rangeproc_frame_init(&s, &f, g_acc.b, sizeof g_acc.b) == FG_OK);

    /* a tone at bin 10 with a DC offset: peak at gate index 6, DC gone, no saturation */
    make_chirp(10, 2000.0, 300, FG_IQ_I_FIRST);
    memcpy(g_acc.b + RANGEPROC_FRAME_BYTES(N, 2, 4), &(uint32_t){T_GUARD}, 4);
    memcpy(&g_out[8 * 16], &(uint32_t){T_GUARD}, 4);
    T_CHECK(rangeproc_add_chirp(&s, &f, 1, g_chirp, FG_IQ_I_FIRST) == FG_ERR_STATE);   /* out of order */
    T_CHECK(rangeproc_add_chirp(&s, &f, 0, g_chirp, FG_IQ_I_FIRST) == FG_OK);
    T_CHECK(rangeproc_process_cf32(&s, &f, g_work.b, sizeof g_work.b, g_out, &sat) == FG_ERR_STATE); /* incomplete */
    T_CHECK(rangeproc_add_chirp(&s, &f, 1, g_chirp, FG_IQ_I_FIRST) == FG_OK);
    T_CHECK(rangeproc_add_chirp(&s, &f, 2, g_chirp, FG_IQ_I_FIRST) == FG_ERR_STATE);   /* too many */
    T_CHECK(rangeproc_process_cf32(&s, &f, g_work.b, sizeof g_work.b - 1, g_out, &sat) == FG_ERR_SIZE);
    T_CHECK(rangeproc_process_cf32(&s, &f, g_work.b, sizeof g_work.b, g_out, &sat) == FG_OK);
    T_EQ_INT(peak_bin(g_out, 16), 6);
    T_EQ_INT(peak_bin(g_out + 7 * 16, 16), 6);
    T_EQ_INT(sat, 0);
    /* Hann: |X[10]| = A N / 2 (times the S-G passband gain, ~1 at bin 10) */
    T_CHECK(fabs(sqrt(g_out[6].re * g_out[6].re + g_out[6].im * g_out[6].im) - 2000.0 * N / 2) < 0.01 * 2000.0 * N / 2);
    T_CHECK(memcmp(g_acc.b + RANGEPROC_FRAME_BYTES(N, 2, 4), &(uint32_t){T_GUARD}, 4) == 0);
    T_CHECK(memcmp(&g_out[8 * 16], &(uint32_t){T_GUARD}, 4) == 0);
    memcpy(first, g_out, sizeof first);

    /* the same samples stored Q first give the same result */
    rangeproc_frame_reset(&f);
    make_chirp(10, 2000.0, 300, FG_IQ_Q_FIRST);
    rangeproc_add_chirp(&s, &f, 0, g_chirp, FG_IQ_Q_FIRST);
    rangeproc_add_chirp(&s, &f, 1, g_chirp, FG_IQ_Q_FIRST);
    rangeproc_process_cf32(&s, &f, g_work.b, sizeof g_work.b, g_out, &sat);
    T_CHECK(memcmp(first, g_out, sizeof first) == 0);

    /* a calibration gain of j rotates channel 3 by 90 degrees */
    c.gains[3].re = 0.0f;
    c.gains[3].im = 1.0f;
    T_CHECK(rangeproc_init_cf32(&s, &c, g_tab.b, sizeof g_tab.b) == FG_OK);
    rangeproc_frame_reset(&f);
    rangeproc_add_chirp(&s, &f, 0, g_chirp, FG_IQ_Q_FIRST);
    rangeproc_add_chirp(&s, &f, 1, g_chirp, FG_IQ_Q_FIRST);
    rangeproc_process_cf32(&s, &f, g_work.b, sizeof g_work.b, g_out, &sat);
    T_CHECK(g_out[3 * 16 + 6].re == -first[3 * 16 + 6].im && g_out[3 * 16 + 6].im == first[3 * 16 + 6].re);
    T_CHECK(memcmp(g_out, first, 3 * 16 * sizeof(fg_cf32)) == 0);

    /* two loops sum coherently: twice the single-loop value; a rail value flags the channel */
    base_cfg(&c);
    c.num_loops = 2;
    T_CHECK(rangeproc_init_cf32(&s, &c, g_tab.b, sizeof g_tab.b) == FG_OK);
    rangeproc_frame_reset(&f);
    make_chirp(10, 2000.0, 300, FG_IQ_I_FIRST);
    rangeproc_add_chirp(&s, &f, 0, g_chirp, FG_IQ_I_FIRST);
    rangeproc_add_chirp(&s, &f, 1, g_chirp, FG_IQ_I_FIRST);
    rangeproc_add_chirp(&s, &f, 2, g_chirp, FG_IQ_I_FIRST);
    g_chirp[(2 * N + 5) * 2 + 1] = -32768;   /* RX2 of chirp 3 (slot 1) -> channel 6 */
    rangeproc_add_chirp(&s, &f, 3, g_chirp, FG_IQ_I_FIRST);
    T_CHECK(rangeproc_process_cf32(&s, &f, g_work.b, sizeof g_work.b, g_out, &sat) == FG_OK);
    T_EQ_INT(sat, 1u << 6);
    T_CHECK(fabsf(g_out[6].re - 2.0f * first[6].re) <= 1e-4f * fabsf(first[6].re) + 1.0f);

    /* S-G off and a rectangular window: a tone exactly on bin 12 leaks nowhere */
    base_cfg(&c);
    c.sg_window = 0;
    c.sg_order = 0;
    c.window = RANGEPROC_WINDOW_RECT;
    T_CHECK(rangeproc_init_cf32(&s, &c, g_tab.b, sizeof g_tab.b) == FG_OK);
    rangeproc_frame_reset(&f);
    make_chirp(12, 1000.0, 0, FG_IQ_I_FIRST);
    rangeproc_add_chirp(&s, &f, 0, g_chirp, FG_IQ_I_FIRST);
    rangeproc_add_chirp(&s, &f, 1, g_chirp, FG_IQ_I_FIRST);
    rangeproc_process_cf32(&s, &f, g_work.b, sizeof g_work.b, g_out, &sat);
    T_CHECK(fabsf(g_out[8].re * g_out[8].re + g_out[8].im * g_out[8].im - (float)(1000.0 * N) * (float)(1000.0 * N))
            < 1e-3f * (float)(1000.0 * N) * (float)(1000.0 * N));
    T_CHECK(fabsf(g_out[7].re) < 5.0f * N && fabsf(g_out[9].im) < 5.0f * N);   /* rounding of the int16 tone only */
}
