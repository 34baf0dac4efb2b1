"""Grasp labels from the scene geometry: which grasps each shape gets, their size in the image, the
collisions that drop them, the ungraspable list, the writer and the dataset check."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fusegrasp.grasp import GRIPPER, rect_iou
from fusegrasp_sim.dataset.grasps import (BODY_ANGLES, RIM_AZIMUTHS, add_grasp_labels, check_grasp_labels,
                                          grasp_labels, scale_labels)
from fusegrasp_sim.dataset.io import DatasetError, read_view
from fusegrasp_sim.rgbd.camera import D435_COLOR_640, capture_pose
from fusegrasp_sim.scenes import PlacedObject, TabletopScene
from fusegrasp_sim.scenes.catalogue import get_entry

INTR = D435_COLOR_640
POSE = capture_pose(0.6)


def _scene(*objs):
    return TabletopScene(tuple(PlacedObject(get_entry(n), xy, yaw) for n, xy, yaw in objs))


def test_a_narrow_glass_is_grasped_across_its_body():
    s = get_entry("glass_a_glass")                      # R = 32 mm: 2R + 10 mm = 74 mm fits 80
    lab = grasp_labels(_scene(("glass_a_glass", (0.05, -0.03), 0.0)), INTR, POSE)
    assert lab["kinds"] == ["body"] * BODY_ANGLES and lab["ungraspable"] == []
    assert lab["opening_m"][0] == pytest.approx(2 * s.radius_m + GRIPPER.body_margin_m)
    assert lab["contact_z_m"][0] == pytest.approx(s.height_m)
    z = 0.6 - s.height_m                                # the top's distance from the camera
    cx, cy, a, length, width = lab["rects"][0]
    assert (cx, cy) == pytest.approx((314 + 612 * 0.05 / z, 238 + 611 * 0.03 / z), abs=1e-6)   # v down = −y
    assert length == pytest.approx(612 * lab["opening_m"][0] / z, rel=1e-3)
    assert width == pytest.approx(611 * GRIPPER.pad_width_m / z, rel=1e-3)
    angles = sorted(math.degrees(r[2]) for r in lab["rects"])
    assert np.allclose(np.diff(angles), 180 / BODY_ANGLES, atol=0.5)


def test_wide_open_vessels_get_rim_pinches_and_closed_wide_boxes_none():
    lab = grasp_labels(_scene(("bowl_a_glass", (0.0, 0.0), 0.0)), INTR, POSE)
    b = get_entry("bowl_a_glass")
    assert lab["kinds"] == ["rim"] * RIM_AZIMUTHS
    # one pad inside, one outside the wall: the opening holds the wall and a gap each side (more inside,
    # where the flaring wall leans into the pad)
    assert b.wall_m + 2 * GRIPPER.rim_gap_m < lab["opening_m"][0] < 0.03
    u0 = 314 + 612 * 0.0
    d = [math.hypot(r[0] - u0, r[1] - 238) for r in lab["rects"]]
    # the centre midway between the pad faces: the outer face rim_gap_m outside the rim, the inner one
    # rim_gap_m + the wall's lean over the finger depth inside the wall
    lean = (b.radius_m - b.bottom_radius_m) / b.height_m * GRIPPER.finger_depth_m
    r_centre = (b.radius_m + GRIPPER.rim_gap_m + b.radius_m - b.wall_m - GRIPPER.rim_gap_m - lean) / 2
    assert lab["opening_m"][0] == pytest.approx(b.wall_m + 2 * GRIPPER.rim_gap_m + lean)
    assert np.allclose(d, d[0], rtol=0.01) and d[0] == pytest.approx(612 * r_centre / (0.6 - b.height_m), rel=0.01)
    box = grasp_labels(_scene(("box_t_glass", (0.0, 0.0), 0.3)), INTR, POSE)
    assert box["rects"] == [] and box["ungraspable"][0]["name"] == "box_t_glass"
    assert "stroke" in box["ungraspable"][0]["why"]


def test_a_neighbour_removes_the_grasps_whose_fingers_meet_it():
    alone = grasp_labels(_scene(("cylinder_t_glass", (0.0, 0.0), 0.0)), INTR, POSE)
    # a tall can 5.2 cm to the +x side: the body grasps closing along x (angle 0, ±30°) hit it
    near = grasp_labels(_scene(("cylinder_t_glass", (0.0, 0.0), 0.0), ("can_metal", (0.0585, 0.0), 0.0)), INTR, POSE)
    mine = [r for r, i in zip(near["rects"], near["object_ids"]) if i == 0]
    assert 0 < len(mine) < len(alone["rects"])
    assert all(abs(math.degrees(r[2])) > 45 for r in mine)


def test_scaling_matches_the_readers_resize():
    lab = grasp_labels(_scene(("glass_a_glass", (0.05, -0.03), 0.0)), INTR, POSE)
    small = grasp_labels(_scene(("glass_a_glass", (0.05, -0.03), 0.0)), INTR.scaled(320, 240), POSE)
    r = scale_labels(lab, (320, 240))
    assert np.allclose(r, np.asarray(small["rects"]), atol=0.01)
    assert rect_iou(r[0], small["rects"][0]) > 0.99


def test_generated_views_carry_checked_labels(tmp_path):
    from fusegrasp_sim.dataset import generate

    out = tmp_path / "s1"
    generate("stage1", out, count=4, progress=False)
    v = out / "scene1" / "0"
    g = json.loads((v / "grasps1.json").read_text())
    n_obj = len(json.loads((v / "labels1.json").read_text())["objects"])
    assert set(g["object_ids"]) | {u["object_id"] for u in g["ungraspable"]} == set(range(n_obj))
    view = read_view(v)
    assert check_grasp_labels(v, view)["rects"] == len(g["rects"])
    # the check reads what add-grasps writes for an older set
    (v / "grasps1.json").unlink()
    with pytest.raises(DatasetError, match="add-grasps"):
        check_grasp_labels(v, view)
    assert add_grasp_labels(out, progress=False)["views"] == 4
    assert json.loads((v / "grasps1.json").read_text()) == g
    bad = dict(g, object_ids=g["object_ids"][:-1])
    (v / "grasps1.json").write_text(json.dumps(bad))
    with pytest.raises(DatasetError, match="different lengths"):
        check_grasp_labels(v, view)
    bad = dict(g, rects=[[1e6, 0, 0, 10, 5]] + g["rects"][1:])
    (v / "grasps1.json").write_text(json.dumps(bad))
    with pytest.raises(DatasetError, match="outside"):
        check_grasp_labels(v, view)
    from fusegrasp.cli import main

    assert main(["dataset", "check", str(out)]) == 1            # the broken label is reported
