/* The unit tests under QEMU: qemu ... -kernel test_qemu.elf -append "VEC_DIR WIRE_DIR [DATA_DIR]";
 * semihosting carries the output, the vector files and the exit code. */
#include <string.h>

#include "armv7r_pmu.h"
#include "fg_test.h"
#include "semihost.h"

void tp_puts(const char *s) { sh_write0(s); }

long tp_read_file(const char *path, void *buf, size_t cap)
{
    const int fd = sh_open(path, 1);
    long len, got;
    if (fd < 0)
        return -1;
    len = sh_flen(fd);
    if (len < 0 || (size_t)len > cap) {
        sh_close(fd);
        return -1;
    }
    got = sh_read(fd, buf, (size_t)len);
    sh_close(fd);
    return got == len ? len : -1;
}

int main(void)
{
    static char cmd[768];
    char *tok[8];
    fg_test_ctx ctx;
    int n;
    memset(&ctx, 0, sizeof ctx);
    armv7r_pmu_enable();
    n = sh_cmdline_args(cmd, sizeof cmd, tok, 8);
    if (n < 3) {
        sh_write0("usage: -append \"VEC_DIR WIRE_DIR [DATA_DIR]\"\n");
        return 2;
    }
    ctx.vec_dir = tok[1];
    ctx.wire_dir = tok[2];
    ctx.data_dir = n > 3 ? tok[3] : NULL;
    sh_write0("unit tests on QEMU (Cortex-R4F build, versatilepb -cpu cortex-r5f)\n");
    return fg_run_all_tests(&ctx) ? 1 : 0;
}
