/* ARM semihosting (SVC 0x123456 in ARM state), as QEMU implements it with
 * -semihosting-config enable=on,target=native: console, host files, the command line, exit code. */
#ifndef SEMIHOST_H
#define SEMIHOST_H

#include <stddef.h>
#include <stdint.h>

void sh_write0(const char *s);
int sh_open(const char *path, int mode);           /* mode 0 = "r", 1 = "rb"; <0 on failure */
long sh_read(int fd, void *buf, size_t n);          /* bytes read, <0 on failure */
long sh_flen(int fd);
int sh_close(int fd);
int sh_get_cmdline(char *buf, size_t cap);          /* 0 ok */
/** The command line (kernel path, then qemu -append's words) split on spaces into argv; returns argc. */
int sh_cmdline_args(char *buf, size_t cap, char **argv, int max);
void sh_exit(int code) __attribute__((noreturn));

/* called by startup.S */
void fg_qemu_exit(int code) __attribute__((noreturn));
void fg_qemu_fault(int kind, uint32_t lr) __attribute__((noreturn));

#endif /* SEMIHOST_H */
