/* Reset code of the SDK-free R4F image (build/r4f/fg_iwr6843_nosdk.elf): vectors at TCMA 0, the SVC
 * stack in TCMB, the VFP on, .bss cleared, main(). The SDK build uses the SDK's own start-up instead. */
    .syntax unified
    .arm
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
    mrc     p15, 0, r0, c1, c0, 2
    orr     r0, r0, #(0xF << 20)
    mcr     p15, 0, r0, c1, c0, 2
    isb
    mov     r0, #0x40000000
    vmsr    fpexc, r0
    ldr     r0, =__bss_start__
    ldr     r1, =__bss_end__
    mov     r2, #0
1:  cmp     r0, r1
    strlo   r2, [r0], #4
    blo     1b
    bl      main
2:  b       2b
