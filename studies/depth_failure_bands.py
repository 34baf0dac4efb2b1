"""Where the depth models miss δ1.10 (``--threshold 1.05``: δ1.05): the share of transparent pixels
with max(p/g, g/p) ≥ 1.10, and their mean signed error, by distance from the object's outline (in
320 × 240 pixels) and by shape.

    .venv/bin/python studies/depth_failure_bands.py --test datasets/testdark \\
        --runs out/models_v13_100/seed* --models fused_unfrozen,camera --out docs/figures/depth_failure_bands.png

Pixels are pooled over the set's transparent, valid-GT pixels per seed (not per image as
``depth_metrics`` averages: the shares here say where failures are, the metric tables say how many);
printed as mean ± std over the seeds. The figure: failure share per band, and for one view each
model's failure frequency over the seeds.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy import ndimage

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "models"))

#: distance from the outline (px, inside the object): (lo, hi]
BANDS = ((0, 1), (1, 3), (3, 6), (6, np.inf))


def outline_distance(ds) -> tuple[np.ndarray, np.ndarray]:
    """(distance in px from each transparent object's outline, 0 outside; shape name per pixel)."""
    dist = np.zeros(ds.mask.shape, np.float32)
    shape = np.full(ds.mask.shape, "", object)
    for i, meta in enumerate(ds.meta):
        for o in meta["objects"]:
            if not o.get("transparent"):
                continue
            px = ds.instance[i] == o["mask_id"] - 1
            dist[i][px] = ndimage.distance_transform_edt(px)[px]
            shape[i][px] = (o.get("name") or "?").split("_")[0]
    return dist, shape


def delta_fails(pred: np.ndarray, gt: np.ndarray, threshold: float = 1.10) -> np.ndarray:
    """Pixels whose max(p/g, g/p) reaches ``threshold`` (the complement of δ at that threshold)."""
    return np.maximum(pred / np.maximum(gt, 1e-6), gt / np.maximum(pred, 1e-6)) >= threshold


def band_stats(pred: np.ndarray, gt: np.ndarray, valid: np.ndarray, dist: np.ndarray, shape: np.ndarray,
               fail: np.ndarray) -> dict:
    """{group: (failure share %, mean signed error mm, pixels)} for the distance bands and shapes."""
    err = pred - gt
    groups = {f"{lo}-{hi} px": valid & (dist > lo) & (dist <= hi) for lo, hi in BANDS}
    groups.update({s: valid & (shape == s) for s in sorted(set(shape[valid]))})
    groups["all"] = valid
    return {k: (100 * float(fail[m].mean()), 1000 * float(err[m].mean()), int(m.sum())) for k, m in groups.items()
            if m.any()}


def main(argv=None) -> int:
    import torch

    from fusegrasp_models.data import load_set
    from fusegrasp_models.evaluate import predict
    from fusegrasp_models.train import FINAL, load_model

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--test", required=True)
    ap.add_argument("--split", default="test", choices=("test", "train"))
    ap.add_argument("--runs", nargs="+", required=True)
    ap.add_argument("--models", default="fused_unfrozen,camera")
    ap.add_argument("--out", default="out/depth_failure_bands.png")
    ap.add_argument("--threshold", type=float, default=1.10, help="the δ threshold (1.10; 1.05 for δ1.05)")
    ap.add_argument("--view", type=int, default=None, help="view for the failure maps (default: the worst for the last model)")
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    ds = load_set(a.test, a.split)
    gt = ds.gt_mm.astype(np.float32) / 1000
    valid = ds.mask & (gt > 0)
    dist, shape = outline_distance(ds)
    stats, freq = {}, {}
    for model in a.models.split(","):
        fails = []
        for run in a.runs:
            ck = Path(run) / f"{FINAL[model]}.pt"
            if not ck.is_file():
                continue
            m, c = load_model(ck)
            if not c.get("done"):
                print(f"skip {ck}: unfinished run")
                continue
            p = predict(m, ds)
            fail = delta_fails(p, gt, a.threshold)
            stats.setdefault(model, []).append(band_stats(p, gt, valid, dist, shape, fail))
            fails.append(fail & valid)
            print(f"{model} {Path(run).name}: δ{a.threshold:.2f} failures {stats[model][-1]['all'][0]:.2f} % of pixels", flush=True)
        if fails:
            freq[model] = np.mean(fails, 0)
    if not stats:
        raise SystemExit("no finished checkpoints of those models in --runs")
    keys = list(next(iter(stats.values()))[0])
    print(f"\n{a.test}: δ{a.threshold:.2f} failure share (%) and mean signed error (mm, + = too far), mean ± std over seeds")
    print(f"| group | pixels | " + " | ".join(f"{m} fail % | {m} bias mm" for m in stats) + " |")
    print("|---|---|" + "---|---|" * len(stats))
    for k in keys:
        cells = []
        for m, per in stats.items():
            f = np.array([s[k][0] for s in per if k in s])
            b = np.array([s[k][1] for s in per if k in s])
            cells += [f"{f.mean():.1f} ± {f.std(ddof=1) if len(f) > 1 else 0:.1f}", f"{b.mean():+.0f}"]
        n = next(s[k][2] for s in next(iter(stats.values())) if k in s)
        print(f"| {k} | {n} | " + " | ".join(cells) + " |")
    for m, per in stats.items():
        tot = [s["all"][0] * s["all"][2] for s in per]
        near = [sum(s[k][0] * s[k][2] for k in keys[:2] if k in s) for s in per]
        print(f"{m}: share of its failures within 3 px of an outline: {100 * np.mean(np.array(near) / np.array(tot)):.0f} %")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    models = list(stats)
    i = a.view if a.view is not None else int(np.argmax([freq[models[-1]][j].sum() for j in range(len(ds))]))
    fig, axs = plt.subplots(1, 2 + len(models), figsize=(4.2 + 3.2 * (1 + len(models)), 3.0),
                            gridspec_kw={"width_ratios": [1.4] + [1] * (1 + len(models))})
    bands = [f"{lo}-{hi} px" for lo, hi in BANDS]
    w = 0.8 / len(models)
    for j, m in enumerate(models):
        f = np.array([[s[b][0] for b in bands] for s in stats[m]])
        axs[0].bar(np.arange(len(bands)) + (j - (len(models) - 1) / 2) * w, f.mean(0), w,
                   yerr=f.std(0, ddof=1) if len(f) > 1 else None, label=f"{m} ({len(f)} seeds)", capsize=2)
    axs[0].set_xticks(range(len(bands)), [b.replace("-inf", "+") for b in bands])
    axs[0].set_xlabel("distance inside the outline")
    axs[0].set_ylabel(f"pixels with ratio ≥ {a.threshold:.2f} (%)")
    axs[0].legend(fontsize=7)
    axs[1].imshow(ds.rgb[i].transpose(1, 2, 0))
    axs[1].set_title(f"view {i} ({ds.meta[i].get('group')})", fontsize=8)
    for j, m in enumerate(models):
        axs[2 + j].imshow(np.where(valid[i], freq[m][i], np.nan), cmap="magma", vmin=0, vmax=1)
        axs[2 + j].contour(ds.mask[i], levels=[0.5], colors="c", linewidths=0.4)
        axs[2 + j].set_title(f"{m}: share of seeds failing", fontsize=8)
    for ax in axs[1:]:
        ax.axis("off")
    fig.tight_layout()
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
