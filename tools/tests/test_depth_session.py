"""`fusegrasp depth`: a recorded scan and camera capture → completed depth, through the host alone.

A held-out tabletop scene under the dark lighting (the dim group): a full simulated scan of it (radar
frames and arm poses, an MCAP session) and of the empty table, and a capture session with the topics
``fusegrasp record`` writes for the camera (a 640 × 480 colour and Z16 depth frame, registered, the
intrinsics, the arm's pose around the frame), the camera on a mount 3.7 cm off the radar and the tool
turned 10° about z. The command must find the camera's pose from the arm's and the mount's, fit the
frames to the network, image the scan, make the radar inputs and run the shipped model; its depth is
checked against the scene's ground truth rendered at the network's 320 × 240, and against the
camera-only model on the same capture.
"""
from __future__ import annotations

import json
import os
import re
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fusegrasp.models import MODELS_DIR
from fusegrasp.config import default_config
from fusegrasp.eval import depth_metrics
from fusegrasp.session import TOPIC_COLOR, TOPIC_DEPTH, TOPIC_INTRINSICS, SessionWriter
from fusegrasp_sim.rgbd.camera import D435_COLOR_640, CameraPose
from fusegrasp_sim.rgbd.depth_sensor import raw_depth
from fusegrasp_sim.rgbd.render import expose, render_view
from fusegrasp_sim.rig_files import ideal_calibration, write_capture
from fusegrasp_sim.scenes import LIGHTING, background_texture, random_scene
from fusegrasp_sim.sim import HardwareErrors, Scene, simulate_scan, write_session

FG = [sys.executable, "-m", "fusegrasp.cli"]
FIG = Path(__file__).resolve().parents[2] / "out" / "test-figures"
MODELS = MODELS_DIR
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
    # the camera 0.6 m over the table looking down, image x along the tool's x, the tool turned 10° about z;
    # the tool's position is what puts the mount's camera there (worked by hand, not by camera_pose)
    R_wc = TOOL_YAW.as_matrix() @ np.diag([1.0, -1.0, -1.0])
    cam_pos = np.array([0.01, 0.0, 0.6])
    tool_pos = cam_pos - TOOL_YAW.apply(MOUNT["position_m"])
    q = TOOL_YAW.as_quat()[[3, 0, 1, 2]]
    intr = D435_COLOR_640
    tex = background_texture(scene.background, np.random.default_rng(scene.texture_seed), size_m=scene.table_size_m[0])
    view = render_view(scene, intr, CameraPose(R_wc, cam_pos), texture=tex)
    rgb, _ = expose(view.radiance, LIGHTING["dark"], rng, fx_px=intr.fx)
    raw = raw_depth(view, LIGHTING["dark"], rng, rgb=rgb)
    gt = render_view(scene, intr.scaled(320, 240), CameraPose(R_wc, cam_pos), texture=tex)
    cal_intr = {"width": 640, "height": 480, "fx": intr.fx, "fy": intr.fy, "ppx": intr.cx, "ppy": intr.cy}
    write_capture(tmp / "capture.mcap", cfg, cal_intr, rgb, raw, tool_pos, q)
    # an ideal rig's calibration: unit channels, the datasets' own full scale
    cal = ideal_calibration(cfg, latency_s=ideal.clocks.radar_arm_latency_s)
    (tmp / "cal.json").write_text(json.dumps(cal.to_dict()))
    return dict(tmp=tmp, cfg=cfg, gt=gt, R_wc=R_wc, cam_pos=cam_pos)


def _run(*args):
    return subprocess.run(FG + list(args), capture_output=True, text=True, timeout=600)


