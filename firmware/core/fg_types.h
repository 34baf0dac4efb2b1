/* Common types and status codes of the FuseGrasp firmware core (C99, no hardware access). */
#ifndef FG_TYPES_H
#define FG_TYPES_H

#include <stddef.h>
#include <stdint.h>

/** Status returned by every init and processing function of the core. */
typedef enum {
    FG_OK = 0,
    FG_ERR_ARG = -1,        /**< an argument is out of its documented range */
    FG_ERR_SIZE = -2,       /**< a caller buffer is smaller than the documented size macro */
    FG_ERR_STATE = -3,      /**< call not valid in the current state (e.g. not initialised) */
    FG_ERR_FORMAT = -4      /**< malformed input (a decoder's reject) */
} fg_status;

/** Complex float, stored re then im (the layout of float[2]). */
typedef struct {
    float re;
    float im;
} fg_cf32;

/** Order of the two int16 words of one complex ADC sample in memory. */
typedef enum {
    FG_IQ_I_FIRST = 0,      /**< int16 I then int16 Q (adcbufCfg SampleSwap 0: I in the low half-word) */
    FG_IQ_Q_FIRST = 1       /**< int16 Q then int16 I (adcbufCfg SampleSwap 1: Q in the low half-word) */
} fg_iq_order;

#define FG_ARRAY_LEN(a) (sizeof(a) / sizeof((a)[0]))

#endif /* FG_TYPES_H */
