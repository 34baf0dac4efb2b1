"""``make demo``, second part: the shipped depth models complete a simulated view of transparent
objects, on the host's runtime alone (onnxruntime, no torch).

One held-out test scene is made by the dataset generator with the **full** radar path (a simulated
161 × 88 scan imaged by the host pipeline, with its z-stack: what a real scan gives, not the fast
path the models were trained on), read back like any dataset view, turned into network inputs by the
host's preprocessing (``fusegrasp.infer.view_inputs``), and completed by the shipped ``fusegrasp.onnx`` (:mod:`fusegrasp.models`)
(RGB-D + radar) and ``camera_cvae.onnx`` (RGB-D only). It prints the transparent-pixel errors of the
raw sensor depth and of both models and writes ``depth_demo.png`` (RGB, radar input, ground truth,
the raw depth and each completion over its error map).
"""
from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import numpy as np

from fusegrasp.eval import depth_metrics
from fusegrasp.infer import load_depth_model, stack_inputs, view_inputs
from fusegrasp.models import MODELS_DIR

from .dataset.generate import SETS, generate
from .dataset.io import read_view, scan_dataset

log = logging.getLogger("fusegrasp.demo")

#: shipped model file → the name shown
MODELS = {"fusegrasp.onnx": "RGB-D + radar", "camera_cvae.onnx": "RGB-D only"}


def complete_view(view_dir, models_dir: Path = MODELS_DIR) -> tuple[dict, dict, dict, dict]:
    """(view, network inputs, {name: completed depth (240, 320) m}, {name: transparent-pixel
    metrics}) of one dataset view folder: the raw sensor depth and every shipped model (:data:`MODELS`)."""
    root = Path(view_dir).parents[1]
    _, intr, _ = scan_dataset(root, "test")
    view = read_view(view_dir, intr, size=(320, 240))
    x = stack_inputs([view_inputs(view, str(view_dir))])
    preds = {"raw sensor": view["depth"]}
    for fname, name in MODELS.items():
        preds[name] = load_depth_model(models_dir / fname).predict_inputs(x)[0]
    metrics = {n: depth_metrics(p, view["depth_gt"], view["mask"]) for n, p in preds.items()}
    return view, x, preds, metrics


def figure(view: dict, x: dict, preds: dict, metrics: dict, path) -> None:
    """Columns: RGB over the radar input, ground truth over the transparent mask, then each depth
    (raw sensor, models) over its error on the transparent pixels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gt, mask = view["depth_gt"], view["mask"]
    table = float(np.median(gt[gt > 0]))
    lo = float(gt[mask & (gt > 0)].min()) - 0.01 if (mask & (gt > 0)).any() else table - 0.15
    depth = dict(vmin=lo, vmax=table + 0.01, cmap="viridis")
    fig, axs = plt.subplots(2, 2 + len(preds), figsize=(2.9 * (2 + len(preds)), 5.0))
    axs[0, 0].imshow(view["rgb"])
    axs[0, 0].set_title(f"RGB ({view.get('labels', {}).get('lighting', '?')})", fontsize=8)
    axs[1, 0].imshow(np.where(x["radar_mask"][0, 0] > 0, x["radar"][0, 0], np.nan), vmin=0, vmax=1, cmap="inferno")
    axs[1, 0].set_title("radar input (dB of full scale)", fontsize=8)
    axs[0, 1].imshow(np.where(gt > 0, gt, np.nan), **depth)
    axs[0, 1].set_title("ground truth", fontsize=8)
    axs[1, 1].imshow(mask, cmap="gray")
    axs[1, 1].set_title("transparent pixels", fontsize=8)
    for c, (name, p) in enumerate(preds.items(), start=2):
        m = metrics[name]
        axs[0, c].imshow(np.where(p > 0, p, np.nan), **depth)
        axs[0, c].set_title(name, fontsize=8)
        err = np.where(mask & (gt > 0), np.abs(np.where(p > 0, p, 0) - gt), np.nan)
        axs[1, c].imshow(err * 100, vmin=0, vmax=5, cmap="magma")
        axs[1, c].set_title(f"|error| 0–5 cm: RMSE {m['rmse'] * 100:.1f} cm, δ1.05 {m['d105']:.0f} %", fontsize=8)
    for ax in axs.ravel():
        ax.axis("off")
    where = "/".join(Path(view["path"]).parts[-3:])
    fig.suptitle(f"depth of transparent objects, {where} (depth colour {lo:.2f}–{table + 0.01:.2f} m)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(out, *, scene: int = 1, lighting: str | None = None, workers: int = 2) -> dict:
    """Generate test scene ``scene`` under ``out/depth_scene`` (kept: a second run reuses it), complete
    it, write ``depth_demo.png`` and return the metrics."""
    out = Path(out)
    root = out / "depth_scene"
    t = time.time()
    log.info("depth: simulating test scene %d (RGB-D + a full radar scan with its z-stack) ...", scene)
    generate("test", root, count=SETS["test"].count, first=scene, skip=scene - 1, radar="full", workers=workers,
             lighting=lighting)
    log.info("  done (%.1f s)", time.time() - t)
    view_dir = root / f"scene{scene}" / "0"
    view, x, preds, metrics = complete_view(view_dir)
    for name, m in metrics.items():
        log.info("  %-14s transparent pixels: RMSE %.2f cm, MAE %.2f cm, δ1.05 %.1f %%, δ1.10 %.1f %%", name,
                 m["rmse"] * 100, m["mae"] * 100, m["d105"], m["d110"])
    figure(view, x, preds, metrics, out / "depth_demo.png")
    res = {n: {k: float(v) for k, v in m.items()} for n, m in metrics.items()}
    (out / "depth_demo.json").write_text(json.dumps({"view": str(view_dir), "metrics": res}, indent=1))
    log.info("wrote %s", out / "depth_demo.png")
    return res
