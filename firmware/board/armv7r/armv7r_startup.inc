/* Start-up steps every Cortex-R4F board port needs, as assembler macros (included by the boards'
 * start-up files, which keep their own vectors and stacks):
 * fg_enable_vfp — CPACR cp10/cp11 full access, then FPEXC.EN, before any float instruction (the core
 *                 hangs on the first VFP instruction otherwise);
 * fg_clear_bss  — zero __bss_start__ .. __bss_end__ (word-aligned by the linker scripts). */
    .macro fg_enable_vfp
    mrc     p15, 0, r0, c1, c0, 2
    orr     r0, r0, #(0xF << 20)
    mcr     p15, 0, r0, c1, c0, 2
    isb
    mov     r0, #0x40000000
    vmsr    fpexc, r0
    .endm

    .macro fg_clear_bss
    ldr     r0, =__bss_start__
    ldr     r1, =__bss_end__
    mov     r2, #0
9:  cmp     r0, r1
    strlo   r2, [r0], #4
    blo     9b
    .endm
