#include "radar_cfg.h"

#include <string.h>

#include "iwr6843_limits.h"   /* generated: build/generated/ */
#include "tlv.h"

static const unsigned long k_data_bauds[] = IWR6843_LINK_DATA_BAUD_RATES;

void fg_cfg_defaults(fg_radar_cfg *c)
{
    uint32_t i;
    memset(c, 0, sizeof *c);
    c->dfe_output_mode = 1;
    c->rx_channel_en = 15;
    c->tx_channel_en = 5;
    c->adc_bits = 2;
    c->adc_output_fmt = 1;
    c->adcbuf_subframe = -1;
    c->adcbuf_output_fmt = 0;
    c->adcbuf_sample_swap = 1;
    c->adcbuf_chan_interleave = 1;
    c->adcbuf_chirp_threshold = 1;
    c->frame_loops = 1;
    c->frame_period_ms = 10.0;
    c->frame_trigger_select = 1;
    c->gui_monitor[0] = -1;
    for (i = 0; i < FG_CFG_COMP_ENTRIES; i++) {
        c->comp_q15[2 * i] = 32767;    /* "1 0" in Q15, saturated as the SDK does */
        c->comp_q15[2 * i + 1] = 0;
    }
    c->data_baud = 921600;
    c->gate_first_bin = 4;
    c->gate_num_bins = 16;
    c->sg_window = 7;
    c->sg_order = 2;
    c->range_window = 1;
    c->have = 0;
}

uint32_t fg_cfg_frame_bytes(uint32_t channels, uint32_t bins, uint32_t chirps)
{
    return (uint32_t)TLV_FRAME_BYTES(channels, bins, chirps);
}

void fg_cfg_channel_gain(const fg_radar_cfg *cfg, uint32_t tx, uint32_t rx, float *re, float *im)
{
    const uint32_t e = (tx - 1u) * 4u + rx;
    *re = (float)cfg->comp_q15[2 * e] / 32768.0f;
    *im = (float)cfg->comp_q15[2 * e + 1] / 32768.0f;
}

/* "<what> <value> <unit> is outside the IWR6843 range [lo, hi] <unit> (<limit>)" */
static fg_status range_err(fg_strbuf *err, const char *what, double v, double lo, double hi, const char *unit,
                           const char *limit)
{
    fg_sb_puts(err, what);
    fg_sb_putc(err, ' ');
    fg_sb_num(err, v, 7);
    fg_sb_puts(err, unit);
    fg_sb_puts(err, " is outside the IWR6843 range [");
    fg_sb_num(err, lo, 7);
    fg_sb_puts(err, ", ");
    fg_sb_num(err, hi, 7);
    fg_sb_puts(err, "]");
    fg_sb_puts(err, unit);
    fg_sb_puts(err, " (");
    fg_sb_puts(err, limit);
    fg_sb_puts(err, ")");
    return FG_ERR_ARG;
}

/* The generated header writes the TOML's values as float literals (0.1f is 0.10000000149 as a double):
 * a relative tolerance of 1e-6 keeps a value equal to the table's limit inside it. */
static int in_range(double v, double lo, double hi)
{
    const double tl = 1e-6 * (lo < 0 ? -lo : lo), th = 1e-6 * (hi < 0 ? -hi : hi);
    return v >= lo - tl && v <= hi + th;
}

#define CHECK_RANGE(what, v, lo, hi, unit, limit)                                                   \
    do {                                                                                         \
        if (!in_range((double)(v), (double)(lo), (double)(hi)))                                  \
            return range_err(err, what, (double)(v), (double)(lo), (double)(hi), unit, limit);   \
    } while (0)

