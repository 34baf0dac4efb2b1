"""Check a configuration against the IWR6843 limits table and the project's own constraints.

Each failure is a :class:`ConfigError` naming the key, the value and the limit (with its figures).
The firmware runs the same checks from the generated header (firmware/core/radar_cfg.c).
"""
from __future__ import annotations

import math

from .derived import Derived
from .limits import load_limits
from .schema import Config, ConfigError


#: A wrist-mounted camera sits within this distance of the radar (catches a mount given in millimetres).
MAX_CAMERA_OFFSET_M = 0.3


def _range(key: str, value: float, lo: float, hi: float, unit: str, limit_key: str) -> None:
    if not (lo <= value <= hi):
        raise ConfigError(key, f"{value:g} {unit} is outside the IWR6843 range [{lo:g}, {hi:g}] {unit} ({limit_key})")


def validate(cfg: Config) -> None:
    validate_arm_limits(cfg)
    lim = load_limits()
    rf, adc, ch, fr, ln = lim["rf"], lim["adc"], lim["chirp"], lim["frame"], lim["link"]
    p, c, s, g, w, pr = cfg.profile, cfg.chirp, cfg.scan, cfg.gate, cfg.workspace, cfg.processing
    d = Derived(cfg)

    # --- profile ----------------------------------------------------------------------------------
    _range("profile.start_freq_ghz", p.start_freq_ghz, rf["freq_min_ghz"], rf["freq_max_ghz"], "GHz", "rf.freq_min/max_ghz")
    _range("profile.freq_slope_mhz_per_us", p.freq_slope_mhz_per_us, rf["slope_min_mhz_per_us"],
           rf["slope_max_mhz_per_us"], "MHz/us", "rf.slope_max_mhz_per_us")
    _range("profile.dig_out_sample_rate_ksps", p.dig_out_sample_rate_ksps, adc["sample_rate_min_ksps"],
           adc["sample_rate_max_ksps"], "ksps", "adc.sample_rate_min/max_ksps")
    _range("profile.num_adc_samples", p.num_adc_samples, adc["samples_min"], adc["samples_max_4rx"], "samples",
           "adc.samples_max_4rx")
    _range("profile.idle_time_us", p.idle_time_us, ch["idle_time_min_us"], 1e6, "us", "chirp.idle_time_min_us")
    _range("profile.adc_start_time_us", p.adc_start_time_us, ch["adc_start_time_min_us"], ch["ramp_end_time_max_us"],
           "us", "chirp.adc_start_time_min_us")
    _range("profile.ramp_end_time_us", p.ramp_end_time_us, 0.0, ch["ramp_end_time_max_us"], "us", "chirp.ramp_end_time_max_us")
    _range("profile.tx_out_power_backoff_db", p.tx_out_power_backoff_db, 0, rf["tx_backoff_max_db"], "dB", "rf.tx_backoff_max_db")
    _range("profile.rx_gain_db", p.rx_gain_db & 0x3F, 0, rf["rx_gain_max_db"], "dB", "rf.rx_gain_max_db")
    end_ghz = d.ramp_end_freq_hz / 1e9
    if end_ghz > rf["freq_max_ghz"] + 1e-9:
        raise ConfigError("profile.ramp_end_time_us",
                          f"ramp ends at {end_ghz:.3f} GHz = {p.start_freq_ghz:g} GHz + {p.freq_slope_mhz_per_us:g} MHz/us "
                          f"x {p.ramp_end_time_us:g} us, above the IWR6843 limit {rf['freq_max_ghz']:g} GHz (rf.freq_max_ghz)")
    if d.sampling_end_us > p.ramp_end_time_us + 1e-9:
        raise ConfigError("profile.num_adc_samples",
                          f"sampling ends at {d.sampling_end_us:.2f} us (adc start {p.adc_start_time_us:g} us + "
                          f"{p.num_adc_samples} samples / {p.dig_out_sample_rate_ksps:g} ksps), after the ramp end "
                          f"{p.ramp_end_time_us:g} us")

    # --- channels, chirps, frame -------------------------------------------------------------------
    if not 1 <= c.rx_channel_en <= 15:
        raise ConfigError("chirp.rx_channel_en", f"{c.rx_channel_en} is not an RX mask in 1..15")
    if not 1 <= c.tx_channel_en <= 7:
        raise ConfigError("chirp.tx_channel_en", f"{c.tx_channel_en} is not a TX mask in 1..7")
    if c.rx_channel_en != 15:
        raise ConfigError("chirp.rx_channel_en", f"{c.rx_channel_en}: the imaging chain needs all 4 RX (15)")
    for i, t in enumerate(c.tx_order):
        if t not in (1, 2, 3):
            raise ConfigError(f"chirp.tx_order[{i}]", f"TX{t} does not exist (TX1..TX{rf['num_tx']})")
        if not c.tx_channel_en & (1 << (t - 1)):
            raise ConfigError(f"chirp.tx_order[{i}]", f"TX{t} is not enabled in chirp.tx_channel_en={c.tx_channel_en}")
    if len(c.tx_order) != len(cfg.antenna.tx_m):
        raise ConfigError("chirp.tx_order", f"{len(c.tx_order)} chirps per loop but antenna.tx_m places {len(cfg.antenna.tx_m)} TX")
    _range("chirp.num_loops", c.num_loops, 1, fr["loops_max"], "loops", "frame.loops_max")
    if c.num_frames < 0:
        raise ConfigError("chirp.num_frames", f"{c.num_frames} must be >= 0 (0 = until sensorStop)")
    _range("chirp.frame_period_ms", c.frame_period_ms, fr["period_min_ms"], fr["period_max_ms"], "ms", "frame.period_min/max_ms")
    active_us = d.num_chirps * d.chirp_period_us
    if active_us + fr["idle_min_us"] > c.frame_period_ms * 1e3:
        raise ConfigError("chirp.frame_period_ms",
                          f"{d.num_chirps} chirps x {d.chirp_period_us:g} us = {active_us:g} us plus the "
                          f"{fr['idle_min_us']:g} us inter-frame minimum exceed the frame period {c.frame_period_ms:g} ms")

    # --- antennas ---------------------------------------------------------------------------------
    if len(cfg.antenna.rx_m) != rf["num_rx"]:
        raise ConfigError("antenna.rx_m", f"{len(cfg.antenna.rx_m)} RX positions given, the IWR6843 has {rf['num_rx']}")

    # --- gate and IF bandwidth ---------------------------------------------------------------------
    if g.num_bins < 1 or g.num_bins > lim["gate"]["max_bins"]:
        raise ConfigError("gate.num_bins", f"{g.num_bins} is outside [1, {lim['gate']['max_bins']}] (gate.max_bins)")
    if g.first_bin < 1 or g.first_bin + g.num_bins > p.num_adc_samples:
        raise ConfigError("gate.first_bin", f"bins {g.first_bin}..{g.first_bin + g.num_bins - 1} must lie in 1..{p.num_adc_samples - 1}")
    far_m = float(d.range_of_bin(g.first_bin + g.num_bins))
    if_needed_mhz = float(d.beat_freq_hz(far_m)) / 1e6
    if_avail_mhz = min(adc["if_bandwidth_max_mhz"], adc["if_bandwidth_fraction"] * p.dig_out_sample_rate_ksps / 1e3)
    if if_needed_mhz > if_avail_mhz:
        raise ConfigError("gate.num_bins",
                          f"the gate reaches {far_m:.2f} m, a beat frequency of {if_needed_mhz:.2f} MHz, above the usable "
                          f"IF bandwidth {if_avail_mhz:.2f} MHz (adc.if_bandwidth_max_mhz, adc.if_bandwidth_fraction)")

    # --- link budget --------------------------------------------------------------------------------
    if cfg.link.data_baud not in ln["data_baud_rates"]:
        raise ConfigError("link.data_baud", f"{cfg.link.data_baud} is not a supported data rate {ln['data_baud_rates']}")
    if cfg.link.cli_baud != ln["cli_baud"]:
        raise ConfigError("link.cli_baud", f"{cfg.link.cli_baud}: the demo CLI runs at {ln['cli_baud']} baud")
    if d.link_load > ln["budget_fraction"] + 1e-12:
        raise ConfigError("gate.num_bins",
                          f"{g.num_bins} bins make {d.frame_bytes} B frames; at {d.frame_rate_hz:g} fps that is "
                          f"{d.frame_bytes * d.frame_rate_hz:.0f} B/s = {100 * d.link_load:.1f}% of the "
                          f"{cfg.link.data_baud} baud line rate, over the {100 * ln['budget_fraction']:.0f}% budget "
                          f"(at most {d.max_gate_bins()} bins)")

    # --- processing -----------------------------------------------------------------------------------
    if pr.window not in ("hann", "rect"):
        raise ConfigError("processing.window", f"{pr.window!r} is not one of 'hann', 'rect'")
    if pr.sg_window_length:
        if pr.sg_window_length % 2 == 0 or pr.sg_window_length < 3 or pr.sg_window_length > 31:
            raise ConfigError("processing.sg_window_length", f"{pr.sg_window_length} must be odd, in 3..31 (0 = off)")
        if not 0 <= pr.sg_polyorder < pr.sg_window_length:
            raise ConfigError("processing.sg_polyorder", f"{pr.sg_polyorder} must be in 0..{pr.sg_window_length - 1}")

    # --- scan and workspace ---------------------------------------------------------------------------
    if s.z0_m <= 0:
        raise ConfigError("scan.z0_m", f"{s.z0_m:g} m must be > 0")
    if s.nx < 2 or s.passes < 1:
        raise ConfigError("scan.nx", f"nx={s.nx}, passes={s.passes}: need nx >= 2 and passes >= 1")
    if s.dx_m < 0:
        raise ConfigError("scan.dx_m", f"{s.dx_m:g} m must be >= 0 (0 = the phase-centre pitch)")
    for axis in ("x_m", "y_m", "z_m"):
        lo, hi = getattr(w, axis)
        if not lo < hi:
            raise ConfigError(f"workspace.{axis}", f"[{lo:g}, {hi:g}] is empty")
    if w.max_speed_m_s <= 0 or w.max_accel_m_s2 <= 0:
        raise ConfigError("workspace.max_speed_m_s", "speed and acceleration limits must be > 0")
    if d.scan_speed_m_s > w.max_speed_m_s:
        raise ConfigError("scan.dx_m", f"scan speed {d.scan_speed_m_s:.3f} m/s (dx x frame rate) exceeds "
                          f"workspace.max_speed_m_s = {w.max_speed_m_s:g}")
    lx, ly = d.aperture_size_m
    cx, cy = s.centre_xy_m
    for key, (lo, hi), (a, b) in (("x_m", w.x_m, (cx - lx / 2, cx + lx / 2)), ("y_m", w.y_m, (cy - ly / 2, cy + ly / 2))):
        if a < lo or b > hi:
            raise ConfigError("scan.centre_xy_m", f"the aperture spans {a:.3f}..{b:.3f} m in {key[0]}, outside "
                              f"workspace.{key} = [{lo:g}, {hi:g}]")
    if not w.z_m[0] <= s.z0_m <= w.z_m[1]:
        raise ConfigError("scan.z0_m", f"{s.z0_m:g} m is outside workspace.z_m = [{w.z_m[0]:g}, {w.z_m[1]:g}]")
    if s.z0_m <= w.max_object_height_m:
        raise ConfigError("scan.z0_m", f"{s.z0_m:g} m is not above workspace.max_object_height_m = {w.max_object_height_m:g}")

    # --- camera mount ----------------------------------------------------------------------------------
    cam = cfg.camera
    for key in ("position_m", "rpy_deg"):
        if not all(math.isfinite(v) for v in getattr(cam, key)):
            raise ConfigError(f"camera.{key}", f"{list(getattr(cam, key))} must be finite")
    if math.hypot(*cam.position_m) > MAX_CAMERA_OFFSET_M:
        raise ConfigError("camera.position_m", f"{list(cam.position_m)} m is {math.hypot(*cam.position_m):.3f} m from "
                          f"the radar; a wrist-mounted camera is within {MAX_CAMERA_OFFSET_M:g} m (metres, not mm?)")


