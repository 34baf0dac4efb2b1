"""Figure: where the camera-only CVAE errs on transparent objects, and what the radar image shows there.

    .venv/bin/python studies/depth_radar_figure.py --test datasets/testn --camera out/models_v2/seed0/s1_cvae.pt \
        --fused out/models_v2/seed0/fused.pt --out docs/figures/depth_radar_errors.png

Rows: test views; columns: RGB, raw depth, ground truth, radar image (camera view), the signed
error (prediction − truth) on transparent pixels of the camera-only model and of the fused model.
"""
from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from fusegrasp_models.data import load_set  # noqa: E402
from fusegrasp_models.evaluate import predict  # noqa: E402
from fusegrasp_models.train import load_model  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--test", required=True)
    ap.add_argument("--camera", required=True, help="camera-only checkpoint")
    ap.add_argument("--fused", required=True, help="fused checkpoint")
    ap.add_argument("--out", required=True)
    ap.add_argument("--rows", type=int, default=5)
    a = ap.parse_args()
    torch.set_num_threads(1)
    ds = load_set(a.test, "test")
    ds = ds.subset(np.linspace(0, len(ds) - 1, a.rows).round().astype(int))
    preds = {name: predict(load_model(p)[0], ds) for name, p in (("camera-only", a.camera), ("fused", a.fused))}
    fig, axs = plt.subplots(len(ds), 6, figsize=(13, 1.9 * len(ds)), squeeze=False)
    depth = dict(vmin=0.40, vmax=0.62, cmap="viridis")
    for i in range(len(ds)):
        gt = ds.gt_mm[i] / 1000
        panels = [("RGB", ds.rgb[i].transpose(1, 2, 0), {}), ("raw depth (m)", ds.depth_mm[i] / 1000, depth),
                  ("ground truth (m)", gt, depth), ("radar (normalised dB)", ds.radar[i].astype(float),
                                                    dict(vmin=0, vmax=1, cmap="magma"))]
        for name, p in preds.items():
            panels.append((f"{name}: error (m)", np.where(ds.mask[i], p[i] - gt, 0), dict(vmin=-0.06, vmax=0.06,
                                                                                             cmap="RdBu_r")))
        for c, (title, im, kw) in enumerate(panels):
            h = axs[i, c].imshow(im, **kw)
            axs[i, c].set_title(f"{title} [{ds.meta[i]['group']}]" if c == 0 else title, fontsize=7)
            axs[i, c].axis("off")
            if i == 0 and c >= 4:
                fig.colorbar(h, ax=axs[i, c], fraction=0.04)
    fig.tight_layout()
    fig.savefig(a.out, dpi=80)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
