#include "host_port.h"

#include <stdlib.h>
#include <string.h>

char *host_read_text(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    char *buf = NULL;
    size_t cap = 0, n = 0;
    if (!f)
        return NULL;
    for (;;) {
        size_t got;
        if (n + 4096 + 1 > cap) {
            char *nb;
            cap = cap ? cap * 2 : 8192;
            nb = realloc(buf, cap);
            if (!nb) {
                free(buf);
                fclose(f);
                return NULL;
            }
            buf = nb;
        }
        got = fread(buf + n, 1, cap - n - 1, f);
        n += got;
        if (got == 0)
            break;
    }
    fclose(f);
    buf[n] = '\0';
    if (len)
        *len = n;
    return buf;
}

int host_adc_open(host_adc_reader *r, const char *path, adc_format fmt)
{
    memset(r, 0, sizeof *r);
    r->fmt = fmt;
    if (strcmp(path, "-") == 0) {
        r->f = stdin;
        r->is_pipe = 1;
    } else {
        r->f = fopen(path, "rb");
    }
    return r->f ? 0 : -1;
}

int host_adc_next(host_adc_reader *r, const fg_adc_layout *l, int loop)
{
    const size_t bytes = ADC_FRAME_BYTES(l->chirps_per_frame, l->num_rx, l->num_samples);
    size_t got;
    if (bytes > r->cap) {
        int16_t *nb = realloc(r->buf, bytes);
        if (!nb)
            return -1;
        r->buf = nb;
        r->cap = bytes;
    }
    r->frame_bytes = bytes;
    got = fread(r->buf, 1, bytes, r->f);
    if (got < bytes && loop && !r->is_pipe && r->frames_read > 0) {
        rewind(r->f);
        got = fread(r->buf, 1, bytes, r->f);
    }
    if (got < bytes) {
        if (got > 0)
            fprintf(stderr, "adc: %zu trailing bytes are not a whole frame of %zu bytes: ignored\n", got, bytes);
        return 0;
    }
    if (adc_to_iq_inplace(r->buf, bytes / 4u, r->fmt) != FG_OK)
        return -1;
    r->frames_read++;
    return 1;
}

void host_adc_close(host_adc_reader *r)
{
    if (r->f && !r->is_pipe)
        fclose(r->f);
    free(r->buf);
    memset(r, 0, sizeof *r);
}

void host_feed_cli(fg_app *app, const char *text, size_t len)
{
    fg_app_cli_input(app, (const uint8_t *)text, len);
    if (len && text[len - 1] != '\n' && text[len - 1] != '\r')
        fg_app_cli_input(app, (const uint8_t *)"\n", 1);
}
