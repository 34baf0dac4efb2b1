"""`fusegrasp depth`: a recorded scan and camera capture → completed depth, through the host alone.

A held-out tabletop scene under the dim lighting: a full simulated scan of it (radar frames and arm
poses, an MCAP session) and of the empty table, and a capture session holding what ``fusegrasp
record`` writes for the camera (640 × 480 colour and Z16 depth, the intrinsics, the arm's pose around
the frame) with the camera on a measured mount and the tool turned 10° about z. The command must find
the camera's pose from the arm's and the mount's, crop and resize the frames, image the scan, make the
radar inputs and run the shipped model; its depth is checked against the scene's ground truth.
"""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fusegrasp.config import default_config
from fusegrasp.eval import depth_metrics
from fusegrasp.radar.calibration import CalibrationParams
from fusegrasp.radar.full_scale import raster_fingerprint
from fusegrasp.session import TOPIC_COLOR, TOPIC_DEPTH, TOPIC_INTRINSICS, SessionWriter
from fusegrasp.infer import camera_pose, radar_inputs
from fusegrasp.infer.capture import fit_to_network
from fusegrasp_tools.radar_image.fast import make_psf_bank, radar_full_scale
from fusegrasp_tools.rgbd.camera import D435_COLOR_640, CameraPose
from fusegrasp_tools.rgbd.depth_sensor import raw_depth
from fusegrasp_tools.rgbd.render import expose, render_view
from fusegrasp_tools.scenes import LIGHTING, background_texture, random_scene
from fusegrasp_tools.sim import HardwareErrors, Scene, simulate_scan, write_session

FG = [sys.executable, "-m", "fusegrasp.cli"]
FIG = Path(__file__).resolve().parents[2] / "out" / "test-figures"
MOUNT = {"position_m": (0.03, -0.02, 0.01), "rpy_deg": (180.0, 0.0, 0.0)}
TOOL_YAW = Rotation.from_euler("z", 10, degrees=True)


