"""The demo's depth part: a dataset view completed by the shipped ONNX models on the host runtime."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("onnxruntime")

from fusegrasp_sim.depth_demo import MODELS, complete_view, figure  # noqa: E402

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "transcg_tiny"


def test_shipped_models_complete_a_view_without_torch(tmp_path):
    root = tmp_path / "tcg"
    shutil.copytree(FIXTURE, root)
    view, x, preds, metrics = complete_view(root / "scene1" / "0")
    probe = ("import sys; from fusegrasp_sim.depth_demo import complete_view; "
             f"complete_view({str(root / 'scene1' / '0')!r}); print('torch' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "False"                                # the host runtime alone: no torch
    assert list(preds) == ["raw sensor", *MODELS.values()]
    for name in MODELS.values():
        p = preds[name]
        assert p.shape == (240, 320) and np.isfinite(p).all() and 0.25 <= p.min() and p.max() <= 0.70
        assert np.isfinite(metrics[name]["rmse"])
    assert not np.array_equal(preds["RGB-D + radar"], preds["RGB-D only"])   # two models, not one twice
    assert not x["radar_mask"].any()                                  # this view has no radar: zeros, mask 0
    figure(view, x, preds, metrics, tmp_path / "d.png")
    assert (tmp_path / "d.png").stat().st_size > 10_000


def test_a_view_without_its_files_is_a_clear_error(tmp_path):
    from fusegrasp_sim.dataset.io import DatasetError

    root = tmp_path / "tcg"
    shutil.copytree(FIXTURE, root)
    (root / "scene1" / "0" / "depth1.png").unlink()
    with pytest.raises(DatasetError, match="depth1.png"):
        complete_view(root / "scene1" / "0")


def test_demo_completes_a_full_path_test_scene(tmp_path):
    """What ``make demo`` runs after the bowls: one held-out test scene, a full simulated radar scan
    (not the fast path the models trained on), the shipped models on the host runtime."""
    import json

    from fusegrasp_sim.depth_demo import run

    res = run(tmp_path, scene=1, workers=2)
    labels = json.loads((tmp_path / "depth_scene" / "scene1" / "0" / "labels1.json").read_text())
    assert labels["radar"]["path"] == "full"
    assert not (tmp_path / "depth_scene" / "_cache" / "psf_bank.npz").exists()   # the centre-only bank sufficed
    raw, fused, camera = res["raw sensor"], res["RGB-D + radar"], res["RGB-D only"]
    assert fused["rmse"] < raw["rmse"] / 5 and camera["rmse"] < raw["rmse"] / 5
    assert fused["d110"] > raw["d110"]
    assert (tmp_path / "depth_demo.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "depth_demo.json").read_text())["metrics"]["RGB-D + radar"]["rmse"] == fused["rmse"]


@pytest.mark.parametrize("scene", ["0", "101"])
def test_demo_refuses_a_scene_outside_the_test_set(scene, capsys):
    from fusegrasp_sim.demo import main
    with pytest.raises(SystemExit) as e:
        main(["--depth-scene", scene, "--out", "unused"])
    assert e.value.code == 2 and "1 … 100" in capsys.readouterr().err
