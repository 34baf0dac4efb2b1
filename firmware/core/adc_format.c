#include "adc_format.h"

#include <string.h>

static fg_status swap_middle(int16_t *buf, size_t complex_samples)
{
    size_t g;
    if (complex_samples & 1u)
        return FG_ERR_ARG;
    /* groups of two samples: words 1 and 2 trade places (I1 <-> Q0), its own inverse */
    for (g = 0; g < complex_samples / 2u; g++) {
        const int16_t t = buf[4 * g + 1];
        buf[4 * g + 1] = buf[4 * g + 2];
        buf[4 * g + 2] = t;
    }
    return FG_OK;
}

fg_status adc_to_iq_inplace(int16_t *buf, size_t complex_samples, adc_format fmt)
{
    if (!buf)
        return FG_ERR_ARG;
    if (fmt == ADC_FORMAT_IQ)
        return FG_OK;
    if (fmt == ADC_FORMAT_DCA1000)
        return swap_middle(buf, complex_samples);
    return FG_ERR_ARG;
}

fg_status adc_from_iq_inplace(int16_t *buf, size_t complex_samples, adc_format fmt)
{
    return adc_to_iq_inplace(buf, complex_samples, fmt);
}

int adc_format_from_name(const char *name)
{
    if (!name)
        return -1;
    if (strcmp(name, "iq") == 0)
        return ADC_FORMAT_IQ;
    if (strcmp(name, "dca1000") == 0)
        return ADC_FORMAT_DCA1000;
    return -1;
}