@pytest.fixture(scope="module")
def rig_sessions(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("depth")
    cfg = default_config().replace(camera=MOUNT)
    rng = np.random.default_rng(11)
    scene = random_scene(rng, split="test", n_objects=2, lighting="dark")
    ideal = HardwareErrors()
    for name, sc in (("scan", scene.to_radar_scene(table=True)), ("empty", Scene())):
        write_session(simulate_scan(cfg, sc, errors=ideal, rng=np.random.default_rng(3), workers=2), tmp / f"{name}.mcap")
    # the camera 0.6 m over the table, on its mount, with the tool turned 10° about z
    tool_pos = np.array([0.01, 0.0, 0.6]) - TOOL_YAW.apply(MOUNT["position_m"])
    q = TOOL_YAW.as_quat()[[3, 0, 1, 2]]
    R_wc, cam_pos = camera_pose(tool_pos, q, cfg.camera)
    intr = D435_COLOR_640
    tex = background_texture(scene.background, np.random.default_rng(scene.texture_seed), size_m=scene.table_size_m[0])
    view = render_view(scene, intr, CameraPose(R_wc, cam_pos), texture=tex)
    rgb, _ = expose(view.radiance, LIGHTING["dark"], rng, fx_px=intr.fx)
    raw = raw_depth(view, LIGHTING["dark"], rng, rgb=rgb)
    t_cap = 100.0
    cal_intr = {"width": 640, "height": 480, "fx": intr.fx, "fy": intr.fy, "ppx": intr.cx, "ppy": intr.cy}
    with SessionWriter(tmp / "capture.mcap", config=cfg) as w:
        w.write_json(TOPIC_INTRINSICS, {"depth": cal_intr, "color": cal_intr, "depth_scale": 0.001})
        w.write_image(TOPIC_COLOR, rgb, b"RGB8", 7, t_cap, t_cap)
        w.write_image(TOPIC_DEPTH, np.round(np.nan_to_num(raw) * 1000).astype(np.uint16), b"Z16 ", 7, t_cap, t_cap)
        for i, t in enumerate(np.arange(t_cap - 0.25, t_cap + 0.25, 0.001)):
            w.write_pose(i, t + 5.0, t, tool_pos, q)
    # an ideal rig's calibration: unit channels, the datasets' own full scale
    fs = radar_full_scale(make_psf_bank(cfg, (0.0,), np.random.default_rng(0), node_step_m=None))
    cal = CalibrationParams(np.ones(8, complex), np.zeros(8), 0.0, np.zeros(3), 62e9, full_scale=fs,
                            diagnostics={"latency_s": ideal.clocks.radar_arm_latency_s,
                                         "full_scale": {"raster": raster_fingerprint(cfg)}})
    (tmp / "cal.json").write_text(json.dumps(cal.to_dict()))
    return dict(tmp=tmp, cfg=cfg, view=view, rgb=rgb, raw=raw, R_wc=R_wc, cam_pos=cam_pos)


def _run(*args):
    return subprocess.run(FG + list(args), capture_output=True, text=True, timeout=600)


def test_depth_command_completes_a_recorded_capture(rig_sessions):
    r = rig_sessions
    tmp = r["tmp"]
    out = tmp / "out"
    p = _run("depth", str(tmp / "scan.mcap"), "--capture", str(tmp / "capture.mcap"), "--calibration",
             str(tmp / "cal.json"), "--background", str(tmp / "empty.mcap"), "--out", str(out))
    assert p.returncode == 0, p.stderr
    print(p.stdout)
    assert (out / "depth.png").stat().st_size > 20_000
    FIG.mkdir(parents=True, exist_ok=True)
    shutil.copy(out / "depth.png", FIG / "depth_command.png")
    depth = np.load(out / "depth_m.npy")
    x = np.load(out / "inputs.npz")
    # the pose the command found from the arm and the mount is the one the frame was rendered from
    assert np.allclose(x["R_wc"], r["R_wc"], atol=1e-9) and np.allclose(x["position_m"], r["cam_pos"], atol=1e-6)
    # the frames were resized to the network's 320 × 240 with their intrinsics
    rgb320, gt320, K320 = fit_to_network(r["rgb"], np.nan_to_num(r["view"].depth_gt_m).astype(np.float32),
                                         D435_COLOR_640.matrix)
    assert np.allclose(x["K"], K320) and x["rgb"].shape == (3, 240, 320)
    mask = cv2.resize(r["view"].transparent.astype(np.uint8), (320, 240), interpolation=cv2.INTER_NEAREST) > 0
    assert mask.sum() > 500
    # the radar sees the objects: its input covers the view and is brighter over them than elsewhere
    radar, valid = x["radar"][0], x["radar_mask"][0] > 0
    assert valid.mean() > 0.8
    m120 = cv2.resize(mask.astype(np.uint8), (160, 120), interpolation=cv2.INTER_NEAREST) > 0
    assert radar[m120 & valid].mean() > radar[~m120 & valid].mean()
    # completed against the ground truth on the transparent pixels: far better than the raw sensor
    raw320 = x["depth"][0]
    done, before = depth_metrics(depth, gt320, mask), depth_metrics(raw320, gt320, mask)
    print(f"transparent RMSE raw {before['rmse'] * 100:.1f} cm, completed {done['rmse'] * 100:.1f} cm; "
          f"δ1.10 {before['d110']:.1f} → {done['d110']:.1f} %")
    assert done["rmse"] < 0.05 and done["rmse"] < 0.5 * before["rmse"]


def test_depth_command_refuses_what_it_cannot_use(rig_sessions, tmp_path):
    tmp = rig_sessions["tmp"]
    # a calibration without the radar full scale: refused before any imaging, naming the fix
    cal = json.loads((tmp / "cal.json").read_text())
    cal["full_scale"] = None
    (tmp_path / "nofs.json").write_text(json.dumps(cal))
    p = _run("depth", str(tmp / "scan.mcap"), "--capture", str(tmp / "capture.mcap"), "--calibration",
             str(tmp_path / "nofs.json"), "--out", str(tmp_path / "o"))
    assert p.returncode == 2 and "no radar full scale: rerun `fusegrasp calibrate` with --reflector-rcs" in p.stderr
    # a scan session without camera frames as its own capture
    p = _run("depth", str(tmp / "scan.mcap"), "--calibration", str(tmp / "cal.json"), "--out", str(tmp_path / "o"))
    assert p.returncode == 2 and "scan.mcap: no /camera/intrinsics message" in p.stderr
    # a capture whose arm poses stop long before the frame
    cfg = rig_sessions["cfg"]
    with SessionWriter(tmp_path / "late.mcap", config=cfg) as w:
        w.write_json(TOPIC_INTRINSICS, {"depth": {"width": 4, "height": 3, "fx": 3.0, "fy": 3.0, "ppx": 2.0,
                                                  "ppy": 1.5}})
        w.write_image(TOPIC_COLOR, np.zeros((3, 4, 3), np.uint8), b"RGB8", 1, 50.0, 50.0)
        w.write_image(TOPIC_DEPTH, np.zeros((3, 4), np.uint16), b"Z16 ", 1, 50.0, 50.0)
        for i in range(5):
            w.write_pose(i, 10.0 + i * 0.001, 10.0 + i * 0.001, (0, 0, 0.6))
    p = _run("depth", str(tmp / "scan.mcap"), "--capture", str(tmp_path / "late.mcap"), "--calibration",
             str(tmp / "cal.json"), "--out", str(tmp_path / "o"))
    assert p.returncode == 2 and re.search(r"the arm pose nearest colour frame 1 is (39|40)\d\d\d ms away", p.stderr)
    # a missing model file
    p = _run("depth", str(tmp / "scan.mcap"), "--capture", str(tmp / "capture.mcap"), "--calibration",
             str(tmp / "cal.json"), "--model", str(tmp_path / "none.onnx"), "--out", str(tmp_path / "o"))
    assert p.returncode == 2 and "none.onnx" in p.stderr
