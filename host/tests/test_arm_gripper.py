"""The DBC at the limits of every signal; the tool's orientation and the gripper's limits checked before
anything is sent; the simulated arm turning and the simulated gripper's dynamics; stops in every state."""
import math
import time

import can
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fusegrasp.config import ConfigError, config_from_dict, default_config
from fusegrasp.links.arm import SimArm, SimGripper, WorkspaceError, load_dbc, open_arm, tilt_yaw_deg
from fusegrasp.links.arm.codec import PoseAssembler, encode_pose


def quat(yaw_deg=0.0, tilt_deg=0.0):
    """(w, x, y, z) of a yaw about the vertical after a tilt about x."""
    x, y, z, w = Rotation.from_euler("zx", [yaw_deg, tilt_deg], degrees=True).as_quat()
    return (w, x, y, z)


@pytest.mark.parametrize("name", [m.name for m in load_dbc().messages])
def test_every_signal_round_trips_at_the_limits_the_dbc_declares(name):
    msg = load_dbc().get_message_by_name(name)
    for end in ("minimum", "maximum"):
        for sig in msg.signals:                      # each signal at its limit, the others at theirs too
            values = {s.name: getattr(s, end) for s in msg.signals}
            back = msg.decode(msg.encode(values), decode_choices=False)
            assert back[sig.name] == pytest.approx(values[sig.name], abs=sig.scale / 2), (name, sig.name, end)


def test_a_half_turn_quaternion_round_trips_through_the_pose_stream():
    asm = PoseAssembler()
    for arb, data in encode_pose(0, 1.0, (0.0, 0.0, 0.4), (0.0, 1.0, 0.0, 0.0)):   # x = +1: the field's overflow
        s = asm.feed(arb, data, 0.0)
    assert s.quat_wxyz[1] == pytest.approx(1.0, abs=1e-5)


def test_tilt_and_yaw_of_a_quaternion():
    for yaw, tilt in ((0, 0), (30, 0), (-75, 20), (89, 29.9)):
        assert tilt_yaw_deg(quat(yaw, tilt)) == pytest.approx((tilt, yaw), abs=1e-9)


def _commands(spy):
    out = []
    while (m := spy.recv(0)) is not None:
        out.append(m)
    return out


def test_out_of_limit_orientation_width_force_and_speed_are_refused_with_nothing_sent():
    cfg = default_config()
    spy = can.Bus(interface="virtual", channel="grip-limits")
    with open_arm("virtual:grip-limits", config=cfg) as arm:
        for q, msg in ((quat(0, 31), "tilt 31.00° from the vertical is above workspace.max_tilt_deg 30"),
                       (quat(95, 0), r"yaw 95.00° is outside workspace.yaw_deg \[-90.0, 90.0\]"),
                       (quat(-91, 10), "yaw -91.00°"),
                       ((0.3, 0.0, 0.0, 0.95), "not a unit quaternion"),
                       ((1.0, math.nan, 0.0, 0.0), "not a finite"),
                       ((1.0, 0.0, 0.0), "not a finite"),
                       ("up", "not a finite|not a \\(w, x, y, z\\)")):
            with pytest.raises(WorkspaceError, match=msg):
                arm.send_move((0.0, 0.0, 0.4), q, speed_m_s=0.1, accel_m_s2=1.0)
        wide = cfg.replace(workspace={"max_tilt_deg": 90.0, "yaw_deg": (-180.0, 180.0)}).workspace
        arm.workspace = wide
        with pytest.raises(WorkspaceError, match="beyond the 120° the DBC's quaternion encodes"):
            arm.send_move((0.0, 0.0, 0.4), quat(170, 0), speed_m_s=0.1, accel_m_s2=1.0)
        for call, msg in ((lambda: arm.grasp(0.09, force_n=20), r"width 0.09 m is outside gripper.opening_m"),
                          (lambda: arm.grasp(-0.001, force_n=20), "width -0.001 m"),
                          (lambda: arm.grasp(0.02, force_n=150), r"force 150.0 N is outside gripper.force_n \[5.0, 100.0\]"),
                          (lambda: arm.grasp(0.02, force_n=0), "force 0.0 N"),
                          (lambda: arm.grasp(0.02, force_n=math.nan), "force nan is not finite"),
                          (lambda: arm.grasp(0.02, force_n=20, speed_m_s=0.2), "speed 0.2 m/s is outside gripper.speed_m_s"),
                          (lambda: arm.grasp(0.02, force_n=20, speed_m_s=0), "speed 0.0 m/s"),
                          (lambda: arm.grip_move(math.inf), "width inf is not finite"),
                          (lambda: arm.release("wide"), "width 'wide' is not a number")):
            with pytest.raises(WorkspaceError, match=msg):
                call()
        assert _commands(spy) == []
    spy.shutdown()


