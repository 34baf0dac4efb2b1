"""Write and read TI mmWave SDK CLI ``.cfg`` files (out-of-box demo command set + project commands).

Project commands (firmware/docs/cli.md documents them next to TI's):

* ``rangeGateCfg <firstBin> <numBins>`` — range bins streamed per channel;
* ``sgFilterCfg <windowLength> <polyOrder>`` — fast-time Savitzky–Golay filter (0 0 = off);
* ``rangeWindowCfg <type>`` — 0 rectangular, 1 periodic Hann.

Reading keeps the scan, antenna and workspace sections of a base configuration (a ``.cfg`` does not
carry them) and returns the lines it ignored (demo detection commands) so callers can warn.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .limits import load_limits
from .load import default_config
from .schema import Config, ConfigError, read_text
from .validate import check_number, validate

#: Demo commands a compatible firmware accepts and ignores (detection chain, monitors, LVDS)
IGNORED_COMMANDS = frozenset({
    "cfarCfg", "multiObjBeamForming", "clutterRemoval", "calibDcRangeSig", "extendedMaxVelocity",
    "lvdsStreamCfg", "measureRangeBiasAndRxChanPhase", "CQRxSatMonitor", "CQSigImgMonitor",
    "analogMonitor", "aoaFovCfg", "cfarFovCfg", "calibData", "bpmCfg", "nearFieldCfg",
})
WINDOW_CODES = {"rect": 0, "hann": 1}


@dataclass(frozen=True)
class RangePhaseComp:
    """``compRangeBiasAndRxChanPhase`` contents: range bias (m) and 12 complex gains, TX-major (TX1, TX2, TX3)."""
    range_bias_m: float = 0.0
    gains: tuple[complex, ...] = (1 + 0j,) * 12

    @classmethod
    def from_channel_gains(cls, range_bias_m: float, gains8: np.ndarray, tx_order=(1, 3)) -> "RangePhaseComp":
        """Place 8 virtual-channel gains (chirp-major, ``tx_order``) in the 12-entry TX-major table; TX2 stays 1."""
        g = np.ones(12, complex)
        gains8 = np.asarray(gains8, complex).reshape(len(tx_order), 4)
        for slot, tx in enumerate(tx_order):
            g[(tx - 1) * 4:(tx - 1) * 4 + 4] = gains8[slot]
        peak = np.max(np.abs(g))
        if peak > 1:  # Q15 holds |re|, |im| < 1: scale all channels together (a common gain is harmless)
            g = g / peak
        return cls(float(range_bias_m), tuple(complex(v) for v in g))

    def channel_gains(self, tx_order=(1, 3)) -> np.ndarray:
        g = np.asarray(self.gains, complex)
        return np.concatenate([g[(tx - 1) * 4:(tx - 1) * 4 + 4] for tx in tx_order])

    def device_gains(self, tx_order=(1, 3)) -> np.ndarray:
        """The 8 gains as the device multiplies them in: each part in Q15, saturated as the SDK does
        (so "1 0" is 32767/32768, a −0.27 mdB gain that the streamed bins carry)."""
        g = self.channel_gains(tx_order)
        return np.array([complex(_q15(v.real), _q15(v.imag)) for v in g])

    def line(self) -> str:
        q = []
        for v in self.gains:
            q += [_q15(v.real), _q15(v.imag)]
        return "compRangeBiasAndRxChanPhase " + " ".join([f"{self.range_bias_m:.5f}"] + [f"{x:.5f}" for x in q])


def _q15(x: float) -> float:
    return float(np.clip(np.round(x * 32768), -32768, 32767) / 32768)


def to_cfg_lines(cfg: Config, comp: RangePhaseComp | None = None) -> list[str]:
    """The CLI lines that configure the firmware for ``cfg`` (sensorStop … sensorStart)."""
    p, c = cfg.profile, cfg.chirp
    lines = [
        "% FuseGrasp edge radar configuration (TI mmWave SDK demo CLI + project commands)",
        "sensorStop",
        "flushCfg",
        "dfeDataOutputMode 1",
        f"channelCfg {c.rx_channel_en} {c.tx_channel_en} 0",
        "adcCfg 2 1",
        "adcbufCfg -1 0 1 1 1",
        "lowPower 0 0",
        "profileCfg " + " ".join(_fmt(v) for v in (
            p.profile_id, p.start_freq_ghz, p.idle_time_us, p.adc_start_time_us, p.ramp_end_time_us,
            p.tx_out_power_backoff_db, p.tx_phase_shifter, p.freq_slope_mhz_per_us, p.tx_start_time_us,
            p.num_adc_samples, p.dig_out_sample_rate_ksps, p.hpf_corner_freq1, p.hpf_corner_freq2, p.rx_gain_db)),
    ]
    for i, tx in enumerate(c.tx_order):
        lines.append(f"chirpCfg {i} {i} {p.profile_id} 0 0 0 0 {1 << (tx - 1)}")
    lines.append(f"frameCfg 0 {len(c.tx_order) - 1} {c.num_loops} {c.num_frames} {_fmt(c.frame_period_ms)} 1 0")
    lines.append("guiMonitor -1 0 0 0 0 0 0")
    lines.append((comp or RangePhaseComp()).line())
    lines.append(f"configDataPort {cfg.link.data_baud} 0")
    lines.append(f"rangeGateCfg {cfg.gate.first_bin} {cfg.gate.num_bins}")
    lines.append(f"sgFilterCfg {cfg.processing.sg_window_length} {cfg.processing.sg_polyorder}")
    lines.append(f"rangeWindowCfg {WINDOW_CODES[cfg.processing.window]}")
    lines.append("sensorStart")
    return lines


def write_cfg(cfg: Config, path: str | Path, comp: RangePhaseComp | None = None) -> None:
    Path(path).write_text("\n".join(to_cfg_lines(cfg, comp)) + "\n")


def _clip(text: str, n: int = 80) -> str:
    """``text`` cut for an error message (a line may hold a 100,000-digit number)."""
    return text if len(text) <= n else text[:n - 3] + "..."


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:g}" if v != int(v) else str(int(v))
    return str(v)


@dataclass
class ParsedCfg:
    config: Config
    comp: RangePhaseComp
    ignored: list[tuple[int, str]] = field(default_factory=list)   # (line number, command)


#: profileCfg's 14 arguments, in order: the :class:`~fusegrasp.config.schema.ProfileConfig` fields
PROFILE_ARGS = ("profile_id", "start_freq_ghz", "idle_time_us", "adc_start_time_us", "ramp_end_time_us",
                "tx_out_power_backoff_db", "tx_phase_shifter", "freq_slope_mhz_per_us", "tx_start_time_us",
                "num_adc_samples", "dig_out_sample_rate_ksps", "hpf_corner_freq1", "hpf_corner_freq2", "rx_gain_db")
#: Commands a .cfg must carry: without them the firmware's first sensorStart fails, and the host
#: would otherwise check the base configuration's values instead of the file's
REQUIRED_COMMANDS = ("channelCfg", "profileCfg", "frameCfg")
#: Ranges of the compRangeBiasAndRxChanPhase arguments the firmware accepts (firmware/core/cli.c):
#: range bias in metres, gains as Q15 parts
COMP_BIAS_MAX_M = 100.0
COMP_GAIN_MAX = 1.0


def parse_cfg(text: str, base: Config | None = None, source: str = "<cfg>") -> ParsedCfg:
    """Parse ``.cfg`` text into a validated :class:`Config`; errors name ``source:line``.

    Every argument is a finite number (an integer where the command takes one), chirp and profile
    indices are checked before they are used, and channelCfg, profileCfg and frameCfg must be given."""
    base = base or default_config()
    p = dataclasses.asdict(base.profile)
    c = dataclasses.asdict(base.chirp)
    gate = dataclasses.asdict(base.gate)
    proc = dataclasses.asdict(base.processing)
    link = dataclasses.asdict(base.link)
    lim = load_limits()
    max_chirp, max_profile = lim["frame"]["chirp_index_max"], lim["chirp"]["profile_id_max"]
    comp = RangePhaseComp()
    chirps: dict[int, tuple[int, int, str]] = {}     # index -> (profile id, txEnable, where)
    ignored = []
    seen = set()
    frame_chirps = None
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split("%", 1)[0].strip()
        if not line:
            continue
        cmd, *args = line.split()
        where = f"{source}:{lineno}"

        def nums(kinds: str) -> list:
            """The arguments as numbers, ``kinds`` one letter each: ``i`` an integer, ``f`` a float."""
            if len(args) != len(kinds):
                raise ConfigError(where, f"{cmd} takes {len(kinds)} arguments, got {len(args)}: {_clip(raw.strip())!r}")
            out = []
            for i, (a, kind) in enumerate(zip(args, kinds), 1):
                try:
                    v = float(a)
                except ValueError:
                    raise ConfigError(where, f"{cmd}: non-numeric argument {i} {_clip(a)!r}") from None
                v = check_number(f"{where}: {cmd} argument {i}", v, integer=kind == "i")
                out.append(int(v) if kind == "i" else v)
            return out

        def index(name: str, v: int, hi: int, limit: str) -> int:
            return check_number(f"{where}: {cmd} {name}", v, 0, hi, "", f"IWR6843 limits: {limit}")

        seen.add(cmd)
        if cmd in ("sensorStop", "sensorStart", "flushCfg"):
            continue
        if cmd == "dfeDataOutputMode":
            (mode,) = nums("i")
            if mode != 1:
                raise ConfigError(where, f"dfeDataOutputMode {mode}: only frame-based chirps (1) are supported")
        elif cmd == "channelCfg":
            rx, tx, _casc = nums("iii")
            c["rx_channel_en"], c["tx_channel_en"] = rx, tx
        elif cmd in ("adcCfg", "adcbufCfg", "lowPower", "guiMonitor", "version"):
            continue
        elif cmd == "profileCfg":
            v = nums("".join("i" if isinstance(p[name], int) else "f" for name in PROFILE_ARGS))
            index("profileId", v[0], max_profile, "chirp.profile_id_max")
            p.update(zip(PROFILE_ARGS, v))
        elif cmd == "chirpCfg":
            start, end, profile, *variations, tx_enable = nums("iiiffffi")
            index("startIdx", start, max_chirp, "frame.chirp_index_max")
            index("endIdx", end, max_chirp, "frame.chirp_index_max")
            index("profileId", profile, max_profile, "chirp.profile_id_max")
            if start > end:
                raise ConfigError(where, f"chirpCfg startIdx {start} is after endIdx {end}")
            if any(variations):
                raise ConfigError(where, f"chirpCfg variations {variations} must be 0: the imaging chain assumes "
                                  "identical chirps")
            for idx in range(start, end + 1):
                chirps[idx] = (profile, tx_enable, where)
        elif cmd == "frameCfg":
            start, end, loops, frames, period, _trigger, _delay = nums("iiiifif")
            index("chirpStartIdx", start, max_chirp, "frame.chirp_index_max")
            index("chirpEndIdx", end, max_chirp, "frame.chirp_index_max")
            if start > end:
                raise ConfigError(where, f"frameCfg chirpStartIdx {start} is after chirpEndIdx {end}")
            frame_chirps = (start, end)
            c["num_loops"], c["num_frames"], c["frame_period_ms"] = loops, frames, period
        elif cmd == "compRangeBiasAndRxChanPhase":
            v = nums("f" * 25)
            check_number(f"{where}: {cmd} rangeBias", v[0], -COMP_BIAS_MAX_M, COMP_BIAS_MAX_M, "m")
            for i, part in enumerate(v[1:], 2):
                check_number(f"{where}: {cmd} argument {i}", part, -COMP_GAIN_MAX, COMP_GAIN_MAX, "", "Q15")
            comp = RangePhaseComp(v[0], tuple(complex(v[1 + 2 * i], v[2 + 2 * i]) for i in range(12)))
        elif cmd == "configDataPort":
            v = nums("ii")
            link["data_baud"] = v[0]
        elif cmd == "rangeGateCfg":
            gate["first_bin"], gate["num_bins"] = nums("ii")
        elif cmd == "sgFilterCfg":
            proc["sg_window_length"], proc["sg_polyorder"] = nums("ii")
        elif cmd == "rangeWindowCfg":
            (code,) = nums("i")
            names = {v: k for k, v in WINDOW_CODES.items()}
            if code not in names:
                raise ConfigError(where, f"rangeWindowCfg {code}: valid types are {sorted(names)}")
            proc["window"] = names[code]
        elif cmd in IGNORED_COMMANDS:
            ignored.append((lineno, cmd))
        else:
            raise ConfigError(where, f"unknown command {_clip(cmd)!r}")
    missing = [cmd for cmd in REQUIRED_COMMANDS if cmd not in seen]
    if missing:
        raise ConfigError(source, f"no {', '.join(missing)}: a .cfg must set the channels, the chirp profile "
                          "and the frame")
    order = []
    for idx in range(frame_chirps[0], frame_chirps[1] + 1):
        if idx not in chirps:
            raise ConfigError(source, f"frameCfg uses chirp {idx}, which no chirpCfg defines")
        profile, en, where = chirps[idx]
        if profile != p["profile_id"]:
            raise ConfigError(where, f"chirp {idx} uses profile {profile}, which no profileCfg defines "
                              f"(profileCfg sets profile {p['profile_id']})")
        if en not in (1, 2, 4):
            raise ConfigError(where, f"chirp {idx} enables TX mask {en}: TDM needs exactly one TX per chirp")
        order.append({1: 1, 2: 2, 4: 3}[en])
    c["tx_order"] = tuple(order)
    cfg = dataclasses.replace(
        base,
        profile=type(base.profile)(**p),
        chirp=type(base.chirp)(**c),
        gate=type(base.gate)(**gate),
        processing=type(base.processing)(**proc),
        link=type(base.link)(**link),
    )
    try:
        validate(cfg)
    except ConfigError as exc:
        raise ConfigError(exc.key, f"{exc.message} (from {source})") from None
    return ParsedCfg(cfg, comp, ignored)


def read_cfg(path: str | Path, base: Config | None = None) -> ParsedCfg:
    """Read a ``.cfg`` file (:func:`parse_cfg`); a missing, unreadable or non-UTF-8 file is a ConfigError."""
    return parse_cfg(read_text(path, ".cfg file"), base, source=str(path))
