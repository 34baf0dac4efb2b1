"""PNG figures (matplotlib, Agg backend: no display needed)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def save_radar_image(img, path: str | Path, title: str = "", dynamic_range_db: float = 30.0,
                     extent_m: tuple[float, float, float, float] | None = None) -> Path:
    """Magnitude image in dB (0 dB = peak) with metric axes (x along the scan, y across)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    db = img.magnitude_db
    ext = [img.x_m[0] * 100, img.x_m[-1] * 100, img.y_m[0] * 100, img.y_m[-1] * 100]
    fig, ax = plt.subplots(figsize=(5.2, 4.4), dpi=110)
    im = ax.imshow(db, origin="lower", extent=ext, vmin=-dynamic_range_db, vmax=0, cmap="inferno", aspect="equal")
    if extent_m is not None:
        ax.set_xlim(extent_m[0] * 100, extent_m[1] * 100)
        ax.set_ylim(extent_m[2] * 100, extent_m[3] * 100)
    ax.set_xlabel("x (cm, scan direction)")
    ax.set_ylabel("y (cm)")
    ax.set_title(title or f"radar image at z0 = {img.z0_m:.3f} m")
    fig.colorbar(im, ax=ax, label="dB")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def save_cdf(samples: dict[str, np.ndarray], path: str | Path, xlabel: str, title: str = "") -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(5, 3.6), dpi=110)
    for name, v in samples.items():
        v = np.sort(np.asarray(v, float))
        ax.step(v, np.arange(1, len(v) + 1) / len(v), where="post", label=name)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("CDF")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def save_image_grid(images: list, titles: list[str], path: str | Path, dynamic_range_db: float = 30.0,
                    extent_m=None, suptitle: str = "") -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = len(images)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 4.0), dpi=100, squeeze=False)
    for ax, img, t in zip(axes[0], images, titles):
        ext = [img.x_m[0] * 100, img.x_m[-1] * 100, img.y_m[0] * 100, img.y_m[-1] * 100]
        ax.imshow(img.magnitude_db, origin="lower", extent=ext, vmin=-dynamic_range_db, vmax=0, cmap="inferno")
        if extent_m is not None:
            ax.set_xlim(extent_m[0] * 100, extent_m[1] * 100)
            ax.set_ylim(extent_m[2] * 100, extent_m[3] * 100)
        ax.set_title(t)
        ax.set_xlabel("x (cm)")
    axes[0][0].set_ylabel("y (cm)")
    if suptitle:
        fig.suptitle(suptitle)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def save_depth_completion(rgb: np.ndarray, radar01: np.ndarray | None, raw_m: np.ndarray, completed_m: np.ndarray,
                          path: str | Path, title: str = "") -> Path:
    """One row: the colour frame, the radar input in the camera's view, the raw and the completed depth
    (one colour scale, metres)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    good = completed_m[np.isfinite(completed_m) & (completed_m > 0)]
    lo, hi = (float(np.percentile(good, 1)), float(np.percentile(good, 99))) if good.size else (0.3, 0.7)
    fig, axs = plt.subplots(1, 4, figsize=(13, 3.1), dpi=110, layout="constrained")
    axs[0].imshow(rgb)
    axs[0].set_title("colour")
    if radar01 is not None:
        axs[1].imshow(radar01, cmap="inferno", vmin=0, vmax=1)
        axs[1].set_title("radar input (0–1 = −60…0 dB)")
    else:
        axs[1].set_title("no radar input")
    raw = np.where(raw_m > 0, raw_m, np.nan)
    axs[2].imshow(raw, cmap="viridis", vmin=lo, vmax=hi)
    axs[2].set_title("raw depth (white: none)")
    im = axs[3].imshow(completed_m, cmap="viridis", vmin=lo, vmax=hi)
    axs[3].set_title("completed depth")
    for a in axs:
        a.set_xticks([])
        a.set_yticks([])
    fig.colorbar(im, ax=axs[3], label="m", shrink=0.9)
    if title:
        fig.suptitle(title)
    fig.savefig(path)
    plt.close(fig)
    return path
