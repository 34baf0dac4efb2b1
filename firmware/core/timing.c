#include "timing.h"

#include <math.h>

void timing_ext64_init(timing_ext64 *t)
{
    t->latest = 0;
    t->started = 0;
}

uint64_t timing_ext64_update(timing_ext64 *t, uint32_t raw)
{
    int64_t delta;
    uint64_t v;
    if (!t->started) {
        t->started = 1;
        t->latest = raw;
        return raw;
    }
    /* signed distance from the latest value, modulo 2^32 */
    delta = (int64_t)(int32_t)(raw - (uint32_t)t->latest);
    if (delta < 0 && (uint64_t)(-delta) > t->latest)
        return raw;    /* before the very first reading's wrap: cannot be negative */
    v = (uint64_t)((int64_t)t->latest + delta);
    if (delta > 0)
        t->latest = v;
    return v;
}

fg_status timing_chirp_offsets(double chirp_period_us, uint32_t num_chirps, uint32_t tick_rate_hz, uint32_t *out)
{
    uint32_t k;
    if (!out || !(chirp_period_us >= 0.0))
        return FG_ERR_ARG;
    for (k = 0; k < num_chirps; k++) {
        const double t = floor((double)k * chirp_period_us * 1e-6 * (double)tick_rate_hz + 0.5);
        if (t > 4294967295.0)
            return FG_ERR_ARG;
        out[k] = (uint32_t)t;
    }
    return FG_OK;
}

uint64_t timing_ms_to_ticks(double ms, uint32_t tick_rate_hz)
{
    return (uint64_t)floor(ms * 1e-3 * (double)tick_rate_hz + 0.5);
}
