/* fgdevice: the firmware as a host program, for the recorded-frame emulator (tools/, links issue).
 *
 *   fgdevice --adc FILE|- [--adc-format iq|dca1000] [--cli-port P] [--data-port P] [--host ADDR]
 *            [--loop] [--exit-on-eof] [--tick-rate HZ] [--no-line-rate]
 *
 * The CLI and the data port are TCP servers on ADDR (default 127.0.0.1; port 0 = any free port); the
 * line "fgdevice: listening cli=ADDR:P data=ADDR:Q clock0_ns=T" on stdout says where (T: CLOCK_MONOTONIC at
 * tick 0). One client per port (a new one replaces the old). After sensorStart, one recorded ADC frame
 * is read per frame period (file or pipe, in the layout of --adc-format) and goes through the same
 * application code as on the radar.
 * The data port emulates the UART's line rate (configDataPort's baud, 8N1): a frame offered while the
 * previous one is still "on the wire" is dropped and counted, as the firmware does on the board.
 * The tick counter is CLOCK_MONOTONIC scaled to --tick-rate (default 200 MHz), low 32 bits. */
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "host_port.h"

#define TXQ_BYTES (256u * 1024u)

typedef struct {
    int lcli, ldata, cli, data;
    uint64_t t0_ns;
    uint32_t tick_rate;
    uint32_t baud;
    int line_rate;
    uint64_t wire_free_ns;          /* when the emulated UART finishes the bytes it holds */
    uint64_t frame_ns;              /* scheduled start of the frame being sent (the device's time) */
    uint8_t *txq;
    size_t txq_len;
    host_adc_reader rd;
    int loop, exit_on_eof, adc_on, adc_eof;
    uint64_t period_ns, next_ns;
    uint64_t frames_skipped;        /* slots lost because this host fell behind (reported on stderr) */
    fg_adc_layout layout;
} dev_t_;

static volatile sig_atomic_t g_stop;
static void on_signal(int s) { (void)s; g_stop = 1; }

static uint64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

static uint64_t ns_to_ticks(const dev_t_ *d, uint64_t ns)
{
    const uint64_t t = ns - d->t0_ns;
    return t / 1000000000ull * d->tick_rate + t % 1000000000ull * d->tick_rate / 1000000000ull;
}

static uint32_t d_ticks(void *ctx) { return (uint32_t)ns_to_ticks((dev_t_ *)ctx, now_ns()); }

static void send_all(int *fd, const uint8_t *p, size_t n)
{
    while (*fd >= 0 && n) {
        ssize_t w = send(*fd, p, n, MSG_NOSIGNAL);
        if (w < 0 && (errno == EINTR))
            continue;
        if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            struct pollfd pf = {*fd, POLLOUT, 0};
            poll(&pf, 1, 100);
            continue;
        }
        if (w <= 0) {
            close(*fd);
            *fd = -1;
            return;
        }
        p += w;
        n -= (size_t)w;
    }
}

static void d_cli(void *ctx, const uint8_t *p, size_t n) { send_all(&((dev_t_ *)ctx)->cli, p, n); }

static void flush_txq(dev_t_ *d)
{
    while (d->data >= 0 && d->txq_len) {
        ssize_t w = send(d->data, d->txq, d->txq_len, MSG_NOSIGNAL | MSG_DONTWAIT);
        if (w < 0 && errno == EINTR)
            continue;
        if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
            return;
        if (w <= 0) {
            close(d->data);
            d->data = -1;
            d->txq_len = 0;
            return;
        }
        memmove(d->txq, d->txq + w, d->txq_len - (size_t)w);
        d->txq_len -= (size_t)w;
    }
    if (d->data < 0)
        d->txq_len = 0;   /* nobody listens: the UART sends into the void */
}

static int d_data(void *ctx, const uint8_t *p, size_t n)
{
    dev_t_ *d = (dev_t_ *)ctx;
    /* the wire is modelled on the device's own time line (frames at their scheduled starts), so a host
     * that is late running this loop does not make frames collide that would not on the radar */
    const uint64_t t = d->frame_ns ? d->frame_ns : now_ns();
    if (d->line_rate) {
        if (t < d->wire_free_ns)
            return -1;   /* the previous frame is still on the wire */
        d->wire_free_ns = t + (uint64_t)n * 10u * 1000000000ull / d->baud;
    }
    if (d->data < 0)
        return 0;
    if (d->txq_len + n > TXQ_BYTES)
        return -1;       /* the host is not reading: drop rather than block the radar */
    memcpy(d->txq + d->txq_len, p, n);
    d->txq_len += n;
    flush_txq(d);
    return 0;
}