fg_status fg_cfg_check_profile(const fg_profile_cfg *p, fg_strbuf *err)
{
    double end_ghz, sampling_end_us;
    CHECK_RANGE("profileCfg startFreq", p->start_freq_ghz, IWR6843_RF_FREQ_MIN_GHZ, IWR6843_RF_FREQ_MAX_GHZ,
                " GHz", "rf.freq_min_ghz/freq_max_ghz");
    CHECK_RANGE("profileCfg idleTime", p->idle_time_us, IWR6843_CHIRP_IDLE_TIME_MIN_US, 1e6, " us",
                "chirp.idle_time_min_us");
    CHECK_RANGE("profileCfg adcStartTime", p->adc_start_time_us, IWR6843_CHIRP_ADC_START_TIME_MIN_US,
                IWR6843_CHIRP_RAMP_END_TIME_MAX_US, " us", "chirp.adc_start_time_min_us");
    CHECK_RANGE("profileCfg rampEndTime", p->ramp_end_time_us, 0.0, IWR6843_CHIRP_RAMP_END_TIME_MAX_US, " us",
                "chirp.ramp_end_time_max_us");
    CHECK_RANGE("profileCfg txOutPower", p->tx_out_power, 0, IWR6843_RF_TX_BACKOFF_MAX_DB, " dB",
                "rf.tx_backoff_max_db");
    CHECK_RANGE("profileCfg freqSlopeConst", p->freq_slope_mhz_per_us, IWR6843_RF_SLOPE_MIN_MHZ_PER_US,
                IWR6843_RF_SLOPE_MAX_MHZ_PER_US, " MHz/us", "rf.slope_min/max_mhz_per_us");
    CHECK_RANGE("profileCfg numAdcSamples", p->num_adc_samples, IWR6843_ADC_SAMPLES_MIN,
                IWR6843_ADC_SAMPLES_MAX_4RX, " samples", "adc.samples_min/samples_max_4rx");
    CHECK_RANGE("profileCfg digOutSampleRate", p->dig_out_sample_rate_ksps, IWR6843_ADC_SAMPLE_RATE_MIN_KSPS,
                IWR6843_ADC_SAMPLE_RATE_MAX_KSPS, " ksps", "adc.sample_rate_min/max_ksps");
    CHECK_RANGE("profileCfg rxGain", p->rx_gain & 0x3F, 0, IWR6843_RF_RX_GAIN_MAX_DB, " dB",
                "rf.rx_gain_max_db, low 6 bits");
    if (p->num_adc_samples & (p->num_adc_samples - 1)) {
        fg_sb_puts(err, "profileCfg numAdcSamples ");
        fg_sb_int(err, p->num_adc_samples);
        fg_sb_puts(err, " is not a power of two (the firmware's N-point range FFT needs one: 64, 128, 256, "
                        "512 or 1024)");
        return FG_ERR_ARG;
    }
    end_ghz = p->start_freq_ghz + p->freq_slope_mhz_per_us * p->ramp_end_time_us * 1e-3;
    if (end_ghz > (double)IWR6843_RF_FREQ_MAX_GHZ + 1e-9) {
        fg_sb_puts(err, "ramp ends at ");
        fg_sb_fixed(err, end_ghz, 3);
        fg_sb_puts(err, " GHz = ");
        fg_sb_num(err, p->start_freq_ghz, 7);
        fg_sb_puts(err, " GHz + ");
        fg_sb_num(err, p->freq_slope_mhz_per_us, 7);
        fg_sb_puts(err, " MHz/us x ");
        fg_sb_num(err, p->ramp_end_time_us, 7);
        fg_sb_puts(err, " us, above the IWR6843 limit ");
        fg_sb_num(err, IWR6843_RF_FREQ_MAX_GHZ, 7);
        fg_sb_puts(err, " GHz (rf.freq_max_ghz)");
        return FG_ERR_ARG;
    }
    sampling_end_us = p->adc_start_time_us + (double)p->num_adc_samples / p->dig_out_sample_rate_ksps * 1e3;
    if (sampling_end_us > p->ramp_end_time_us + 1e-9) {
        fg_sb_puts(err, "sampling ends at ");
        fg_sb_fixed(err, sampling_end_us, 2);
        fg_sb_puts(err, " us (adc start ");
        fg_sb_num(err, p->adc_start_time_us, 7);
        fg_sb_puts(err, " us + ");
        fg_sb_int(err, p->num_adc_samples);
        fg_sb_puts(err, " samples / ");
        fg_sb_num(err, p->dig_out_sample_rate_ksps, 7);
        fg_sb_puts(err, " ksps), after the ramp end ");
        fg_sb_num(err, p->ramp_end_time_us, 7);
        fg_sb_puts(err, " us");
        return FG_ERR_ARG;
    }
    return FG_OK;
}

