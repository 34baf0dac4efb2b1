/* Bounded string building and strict number parsing without printf/strtod (no allocation, no libc
 * locale): the CLI replies and the test vector reader use these on every board. */
#ifndef FG_STR_H
#define FG_STR_H

#include <stdbool.h>
#include "fg_types.h"

/** Append-only text buffer over caller memory; always NUL-terminated; truncates silently but
 *  remembers it (``overflow``). */
typedef struct {
    char *buf;
    size_t cap;     /* bytes of buf, including the NUL */
    size_t len;
    bool overflow;
} fg_strbuf;

void fg_sb_init(fg_strbuf *sb, char *buf, size_t cap);
void fg_sb_reset(fg_strbuf *sb);
void fg_sb_puts(fg_strbuf *sb, const char *s);
void fg_sb_putn(fg_strbuf *sb, const char *s, size_t n);
void fg_sb_putc(fg_strbuf *sb, char c);
void fg_sb_int(fg_strbuf *sb, long long v);
void fg_sb_uint(fg_strbuf *sb, unsigned long long v);
/** Fixed-point decimal with ``decimals`` digits after the point (0..9), rounded half away from 0. */
void fg_sb_fixed(fg_strbuf *sb, double v, int decimals);
/** Shortest of %g-like output for figures: up to ``sig`` significant digits, trailing zeros cut. */
void fg_sb_num(fg_strbuf *sb, double v, int sig);
/** Zero-padded unsigned with at least ``width`` digits (version strings "03.06"). */
void fg_sb_uint_pad(fg_strbuf *sb, unsigned long v, int width);

/** Parse a whole token as a decimal number: [+-]digits[.digits][(e|E)[+-]digits], or
 *  [+-].digits. Returns false on anything else (empty, trailing garbage, inf/nan, hex, overflow
 *  beyond 1e300). */
bool fg_parse_double(const char *s, double *out);
/** Parse a whole token as a decimal integer in [lo, hi]: an optional '-' and digits, nothing else
 *  ("4.0", "1.6e1", "+4", "0x4" are not integers). FG_OK and *out; FG_ERR_FORMAT when the token is not
 *  written as an integer; FG_ERR_ARG when it is but lies outside [lo, hi] (checked on the digits before
 *  any conversion, so no length of token overflows). *out is only written on FG_OK. */
fg_status fg_parse_int(const char *s, long lo, long hi, long *out);

#endif /* FG_STR_H */
