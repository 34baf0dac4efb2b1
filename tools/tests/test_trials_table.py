"""The trial world as the emulated table: the bus's simulated arm and gripper drive the physics, the
jaws' contact and a slip come from it, an object let go over the drop zone leaves the table."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("mujoco")
can = pytest.importorskip("can")

from fusegrasp.links.arm import ArmLink, SimArm  # noqa: E402
from fusegrasp.links.arm.sim_gripper import SimGripper  # noqa: E402
from fusegrasp_sim.emulated_table import default_scene  # noqa: E402
from fusegrasp_sim.trials.runner import trial_config  # noqa: E402
from fusegrasp_sim.trials.table import PhysicsTable  # noqa: E402

DROP = (0.25, -0.25, 0.2)


@pytest.fixture
def rig():
    cfg = trial_config()
    ch = f"physics-table-test-{id(cfg)}"
    arm = SimArm(can.Bus(interface="virtual", channel=ch), cfg.workspace)
    grip = SimGripper(can.Bus(interface="virtual", channel=ch), cfg.gripper)
    arm.start()
    grip.start()
    table = PhysicsTable(cfg, scene=default_scene(1), drop_xy_m=DROP[:2], drop_radius_m=0.06)
    table.attach(SimpleNamespace(arm=arm, gripper=grip))
    link = ArmLink(can.Bus(interface="virtual", channel=ch), workspace=cfg.workspace, gripper=cfg.gripper,
                   name="test", rate_hz=arm.rate_hz)
    link.read_poses(2, 5.0)
    yield table, link
    table.close()
    link.close()
    grip.close()
    arm.close()


def _cylinder(table):
    i = next(k for k, o in enumerate(table.scene.objects) if o.spec.shape == "cylinder")
    return i, table.scene.objects[i]


def _grasp(table, link, force_n: float):
    i, o = _cylinder(table)
    x, y = o.centre_xy_m
    z = o.spec.top_m - 0.015                 # the pads near its top (lower, the palm lands on it)
    q = (1.0, 0.0, 0.0, 0.0)
    link.wait_gripper(link.release(0.08), 5.0)
    link.move_to((x, y, z + 0.1), q, timeout_s=30)
    link.move_to((x, y, z), q, timeout_s=30)
    st = link.wait_gripper(link.grasp(0.0, force_n=force_n), 10.0)
    return i, z, q, st


def test_the_physics_holds_lifts_and_drops_the_object(rig):
    table, link = rig
    i, z, q, st = _grasp(table, link, 20.0)
    assert st["OBJECT_DETECTED"] and 0.035 < st["WIDTH"] < 0.05        # the 44 mm cylinder, met by the physics
    x, y = table.scene.objects[i].centre_xy_m
    link.move_to((x, y, z + 0.10), q, timeout_s=30)
    assert table.caught_up()              # the world, stepped in real time, lags on a loaded machine
    ph = table.physics
    assert ph.object_pose(i)[0][2] > 0.09 and i in ph.held() and link.grip_status["OBJECT_DETECTED"]
    link.move_to(DROP, q, timeout_s=30)
    link.wait_gripper(link.release(0.08), 5.0)
    names = [o["name"] for o in table.objects()]
    assert table.scene.objects[i].spec.name not in names and len(names) == len(table.scene.objects) - 1
    v = table.version
    table._sync()                            # the next scan and capture are of the table without it
    assert table.version == v + 1 and len(table.current_scene().objects) == len(names)


def test_the_injected_slip_opens_the_jaws_and_the_gripper_reports_it(rig):
    table, link = rig
    table.faults.add("lose_object")
    i, z, q, st = _grasp(table, link, 20.0)
    assert st["OBJECT_DETECTED"]
    x, y = table.scene.objects[i].centre_xy_m
    link.move_to((x, y, z + 0.06), q, timeout_s=30)
    assert table.caught_up()              # the world, stepped in real time, lags on a loaded machine
    link.read_poses(10, 5.0)
    assert not link.grip_status["OBJECT_DETECTED"] and "lose_object" not in table.faults
    assert table.physics.object_pose(i)[0][2] < 0.03                  # it fell back to the table


def test_the_palm_landing_on_an_object_is_a_protective_stop(rig):
    from fusegrasp.links.errors import LinkIOError

    table, link = rig
    i, o = _cylinder(table)
    x, y = o.centre_xy_m
    q = (1.0, 0.0, 0.0, 0.0)
    link.wait_gripper(link.release(0.08), 5.0)
    link.move_to((x, y, o.spec.top_m + 0.05), q, timeout_s=30)
    with pytest.raises(LinkIOError, match="fault"):
        link.move_to((x, y, o.spec.top_m / 2 - 0.02), q, speed_m_s=0.05, timeout_s=30)   # the palm on its top
    assert any("protective stop" in e for _, e in table.events)
    assert math.isfinite(float(np.asarray(table.physics.object_pose(i)[0]).sum()))
