"""`fusegrasp run`'s pieces that need no rig: the run TOML's checks, the grasp choice's neighbour test, the
checks before anything moves, and the simulated arm finishing raster moves over a scripted scan."""
from __future__ import annotations

import math
import time
from types import SimpleNamespace

import can
import numpy as np
import pytest

from fusegrasp.config import ConfigError, default_config
from fusegrasp.run.config import load_run_config, run_config_from_dict
from fusegrasp.run.choice import TriedObjects, choose_grasp, neighbour_in_the_way
from fusegrasp.run.cycle import check_run


def test_the_run_toml_is_checked_key_by_key(tmp_path):
    rc = run_config_from_dict({"scan": {"nx": 41, "passes": 2}, "run": {"drop_m": [0.3, -0.2, 0.25],
                                                                        "targets": ["glass"], "max_attempts": 3}})
    assert rc.config.scan.nx == 41 and rc.run.drop_m == (0.3, -0.2, 0.25) and rc.run.targets == ("glass",)
    assert rc.run.warm_up is True and run_config_from_dict({"run": {"warm_up": False}}).run.warm_up is False
    for run, key in (({"drop_m": [0.3, 0.2]}, "run.drop_m"), ({"targets": ["metal"]}, "run.targets"),
                     ({"max_attempts": 0}, "run.max_attempts"), ({"speed_m_s": 0.5}, "run.speed_m_s"),
                     ({"approach_m": float("nan")}, "run.approach_m"), ({"arm": 3}, "run.arm"),
                     ({"colour": 1}, "run.colour"), ({"arm_fault": "ignore"}, "run.arm_fault"),
                     ({"warm_up": 1}, "run.warm_up"), ({"max_tries": True}, "run.max_tries")):
        with pytest.raises(ConfigError) as e:
            run_config_from_dict({"run": run})
        assert e.value.key == key
    p = tmp_path / "r.toml"
    p.write_text('[run]\ncalibration = "cal.json"\nmax_scans = 2.5\n')
    with pytest.raises(ConfigError, match=r"run.max_scans: 2.5 is not a whole number \(in .*r.toml\)"):
        load_run_config(p)
    p.write_text('[run]\ncalibration = "cal.json"\n')
    assert load_run_config(p).path("cal.json") == tmp_path / "cal.json"


def test_nothing_is_opened_before_every_pose_and_file_is_checked(tmp_path):
    with pytest.raises(ValueError, match=r"run.drop_m \(x=0.5000.*above workspace.x_m maximum 0.35"):
        check_run(run_config_from_dict({"run": {"drop_m": [0.5, 0.0, 0.2]}}))
    with pytest.raises(ConfigError, match="run.drop_m: the drop zone .* reaches into the table's middle"):
        check_run(run_config_from_dict({"run": {"drop_m": [0.05, 0.0, 0.2]}}))
    with pytest.raises(ValueError, match=r"run.observation_m .* above workspace.z_m maximum 0.9"):
        check_run(run_config_from_dict({"run": {"observation_m": [0.0, 0.0, 0.95]}}))
    # a wrong-kind model given is named before the missing calibration is asked for
    bad = tmp_path / "bad.onnx"
    bad.write_text("not a model")
    with pytest.raises(ValueError, match="bad.onnx"):
        check_run(run_config_from_dict({"run": {"depth_model": str(bad)}}))


def _grasp(x, y, yaw_deg, opening):
    return SimpleNamespace(position_m=(x, y, 0.05), yaw_deg=yaw_deg, opening_m=opening)


def test_a_grasp_whose_open_jaws_would_touch_a_neighbour_is_not_taken():
    geoms = [{"centre_m": [0.0, 0.0, 0.03], "radius_m": 0.03},      # the object grasped
             {"centre_m": [0.09, 0.0, 0.03], "radius_m": 0.03}]     # a neighbour 9 cm along +x
    # jaws along x, 60 mm open: pads reach 4 cm out, the neighbour's edge is at 6 cm: 1 cm clearance fails
    assert neighbour_in_the_way(_grasp(0, 0, 0.0, 0.06), geoms, 0, clearance_m=0.025) == 1
    assert neighbour_in_the_way(_grasp(0, 0, 0.0, 0.06), geoms, 0, clearance_m=0.01) is None
    # the same jaws turned 90°: they close along y, away from the neighbour
    assert neighbour_in_the_way(_grasp(0, 0, 90.0, 0.06), geoms, 0, clearance_m=0.025) is None


