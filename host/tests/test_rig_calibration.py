"""Rig calibration logic on synthetic data (no rendering): the hand-eye solve from projected corners, the
refusals (too few views, the target never found, a degenerate pose set, a pose outside the workspace with
nothing moved), the radar mount's arithmetic, and the gripper calibration against the simulated gripper."""
from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fusegrasp.calib.gripper import GripperCalibration, fit_width, measure_gripper
from fusegrasp.calib.handeye import (HandEyeError, View, board_pose_on_table, check_plan, mount_error, mount_matrix,
                                     plan_views, solve_hand_eye)
from fusegrasp.calib.radar_mount import radar_mount
from fusegrasp.calib.target import DEFAULT_BOARD
from fusegrasp.cli import main
from fusegrasp.config import default_config
from fusegrasp.config.schema import CameraMountConfig
from fusegrasp.links.arm import SimArm, SimGripper, WorkspaceError, open_arm

K = np.array([[612.0, 0, 314.0], [0, 611.0, 238.0], [0, 0, 1]])
MOUNT = CameraMountConfig(position_m=(0.055, -0.021, 0.03), rpy_deg=(178.5, 1.2, -3.0))


def _views(rng, *, tilt_axes="xy", px_noise=0.1, n=15):
    """Views whose corners are the board's projections (plus pixel noise) through the true mount."""
    cfg = default_config()
    T_wb = board_pose_on_table((0.02, -0.03), 8.0)
    centre = T_wb[:3, :3] @ DEFAULT_BOARD.centre_m + T_wb[:3, 3]
    R_m, t_m = mount_matrix(MOUNT)
    obj = np.c_[DEFAULT_BOARD.object_points(), np.ones(54)]
    views = []
    for p in plan_views(cfg, board_centre_m=centre, n_views=n, tilt_axes=tilt_axes):
        q = np.asarray(p.quat_wxyz)
        R_wt = Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix()
        T_wc = np.eye(4)
        T_wc[:3, :3], T_wc[:3, 3] = R_wt @ R_m, np.asarray(p.xyz_m) + R_wt @ t_m
        pc = (np.linalg.inv(T_wc) @ T_wb @ obj.T)[:3].T
        uv = (K @ (pc / pc[:, 2:]).T)[:2].T + rng.normal(0, px_noise, (54, 2))
        views.append(View(np.asarray(p.xyz_m), q, corners=uv))
    return views


def test_hand_eye_recovers_the_mount_from_projected_corners():
    res = solve_hand_eye(_views(np.random.default_rng(1)), K)
    truth = mount_matrix(MOUNT)
    names = {m.name for m in res.methods}
    assert {"tsai", "park", "horaud"} <= names
    e_mm, e_deg = mount_error(res.best.R_tc, res.best.t_tc_m, *truth)
    print(f"\nchosen {res.best.name}: {e_mm:.3f} mm, {e_deg:.4f} deg")
    assert e_mm < 0.5 and e_deg < 0.1
    # residuals are what a right mount leaves: the board's poses agree to a fraction of a millimetre, and a
    # method that went wrong shows it (Andreff's translation, when OpenCV's solver returns one)
    assert res.best.spread_mm < 0.3 and res.best.reprojection_px < 0.3
    for m in res.methods:
        if mount_error(m.R_tc, m.t_tc_m, *truth)[0] > 10:
            assert m.spread_mm > 10 and m is not res.best


def test_hand_eye_refuses_what_cannot_give_a_mount():
    rng = np.random.default_rng(2)
    # rotations about the vertical only: the mount's height does not enter A X = X B
    with pytest.raises(HandEyeError, match=r"degenerate pose set: the rotations between the views turn about one "
                                           r"axis only \(\+0\.00, \+0\.00, \+1\.00 in the tool frame"):
        solve_hand_eye(_views(rng, tilt_axes="none"), K)
    views = _views(rng)
    for v in views[4:]:
        v.corners = None
    with pytest.raises(HandEyeError, match=r"too few views: the target was found in 4 of 15 views, at least 6"):
        solve_hand_eye(views, K)
    for v in views:
        v.corners = None
    with pytest.raises(HandEyeError, match=r"the target was never found in any of the 15 views"):
        solve_hand_eye(views, K)


def test_a_pose_outside_the_workspace_is_refused_before_anything_moves(tmp_path, capsys):
    cfg = default_config()
    far = plan_views(cfg, board_centre_m=(0.33, 0.0, 0.0))
    with pytest.raises(WorkspaceError, match=r"hand-eye view \d+ .*above workspace.x_m maximum 0.35 m"):
        check_plan(far, cfg)
    tilted = plan_views(cfg, tilt_deg=(12.0, 35.0))
    with pytest.raises(WorkspaceError, match=r"hand-eye view 1 .*tilt 35.00° from the vertical is above "
                                             r"workspace.max_tilt_deg 30.0°"):
        check_plan(tilted, cfg)
    # through the command, against a live simulated arm: refused with one line, the arm never commanded
    with open_arm("virtual", channel="he-test", config=cfg) as _host:
        import can
        sim = SimArm(can.Bus(interface="virtual", channel="he-test"), cfg.workspace).start()
        try:
            rc = main(["calibrate-hand-eye", "--capture-to", str(tmp_path / "v"), "--arm", "virtual:he-test",
                       "--camera", "sim://", "--board-at", "0.33", "0.0"])
            err = capsys.readouterr().err.strip().splitlines()
            assert rc == 2 and len(err) == 1 and "above workspace.x_m maximum" in err[0], err
            time.sleep(0.05)
            assert sim.moves_done == 0 and sim.ack == 0
        finally:
            sim.close()
    assert not (tmp_path / "v" / "views.json").exists()


