"""The run's configuration: one TOML, the project's sections (radar profile, scan raster, workspace,
gripper limits, grip policy, camera mount, …: :mod:`fusegrasp.config`) plus a ``[run]`` table with the
devices by URL, the rig's files, the models, the poses and the cycle's limits (docs/run.md).

Every value is checked when the file is read — before any link is opened or anything moves; an error
names the key (``run.drop_m``) and the file. Paths are relative to the TOML's folder.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from ..config import Config, ConfigError, config_from_dict, default_config
from ..config.schema import read_text

__all__ = ["RunSettings", "RunConfig", "load_run_config", "run_config_from_dict", "TARGET_CLASSES"]

TARGET_CLASSES = ("glass", "plastic", "opaque", "unknown")   # unknown: not classified (material_model = "none")


@dataclass(frozen=True)
class RunSettings:
    # devices by URL: the same strings `fusegrasp record` takes ("" = none given)
    radar: str = "auto"                       # CLI_URL,DATA_URL or auto (USB discovery)
    arm: str = ""                             # INTERFACE:CHANNEL (socketcan:can0, tcp_hub:127.0.0.1:PORT)
    camera: str = ""                          # realsense://, v4l2:///dev/videoN?color=…&intrinsics=…
    # the rig's files (from `fusegrasp calibrate --reflector-edge` and a scan of the empty table)
    calibration: str = ""
    background: str = ""
    gripper_calibration: str = ""             # `fusegrasp calibrate-gripper`'s JSON ("" = commands as they are)
    # models ("" = the shipped one of fusegrasp.models)
    depth_model: str = ""
    material_model: str = ""                  # "none": find objects but do not classify them
    grasp_model: str = ""
    # poses (tool point, world frame: table centre, z up), the reference orientation (radar looking down)
    observation_m: tuple = (0.0, 0.0, 0.60)   # where the camera captures the table (the paper's 0.6 m)
    drop_m: tuple = (0.25, -0.25, 0.20)       # where an object is let go
    drop_radius_m: float = 0.06               # the drop zone about drop_m (the gripper opens only there)
    approach_m: float = 0.08                  # pre-grasp: this far above the grasp
    lift_m: float = 0.12                      # lift: this far above the grasp
    test_lift_m: float = 0.01                 # the low-confidence rule's test lift (then a regrasp on slip)
    speed_m_s: float = 0.15                   # moves between poses (≤ workspace.max_speed_m_s)
    # the cycle
    targets: tuple = ("glass", "plastic")     # classes picked; the others are avoided
    clearance_m: float = 0.01                 # open jaws keep this far from every other object
    max_attempts: int = 6                     # grasp attempts in all
    max_tries: int = 2                        # attempts on one object (followed between scans by its place)
    max_scans: int = 4                        # scans (images of the table) in all
    arm_fault: str = "stop"                   # an arm fault during an attempt: "stop" the run, or "retreat" and go on
    scan_retries: int = 1                     # a scan that failed (radar gone, frames lost) is redone this often
    max_lost_frames: float = 0.02             # share of a scan's frames that may be lost before it is redone
    capture_frames: int = 3                   # camera frames per capture (the last is used)
    camera_timeout_s: float = 5.0
    # memory: the RMA's cache of phase factors (fusegrasp.radar.sar); it saves a third of a repeated
    # z-stack's time but holds up to this much; 0 keeps the run's peak within the 400 MB budget
    rma_phase_cache_mb: int = 0
    # the first scan's stages run once on the empty table's scan while the scan runs (FFT plans, the
    # models' first inference): the first grasp command then comes at the stages' steady speed
    warm_up: bool = True


@dataclass(frozen=True)
class RunConfig:
    config: Config = field(default_factory=default_config)
    run: RunSettings = field(default_factory=RunSettings)
    base: Path = Path(".")                    # the TOML's folder: relative paths are from there
    source: str = "defaults"

    def path(self, value: str) -> Path | None:
        return None if not value else (self.base / value if not Path(value).is_absolute() else Path(value))


def _number(key, v, lo=None, hi=None, *, integer=False, open_lo=False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not isinstance(v, int)):
        raise ConfigError(key, f"{v!r} is not {'a whole number' if integer else 'a number'}")
    if not math.isfinite(v):
        raise ConfigError(key, f"{v} is not finite")
    if lo is not None and (v <= lo if open_lo else v < lo):
        raise ConfigError(key, f"{v} must be {'>' if open_lo else '>='} {lo}")
    if hi is not None and v > hi:
        raise ConfigError(key, f"{v} must be <= {hi}")
    return v


def _vector(key, v) -> tuple:
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise ConfigError(key, f"{v!r} is not an [x, y, z] position in metres")
    return tuple(float(_number(f"{key}[{i}]", x)) for i, x in enumerate(v))


def run_config_from_dict(data: dict, *, base: Path = Path("."), source: str = "dict") -> RunConfig:
    """The project's sections through :func:`fusegrasp.config.config_from_dict`; ``[run]`` checked here."""
    data = dict(data)
    run = data.pop("run", {})
    if not isinstance(run, dict):
        raise ConfigError("run", "must be a table ([run])")
    cfg = config_from_dict(data)
    known = {f.name: f for f in fields(RunSettings)}
    kw = {}
    for k, v in run.items():
        key = f"run.{k}"
        if k not in known:
            raise ConfigError(key, f"unknown key; known: {', '.join(known)}")
        default = known[k].default
        if isinstance(default, str):
            if not isinstance(v, str):
                raise ConfigError(key, f"{v!r} is not a string")
            if k == "arm_fault" and v not in ("stop", "retreat"):
                raise ConfigError(key, f"{v!r}: \"stop\" or \"retreat\"")
            kw[k] = v
        elif isinstance(default, bool):
            if not isinstance(v, bool):
                raise ConfigError(key, f"{v!r} is not true or false")
            kw[k] = v
        elif k in ("observation_m", "drop_m"):
            kw[k] = _vector(key, v)
        elif k == "targets":
            if not isinstance(v, list) or not v or any(t not in TARGET_CLASSES for t in v):
                raise ConfigError(key, f"{v!r}: a non-empty list of {', '.join(TARGET_CLASSES)}")
            kw[k] = tuple(v)
        elif isinstance(default, int):
            kw[k] = int(_number(key, v, 0 if k in ("scan_retries", "rma_phase_cache_mb") else 1, integer=True))
        elif k == "max_lost_frames":
            kw[k] = float(_number(key, v, 0.0, 1.0))
        else:
            kw[k] = float(_number(key, v, 0.0, open_lo=True))
    rs = RunSettings(**kw)
    ws = cfg.workspace
    if rs.speed_m_s > ws.max_speed_m_s:
        raise ConfigError("run.speed_m_s", f"{rs.speed_m_s} m/s is above workspace.max_speed_m_s {ws.max_speed_m_s}")
    return RunConfig(cfg, rs, base, source)


def load_run_config(path: str | Path | None = None) -> RunConfig:
    """Read a run TOML (None: the defaults). Errors name the key and the file."""
    if path is None:
        return RunConfig()
    text = read_text(path, "run configuration")
    try:
        data = tomllib.loads(text)
    except ValueError as exc:
        raise ConfigError(str(path), f"not valid TOML: {exc}") from None
    try:
        return run_config_from_dict(data, base=Path(path).resolve().parent, source=str(path))
    except ConfigError as exc:
        raise exc.located(path) from None


def with_devices(rc: RunConfig, **urls) -> RunConfig:
    """The same configuration with some [run] values replaced (the emulators' URLs and files)."""
    return replace(rc, run=replace(rc.run, **urls))