def test_orientation_and_gripper_limits_are_validated_in_the_config():
    for section, values, key in (("workspace", {"max_tilt_deg": math.nan}, "workspace.max_tilt_deg"),
                                 ("workspace", {"max_tilt_deg": 120.0}, "workspace.max_tilt_deg"),
                                 ("workspace", {"yaw_deg": [90.0, -90.0]}, "workspace.yaw_deg"),
                                 ("workspace", {"yaw_deg": [-200.0, 0.0]}, "workspace.yaw_deg"),
                                 ("gripper", {"opening_m": [0.0, math.inf]}, "gripper.opening_m"),
                                 ("gripper", {"opening_m": [-0.01, 0.08]}, "gripper.opening_m"),
                                 ("gripper", {"force_n": [0.0, 50.0]}, "gripper.force_n"),
                                 ("gripper", {"force_n": [5.0, 700.0]}, "gripper.force_n"),
                                 ("gripper", {"speed_m_s": [0.1, 0.05]}, "gripper.speed_m_s"),
                                 ("gripper", {"speed_m_s": [math.nan, 0.1]}, "gripper.speed_m_s")):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            config_from_dict({section: values})


@pytest.fixture
def rig(request):
    """A simulated arm and gripper (a 50 mm object between the jaws) and the link, on one virtual bus."""
    cfg = default_config()
    ch = f"rig-{request.node.name}"
    sim = SimArm(can.Bus(interface="virtual", channel=ch), cfg.workspace).start()
    grip = SimGripper(can.Bus(interface="virtual", channel=ch), cfg.gripper, object_width_m=0.05).start()
    arm = open_arm(f"virtual:{ch}", config=cfg)
    arm.read_poses(5, 2.0)
    yield arm, sim, grip
    arm.close()
    grip.close()
    sim.close()


def test_the_simulated_arm_turns_to_the_commanded_orientation_within_its_rate_limit(rig):
    arm, sim, _ = rig
    q = quat(60, 20)
    t = time.monotonic()
    arm.move_to((0.0, 0.0, 0.4), q, speed_m_s=0.2, accel_m_s2=1.0)   # a turn on the spot
    dt = time.monotonic() - t
    angle = Rotation.from_quat([q[1], q[2], q[3], q[0]]).magnitude()
    assert dt > 0.9 * angle / sim.max_turn_rate                        # not faster than the rate limit
    got = arm.latest().quat_wxyz
    assert abs(float(np.dot(got, q))) == pytest.approx(1.0, abs=1e-8)   # there, to the encoding's resolution
    assert tilt_yaw_deg(got) == pytest.approx((20, 60), abs=1e-3)


def test_a_grasp_closes_at_the_commanded_speed_holds_the_force_and_notices_a_lost_object(rig):
    arm, _, grip = rig
    t = time.monotonic()
    st = arm.wait_gripper(arm.grasp(0.02, force_n=30.0, speed_m_s=0.1))
    assert time.monotonic() - t > 0.9 * (0.085 - 0.05) / 0.1                # 35 mm at 0.1 m/s: 0.35 s
    assert st["OBJECT_DETECTED"] == 1 and st["STATE"] == 2 and abs(st["WIDTH"] - 0.05) < 0.002
    time.sleep(0.15)                                                         # the force loop settles (τ 20 ms)
    st = dict(arm.grip_status)
    assert st["FORCE"] == pytest.approx(30.0, abs=0.5) and st["WIDTH"] == pytest.approx(0.05 - 30 / 20_000, abs=2e-5)
    grip.lose_object()
    deadline = time.monotonic() + 1.0
    while not arm.grip_status["OBJECT_LOST"] and time.monotonic() < deadline:
        time.sleep(0.01)
    st = dict(arm.grip_status)
    assert st["OBJECT_LOST"] == 1 and st["OBJECT_DETECTED"] == 0 and st["WIDTH"] < 0.05 - 0.002
    st = arm.wait_gripper(arm.release())
    assert st["WIDTH"] == pytest.approx(0.085, abs=1e-5) and st["FORCE"] == 0 and not st["OBJECT_LOST"]


def test_the_gripper_controller_refuses_what_its_own_limits_forbid(rig):
    arm, _, grip = rig
    grip.limits = default_config().replace(gripper={"force_n": (5.0, 20.0)}).gripper    # its own, narrower limit
    from fusegrasp.links.errors import LinkIOError
    with pytest.raises(LinkIOError, match="rejected command .*force_limit"):
        arm.wait_gripper(arm.grasp(0.02, force_n=30.0))
    assert grip.width == 0.085


