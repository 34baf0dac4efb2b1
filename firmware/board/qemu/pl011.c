#include "pl011.h"

#define REG(base, off) (*(volatile uint32_t *)((base) + (off)))
#define DR 0x00u
#define RSR 0x04u
#define FR 0x18u
#define LCR_H 0x2Cu
#define CR 0x30u
#define FR_RXFE (1u << 4)
#define FR_TXFF (1u << 5)
#define DR_OE (1u << 11)

void pl011_init(uint32_t base)
{
    REG(base, CR) = 0;
    REG(base, LCR_H) = (3u << 5) | (1u << 4);   /* 8 bits, FIFOs on */
    REG(base, CR) = (1u << 0) | (1u << 8) | (1u << 9);   /* UARTEN, TXE, RXE */
}

void pl011_write(uint32_t base, const uint8_t *p, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        while (REG(base, FR) & FR_TXFF) {
        }
        REG(base, DR) = p[i];
    }
}

size_t pl011_read(uint32_t base, uint8_t *p, size_t cap, uint32_t *lost)
{
    size_t n = 0;
    while (n < cap && !(REG(base, FR) & FR_RXFE)) {
        const uint32_t d = REG(base, DR);
        if (d & DR_OE) {   /* the FIFO overflowed before this byte: at least one byte is gone */
            (*lost)++;
            REG(base, RSR) = 0;
        }
        p[n++] = (uint8_t)d;
    }
    return n;
}
