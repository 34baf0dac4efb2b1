"""Radar frames and arm poses onto one time axis (paper Sec. III-A-1, docs/design.md §3 "Timing").

1. Radar: decode the frames, map device ticks to host time (:func:`~fusegrasp.sync.clock.fit_clock`, the
   UART airtime of each frame removed).
2. Arm: map the arm's own timestamps to host time the same way.
3. The arm's first and last samples bound the scan: frames outside are dropped (counted).
4. Each chirp's pose is interpolated at its sampling midpoint (linear in position, slerp in orientation),
   or taken from the nearest arm sample as the paper does (``method="nearest"``).
5. A constant radar–arm offset ``latency_s`` (radar stamps late by that much) is subtracted before the
   look-up; :mod:`fusegrasp.sync.latency` estimates it from the data.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..config import Config, derive
from ..session import Session, SessionError
from ..wire import FrameDecoder
from .clock import ClockModel, fit_clock

log = logging.getLogger(__name__)

METHODS = ("interp", "nearest")


@dataclass
class RadarFrames:
    """Decoded radar frames of a session, in arrival order."""
    frame_number: np.ndarray      # (n,) uint32 as received
    ticks: np.ndarray             # (n,) uint64 frame-start ticks
    tick_rate_hz: int
    chirp_offsets_ticks: np.ndarray  # (n_chirps,)
    host_rx_s: np.ndarray         # (n,) host receive time of the frame's last byte
    nbytes: np.ndarray            # (n,) frame size on the wire
    first_bin: int
    profiles: np.ndarray          # (n, 8, M) complex64 gated range bins
    saturation_mask: np.ndarray   # (n,) uint8
    dropped_bytes: int = 0
    corrupt_frames: int = 0
    missing_frames: int = 0       # gaps in the frame counter

    def subset(self, keep: np.ndarray) -> "RadarFrames":
        return RadarFrames(self.frame_number[keep], self.ticks[keep], self.tick_rate_hz, self.chirp_offsets_ticks,
                           self.host_rx_s[keep], self.nbytes[keep], self.first_bin, self.profiles[keep],
                           self.saturation_mask[keep], self.dropped_bytes, self.corrupt_frames, self.missing_frames)


def radar_frames_from_session(session: Session) -> RadarFrames:
    """Decode every ``/radar/frames`` message (each through a resynchronising decoder)."""
    msgs = session.radar_messages()
    dec = FrameDecoder()
    rows = []
    for m in msgs:
        for f in dec.feed(m.data):
            rows.append((f, m.host_time_s, f.packet_len))
    if not rows:
        raise SessionError(f"session {session.path}: none of its {len(msgs)} radar messages holds a valid frame "
                           f"({dec.stats.corrupt_frames} corrupt; last error: {dec.stats.errors[-1:] or 'none'})")
    f0 = rows[0][0]
    if f0.tick_rate_hz is None:
        raise SessionError(f"session {session.path}: radar frames carry no timing TLV; cannot place them in time")
    shapes = {r[0].profiles.shape for r in rows}
    if len(shapes) != 1 or len({r[0].first_bin for r in rows}) != 1:
        raise SessionError(f"session {session.path}: the gate changes within the scan ({sorted(shapes)})")
    fn = np.array([r[0].frame_number for r in rows], np.int64)
    gaps = np.diff(fn) % (1 << 32)
    missing = int(np.sum(np.maximum(gaps - 1, 0)))
    return RadarFrames(
        frame_number=fn,
        ticks=np.array([r[0].frame_start_ticks for r in rows], np.uint64),
        tick_rate_hz=int(f0.tick_rate_hz),
        chirp_offsets_ticks=np.asarray(f0.chirp_offsets_ticks, np.int64),
        host_rx_s=np.array([r[1] for r in rows]),
        nbytes=np.array([r[2] for r in rows]),
        first_bin=int(f0.first_bin),
        profiles=np.stack([r[0].profiles for r in rows]),
        saturation_mask=np.array([r[0].saturation_mask for r in rows], np.uint8),
        dropped_bytes=dec.stats.dropped_bytes, corrupt_frames=dec.stats.corrupt_frames, missing_frames=missing)


@dataclass
class PoseTrack:
    """Arm poses on the host time axis."""
    time_s: np.ndarray            # (n,) host time of each pose
    xyz_m: np.ndarray             # (n, 3)
    quat_wxyz: np.ndarray         # (n, 4)
    clock: ClockModel
    missing_samples: int = 0

    @property
    def t_first(self) -> float:
        return float(self.time_s[0])

    @property
    def t_last(self) -> float:
        return float(self.time_s[-1])

    def at(self, t_s: np.ndarray, method: str = "interp") -> tuple[np.ndarray, np.ndarray]:
        """Pose at host times ``t_s`` (any shape): (…, 3) positions and (…, 4) quaternions w x y z."""
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        t = np.asarray(t_s, float)
        flat = t.ravel()
        if method == "nearest":
            idx = np.clip(np.searchsorted(self.time_s, flat), 1, len(self.time_s) - 1)
            idx -= (flat - self.time_s[idx - 1]) < (self.time_s[idx] - flat)
            xyz, q = self.xyz_m[idx], self.quat_wxyz[idx]
        else:
            xyz = np.stack([np.interp(flat, self.time_s, self.xyz_m[:, i]) for i in range(3)], axis=-1)
            rots = Rotation.from_quat(self.quat_wxyz[:, [1, 2, 3, 0]])
            q = Slerp(self.time_s, rots)(np.clip(flat, self.t_first, self.t_last)).as_quat()[:, [3, 0, 1, 2]]
        return xyz.reshape(t.shape + (3,)), q.reshape(t.shape + (4,))


def pose_track_from_session(session: Session) -> PoseTrack:
    p = session.poses()
    if len(p) < 3:
        raise SessionError(f"session {session.path}: {len(p)} arm poses, too few to bound a scan")
    order = np.argsort(p["arm_time_s"], kind="stable")
    p = p[order]
    uniq = np.concatenate([[True], np.diff(p["arm_time_s"]) > 0])
    p = p[uniq]
    clock = fit_clock(p["arm_time_s"], p["host_time_s"])
    seq = p["seq"].astype(np.int64)
    missing = int(np.sum(np.maximum((np.diff(seq) % (1 << 32)) - 1, 0)))
    return PoseTrack(clock.to_host(p["arm_time_s"]), p["xyz_m"].copy(), p["quat_wxyz"].copy(), clock, missing)


@dataclass
class SyncedScan:
    """Radar frames with the radar pose at each chirp, on the host time axis."""
    frames: RadarFrames
    chirp_time_s: np.ndarray      # (n, n_chirps) host time of each chirp's sampling midpoint
    chirp_xyz_m: np.ndarray       # (n, n_chirps, 3) radar-frame origin at each chirp
    chirp_quat_wxyz: np.ndarray   # (n, n_chirps, 4)
    radar_clock: ClockModel
    arm: PoseTrack
    latency_s: float
    method: str
    dropped_outside: int = 0
    notes: dict = field(default_factory=dict)


def frame_times(frames: RadarFrames, cfg: Config, clock: ClockModel | None = None) -> tuple[np.ndarray, ClockModel]:
    """(n, n_chirps) host times of each chirp's sampling midpoint, and the radar clock model.

    ``clock``: a known tick → host-time model (a device on the host's own clock, as the emulator's is) in
    place of the fit to receive times."""
    d = derive(cfg)
    dev = frames.ticks.astype(np.float64) / frames.tick_rate_hz
    if clock is None:
        clock = fit_clock(dev, frames.host_rx_s, d.airtime_s(frames.nbytes))
    mid_s = (cfg.profile.adc_start_time_us + 0.5 * d.num_samples / d.sample_rate_hz * 1e6) * 1e-6
    offs = frames.chirp_offsets_ticks.astype(np.float64) / frames.tick_rate_hz
    if len(offs) != d.num_chirps:
        raise SessionError(f"frames carry {len(offs)} chirp offsets but the configuration has {d.num_chirps} chirps")
    return clock.to_host(dev)[:, None] + offs[None, :] + mid_s, clock


def synchronise(frames: RadarFrames, arm: PoseTrack, cfg: Config, *, latency_s: float = 0.0,
                method: str = "interp", radar_clock: ClockModel | None = None) -> SyncedScan:
    """Place every frame's chirps at arm poses; drop frames outside the arm's time span."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    t, clock = frame_times(frames, cfg, radar_clock)
    t = t - latency_s
    inside = (t.min(axis=1) >= arm.t_first) & (t.max(axis=1) <= arm.t_last)
    if not inside.any():
        raise SessionError(
            f"no radar frame lies inside the arm's time span: frames {t.min():.3f}..{t.max():.3f} s, arm "
            f"{arm.t_first:.3f}..{arm.t_last:.3f} s (host time) — the two clocks do not overlap")
    dropped = int((~inside).sum())
    if dropped:
        log.info("dropped %d of %d frames outside the arm's time span", dropped, len(inside))
    kept = frames.subset(inside)
    xyz, q = arm.at(t[inside], method)
    return SyncedScan(kept, t[inside], xyz, q, clock, arm, latency_s, method, dropped)


def sync_session(session: Session, *, latency_s: float = 0.0, method: str = "interp") -> SyncedScan:
    cfg = session.config
    return synchronise(radar_frames_from_session(session), pose_track_from_session(session), cfg,
                       latency_s=latency_s, method=method)
