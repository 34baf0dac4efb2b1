"""The gripper's width offset and force scale: commanded against measured.

**Width.** The jaws are sent to a ladder of openings across ``cfg.gripper.opening_m`` (empty), and the
opening each settles at is read back — the gripper's own report (GRIP_STATUS.WIDTH), or, better, a
calliper's reading typed in. A line fit ``measured = scale·commanded + offset`` gives the offset (the
fingers' zero) and the scale; its residuals say whether a line describes the gripper.

**Force** (only if the gripper reports force). The jaws close on a stiff gauge block with a ladder of
forces within ``cfg.gripper.force_n``; the held force each settles at against the commanded one gives the
scale ``reported = scale·commanded`` (a line through zero: no force without a command).

**Use.** :meth:`GripperCalibration.width_command` and :meth:`force_command` turn a wanted opening or force
into the command that gives it, checked against ``cfg.gripper`` — a correction never takes a command
outside the limits.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..links.arm.link import WorkspaceError, check_grip

__all__ = ["GripperCalibration", "fit_width", "fit_force", "measure_gripper", "GRIPPER_FORMAT",
           "load_gripper_calibration"]

GRIPPER_FORMAT = "fusegrasp.gripper/1"
#: a width scale this far from 1, or an offset this large, is a wrong measurement (or a wrong unit)
MAX_WIDTH_SCALE_ERROR = 0.2
MAX_WIDTH_OFFSET_M = 0.01
#: a force scale outside MIN_FORCE_SCALE … 1 / MIN_FORCE_SCALE: the gauge was not held, or another unit
MIN_FORCE_SCALE = 0.5


@dataclass
class GripperCalibration:
    width_offset_m: float
    width_scale: float
    width_rms_m: float
    force_scale: float | None = None     # None: the gripper does not report force (or it was not measured)
    force_rms_n: float | None = None

    def width_command(self, width_m: float, gripper) -> float:
        """The command that opens the jaws to ``width_m``, checked against ``gripper`` (cfg.gripper)."""
        cmd = (float(width_m) - self.width_offset_m) / self.width_scale
        check_grip(gripper, width_m=cmd, label=f"gripper opening {width_m} m (command {cmd:.5f} m after calibration)")
        return cmd

    def force_command(self, force_n: float, gripper) -> float:
        """The command that gives ``force_n``, checked against ``gripper``."""
        cmd = float(force_n) / (self.force_scale or 1.0)
        check_grip(gripper, force_n=cmd, label=f"grip force {force_n} N (command {cmd:.2f} N after calibration)")
        return cmd

    def summary(self) -> str:
        s = (f"gripper width: measured = {self.width_scale:.4f} x commanded {self.width_offset_m * 1e3:+.3f} mm "
             f"(residual {self.width_rms_m * 1e3:.3f} mm rms)")
        if self.force_scale is not None:
            s += f"\ngripper force: reported = {self.force_scale:.4f} x commanded (residual {self.force_rms_n:.3f} N rms)"
        else:
            s += "\ngripper force: not measured (no force reported)"
        return s

    def to_dict(self) -> dict:
        return {"format": GRIPPER_FORMAT, **asdict(self)}


def load_gripper_calibration(path) -> GripperCalibration:
    try:
        d = json.loads(Path(path).read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON ({exc})") from None
    if not isinstance(d, dict) or d.pop("format", None) != GRIPPER_FORMAT:
        raise ValueError(f"{path}: not a gripper calibration (format {GRIPPER_FORMAT!r})")
    try:
        gc = GripperCalibration(**d)
    except TypeError as exc:
        raise ValueError(f"{path}: {exc}") from None
    for k, v in asdict(gc).items():
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
            raise ValueError(f"{path}: {k} = {v!r} is not a finite number")
    if abs(gc.width_scale - 1) > MAX_WIDTH_SCALE_ERROR or abs(gc.width_offset_m) > MAX_WIDTH_OFFSET_M:
        raise ValueError(f"{path}: width scale {gc.width_scale} / offset {gc.width_offset_m} m is no gripper's "
                         f"(scale within 1 ± {MAX_WIDTH_SCALE_ERROR}, offset within ±{MAX_WIDTH_OFFSET_M * 1e3:.0f} mm)")
    if gc.force_scale is not None and not MIN_FORCE_SCALE <= gc.force_scale <= 1 / MIN_FORCE_SCALE:
        raise ValueError(f"{path}: force scale {gc.force_scale} is outside {MIN_FORCE_SCALE}…{1 / MIN_FORCE_SCALE:g}")
    return gc


def fit_width(commanded_m, measured_m) -> tuple[float, float, float]:
    """``(offset_m, scale, rms_m)`` of ``measured = scale·commanded + offset``; ValueError when the data
    cannot give it (fewer than 3 points, one opening, values not finite, or a fit no gripper has)."""
    c, m = np.asarray(commanded_m, float), np.asarray(measured_m, float)
    if c.shape != m.shape or c.size < 3 or not (np.all(np.isfinite(c)) and np.all(np.isfinite(m))):
        raise ValueError(f"gripper width: need at least 3 finite commanded/measured pairs, got {c.size}")
    if np.ptp(c) < 0.01:
        raise ValueError(f"gripper width: the commanded openings span {np.ptp(c) * 1e3:.1f} mm; spread them over "
                         "at least 10 mm to fit a scale")
    scale, offset = np.polyfit(c, m, 1)
    rms = float(np.sqrt(np.mean((m - (scale * c + offset)) ** 2)))
    if abs(scale - 1) > MAX_WIDTH_SCALE_ERROR or abs(offset) > MAX_WIDTH_OFFSET_M:
        raise ValueError(f"gripper width: measured = {scale:.3f} x commanded {offset * 1e3:+.1f} mm is no gripper's "
                         f"error (scale within ±{MAX_WIDTH_SCALE_ERROR:g}, offset within ±{MAX_WIDTH_OFFSET_M * 1e3:g} mm): "
                         "are the measurements in metres?")
    return float(offset), float(scale), rms


def fit_force(commanded_n, reported_n) -> tuple[float, float]:
    """``(scale, rms_n)`` of ``reported = scale·commanded``."""
    c, r = np.asarray(commanded_n, float), np.asarray(reported_n, float)
    if c.shape != r.shape or c.size < 2 or not (np.all(np.isfinite(c)) and np.all(np.isfinite(r))) or not np.any(c > 0):
        raise ValueError(f"gripper force: need at least 2 finite commanded/reported pairs, got {c.size}")
    scale = float(c @ r / (c @ c))
    if not MIN_FORCE_SCALE <= scale <= 1 / MIN_FORCE_SCALE:
        raise ValueError(f"gripper force: reported = {scale:.3f} x commanded; outside 0.5-2 the gripper did not "
                         "hold the gauge (or reports another unit)")
    return scale, float(np.sqrt(np.mean((r - scale * c) ** 2)))


def _settle(arm, seq: int, timeout_s: float, hold_s: float) -> dict:
    arm.wait_gripper(seq, timeout_s)
    time.sleep(hold_s)
    return dict(arm.grip_status)


def measure_gripper(arm, cfg, *, n_widths: int = 5, gauge_width_m: float | None = None, forces_n=None,
                    speed_m_s: float | None = None, hold_s: float = 0.15, measured_widths_m=None,
                    place_gauge=None) -> GripperCalibration:
    """Run the width ladder (and, given a gauge block in the jaws' path, the force ladder) on ``arm`` (an
    :class:`~fusegrasp.links.arm.ArmLink`). The width ladder runs with empty jaws; then ``place_gauge()`` is
    called (the command asks the user to put the gauge block between the jaws) before the force ladder.
    ``measured_widths_m``: a calliper's readings at the ladder's openings, used instead of the gripper's
    report. Every command is checked before it is sent."""
    g = cfg.gripper
    lo, hi = g.opening_m
    widths = np.linspace(lo + 0.1 * (hi - lo), hi - 0.05 * (hi - lo), n_widths)
    speed = speed_m_s if speed_m_s is not None else min(g.speed_m_s[1], max(g.speed_m_s[0], 0.05))
    forces = list(forces_n) if forces_n is not None else list(np.linspace(g.force_n[0] + 0.2 * (g.force_n[1] - g.force_n[0]),
                                                                         g.force_n[1] * 0.6, 3))
    for w in widths:
        check_grip(g, width_m=float(w), speed_m_s=speed, label="gripper width ladder")
    for f in forces:
        check_grip(g, force_n=float(f), label="gripper force ladder")
    if gauge_width_m is not None:
        check_grip(g, width_m=gauge_width_m, label="gauge block")
    reported = []
    for w in widths:
        st = _settle(arm, arm.grip_move(float(w), speed_m_s=speed), 5.0, hold_s)
        if not np.isfinite(st.get("WIDTH", float("nan"))):
            raise WorkspaceError("gripper: no width reported (GRIP_STATUS)")
        reported.append(float(st["WIDTH"]))
    measured = reported if measured_widths_m is None else list(measured_widths_m)
    if len(measured) != len(widths):
        raise ValueError(f"gripper width: {len(measured)} measured widths for {len(widths)} commanded openings")
    off, scale, rms = fit_width(widths, measured)
    fs = frms = None
    if gauge_width_m is not None:
        if place_gauge is not None:
            place_gauge()
        held = []
        for f in forces:
            close_to = max(lo, gauge_width_m - 0.01)
            st = _settle(arm, arm.grasp(close_to, force_n=float(f), speed_m_s=speed), 5.0, hold_s)
            held.append(float(st.get("FORCE", float("nan"))))
            arm.wait_gripper(arm.release(hi, speed_m_s=speed), 5.0)
        if any(np.isfinite(held)) and max(held) > 0:
            fs, frms = fit_force(forces, held)
    return GripperCalibration(off, scale, rms, fs, frms)
