"""The run's figures: the scene as the camera saw it, the radar image, the completed depth, the
materials, the grasps, the outcome (one PNG per scan, ``scan-N.png``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["save_scan_figure"]

_COLOUR = {"glass": "deepskyblue", "plastic": "orange", "opaque": "lightgrey"}


def save_scan_figure(path, *, res, cap, cands, attempts, title: str = "") -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon, Rectangle

    from ..grasp import rect_corners

    fig, axs = plt.subplots(2, 3, figsize=(12, 6.6))
    ax = axs.ravel()
    ax[0].imshow(cap.rgb)
    ax[0].set_title("scene (camera, 320 × 240)", fontsize=9)
    ev = res.evidence
    im = ax[1].imshow(np.where(ev.valid, ev.stack_db.max(0), np.nan), vmin=-60, vmax=0, cmap="inferno",
                      extent=(0, 320, 240, 0))
    fig.colorbar(im, ax=ax[1], fraction=0.035, label="dB of full scale")
    ax[1].set_title("radar image (peak over the z-stack, camera view)", fontsize=9)
    raw = np.where(cap.depth_m > 0, cap.depth_m, np.nan)
    lo, hi = np.nanpercentile(res.depth_m, 1), np.nanpercentile(res.depth_m, 99)
    im = ax[2].imshow(res.depth_m, vmin=lo, vmax=hi, cmap="viridis")
    fig.colorbar(im, ax=ax[2], fraction=0.035, label="m")
    ax[2].set_title(f"completed depth (raw has {100 * np.mean(np.isfinite(raw)):.0f} % of pixels)", fontsize=9)
    ax[3].imshow(cap.rgb)
    for i, o in enumerate(res.objects):
        u0, v0, u1, v1 = o.bbox
        c = _COLOUR.get(o.material, "white")
        ax[3].add_patch(Rectangle((u0, v0), u1 - u0, v1 - v0, fill=False, ec=c, lw=1.5))
        f = "—" if o.force.force_n is None else f"{o.force.force_n:.0f} N"
        ax[3].text(u0, max(v0 - 3, 8), f"{i}: {o.material} {o.confidence:.2f} {f}", color=c, fontsize=7,
                   bbox=dict(fc="black", alpha=0.5, lw=0, pad=1))
    ax[3].set_title("materials and grip forces", fontsize=9)
    ax[4].imshow(cap.rgb)
    for c in cands:
        rect = c.get("rect")
        if rect is None:
            continue
        col = {"chosen": "lime", "refused": "red"}.get(c.get("state"), "yellow")
        ax[4].add_patch(Polygon(rect_corners(rect), closed=True, fill=False, ec=col, lw=1.5 if col == "lime" else 0.8))
    ax[4].set_title("grasps: chosen (green), candidates (yellow), refused (red)", fontsize=9)
    ax[5].axis("off")
    lines = [f"{len(res.objects)} object(s) found"]
    for i, a in enumerate(attempts):
        f = "no force" if a.force_n is None else f"{a.force_n:.1f} N"
        lines.append(f"attempt {i + 1}: object {a.object_index} {a.material}, {f}\n    -> {a.outcome} ({a.why})")
    if not attempts:
        lines.append("no grasp attempted on this scan")
    ax[5].text(0.0, 1.0, "\n".join(lines), va="top", ha="left", fontsize=8, family="monospace", transform=ax[5].transAxes)
    ax[5].set_title("outcome", fontsize=9)
    for a in ax[:5]:
        a.set_xlim(0, 320)
        a.set_ylim(240, 0)
        a.set_xticks([])
        a.set_yticks([])
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