# ====================================================================================================
# Arm orientation and gripper limits (the arm link's DBC: host/fusegrasp/links/arm/fusegrasp_arm.dbc)
# ====================================================================================================

#: the largest gripper width / speed and force the DBC's GRIP_CMD fields carry
DBC_GRIP_MAX = {"opening_m": 0.65535, "speed_m_s": 0.65535, "force_n": 655.35}


def validate_arm_limits(cfg: Config) -> None:
    """The tool's orientation limits (``workspace.max_tilt_deg``, ``workspace.yaw_deg``) and the gripper's
    ranges (``gripper.opening_m``, ``force_n``, ``speed_m_s``): finite, ordered, within what the DBC carries."""
    w = cfg.workspace
    if not (math.isfinite(w.max_tilt_deg) and 0 <= w.max_tilt_deg <= 90):
        raise ConfigError("workspace.max_tilt_deg", f"{w.max_tilt_deg:g} deg must be in [0, 90]")
    lo, hi = w.yaw_deg
    if not (math.isfinite(lo) and math.isfinite(hi) and -180 <= lo <= hi <= 180):
        raise ConfigError("workspace.yaw_deg", f"[{lo:g}, {hi:g}] deg must be finite, ordered, within [-180, 180]")
    for key, top in DBC_GRIP_MAX.items():
        lo, hi = getattr(cfg.gripper, key)
        low_ok = lo >= 0 if key == "opening_m" else lo > 0
        if not (math.isfinite(lo) and math.isfinite(hi) and low_ok and lo < hi <= top):
            raise ConfigError(f"gripper.{key}", f"[{lo:g}, {hi:g}] must be finite with "
                              f"{'0 <=' if key == 'opening_m' else '0 <'} min < max <= {top:g} (GRIP_CMD's range)")
