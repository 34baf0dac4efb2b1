/* Shared pieces of the host (POSIX) board: reading files, reading recorded ADC frames, feeding a
 * .cfg to the firmware application. */
#ifndef HOST_PORT_H
#define HOST_PORT_H

#include <stdio.h>

#include "adc_format.h"
#include "app.h"

/** Read a whole file into a malloc'd NUL-terminated buffer (host tools only); NULL on failure. */
char *host_read_text(const char *path, size_t *len);

/** Recorded ADC frames from a file or a pipe ("-" = stdin), frame after frame. */
typedef struct {
    FILE *f;
    int is_pipe;
    adc_format fmt;
    int16_t *buf;
    size_t frame_bytes, cap;
    unsigned long frames_read;
} host_adc_reader;

int host_adc_open(host_adc_reader *r, const char *path, adc_format fmt);
/** Read the next frame of ``layout`` into r->buf in the iq layout: 1 read, 0 end of input (a partial
 *  trailing frame counts as the end and is reported), -1 error. With ``loop`` a file starts over. */
int host_adc_next(host_adc_reader *r, const fg_adc_layout *layout, int loop);
void host_adc_close(host_adc_reader *r);

/** Feed text to the application's CLI line by line. */
void host_feed_cli(fg_app *app, const char *text, size_t len);

#endif /* HOST_PORT_H */
