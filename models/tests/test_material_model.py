"""CI smoke of the material classifiers: each kind trains a few steps on rows of a tiny generated set
(the host's features of six full-path scenes, ``fixtures/material_rows.json``), exports to ONNX with
its manifest, matches torch under onnxruntime, loads through the host's checks, and — for the radar
kinds — answers to its radar input."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fusegrasp.material import load_material_model
from fusegrasp.material.objects import FEATURES
from fusegrasp_models.material import (DEPTH_OF, KINDS, bootstrap_ci, design, evaluate, export_model, labels_of,
                                       outcomes, physical_ceiling, predict_torch, summarise, train_model)

ROWS = json.loads((Path(__file__).parent / "fixtures" / "material_rows.json").read_text())


def _labelled():
    return [r for r in ROWS["rows"] if r["label"] is not None]


@pytest.mark.parametrize("kind", KINDS)
def test_each_kind_trains_exports_and_matches_onnx(kind, tmp_path):
    rows = _labelled()
    X, y = design(rows, kind), labels_of(rows)
    net = train_model(X, y, seed=0, steps=40, X_val=X, y_val=y)
    p0 = predict_torch(net, X)
    man = export_model(net, kind, tmp_path / f"m_{kind}", training={"smoke": True})
    assert man["onnx_torch_max_abs_diff"] < 1e-5
    m = load_material_model(tmp_path / f"m_{kind}.onnx", kind=kind)
    assert np.abs(m.predict(X) - p0).max() < 1e-5
    radar_cols = [i for i, n in enumerate(m.features) if n in FEATURES["radar"]]
    if kind.startswith("radar"):
        # the radar evidence reaches the output: 15 dB more on every radar level changes the answer
        X2 = X.copy()
        X2[:, radar_cols] += 15.0
        assert np.abs(m.predict(X2) - m.predict(X)).max() > 1e-3
    else:
        assert radar_cols == []


def test_scoring_counts_missed_and_spurious_objects_as_errors():
    rows = ROWS["rows"]
    y = np.array([0] * len(rows))               # every detection called glass
    outs = outcomes(rows, ROWS["missed"], y)
    s = summarise(outs)
    n_truth = sum(r["truth"] is not None for r in rows) + len(ROWS["missed"])
    n_spurious = sum(r["truth"] is None for r in rows)
    assert s["n"] == n_truth + n_spurious
    n_glass_hit = sum(r["label"] == "glass" for r in rows)
    assert s["accuracy"] == pytest.approx(n_glass_hit / s["n"])
    assert s["confusion"]["none"]["glass"] == n_spurious
    assert sum(s["confusion"][t]["missed"] for t in s["confusion"]) == len(ROWS["missed"])
    lo, hi = s["ci95"]
    assert lo <= s["accuracy"] <= hi
    ev = evaluate(outs)
    assert ev["all"]["n"] == s["n"] and any(k.startswith("lighting:") for k in ev)


def test_bootstrap_interval_narrows_with_more_objects():
    a = bootstrap_ci(np.r_[np.ones(8), np.zeros(2)])
    b = bootstrap_ci(np.r_[np.ones(800), np.zeros(200)])
    assert a[0] < b[0] <= 0.8 <= b[1] < a[1]


def test_physical_ceiling_of_noise_free_band_evidence():
    truths = [r["truth"] for r in ROWS["rows"] if r["truth"]]
    c = physical_ceiling(truths, n_draws=400)
    assert c["n"] == sum(t["transparent"] for t in truths) and 0.0 <= c["accuracy"] <= 1.0


def test_camera_baselines_read_the_camera_only_depth():
    assert DEPTH_OF["rgbd"] == "depth_camera" and DEPTH_OF["radar"] == "depth_fused"
