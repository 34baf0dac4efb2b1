"""`fusegrasp calibrate-hand-eye` on the simulated rig: the printed target rendered from the arm's poses
through a known mount, with arm noise, image noise and device intrinsics 0.8 % and 3 px off. With the
intrinsics calibrated from the same views the mount is found within the goal (1 mm, 0.2°); with the
device's intrinsics as they are it is not, and the report says by how much. Frames without the target are
rejected by name; a set where it is never seen is one line of error."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from fusegrasp.calib.handeye import save_views
from fusegrasp_sim.rig import simulate_views

FG = [sys.executable, "-m", "fusegrasp.cli"]
FIG = Path(__file__).resolve().parents[2] / "out" / "test-figures"


@pytest.fixture(scope="module")
def rig_views(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rig")
    views, truth = simulate_views(seed=3, hide=(5,))
    save_views(tmp / "views", views, {"color": truth.device_intrinsics.to_dict()})
    (tmp / "truth.json").write_text(json.dumps(truth.to_dict()))
    return tmp


def _run(*args):
    return subprocess.run(FG + [str(a) for a in args], capture_output=True, text=True, timeout=300)


def test_hand_eye_on_the_simulated_rig(rig_views):
    tmp = rig_views
    p = _run("calibrate-hand-eye", "--views", tmp / "views", "--truth", tmp / "truth.json", "--calibrate-intrinsics",
             "--out", tmp / "he", "--write-config", tmp / "cfg.toml")
    assert p.returncode == 0, p.stderr
    print("\n" + p.stdout)
    assert "view 5 rejected: the 9 x 6 checkerboard was not found in view_05.png" in p.stdout
    rep = json.loads((tmp / "he" / "handeye.json").read_text())
    err = rep["error_vs_truth"]
    best = err[rep["mount"]["method"]]
    assert best["mm"] <= 1.0 and best["deg"] <= 0.2, err
    assert rep["views_used"] == [i for i in range(15) if i != 5]
    # the configuration written holds the mount
    from fusegrasp.config import load_config

    cam = load_config(tmp / "cfg.toml").camera
    assert cam.position_m == pytest.approx(rep["mount"]["position_m"]) and cam.rpy_deg == pytest.approx(rep["mount"]["rpy_deg"], abs=1e-5)
    FIG.mkdir(parents=True, exist_ok=True)
    shutil.copy(tmp / "he" / "handeye_residuals.png", FIG / "handeye_residuals.png")
    # the device's intrinsics as they are: the focal error moves the mount along the view by millimetres
    q = _run("calibrate-hand-eye", "--views", tmp / "views", "--truth", tmp / "truth.json", "--out", tmp / "he_dev")
    assert q.returncode == 0, q.stderr
    dev = json.loads((tmp / "he_dev" / "handeye.json").read_text())
    assert dev["error_vs_truth"][dev["mount"]["method"]]["mm"] > 2.0


def test_hand_eye_where_the_target_is_never_seen(rig_views, tmp_path):
    views, truth = simulate_views(seed=4, n_views=6, hide=range(6))
    save_views(tmp_path / "blank", views, {"color": truth.device_intrinsics.to_dict()})
    p = _run("calibrate-hand-eye", "--views", tmp_path / "blank", "--out", tmp_path / "o")
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "the target was never found in any of the 6 views" in lines[0], p.stderr
