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