def _depth(tmp, out, *, capture="capture.mcap", calibration="cal.json", background="empty.mcap", extra=()):
    """Run `fusegrasp depth` on the fixture's scan; a file given as None is left out, a str is in ``tmp``."""
    args = ["depth", str(tmp / "scan.mcap"), "--out", str(out)]
    for flag, f in (("--capture", capture), ("--calibration", calibration), ("--background", background)):
        if f is not None:
            args += [flag, str(f if isinstance(f, Path) else tmp / f)]
    return _run(*args, *extra)


def _complete(tmp, out, *extra):
    p = _depth(tmp, out, extra=extra)
    assert p.returncode == 0, p.stderr
    # peak memory of the largest command run so far (the host's budget is 400 MB): printed, not asserted
    print(p.stdout + f"peak RSS of a depth command so far: {resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024:.0f} MB")
    return np.load(out / "depth_m.npy"), np.load(out / "inputs.npz")


def test_depth_command_completes_a_recorded_capture(rig_sessions):
    r = rig_sessions
    tmp = r["tmp"]
    depth, x = _complete(tmp, tmp / "out")
    assert (tmp / "out" / "depth.png").stat().st_size > 20_000
    FIG.mkdir(parents=True, exist_ok=True)
    shutil.copy(tmp / "out" / "depth.png", FIG / "depth_command.png")
    # the pose the command found from the arm and the mount is the one the frame was rendered from
    assert np.allclose(x["R_wc"], r["R_wc"], atol=1e-9) and np.allclose(x["position_m"], r["cam_pos"], atol=1e-6)
    # the network's frame has the training views' intrinsics for this camera at 320 × 240
    assert np.allclose(x["K"], D435_COLOR_640.scaled(320, 240).matrix) and x["rgb"].shape == (3, 240, 320)
    gt, mask = np.nan_to_num(r["gt"].depth_gt_m).astype(np.float32), r["gt"].transparent
    assert mask.sum() > 500
    # the radar sees the objects: its input covers the view and is brighter over them than elsewhere
    radar, valid = x["radar"][0], x["radar_mask"][0] > 0
    assert valid.mean() > 0.8
    m120 = cv2.resize(mask.astype(np.uint8), (160, 120), interpolation=cv2.INTER_NEAREST) > 0
    assert radar[m120 & valid].mean() > radar[~m120 & valid].mean()
    # on the transparent pixels: far better than the raw sensor, and better than the camera-only model
    camera_only, _ = _complete(tmp, tmp / "out_cam", "--model", str(MODELS / "camera_cvae.onnx"))
    res = {name: depth_metrics(d, gt, mask) for name, d in
           (("raw", x["depth"][0]), ("camera-only", camera_only), ("RGB-D + radar", depth))}
    print("transparent pixels: " + "; ".join(f"{k} RMSE {v['rmse'] * 100:.1f} cm, δ1.10 {v['d110']:.1f} %"
                                             for k, v in res.items()))
    assert res["RGB-D + radar"]["rmse"] < 0.5 * res["raw"]["rmse"]
    assert res["RGB-D + radar"]["rmse"] < res["camera-only"]["rmse"]


