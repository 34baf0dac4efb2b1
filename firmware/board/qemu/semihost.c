#include "semihost.h"

#include <string.h>

#include "fg_str.h"

#define SYS_OPEN 0x01
#define SYS_CLOSE 0x02
#define SYS_WRITE0 0x04
#define SYS_READ 0x06
#define SYS_FLEN 0x0C
#define SYS_GET_CMDLINE 0x15
#define SYS_EXIT 0x18
#define SYS_EXIT_EXTENDED 0x20
#define ADP_STOPPED_APPLICATION_EXIT 0x20026

static long sh_call(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("svc 0x123456" : "+r"(r0) : "r"(r1) : "memory");
    return (long)(int32_t)r0;
}

void sh_write0(const char *s) { (void)sh_call(SYS_WRITE0, s); }

int sh_open(const char *path, int mode)
{
    uint32_t a[3];
    a[0] = (uint32_t)(uintptr_t)path;
    a[1] = (uint32_t)mode;
    a[2] = (uint32_t)strlen(path);
    return (int)sh_call(SYS_OPEN, a);
}

long sh_read(int fd, void *buf, size_t n)
{
    uint32_t a[3];
    long left;
    a[0] = (uint32_t)fd;
    a[1] = (uint32_t)(uintptr_t)buf;
    a[2] = (uint32_t)n;
    left = sh_call(SYS_READ, a);    /* returns the number of bytes NOT read */
    return left < 0 ? -1 : (long)n - left;
}

long sh_flen(int fd)
{
    uint32_t a[1];
    a[0] = (uint32_t)fd;
    return sh_call(SYS_FLEN, a);
}

int sh_close(int fd)
{
    uint32_t a[1];
    a[0] = (uint32_t)fd;
    return (int)sh_call(SYS_CLOSE, a);
}

int sh_get_cmdline(char *buf, size_t cap)
{
    uint32_t a[2];
    a[0] = (uint32_t)(uintptr_t)buf;
    a[1] = (uint32_t)cap;
    return (int)sh_call(SYS_GET_CMDLINE, a);
}

int sh_cmdline_args(char *buf, size_t cap, char **argv, int max)
{
    char *p = buf;
    int n = 0;
    if (sh_get_cmdline(buf, cap) != 0)
        buf[0] = '\0';
    while (*p && n < max) {
        while (*p == ' ')
            p++;
        if (!*p)
            break;
        argv[n++] = p;
        while (*p && *p != ' ')
            p++;
        if (*p)
            *p++ = '\0';
    }
    return n;
}

void sh_exit(int code)
{
    uint32_t a[2];
    a[0] = ADP_STOPPED_APPLICATION_EXIT;
    a[1] = (uint32_t)code;
    (void)sh_call(SYS_EXIT_EXTENDED, a);
    (void)sh_call(SYS_EXIT, (const void *)(uintptr_t)ADP_STOPPED_APPLICATION_EXIT);
    for (;;) {
    }
}

void fg_qemu_exit(int code) { sh_exit(code); }

void fg_qemu_fault(int kind, uint32_t lr)
{
    static const char *const names[] = {"?", "undefined instruction", "svc", "prefetch abort", "data abort",
                                        "irq", "fiq"};
    char msg[96];
    fg_strbuf sb;
    fg_sb_init(&sb, msg, sizeof msg);
    fg_sb_puts(&sb, "FAULT: ");
    fg_sb_puts(&sb, names[kind >= 1 && kind <= 6 ? kind : 0]);
    fg_sb_puts(&sb, " near 0x");
    {
        static const char hex[] = "0123456789abcdef";
        int i;
        for (i = 28; i >= 0; i -= 4)
            fg_sb_putc(&sb, hex[(lr >> i) & 0xFu]);
    }
    fg_sb_puts(&sb, "\n");
    sh_write0(msg);
    sh_exit(100 + kind);
}
