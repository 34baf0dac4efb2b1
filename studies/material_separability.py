#!/usr/bin/env python3
"""Do the full-path per-object features carry glass against plastic at all?

Reads the feature rows ``fusegrasp_models.material run`` caches beside a material set (``rows.json``) and
fits two plain classifiers — logistic regression and 5-nearest neighbours, on standardised features —
on the training rows' glass and plastic objects, per feature group; prints the accuracy on the training
rows themselves (an upper bound: resubstitution) and on the test rows. If even the training rows do not
separate, more data or a larger network cannot help: the evidence as extracted is the limit.

    python studies/material_separability.py TRAIN_DIR TEST_DIR
"""
from __future__ import annotations

import json
import sys

import numpy as np

GROUPS = {
    "bands": ["band0_db", "band1_db", "band2_db", "band_slope_db"],
    "bands + level": ["band0_db", "band1_db", "band2_db", "band_slope_db", "peak_db", "p90_db", "upper_peak_db"],
    "bands + level + geometry": ["band0_db", "band1_db", "band2_db", "band_slope_db", "peak_db", "p90_db",
                                 "upper_peak_db", "height_m", "diameter_cm", "area_cm2"],
    "rgb": ["ratio_r", "ratio_g", "ratio_b", "contrast"],
}


def _rows(folder: str) -> list:
    rows = json.loads(open(f"{folder}/rows.json").read())["rows"]
    return [r for r in rows if r.get("label") in ("glass", "plastic")]


def _logreg(X, y, lam=1e-2, iters=3000):
    w = np.zeros(X.shape[1] + 1)
    Xb = np.c_[X, np.ones(len(X))]
    for _ in range(iters):
        p = 1 / (1 + np.exp(-Xb @ w))
        w -= 0.1 * (Xb.T @ (p - y) / len(y) + lam * np.r_[w[:-1], 0])
    return lambda Z: (np.c_[Z, np.ones(len(Z))] @ w) > 0


def _knn(X, y, k=5):
    return lambda Z: np.array([y[np.argsort(((X - z) ** 2).sum(1))[:k]].mean() > 0.5 for z in Z])


def main(argv=None) -> int:
    train_dir, test_dir = (argv or sys.argv[1:])[:2]
    tr, te = _rows(train_dir), _rows(test_dir)
    print(f"glass/plastic rows: train {len(tr)}, test {len(te)}")
    for name, keys in GROUPS.items():
        X = lambda rows: np.array([[r["features"]["depth_fused"].get(k, np.nan) for k in keys] for r in rows])  # noqa: E731
        y = lambda rows: np.array([r["label"] == "glass" for r in rows], float)                                  # noqa: E731
        Xtr, ytr, Xte, yte = X(tr), y(tr), X(te), y(te)
        ok = np.isfinite(Xtr).all(1)
        Xtr, ytr = Xtr[ok], ytr[ok]
        ok = np.isfinite(Xte).all(1)
        Xte, yte = Xte[ok], yte[ok]
        mu, sd = Xtr.mean(0), Xtr.std(0) + 1e-9
        Xtr, Xte = (Xtr - mu) / sd, (Xte - mu) / sd
        for mname, fit in (("logistic", _logreg), ("5-NN", _knn)):
            m = fit(Xtr, ytr)
            print(f"{name:26s} {mname:8s} train {np.mean(m(Xtr) == ytr) * 100:5.1f} %  test "
                  f"{np.mean(m(Xte) == yte) * 100:5.1f} % (n = {len(yte)}, glass {yte.mean() * 100:.0f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
