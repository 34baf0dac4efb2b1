/* PL011 UART of the versatilepb (QEMU): UART0 at 0x101f1000 = the CLI, UART1 at 0x101f2000 = data.
 * Each maps to a -serial option (a TCP socket the host opens as socket://). Polled, no interrupts. */
#ifndef PL011_H
#define PL011_H

#include <stddef.h>
#include <stdint.h>

#define PL011_UART0 0x101F1000u
#define PL011_UART1 0x101F2000u

void pl011_init(uint32_t base);
void pl011_write(uint32_t base, const uint8_t *p, size_t n);
/** Non-blocking read of what the RX FIFO holds, up to cap; *lost += bytes the UART lost (overrun). */
size_t pl011_read(uint32_t base, uint8_t *p, size_t cap, uint32_t *lost);

#endif /* PL011_H */
