/* SDK-free parts of the boards: the IWR6843 ADC-buffer layout, the recorded-capture layouts. */
#include <string.h>

#include "adc_format.h"
#include "adcbuf_layout.h"
#include "fg_test.h"

void test_board(void)
{
    static union { uint32_t a; uint8_t b[16384]; } half;
    static int16_t out[4 * 100 * 2];
    adcbuf_layout l;
    uint32_t r, k, i;
    T_CHECK(adcbuf_layout_init(&l, 256, 4, 1, 16384) == FG_OK);
    T_EQ_INT(l.chan_offset[1], 1024);
    T_EQ_INT(l.chan_offset[3], 3072);
    T_CHECK(adcbuf_layout_init(&l, 1024, 4, 2, 16384) == FG_ERR_SIZE);   /* 32 KiB do not fit a 16 KiB half */
    T_CHECK(adcbuf_layout_init(&l, 0, 4, 1, 16384) == FG_ERR_ARG);
    /* 100 samples x 2 chirps: channel blocks of 800 B, 16-byte aligned -> 800 */
    T_CHECK(adcbuf_layout_init(&l, 100, 4, 2, 16384) == FG_OK);
    T_EQ_INT(l.chan_offset[1], 800);
    T_CHECK(adcbuf_layout_init(&l, 98, 4, 1, 16384) == FG_OK);
    T_EQ_INT(l.chan_offset[1], 400);   /* 392 rounded up to 400 */
    T_CHECK(adcbuf_layout_init(&l, 100, 4, 2, 16384) == FG_OK);
    for (r = 0; r < 4; r++)
        for (k = 0; k < 2; k++)
            for (i = 0; i < 100; i++) {
                int16_t w[2];
                w[0] = (int16_t)(1000 * r + 100 * k + i);   /* Q (SampleSwap 1: low half-word) */
                w[1] = (int16_t)-w[0];
                memcpy(half.b + l.chan_offset[r] + (k * 100 + i) * 4, w, 4);
            }
    adcbuf_gather_chirp(&l, half.b, 1, out);
    T_EQ_INT(out[0], 100);
    T_EQ_INT(out[1], -100);
    T_EQ_INT(out[(2 * 100 + 7) * 2], 2107);
    T_EQ_INT(out[(3 * 100 + 99) * 2 + 1], -3199);

    {   /* the DCA1000 layout: I0 I1 Q0 Q1 per sample pair */
        int16_t s[8] = {1, 2, 10, 20, 3, 4, 30, 40};
        T_CHECK(adc_to_iq_inplace(s, 4, ADC_FORMAT_DCA1000) == FG_OK);
        T_CHECK(s[0] == 1 && s[1] == 10 && s[2] == 2 && s[3] == 20 && s[4] == 3 && s[5] == 30);
        T_CHECK(adc_from_iq_inplace(s, 4, ADC_FORMAT_DCA1000) == FG_OK && s[1] == 2 && s[2] == 10);
        T_CHECK(adc_to_iq_inplace(s, 3, ADC_FORMAT_DCA1000) == FG_ERR_ARG);
        T_EQ_INT(adc_format_from_name("dca1000"), ADC_FORMAT_DCA1000);
        T_EQ_INT(adc_format_from_name("iq"), ADC_FORMAT_IQ);
        T_EQ_INT(adc_format_from_name("raw"), -1);
    }
}
