"""``fusegrasp grasp`` end to end on a rendered view with the shipped grasp model (host runtime only): the
grasps in the base frame, the --json of docs/design.md §6, the overlay PNG, and the refusals (a grasp
outside the workspace, a depth map of the wrong size, a depth model given as the grasp model)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fusegrasp.cli import main
from fusegrasp.config import default_config, dumps_config
from fusegrasp.grasp import GRIPPER
from fusegrasp.models import MODELS_DIR

pytestmark = pytest.mark.skipif(not (MODELS_DIR / "grasp.onnx").is_file(), reason="no shipped grasp model")


@pytest.fixture(scope="module")
def depth_folder(tmp_path_factory):
    """The folder ``fusegrasp depth`` writes, from a rendered training-object view's true depth."""
    from fusegrasp_sim.dataset import generate, read_view

    root = tmp_path_factory.mktemp("g")
    generate("stage1", root / "set", count=4, progress=False)
    v = read_view(root / "set" / "scene1" / "1")
    lab = v["labels"]
    out = root / "depth"
    out.mkdir()
    np.save(out / "depth_m.npy", v["depth_gt"].astype(np.float32))
    np.savez(out / "inputs.npz", K=v["intrinsics"].matrix, R_wc=lab["camera_pose"]["R_wc"],
             position_m=lab["camera_pose"]["position_m"], rgb=v["rgb"].transpose(2, 0, 1) / 255.0)
    return out


def _cfg(tmp_path, **workspace):
    cfg = default_config().replace(workspace={"z_m": (0.0, 0.9), **workspace})
    p = tmp_path / "cfg.toml"
    p.write_text(dumps_config(cfg))
    return p, cfg


def test_grasps_in_the_base_frame_within_every_limit(depth_folder, tmp_path, capsys):
    cfgp, cfg = _cfg(tmp_path)
    rc = main(["grasp", "--from-depth", str(depth_folder), "--config", str(cfgp), "--json", str(tmp_path / "g.json"),
               "--out", str(tmp_path / "o"), "--top-k", "3"])
    assert rc == 0, capsys.readouterr().err
    gs = json.loads((tmp_path / "g.json").read_text())["grasps"]
    assert 1 <= len(gs) <= 3
    q = [g["quality"] for g in gs]
    assert q == sorted(q, reverse=True)
    ws = cfg.workspace
    for g in gs:
        x, y, z, qx, qy, qz, qw = g["pose_base"]
        assert ws.x_m[0] <= x <= ws.x_m[1] and ws.y_m[0] <= y <= ws.y_m[1] and ws.z_m[0] <= z <= ws.z_m[1]
        assert qx == qy == 0 and math.isclose(qw * qw + qz * qz, 1, abs_tol=1e-5)      # straight down, a yaw
        assert 0 < g["opening_m"] <= min(GRIPPER.max_opening_m, cfg.gripper.opening_m[1])
        assert len(g["rect"]) == 5
        assert g["pre_grasp_base"][2] > z and all(abs(h - (z + GRIPPER.tcp_depth_m)) < 0.03 for h in g["pad_heights_m"])
    assert (tmp_path / "o" / "grasp.png").stat().st_size > 10_000


def _one_line_error(rc, capsys, *words):
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, err


def test_a_grasp_outside_the_workspace_is_refused(depth_folder, tmp_path, capsys):
    cfgp, _ = _cfg(tmp_path, x_m=(0.30, 0.35))          # no object is there
    rc = main(["grasp", "--from-depth", str(depth_folder), "--config", str(cfgp), "--json", str(tmp_path / "g.json")])
    _one_line_error(rc, capsys, "no grasp within the configuration's limits", "workspace.x_m")
    assert not (tmp_path / "g.json").exists()


def test_bad_depth_and_a_model_of_the_wrong_kind(depth_folder, tmp_path, capsys):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(depth_folder, bad)
    np.save(bad / "depth_m.npy", np.full((480, 640), 0.5, np.float32))
    _one_line_error(main(["grasp", "--from-depth", str(bad)]), capsys, "depth_m.npy", "(240, 320)")
    np.save(bad / "depth_m.npy", np.full((240, 320), 550.0, np.float32))
    _one_line_error(main(["grasp", "--from-depth", str(bad)]), capsys, "millimetres")
    rc = main(["grasp", "--from-depth", str(depth_folder), "--grasp-model", str(MODELS_DIR / "fusegrasp.onnx")])
    _one_line_error(rc, capsys, "fusegrasp.onnx", "a depth model")
