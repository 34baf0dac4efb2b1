"""A grid of a set's views with their grasp labels (grasps1.json) drawn on the colour image:
body grasps green, rim pinches cyan, the pads red; ungraspable objects named in the title.

    .venv/bin/python scripts/grasp_label_figure.py datasets/testg --out docs/figures/grasp_labels.png
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from fusegrasp.grasp.figure import draw_rects  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("root")
    ap.add_argument("--out", default="docs/figures/grasp_labels.png")
    ap.add_argument("--n", type=int, default=8)
    a = ap.parse_args(argv)
    views = sorted(Path(a.root).glob("scene*/*/grasps1.json"), key=lambda p: int(p.parent.parent.name[5:]))[: a.n]
    cols = 4
    rows = -(-len(views) // cols)
    fig, axs = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.7 * rows), dpi=110, layout="constrained", squeeze=False)
    for ax in axs.ravel():
        ax.axis("off")
    for ax, f in zip(axs.ravel(), views):
        g = json.loads(f.read_text())
        ax.imshow(np.asarray(Image.open(f.parent / "rgb1.png")))
        r = np.asarray(g["rects"]).reshape(-1, 5)
        kinds = np.asarray(g["kinds"])
        draw_rects(ax, r[kinds == "body"], color="lime", lw=0.6)
        draw_rects(ax, r[kinds == "rim"], color="cyan", lw=0.6)
        un = ", ".join(u["name"] for u in g["ungraspable"])
        ax.set_title(f"{f.parent.parent.name}" + (f"\nungraspable: {un}" if un else ""), fontsize=7)
    fig.suptitle("grasp labels from the scene geometry (green: across the body, cyan: rim pinch, red: pads)")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
