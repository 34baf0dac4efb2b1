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

from .schema import Config, ConfigError, default_config
from .validate import validate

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


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:g}" if v != int(v) else str(int(v))
    return str(v)


@dataclass
class ParsedCfg:
    config: Config
    comp: RangePhaseComp
    ignored: list[tuple[int, str]] = field(default_factory=list)   # (line number, command)


def parse_cfg(text: str, base: Config | None = None, source: str = "<cfg>") -> ParsedCfg:
    """Parse ``.cfg`` text into a validated :class:`Config`; errors name ``source:line``."""
    base = base or default_config()
    p = dataclasses.asdict(base.profile)
    c = dataclasses.asdict(base.chirp)
    gate = dataclasses.asdict(base.gate)
    proc = dataclasses.asdict(base.processing)
    link = dataclasses.asdict(base.link)
    comp = RangePhaseComp()
    chirps: dict[int, int] = {}
    ignored = []
    frame_chirps = None
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split("%", 1)[0].strip()
        if not line:
            continue
        cmd, *args = line.split()
        where = f"{source}:{lineno}"

        def nums(n: int, kind=float):
            if len(args) != n:
                raise ConfigError(where, f"{cmd} takes {n} arguments, got {len(args)}: {raw.strip()!r}")
            try:
                return [kind(a) if kind is float else int(float(a)) for a in args]
            except ValueError:
                raise ConfigError(where, f"{cmd}: non-numeric argument in {raw.strip()!r}") from None

        if cmd in ("sensorStop", "sensorStart", "flushCfg"):
            continue
        if cmd == "dfeDataOutputMode":
            (mode,) = nums(1, int)
            if mode != 1:
                raise ConfigError(where, f"dfeDataOutputMode {mode}: only frame-based chirps (1) are supported")
        elif cmd == "channelCfg":
            rx, tx, _casc = nums(3, int)
            c["rx_channel_en"], c["tx_channel_en"] = rx, tx
        elif cmd in ("adcCfg", "adcbufCfg", "lowPower", "guiMonitor", "version"):
            continue
        elif cmd == "profileCfg":
            v = nums(14)
            names = ["profile_id", "start_freq_ghz", "idle_time_us", "adc_start_time_us", "ramp_end_time_us",
                     "tx_out_power_backoff_db", "tx_phase_shifter", "freq_slope_mhz_per_us", "tx_start_time_us",
                     "num_adc_samples", "dig_out_sample_rate_ksps", "hpf_corner_freq1", "hpf_corner_freq2", "rx_gain_db"]
            for name, val in zip(names, v):
                p[name] = int(val) if isinstance(p[name], int) else float(val)
        elif cmd == "chirpCfg":
            v = nums(8)
            for idx in range(int(v[0]), int(v[1]) + 1):
                chirps[idx] = int(v[7])
        elif cmd == "frameCfg":
            v = nums(7)
            frame_chirps = (int(v[0]), int(v[1]))
            c["num_loops"], c["num_frames"], c["frame_period_ms"] = int(v[2]), int(v[3]), float(v[4])
        elif cmd == "compRangeBiasAndRxChanPhase":
            v = nums(25)
            comp = RangePhaseComp(v[0], tuple(complex(v[1 + 2 * i], v[2 + 2 * i]) for i in range(12)))
        elif cmd == "configDataPort":
            v = nums(2, int)
            link["data_baud"] = v[0]
        elif cmd == "rangeGateCfg":
            gate["first_bin"], gate["num_bins"] = nums(2, int)
        elif cmd == "sgFilterCfg":
            proc["sg_window_length"], proc["sg_polyorder"] = nums(2, int)
        elif cmd == "rangeWindowCfg":
            (code,) = nums(1, int)
            names = {v: k for k, v in WINDOW_CODES.items()}
            if code not in names:
                raise ConfigError(where, f"rangeWindowCfg {code}: valid types are {sorted(names)}")
            proc["window"] = names[code]
        elif cmd in IGNORED_COMMANDS:
            ignored.append((lineno, cmd))
        else:
            raise ConfigError(where, f"unknown command {cmd!r}")
    if frame_chirps is not None:
        order = []
        for idx in range(frame_chirps[0], frame_chirps[1] + 1):
            if idx not in chirps:
                raise ConfigError(source, f"frameCfg uses chirp {idx}, which no chirpCfg defines")
            en = chirps[idx]
            if en not in (1, 2, 4):
                raise ConfigError(source, f"chirp {idx} enables TX mask {en}: TDM needs exactly one TX per chirp")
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
        raise ConfigError(exc.key, f"{exc.args[0].split(': ', 1)[1]} (from {source})") from None
    return ParsedCfg(cfg, comp, ignored)


def read_cfg(path: str | Path, base: Config | None = None) -> ParsedCfg:
    return parse_cfg(Path(path).read_text(), base, source=str(path))