def _found(bbox, material="glass", force=10.0):
    return SimpleNamespace(bbox=bbox, material=material, force=SimpleNamespace(force_n=force, refused=None))


def _candidate(u, v, x, y, yaw_deg=0.0, quality=0.5):
    return SimpleNamespace(rect=(u, v, 0.0, 10.0, 5.0), position_m=(x, y, 0.05), yaw_deg=yaw_deg, opening_m=0.04,
                           quality=quality)


def test_tries_follow_the_object_between_scans_and_a_failed_grasp_is_not_repeated():
    kw = dict(targets=("glass",), clearance_m=0.01, least_force_n=5.0, max_tries=2)
    # scan 1: objects A (left, index 0) and B (right, index 1)
    res = SimpleNamespace(objects=[_found((0, 0, 50, 50)), _found((100, 0, 150, 50))])
    geoms = [{"centre_m": [-0.1, 0.0, 0.03], "radius_m": 0.02}, {"centre_m": [0.1, 0.0, 0.03], "radius_m": 0.02}]
    tried = TriedObjects()
    g_b = _candidate(120, 20, 0.1, 0.0, quality=0.9)
    chosen, _ = choose_grasp(res, [g_b, _candidate(20, 20, -0.1, 0.0)], geoms, tried, **kw)
    assert chosen[0] == 1
    tried.record(geoms[1]["centre_m"], g_b, succeeded=False)
    # scan 2: A is gone, B is now index 0 — the same grasp on B is not repeated; one turned 45° is taken
    res2 = SimpleNamespace(objects=[_found((100, 0, 150, 50))])
    geoms2 = [{"centre_m": [0.102, 0.001, 0.03], "radius_m": 0.02}]
    chosen, cands = choose_grasp(res2, [_candidate(120, 20, 0.1005, 0.0, quality=0.9),
                                        _candidate(121, 21, 0.1, 0.0, yaw_deg=45.0)], geoms2, tried, **kw)
    assert cands[0]["why"] == "this grasp failed before" and chosen[1].yaw_deg == 45.0
    tried.record(geoms2[0]["centre_m"], chosen[1], succeeded=False)
    # two tries on B: no more, whatever its index
    chosen, cands = choose_grasp(res2, [_candidate(121, 21, 0.1, 0.0, yaw_deg=-60.0)], geoms2, tried, **kw)
    assert chosen is None and cands[0]["why"] == "tried 2 times"
    # an object that is not a target, or that no force holds, is not taken
    res3 = SimpleNamespace(objects=[_found((0, 0, 50, 50), "opaque", None),
                                    SimpleNamespace(bbox=(100, 0, 150, 50), material="glass",
                                                    force=SimpleNamespace(force_n=None, refused="over 70 N"))])
    chosen, cands = choose_grasp(res3, [_candidate(20, 20, -0.1, 0.0), _candidate(120, 20, 0.1, 0.0)],
                                 [{"centre_m": [-0.1, 0, 0], "radius_m": 0.02}, {"centre_m": [0.3, 0, 0], "radius_m": 0.02}],
                                 TriedObjects(), **kw)
    assert chosen is None and [c["why"] for c in cands] == ["opaque: not a target", "no force holds it"]
    # one fixed force (the trials' ablation) replaces the material's, refused or not
    chosen, _ = choose_grasp(res3, [_candidate(120, 20, 0.1, 0.0)],
                             [{"centre_m": [-0.1, 0, 0], "radius_m": 0.02}, {"centre_m": [0.3, 0, 0], "radius_m": 0.02}],
                             TriedObjects(), **kw, fixed_force_n=20.0)
    assert chosen[0] == 1 and chosen[2] == 20.0


