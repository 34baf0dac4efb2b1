"""Numbers docs/depth-model.md quotes about the depth models' errors, printed from the data:
the transparent share of the valid pixels of a training set (why the stage-2 loss weights them),
and per checkpoint the mean error on transparent pixels (bias, + = too far) and the test RMSE with
the radar height channel, or the focus planes, zeroed (how much the model leans on them).

    .venv/bin/python studies/depth_error_stats.py --train datasets/stage2q --test datasets/testn \
        out/models_v3/seed0/fused.pt out/models_v5/seed0/fused_unfrozen.pt out/models_v7/seed0/fused_unfrozen.pt
"""
from __future__ import annotations

import argparse

import numpy as np
import torch

from fusegrasp_models.data import load_set
from fusegrasp_models.evaluate import evaluate_predictions, predict
from fusegrasp_models.losses import LossConfig
from fusegrasp_models.train import load_model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--train", required=True, help="training set (transparent share of valid pixels)")
    ap.add_argument("--test", required=True, help="test set")
    ap.add_argument("ckpts", nargs="+", help="checkpoints (.pt)")
    a = ap.parse_args()
    torch.set_num_threads(1)
    cfg = LossConfig()
    tr = load_set(a.train)
    gt = tr.gt_mm / 1000.0
    valid = (gt >= cfg.depth_lo_m) & (gt <= cfg.depth_hi_m)
    print(f"{a.train}: transparent pixels are {100 * (tr.mask & valid).sum() / valid.sum():.1f} % of the valid pixels")
    ds = load_set(a.test, "test")
    t = ds.mask.astype(bool) & (ds.gt_mm > 0)
    for ck in a.ckpts:
        model, _ = load_model(ck)
        p = predict(model, ds)
        line = f"{ck}: RMSE {100 * evaluate_predictions(p, ds)['all']['rmse']:.2f} cm, mean error on transparent " \
               f"pixels {100 * (p - ds.gt_mm / 1000.0)[t].mean():+.2f} cm"
        for field, what in (("radar_height", "height channel"), ("radar_planes", "focus planes")):
            if getattr(ds, field) is not None and getattr(model.cfg, field, False):
                keep = getattr(ds, field).copy()
                getattr(ds, field)[:] = 0
                p0 = predict(model, ds)
                getattr(ds, field)[:] = keep
                line += f"; {what} zeroed: RMSE {100 * evaluate_predictions(p0, ds)['all']['rmse']:.2f} cm"
        print(line)


if __name__ == "__main__":
    main()
