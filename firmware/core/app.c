#include "app.h"

#include <string.h>

#include "version.h"

static void cli_write(void *ctx, const char *s, size_t n)
{
    fg_app *app = (fg_app *)ctx;
    if (app->port->cli_write)
        app->port->cli_write(app->port->ctx, (const uint8_t *)s, n);
}

static void app_stop(void *ctx)
{
    fg_app *app = (fg_app *)ctx;
    if (app->running && app->port->adc_stop)
        app->port->adc_stop(app->port->ctx);
    app->running = 0;
}

static int app_start(void *ctx, const fg_radar_cfg *cfg, fg_strbuf *err)
{
    fg_app *app = (fg_app *)ctx;
    const fg_board_port *port = app->port;
    fg_cfg_caps caps;
    fg_cfg_derived d;
    rangeproc_config rc;
    uint32_t t, r;
    fg_status st;
    caps.accumulator_bytes = sizeof app->acc.b;
    if (fg_cfg_check(cfg, &caps, &d, err) != FG_OK)
        return -1;
    memset(&rc, 0, sizeof rc);
    rc.num_samples = d.num_samples;
    rc.num_tx = d.num_tx_slots;
    rc.num_rx = d.num_rx;
    rc.num_loops = d.num_loops;
    rc.first_bin = (uint32_t)cfg->gate_first_bin;
    rc.num_bins = (uint32_t)cfg->gate_num_bins;
    rc.sg_window = (uint32_t)cfg->sg_window;
    rc.sg_order = (uint32_t)cfg->sg_order;
    rc.window = cfg->range_window ? RANGEPROC_WINDOW_HANN : RANGEPROC_WINDOW_RECT;
    for (t = 0; t < d.num_tx_slots; t++)
        for (r = 0; r < d.num_rx; r++)
            fg_cfg_channel_gain(cfg, d.tx_of_slot[t], r, &rc.gains[t * d.num_rx + r].re,
                                &rc.gains[t * d.num_rx + r].im);
    st = rangeproc_init_cf32(&app->rp, &rc, app->tables.b, sizeof app->tables.b);
    if (st == FG_OK)
        st = rangeproc_frame_init(&app->rp, &app->frame, app->acc.b, sizeof app->acc.b);
    if (st != FG_OK) {
        fg_sb_puts(err, "range processing could not be set up for this configuration");
        return -1;
    }
    if (d.chirps_per_frame > FG_APP_MAX_CHIRPS
        || timing_chirp_offsets(d.chirp_period_us, d.chirps_per_frame, port->tick_rate_hz, app->chirp_offsets)
               != FG_OK) {
        fg_sb_puts(err, "chirp offsets do not fit the timing TLV");
        return -1;
    }
    if (port->data_set_baud && port->data_set_baud(port->ctx, (uint32_t)cfg->data_baud) < 0) {
        fg_sb_puts(err, "the data port cannot run at ");
        fg_sb_int(err, cfg->data_baud);
        fg_sb_puts(err, " baud on this board");
        return -1;
    }
    app->d = d;
    app->layout.num_samples = d.num_samples;
    app->layout.num_rx = d.num_rx;
    app->layout.chirps_per_frame = d.chirps_per_frame;
    app->layout.num_frames = (uint32_t)cfg->frame_count;
    app->layout.frame_period_ms = d.frame_period_ms;
    app->layout.frame_period_ticks = timing_ms_to_ticks(d.frame_period_ms, port->tick_rate_hz);
    app->layout.iq_order = d.iq_order;
    app->frame_number = 0;
    memset(&app->stats, 0, sizeof app->stats);
    if (port->adc_start && port->adc_start(port->ctx, &app->layout) < 0) {
        fg_sb_puts(err, "the ADC source could not be started");
        return -1;
    }
    app->running = 1;
    return 0;
}

static int app_set_baud(void *ctx, long baud, fg_strbuf *err)
{
    fg_app *app = (fg_app *)ctx;
    if (app->port->data_set_baud && app->port->data_set_baud(app->port->ctx, (uint32_t)baud) < 0) {
        fg_sb_puts(err, "the data port of this board cannot run at ");
        fg_sb_int(err, baud);
        fg_sb_puts(err, " baud");
        return -1;
    }
    return 0;
}

static void app_ack(void *ctx)
{
    static const uint8_t ack[16] = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF,
                                    0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
    fg_app *app = (fg_app *)ctx;
    if (app->port->data_write)
        (void)app->port->data_write(app->port->ctx, ack, sizeof ack);
}

static void app_status(void *ctx, fg_strbuf *o)
{
    fg_app *app = (fg_app *)ctx;
    const fg_app_stats *s = &app->stats;
    fg_sb_puts(o, "Frames sent: ");
    fg_sb_uint(o, s->frames_sent);
    fg_sb_puts(o, "\r\nFrames dropped (data port busy): ");
    fg_sb_uint(o, s->frames_dropped_link);
    fg_sb_puts(o, "\r\nFrames dropped (ADC overrun): ");
    fg_sb_uint(o, s->frames_dropped_overrun);
    fg_sb_puts(o, "\r\nProcessing ticks per frame (last/max): ");
    fg_sb_uint(o, s->proc_ticks_last);
    fg_sb_puts(o, " / ");
    fg_sb_uint(o, s->proc_ticks_max);
    fg_sb_puts(o, "\r\nChirp accumulation ticks per frame (last/max): ");
    fg_sb_uint(o, s->chirp_ticks_last);
    fg_sb_puts(o, " / ");
    fg_sb_uint(o, s->chirp_ticks_max);
    fg_sb_puts(o, "\r\nTick rate (Hz): ");
    fg_sb_uint(o, app->port->tick_rate_hz);
    fg_sb_puts(o, "\r\n");
    if (app->running || app->cli.state == FG_SENSOR_STARTED) {
        fg_sb_puts(o, "Frame bytes: ");
        fg_sb_uint(o, app->d.frame_bytes);
        fg_sb_puts(o, " (");
        fg_sb_fixed(o, 100.0 * app->d.link_load, 1);
        fg_sb_puts(o, "% of the data line rate)\r\n");
    }
}