fg_status fg_cfg_check_data_baud(long baud, fg_strbuf *err)
{
    uint32_t i;
    for (i = 0; i < FG_ARRAY_LEN(k_data_bauds); i++)
        if ((unsigned long)baud == k_data_bauds[i])
            return FG_OK;
    fg_sb_puts(err, "data port baud rate ");
    fg_sb_int(err, baud);
    fg_sb_puts(err, " is not supported (");
    for (i = 0; i < FG_ARRAY_LEN(k_data_bauds); i++) {
        if (i)
            fg_sb_puts(err, ", ");
        fg_sb_uint(err, k_data_bauds[i]);
    }
    fg_sb_puts(err, "; link.data_baud_rates)");
    return FG_ERR_ARG;
}

fg_status fg_cfg_check_sg(long window, long order, fg_strbuf *err)
{
    if (window == 0) {
        if (order == 0)
            return FG_OK;
        fg_sb_puts(err, "sgFilterCfg: polyOrder must be 0 when windowLength is 0 (filter off)");
        return FG_ERR_ARG;
    }
    if (window < 3 || window > 31 || !(window & 1)) {
        fg_sb_puts(err, "sgFilterCfg windowLength ");
        fg_sb_int(err, window);
        fg_sb_puts(err, " must be odd, in 3..31 (0 = off)");
        return FG_ERR_ARG;
    }
    if (order < 0 || order >= window) {
        fg_sb_puts(err, "sgFilterCfg polyOrder ");
        fg_sb_int(err, order);
        fg_sb_puts(err, " must be in 0..");
        fg_sb_int(err, window - 1);
        return FG_ERR_ARG;
    }
    return FG_OK;
}

static int popcount(long v)
{
    int n = 0;
    for (; v; v &= v - 1)
        n++;
    return n;
}

static int tx_of_mask(long m) { return m == 1 ? 1 : m == 2 ? 2 : m == 4 ? 3 : 0; }

static fg_status fail(fg_strbuf *err, const char *msg)
{
    fg_sb_puts(err, msg);
    return FG_ERR_ARG;
}

