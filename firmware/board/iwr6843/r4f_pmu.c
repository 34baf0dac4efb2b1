/* The MSS tick source: the R4F's PMU cycle counter at IWR6843_MSS_CPU_HZ (200 MHz), SDK-free. */
#include "r4f_pmu.h"

#include "armv7r_pmu.h"

void r4f_ticks_init(void) { armv7r_pmu_enable(); }

uint32_t r4f_ticks32(void *ctx)
{
    (void)ctx;
    return armv7r_pmu_cycles();
}
