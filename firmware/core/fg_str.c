#include "fg_str.h"

#include <limits.h>
#include <math.h>
#include <string.h>

void fg_sb_init(fg_strbuf *sb, char *buf, size_t cap)
{
    sb->buf = buf;
    sb->cap = cap;
    fg_sb_reset(sb);
}

void fg_sb_reset(fg_strbuf *sb)
{
    sb->len = 0;
    sb->overflow = false;
    if (sb->cap)
        sb->buf[0] = '\0';
}

void fg_sb_putn(fg_strbuf *sb, const char *s, size_t n)
{
    size_t room;
    if (sb->cap == 0) {
        sb->overflow = sb->overflow || n > 0;
        return;
    }
    room = sb->cap - 1 - sb->len;
    if (n > room) {
        n = room;
        sb->overflow = true;
    }
    memcpy(sb->buf + sb->len, s, n);
    sb->len += n;
    sb->buf[sb->len] = '\0';
}

void fg_sb_puts(fg_strbuf *sb, const char *s) { fg_sb_putn(sb, s, strlen(s)); }

void fg_sb_putc(fg_strbuf *sb, char c) { fg_sb_putn(sb, &c, 1); }

void fg_sb_uint_pad(fg_strbuf *sb, unsigned long v, int width)
{
    char tmp[24];
    int n = 0;
    do {
        tmp[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v && n < (int)sizeof tmp);
    while (n < width && n < (int)sizeof tmp)
        tmp[n++] = '0';
    while (n)
        fg_sb_putc(sb, tmp[--n]);
}

void fg_sb_uint(fg_strbuf *sb, unsigned long long v)
{
    char tmp[24];
    int n = 0;
    do {
        tmp[n++] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v);
    while (n)
        fg_sb_putc(sb, tmp[--n]);
}

void fg_sb_int(fg_strbuf *sb, long long v)
{
    if (v < 0) {
        fg_sb_putc(sb, '-');
        fg_sb_uint(sb, (unsigned long long)(-(v + 1)) + 1u);
    } else {
        fg_sb_uint(sb, (unsigned long long)v);
    }
}

static const double k_pow10[] = {1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9,
                                 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18,
                                 1e19, 1e20, 1e21, 1e22};

void fg_sb_fixed(fg_strbuf *sb, double v, int decimals)
{
    double scaled;
    unsigned long long ip, fp, scale;
    if (decimals < 0)
        decimals = 0;
    if (decimals > 9)
        decimals = 9;
    if (v != v) {
        fg_sb_puts(sb, "nan");
        return;
    }
    if (v < 0) {
        fg_sb_putc(sb, '-');
        v = -v;
    }
    if (v > 1e18) {
        fg_sb_puts(sb, "inf");
        return;
    }
    scale = (unsigned long long)k_pow10[decimals];
    scaled = floor(v * (double)scale + 0.5);
    ip = (unsigned long long)(scaled / (double)scale);
    fp = (unsigned long long)(scaled - (double)ip * (double)scale);
    if (fp >= scale) { /* guard against the division rounding up */
        ip += 1;
        fp -= scale;
    }
    fg_sb_uint(sb, ip);
    if (decimals) {
        fg_sb_putc(sb, '.');
        fg_sb_uint_pad(sb, (unsigned long)fp, decimals);
    }
}

void fg_sb_num(fg_strbuf *sb, double v, int sig)
{
    char tmp[48];
    fg_strbuf t;
    double a = v < 0 ? -v : v;
    int decimals = 0, mag = 0;
    if (sig < 1)
        sig = 1;
    if (a != 0 && a == a) {
        double p = 1.0;
        while (a >= p * 10.0 && mag < 18) {
            p *= 10.0;
            mag++;
        }
        while (a < p && mag > -9) {
            p /= 10.0;
            mag--;
        }
    }
    decimals = sig - 1 - mag;
    if (decimals < 0)
        decimals = 0;
    if (decimals > 9)
        decimals = 9;
    fg_sb_init(&t, tmp, sizeof tmp);
    fg_sb_fixed(&t, v, decimals);
    if (decimals && !t.overflow) { /* cut trailing zeros and a bare point */
        while (t.len && t.buf[t.len - 1] == '0')
            t.buf[--t.len] = '\0';
        if (t.len && t.buf[t.len - 1] == '.')
            t.buf[--t.len] = '\0';
    }
    if (t.len == 2 && t.buf[0] == '-' && t.buf[1] == '0') /* "-0" */
        fg_sb_puts(sb, "0");
    else
        fg_sb_puts(sb, t.buf);
}

bool fg_parse_double(const char *s, double *out)
{
    unsigned long long mant = 0;
    int digits = 0, exp10 = 0, any = 0, neg = 0;
    double v;
    if (!s)
        return false;
    if (*s == '+' || *s == '-')
        neg = (*s++ == '-');
    for (; *s >= '0' && *s <= '9'; s++) {
        any = 1;
        if (mant == 0 && *s == '0')
            continue;
        if (digits < 19) {
            mant = mant * 10u + (unsigned)(*s - '0');
            digits++;
        } else {
            exp10++; /* digits beyond 19 significant ones only scale */
        }
    }
    if (*s == '.') {
        s++;
        for (; *s >= '0' && *s <= '9'; s++) {
            any = 1;
            if (mant == 0 && *s == '0') {
                exp10--;
                continue;
            }
            if (digits < 19) {
                mant = mant * 10u + (unsigned)(*s - '0');
                digits++;
                exp10--;
            }
        }
    }
    if (!any)
        return false;
    if (*s == 'e' || *s == 'E') {
        int eneg = 0, e = 0, edig = 0;
        s++;
        if (*s == '+' || *s == '-')
            eneg = (*s++ == '-');
        for (; *s >= '0' && *s <= '9'; s++) {
            edig = 1;
            if (e < 10000)
                e = e * 10 + (*s - '0');
        }
        if (!edig)
            return false;
        exp10 += eneg ? -e : e;
    }
    if (*s != '\0')
        return false;
    v = (double)mant;
    if (mant == 0) {
        v = 0.0;
    } else if (exp10 > 0) {
        if (exp10 + digits > 300)
            return false;
        while (exp10 > 22) {
            v *= 1e22;
            exp10 -= 22;
        }
        v *= k_pow10[exp10];
    } else if (exp10 < 0) {
        int e = -exp10;
        if (e - digits > 320) {
            v = 0.0;
        } else {
            while (e > 22) {
                v /= 1e22;
                e -= 22;
            }
            v /= k_pow10[e];
        }
    }
    *out = neg ? -v : v;
    return true;
}

fg_status fg_parse_int(const char *s, long lo, long hi, long *out)
{
    long long v = 0;
    int neg = 0, any = 0, huge = 0;
    if (!s)
        return FG_ERR_FORMAT;
    if (*s == '-') {
        neg = 1;
        s++;
    }
    for (; *s >= '0' && *s <= '9'; s++) {
        const int d = *s - '0';
        any = 1;
        if (huge || v > (LLONG_MAX - d) / 10)
            huge = 1; /* beyond any long: out of range, whatever digits follow */
        else
            v = v * 10 + d;
    }
    if (!any || *s != '\0')
        return FG_ERR_FORMAT;
    if (neg)
        v = -v;
    if (huge || v < (long long)lo || v > (long long)hi)
        return FG_ERR_ARG;
    *out = (long)v;
    return FG_OK;
}
