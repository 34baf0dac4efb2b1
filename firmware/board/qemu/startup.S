/* Start-up for `qemu-system-arm -M versatilepb -cpu cortex-r5f` running the Cortex-R4F build.
 * Stacks, the VFP (CPACR cp10/cp11 full access, then FPEXC.EN, before any float instruction), .bss,
 * exception vectors copied to address 0 (faults end the run through semihosting with a message),
 * then main(); its return value is the semihosting exit code. */
    .syntax unified
    .arm
#include "armv7r_startup.inc"
    .section .text.startup, "ax"
    .global _start
_start:
    cpsid   if
    /* a small stack for the undefined-instruction and abort modes, then SVC */
    cps     #0x1B
    ldr     sp, =__fault_stack_top
    cps     #0x17
    ldr     sp, =__fault_stack_top
    cps     #0x13
    ldr     sp, =__stack_top
    fg_enable_vfp
    fg_clear_bss
    /* vectors at 0 (versatilepb RAM starts there) */
    ldr     r0, =vectors_start
    ldr     r1, =vectors_end
    mov     r2, #0
2:  cmp     r0, r1
    ldrlo   r3, [r0], #4
    strlo   r3, [r2], #4
    blo     2b
    bl      main
    bl      fg_qemu_exit
3:  b       3b

/* position-independent table: each entry loads its handler's absolute address */
    .align 2
vectors_start:
    ldr     pc, v_reset
    ldr     pc, v_undef
    ldr     pc, v_svc
    ldr     pc, v_pabort
    ldr     pc, v_dabort
    nop
    ldr     pc, v_irq
    ldr     pc, v_fiq
v_reset:  .word _start
v_undef:  .word fault_undef
v_svc:    .word fault_svc
v_pabort: .word fault_pabort
v_dabort: .word fault_dabort
v_irq:    .word fault_irq
v_fiq:    .word fault_fiq
vectors_end:

fault_undef:  mov r0, #1
              b   fault_common
fault_svc:    mov r0, #2
              b   fault_common
fault_pabort: mov r0, #3
              b   fault_common
fault_dabort: mov r0, #4
              b   fault_common
fault_irq:    mov r0, #5
              b   fault_common
fault_fiq:    mov r0, #6
fault_common:
    mov     r1, lr
    bl      fg_qemu_fault
4:  b       4b