void fg_app_init(fg_app *app, const fg_board_port *port)
{
    memset(app, 0, sizeof *app);
    app->port = port;
    app->hooks.start = app_start;
    app->hooks.stop = app_stop;
    app->hooks.set_data_baud = app_set_baud;
    app->hooks.data_ack_ping = app_ack;
    app->hooks.status = app_status;
    app->hooks.board_name = port->name;
    app->hooks.sdk_version = port->sdk_version;
    fg_cli_init(&app->cli, &app->hooks, app, cli_write, app);
    timing_ext64_init(&app->clock);
    if (port->ticks32)
        (void)timing_ext64_update(&app->clock, port->ticks32(port->ctx));
}

void fg_app_banner(fg_app *app) { fg_cli_banner(&app->cli); }

void fg_app_cli_input(fg_app *app, const uint8_t *data, size_t n) { fg_cli_input(&app->cli, data, n); }

void fg_app_cli_lost(fg_app *app, uint32_t n) { fg_cli_input_lost(&app->cli, n); }

int fg_app_running(const fg_app *app) { return app->running; }

const fg_adc_layout *fg_app_layout(const fg_app *app) { return &app->layout; }

fg_status fg_app_adc_chirp(fg_app *app, uint32_t k, const int16_t *samples, fg_iq_order order)
{
    const fg_board_port *port = app->port;
    uint32_t t0 = 0;
    fg_status st;
    if (!app->running)
        return FG_ERR_STATE;
    if (k == 0 && app->frame.chirps) {   /* a new frame while the last one never ended */
        app->stats.frames_dropped_overrun++;
        rangeproc_frame_reset(&app->frame);
    }
    if (k == 0)
        app->chirp_ticks = 0;
    if (port->ticks32)
        t0 = port->ticks32(port->ctx);
    st = rangeproc_add_chirp(&app->rp, &app->frame, k, samples, order);
    if (port->ticks32)
        app->chirp_ticks += port->ticks32(port->ctx) - t0;
    if (st != FG_OK) {
        app->stats.frames_dropped_overrun++;
        rangeproc_frame_reset(&app->frame);
    }
    return st;
}

fg_status fg_app_adc_frame_end(fg_app *app, uint32_t start_ticks32)
{
    const fg_board_port *port = app->port;
    tlv_frame_info fi;
    size_t len = 0;
    uint32_t t0 = 0, dt;
    fg_status st;
    if (!app->running)
        return FG_ERR_STATE;
    if (port->ticks32)
        t0 = port->ticks32(port->ctx);
    st = rangeproc_process_cf32(&app->rp, &app->frame, app->work.b, sizeof app->work.b, app->profiles,
                                &app->sat_mask);
    rangeproc_frame_reset(&app->frame);
    if (st != FG_OK) {
        app->stats.frames_dropped_overrun++;
        return st;
    }
    memset(&fi, 0, sizeof fi);
    fi.version = FG_FIRMWARE_VERSION;
    fi.frame_number = app->frame_number++;
    fi.frame_start_ticks = timing_ext64_update(&app->clock, start_ticks32);
    fi.tick_rate_hz = port->tick_rate_hz;
    fi.num_chirps = app->d.chirps_per_frame;
    fi.chirp_offsets = app->chirp_offsets;
    fi.first_bin = app->rp.cfg.first_bin;
    fi.num_bins = app->rp.cfg.num_bins;
    fi.num_channels = app->d.num_channels;
    fi.saturation_mask = app->sat_mask;
    fi.profiles = app->profiles;
    st = tlv_pack_frame(&fi, app->tx.b, sizeof app->tx.b, &len);
    if (port->ticks32) {
        dt = port->ticks32(port->ctx) - t0;
        app->stats.proc_ticks_last = dt;
        if (dt > app->stats.proc_ticks_max)
            app->stats.proc_ticks_max = dt;
        app->stats.chirp_ticks_last = app->chirp_ticks;
        if (app->chirp_ticks > app->stats.chirp_ticks_max)
            app->stats.chirp_ticks_max = app->chirp_ticks;
    }
    if (st != FG_OK)
        return st;
    if (port->data_write && port->data_write(port->ctx, app->tx.b, len) < 0) {
        app->stats.frames_dropped_link++;
    } else {
        app->stats.frames_sent++;
    }
    if (app->layout.num_frames && app->frame_number >= app->layout.num_frames) {
        /* numFrames reached: the source stops; the CLI still needs sensorStop, as with the SDK */
        if (port->adc_stop)
            port->adc_stop(port->ctx);
        app->running = 0;
    }
    return FG_OK;
}

fg_status fg_app_adc_frame(fg_app *app, const int16_t *frame, fg_iq_order order, uint32_t start_ticks32)
{
    const size_t chirp_words = (size_t)app->layout.num_rx * app->layout.num_samples * 2u;
    uint32_t k;
    for (k = 0; k < app->layout.chirps_per_frame; k++) {
        fg_status st = fg_app_adc_chirp(app, k, frame + k * chirp_words, order);
        if (st != FG_OK)
            return st;
    }
    return fg_app_adc_frame_end(app, start_ticks32);
}

void fg_app_idle(fg_app *app)
{
    if (app->port->ticks32)
        (void)timing_ext64_update(&app->clock, app->port->ticks32(app->port->ctx));
}

const fg_app_stats *fg_app_get_stats(const fg_app *app) { return &app->stats; }
