"""Arm commands against bad input and unknown state: a stop always goes out and stops the arm; a move is
checked and encoded whole before any frame is sent; speed 0 and non-finite values are refused."""
import math
import time

import can
import numpy as np
import pytest

from fusegrasp.config import default_config
from fusegrasp.links.arm import ArmLink, PoseSample, SimArm, WorkspaceError, open_arm
from fusegrasp.links.arm.codec import CMD_EXEC, CMD_ORIENT, CMD_TARGET

CMD_IDS = (CMD_TARGET, CMD_ORIENT, CMD_EXEC)


def _commands(spy) -> list:
    """The command frames the spy has seen so far (the virtual bus delivers synchronously)."""
    out = []
    while (m := spy.recv(0)) is not None:
        if m.arbitration_id in CMD_IDS:
            out.append(m)
    return out


def _settled(sim, wait_s: float = 0.3) -> bool:
    """The simulated arm holds still: no move under way, and its position the same ``wait_s`` later."""
    a = sim._position(time.monotonic())[0].copy()
    time.sleep(wait_s)
    return sim.move is None and np.allclose(sim._position(time.monotonic())[0], a, atol=1e-9)


@pytest.mark.parametrize("case", ["inside", "outside", "unknown", "nan"])
def test_a_stop_goes_out_and_stops_the_arm_whatever_its_pose(case, monkeypatch):
    cfg = default_config()
    start = (0.6, 0.0, 0.4) if case == "outside" else (0.0, 0.0, 0.4)    # x = 0.6 m: beyond workspace.x_m
    ch = f"arm-stop-{case}"
    sim = SimArm(can.Bus(interface="virtual", channel=ch), cfg.workspace, start_xyz=start).start()
    try:
        with open_arm(f"virtual:{ch}", config=cfg, stall_timeout_s=0.3) as arm:
            arm.read_poses(5, 2.0)
            if case == "unknown":
                sim.paused_until = math.inf          # the pose stream stops: the link knows no current pose
            if case == "nan":
                nan = PoseSample(0, 0.0, time.monotonic(), (math.nan,) * 3, (1.0, 0.0, 0.0, 0.0))
                monkeypatch.setattr(arm, "latest", lambda *a, **k: nan)
            arm.send_move((0.3, 0.0, 0.4), speed_m_s=0.05, accel_m_s2=1.0)
            deadline = time.monotonic() + 1.0
            while sim.move is None and time.monotonic() < deadline:
                time.sleep(0.01)
            assert sim.move is not None                                   # it is moving
            time.sleep(0.1)
            arm.stop()
            deadline = time.monotonic() + 1.0
            while sim.move is not None and time.monotonic() < deadline:
                time.sleep(0.01)
            assert _settled(sim)                                          # stopped, and no further motion
            assert not np.allclose(sim.pos, start, atol=1e-3)             # after having moved
    finally:
        sim.close()


def test_a_move_the_dbc_cannot_carry_is_refused_with_nothing_sent():
    # limits beyond the DBC's SPEED (≤ 0.65535 m/s) and ACCEL (≤ 6.5535 m/s²) fields: the target check
    # passes, the execute frame cannot be encoded, and the target frame must not go out alone
    cfg = default_config().replace(workspace={"max_speed_m_s": 1.0, "max_accel_m_s2": 10.0})
    spy = can.Bus(interface="virtual", channel="arm-whole")
    with open_arm("virtual:arm-whole", config=cfg) as arm:
        for speed, accel, field in ((0.8, 1.0, "SPEED"), (0.1, 7.0, "ACCEL")):
            with pytest.raises(WorkspaceError, match=f"ARM_CMD_EXEC.*{field}.*nothing was sent"):
                arm.send_move((0.0, 0.0, 0.4), speed_m_s=speed, accel_m_s2=accel)
            assert _commands(spy) == []
        s = arm.send_move((0.0, 0.0, 0.4), speed_m_s=0.5, accel_m_s2=5.0)      # in range: both frames
        assert [(m.arbitration_id, m.data[0]) for m in _commands(spy)] == [(CMD_TARGET, s), (CMD_ORIENT, s), (CMD_EXEC, s)]
    spy.shutdown()


