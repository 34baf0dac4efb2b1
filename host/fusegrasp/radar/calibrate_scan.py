"""Calibrate from a scan of a static point target: radar–arm latency, channel gains/delays, range bias.

Order matters: the latency is estimated first (it moves whole passes and would otherwise be absorbed
into wrong channel phases), then the channels are calibrated on the re-synchronised data.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..session import Session
from ..sync.latency import LatencyEstimate, estimate_latency
from ..sync.streams import pose_track_from_session, radar_frames_from_session, synchronise
from .aperture import channel_positions, wavenumber_samples
from .calibration import CalibrationParams, estimate_calibration


@dataclass
class CalibrationResult:
    params: CalibrationParams
    latency: LatencyEstimate | None

    def summary(self) -> str:
        p = self.params
        lines = []
        if self.latency is not None:
            lines.append(f"radar-arm latency {self.latency.latency_s * 1e3:.3f} ms "
                         f"(coherence x{self.latency.coherence_gain:.2f}, {self.latency.n_frames_used} frames)")
        lines.append(f"target at {np.round(np.asarray(p.target_m) * 1e3, 2).tolist()} mm, common range bias "
                     f"{p.range_bias_m * 1e3:.2f} mm")
        lines.append("channel gains (dB, deg): " + ", ".join(
            f"{20 * np.log10(abs(g)):+.1f}/{np.degrees(np.angle(g)):+.0f}" for g in p.gains))
        lines.append("channel delays (ps): " + ", ".join(f"{t * 1e12:+.1f}" for t in p.delays_s))
        return "\n".join(lines)


def calibrate_session(session: Session, *, target_m=None, estimate_delay: bool = True) -> CalibrationResult:
    cfg = session.config
    frames, arm = radar_frames_from_session(session), pose_track_from_session(session)
    lat = None
    latency = 0.0
    if estimate_delay:
        lat = estimate_latency(frames, arm, cfg, target_m)
        latency, target_m = lat.latency_s, lat.target_m
    scan = synchronise(frames, arm, cfg, latency_s=latency)
    s, freqs = wavenumber_samples(scan.frames, cfg)
    tx, rx = channel_positions(scan, cfg)
    params = estimate_calibration(s, freqs, tx, rx, initial=None if target_m is None else np.asarray(target_m))
    params.diagnostics["latency_s"] = latency
    return CalibrationResult(params, lat)
