"""Arm CAN codec, workspace checks, simulated arm; camera V4L2 logic with a fake capture; radar link basics."""
import time

import numpy as np
import pytest

from fusegrasp.config import default_config
from fusegrasp.links.camera.v4l2 import V4L2Backend
from fusegrasp.links.errors import DeviceNotFound, LinkTimeout


def test_pose_codec_resolution_and_unwrap():
    from fusegrasp.links.arm.codec import PoseAssembler, encode_pose, quantisation

    q = quantisation()
    assert q["position_m"] <= 10e-6 and q["lever_0p4m_m"] <= 10e-6
    rng = np.random.default_rng(0)
    asm = PoseAssembler()
    out = []
    for k in range(600):                      # crosses the 8-bit SEQ wrap twice
        xyz = rng.uniform(-0.35, 0.35, 3)
        quat = rng.normal(size=4)
        quat[0] = abs(quat[0]) + np.linalg.norm(quat[1:])      # w >= 0.5 after normalising (≤ 120° from home)
        t = 4294.9 + k * 1e-3                 # crosses the 32-bit µs arm-time wrap
        if k == 300:
            continue                          # one sample lost
        for arb, data in encode_pose(k, t, xyz, quat):
            s = asm.feed(arb, data, 0.0)
        out.append((k, xyz, quat / np.linalg.norm(quat) * np.sign(quat[0]), s))
    assert asm.missing == 1 and asm.samples == 599
    for k, xyz, q4, s in out:
        assert np.max(np.abs(np.subtract(s.xyz_m, xyz))) <= 0.5e-6 + 1e-12
        angle = 2 * np.arccos(min(1.0, abs(float(np.dot(s.quat_wxyz, q4)))))
        assert angle * 0.4 < 10e-6             # ≤ 10 µm at 0.4 m from the flange
    assert out[-1][3].seq == 599 and out[-1][3].arm_time_s == pytest.approx(4294.9 + 0.599, abs=2e-6)


def test_bus_load_numbers():
    from fusegrasp.links.arm import bus_load

    b = bus_load()       # 1 kHz poses (3 frames), arm and gripper status at 100 Hz, commands at 100 Hz each
    assert b["frames_per_s"] == 3000 + 100 + 100 + 300 + 100
    assert b["load_min"] == pytest.approx(3600 * 111 / 1e6) and b["load_max"] == pytest.approx(3600 * 135 / 1e6)
    assert b["load_max"] < 0.5                                   # fits classic CAN at 1 Mbit/s
    assert bus_load(500_000)["load_max"] > 0.9                   # and would not at 500 kbit/s


def test_workspace_checks_before_sending():
    import can

    from fusegrasp.links.arm import WorkspaceError, check_target, open_arm, raster_waypoints

    cfg = default_config()
    ws = cfg.workspace
    with pytest.raises(WorkspaceError, match=r"y = 0.3600 m is above workspace.y_m maximum 0.35"):
        check_target((0.1, 0.36, 0.4), ws, label="raster waypoint 3")
    with pytest.raises(WorkspaceError, match="speed 0.5 m/s"):
        check_target((0, 0, 0.4), ws, speed_m_s=0.5)
    for xyz, v in raster_waypoints(cfg):
        check_target(xyz, ws, speed_m_s=v)
    spy = can.Bus(interface="virtual", channel="ws-test")
    with open_arm("virtual:ws-test", config=cfg) as arm:
        with pytest.raises(WorkspaceError, match="z = 0.0100 m is below"):
            arm.send_move((0, 0, 0.01), speed_m_s=0.1, accel_m_s2=0.5)
        with pytest.raises(WorkspaceError):
            arm.run_raster(cfg, waypoints=[((0, 0, 0.4), 0.1), ((0, 0.5, 0.4), 0.1)])
    assert spy.recv(0.1) is None              # nothing was sent
    spy.shutdown()


