"""The hand-eye residual plot: per view, the board's centre and orientation seen through each method's
mount, against their mean (a right mount sees one fixed board), and each method's error when the truth
is known (the simulated rig)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..figures import plt

__all__ = ["save_handeye_residuals"]


def save_handeye_residuals(res, path, truth=None) -> Path:
    from .handeye import mount_error

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = 3 if truth is not None else 2
    fig, axs = plt.subplots(1, n, figsize=(4.2 * n, 3.6), dpi=110)
    x = np.arange(len(res.used))
    good = [m for m in res.methods if m.spread_mm < 50]          # a method that failed would flatten the rest
    w = 0.8 / max(1, len(good))
    for k, m in enumerate(good):
        axs[0].bar(x + k * w, m.per_view_mm, w, label=m.name)
        axs[1].bar(x + k * w, m.per_view_deg, w, label=m.name)
    axs[0].set(xlabel="view", ylabel="board centre off its mean (mm)", title="position residual")
    axs[1].set(xlabel="view", ylabel="board orientation off its mean (deg)", title="rotation residual")
    axs[0].legend(fontsize=7)
    for a in axs[:2]:
        a.set_xticks(x + 0.4 - w / 2, [str(i) for i in res.used], fontsize=7)
    if truth is not None:
        errs = [mount_error(m.R_tc, m.t_tc_m, *truth) for m in res.methods]
        names = [m.name for m in res.methods]
        xi = np.arange(len(names))
        axs[2].bar(xi - 0.2, [min(e[0], 10) for e in errs], 0.4, label="position (mm, clipped at 10)")
        axs[2].bar(xi + 0.2, [e[1] * 5 for e in errs], 0.4, label="rotation (deg x 5)")
        axs[2].axhline(1.0, color="k", lw=0.8, ls="--")
        axs[2].set_xticks(xi, names, rotation=30, fontsize=7)
        axs[2].set(title="mount error against the truth", ylabel="goal: 1 mm / 0.2 deg at the line")
        axs[2].legend(fontsize=7)
    fig.suptitle(f"hand-eye: {len(res.used)} views, chosen {res.best.name}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
