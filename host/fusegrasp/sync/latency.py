"""Estimate the constant radar–arm time offset from the data (docs/design.md §3 "Timing").

A residual offset δ (radar stamps late by δ) puts every frame at the arm's position δ later: forward
passes shift by +v·δ along x and backward passes by −v·δ, so the two sets of passes focus a point
target at positions 2·v·δ apart and the image of the whole scan smears. With the poses looked up at
``t − δ``, the target's coherent energy Σ_channels |Σ_frames,k s · e^{−j k (|p − tx| + |p − rx|)}|² is
largest when the passes line up. The estimate:

1. the target position: triangulated from ranges (robust to uncalibrated channel phases), then refined
   by maximising that energy at δ = 0;
2. a grid over δ (0.5 ms) for the energy maximum, and the target again;
3. the forward and the backward passes focused separately: their along-track focus shifts differ by
   2·v·ε for a residual ε, which is added to δ (twice). This step is far more sensitive than the
   energy's flat maximum and insensitive to what both directions share (channel gain/delay errors).

Per-channel sums are added incoherently so that uncalibrated channel errors do not bias δ.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from ..config import C, Config, derive
from .streams import PoseTrack, RadarFrames, frame_times

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LatencyEstimate:
    latency_s: float
    target_m: tuple[float, float, float]
    coherence_gain: float        # J(δ̂) / J(0): > 1 when removing the offset focuses the target better
    n_frames_used: int


def _channel_world(xyz: np.ndarray, tx_local: np.ndarray, rx_local: np.ndarray, chirp_of_channel: np.ndarray):
    # orientation is taken as level here (the scan raster holds it); full poses are used by the aperture step
    pos = xyz[:, chirp_of_channel]
    return pos + tx_local, pos + rx_local


def estimate_latency(frames: RadarFrames, arm: PoseTrack, cfg: Config, target_m=None, *,
                     search_s: tuple[float, float] = (-0.03, 0.03), step_s: float = 5e-4,
                     beam_radius_m: float = 0.12) -> LatencyEstimate:
    """Estimate δ from a scan with one dominant point-like target.

    Parameters
    ----------
    frames, arm : decoded radar frames and the arm's pose track (host time).
    cfg : the session's configuration.
    target_m : (3,) rough target position, or None to triangulate it from channel 0's ranges.
    search_s : range of δ searched on a grid of ``step_s`` before the joint refinement.
    beam_radius_m : only frames whose phase centre lies within this horizontal distance of the target are used.
    """
    from ..radar.aperture import wavenumber_samples

    d = derive(cfg)
    s, freqs = wavenumber_samples(frames, cfg)
    k = (2 * np.pi * freqs / C).astype(np.float64)
    t_chirp, _clock = frame_times(frames, cfg)
    tx_local, rx_local = d.channel_tx_rx_m
    chirp_of_channel = np.arange(d.num_channels) // len(d.rx_positions_m)
    lo, hi = search_s
    margin = max(abs(lo), abs(hi))
    inside = (t_chirp.min(axis=1) - margin >= arm.t_first) & (t_chirp.max(axis=1) + margin <= arm.t_last)
    if target_m is None:
        target_m = _strongest_point(frames, arm, cfg, inside, s, freqs)
    target = np.asarray(target_m, float)
    xyz0, _ = arm.at(t_chirp, "interp")
    near = inside & (np.linalg.norm(xyz0[:, 0, :2] - target[:2], axis=1) < beam_radius_m)
    if near.sum() < 16:
        raise ValueError(f"only {int(near.sum())} frames pass within {beam_radius_m} m of the target at "
                         f"{np.round(target, 3).tolist()}: cannot estimate the latency")
    s_n, t_n = s[near].astype(np.complex128), t_chirp[near]

    # pass direction of each frame from the arm's along-track velocity; turns (slow x) are left out
    dt = 2e-3
    vx = (arm.at(t_n[:, 0] + dt)[0][:, 0] - arm.at(t_n[:, 0] - dt)[0][:, 0]) / (2 * dt)
    v_nom = d.scan_speed_m_s
    fwd, bwd = vx > 0.8 * v_nom, vx < -0.8 * v_nom
    if fwd.sum() < 8 or bwd.sum() < 8:
        raise ValueError("the target is not seen on both forward and backward passes: cannot estimate the latency")

    def energy(delta: float, p: np.ndarray, sel=slice(None), shift_x: float = 0.0) -> float:
        xyz, _ = arm.at(t_n[sel] - delta, "interp")
        tx, rx = _channel_world(xyz, tx_local, rx_local, chirp_of_channel)
        q = p + np.array([shift_x, 0.0, 0.0])
        path = np.linalg.norm(q - tx, axis=-1) + np.linalg.norm(q - rx, axis=-1)      # (n, 8)
        mf = np.exp(-1j * path[..., None] * k)                                          # (n, 8, M)
        return float(np.sum(np.abs(np.sum(s_n[sel] * mf, axis=(0, 2))) ** 2))

    simplex = np.vstack([np.zeros(3), np.eye(3)])          # 1 mm steps (units of mm below)

    def refine_target(delta: float, p: np.ndarray) -> np.ndarray:
        res = minimize(lambda v: -energy(delta, p + v * 1e-3), x0=np.zeros(3), method="Nelder-Mead",
                       options={"xatol": 1e-3, "fatol": 1e-12 * energy(delta, p), "maxiter": 600,
                                "initial_simplex": simplex})
        return p + res.x * 1e-3

    # 1. the target where the unshifted scan focuses it best
    e_zero = energy(0.0, target)
    target = refine_target(0.0, target)
    # 2. coarse δ on a grid (the whole scan focuses best when the passes line up), then the target again
    grid = np.arange(lo, hi + step_s / 2, step_s)
    e_grid = np.array([energy(g, target) for g in grid])
    delta = float(grid[np.argmax(e_grid)])
    if delta in (grid[0], grid[-1]):
        raise ValueError(f"the latency search hit its bound ({delta * 1e3:.1f} ms): widen search_s or check the target")
    target = refine_target(delta, target)
    # 3. fine: forward and backward passes focus the target at x_p ± |v| ε for a residual ε;
    #    their separation gives ε directly, insensitive to what both directions share (channel errors)
    for _ in range(2):
        shifts = []
        for sel in (fwd, bwd):
            r = minimize_scalar(lambda sx: -energy(delta, target, sel, sx), bounds=(-3e-3, 3e-3), method="bounded",
                                options={"xatol": 1e-7})
            shifts.append(r.x)
        v_f, v_b = np.mean(vx[fwd]), -np.mean(vx[bwd])
        eps = (shifts[0] - shifts[1]) / (v_f + v_b)
        log.debug("latency: delta %.4f ms, forward/backward focus shifts %.1f / %.1f um", delta * 1e3, shifts[0] * 1e6, shifts[1] * 1e6)
        delta += float(eps)
        if abs(eps) < 1e-6:
            break
    return LatencyEstimate(delta, tuple(map(float, target)), float(energy(delta, target) / max(e_zero, 1e-300)),
                           int(near.sum()))


def _strongest_point(frames: RadarFrames, arm: PoseTrack, cfg: Config, inside: np.ndarray, samples: np.ndarray,
                     freqs_hz: np.ndarray) -> np.ndarray:
    """Rough target position by triangulation of channel 0's strongest range in every frame.

    Ranges, unlike phases, are untouched by uncalibrated channel phases (which put ghosts into an
    image); a robust loss discards frames whose strongest echo is something else.
    """
    from ..radar.ranging import measure_ranges, triangulate_point_target

    d = derive(cfg)
    t, _ = frame_times(frames, cfg)
    xyz, _ = arm.at(np.clip(t[inside, 0], arm.t_first, arm.t_last), "interp")
    centre0 = xyz + d.phase_centres_m[0]
    lo, hi = d.gate_range_m
    half = d.range_resolution_m / 2
    r = measure_ranges(samples[inside, 0, :], freqs_hz, range_window_m=(lo - half, hi + half))
    tri = triangulate_point_target(r, centre0, loss="cauchy", f_scale_m=2e-3)
    return np.asarray(tri.position_m, float)
