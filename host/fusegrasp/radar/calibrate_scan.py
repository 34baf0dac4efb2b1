"""Calibrate from a scan of a static point target: radar–arm latency, channel gains/delays, range bias,
and (given the reflector's radar cross-section) the radar image's full scale.

Order matters: the latency is estimated first (it moves whole passes and would otherwise be absorbed
into wrong channel phases), then the channels are calibrated on the re-synchronised data.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree

from ..session import Session
from ..sync.latency import LatencyEstimate, estimate_latency
from ..sync.streams import (PoseTrack, RadarFrames, frame_times, pose_track_from_session, radar_frames_from_session,
                            synchronise)
from .aperture import channel_positions, wavenumber_samples
from .calibration import CalibrationParams, estimate_calibration
from .full_scale import check_rcs, measure_full_scale

log = logging.getLogger(__name__)


@dataclass
class CalibrationResult:
    params: CalibrationParams
    latency: LatencyEstimate | None
    full_scale_error: str | None = None   # why the full scale asked for was not measured

    def summary(self) -> str:
        p = self.params
        lines = []
        if self.latency is not None:
            lines.append(f"radar-arm latency {self.latency.latency_s * 1e3:.3f} ms "
                         f"(coherence x{self.latency.coherence_gain:.2f}, {self.latency.n_frames_used} frames)")
        lines.append(f"target at {np.round(np.asarray(p.target_m) * 1e3, 2).tolist()} mm, common range bias "
                     f"{p.range_bias_m * 1e3:.2f} mm")
        if p.full_scale is not None:
            fs = p.diagnostics.get("full_scale", {})
            lines.append(f"radar full scale {p.full_scale:.4g} (reflector {fs.get('rcs_m2', float('nan')):.3g} m², "
                         f"place correction {fs.get('correction_db', float('nan')):+.2f} dB)")
        lines.append("channel gains (dB, deg): " + ", ".join(
            f"{20 * np.log10(abs(g)):+.1f}/{np.degrees(np.angle(g)):+.0f}" for g in p.gains))
        lines.append("channel delays (ps): " + ", ".join(f"{t * 1e12:+.1f}" for t in p.delays_s))
        return "\n".join(lines)


def subtract_background_frames(frames: RadarFrames, arm: PoseTrack, background: Session) -> RadarFrames:
    """Subtract, from every frame, the empty-workspace frame recorded nearest to the same position.

    The calibration target usually stands on the table, whose flat echo is far stronger than the
    target's; both scans follow the same raster, so matching by position (nearest radar position at the
    first chirp, before any latency correction — both scans carry the same latency) removes it coherently.
    """
    cfg = background.config
    bf, barm = radar_frames_from_session(background), pose_track_from_session(background)
    if bf.profiles.shape[1:] != frames.profiles.shape[1:] or bf.first_bin != frames.first_bin:
        raise ValueError(f"background {background.path} has gate {bf.first_bin}+{bf.profiles.shape[-1]}, the scan "
                         f"{frames.first_bin}+{frames.profiles.shape[-1]}: record both with one configuration")
    t_s, _ = frame_times(frames, cfg)
    t_b, _ = frame_times(bf, cfg)
    p_s = arm.at(np.clip(t_s[:, 0], arm.t_first, arm.t_last))[0]
    p_b = barm.at(np.clip(t_b[:, 0], barm.t_first, barm.t_last))[0]
    dist, idx = cKDTree(p_b).query(p_s)
    out = frames.subset(np.arange(len(frames.frame_number)))
    out.profiles = frames.profiles - bf.profiles[idx]
    log.info("background: matched %d frames, median position mismatch %.1f um", len(idx), 1e6 * np.median(dist))
    return out


def calibrate_session(session: Session, *, target_m=None, estimate_delay: bool = True,
                      background: Session | None = None, reflector_rcs_m2: float | None = None) -> CalibrationResult:
    """Latency, then channel calibration, from a point-target scan (``background``: the same raster, empty).

    ``reflector_rcs_m2``: the reflector's radar cross-section (m²); given, the radar image's full scale
    is measured too (:mod:`.full_scale`) and stored in the parameters."""
    if reflector_rcs_m2 is not None:
        check_rcs(reflector_rcs_m2)
    cfg = session.config
    frames, arm = radar_frames_from_session(session), pose_track_from_session(session)
    if background is not None:
        frames = subtract_background_frames(frames, arm, background)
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
    err = None
    if reflector_rcs_m2 is not None:
        # a refusal here keeps the channel calibration: it is reported, not raised
        try:
            m = measure_full_scale(session, params, rcs_m2=reflector_rcs_m2, background=background, latency_s=latency)
            params = replace(params, full_scale=m.full_scale,
                             diagnostics={**params.diagnostics, "full_scale": m.to_dict()})
        except ValueError as exc:
            err = str(exc)
            log.error("radar full scale not measured: %s", err)
    return CalibrationResult(params, lat, err)
