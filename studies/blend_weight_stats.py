"""How far radar-blend models trust the radar's tops: per checkpoint, the mean blend weight ``a``
(:class:`fusegrasp_models.nets.RadarBlend`) over each object kind's transparent pixels where the
radar has a top, the share of them with ``a`` > 0.5, and the MAE there of the radar's top depth
and of the model's output (mm). docs/depth-model.md quotes it.

    .venv/bin/python studies/blend_weight_stats.py --test datasets/testdark \
        out/models_v18_blend/seed0/fused_unfrozen.pt out/models_v20_tall/seed0/fused_unfrozen.pt
"""
from __future__ import annotations

import argparse

import numpy as np
import torch

from fusegrasp_models.data import load_set
from fusegrasp_models.evaluate import predict
from fusegrasp_models.train import load_model


def blend_weights(model, ds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The weight ``a`` (N, 240, 320; 0 where the radar has no top), the tops' depth the blend pulls
    towards (0 there too) and the model's output, over ``ds``."""
    if not getattr(model.cfg, "radar_blend", False):
        raise SystemExit("not a radar-blend model (NetConfig.radar_blend is off)")
    got_a, got_d = [], []

    def keep(mod, args, out):          # the blend's own inputs, through its own weight
        a, d_r = mod.weight(*args)
        got_a.append(a[:, 0].numpy())
        got_d.append(d_r[:, 0].numpy())

    hook = model.blend.register_forward_hook(keep)
    try:
        pred = predict(model, ds)
    finally:
        hook.remove()
    return np.concatenate(got_a), np.concatenate(got_d), pred


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--test", required=True, help="test set")
    ap.add_argument("--split", default="test")
    ap.add_argument("ckpts", nargs="+", help="radar-blend checkpoints (.pt)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    ds = load_set(args.test, args.split)
    gt = ds.gt_mm / 1000.0
    kinds: dict = {}
    for i, meta in enumerate(ds.meta):
        for o in meta["objects"]:
            if o.get("transparent"):
                m = kinds.setdefault(o["name"].split("_")[0], np.zeros(ds.mask.shape, bool))
                m[i] |= (ds.instance[i] == o["mask_id"] - 1) & ds.mask[i] & (ds.gt_mm[i] > 0)
    for ck in args.ckpts:
        model, _ = load_model(ck)
        a, top, pred = blend_weights(model, ds)
        print(f"{ck}:")
        print("| kind | pixels with a top | mean a | a > 0.5 | radar top MAE (mm) | output MAE (mm) |")
        print("|---|---|---|---|---|---|")
        for kind, m in sorted(kinds.items()):
            t = m & (top > 0)
            if not t.any():
                continue
            print(f"| {kind} | {t.sum() / m.sum():.0%} | {a[t].mean():.2f} | {(a[t] > 0.5).mean():.0%} | "
                  f"{1000 * np.abs(top[t] - gt[t]).mean():.1f} | {1000 * np.abs(pred[t] - gt[t]).mean():.1f} |")


if __name__ == "__main__":
    main()