@pytest.mark.parametrize("when", ["closing", "holding", "idle"])
def test_a_stop_stops_arm_and_gripper_in_every_state_and_the_gripper_holds_what_it_holds(rig, when):
    arm, sim, grip = rig
    arm.send_move((0.1, 0.0, 0.4), quat(30, 10), speed_m_s=0.05, accel_m_s2=1.0)
    s = arm.grasp(0.02, force_n=40.0, speed_m_s=0.05)
    if when == "holding":
        arm.wait_gripper(s)
        time.sleep(0.25)                               # the force loop settles (τ 20 ms): the squeeze is done
    elif when == "idle":
        arm.wait_gripper(arm.release(speed_m_s=0.05))
        arm.stop()
    else:
        time.sleep(0.15)
    arm.stop()
    deadline = time.monotonic() + 1.0                  # each controller acts on its stop on its own thread
    while (sim.ack, grip.ack) != (arm._cmd_seq, arm._grip_seq) and time.monotonic() < deadline:
        time.sleep(0.005)
    assert sim.move is None
    w, f, p, q = grip.width, grip.force, sim.pos.copy(), sim.quat
    time.sleep(0.2)
    assert sim.move is None and np.allclose(sim.pos, p) and sim.quat == q      # the arm does not move on
    assert grip.width == pytest.approx(w, abs=1e-6)                              # nor do the jaws
    if when == "holding":
        assert grip.detected and f == pytest.approx(40.0, abs=1.0) and grip.force == pytest.approx(40.0, abs=1.0)
    if when == "closing":
        assert 0.05 < w < 0.085 and not grip.detected


def test_a_move_holds_its_orientation_exactly_and_ends_exactly_on_the_commanded_one():
    from fusegrasp.links.arm.sim import TrapezoidMove

    rng = np.random.default_rng(1)
    for _ in range(50):
        q0, q1 = (tuple(float(v) for v in q / np.linalg.norm(q)) for q in rng.normal(size=(2, 4)))
        still = TrapezoidMove((0, 0, 0.4), (0.1, 0, 0.4), 0.2, 1.0, 0.0, q0, q0)       # a move without a turn
        assert all(still.orientation(t) == q0 for t in (0.0, 0.2, 0.4, still.T, still.T + 1.0))
        turn = TrapezoidMove((0, 0, 0.4), (0.1, 0, 0.4), 0.2, 1.0, 0.0, q0, q1)
        assert turn.orientation(turn.T) == q1 and turn.orientation(turn.T + 1.0) == q1   # no rounding, no sign flip
        mid = turn.orientation(turn.T / 2)
        assert abs(float(np.dot(mid, q0))) < 1.0 and abs(float(np.dot(mid, q1))) < 1.0   # under way in between


def test_the_bus_load_in_the_docs_is_what_the_command_prints(capsys):
    import re
    from pathlib import Path

    from fusegrasp.links.arm import print_bus_load

    print_bus_load()
    printed = dict(re.findall(r"^([\d.]+) Mbit/s classic CAN: .*?: ([\d.]+ % \(no stuffing\) to [\d.]+ %)",
                              capsys.readouterr().out, re.M))
    doc = " ".join((Path(__file__).parents[2] / "docs" / "can-arm.md").read_text().split())
    lo, hi = printed["1"].replace(" % (no stuffing) to ", " ").rstrip(" %").split()
    assert f"**{lo} % (no stuffing) to {hi} % (worst case) of 1 Mbit/s**" in doc
    lo5, hi5 = printed["0.5"].replace(" % (no stuffing) to ", " ").rstrip(" %").split()
    assert f"At 500 kbit/s it would be {lo5}–{hi5} %" in doc


def test_the_simulated_controllers_survive_a_bad_frame_and_refuse_an_unknown_gripper_mode(rig):
    from fusegrasp.links.arm.codec import CMD_TARGET, GRIP_CMD
    from fusegrasp.links.errors import LinkIOError

    arm, sim, grip = rig
    raw = can.Bus(interface="virtual", channel=arm.name.split(":", 1)[1])
    try:
        for arb in (CMD_TARGET, GRIP_CMD):
            raw.send(can.Message(arbitration_id=arb, data=b"\x01\x02", is_extended_id=False))   # 2 of 8 bytes
        bad = load_dbc().get_message_by_name("GRIP_CMD").encode({"CMD_SEQ": 9, "MODE": 7, "WIDTH": 0.02,
                                                                 "SPEED": 0.05, "FORCE": 20.0}, strict=False)
        raw.send(can.Message(arbitration_id=GRIP_CMD, data=bad, is_extended_id=False))
        with pytest.raises(LinkIOError, match="rejected command 9: bad_mode"):
            arm.wait_gripper(9, timeout_s=1.0)
        deadline = time.monotonic() + 1.0
        while sim.bad_frames == 0 and time.monotonic() < deadline:        # the arm's listener runs on its own
            time.sleep(0.01)
        assert grip.width == 0.085 and sim.bad_frames == 1 and grip.bad_frames == 1
        arm.send_move((0.1, 0.0, 0.4), speed_m_s=0.05, accel_m_s2=1.0)          # the controllers still listen
        arm.wait_gripper(arm.grasp(0.02, force_n=20.0))
        arm.stop()
        deadline = time.monotonic() + 1.0
        while sim.move is not None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert sim.move is None and 0.0 < sim.pos[0] < 0.1 and grip.detected
    finally:
        raw.shutdown()
