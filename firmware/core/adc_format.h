/* Recorded ADC frame layouts (docs/wire-format.md, "ADC capture layouts").
 *
 * Both layouts order a frame chirp (frame order: loop-major, then TX slot) -> RX0..RX3 -> sample and
 * hold 4 bytes per complex sample; they differ inside a pair of samples:
 *   iq       I(n) Q(n) I(n+1) Q(n+1)   plain little-endian int16 I,Q pairs
 *   dca1000  I(n) I(n+1) Q(n) Q(n+1)   the DCA1000 capture of an IWR6843 (2 LVDS lanes, complex), TI SWRA581
 */
#ifndef ADC_FORMAT_H
#define ADC_FORMAT_H

#include "fg_types.h"

typedef enum { ADC_FORMAT_IQ = 0, ADC_FORMAT_DCA1000 = 1 } adc_format;

/** Bytes of one recorded frame. */
#define ADC_FRAME_BYTES(chirps, rx, samples) ((size_t)(chirps) * (size_t)(rx) * (size_t)(samples) * 4u)

/** Rewrite ``complex_samples`` samples (a multiple of 2) of ``fmt`` into the iq layout, in place. */
fg_status adc_to_iq_inplace(int16_t *buf, size_t complex_samples, adc_format fmt);

/** The reverse (tests and tools that write captures). */
fg_status adc_from_iq_inplace(int16_t *buf, size_t complex_samples, adc_format fmt);

/** "iq" / "dca1000" -> format; -1 if neither. */
int adc_format_from_name(const char *name);

#endif /* ADC_FORMAT_H */
