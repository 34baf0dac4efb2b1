/* Frame timing: a 32-bit hardware tick counter extended to 64 bits, and chirp start offsets.
 *
 * Each raw reading is taken as the one nearest the last extended value (within +-2^31 ticks), so a
 * frame-start tick captured a little before the latest idle-loop reading extends correctly, and a
 * wrap is counted once. The counter must be read at least every 2^31 ticks (10.7 s at the R4F's
 * 200 MHz, 2.1 s at QEMU's 1 GHz): the firmware reads it at every frame and from its idle loop.
 * The tick rate is the board port's, never a constant of the core. */
#ifndef TIMING_H
#define TIMING_H

#include "fg_types.h"

typedef struct {
    uint64_t latest;    /**< the largest extended value seen */
    int started;
} timing_ext64;

void timing_ext64_init(timing_ext64 *t);
/** Extend ``raw`` to 64 bits (the value nearest the latest one seen; the first reading is taken as is). */
uint64_t timing_ext64_update(timing_ext64 *t, uint32_t raw);

/** Chirp start offsets in ticks after the frame start, frame order: chirp k starts at
 *  k * chirp_period, chirp_period = idle + ramp end time (TI's chirp timing), rounded to the nearest
 *  tick. FG_ERR_ARG if an offset does not fit 32 bits. */
fg_status timing_chirp_offsets(double chirp_period_us, uint32_t num_chirps, uint32_t tick_rate_hz,
                               uint32_t *out);

/** Ticks of a duration in milliseconds at ``tick_rate_hz``, rounded to the nearest tick. */
uint64_t timing_ms_to_ticks(double ms, uint32_t tick_rate_hz);

#endif /* TIMING_H */
