/* versatilepb: RAM from 0 (64 MiB with -m 64M); the image is linked at 0x10000 (QEMU loads the ELF). */
ENTRY(_start)
MEMORY
{
    RAM (rwx) : ORIGIN = 0x00010000, LENGTH = 0x03FF0000
}
SECTIONS
{
    .text : { KEEP(*(.text.startup)) *(.text .text.*) } > RAM
    .rodata : { *(.rodata .rodata.*) } > RAM
    .ARM.exidx : { *(.ARM.exidx*) } > RAM
    .data : { *(.data .data.*) } > RAM
    .bss (NOLOAD) : ALIGN(8) { __bss_start__ = .; *(.bss .bss.*) *(COMMON) . = ALIGN(8); __bss_end__ = .; } > RAM
    . = ALIGN(8);
    end = .;                       /* newlib's sbrk (unused by the firmware: no malloc) */
    __stack_top = 0x03F00000;      /* 1 MiB below the top for the SVC stack, growing down */
    __fault_stack_top = 0x03FF0000;
}