def test_depth_command_refuses_what_it_cannot_use(rig_sessions, tmp_path):
    tmp = rig_sessions["tmp"]
    cal = json.loads((tmp / "cal.json").read_text())
    cal["full_scale"] = None
    (tmp_path / "nofs.json").write_text(json.dumps(cal))
    # a capture whose arm poses stop long before the frame
    with SessionWriter(tmp_path / "late.mcap", config=rig_sessions["cfg"]) as w:
        w.write_json(TOPIC_INTRINSICS, {"depth": {"width": 4, "height": 3, "fx": 3.0, "fy": 3.0, "ppx": 2.0,
                                                  "ppy": 1.5}})   # no colour camera: registered frames
        w.write_image(TOPIC_COLOR, np.zeros((3, 4, 3), np.uint8), b"RGB8", 1, 50.0, 50.0)
        w.write_image(TOPIC_DEPTH, np.zeros((3, 4), np.uint16), b"Z16 ", 1, 50.0, 50.0)
        for i in range(5):
            w.write_pose(i, 10.0 + i * 0.001, 10.0 + i * 0.001, (0, 0, 0.6))
    cases = [
        # a calibration without the radar full scale: refused before any imaging, naming the file and the fix
        (dict(calibration=tmp_path / "nofs.json"), "nofs.json: the calibration has no radar full scale: rerun `fusegrasp calibrate`"),
        # a radar model without a calibration
        (dict(calibration=None), "fusegrasp.onnx takes the radar: give --calibration"),
        # a radar model without the empty table's scan (the networks learnt table-cancelled images)
        (dict(background=None), "trained on table-cancelled radar images: give the empty table's scan"),
        # a scan session without camera frames as its own capture
        (dict(capture=None), "scan.mcap: no /camera/intrinsics message"),
        (dict(capture=tmp_path / "late.mcap"), r"the arm pose nearest colour frame 1 is (39|40)\d\d\d ms away"),
        # a missing model file
        (dict(extra=("--model", str(tmp_path / "none.onnx"))), "none.onnx"),
    ]
    for kw, pattern in cases:
        p = _depth(tmp, tmp_path / "o", **kw)
        assert p.returncode == 2 and re.search(pattern, p.stderr), (kw, p.stderr)


# ------------------------------------------------------------------------------------ fusegrasp material
def _material(tmp, out, *, calibration="cal.json", background="empty.mcap", extra=()):
    args = ["material", str(tmp / "scan.mcap"), "--capture", str(tmp / "capture.mcap"), "--out", str(out)]
    for flag, f in (("--calibration", calibration), ("--background", background)):
        if f is not None:
            args += [flag, str(f if isinstance(f, Path) else tmp / f)]
    return _run(*args, *extra)


def test_material_command_reports_each_object(rig_sessions, tmp_path):
    r = rig_sessions
    p = _material(r["tmp"], tmp_path / "m", extra=("--json", str(tmp_path / "m.json")))
    assert p.returncode == 0, p.stderr
    print(p.stdout)
    res = json.loads((tmp_path / "m.json").read_text())
    assert (tmp_path / "m" / "material.png").stat().st_size > 20_000
    FIG.mkdir(parents=True, exist_ok=True)
    shutil.copy(tmp_path / "m" / "material.png", FIG / "material_command.png")
    objs = res["objects"]
    assert objs, p.stdout
    lo, hi = r["cfg"].gripper.force_n
    inst = r["gt"].instance
    hits = set()
    for o in objs:
        u0, v0, u1, v1 = o["bbox"]
        assert 0 <= u0 < u1 <= 320 and 0 <= v0 < v1 <= 240
        assert o["material"] in ("glass", "plastic", "opaque") and 0.0 <= o["confidence"] <= 1.0
        # no force for opaque objects, nor where the gripper cannot give the one needed (said why)
        assert (o["force_n"] is None) == (o["material"] == "opaque" or o["force_refused"] is not None)
        assert o["force_refused"] is None or "over the gripper's limit" in o["force_refused"]
        assert o["force_n"] is None or lo <= o["force_n"] <= hi
        assert o["evidence"] and set(o["probs"]) == {"glass", "plastic", "opaque"}
        box = inst[v0:v1, u0:u1]
        hits |= set(np.unique(box[box >= 0]).tolist())
        assert f"{o['material']} (confidence {o['confidence']:.2f})" in p.stdout
    # every object of the scene lies in some reported box
    assert hits == set(np.unique(inst[inst >= 0]).tolist())