def test_raster_moves_over_a_scripted_scan_end_when_the_script_gets_there():
    from fusegrasp.links.arm import SimArm, open_arm, raster_waypoints

    cfg = default_config().replace(scan={"nx": 21, "passes": 2})
    wps = raster_waypoints(cfg)
    speed = wps[1][1]
    # the script: along pass 0 at scan speed, from 2 cm before its start
    (x0, y0, z), (x1, _, _) = wps[0][0], wps[1][0]
    x_start = x0 - 0.02

    def path(t):
        t = np.asarray(t, float)
        return np.stack([x_start + speed * np.clip(t, 0, None), np.full_like(t, y0), np.full_like(t, z)], -1)

    sim = SimArm(can.Bus(interface="virtual", channel="run-script"), cfg.workspace, start_xyz=(x_start, y0, z)).start()
    try:
        with open_arm("virtual:run-script", config=cfg) as arm:
            arm.latest(2.0)
            t_zero = time.monotonic()
            t_end = (x1 - x_start) / speed + 0.3
            sim.follow(path, t_zero, (0.0, t_end))
            arm.move_to(wps[0][0], speed_m_s=0.25, timeout_s=5.0)
            t_first = time.monotonic() - t_zero
            arm.move_to(wps[1][0], speed_m_s=speed, timeout_s=10.0)
            t_second = time.monotonic() - t_zero
            # each move ended when the script reached its target, not at once
            assert t_first == pytest.approx(0.02 / speed, abs=0.08)
            assert t_second == pytest.approx((x1 - x_start) / speed, abs=0.1)
            time.sleep(0.5)                          # the window is over: the arm takes moves again
            arm.move_to((x1, y0, z + 0.02), speed_m_s=0.1, timeout_s=5.0)
            assert math.isclose(arm.latest().xyz_m[2], z + 0.02, abs_tol=1e-4)
    finally:
        sim.close()


def test_the_test_lift_regrasps_with_the_glass_force_only_when_the_object_slipped(monkeypatch):
    from types import SimpleNamespace

    from fusegrasp.config import default_config
    from fusegrasp.material.force import GripForce
    from fusegrasp.run import cycle as cyc
    from fusegrasp.run.config import RunSettings

    monkeypatch.setattr(cyc.time, "sleep", lambda s: None)
    force = GripForce("unknown", 5.0, None, None, None, True, 12.0)
    g = SimpleNamespace(position_m=(0.1, 0.0, 0.05), quat_wxyz=(1.0, 0.0, 0.0, 0.0))

    def lift(after: dict) -> tuple[bool, list]:
        c = cyc._Cycle.__new__(cyc._Cycle)
        c.r, c.cfg, log = RunSettings(test_lift_m=0.01), default_config(), []
        c.dev = SimpleNamespace(arm=SimpleNamespace(grip_status=after, grasp=lambda w, force_n: log.append(("close", force_n))))
        c.move = lambda xyz, quat=None, label="": log.append(("move", label, round(xyz[2], 3)))
        c.open_gripper = lambda width=None: log.append(("open", width))
        c.grip = lambda what, fn: fn()
        return c.test_lift(g, {"WIDTH": 0.040, "OBJECT_DETECTED": True}, force, 13.5, 0.06), log

    kept, log = lift({"WIDTH": 0.0399, "OBJECT_DETECTED": True})       # held, the jaws where they were
    assert not kept and log == [("move", "test lift", 0.06)]
    for after in ({"WIDTH": 0.030, "OBJECT_DETECTED": True},          # the jaws closed on: it slid down
                  {"WIDTH": 0.040, "OBJECT_DETECTED": False, "OBJECT_LOST": True}):
        regrasped, log = lift(after)
        assert regrasped and log == [("move", "test lift", 0.06), ("move", "back down for the regrasp", 0.05),
                                     ("open", 0.06), ("close", 13.5)]


def test_what_the_warm_up_thread_logs_is_dropped_and_the_rest_kept(caplog):
    import logging
    import threading

    from fusegrasp.run import cycle as cyc

    lg = logging.getLogger("fusegrasp.material.pipeline")
    cyc.quiet_warm_up_logs()
    with caplog.at_level(logging.INFO, logger="fusegrasp"):
        for name in (cyc._WARM_UP_THREAD, "scan"):
            th = threading.Thread(target=lambda: lg.warning("object at [1, 2, 3, 4]: force refused"), name=name)
            th.start()
            th.join()
    assert [r.threadName for r in caplog.records] == ["scan"]