static int d_baud(void *ctx, uint32_t b)
{
    ((dev_t_ *)ctx)->baud = b;
    return 0;
}

static int d_adc_start(void *ctx, const fg_adc_layout *l)
{
    dev_t_ *d = (dev_t_ *)ctx;
    d->layout = *l;
    d->period_ns = (uint64_t)(l->frame_period_ms * 1e6 + 0.5);
    d->next_ns = now_ns() + d->period_ns;
    d->adc_on = 1;
    return 0;
}

static void d_adc_stop(void *ctx) { ((dev_t_ *)ctx)->adc_on = 0; }

static int listen_on(const char *host, int port, int *actual)
{
    struct sockaddr_in a;
    socklen_t al = sizeof a;
    int fd = socket(AF_INET, SOCK_STREAM, 0), one = 1;
    if (fd < 0)
        return -1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)port);
    if (inet_pton(AF_INET, host, &a.sin_addr) != 1 || bind(fd, (struct sockaddr *)&a, sizeof a) < 0
        || listen(fd, 2) < 0) {
        close(fd);
        return -1;
    }
    getsockname(fd, (struct sockaddr *)&a, &al);
    *actual = ntohs(a.sin_port);
    return fd;
}

static int accept_one(int lfd, int *cur)
{
    int fd = accept(lfd, NULL, NULL), one = 1;
    if (fd < 0)
        return -1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    if (*cur >= 0)
        close(*cur);
    *cur = fd;
    return fd;
}

static void usage(void)
{
    fprintf(stderr, "usage: fgdevice --adc FILE|- [--adc-format iq|dca1000] [--cli-port P] [--data-port P] "
                    "[--host ADDR] [--loop] [--exit-on-eof] [--tick-rate HZ] [--no-line-rate]\n");
}

