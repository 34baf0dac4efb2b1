"""Grasp figures (matplotlib, Agg): rectangles drawn on an image, and the ``fusegrasp grasp`` overlay."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .rect import rect_corners

__all__ = ["draw_rects", "save_grasp_overlay"]


def draw_rects(ax, rects, *, color="lime", pad_color="red", lw=1.0, labels=None) -> None:
    """Draw rectangles on a matplotlib axis: the sides along the closing direction in ``color``, the two
    pad ends (the jaws) in ``pad_color``."""
    for i, r in enumerate(rects):
        c = rect_corners(r)
        for a, b, col in ((0, 1, color), (2, 3, color), (1, 2, pad_color), (3, 0, pad_color)):
            ax.plot([c[a, 0], c[b, 0]], [c[a, 1], c[b, 1]], color=col, lw=lw)
        if labels is not None:
            ax.text(r[0], r[1], labels[i], color="white", fontsize=6, ha="center", va="center")


def save_grasp_overlay(rgb, depth_m, quality, rects, path, *, title: str = "") -> Path:
    """One row: the quality map, the rectangles (best first, numbered) on the colour image and on the
    depth the network was given."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axs = plt.subplots(1, 3, figsize=(12, 3.4), dpi=110, layout="constrained")
    im = axs[0].imshow(quality, cmap="magma", vmin=0, vmax=1)
    axs[0].set_title("grasp quality")
    fig.colorbar(im, ax=axs[0], shrink=0.85)
    axs[1].imshow(rgb)
    axs[1].set_title("grasps on colour")
    d = np.where(np.asarray(depth_m) > 0, depth_m, np.nan)
    good = d[np.isfinite(d)]
    lo, hi = (np.percentile(good, 1), np.percentile(good, 99)) if good.size else (0.3, 0.7)
    im2 = axs[2].imshow(d, cmap="viridis", vmin=lo, vmax=hi)
    axs[2].set_title("grasps on the depth (m)")
    fig.colorbar(im2, ax=axs[2], shrink=0.85)
    for ax in axs[1:]:
        draw_rects(ax, rects, labels=[str(i + 1) for i in range(len(rects))])
    for ax in axs:
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_xlim(-0.5, np.shape(quality)[1] - 0.5)
        ax.set_ylim(np.shape(quality)[0] - 0.5, -0.5)
    if title:
        fig.suptitle(title)
    fig.savefig(path)
    plt.close(fig)
    return path
