"""Figures of the trials: the summary (completion and action efficiency per lighting, with Wilson 95 %
intervals; failures by kind) and one trial frame by frame (a side view of every geom, drawn from the
physics state after each attempt)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_summary", "plot_strip"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_summary(summary: dict, out_png) -> None:
    from .runner import OUTCOMES

    plt = _plt()
    pols = list(summary)
    lights = [k for k in next(iter(summary.values())) if k != "overall"] + ["overall"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    w = 0.8 / max(len(pols), 1)
    for a, key, title in ((axes[0], "completion", "grasp completion"), (axes[1], "efficiency", "action efficiency")):
        for j, pol in enumerate(pols):
            x = np.arange(len(lights)) + j * w
            v = [100 * summary[pol].get(l, {}).get(key, np.nan) for l in lights]
            ci = np.array([summary[pol].get(l, {}).get(f"{key}_ci", (np.nan, np.nan)) for l in lights]) * 100
            err = np.clip([np.array(v) - ci[:, 0], ci[:, 1] - np.array(v)], 0.0, None)   # rounding at 0 and 100 %
            a.bar(x, v, w, label=pol, yerr=err, capsize=3)
        a.set_xticks(np.arange(len(lights)) + w * (len(pols) - 1) / 2, lights, rotation=20)
        a.set_ylim(0, 105)
        a.set_ylabel("%")
        a.set_title(f"{title} (simulated, Wilson 95 %)")
        a.legend(fontsize=7)
    fails = [k for k in OUTCOMES if k != "lifted"]
    for j, pol in enumerate(pols):
        a = axes[2]
        a.bar(np.arange(len(fails)) + j * w, [summary[pol]["overall"]["outcomes"][k] for k in fails], w, label=pol)
    axes[2].set_xticks(np.arange(len(fails)) + w * (len(pols) - 1) / 2, fails, rotation=30)
    axes[2].set_title("failed attempts by kind")
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=90)
    plt.close(fig)


def _outline(kind: int, size, pos, mat) -> np.ndarray:
    """Corners of a geom's bounding box (box: its own; cylinder: radius × radius × half-height) in the world."""
    if kind == 6:                                    # box
        h = size[:3]
    elif kind == 5:                                  # cylinder
        h = np.array([size[0], size[0], size[1]])
    else:
        return np.zeros((0, 3))
    c = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    return pos + c @ mat.T


def plot_strip(frames, out_png, *, title: str = "") -> None:
    """One panel per frame: side view (world x horizontal, z up) of every box and cylinder."""
    from scipy.spatial import ConvexHull

    plt = _plt()
    n = len(frames)
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3.4), squeeze=False)
    for a, (label, geoms) in zip(axes[0], frames):
        for kind, size, pos, mat, rgba in geoms:
            pts = _outline(kind, size, pos, mat)
            if len(pts) == 0:
                continue
            xz = pts[:, [0, 2]]
            if np.ptp(xz[:, 0]) < 1e-6 or np.ptp(xz[:, 1]) < 1e-6:
                continue
            hull = xz[ConvexHull(xz).vertices]
            a.fill(hull[:, 0], hull[:, 1], color=tuple(rgba[:3]), alpha=float(min(1.0, rgba[3] + 0.3)), lw=0)
        a.set_xlim(-0.25, 0.25)
        a.set_ylim(-0.03, 0.47)
        a.set_aspect("equal")
        a.set_title(label, fontsize=7)
        a.set_xlabel("x (m)", fontsize=7)
        a.tick_params(labelsize=6)
    fig.suptitle(f"simulated trial {title}: side view after each attempt", fontsize=9)
    fig.tight_layout()
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=90)
    plt.close(fig)
