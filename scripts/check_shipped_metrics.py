"""Recompute a shipped model card's test metrics through onnxruntime on a test set made here.

    .venv/bin/python scripts/check_shipped_metrics.py --test datasets/testn [--models fusegrasp,camera_cvae]

The datasets are not committed, only the command that makes them, so a new checkout regenerates them.
This checks that the regenerated set is the one the shipped models were scored on (and that the ONNX
graph, read by the host's loader, scores as the checkpoint did): every split of the card's table is
printed beside the metrics computed now. Exit status 1 if any RMSE or MAE differs by more than
0.15 mm (the card prints 0.1 mm), or a card split is missing from the set.
"""
from __future__ import annotations

import argparse
import re
from pathlib import Path

import numpy as np
from tqdm import tqdm

from fusegrasp.infer import load_depth_model, stack_inputs, view_inputs
from fusegrasp.models import MODELS_DIR
from fusegrasp_models.data import load_set
from fusegrasp_models.evaluate import evaluate_predictions
from fusegrasp_sim.dataset.io import read_view, scan_dataset

ONNX_DIR = MODELS_DIR


def card_metrics(card: Path) -> dict:
    """{split: {"rmse": m, "mae": m}} from the test-metrics table of a model card."""
    rows = re.findall(r"^\| (\S+) \| ([0-9.]+) \| ([0-9.]+) \|", card.read_text(), re.M)
    return {s: {"rmse": float(r), "mae": float(m)} for s, r, m in rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--test", required=True, help="test dataset folder")
    ap.add_argument("--models", default="fusegrasp,camera_cvae", help="shipped model names (host/fusegrasp/models/NAME.onnx)")
    a = ap.parse_args(argv)
    ds = load_set(a.test, "test")
    _, intr, _ = scan_dataset(Path(a.test), "test")
    inputs = [view_inputs(read_view(m["path"], intr, size=(320, 240)), m["path"])
              for m in tqdm(ds.meta, desc="views", unit="view")]
    worst = 0.0
    for name in a.models.split(","):
        model = load_depth_model(ONNX_DIR / f"{name}.onnx")
        pred = np.concatenate([model.predict_inputs(stack_inputs(inputs[i:i + 8])).reshape(-1, 240, 320)
                               for i in tqdm(range(0, len(inputs), 8), desc=name, unit="batch")])
        now = evaluate_predictions(pred, ds)
        card = card_metrics(ONNX_DIR / f"{name}.md")
        if not card:
            raise SystemExit(f"{ONNX_DIR / (name + '.md')}: no test-metrics table found")
        print(f"\n{name}: split, RMSE now / card (m), MAE now / card (m)")
        for split, c in card.items():
            if split not in now:
                print(f"  {split}: not in this test set   DIFFERS")
                worst = float("inf")
                continue
            d = max(abs(now[split]["rmse"] - c["rmse"]), abs(now[split]["mae"] - c["mae"]))
            worst = max(worst, d)
            print(f"  {split:18s} {now[split]['rmse']:.4f} / {c['rmse']:.4f}   {now[split]['mae']:.4f} / {c['mae']:.4f}"
                  f"{'   DIFFERS' if d > 1.5e-4 else ''}")
    print(f"\nlargest difference {worst * 1000:.2f} mm: "
          + ("the test set and models score as their cards say" if worst <= 1.5e-4 else "NOT the cards' test set or models"))
    return 0 if worst <= 1.5e-4 else 1


if __name__ == "__main__":
    raise SystemExit(main())