int main(int argc, char **argv)
{
    static fg_app app;
    static dev_t_ d;
    fg_board_port port;
    const char *adc = NULL, *host = "127.0.0.1";
    int cli_port = 5555, data_port = 5556, fmt = ADC_FORMAT_IQ, i, pc, pd;
    unsigned long rate = 200000000ul;
    memset(&d, 0, sizeof d);
    d.cli = d.data = -1;
    d.line_rate = 1;
    d.baud = 921600;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--loop") == 0) {
            d.loop = 1;
            continue;
        }
        if (strcmp(a, "--exit-on-eof") == 0) {
            d.exit_on_eof = 1;
            continue;
        }
        if (strcmp(a, "--no-line-rate") == 0) {
            d.line_rate = 0;
            continue;
        }
        if (!v) {
            usage();
            return 2;
        }
        if (strcmp(a, "--adc") == 0)
            adc = v;
        else if (strcmp(a, "--adc-format") == 0 && (fmt = adc_format_from_name(v)) >= 0)
            ;
        else if (strcmp(a, "--cli-port") == 0)
            cli_port = atoi(v);
        else if (strcmp(a, "--data-port") == 0)
            data_port = atoi(v);
        else if (strcmp(a, "--host") == 0)
            host = v;
        else if (strcmp(a, "--tick-rate") == 0)
            rate = strtoul(v, NULL, 10);
        else {
            usage();
            return 2;
        }
        i++;
    }
    if (!adc || fmt < 0 || rate == 0 || rate > 0xFFFFFFFFul) {
        usage();
        return 2;
    }
    d.txq = malloc(TXQ_BYTES);
    if (!d.txq || host_adc_open(&d.rd, adc, (adc_format)fmt) < 0) {
        fprintf(stderr, "fgdevice: cannot read %s: %s\n", adc, strerror(errno));
        return 2;
    }
    d.lcli = listen_on(host, cli_port, &pc);
    d.ldata = listen_on(host, data_port, &pd);
    if (d.lcli < 0 || d.ldata < 0) {
        fprintf(stderr, "fgdevice: cannot listen on %s:%d / %d: %s\n", host, cli_port, data_port, strerror(errno));
        return 2;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);
    d.t0_ns = now_ns();
    d.tick_rate = (uint32_t)rate;
    memset(&port, 0, sizeof port);
    port.name = "host";
    port.sdk_version = "00.00.00.00";
    port.ctx = &d;
    port.tick_rate_hz = d.tick_rate;
    port.ticks32 = d_ticks;
    port.cli_write = d_cli;
    port.data_write = d_data;
    port.data_set_baud = d_baud;
    port.adc_start = d_adc_start;
    port.adc_stop = d_adc_stop;
    fg_app_init(&app, &port);
    /* clock0_ns: CLOCK_MONOTONIC at tick 0, so a supervisor on this host (the emulator) can place frames
     * on its own clock exactly instead of estimating it from arrival times */
    printf("fgdevice: listening cli=%s:%d data=%s:%d clock0_ns=%llu\n", host, pc, host, pd,
           (unsigned long long)d.t0_ns);
    fflush(stdout);

    while (!g_stop) {
        struct pollfd pf[4];
        int n = 0, timeout = 100, k;
        const uint64_t t = now_ns();
        if (d.adc_on && !d.adc_eof)
            timeout = d.next_ns > t ? (int)((d.next_ns - t) / 1000000ull) : 0;
        if (d.txq_len && timeout > 5)
            timeout = 5;
        pf[n].fd = d.lcli, pf[n++].events = POLLIN;
        pf[n].fd = d.ldata, pf[n++].events = POLLIN;
        pf[n].fd = d.cli, pf[n++].events = POLLIN;
        pf[n].fd = d.data, pf[n++].events = (short)(POLLIN | (d.txq_len ? POLLOUT : 0));
        if (poll(pf, (nfds_t)n, timeout) < 0 && errno != EINTR)
            break;
        if (pf[0].revents & POLLIN && accept_one(d.lcli, &d.cli) >= 0)
            fg_app_banner(&app);
        if (pf[1].revents & POLLIN)
            accept_one(d.ldata, &d.data);
        if (d.cli >= 0 && (pf[2].revents & (POLLIN | POLLHUP | POLLERR))) {
            uint8_t buf[4096];
            ssize_t r = recv(d.cli, buf, sizeof buf, 0);
            if (r <= 0) {
                close(d.cli);
                d.cli = -1;
            } else {
                fg_app_cli_input(&app, buf, (size_t)r);
            }
        }
        if (d.data >= 0 && (pf[3].revents & (POLLIN | POLLHUP | POLLERR))) {
            uint8_t sink[256];   /* the data port is output only: discard, notice a hang-up */
            ssize_t r = recv(d.data, sink, sizeof sink, MSG_DONTWAIT);
            if (r == 0 || (r < 0 && errno != EAGAIN && errno != EWOULDBLOCK)) {
                close(d.data);
                d.data = -1;
            }
        }
        flush_txq(&d);
        fg_app_idle(&app);
        /* frames due: one per period */
        for (k = 0; d.adc_on && !d.adc_eof && fg_app_running(&app) && now_ns() >= d.next_ns && k < 4; k++) {
            const uint32_t start = (uint32_t)ns_to_ticks(&d, d.next_ns);
            int got = host_adc_next(&d.rd, fg_app_layout(&app), d.loop);
            if (got <= 0) {
                fprintf(stderr, "fgdevice: ADC input ended after %lu frame(s)\n", d.rd.frames_read);
                d.adc_eof = 1;
                if (d.exit_on_eof)
                    g_stop = 1;
                break;
            }
            d.frame_ns = d.next_ns;
            fg_app_adc_frame(&app, d.rd.buf, FG_IQ_I_FIRST, start);
            d.frame_ns = 0;
            d.next_ns += d.period_ns;
            if (now_ns() > d.next_ns + 2 * d.period_ns) {
                /* this host fell behind by whole periods: those frames are lost as on a board whose
                 * chain overran — their ADC frames and frame numbers go with their time slots, so
                 * every frame sent keeps the data, the number and the start tick of one slot */
                const uint64_t behind = (now_ns() - d.next_ns) / d.period_ns;
                uint64_t j;
                for (j = 0; j < behind && !d.adc_eof; j++) {
                    if (host_adc_next(&d.rd, fg_app_layout(&app), d.loop) <= 0)
                        d.adc_eof = 1;
                    app.frame_number++;
                }
                d.next_ns += behind * d.period_ns;
                d.frames_skipped += behind;
                fprintf(stderr, "fgdevice: fell behind: %llu frame(s) skipped (%llu in all)\n",
                        (unsigned long long)behind, (unsigned long long)d.frames_skipped);
            }
        }
    }
    /* let the last frames out */
    for (i = 0; i < 100 && d.txq_len && d.data >= 0; i++) {
        struct pollfd pf = {d.data, POLLOUT, 0};
        poll(&pf, 1, 10);
        flush_txq(&d);
    }
    host_adc_close(&d.rd);
    free(d.txq);
    if (d.cli >= 0)
        close(d.cli);
    if (d.data >= 0)
        close(d.data);
    return 0;
}
