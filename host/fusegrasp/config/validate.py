"""Check a configuration against the IWR6843 limits table and the project's own constraints.

Every numeric field passes one check (:func:`check_number`: a real number, finite, within the bounds
of :data:`FIELD_LIMITS`), then the checks that relate fields to each other run on values known to be
sane. Each failure is a :class:`ConfigError` naming the key, the value and the limit (with its
figures). The firmware runs the same device checks from the generated header (firmware/core/radar_cfg.c).
"""
from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any, Iterator

from .derived import Derived
from .limits import load_limits
from .schema import Config, ConfigError, _from_dict, config_to_dict


#: A wrist-mounted camera sits within this distance of the radar (catches a mount given in millimetres).
MAX_CAMERA_OFFSET_M = 0.3
#: Antenna positions are offsets from the tool point on the same wrist mount.
MAX_ANTENNA_OFFSET_M = 0.3
#: Scan and workspace coordinates around the table centre stay within an arm's reach over a table;
#: the bound turns ±inf, or millimetres typed as metres, into an error instead of a target metres away.
MAX_REACH_M = 2.0

#: ``(lo, hi, unit)`` of every numeric field (dotted key; a tuple field bounds each element). A bound
#: given as ``"section.key"`` is read from the IWR6843 limits table (a list stands for its smallest or
#: largest entry). Plain figures: the argument ranges the firmware's CLI accepts (profileId aside,
#: firmware/core/cli.c) for device fields without a table entry, and physically sensible ranges for
#: the rig (a wrist-mounted radar over a table) elsewhere.
FIELD_LIMITS: dict[str, tuple[Any, Any, str]] = {
    "profile.profile_id": (0, "chirp.profile_id_max", ""),
    "profile.start_freq_ghz": ("rf.freq_min_ghz", "rf.freq_max_ghz", "GHz"),
    "profile.idle_time_us": ("chirp.idle_time_min_us", 1e6, "us"),
    "profile.adc_start_time_us": ("chirp.adc_start_time_min_us", "chirp.ramp_end_time_max_us", "us"),
    "profile.ramp_end_time_us": (0.0, "chirp.ramp_end_time_max_us", "us"),
    "profile.tx_out_power_backoff_db": (0, "rf.tx_backoff_max_db", "dB"),
    "profile.tx_phase_shifter": (0, 255, ""),
    "profile.freq_slope_mhz_per_us": ("rf.slope_min_mhz_per_us", "rf.slope_max_mhz_per_us", "MHz/us"),
    "profile.tx_start_time_us": (-1e6, 1e6, "us"),
    "profile.num_adc_samples": ("adc.samples_min", "adc.samples_max_4rx", "samples"),
    "profile.dig_out_sample_rate_ksps": ("adc.sample_rate_min_ksps", "adc.sample_rate_max_ksps", "ksps"),
    "profile.hpf_corner_freq1": (0, "adc.hpf1_code_max", ""),
    "profile.hpf_corner_freq2": (0, "adc.hpf2_code_max", ""),
    "profile.rx_gain_db": (0, 255, ""),        # low 6 bits: the gain in dB (checked below); top 2: RF gain target
    "chirp.rx_channel_en": (1, 15, ""),
    "chirp.tx_channel_en": (1, 7, ""),
    "chirp.tx_order": (1, "rf.num_tx", ""),
    "chirp.num_loops": (1, "frame.loops_max", "loops"),
    "chirp.num_frames": (0, "frame.frames_max", "frames"),
    "chirp.frame_period_ms": ("frame.period_min_ms", "frame.period_max_ms", "ms"),
    "antenna.tx_m": (-MAX_ANTENNA_OFFSET_M, MAX_ANTENNA_OFFSET_M, "m"),
    "antenna.rx_m": (-MAX_ANTENNA_OFFSET_M, MAX_ANTENNA_OFFSET_M, "m"),
    # A 0.7 m workspace holds about 580 positions at the λ/4 pitch and 72 passes of 2λ: the caps leave
    # room for larger tables and keep a typo from sizing the aperture arrays.
    "scan.nx": (2, 2048, "frames"),
    "scan.passes": (1, 256, "passes"),
    "scan.dx_m": (0.0, 0.05, "m"),             # 0 = the phase-centre pitch; a coarse calibration raster uses mm
    "scan.z0_m": (0.0, MAX_REACH_M, "m"),
    "scan.centre_xy_m": (-MAX_REACH_M, MAX_REACH_M, "m"),
    "scan.turn_time_s": (0.0, 60.0, "s"),      # a minute per turn is already a unit error (ms given as s)
    "scan.settle_time_s": (0.0, 60.0, "s"),
    "workspace.x_m": (-MAX_REACH_M, MAX_REACH_M, "m"),
    "workspace.y_m": (-MAX_REACH_M, MAX_REACH_M, "m"),
    "workspace.z_m": (0.0, MAX_REACH_M, "m"),  # above the table
    "workspace.table_size_m": (0.0, 2 * MAX_REACH_M, "m"),
    "workspace.max_object_height_m": (0.0, MAX_REACH_M, "m"),
    # > 0: a zero limit must not read as "unlimited"; 2 m/s and 20 m/s² are beyond any scan or grasp motion
    "workspace.max_speed_m_s": (1e-3, 2.0, "m/s"),
    "workspace.max_accel_m_s2": (1e-3, 20.0, "m/s^2"),
    "workspace.max_tilt_deg": (0.0, 90.0, "deg"),     # from looking straight down to horizontal
    "workspace.yaw_deg": (-180.0, 180.0, "deg"),
    "gripper.opening_m": (0.0, 0.3, "m"),            # the DBC's GRIP_CMD width range bounds it further
    "gripper.force_n": (0.0, 500.0, "N"),
    "gripper.speed_m_s": (1e-3, 1.0, "m/s"),
    "grip.safety_factor": (1.0, 10.0, ""),
    "grip.accel_m_s2": (0.0, 50.0, "m/s²"),
    "grip.friction_glass": (0.05, 2.0, ""),
    "grip.friction_plastic": (0.05, 2.0, ""),
    "grip.pad_radius_m": (1e-3, 0.05, "m"),
    "grip.pad_height_m": (1e-3, 0.1, "m"),
    "grip.glass_wall_max_m": (1e-4, 0.02, "m"),
    "grip.glass_density_kg_m3": (500.0, 10000.0, "kg/m³"),
    "grip.plastic_wall_max_m": (1e-4, 0.02, "m"),
    "grip.plastic_density_kg_m3": (500.0, 10000.0, "kg/m³"),
    "grip.crush_wall_m": (5e-5, 0.02, "m"),
    "grip.crush_modulus_pa": (1e7, 1e12, "Pa"),
    "grip.crush_deflection_m": (1e-4, 0.05, "m"),
    "grip.min_confidence": (0.0, 1.0, ""),
    "grip.slip_width_m": (1e-4, 0.05, "m"),
    "gate.first_bin": (1, "adc.samples_max_4rx", "bins"),
    "gate.num_bins": (1, "gate.max_bins", "bins"),
    "processing.sg_window_length": (0, 31, ""),
    "processing.sg_polyorder": (0, 30, ""),
    "link.cli_baud": ("link.cli_baud", "link.cli_baud", "baud"),
    "link.data_baud": ("link.data_baud_rates", "link.data_baud_rates", "baud"),
    "camera.position_m": (-MAX_CAMERA_OFFSET_M, MAX_CAMERA_OFFSET_M, "m"),   # and its distance from the radar (below)
    "camera.rpy_deg": (-360.0, 360.0, "deg"),
}


