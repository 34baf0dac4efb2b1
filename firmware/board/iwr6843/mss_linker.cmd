/* TI linker command file of the SDK build (board/iwr6843/sdk.mk): TCMA code, TCMB data, as the SDK's
 * xwr68xx MSS linker files do. Never used yet (firmware/README.md). */
--stack_size=0x1000
MEMORY
{
    VECTORS (X)  : origin = 0x00000000, length = 0x00000100
    PROG_RAM (RX): origin = 0x00000100, length = 0x0007FF00
    DATA_RAM (RW): origin = 0x08000000, length = 0x00030000
}
SECTIONS
{
    .intvecs : {} > VECTORS
    .text    : {} > PROG_RAM
    .const   : {} > PROG_RAM
    .cinit   : {} > PROG_RAM
    .bss     : {} > DATA_RAM
    .data    : {} > DATA_RAM
    .stack   : {} > DATA_RAM
    .sysmem  : {} > DATA_RAM
}
