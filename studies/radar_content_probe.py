"""Probe: how much can the fusion stage gain from what its radar input carries?

Trains FuseGrasp's stage 2 (radar encoder + fusion layer, stage-1 CVAE frozen, the recipe's spec and
budget) from one trained stage-1 checkpoint, once per *radar variant*, and evaluates each on the test
set with the same variant in place of the radar image:

* ``radar``      the simulated radar image (what the shipped model sees)
* ``zeros``      no radar content (radar 0, its mask kept): what the fusion layer alone buys
* ``footprint``  the true transparent-object mask, 2 × 2-averaged to the radar grid: a perfect 2-D
                 outline, the most a table-plane image could say about where the objects are
* ``height``     the footprint times the true height above the table (÷ 16 cm): an oracle for a
                 radar that also measured how tall each point is (a 3-D image's height of the peak)
* ``object_top`` each transparent object's footprint at its top height (÷ 16 cm): an oracle for a
                 radar that measured every object's top exactly, but not the shape below it (a cup's
                 interior reads as its rim)
* ``channel_only`` the set's radar height channel (``radar_height1.npy`` through ``radar_height_input``,
                 ÷ 16 cm) in place of the magnitude
* ``radar+channel`` the magnitude *and* the height channel (``NetConfig.radar_height``): what the
                 ``fused`` recipe now trains

Result files of earlier variants (``radar_top``, ``radar_top_gated``, ``radar+top``, ``radar+top_smooth``:
top maps made with a 4-σ noise floor instead of today's −60 dB, docs/depth-model.md) are reported too.

    .venv/bin/python studies/radar_content_probe.py --s1 out/models_v2/seed0/s1_cvae.pt \
        --stage2 datasets/stage2q --test datasets/testn --out out/radar_probe --variants radar,zeros

Runs of different variants can go in separate processes (same ``--out``); ``--report`` prints the
table of every finished variant in ``--out`` (several folders, one per stage-1 seed: mean ± std).
"""
from __future__ import annotations

import argparse
import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from fusegrasp_models.data import DepthSet, load_set
from fusegrasp_models.evaluate import evaluate_predictions, predict
from fusegrasp_models.train import load_model, recipe_runs, train_run

VARIANTS = ("radar", "zeros", "footprint", "height", "object_top", "channel_only", "radar+channel")
EARLIER = ("radar_top", "radar_top_gated", "radar+top", "radar+top_smooth")
HEIGHT_SCALE_M = 0.16