def _show(value: Any) -> str:
    """A value for an error message, short even for a 100,000-digit integer."""
    if isinstance(value, Integral) and not isinstance(value, bool) and abs(value) >= 10 ** 15:
        return f"an integer of {len(str(abs(value)))} digits"
    if isinstance(value, float):
        return f"{value:g}"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def check_number(key: str, value: Any, lo: float = -math.inf, hi: float = math.inf, unit: str = "",
                 source: str = "", *, integer: bool = False) -> float | int:
    """The check every numeric setting passes: a real number (not a bool), an integer if ``integer``,
    finite, within ``[lo, hi]``. Returns it; raises :class:`ConfigError` naming ``key``, the value,
    the bounds and ``source`` (where the bounds come from)."""
    what = "an integer" if integer else "a number"
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ConfigError(key, f"expected {what}, got {_show(value)}")
    u = f" {unit}" if unit else ""
    if not isinstance(value, Integral):
        if not math.isfinite(value):
            raise ConfigError(key, f"{_show(value)}{u} must be finite")
        if integer and not float(value).is_integer():
            raise ConfigError(key, f"expected {what}, got {_show(value)}")
    if not lo <= value <= hi:
        # a length 100x past its limit is most often millimetres written where metres are meant
        hint = " (metres, not mm?)" if unit == "m" and abs(value) > 100 * max(abs(lo), abs(hi)) else ""
        raise ConfigError(key, f"{_show(value)}{u} is outside [{lo:g}, {hi:g}]{u}" + (f" ({source})" if source else "")
                          + hint)
    return value


def _bound(lim: dict, spec: Any, pick) -> tuple[float, str | None]:
    """A bound of :data:`FIELD_LIMITS`: a figure, or a limits-table key (then also returned)."""
    if not isinstance(spec, str):
        return spec, None
    section, key = spec.split(".")
    value = lim[section][key]
    return (pick(value) if isinstance(value, list) else value), spec


def _elements(key: str, value: Any) -> Iterator[tuple[str, Any]]:
    if isinstance(value, list):
        for i, v in enumerate(value):
            yield from _elements(f"{key}[{i}]", v)
    else:
        yield key, value


def _leaves(tree: dict, prefix: str = "") -> Iterator[tuple[str, Any]]:
    for name, value in tree.items():
        if isinstance(value, dict):
            yield from _leaves(value, f"{prefix}{name}.")
        else:
            yield f"{prefix}{name}", value