def test_sim_arm_moves_within_limits_and_streams():
    import can

    from fusegrasp.links.arm import SimArm, open_arm

    cfg = default_config()
    sim = SimArm(can.Bus(interface="virtual", channel="sim-test"), cfg.workspace).start()
    try:
        with open_arm("virtual:sim-test", config=cfg) as arm:
            arm.read_poses(50, 2)
            t = time.monotonic()
            arm.move_to((0.03, 0.0, 0.4), speed_m_s=0.1, accel_m_s2=1.0)
            dt = time.monotonic() - t
            assert dt > 0.3 * 0.9                 # 3 cm at 0.1 m/s with 0.1 s ramps: 0.4 s
            assert np.allclose(arm.latest().xyz_m, (0.03, 0, 0.4), atol=2e-6)
            p = list(arm.poses)
            v = np.linalg.norm(np.diff([q.xyz_m for q in p], axis=0), axis=1) / np.diff([q.arm_time_s for q in p])
            assert v.max() < 0.1 * 1.01
            assert arm.stats["missing"] < 0.05 * arm.stats["samples"]
    finally:
        sim.close()


def test_arm_missing_interface_is_a_clear_error():
    from fusegrasp.links.arm import open_arm

    with pytest.raises(DeviceNotFound, match="not available|interface"):
        open_arm("nosuchcan:x")


class FakeCap:
    def __init__(self, frames):
        self.frames, self.props = list(frames), {}

    def isOpened(self):
        return True

    def set(self, k, v):
        self.props[k] = v

    def get(self, k):
        import cv2

        # the V4L2 buffer time of the frame last read (0 before the first, as OpenCV answers)
        return self.buffer_ms.pop(0) if k == cv2.CAP_PROP_POS_MSEC and getattr(self, "buffer_ms", None) else 0.0

    def read(self):
        return (True, self.frames.pop(0)) if self.frames else (False, None)

    def release(self):
        pass


def test_v4l2_backend_reads_z16_and_times_out(tmp_path):
    from fusegrasp.links import camera as rs

    d = rs.default_intrinsics(8, 4)
    rs.save_intrinsics(tmp_path / "i.json", d, d)
    depth = (np.arange(32, dtype="<u2").reshape(4, 8) + 400)
    # OpenCV with CONVERT_RGB off hands the raw buffer back as bytes
    cap = FakeCap([depth.view(np.uint8).reshape(1, -1)])
    from urllib.parse import parse_qs, urlparse

    u = urlparse(f"v4l2:///dev/video2?intrinsics={tmp_path / 'i.json'}")
    b = V4L2Backend(u, parse_qs(u.query), {rs.stream.depth: (8, 4, rs.format.z16, 30)}, videocapture=lambda p: cap)
    got = b.read(0.2)[rs.stream.depth][0]
    assert np.array_equal(got, depth)
    with pytest.raises(LinkTimeout, match="depth node /dev/video2: no frame"):
        b.read(0.1)
    with pytest.raises(DeviceNotFound, match="intrinsics file"):
        rs.load_intrinsics(tmp_path / "missing.json")


def test_v4l2_frames_carry_the_buffer_time_else_the_receive_time(tmp_path):
    import time
    from urllib.parse import parse_qs, urlparse

    from fusegrasp.links import camera as rs

    d = rs.default_intrinsics(8, 4)
    rs.save_intrinsics(tmp_path / "i.json", d, d)
    frame = np.zeros((4, 8), "<u2").view(np.uint8).reshape(1, -1)
    cap = FakeCap([frame, frame])
    cap.buffer_ms = [123456.5]             # the first frame has a driver time, the second none (0)
    u = urlparse(f"v4l2:///dev/video2?intrinsics={tmp_path / 'i.json'}")
    p = rs.pipeline()
    p.b = V4L2Backend(u, parse_qs(u.query), {rs.stream.depth: (8, 4, rs.format.z16, 30)}, videocapture=lambda _: cap)
    before = time.monotonic()
    f1 = p.wait_for_frames().get_depth_frame()
    assert f1.get_timestamp() == 123456.5                                    # the driver's time
    assert before <= f1.host_time_s <= time.monotonic()                      # the receive time kept beside it
    before = time.monotonic()
    f2 = p.wait_for_frames().get_depth_frame()
    assert before * 1e3 <= f2.get_timestamp() <= time.monotonic() * 1e3     # no driver time: the receive time
    assert f2.get_timestamp() == pytest.approx(f2.host_time_s * 1e3)


