"""The demo's depth part: a dataset view completed by the shipped ONNX models on the host runtime."""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("onnxruntime")

from fusegrasp_tools.depth_demo import MODELS, complete_view, figure  # noqa: E402

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "transcg_tiny"


def test_shipped_models_complete_a_view_without_torch(tmp_path):
    root = tmp_path / "tcg"
    shutil.copytree(FIXTURE, root)
    had_torch = "torch" in sys.modules
    view, x, preds, metrics = complete_view(root / "scene1" / "0")
    assert had_torch or "torch" not in sys.modules                    # the host runtime alone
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
    from fusegrasp_tools.dataset.io import DatasetError

    root = tmp_path / "tcg"
    shutil.copytree(FIXTURE, root)
    (root / "scene1" / "0" / "depth1.png").unlink()
    with pytest.raises(DatasetError, match="depth1.png"):
        complete_view(root / "scene1" / "0")