fg_status fg_cfg_check(const fg_radar_cfg *c, const fg_cfg_caps *caps, fg_cfg_derived *d, fg_strbuf *err)
{
    const fg_profile_cfg *p = NULL;
    fg_cfg_derived dd;
    long k;
    double active_us, fps, line_rate, budget, if_need_mhz, if_avail_mhz;
    uint32_t m;
    memset(&dd, 0, sizeof dd);
    if (c->dfe_output_mode != 1)
        return fail(err, "dfeDataOutputMode: only frame mode (1) is supported");
    if (c->rx_channel_en != 15)
        return fail(err, "channelCfg rxChannelEn must be 15: the imaging chain needs all 4 RX");
    if (c->tx_channel_en < 1 || c->tx_channel_en > 7)
        return fail(err, "channelCfg txChannelEn must be a TX mask in 1..7");
    if (c->cascading != 0)
        return fail(err, "channelCfg cascading must be 0 (single chip)");
    if (c->adc_bits != 2 || c->adc_output_fmt != 1)
        return fail(err, "adcCfg must be 2 1 (16-bit ADC, complex 1x output)");
    if (c->adcbuf_output_fmt != 0)
        return fail(err, "adcbufCfg adcOutputFmt must be 0 (complex)");
    if (c->adcbuf_chan_interleave != 1)
        return fail(err, "adcbufCfg ChanInterleave must be 1 (non-interleaved; the xWR68xx has no interleaved mode)");
    if (c->low_power_adc_mode != 0)
        return fail(err, "lowPower adcMode must be 0 (regular ADC mode)");

    /* frame and chirps */
    if (c->frame_chirp_start < 0 || c->frame_chirp_end < c->frame_chirp_start
        || c->frame_chirp_end >= (long)FG_CFG_MAX_CHIRPS)
        return fail(err, "frameCfg chirpStartIdx/chirpEndIdx must satisfy 0 <= start <= end < 32");
    dd.num_tx_slots = (uint32_t)(c->frame_chirp_end - c->frame_chirp_start + 1);
    if (dd.num_tx_slots > FG_CFG_MAX_TX_SLOTS) {
        fg_sb_puts(err, "frameCfg uses ");
        fg_sb_uint(err, dd.num_tx_slots);
        fg_sb_puts(err, " chirps per loop; the firmware takes 1 to 3 (one TDM chirp per TX)");
        return FG_ERR_ARG;
    }
    for (k = c->frame_chirp_start; k <= c->frame_chirp_end; k++) {
        const fg_chirp_cfg *ch = &c->chirps[k];
        const fg_profile_cfg *cp;
        if (!ch->defined) {
            fg_sb_puts(err, "frameCfg uses chirp ");
            fg_sb_int(err, k);
            fg_sb_puts(err, ", which no chirpCfg defines");
            return FG_ERR_ARG;
        }
        if (ch->profile_id < 0 || ch->profile_id >= (long)FG_CFG_MAX_PROFILES
            || !c->profiles[ch->profile_id].defined) {
            fg_sb_puts(err, "chirp ");
            fg_sb_int(err, k);
            fg_sb_puts(err, " uses profile ");
            fg_sb_int(err, ch->profile_id);
            fg_sb_puts(err, ", which no profileCfg defines");
            return FG_ERR_ARG;
        }
        cp = &c->profiles[ch->profile_id];
        if (p && cp != p)
            return fail(err, "all chirps of the frame must use the same profile (identical chirps)");
        p = cp;
        if (ch->start_freq_var_mhz != 0.0 || ch->freq_slope_var_khz_per_us != 0.0 || ch->idle_time_var_us != 0.0
            || ch->adc_start_time_var_us != 0.0) {
            fg_sb_puts(err, "chirp ");
            fg_sb_int(err, k);
            fg_sb_puts(err, ": per-chirp variations must be 0 (the range chain assumes identical chirps)");
            return FG_ERR_ARG;
        }
        if (popcount(ch->tx_enable) != 1 || tx_of_mask(ch->tx_enable) == 0) {
            fg_sb_puts(err, "chirp ");
            fg_sb_int(err, k);
            fg_sb_puts(err, " enables TX mask ");
            fg_sb_int(err, ch->tx_enable);
            fg_sb_puts(err, ": TDM needs exactly one TX per chirp (1, 2 or 4)");
            return FG_ERR_ARG;
        }
        if (!(c->tx_channel_en & ch->tx_enable)) {
            fg_sb_puts(err, "chirp ");
            fg_sb_int(err, k);
            fg_sb_puts(err, " uses TX");
            fg_sb_int(err, tx_of_mask(ch->tx_enable));
            fg_sb_puts(err, ", which channelCfg txChannelEn ");
            fg_sb_int(err, c->tx_channel_en);
            fg_sb_puts(err, " does not enable");
            return FG_ERR_ARG;
        }
        dd.tx_of_slot[k - c->frame_chirp_start] = (uint32_t)tx_of_mask(ch->tx_enable);
    }
    if (fg_cfg_check_profile(p, err) != FG_OK)
        return FG_ERR_ARG;
    CHECK_RANGE("frameCfg numLoops", c->frame_loops, 1, IWR6843_FRAME_LOOPS_MAX, "", "frame.loops_max");
    if ((long)dd.num_tx_slots * c->frame_loops > IWR6843_FRAME_CHIRPS_MAX)
        return fail(err, "frameCfg: chirps per frame exceed frame.chirps_max");
    if (c->frame_count < 0 || c->frame_count > 65535)
        return fail(err, "frameCfg numFrames must be in 0..65535 (0 = until sensorStop)");
    CHECK_RANGE("frameCfg framePeriodicity", c->frame_period_ms, IWR6843_FRAME_PERIOD_MIN_MS,
                IWR6843_FRAME_PERIOD_MAX_MS, " ms", "frame.period_min/max_ms");
    if (c->frame_trigger_select != 1)
        return fail(err, "frameCfg triggerSelect must be 1 (software trigger)");
    dd.profile = p;
    dd.num_rx = 4;
    dd.num_loops = (uint32_t)c->frame_loops;
    dd.chirps_per_frame = dd.num_tx_slots * dd.num_loops;
    dd.num_channels = dd.num_tx_slots * dd.num_rx;
    dd.num_samples = (uint32_t)p->num_adc_samples;
    dd.chirp_period_us = p->idle_time_us + p->ramp_end_time_us;
    dd.frame_period_ms = c->frame_period_ms;
    active_us = (double)dd.chirps_per_frame * dd.chirp_period_us;
    if (active_us + IWR6843_FRAME_IDLE_MIN_US > c->frame_period_ms * 1e3) {
        fg_sb_uint(err, dd.chirps_per_frame);
        fg_sb_puts(err, " chirps x ");
        fg_sb_num(err, dd.chirp_period_us, 7);
        fg_sb_puts(err, " us = ");
        fg_sb_num(err, active_us, 7);
        fg_sb_puts(err, " us plus the ");
        fg_sb_num(err, IWR6843_FRAME_IDLE_MIN_US, 7);
        fg_sb_puts(err, " us inter-frame minimum exceed the frame period ");
        fg_sb_num(err, c->frame_period_ms, 7);
        fg_sb_puts(err, " ms (frame.idle_min_us)");
        return FG_ERR_ARG;
    }
    if (caps && (size_t)dd.num_samples * dd.num_channels * 8u > caps->accumulator_bytes) {
        fg_sb_uint(err, dd.num_channels);
        fg_sb_puts(err, " channels x ");
        fg_sb_uint(err, dd.num_samples);
        fg_sb_puts(err, " samples need ");
        fg_sb_uint(err, (unsigned long long)dd.num_samples * dd.num_channels * 8u);
        fg_sb_puts(err, " bytes of frame accumulators; this board has ");
        fg_sb_uint(err, caps->accumulator_bytes);
        return FG_ERR_ARG;
    }

    /* range gate, IF bandwidth */
    if (c->gate_num_bins < 1 || c->gate_num_bins > IWR6843_GATE_MAX_BINS) {
        fg_sb_puts(err, "rangeGateCfg numBins ");
        fg_sb_int(err, c->gate_num_bins);
        fg_sb_puts(err, " is outside [1, ");
        fg_sb_int(err, IWR6843_GATE_MAX_BINS);
        fg_sb_puts(err, "] (gate.max_bins)");
        return FG_ERR_ARG;
    }
    if (c->gate_first_bin < 1 || c->gate_first_bin + c->gate_num_bins > p->num_adc_samples) {
        fg_sb_puts(err, "rangeGateCfg: bins ");
        fg_sb_int(err, c->gate_first_bin);
        fg_sb_puts(err, "..");
        fg_sb_int(err, c->gate_first_bin + c->gate_num_bins - 1);
        fg_sb_puts(err, " must lie in 1..");
        fg_sb_int(err, p->num_adc_samples - 1);
        return FG_ERR_ARG;
    }
    /* the gate's far edge (bin b0 + M) is a beat frequency of (b0 + M) / N * Fs */
    if_need_mhz = (double)(c->gate_first_bin + c->gate_num_bins) / (double)p->num_adc_samples
                  * p->dig_out_sample_rate_ksps * 1e-3;
    if_avail_mhz = (double)IWR6843_ADC_IF_BANDWIDTH_FRACTION * p->dig_out_sample_rate_ksps * 1e-3;
    if (if_avail_mhz > (double)IWR6843_ADC_IF_BANDWIDTH_MAX_MHZ)
        if_avail_mhz = (double)IWR6843_ADC_IF_BANDWIDTH_MAX_MHZ;
    if (if_need_mhz > if_avail_mhz + 1e-12) {
        fg_sb_puts(err, "the gate reaches bin ");
        fg_sb_int(err, c->gate_first_bin + c->gate_num_bins);
        fg_sb_puts(err, ", a beat frequency of ");
        fg_sb_fixed(err, if_need_mhz, 2);
        fg_sb_puts(err, " MHz, above the usable IF bandwidth ");
        fg_sb_fixed(err, if_avail_mhz, 2);
        fg_sb_puts(err, " MHz (adc.if_bandwidth_max_mhz, adc.if_bandwidth_fraction)");
        return FG_ERR_ARG;
    }
    if (fg_cfg_check_sg(c->sg_window, c->sg_order, err) != FG_OK)
        return FG_ERR_ARG;
    if (c->sg_window > p->num_adc_samples)
        return fail(err, "sgFilterCfg windowLength exceeds numAdcSamples");
    if (c->range_window != 0 && c->range_window != 1)
        return fail(err, "rangeWindowCfg type must be 0 (rectangular) or 1 (periodic Hann)");

    /* link budget (docs/design.md §3) */
    if (fg_cfg_check_data_baud(c->data_baud, err) != FG_OK)
        return FG_ERR_ARG;
    fps = 1e3 / c->frame_period_ms;
    line_rate = (double)c->data_baud / (double)IWR6843_LINK_BITS_PER_BYTE;
    budget = (double)IWR6843_LINK_BUDGET_FRACTION * line_rate / fps;
    dd.frame_bytes = fg_cfg_frame_bytes(dd.num_channels, (uint32_t)c->gate_num_bins, dd.chirps_per_frame);
    dd.link_load = (double)dd.frame_bytes * fps / line_rate;
    for (m = 0; m < IWR6843_GATE_MAX_BINS && fg_cfg_frame_bytes(dd.num_channels, m + 1, dd.chirps_per_frame) <= budget;)
        m++;
    dd.max_gate_bins = m;
    if (dd.link_load > (double)IWR6843_LINK_BUDGET_FRACTION + 1e-9) {
        fg_sb_int(err, c->gate_num_bins);
        fg_sb_puts(err, " bins make ");
        fg_sb_uint(err, dd.frame_bytes);
        fg_sb_puts(err, " B frames; at ");
        fg_sb_num(err, fps, 6);
        fg_sb_puts(err, " fps that is ");
        fg_sb_fixed(err, (double)dd.frame_bytes * fps, 0);
        fg_sb_puts(err, " B/s = ");
        fg_sb_fixed(err, 100.0 * dd.link_load, 1);
        fg_sb_puts(err, "% of the ");
        fg_sb_int(err, c->data_baud);
        fg_sb_puts(err, " baud line rate, over the ");
        fg_sb_fixed(err, 100.0 * (double)IWR6843_LINK_BUDGET_FRACTION, 0);
        fg_sb_puts(err, "% budget (at most ");
        fg_sb_uint(err, dd.max_gate_bins);
        fg_sb_puts(err, " bins; link.budget_fraction)");
        return FG_ERR_ARG;
    }
    dd.iq_order = c->adcbuf_sample_swap ? FG_IQ_Q_FIRST : FG_IQ_I_FIRST;
    if (d)
        *d = dd;
    return FG_OK;
}
