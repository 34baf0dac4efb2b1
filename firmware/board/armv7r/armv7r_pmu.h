/* The ARMv7-R performance monitor's cycle counter (Cortex-R4F on the IWR6843 MSS; QEMU's Cortex-R5F
 * model): PMCR.E and PMCNTENSET.C enable it, PMCCNTR (c9, c13, 0) reads it. 32 bits, no divider.
 * On the R4F it counts CPU cycles (200 MHz on the MSS); QEMU derives it from its virtual clock at
 * 1 GHz, which with -icount shift=0 is one count per instruction. Boards carry the rate. */
#ifndef ARMV7R_PMU_H
#define ARMV7R_PMU_H

#include <stdint.h>

static inline void armv7r_pmu_enable(void)
{
    uint32_t v;
    __asm__ volatile("mrc p15, 0, %0, c9, c12, 0" : "=r"(v));
    v |= (1u << 0) | (1u << 2);          /* E: enable, C: reset the cycle counter */
    v &= ~(1u << 3);                     /* D: count every cycle, not every 64th */
    __asm__ volatile("mcr p15, 0, %0, c9, c12, 0" ::"r"(v));
    v = 1u << 31;                        /* PMCNTENSET.C */
    __asm__ volatile("mcr p15, 0, %0, c9, c12, 1" ::"r"(v));
}

static inline uint32_t armv7r_pmu_cycles(void)
{
    uint32_t v;
    __asm__ volatile("mrc p15, 0, %0, c9, c13, 0" : "=r"(v));
    return v;
}

#endif /* ARMV7R_PMU_H */