def test_camera_pipeline_sim_align_and_errors():
    from fusegrasp.links import camera as rs

    c = rs.config()
    c.enable_device("sim://?distance=0.5")
    c.enable_stream(rs.stream.depth, 32, 24, rs.format.z16, 30)
    c.enable_stream(rs.stream.color, 32, 24, rs.format.rgb8, 30)
    p = rs.pipeline()
    prof = p.start(c)
    assert prof.get_device().first_depth_sensor().get_depth_scale() == 0.001
    fs = p.wait_for_frames()
    al = rs.align(rs.stream.color)
    al.intr = p.b.intr
    d = np.asanyarray(al.process(fs).get_depth_frame().get_data())
    assert d.shape == (24, 32) and np.all(d[d > 0] == 500)
    p.stop()
    c2 = rs.config()
    c2.enable_device("gige://cam")
    with pytest.raises(ValueError, match="valid: v4l2://"):
        rs.pipeline().start(c2)


def test_radar_open_errors_and_split_frames():
    from fusegrasp.links.radar import open_radar, split_frames
    from fusegrasp.wire import FrameDecoder, encode_frame

    with pytest.raises(DeviceNotFound, match="does not exist"):
        open_radar("/dev/ttyNOPE0", "/dev/ttyNOPE1")
    with pytest.raises(ValueError, match="data port"):
        open_radar("loop://")
    w = [encode_frame(i, 1000 * i, 200_000_000, [0, 100], 4, np.ones((8, 3)) * (i + 1)) for i in range(3)]
    stream = b"junk" + w[0] + w[1][:50] + w[1] + b"\x00" * 7 + w[2]
    dec = FrameDecoder()
    frames = dec.feed(stream)
    consumed = len(stream) - dec.pending_bytes
    assert split_frames(stream[:consumed], frames) == [w[0], w[1], w[2]]


def test_camera_replay_streams_a_session_frame_by_frame(tmp_path):
    from fusegrasp.config import default_config
    from fusegrasp.links import camera as rs
    from fusegrasp.links.errors import LinkTimeout
    from fusegrasp.session import TOPIC_COLOR, TOPIC_DEPTH, TOPIC_INTRINSICS, SessionWriter

    intr = {"width": 32, "height": 24, "fx": 30.0, "fy": 30.0, "ppx": 16.0, "ppy": 12.0}
    path = tmp_path / "cam.mcap"
    with SessionWriter(path, config=default_config()) as w:
        w.write_json(TOPIC_INTRINSICS, {"depth": intr, "color": intr, "depth_scale": 0.001,
                                        "depth_to_color": {"rotation": [1, 0, 0, 0, 1, 0, 0, 0, 1],
                                                           "translation": [0, 0, 0]}})
        for i in range(3):
            w.write_image(TOPIC_DEPTH, np.full((24, 32), 400 + i, np.uint16), b"Z16 ", i, 1.0 + i / 30, 1.0)
            w.write_image(TOPIC_COLOR, np.full((24, 32, 3), 10 * i, np.uint8), b"BGR8", i, 1.0 + i / 30, 1.0)
    c = rs.config()
    c.enable_device(f"replay://{path}?realtime=0")
    p = rs.pipeline()
    p.start(c)
    for i in range(3):                                   # each frame in order, pixels read as it is replayed
        fs = p.wait_for_frames()
        assert np.all(np.asanyarray(fs.get_depth_frame().get_data()) == 400 + i)
        assert np.all(np.asanyarray(fs.get_color_frame().get_data()) == 10 * i)
    with pytest.raises(LinkTimeout, match="end of recording after 3 frames"):
        p.wait_for_frames()
    p.stop()
