"""Numbers docs/depth-model.md quotes about the CPU-second budget: per model, the optimiser steps
each seed's run got (read from its checkpoint) beside that seed's error from an evaluation's
results.json, and their Pearson correlation with its p-value (how much of the seed spread is the
machine's pace rather than the seed). Prints numbers, asserts nothing.

    .venv/bin/python studies/depth_steps_vs_error.py --results out/eval_v16n9_testn/results.json \
        --runs 'out/models_v16_b720/seed*' --split dim --metric rmse \
        fused_unfrozen=fused_unfrozen camera=camera unet=s1_unet wo_radar=s1_cvae
"""
from __future__ import annotations

import argparse
import glob
import json
from pathlib import Path

import numpy as np
import torch
from scipy.stats import pearsonr


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--results", required=True, help="results.json of fusegrasp_models.evaluate")
    ap.add_argument("--runs", required=True, help="glob of the seed folders that evaluation read")
    ap.add_argument("--split", default="dim", help="split of results.json (all, dim, normal, ...)")
    ap.add_argument("--metric", default="rmse")
    ap.add_argument("pairs", nargs="+", metavar="MODEL=RUN",
                    help="evaluated model = the run whose step count is compared (e.g. unet=s1_unet)")
    a = ap.parse_args()
    res = json.loads(Path(a.results).read_text())
    folders = sorted(glob.glob(a.runs))
    if not folders:
        raise SystemExit(f"--runs {a.runs!r}: no folder matches")
    for pair in a.pairs:
        model, _, run = pair.partition("=")
        if model not in res:
            raise SystemExit(f"{a.results}: no model {model!r} (has {', '.join(sorted(res))})")
        steps, err = [], []
        for f in folders:
            ck, seed = Path(f) / f"{run}.pt", Path(f).name
            if not ck.is_file() or seed not in res[model]:
                continue
            steps.append(torch.load(ck, map_location="cpu", weights_only=False)["step"])
            err.append(res[model][seed][a.split][a.metric])
        if len(steps) < 3:
            print(f"{model} ({run} steps): {len(steps)} seeds, too few for a correlation")
            continue
        r, p = pearsonr(steps, err)
        print(f"{model} ({run} steps) vs {a.split} {a.metric}, {len(steps)} seeds: steps {min(steps)}–{max(steps)} "
              f"(median {int(np.median(steps))}), r = {r:+.2f} (p = {p:.2f})")
        print("    " + ", ".join(f"{s}: {e:.4f}" for s, e in zip(steps, err)))


if __name__ == "__main__":
    main()
