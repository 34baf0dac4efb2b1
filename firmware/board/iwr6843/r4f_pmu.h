#ifndef R4F_PMU_H
#define R4F_PMU_H

#include <stdint.h>

#include "iwr6843_limits.h"

#define R4F_TICK_RATE_HZ ((uint32_t)IWR6843_MSS_CPU_HZ)

void r4f_ticks_init(void);
uint32_t r4f_ticks32(void *ctx);

#endif /* R4F_PMU_H */