BAD = [
    ({"speed_m_s": 0}, r"speed 0.0 m/s is outside \(0,"),
    ({"speed_m_s": 0.0, "accel_m_s2": 0.5}, "speed 0.0"),
    ({"accel_m_s2": 0}, "acceleration 0.0"),
    ({"speed_m_s": math.nan}, "speed nan is not finite"),
    ({"speed_m_s": math.inf}, "speed inf is not finite"),
    ({"accel_m_s2": -math.inf}, "acceleration -inf is not finite"),
    ({"speed_m_s": "fast"}, "speed 'fast' is not a number"),
    ({"xyz": (0.0, math.nan, 0.4)}, "not a finite"),
    ({"xyz": (0.0, 0.0, math.inf)}, "not a finite"),
    ({"xyz": "abc"}, "not an \\(x, y, z\\) position"),
    ({"xyz": 0.3}, "not an \\(x, y, z\\) position"),
    ({"xyz": (0.1, 0.0)}, "not a finite"),
]


def test_speed_zero_and_non_finite_values_are_refused_before_anything_is_sent():
    cfg = default_config()
    sim = SimArm(can.Bus(interface="virtual", channel="arm-bad"), cfg.workspace).start()
    spy = can.Bus(interface="virtual", channel="arm-bad")
    try:
        with open_arm("virtual:arm-bad", config=cfg) as arm:
            arm.read_poses(5, 2.0)
            for kw, msg in BAD:
                kw = dict(kw)
                xyz = kw.pop("xyz", (0.05, 0.0, 0.4))
                with pytest.raises(WorkspaceError, match=msg):
                    arm.move_to(xyz, timeout_s=1.0, **kw)
                with pytest.raises(WorkspaceError, match=msg):
                    arm.send_move(xyz, **({"speed_m_s": 0.1, "accel_m_s2": 1.0} | kw))
                assert _commands(spy) == [], kw
            assert sim.move is None and np.allclose(sim.pos, (0.0, 0.0, 0.4))
    finally:
        spy.shutdown()
        sim.close()


def test_a_nan_workspace_limit_refuses_every_target():
    nan = math.nan
    spy = can.Bus(interface="virtual", channel="arm-nanws")
    for ws, msg in (({"x_m": (nan, 0.35)}, "below workspace.x_m minimum nan"),
                    ({"z_m": (0.05, nan)}, "above workspace.z_m maximum nan"),
                    ({"max_speed_m_s": nan}, "max_speed_m_s = nan"),
                    ({"max_accel_m_s2": nan}, "max_accel_m_s2 = nan")):
        cfg = default_config().replace(workspace=ws)
        arm = ArmLink(can.Bus(interface="virtual", channel="arm-nanws"), workspace=cfg.workspace)
        try:
            with pytest.raises(WorkspaceError, match=msg):
                arm.send_move((0.0, 0.0, 0.4), speed_m_s=0.1, accel_m_s2=0.5)
        finally:
            arm.close()
        assert _commands(spy) == []
    spy.shutdown()


def test_a_wait_with_a_non_finite_timeout_or_a_non_finite_pose_ends():
    """A NaN deadline never passes: a NaN timeout is refused before anything is sent, and a reported pose
    that is not a number still gives the wait a finite deadline (here: no arm answers, so it times out)."""
    import threading

    from fusegrasp.links.errors import LinkTimeout

    cfg = default_config().replace(workspace={"x_m": (-0.01, 0.01), "y_m": (-0.01, 0.01), "z_m": (0.39, 0.41),
                                              "max_accel_m_s2": 5.0})
    spy = can.Bus(interface="virtual", channel="arm-nantime")
    arm = ArmLink(can.Bus(interface="virtual", channel="arm-nantime"), workspace=cfg.workspace)
    nan = PoseSample(0, 0.0, time.monotonic(), (math.nan,) * 3, (1.0, 0.0, 0.0, 0.0))
    arm.latest = lambda *a, **k: nan
    out = {}

    def run(call):
        out.clear()
        try:
            call()
        except Exception as exc:          # noqa: BLE001 — what it raised is asserted below
            out["exc"] = exc

    try:
        for call, sends in ((lambda: arm.move_to((0.0, 0.0, 0.4), timeout_s=math.nan), 0),
                            (lambda: arm.move_to((0.0, 0.0, 0.4), timeout_s=-1.0), 0),
                            (lambda: arm.wait_gripper(1, timeout_s=math.inf), 0),
                            (lambda: arm.wait_done(1, timeout_s="soon"), 0),
                            (lambda: arm.move_to((0.0, 0.0, 0.4), speed_m_s=0.25), 3)):
            t = threading.Thread(target=run, args=(call,), daemon=True)
            t0 = time.monotonic()
            t.start()
            t.join(6.0)
            assert not t.is_alive(), "the wait never ended"
            if sends:
                assert isinstance(out["exc"], LinkTimeout) and time.monotonic() - t0 < 5.0
            else:
                assert isinstance(out["exc"], WorkspaceError) and "timeout" in str(out["exc"])
            assert len(_commands(spy)) == sends
    finally:
        arm.close()
        spy.shutdown()
