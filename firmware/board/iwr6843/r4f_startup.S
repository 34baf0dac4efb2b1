/* Reset code of the SDK-free R4F image (build/r4f/fg_iwr6843_nosdk.elf): vectors at TCMA 0, the SVC
 * stack in TCMB, the VFP on, .bss cleared, main(). The SDK build uses the SDK's own start-up instead. */
    .syntax unified
    .arm
#include "armv7r_startup.inc"
    .section .vectors, "ax"
    .global fg_r4f_reset
    b       fg_r4f_reset
    b       .               /* undefined instruction */
    b       .               /* svc */
    b       .               /* prefetch abort */
    b       .               /* data abort */
    b       .
    b       .               /* irq */
    b       .               /* fiq */
    .text
fg_r4f_reset:
    cpsid   if
    ldr     sp, =__stack_top
    fg_enable_vfp
    fg_clear_bss
    bl      main
2:  b       2b
