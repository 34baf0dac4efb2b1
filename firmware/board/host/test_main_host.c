/* Host runner of the unit tests: test_host VEC_DIR WIRE_DIR [DATA_DIR] */
#include <stdio.h>

#include "fg_test.h"

void tp_puts(const char *s) { fputs(s, stdout); }

long tp_read_file(const char *path, void *buf, size_t cap)
{
    FILE *f = fopen(path, "rb");
    size_t n;
    int extra;
    if (!f)
        return -1;
    n = fread(buf, 1, cap, f);
    extra = fgetc(f);
    fclose(f);
    return extra == EOF ? (long)n : -1;
}

int main(int argc, char **argv)
{
    fg_test_ctx ctx = {0};
    if (argc < 3) {
        fprintf(stderr, "usage: %s VEC_DIR WIRE_DIR [DATA_DIR]\n", argv[0]);
        return 2;
    }
    ctx.vec_dir = argv[1];
    ctx.wire_dir = argv[2];
    ctx.data_dir = argc > 3 ? argv[3] : NULL;
    return fg_run_all_tests(&ctx) ? 1 : 0;
}
