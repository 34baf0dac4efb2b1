/* The radar configuration as the TI mmWave SDK demo CLI sets it (same parameters, order and units),
 * plus the project's commands, and its validation against the IWR6843 limits table
 * (build/generated/iwr6843_limits.h, generated from host/fusegrasp/config/iwr6843_limits.toml — the
 * same table host/fusegrasp/config/validate.py reads). Every refusal writes a message with the figures
 * and the limit it broke. */
#ifndef RADAR_CFG_H
#define RADAR_CFG_H

#include <stdbool.h>
#include "fg_str.h"
#include "fg_types.h"

#define FG_CFG_MAX_PROFILES 4u      /* RL_MAX_PROFILES_CNT */
#define FG_CFG_MAX_CHIRPS 32u       /* chirpCfg indices the firmware stores */
#define FG_CFG_MAX_TX_SLOTS 3u      /* chirps per loop (one TX each, TDM) */
#define FG_CFG_COMP_ENTRIES 12u     /* compRangeBiasAndRxChanPhase: 3 TX x 4 RX, TX-major */

/** Bits of fg_radar_cfg.have: which commands were given. */
enum {
    FG_HAVE_DFE = 1u << 0,
    FG_HAVE_CHANNEL = 1u << 1,
    FG_HAVE_ADC = 1u << 2,
    FG_HAVE_ADCBUF = 1u << 3,
    FG_HAVE_PROFILE = 1u << 4,
    FG_HAVE_CHIRP = 1u << 5,
    FG_HAVE_FRAME = 1u << 6,
    FG_HAVE_LOWPOWER = 1u << 7,
    FG_HAVE_GUI = 1u << 8,
    FG_HAVE_COMP = 1u << 9,
    FG_HAVE_DATAPORT = 1u << 10,
    FG_HAVE_GATE = 1u << 11,
    FG_HAVE_SG = 1u << 12,
    FG_HAVE_WINDOW = 1u << 13,
    FG_HAVE_FLUSH = 1u << 14
};
/** Commands a first sensorStart needs (the others have defaults: docs/cli.md). */
#define FG_HAVE_MANDATORY (FG_HAVE_DFE | FG_HAVE_CHANNEL | FG_HAVE_ADC | FG_HAVE_ADCBUF | FG_HAVE_PROFILE \
                           | FG_HAVE_CHIRP | FG_HAVE_FRAME)

typedef struct {
    bool defined;
    long id;
    double start_freq_ghz, idle_time_us, adc_start_time_us, ramp_end_time_us;
    long tx_out_power, tx_phase_shifter;
    double freq_slope_mhz_per_us, tx_start_time_us;
    long num_adc_samples;
    double dig_out_sample_rate_ksps;
    long hpf_corner_freq1, hpf_corner_freq2, rx_gain;
} fg_profile_cfg;

typedef struct {
    bool defined;
    long profile_id;
    double start_freq_var_mhz, freq_slope_var_khz_per_us, idle_time_var_us, adc_start_time_var_us;
    long tx_enable;
} fg_chirp_cfg;

typedef struct {
    long dfe_output_mode;
    long rx_channel_en, tx_channel_en, cascading;
    long adc_bits, adc_output_fmt;
    long adcbuf_subframe, adcbuf_output_fmt, adcbuf_sample_swap, adcbuf_chan_interleave, adcbuf_chirp_threshold;
    fg_profile_cfg profiles[FG_CFG_MAX_PROFILES];
    fg_chirp_cfg chirps[FG_CFG_MAX_CHIRPS];
    long frame_chirp_start, frame_chirp_end, frame_loops, frame_count;
    double frame_period_ms;
    long frame_trigger_select;
    double frame_trigger_delay_ms;
    long low_power_dont_care, low_power_adc_mode;
    long gui_monitor[7];
    double range_bias_m;
    int16_t comp_q15[2 * FG_CFG_COMP_ENTRIES];   /**< re, im pairs, TX-major: (tx-1)*4 + rx */
    long data_baud, data_ack_ping;
    long gate_first_bin, gate_num_bins;
    long sg_window, sg_order;
    long range_window;                           /**< 0 rect, 1 periodic Hann */
    uint32_t have;                               /**< FG_HAVE_* */
} fg_radar_cfg;

/** Quantities the firmware runs on, derived from a configuration that passed fg_cfg_check. */
typedef struct {
    const fg_profile_cfg *profile;
    uint32_t num_tx_slots;                  /**< chirps per loop */
    uint32_t tx_of_slot[FG_CFG_MAX_TX_SLOTS]; /**< TX number (1..3) of each chirp slot */
    uint32_t num_rx;
    uint32_t num_loops;
    uint32_t chirps_per_frame;
    uint32_t num_channels;
    uint32_t num_samples;
    double chirp_period_us;
    double frame_period_ms;
    uint32_t frame_bytes;
    double link_load;                       /**< share of the data line rate the stream uses */
    uint32_t max_gate_bins;                 /**< largest gate inside the link budget */
    fg_iq_order iq_order;                   /**< of the ADC words (adcbufCfg SampleSwap) */
} fg_cfg_derived;

/** Board limits the configuration must also respect. */
typedef struct {
    size_t accumulator_bytes;       /**< RANGEPROC_FRAME_BYTES the board reserved */
} fg_cfg_caps;

/** The defaults: nothing given, project commands at docs/design.md §3's values. */
void fg_cfg_defaults(fg_radar_cfg *cfg);

/** The checks one command can make alone (ranges of its own arguments); used by the CLI as each
 *  command arrives and again by fg_cfg_check. Return FG_OK or FG_ERR_ARG with a message in ``err``. */
fg_status fg_cfg_check_profile(const fg_profile_cfg *p, fg_strbuf *err);
fg_status fg_cfg_check_data_baud(long baud, fg_strbuf *err);
fg_status fg_cfg_check_sg(long window, long order, fg_strbuf *err);

/** Whole-configuration check for sensorStart; fills ``d`` on success. */
fg_status fg_cfg_check(const fg_radar_cfg *cfg, const fg_cfg_caps *caps, fg_cfg_derived *d, fg_strbuf *err);

/** Bytes of one data-port frame (docs/wire-format.md) for C channels, M bins and n chirps. */
uint32_t fg_cfg_frame_bytes(uint32_t channels, uint32_t bins, uint32_t chirps);

/** Calibration gain of virtual channel (slot, rx): the TX-major table entry of the slot's TX. */
void fg_cfg_channel_gain(const fg_radar_cfg *cfg, uint32_t tx, uint32_t rx, float *re, float *im);

#endif /* RADAR_CFG_H */