def test_radar_mount_from_the_reflector_positions():
    cfg = default_config().replace(camera={"position_m": (0.06, -0.02, 0.03)})
    yaw = Rotation.from_euler("z", 30, degrees=True)
    delta = np.array([0.004, -0.003, 0.006])
    p_true = np.array([0.01, 0.02, 0.05])
    # the radar triangulates the reflector short by the scan orientation's turn of the mount error
    m = radar_mount(cfg, p_true - yaw.apply(delta), p_true, yaw.as_quat()[[3, 0, 1, 2]])
    np.testing.assert_allclose(m.correction_m, delta, atol=1e-12)
    new = m.apply(cfg)
    np.testing.assert_allclose(np.asarray(new.antenna.tx_m) - np.asarray(cfg.antenna.tx_m), np.tile(delta, (2, 1)))
    np.testing.assert_allclose(m.camera_in_radar_m, np.array([0.06, -0.02, 0.03]) - delta, atol=1e-12)
    with pytest.raises(ValueError, match="triangulated 200 mm from where it was measured"):
        radar_mount(cfg, p_true + [0.2, 0, 0], p_true)


def test_gripper_calibration_against_the_simulated_gripper():
    import can

    cfg = default_config()
    ch = "grip-cal-test"
    with open_arm("virtual", channel=ch, config=cfg) as arm:
        grip = SimGripper(can.Bus(interface="virtual", channel=ch), cfg.gripper, width_offset_m=0.0012,
                          force_scale=0.92).start()

        def place_gauge():
            grip.object_width = 0.04

        try:
            cal = measure_gripper(arm, cfg, n_widths=4, gauge_width_m=0.04, forces_n=[20.0, 40.0], speed_m_s=0.15,
                                  hold_s=0.12, place_gauge=place_gauge)
        finally:
            grip.close()
    print("\n" + cal.summary())
    assert abs(cal.width_offset_m - 0.0012) < 5e-5 and abs(cal.width_scale - 1) < 2e-3
    assert abs(cal.force_scale - 0.92) < 0.01
    # the corrected commands, checked against the limits
    assert abs(cal.width_command(0.05, cfg.gripper) - (0.05 - cal.width_offset_m) / cal.width_scale) < 1e-12
    with pytest.raises(WorkspaceError, match=r"force 10[89]\.\d+ N is outside gripper.force_n \[5.0, 100.0\] N"):
        cal.force_command(100.0, cfg.gripper)
    with pytest.raises(ValueError, match="are the measurements in metres"):
        fit_width([0.01, 0.04, 0.08], [10.0, 40.0, 80.0])
    assert isinstance(cal, GripperCalibration)


def test_the_run_sends_the_gripper_commands_through_its_calibration(tmp_path):
    import json
    from types import SimpleNamespace

    from fusegrasp.calib.gripper import load_gripper_calibration
    from fusegrasp.run.cycle import _Cycle

    cfg = default_config()
    p = tmp_path / "gripper.json"
    p.write_text(json.dumps(GripperCalibration(0.0012, 1.01, 1e-4, 0.92, 0.1).to_dict()))
    gc = load_gripper_calibration(p)
    cyc = SimpleNamespace(plan=SimpleNamespace(gripper_calibration=gc), cfg=cfg)
    # an opening of 50 mm is commanded 1.2 mm short (and the scale undone); a force 1/0.92 higher
    assert abs(_Cycle.width_command(cyc, 0.05) - (0.05 - 0.0012) / 1.01) < 1e-12
    assert abs(_Cycle.force_command(cyc, 20.0) - 20.0 / 0.92) < 1e-9
    # the widest opening asked for is the widest the jaws can reach, never a command past the limit
    assert _Cycle.width_command(cyc, cfg.gripper.opening_m[1]) <= cfg.gripper.opening_m[1]
    assert _Cycle.width_command(cyc, None) is None                       # "fully open" stays that
    # without a calibration the commands go as they are
    plain = SimpleNamespace(plan=SimpleNamespace(gripper_calibration=None), cfg=cfg)
    assert _Cycle.width_command(plain, 0.05) == 0.05 and _Cycle.force_command(plain, 20.0) == 20.0
    # a file of another kind, or with values no gripper has, is refused naming the file
    for d, msg in (({"format": "x"}, "not a gripper calibration"),
                   ({**GripperCalibration(0.05, 1.0, 0.0).to_dict()}, "width scale 1.0 / offset 0.05 m is no gripper"),
                   ({**GripperCalibration(0.0, 1.0, 0.0, 5.0).to_dict()}, "force scale 5.0 is outside"),
                   ({**GripperCalibration(0.0, float("nan"), 0.0).to_dict()}, "width_scale = nan is not a finite")):
        p.write_text(json.dumps(d))
        with pytest.raises(ValueError, match=f"gripper.json: {msg}"):
            load_gripper_calibration(p)
