"""fusegrasp.eval.depth_metrics (docs/design.md §6, TransCG semantics), the shared preprocessing and the
host's manifest-checked ONNX loader (no torch)."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from fusegrasp.models import MODELS_DIR
from fusegrasp.eval import depth_metrics, depth_metrics_per_image
from fusegrasp.infer import (ModelError, load_depth_model, prepare_inputs, radar_db_from_complex, radar_db_from_png,
                             radar_height_input, read_manifest)

MODELS = MODELS_DIR


def test_metrics_hand_values():
    gt = np.full((4, 4), 0.5)
    pred = gt.copy()
    pred[0, 0] = 0.55                      # ratio 1.1: not < 1.10, < 1.25
    pred[0, 1] = 0.51                      # ratio 1.02
    mask = np.zeros((4, 4), bool)
    mask[0, :2] = True
    mask[3, 3] = True
    pred[3, 3] = 0.5
    pred[1, 1] = 9.0                       # outside the mask: ignored
    m = depth_metrics(pred, gt, mask)
    assert m["mae"] == pytest.approx((0.05 + 0.01) / 3)
    assert m["rmse"] == pytest.approx(np.sqrt((0.05 ** 2 + 0.01 ** 2) / 3))
    assert m["rel"] == pytest.approx((0.1 + 0.02) / 3)
    assert m["d105"] == pytest.approx(200 / 3) and m["d110"] == pytest.approx(200 / 3) and m["d125"] == 100
    assert set(m) == {"rmse", "mae", "rel", "d105", "d110", "d125"}


def test_metrics_per_image_then_mean_and_invalid_gt():
    gt = np.full((2, 3, 3), 0.5)
    pred = gt.copy()
    pred[0] += 0.1                         # image 0: error 0.1 on 9 px
    pred[1, 0, 0] += 0.2                   # image 1: error 0.2 on its single evaluated px
    mask = np.ones((2, 3, 3), bool)
    gt[1] = 0.0                            # no ground truth ...
    gt[1, 0, 0] = 0.5                      # ... except one pixel
    m = depth_metrics(pred, gt, mask)
    assert m["mae"] == pytest.approx((0.1 + 0.2) / 2)        # per image, then averaged (not pooled)
    per = depth_metrics_per_image(pred, gt, mask)
    assert list(per["pixels"]) == [9, 1]
    assert np.isnan(depth_metrics(pred, gt, np.zeros_like(mask))["rmse"])
    bad = pred.copy()
    bad[0, 0, 0] = np.nan                  # a non-finite prediction counts as 0 m, never within δ
    assert depth_metrics(bad, gt, mask)["d125"] < 100
    with pytest.raises(ValueError, match="same shape"):
        depth_metrics(pred[0], gt, mask)


def _transcg_metrics(pred, gt, gt_mask, eps=1e-8):
    """TransCG's masked metrics (its utils/metrics.py at 135f9e0), restated in NumPy for one batch: the
    pixels in ``gt_mask`` with gt >= 1 cm, per-image sums over the mask (errors times the mask), REL over
    gt + eps, δ as max(p / (gt + eps), gt / p) < δ, then the mean over the images whose value is finite
    (0 when none is)."""
    p, g = np.asarray(pred, float), np.asarray(gt, float)
    m = (np.asarray(gt_mask, bool) & (g >= 0.01)).astype(float)
    n = m.sum(axis=(1, 2))
    with np.errstate(invalid="ignore", divide="ignore"):
        per = {"rmse": np.sqrt(((p - g) ** 2 * m).sum(axis=(1, 2)) / n), "mae": (np.abs(p - g) * m).sum(axis=(1, 2)) / n,
               "rel": (np.abs(p - g) / (g + eps) * m).sum(axis=(1, 2)) / n}
        ratio = np.maximum(p / (g + eps), g / p)
        for key, d in (("d105", 1.05), ("d110", 1.10), ("d125", 1.25)):
            per[key] = 100 * ((ratio < d) & (m > 0)).sum(axis=(1, 2)) / n
    return {k: float(v[np.isfinite(v)].mean()) if np.isfinite(v).any() else 0.0 for k, v in per.items()}


def test_metrics_agree_with_transcg_on_the_same_pixels_and_differ_where_documented():
    """docs/datasets.md, "Depth metrics beside TransCG's": the same values on the same pixels, and the
    four documented differences."""
    rng = np.random.default_rng(3)
    gt = rng.uniform(0.3, 1.5, (4, 24, 32))
    pred = gt * rng.uniform(0.8, 1.3, gt.shape)
    mask = rng.random(gt.shape) < 0.4
    ours, theirs = depth_metrics(pred, gt, mask), _transcg_metrics(pred, gt, mask)
    for k in ours:
        assert ours[k] == pytest.approx(theirs[k], abs=1e-8), k
    # a negative prediction: never within δ here, within every δ for TransCG (both ratios are negative)
    neg = pred.copy()
    neg[mask] = -gt[mask]
    assert depth_metrics(neg, gt, mask)["d125"] == 0 and _transcg_metrics(neg, gt, mask)["d125"] == 100
    # a non-finite prediction outside the mask: ignored here; TransCG's errors times the mask are NaN there,
    # so that image leaves its RMSE / MAE / REL
    nan_out = pred.copy()
    nan_out[0][~mask[0]] = np.nan
    assert depth_metrics(nan_out, gt, mask)["rmse"] == pytest.approx(ours["rmse"], abs=1e-12)
    assert _transcg_metrics(nan_out, gt, mask)["rmse"] == pytest.approx(_transcg_metrics(pred[1:], gt[1:], mask[1:])["rmse"])
    # images without a valid pixel: left out here and NaN when none has one; TransCG gives 0
    none = np.zeros_like(mask)
    assert np.isnan(depth_metrics(pred, gt, none)["rmse"]) and _transcg_metrics(pred, gt, none)["rmse"] == 0.0
    # ground truth below 1 cm: evaluated here, left out by TransCG
    low = gt.copy()
    low[0][mask[0]] = 0.005
    assert depth_metrics_per_image(pred, low, mask)["pixels"][0] == mask[0].sum()
    assert _transcg_metrics(pred, low, mask)["mae"] == pytest.approx(_transcg_metrics(pred[1:], gt[1:], mask[1:])["mae"])


def test_preprocess_radar_png_and_complex_agree():
    rng = np.random.default_rng(0)
    r = (rng.normal(size=(120, 160)) + 1j * rng.normal(size=(120, 160))) * 1e-3
    fs = 0.01
    db = 20 * np.log10(np.abs(r) / fs)
    png = np.round(np.clip(1 + db / 60, 0, 1) * 65535).astype(np.uint16)      # the dataset writer's mapping
    a, b = radar_db_from_complex(r, fs), radar_db_from_png(png)
    assert np.abs(a - b).max() < 2e-5
    x = prepare_inputs(np.zeros((240, 320, 3), np.uint8), np.full((240, 320), np.nan), a, np.ones((120, 160), bool))
    assert x["rgb"].shape == (3, 240, 320) and x["depth"].shape == (1, 240, 320)
    assert not x["depth"].any()                 # non-finite depth → 0 (no return)
    assert x["radar"].shape == x["radar_mask"].shape == (1, 120, 160)
    with pytest.raises(ValueError, match="rgb"):
        prepare_inputs(np.zeros((240, 320, 3)), np.zeros((240, 320)))


def test_preprocess_radar_height_channel():
    top = np.full((120, 160), np.nan)
    top[40:60, 50:70] = 0.09
    valid = np.ones((120, 160), bool)
    valid[:, :55] = False
    h = radar_height_input(top, valid)
    assert h.dtype == np.float32 and np.isfinite(h).all()
    assert h[50, 60] == pytest.approx(0.09, abs=1e-6) and h[0, 0] == 0 and h[50, 52] == 0    # none / invalid → 0
    x = prepare_inputs(np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320)), np.full((120, 160), 0.5), valid, h)
    assert x["radar_height"].shape == (1, 120, 160) and x["radar_height"][0, 50, 60] == pytest.approx(0.09)
    assert not prepare_inputs(np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320)))["radar_height"].any()
    with pytest.raises(ValueError, match="radar_height: not finite"):
        prepare_inputs(np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320)), np.zeros((120, 160)), None, top)
    with pytest.raises(ValueError, match="radar_height"):
        prepare_inputs(np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320)), np.zeros((120, 160)), None,
                       np.zeros((60, 80)))
    # the tops' camera depth: kept where there is a top inside the radar field, else 0; bad maps refused
    td = np.full((120, 160), 0.51, np.float32)
    x = prepare_inputs(np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320)), np.full((120, 160), 0.5), valid, h,
                       None, td)
    assert x["radar_top_depth"][0, 50, 60] == pytest.approx(0.51) and x["radar_top_depth"][0, 0, 0] == 0
    assert not x["radar_top_depth"][0][~valid].any()
    with pytest.raises(ValueError, match="radar_top_depth: not finite"):
        prepare_inputs(np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320)), np.zeros((120, 160)), None, h, None,
                       np.full((120, 160), np.nan))
    with pytest.raises(ValueError, match="radar_top_depth: expected shape"):
        prepare_inputs(np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320)), np.zeros((120, 160)), None, h, None,
                       np.zeros((60, 80)))


def test_preprocess_radar_planes():
    from fusegrasp.infer import RADAR_PLANES_M, radar_planes_input

    P = len(RADAR_PLANES_M)
    mags = np.full((P, 120, 160), 1e-6)
    mags[2, 40:60, 50:70] = 0.5                         # a top in the 9 cm plane, 6 dB below full scale 1
    valid = np.ones((120, 160), bool)
    valid[:, :55] = False
    zp = radar_planes_input(mags, RADAR_PLANES_M, 1.0, valid)
    assert zp.shape == (P, 120, 160) and zp.dtype == np.float32
    assert zp[2, 50, 60] == pytest.approx(1 - 6.0206 / 60, abs=1e-4) and zp[2, 50, 52] == 0 and zp[0, 50, 60] == 0
    x = prepare_inputs(np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320)), np.full((120, 160), 0.5), valid,
                       None, zp)
    assert x["radar_planes"].shape == (P, 120, 160) and x["radar_planes"][2, 50, 60] == zp[2, 50, 60]
    assert not prepare_inputs(np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320)))["radar_planes"].any()
    with pytest.raises(ValueError, match="the networks take"):
        radar_planes_input(mags, [0.02, 0.04, 0.06, 0.08, 0.10], 1.0)
    with pytest.raises(ValueError, match="radar_planes"):
        prepare_inputs(np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320)), np.zeros((120, 160)), None, None,
                       zp[:3])


@pytest.mark.skipif(not (MODELS / "fusegrasp.onnx").is_file(), reason="no committed model")
def test_committed_model_loads_and_bad_files_are_refused(tmp_path):
    from fusegrasp.infer import RADAR_PLANES_M, radar_planes_input, radar_top_depth

    dm = load_depth_model(MODELS / "fusegrasp.onnx")
    assert dm.input_names == ["rgb", "depth", "radar", "radar_mask", "radar_height", "radar_planes", "radar_top_depth"]
    # an object-like view: a 10 cm top where the radar is bright in the planes up to 10 cm and the
    # sensor depth has a hole
    top = np.full((120, 160), np.nan)
    top[50:70, 70:90] = 0.10
    radar = np.full((120, 160), 0.1, np.float32)
    radar[50:70, 70:90] = 0.8
    mags = np.full((len(RADAR_PLANES_M), 120, 160), 1e-3)
    for k, z in enumerate(RADAR_PLANES_M):
        mags[k, 50:70, 70:90] = 0.3 if z <= 0.10 else 0.01
    depth = np.full((240, 320), 0.6, np.float32)
    depth[100:140, 140:180] = 0
    h = radar_height_input(top)
    down = [[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]]                 # the training views' camera: 0.6 m, looking down
    z = prepare_inputs(np.full((240, 320, 3), 100, np.uint8), depth, radar, None, h,
                       radar_planes_input(mags, RADAR_PLANES_M, 1.0),
                       radar_top_depth(h, [[153.0, 0, 79.5], [0, 153.0, 59.5], [0, 0, 1]], down, [0, 0, 0.6]))
    out = dm.predict_inputs({k: v[None] for k, v in z.items()})
    assert out.shape == (1, 240, 320) and np.isfinite(out).all()
    with pytest.raises(ValueError, match=r"needs input\(s\) \['radar_top_depth'\]"):
        dm.predict_inputs({k: v[None] for k, v in z.items() if k != "radar_top_depth"})
    # the shipped model uses all three radar height inputs (> 1 mm)
    for k in ("radar_height", "radar_planes", "radar_top_depth"):
        flat = dm.predict_inputs({n: v[None] for n, v in dict(z, **{k: np.zeros_like(z[k])}).items()})
        assert np.abs(out - flat).max() > 1e-3, k
    shutil.copy(MODELS / "fusegrasp.onnx", tmp_path / "fusegrasp.onnx")
    shutil.copy(MODELS / "fusegrasp.json", tmp_path / "fusegrasp.json")
    raw = bytearray((tmp_path / "fusegrasp.onnx").read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    (tmp_path / "fusegrasp.onnx").write_bytes(bytes(raw))
    with pytest.raises(ModelError, match="sha256"):
        load_depth_model(tmp_path / "fusegrasp.onnx")
    (tmp_path / "fusegrasp.onnx").write_bytes(b"not a model")
    man = json.loads((tmp_path / "fusegrasp.json").read_text())
    man["sha256"] = __import__("hashlib").sha256(b"not a model").hexdigest()
    (tmp_path / "fusegrasp.json").write_text(json.dumps(man))
    with pytest.raises(ModelError, match="onnxruntime cannot load"):
        load_depth_model(tmp_path / "fusegrasp.onnx")
    man["inputs"][0]["shape"] = ["N", 3, 480, 640]
    (tmp_path / "fusegrasp.json").write_text(json.dumps(man))
    with pytest.raises(ModelError, match="subset"):
        read_manifest(tmp_path / "fusegrasp.json")
    (tmp_path / "fusegrasp.json").write_text("{")
    with pytest.raises(ModelError, match="not JSON"):
        load_depth_model(tmp_path / "fusegrasp.onnx")
    with pytest.raises(ModelError, match="missing"):
        load_depth_model(tmp_path / "nothing.onnx")


def test_the_arena_setting_reaches_the_session_and_changes_no_depth():
    rng = np.random.default_rng(0)
    x = prepare_inputs(rng.integers(0, 255, (240, 320, 3), dtype=np.uint8), np.full((240, 320), 0.6, np.float32),
                       rng.random((120, 160)).astype(np.float32), np.ones((120, 160), bool))
    from fusegrasp.infer import stack_inputs

    out = {}
    for arena in (True, False):
        m = load_depth_model(MODELS / "fusegrasp.onnx", arena=arena)
        assert m.session.get_session_options().enable_cpu_mem_arena is arena
        out[arena] = m.predict_inputs(stack_inputs([x]))[0]
    np.testing.assert_allclose(out[True], out[False], atol=1e-6)