def check_fields(cfg: Config) -> Config:
    """Types (as :func:`~fusegrasp.config.schema.load_config` coerces them), then every numeric field
    finite and within :data:`FIELD_LIMITS` (a field without an entry: finite). Returns the
    configuration with its values coerced (``3.0`` in an integer field becomes ``3``)."""
    plain = config_to_dict(cfg)
    coerced = _from_dict(type(cfg), plain)
    lim = load_limits()
    for key, value in _leaves(plain):
        lo_spec, hi_spec, unit = FIELD_LIMITS.get(key, (-math.inf, math.inf, ""))
        lo, lo_src = _bound(lim, lo_spec, min)
        hi, hi_src = _bound(lim, hi_spec, max)
        sources = sorted({s for s in (lo_src, hi_src) if s})
        source = f"IWR6843 limits: {', '.join(sources)}" if sources else "project limit"
        for ekey, v in _elements(key, value):
            if not isinstance(v, str):
                check_number(ekey, v, lo, hi, unit, source)
    return coerced


def validate(cfg: Config) -> None:
    cfg = check_fields(cfg)
    validate_arm_limits(cfg)
    if cfg.grip.accel_m_s2 < cfg.workspace.max_accel_m_s2:
        raise ConfigError("grip.accel_m_s2", f"{cfg.grip.accel_m_s2:g} m/s² is below the arm's "
                          f"workspace.max_accel_m_s2 {cfg.workspace.max_accel_m_s2:g}: the grip must hold what the arm can do")
    lim = load_limits()
    rf, adc, fr, ln = lim["rf"], lim["adc"], lim["frame"], lim["link"]
    p, c, s, g, w, pr = cfg.profile, cfg.chirp, cfg.scan, cfg.gate, cfg.workspace, cfg.processing
    d = Derived(cfg)

    # --- profile ----------------------------------------------------------------------------------
    if p.rx_gain_db & 0x3F > rf["rx_gain_max_db"]:
        raise ConfigError("profile.rx_gain_db", f"{p.rx_gain_db}: the gain (low 6 bits) {p.rx_gain_db & 0x3F} dB is "
                          f"above the IWR6843 limit {rf['rx_gain_max_db']} dB (rf.rx_gain_max_db)")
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
    if c.rx_channel_en != 15:
        raise ConfigError("chirp.rx_channel_en", f"{c.rx_channel_en}: the imaging chain needs all 4 RX (15)")
    for i, t in enumerate(c.tx_order):
        if not c.tx_channel_en & (1 << (t - 1)):
            raise ConfigError(f"chirp.tx_order[{i}]", f"TX{t} is not enabled in chirp.tx_channel_en={c.tx_channel_en}")
        if t in c.tx_order[:i]:
            raise ConfigError(f"chirp.tx_order[{i}]", f"TX{t} chirps twice per loop; TDM uses each TX once")
    if len(c.tx_order) != len(cfg.antenna.tx_m):
        raise ConfigError("chirp.tx_order", f"{len(c.tx_order)} chirps per loop but antenna.tx_m places {len(cfg.antenna.tx_m)} TX")
    try:
        d.tx_positions_m
    except ValueError as exc:
        raise ConfigError("chirp.tx_order", str(exc).split(" ", 1)[1]) from None
    active_us = d.num_chirps * d.chirp_period_us
    if active_us + fr["idle_min_us"] > c.frame_period_ms * 1e3:
        raise ConfigError("chirp.frame_period_ms",
                          f"{d.num_chirps} chirps x {d.chirp_period_us:g} us = {active_us:g} us plus the "
                          f"{fr['idle_min_us']:g} us inter-frame minimum exceed the frame period {c.frame_period_ms:g} ms")

    # --- antennas ---------------------------------------------------------------------------------
    if len(cfg.antenna.rx_m) != rf["num_rx"]:
        raise ConfigError("antenna.rx_m", f"{len(cfg.antenna.rx_m)} RX positions given, the IWR6843 has {rf['num_rx']}")
    if not d.channel_pitch_m > 0:
        raise ConfigError("antenna.rx_m", "the TX/RX positions give no phase-centre pitch along y (the array line)")

    # --- gate and IF bandwidth ---------------------------------------------------------------------
    if g.first_bin + g.num_bins > p.num_adc_samples:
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
        if pr.sg_window_length % 2 == 0 or pr.sg_window_length < 3:
            raise ConfigError("processing.sg_window_length", f"{pr.sg_window_length} must be odd, in 3..31 (0 = off)")
        if not pr.sg_polyorder < pr.sg_window_length:
            raise ConfigError("processing.sg_polyorder", f"{pr.sg_polyorder} must be in 0..{pr.sg_window_length - 1}")

    # --- scan and workspace ---------------------------------------------------------------------------
    for axis in ("x_m", "y_m", "z_m"):
        lo, hi = getattr(w, axis)
        if not lo < hi:
            raise ConfigError(f"workspace.{axis}", f"[{lo:g}, {hi:g}] is empty")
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
