"""fusegrasp.grasp: the rectangle metric on hand-made rectangles with known answers (the angle wrap at
±90° included), the maps' decoding with the pad size, the pads' heights over an open vessel, the
base-frame pose and every limit it is checked against, and bad inputs."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fusegrasp.config import default_config
from fusegrasp.grasp import (GRIPPER, angle_diff, check_depth_m, decode_maps, grasp_3d_correct, grasp_inputs,
                             height_map, pad_heights, plan_grasp, read_grasp_manifest, rect_correct, rect_iou, wrap_angle)
from fusegrasp.infer import ModelError
from fusegrasp.links.arm import WorkspaceError, tilt_yaw_deg
from fusegrasp.models import MODELS_DIR

K = np.array([[306.0, 0.0, 159.5], [0.0, 306.0, 119.5], [0.0, 0.0, 1.0]])
#: straight down from 0.6 m, image u along base +x, v along base −y (the dataset's capture pose)
R_DOWN = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])
POS = np.array([0.0, 0.0, 0.6])


def test_iou_known_answers():
    a = (50, 50, 0.0, 20, 10)
    assert rect_iou(a, a) == pytest.approx(1.0)
    assert rect_iou(a, (60, 50, 0.0, 20, 10)) == pytest.approx(1 / 3, abs=1e-6)      # half overlap: 100 / 300
    assert rect_iou(a, (50, 50, math.pi / 2, 20, 10)) == pytest.approx(1 / 3, abs=1e-6)  # a cross: 10×10 / 300
    assert rect_iou(a, (90, 50, 0.0, 20, 10)) == 0.0


def test_angle_wrap_at_plus_minus_90():
    assert wrap_angle(math.radians(-90)) == pytest.approx(math.pi / 2)
    assert wrap_angle(math.radians(100)) == pytest.approx(math.radians(-80))
    assert math.degrees(angle_diff(math.radians(89), math.radians(-89))) == pytest.approx(2.0)
    gt = [(50, 50, math.radians(-89), 30, 10)]
    assert rect_correct((50, 50, math.radians(89), 30, 10), gt)          # 2° apart across the wrap
    assert rect_correct((50, 50, math.radians(-65), 30, 10), gt)         # 24°
    assert not rect_correct((50, 50, math.radians(50), 30, 10), gt)      # 41°
    assert not rect_correct((50, 50, math.radians(0), 30, 10), gt)       # 89°


def test_rect_metric_thresholds():
    gt = [(100, 100, 0.0, 40, 10)]
    assert rect_correct((100, 100, math.radians(30), 40, 10), gt)       # at the angle limit
    assert not rect_correct((100, 100, math.radians(31), 40, 10), gt)
    # IoU just above / below 0.25: a shift s along the length gives (40 − s)·10 / ((40 + s)·10)
    assert rect_correct((123, 100, 0.0, 40, 10), gt)                    # 17 / 63 = 0.27
    assert not rect_correct((125, 100, 0.0, 40, 10), gt)                # 15 / 65 = 0.23
    assert not rect_correct((100, 100, 0.0, 40, 10), [])
    with pytest.raises(ValueError, match="length > 0"):
        rect_correct((100, 100, 0.0, -4, 10), gt)


def _maps(u, v, angle, length_px, scale=50.0):
    H, W = 240, 320
    q = np.zeros((H, W), np.float32)
    q[v - 3:v + 4, u - 3:u + 4] = 1.0
    return (q, np.full((H, W), math.cos(2 * angle), np.float32), np.full((H, W), math.sin(2 * angle), np.float32),
            np.full((H, W), length_px / scale, np.float32))


def test_decode_uses_the_models_width_scale_and_the_pad_size():
    depth = np.full((240, 320), 0.5, np.float32)
    for ang in (math.radians(88), math.radians(-88), 0.3):
        c = decode_maps(*_maps(200, 100, ang, 36.0), width_scale_px=50.0, depth_m=depth, K=K)
        assert len(c) == 1
        u, v, a, length, width = c[0].rect
        assert (u, v) == (200, 100)
        assert angle_diff(a, ang) < math.radians(0.5)
        assert length == pytest.approx(36.0, rel=1e-4)
        assert width == pytest.approx(GRIPPER.pad_width_m * 306 / 0.5, rel=1e-4)     # never length / 2
    c = decode_maps(*_maps(200, 100, 0.0, 36.0), width_scale_px=25.0, depth_m=depth, K=K)
    assert c[0].rect[3] == pytest.approx(18.0, rel=1e-4)
    with pytest.raises(ValueError, match="shape"):
        decode_maps(*_maps(200, 100, 0.0, 36.0), width_scale_px=50.0, depth_m=depth[:100], K=K)
    # a peak over a hole of the depth (a raw sensor's, around a transparent object) gives no grasp, and the
    # decoding goes on to the next peak instead of failing the image
    holes = depth.copy()
    holes[60:140, 160:240] = 0
    q, c2, s2, w = _maps(200, 100, 0.0, 36.0)
    q2, *_ = _maps(60, 60, 0.0, 36.0)
    both = decode_maps(np.maximum(q, 0.9 * q2), c2, s2, w, width_scale_px=50.0, depth_m=holes, K=K)
    assert [cand.rect[:2] for cand in both] == [(60.0, 60.0)]


def _cup_depth(r_px=20, rim_h=0.10, bottom_h=0.01, wall_px=3):
    """Depth of an open cup seen from straight above at the image centre: the rim ring at ``rim_h`` above the
    table, the inside bottom at ``bottom_h``, the table at 0."""
    v, u = np.mgrid[0:240, 0:320]
    r = np.hypot(u - 159.5, v - 119.5)
    h = np.where(r < r_px - wall_px, bottom_h, np.where(r < r_px, rim_h, 0.0))
    return (0.6 - h).astype(np.float32)


def test_pad_heights_see_the_rim_not_the_inside_bottom():
    d = _cup_depth()
    hm = height_map(d, K, R_DOWN, POS)
    assert hm[120, 160] == pytest.approx(0.01, abs=1e-6)                # the centre sees the bottom
    h1, h2 = pad_heights((159.5, 119.5, 0.0, 44, 12), hm)
    assert h1 == pytest.approx(0.10, abs=1e-6) and h2 == pytest.approx(0.10, abs=1e-6)
    cfg = default_config().replace(workspace={"z_m": (0.0, 0.9)})
    g = plan_grasp((159.5, 119.5, 0.0, 44, 12), 0.9, d, K, R_DOWN, POS, cfg)
    assert g.position_m[2] == pytest.approx(0.10 - GRIPPER.tcp_depth_m, abs=1e-6)
    assert g.position_m[:2] == pytest.approx((0.0, 0.0), abs=1e-6)
    # the opening is the rectangle's length at the rim's depth: 44 px · 0.5 m / 306 px
    assert g.opening_m == pytest.approx(44 * 0.5 / 306, rel=1e-6)
    assert g.pre_grasp_m[2] == pytest.approx(g.position_m[2] + GRIPPER.approach_m)
    # 3-D metric: the same rectangle is right on the true depth, wrong on a depth that sees through the rim
    gts, z = [(159.5, 119.5, 0.0, 44, 12)], [0.10]
    assert grasp_3d_correct(gts[0], gts, z, hm) == (True, True)
    see_through = height_map(np.full_like(d, 0.6), K, R_DOWN, POS)
    assert grasp_3d_correct(gts[0], gts, z, see_through) == (True, False)


def test_pose_yaw_follows_the_image_angle_and_wraps():
    d = np.full((240, 320), 0.5, np.float32)
    cfg = default_config()
    for img_deg, yaw_deg in ((0, 0), (30, -30), (-60, 60), (90, 90)):
        g = plan_grasp((160, 120, math.radians(img_deg), 40, 12), 0.5, d, K, R_DOWN, POS, cfg)
        assert g.yaw_deg == pytest.approx(yaw_deg if yaw_deg != -90 else 90, abs=1e-6)   # v down = base −y
        tilt, yaw = tilt_yaw_deg(g.quat_wxyz)
        assert tilt == pytest.approx(0, abs=1e-9) and yaw == pytest.approx(g.yaw_deg, abs=1e-6)
        assert -90 < g.yaw_deg <= 90
    js = g.to_json()
    assert len(js["pose_base"]) == 7 and set(js) >= {"rect", "quality", "pose_base", "opening_m"}


def test_every_limit_is_checked_before_a_grasp_is_returned():
    d = np.full((240, 320), 0.5, np.float32)
    cfg = default_config()
    with pytest.raises(WorkspaceError, match="workspace.x_m"):         # the workspace ends at x = 0.35 m
        plan_grasp((160, 120, 0.0, 40, 12), 0.5, d, K, R_DOWN, POS + [0.40, 0, 0], cfg)
    with pytest.raises(WorkspaceError, match="stroke"):
        plan_grasp((160, 120, 0.0, 60, 12), 0.5, d, K, R_DOWN, POS, cfg)   # 98 mm
    narrow = cfg.replace(gripper={"opening_m": (0.0, 0.05)})
    with pytest.raises(WorkspaceError, match="gripper.opening_m"):
        plan_grasp((160, 120, 0.0, 40, 12), 0.5, d, K, R_DOWN, POS, narrow)   # 65 mm
    low = np.full((240, 320), 0.58, np.float32)                      # a 2 cm surface: TCP below z_m's 5 cm
    with pytest.raises(WorkspaceError, match="workspace.z_m"):
        plan_grasp((160, 120, 0.0, 40, 12), 0.5, low, K, R_DOWN, POS, cfg)
    yawless = cfg.replace(workspace={"yaw_deg": (-20.0, 20.0)})
    with pytest.raises(WorkspaceError, match="yaw"):
        plan_grasp((160, 120, math.radians(45), 40, 12), 0.5, d, K, R_DOWN, POS, yawless)
    holes = d.copy()
    holes[:, 150:] = 0                                               # all that pad 2 sweeps
    with pytest.raises(ValueError, match="no valid depth under one pad"):
        plan_grasp((160, 120, 0.0, 40, 12), 0.5, holes, K, R_DOWN, POS, cfg)


def test_depth_of_the_wrong_size_or_units_is_refused():
    with pytest.raises(ValueError, match=r"shape \(480, 640\)"):
        check_depth_m(np.full((480, 640), 0.5))
    with pytest.raises(ValueError, match="millimetres"):
        check_depth_m(np.full((240, 320), 550.0))
    with pytest.raises(ValueError, match="no valid depth"):
        check_depth_m(np.zeros((240, 320)))
    x = grasp_inputs(np.where(np.arange(320) < 10, 0, 0.55).astype(np.float32) * np.ones((240, 1), np.float32),
                     np.zeros((240, 320, 3), np.uint8))
    assert x["depth"].shape == (1, 240, 320) and np.all(np.isfinite(x["depth"]))
    assert np.all(x["depth"][0, :, :10] == x["depth"][0, :, 10:11])    # holes take the nearest valid depth


def test_a_depth_model_is_not_a_grasp_model(tmp_path):
    with pytest.raises(ModelError, match="a depth model"):
        read_grasp_manifest(MODELS_DIR / "fusegrasp.json")
    bad = tmp_path / "g.json"
    bad.write_text("{not json")
    with pytest.raises(ModelError, match="not JSON"):
        read_grasp_manifest(bad)
    m = json.loads((MODELS_DIR / "grasp.json").read_text())
    m["width_scale_px"] = -1
    bad.write_text(json.dumps(m))
    with pytest.raises(ModelError, match="width_scale_px"):
        read_grasp_manifest(bad)