def _to_radar_grid(a: np.ndarray) -> np.ndarray:
    """(N, 240, 320) → (N, 120, 160) by 2 × 2 block means (the radar image is the camera view at half size)."""
    n, h, w = a.shape
    return a.reshape(n, h // 2, 2, w // 2, 2).mean(axis=(2, 4))


def with_variant(ds: DepthSet, variant: str) -> DepthSet:
    """A copy of ``ds`` whose radar input is replaced by ``variant`` (see the module docstring)."""
    if variant in ("radar+channel", "channel_only") and ds.radar_height is None:
        raise ValueError(f"variant {variant} needs a set with the height channel (fusegrasp dataset add-height)")
    if variant == "radar":
        return replace(ds, radar_height=None)
    if variant == "radar+channel":
        return ds
    radar_mask = ds.radar_mask
    if variant == "channel_only":
        radar = np.clip(ds.radar_height.astype(np.float32) / HEIGHT_SCALE_M, 0, 1)
        return replace(ds, radar=radar.astype(np.float16), radar_height=None)
    if variant == "zeros":
        radar = np.zeros_like(ds.radar, np.float32)
    else:
        m = ds.mask.astype(np.float32)
        if variant == "footprint":
            img = m
        elif variant == "object_top":
            img = np.zeros_like(m)
            for i, meta in enumerate(ds.meta):
                for o in meta["objects"]:
                    if o.get("transparent"):
                        px = (ds.instance[i] == o["mask_id"] - 1) & ds.mask[i]
                        img[i][px] = min(o["height_m"] / HEIGHT_SCALE_M, 1.0)
        elif variant == "height":
            gt = ds.gt_mm.astype(np.float32) / 1000
            table = np.array([np.median(g[(~t) & (g > 0)]) for g, t in zip(gt, ds.mask)], np.float32)
            img = m * np.clip((table[:, None, None] - gt) / HEIGHT_SCALE_M, 0, 1)
        else:
            raise ValueError(f"unknown variant {variant!r}; known: {VARIANTS}")
        radar = _to_radar_grid(img)
        radar_mask = np.ones_like(ds.radar_mask)
    return replace(ds, radar=radar.astype(np.float16), radar_mask=radar_mask, radar_height=None)


def metrics(model, ds: DepthSet) -> dict:
    """RMSE, MAE, δ1.05/1.10 overall and on the dim views (``evaluate_predictions``' splits)."""
    res = evaluate_predictions(predict(model, ds), ds)
    return {k: {q: float(res[k][q]) for q in ("rmse", "mae", "d105", "d110")} for k in ("all", "dim") if k in res}


def report(outs: list[Path]) -> None:
    """Markdown table of the finished variants: mean ± std over the folders (one per stage-1 seed)."""
    per = [{p.stem[len("result_"):]: json.loads(p.read_text()) for p in sorted(o.glob("result_*.json"))} for o in outs]
    per = [r for r in per if r]
    if not per:
        print(f"no finished variants in {', '.join(map(str, outs))}")
        return
    cols = (("train", "all", "rmse", "train RMSE (m)", 1), ("test", "all", "rmse", "test RMSE (m)", 1),
            ("test", "all", "mae", "test MAE (m)", 1), ("test", "all", "d105", "δ1.05 (%)", 100),
            ("test", "dim", "rmse", "dim RMSE (m)", 1))
    print(f"{len(per)} stage-1 seed(s); mean ± std over them\n")
    print("| radar input | seeds | " + " | ".join(c[3] for c in cols) + " | test RMSE per seed |")
    print("|---|---|" + "---|" * len(cols) + "---|")

    def row(name, recs):
        cells = []
        for part, split, key, _, scale in cols:
            v = np.array([r[part][split][key] for r in recs])
            fmt = ".2f" if scale == 100 else ".4f"
            cells.append(f"{v.mean():{fmt}} ± {v.std():{fmt}}")
        seeds = ", ".join(f"{r['test']['all']['rmse']:.4f}" for r in recs)
        print(f"| {name} | {len(recs)} | " + " | ".join(cells) + f" | {seeds} |")

    row("(stage-1 model, no stage 2)", [next(iter(r.values()))["stage1"] for r in per])
    for v in VARIANTS + EARLIER:
        recs = [r[v] for r in per if v in r]
        if recs:
            row(v, recs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--s1", help="stage-1 CVAE checkpoint (s1_cvae.pt)")
    ap.add_argument("--stage2", help="stage-2 dataset folder")
    ap.add_argument("--test", help="test dataset folder")
    ap.add_argument("--out", required=True, nargs="+", help="probe folder (several with --report: one per seed)")
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--budget2", type=float, default=240.0, help="stage-2 CPU seconds per variant")
    ap.add_argument("--recipe", default="fused", choices=("fused", "fused_unfrozen"),
                    help="stage-2 recipe: the paper's frozen stage 2 (default) or every parameter trained")
    ap.add_argument("--transparent-weight", type=float, default=1.0,
                    help="L_d weight of transparent pixels (default 1: the paper's sum, as the documented table)")
    ap.add_argument("--report", action="store_true", help="only print the table of finished variants")
    a = ap.parse_args()
    if a.report:
        report([Path(o) for o in a.out])
        return
    if len(a.out) != 1:
        ap.error("training takes one --out folder")
    out = Path(a.out[0])
    torch.set_num_threads(1)
    out.mkdir(parents=True, exist_ok=True)
    s1 = out / "s1_cvae.pt"
    if not s1.is_file():
        shutil.copyfile(a.s1, s1)
    seed = torch.load(s1, map_location="cpu", weights_only=False)["spec"]["seed"]
    stage2 = load_set(a.stage2)
    test = load_set(a.test, "test")
    eval_idx = np.arange(0, len(stage2), 3)
    train_eval = stage2.subset(eval_idx)
    s1_model = load_model(s1)[0]
    stage1_row = {"train": metrics(s1_model, train_eval), "test": metrics(s1_model, test)}
    # default: the paper's unweighted L_d (the probe table in docs/depth-model.md was made before the weighting)
    spec = recipe_runs(a.recipe, seed=seed, budget1_s=None, budget2_s=a.budget2, radar_height=False,
                       transparent_weight=a.transparent_weight)[-1]
    for v in a.variants.split(","):
        run = replace(spec, name=f"fused_{v}", net={**spec.net, **({"radar_height": True} if v == "radar+channel" else {})})
        train_run(run, with_variant(stage2, v), out)
        model = load_model(out / f"{run.name}.pt")[0]
        res = {"variant": v, "stage1": stage1_row,
               "train": metrics(model, with_variant(train_eval, v)), "test": metrics(model, with_variant(test, v))}
        (out / f"result_{v}.json").write_text(json.dumps(res, indent=1))
        print(f"{v}: test RMSE {res['test']['all']['rmse']:.4f} m (stage 1 {stage1_row['test']['all']['rmse']:.4f})")
    report([out])


if __name__ == "__main__":
    main()
