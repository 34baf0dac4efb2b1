"""Estimate the constant radar–arm time offset from the data (DESIGN.md §3 "Timing").

A residual offset δ (radar stamps late by δ) puts every frame at the arm's position δ later: forward
passes shift by +v·δ along x and backward passes by −v·δ, so the two sets of passes focus a point
target at positions 2·v·δ apart and the image of the whole scan smears. We look up the poses at
``t − δ`` and choose δ (together with the target position) that maximises the coherent energy of the
target's echo, Σ_channels |Σ_frames,k s · e^{−j k (|p − tx| + |p − rx|)}|² — which is the point where
the forward and backward passes line up. Per-channel sums are added incoherently so that channel
gain/delay errors (not yet calibrated) do not bias δ.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ..config import C, Config, derive
from .streams import PoseTrack, RadarFrames, frame_times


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
    target_m : (3,) rough target position, or None to take the strongest point of the δ = 0 image.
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
        target_m = _strongest_point(frames, arm, cfg, inside)
    target = np.asarray(target_m, float)
    xyz0, _ = arm.at(t_chirp, "interp")
    near = inside & (np.linalg.norm(xyz0[:, 0, :2] - target[:2], axis=1) < beam_radius_m)
    if near.sum() < 16:
        raise ValueError(f"only {int(near.sum())} frames pass within {beam_radius_m} m of the target at "
                         f"{np.round(target, 3).tolist()}: cannot estimate the latency")
    s_n, t_n = s[near].astype(np.complex128), t_chirp[near]

    def energy(delta: float, p: np.ndarray) -> float:
        xyz, _ = arm.at(t_n - delta, "interp")
        tx, rx = _channel_world(xyz, tx_local, rx_local, chirp_of_channel)
        path = np.linalg.norm(p - tx, axis=-1) + np.linalg.norm(p - rx, axis=-1)      # (n, 8)
        mf = np.exp(-1j * path[..., None] * k)                                          # (n, 8, M)
        return float(np.sum(np.abs(np.sum(s_n * mf, axis=(0, 2))) ** 2))

    grid = np.arange(lo, hi + step_s / 2, step_s)
    e_grid = np.array([energy(g, target) for g in grid])
    d0 = float(grid[np.argmax(e_grid)])
    e_zero = energy(0.0, target)
    scale = 1e-3   # optimise δ in ms so the simplex is balanced with metres·1e-3
    res = minimize(lambda v: -energy(v[0] * scale, target + v[1:] * 1e-3),
                   x0=np.array([d0 / scale, 0.0, 0.0, 0.0]), method="Nelder-Mead",
                   options={"xatol": 1e-3, "fatol": 1e-9 * max(e_grid.max(), 1e-30), "maxiter": 600,
                            "initial_simplex": np.array([[d0 / scale, 0, 0, 0], [d0 / scale + 0.3, 0, 0, 0],
                                                         [d0 / scale, 0.5, 0, 0], [d0 / scale, 0, 0.5, 0],
                                                         [d0 / scale, 0, 0, 0.5]])})
    delta = float(res.x[0] * scale)
    p = target + res.x[1:] * 1e-3
    return LatencyEstimate(delta, tuple(map(float, p)), float(-res.fun / max(e_zero, 1e-300)), int(near.sum()))


def _strongest_point(frames: RadarFrames, arm: PoseTrack, cfg: Config, inside: np.ndarray) -> np.ndarray:
    """Brightest pixel of the δ = 0 image at the table plane, as (x, y, 0)."""
    from ..radar.imaging import image_from_frames

    img = image_from_frames(frames.subset(inside), arm, cfg)
    iy, ix = np.unravel_index(np.argmax(np.abs(img.image)), img.image.shape)
    return np.array([img.x_m[ix], img.y_m[iy], 0.0])