def test_material_command_refuses_what_it_cannot_use(rig_sessions, tmp_path):
    tmp = rig_sessions["tmp"]
    src = MODELS / "material_radar_rgb.onnx"
    man = json.loads(src.with_suffix(".json").read_text())
    man["training"]["raster"] = dict(man["training"]["raster"], nx=81)
    shutil.copy(src, tmp_path / "other.onnx")
    (tmp_path / "other.json").write_text(json.dumps(man))
    cases = [
        (dict(calibration=None), "the material step reads calibrated reflectivity: give --calibration"),
        (dict(background=None), "trained on table-cancelled radar images: give the empty table's scan"),
        # a model trained on scans of another raster
        (dict(extra=("--model", str(tmp_path / "other.onnx"))), r"other.onnx: trained on scans of another configuration \(nx: 81 then, 161 now\)"),
        # a depth model where a material model is needed
        (dict(extra=("--model", str(MODELS / "fusegrasp.onnx"))), "a model of another kind or version"),
    ]
    for kw, pattern in cases:
        p = _material(tmp, tmp_path / "o", **kw)
        assert p.returncode == 2 and re.search(pattern, p.stderr) and len(p.stderr.strip().splitlines()) == 1, (kw, p.stderr)


# ---------------------------------------------------------------------------------- the host on its own
ROOT = Path(__file__).resolve().parents[2]
HOST_COMMANDS = ("config", "image", "calibrate", "depth", "material", "metaimage", "flash", "record", "emulate")


def _plain_install(tmp: Path) -> Path:
    """``pip install`` of a copy of the project's packaged files, without extras, into a fresh venv
    outside the source tree; its ``bin`` folder."""
    src = tmp / "src"
    files = subprocess.run(["git", "ls-files", "pyproject.toml", "README.md", "host/fusegrasp", "tools/fusegrasp_sim",
                            "models/fusegrasp_models"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    for f in files:
        (src / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / f, src / f)
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    p = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", str(src)], capture_output=True,
                       text=True, timeout=900)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return venv / "bin"


def test_the_host_works_from_a_plain_install(rig_sessions, tmp_path):
    """`pip install .` without extras: the CLI, every host command, the shipped model found as package data
    (the same completed depth as from the source tree), no torch, and a clear line where the install lacks
    a part (the firmware's device program)."""
    r = rig_sessions
    tmp = r["tmp"]
    bin_ = _plain_install(tmp_path)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}

    def fg(*args, **kw):
        return subprocess.run([str(bin_ / "fusegrasp"), *map(str, args)], capture_output=True, text=True,
                              timeout=600, cwd=tmp_path, env=env, **kw)

    where = subprocess.run([str(bin_ / "python"), "-c", "import importlib.util as u, fusegrasp;"
                            "print(fusegrasp.__file__, u.find_spec('torch') is None)"],
                           capture_output=True, text=True, cwd=tmp_path, env=env)
    path, no_torch = where.stdout.split()
    assert str(tmp_path / "venv") in path and no_torch == "True", where.stdout + where.stderr
    top = fg("--help")
    assert top.returncode == 0 and all(c in top.stdout for c in HOST_COMMANDS), top.stdout + top.stderr
    for c in HOST_COMMANDS:
        h = fg(c, "--help")
        assert h.returncode == 0 and "usage: fusegrasp " + c in h.stdout, (c, h.stderr)
    assert fg("config", "--summary").returncode == 0
    p = fg("depth", tmp / "scan.mcap", "--capture", tmp / "capture.mcap", "--calibration", tmp / "cal.json",
           "--background", tmp / "empty.mcap", "--out", tmp_path / "plain")
    assert p.returncode == 0, p.stderr
    q = _depth(tmp, tmp_path / "tree")
    assert q.returncode == 0, q.stderr
    np.testing.assert_allclose(np.load(tmp_path / "plain" / "depth_m.npy"), np.load(tmp_path / "tree" / "depth_m.npy"),
                               atol=1e-6)
    e = fg("emulate", "--session", tmp / "scan.mcap", "--replay", "--arm-interface", "virtual")
    lines = e.stderr.strip().splitlines()
    assert e.returncode != 0 and len(lines) == 1 and "FUSEGRASP_FGDEVICE" in lines[0], e.stderr
