"""Typed configuration: radar profile, antennas, scan, workspace, range gate, processing, link.

Defaults are those of docs/design.md §3. A configuration is a frozen tree of dataclasses;
:mod:`.load` reads TOML into it (unknown keys are errors) and validates it (:mod:`.validate`: every
value against the IWR6843 limits table, a :class:`ConfigError` naming the key and the limit);
``dump_config`` writes it back.
Quantities that follow from the configuration (frequencies, phase centres, gate, link budget) are
computed in :mod:`fusegrasp.config.derived` only.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, fields, is_dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, get_type_hints

import tomli_w

from ..constants import C
#: λ at 62 GHz: the ISK's antennas are laid out in multiples of it (docs/design.md §2)
LAMBDA_62GHZ_M = C / 62e9


class ConfigError(ValueError):
    """An invalid configuration value; ``key`` is its dotted path (``profile.freq_slope_mhz_per_us``),
    a ``file:line`` or a file name."""

    def __init__(self, key: str, message: str):
        self.key = key
        self.message = message
        super().__init__(f"{key}: {message}")

    def located(self, where: str | Path) -> "ConfigError":
        """The same error with the file it came from appended (``... (in cfg.toml)``)."""
        return ConfigError(self.key, f"{self.message} (in {where})")


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of a settings file; a missing, unreadable or non-UTF-8 file is a
    :class:`ConfigError` naming it (``what`` says which kind of file, for the message)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(str(path), f"{what} does not exist") from None
    except IsADirectoryError:
        raise ConfigError(str(path), f"is a directory, not a {what}") from None
    except OSError as exc:
        raise ConfigError(str(path), f"cannot read the {what}: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise ConfigError(f"{path}:{line}", f"byte 0x{data[exc.start]:02x} at offset {exc.start} is not UTF-8 "
                          f"text (a {what} is UTF-8)") from None


@dataclass(frozen=True)
class ProfileConfig:
    """TI ``profileCfg`` (same order, names and units as the SDK's 14 parameters)."""
    profile_id: int = 0
    start_freq_ghz: float = 60.0
    idle_time_us: float = 7.0
    adc_start_time_us: float = 3.0
    ramp_end_time_us: float = 62.0
    tx_out_power_backoff_db: int = 0
    tx_phase_shifter: int = 0
    freq_slope_mhz_per_us: float = 61.875
    tx_start_time_us: float = 1.0
    num_adc_samples: int = 256
    dig_out_sample_rate_ksps: float = 4400.0
    hpf_corner_freq1: int = 0
    hpf_corner_freq2: int = 0
    rx_gain_db: int = 30


@dataclass(frozen=True)
class ChirpFrameConfig:
    """``channelCfg``, the TDM chirp order (``chirpCfg``) and ``frameCfg``."""
    rx_channel_en: int = 15          # RX0..RX3
    tx_channel_en: int = 5           # TX1 and TX3 (bits 0 and 2)
    tx_order: tuple[int, ...] = (1, 3)   # TX number of chirp 0, chirp 1, ... (txEnable bit = 1 << (tx-1))
    num_loops: int = 1               # chirp loops per frame (summed coherently on chip)
    num_frames: int = 0              # 0 = until sensorStop
    frame_period_ms: float = 10.0


@dataclass(frozen=True)
class AntennaConfig:
    """ISK antenna positions in the radar frame (metres): y across the motion, x along it, z up.

    The array line is y: RX at λ/2 pitch, TX1 and TX3 2λ apart (λ at 62 GHz), so the 8 TX/RX phase
    centres lie at λ/4 pitch. The radar frame's origin is the point the arm's pose reports.
    """
    tx_m: tuple[tuple[float, float, float], ...] = (
        (0.0, 0.0, 0.0),
        (0.0, 2 * LAMBDA_62GHZ_M, 0.0),
    )
    rx_m: tuple[tuple[float, float, float], ...] = tuple(
        (0.0, i * LAMBDA_62GHZ_M / 2, 0.0) for i in range(4)
    )


@dataclass(frozen=True)
class ScanConfig:
    """Serpentine raster: ``nx`` frames per pass along x, ``passes`` passes stepped in y.

    ``dx_m`` 0 means "the phase-centre pitch" (λ/4); the pass step is always 8 × that pitch so the
    passes tile y. ``z0_m`` is the aperture height above the table (the image plane).
    """
    nx: int = 161
    passes: int = 11
    dx_m: float = 0.0
    z0_m: float = 0.40
    centre_xy_m: tuple[float, float] = (0.0, 0.0)
    turn_time_s: float = 0.5
    settle_time_s: float = 0.2


@dataclass(frozen=True)
class WorkspaceConfig:
    """Box the arm's radar/tool point must stay inside (world frame: table centre, z up), and motion limits."""
    x_m: tuple[float, float] = (-0.35, 0.35)
    y_m: tuple[float, float] = (-0.35, 0.35)
    z_m: tuple[float, float] = (0.05, 0.90)
    table_size_m: tuple[float, float] = (0.50, 0.50)
    max_object_height_m: float = 0.20
    max_speed_m_s: float = 0.25
    max_accel_m_s2: float = 1.0
    #: the tool's orientation in a motion target: its axis within this cone about the vertical (the radar
    #: looking down is 0), and its yaw about the vertical within this range (a parallel gripper is
    #: symmetric under a half turn, so ±90° reaches every grasp angle)
    max_tilt_deg: float = 30.0
    yaw_deg: tuple[float, float] = (-90.0, 90.0)


@dataclass(frozen=True)
class GripperConfig:
    """Limits of the parallel gripper's commands (checked before anything is sent). The defaults are
    those of a common 85 mm-stroke gripper; set them from your gripper's datasheet."""
    opening_m: tuple[float, float] = (0.0, 0.085)
    force_n: tuple[float, float] = (5.0, 100.0)
    speed_m_s: tuple[float, float] = (0.01, 0.15)


@dataclass(frozen=True)
class GripConfig:
    """The grip force policy of the material step (docs/material.md §4): the slip limit
    F ≥ S_f·m·(g + a)/(2μ)·(1 + d/r_t) with the mass from the completed depth's geometry at the class's
    upper-bound wall and density, a crush cap for plastic from a thin ring under two opposite loads, and
    the test-lift rule for a low-confidence class. Every force is checked against ``gripper.force_n``.
    Sources of the defaults: docs/references.md, "Grip force"."""
    safety_factor: float = 2.0
    #: lift and shake acceleration (m/s²): at least the arm's ``workspace.max_accel_m_s2``
    accel_m_s2: float = 2.0
    #: pad friction coefficients on glass and on plastic
    friction_glass: float = 0.4
    friction_plastic: float = 0.35
    #: radius of a pad's contact patch (m): its torsional friction (2/3)·μ·F·r resists an off-centre weight
    pad_radius_m: float = 0.01
    #: the pad's height along the wall (m): the length of ring that takes a pinch, and the lever of the
    #: pads' pressure against a tipping moment
    pad_height_m: float = 0.02
    glass_wall_max_m: float = 5.0e-3
    glass_density_kg_m3: float = 2500.0
    plastic_wall_max_m: float = 4.0e-3
    plastic_density_kg_m3: float = 1380.0
    #: the crush cap's ring: wall, Young's modulus and the largest squeeze of the diameter allowed
    crush_wall_m: float = 0.5e-3
    crush_modulus_pa: float = 1.3e9
    crush_deflection_m: float = 3.0e-3
    #: below this confidence the class is not trusted: plastic force, test lift, regrasp with glass force on slip
    min_confidence: float = 0.8
    #: the gripper closing this much further during the test lift means the object slips (m)
    slip_width_m: float = 2.0e-3


@dataclass(frozen=True)
class GateConfig:
    """Range gate: FFT bins ``first_bin`` … ``first_bin + num_bins - 1`` are streamed."""
    first_bin: int = 4
    num_bins: int = 16


@dataclass(frozen=True)
class ProcessingConfig:
    """On-chip fast-time processing before the range FFT."""
    sg_window_length: int = 7        # 0 disables the Savitzky–Golay filter
    sg_polyorder: int = 2
    window: str = "hann"             # periodic Hann w[n] = 0.5 - 0.5 cos(2πn/N), or "rect"


@dataclass(frozen=True)
class CameraMountConfig:
    """The RGB-D camera's pose in the tool frame: the frame of the arm's pose stream (the recorded
    ``quat_wxyz`` poses), with the radar's antenna reference at its origin and the boresight along −z
    when the tool's orientation is the identity. That is not in general the arm's native flange frame:
    run the hand-eye calibration (e.g. OpenCV ``calibrateHandEye``) on the recorded poses, then
    ``rpy_deg = Rotation.from_matrix(R_cam2tool).as_euler("xyz", degrees=True)`` (SciPy) and
    ``position_m = t_cam2tool``. ``position_m``: the camera's optical centre; ``rpy_deg``: the camera
    axes (x right, y down, z forward in the image) as extrinsic x-y-z rotations of the tool axes.
    The defaults are no measurement: a camera at the radar's reference looking along its boresight,
    image x along tool +x (``fusegrasp.infer.camera_pose`` warns when it is used)."""
    position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy_deg: tuple[float, float, float] = (180.0, 0.0, 0.0)


@dataclass(frozen=True)
class LinkConfig:
    cli_baud: int = 115200
    data_baud: int = 921600


@dataclass(frozen=True)
class Config:
    profile: ProfileConfig = field(default_factory=ProfileConfig)
    chirp: ChirpFrameConfig = field(default_factory=ChirpFrameConfig)
    antenna: AntennaConfig = field(default_factory=AntennaConfig)
    scan: ScanConfig = field(default_factory=ScanConfig)
    workspace: WorkspaceConfig = field(default_factory=WorkspaceConfig)
    gate: GateConfig = field(default_factory=GateConfig)
    processing: ProcessingConfig = field(default_factory=ProcessingConfig)
    link: LinkConfig = field(default_factory=LinkConfig)
    camera: CameraMountConfig = field(default_factory=CameraMountConfig)
    gripper: GripperConfig = field(default_factory=GripperConfig)
    grip: GripConfig = field(default_factory=GripConfig)

    def replace(self, **sections: Any) -> "Config":
        """Copy with some fields changed: ``cfg.replace(scan={"nx": 33}, gate={"num_bins": 12})``."""
        changes = {}
        for name, value in sections.items():
            current = getattr(self, name)
            changes[name] = dataclasses.replace(current, **value) if isinstance(value, dict) else value
        return dataclasses.replace(self, **changes)


# ---------------------------------------------------------------------------------------------- I/O

def _to_plain(obj: Any) -> Any:
    if is_dataclass(obj):
        return {f.name: _to_plain(getattr(obj, f.name)) for f in fields(obj)}
    if isinstance(obj, tuple):
        return [_to_plain(v) for v in obj]
    return obj


def _coerce(key: str, hint: Any, value: Any) -> Any:
    origin = getattr(hint, "__origin__", None)
    if is_dataclass(hint):
        if not isinstance(value, dict):
            raise ConfigError(key, f"expected a table, got {value!r}")
        return _from_dict(hint, value, key)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(key, f"expected an array, got {value!r}")
        args = hint.__args__
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(f"{key}[{i}]", args[0], v) for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(key, f"expected {len(args)} values, got {len(value)}")
        return tuple(_coerce(f"{key}[{i}]", a, v) for i, (a, v) in enumerate(zip(args, value)))
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(key, f"expected a number, got {value!r}")
        try:
            return float(value)
        except OverflowError:   # an integer beyond the double range
            raise ConfigError(key, f"an integer of {len(str(abs(value)))} digits is not a finite number") from None
    if hint is int:
        if isinstance(value, bool) or not (isinstance(value, int) or (isinstance(value, float) and value.is_integer())):
            raise ConfigError(key, f"expected an integer, got {value!r}")
        return int(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(key, f"expected a string, got {value!r}")
        return value
    return value


@lru_cache(maxsize=None)
def _hints(cls: type) -> dict:
    return get_type_hints(cls)


def _from_dict(cls: type, data: dict, prefix: str = "") -> Any:
    hints = _hints(cls)
    names = {f.name for f in fields(cls)}
    for k in data:
        if k not in names:
            where = f"{prefix}.{k}" if prefix else k
            raise ConfigError(where, f"unknown key (valid: {', '.join(sorted(names))})")
    kwargs = {}
    for k, v in data.items():
        where = f"{prefix}.{k}" if prefix else k
        kwargs[k] = _coerce(where, hints[k], v)
    return cls(**kwargs)


def config_to_dict(cfg: Config) -> dict:
    return _to_plain(cfg)


def dumps_config(cfg: Config) -> str:
    return tomli_w.dumps(config_to_dict(cfg))


def dump_config(cfg: Config, path: str | Path) -> None:
    Path(path).write_text(dumps_config(cfg))
