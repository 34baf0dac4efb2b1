"""``record(scan=True)`` / ``fusegrasp record --scan``: the recorder drives the arm through the raster,
every waypoint checked against the workspace before anything moves, and stops the arm when it ends early."""
import time

import can
import numpy as np
import pytest

from fusegrasp.config import default_config
from fusegrasp.links.arm import SimArm, WorkspaceError, open_arm, raster_waypoints
from fusegrasp.session import open_session
from fusegrasp.record import record


def _arm(channel, cfg):
    return SimArm(can.Bus(interface="virtual", channel=channel), cfg.workspace).start()


def test_the_raster_is_driven_and_the_recording_ends_with_it(tmp_path):
    cfg = default_config().replace(scan={"nx": 21, "passes": 2})
    sim = _arm("rec-scan", cfg)
    try:
        with open_arm("virtual:rec-scan", config=cfg) as arm:
            st = record(tmp_path / "s.mcap", cfg, arm=arm, scan=True)
    finally:
        sim.close()
    assert st.ended_by == "scan" and not st.error
    poses = open_session(tmp_path / "s.mcap").poses()
    for xyz, _ in raster_waypoints(cfg):                 # every waypoint reached, in the recording
        assert np.min(np.linalg.norm(poses["xyz_m"] - xyz, axis=1)) < 1e-4
    t, x = poses["arm_time_s"], poses["xyz_m"][:, 0]
    on_pass = np.abs(poses["xyz_m"][:, 1] - raster_waypoints(cfg)[1][0][1]) < 1e-5
    v = np.abs(np.diff(x[on_pass]) / np.diff(t[on_pass]))
    assert v.max() == pytest.approx(raster_waypoints(cfg)[1][1], rel=0.02)      # cruising at scan speed


def test_a_raster_outside_the_workspace_moves_nothing_and_writes_nothing(tmp_path):
    cfg = default_config().replace(scan={"nx": 21, "passes": 2}, workspace={"x_m": (-0.005, 0.005)})
    spy = can.Bus(interface="virtual", channel="rec-ws")
    with open_arm("virtual:rec-ws", config=cfg) as arm:
        with pytest.raises(WorkspaceError, match=r"raster waypoint 0 .* is below workspace.x_m minimum -0.005"):
            record(tmp_path / "s.mcap", cfg, arm=arm, scan=True)
    assert spy.recv(0.1) is None and not (tmp_path / "s.mcap").exists()
    wide = default_config().replace(scan={"nx": 21, "passes": 2})      # the arm link opened with the narrow limits
    with open_arm("virtual:rec-ws", config=cfg) as arm:
        with pytest.raises(WorkspaceError, match=r"raster waypoint 0 .* below workspace.x_m minimum -0.005"):
            record(tmp_path / "s.mcap", wide, arm=arm, scan=True)
        with pytest.raises(WorkspaceError, match="raster waypoint 0"):
            arm.run_raster(wide)
    assert spy.recv(0.1) is None and not (tmp_path / "s.mcap").exists()
    spy.shutdown()
    with pytest.raises(ValueError, match="needs the arm"):
        record(tmp_path / "s.mcap", cfg, scan=True)


def test_a_recording_that_ends_early_stops_the_arm(tmp_path):
    cfg = default_config()                                # the full raster: minutes
    sim = _arm("rec-stop", cfg)
    try:
        with open_arm("virtual:rec-stop", config=cfg) as arm:
            st = record(tmp_path / "s.mcap", cfg, arm=arm, scan=True, duration_s=0.6)
            assert st.ended_by == "duration"
            deadline = time.monotonic() + 1.0                        # the stop is on the bus: it lands in ms
            while sim.move is not None and time.monotonic() < deadline:
                time.sleep(0.01)
            assert sim.move is None                                  # the controller has the stop
            time.sleep(0.3)                                          # pose samples still in flight on a busy host
            a = arm.latest().xyz_m
            time.sleep(0.3)
            assert np.allclose(arm.latest().xyz_m, a, atol=1e-6)      # not moving any more
            assert not np.allclose(a, (0.0, 0.0, 0.4), atol=1e-3)     # it had moved
    finally:
        sim.close()


def test_an_arm_that_refuses_a_move_ends_the_recording_with_the_error(tmp_path):
    from fusegrasp.links.errors import LinkIOError

    cfg = default_config().replace(scan={"nx": 21, "passes": 2})
    narrow = cfg.replace(workspace={"y_m": (-0.005, 0.35)}).workspace   # the controller's own, narrower limits
    sim = SimArm(can.Bus(interface="virtual", channel="rec-refuse"), narrow).start()
    try:
        with open_arm("virtual:rec-refuse", config=cfg) as arm:
            with pytest.raises(LinkIOError, match="rejected command .*outside_workspace"):
                record(tmp_path / "s.mcap", cfg, arm=arm, scan=True)
            assert sim.move is None                                  # it never moved: the first move was refused
    finally:
        sim.close()
    s = open_session(tmp_path / "s.mcap")                             # the file is closed and readable
    stats = s.json("/record/stats")
    assert stats["ended_by"] == "error" and "arm raster: LinkIOError" in stats["error"]
    assert len(s.poses()) >= 1                                       # what came before the refusal is kept


def test_a_recording_that_ends_early_stops_an_arm_that_starts_outside_the_workspace(tmp_path):
    # x = 0.6 m is beyond workspace.x_m: the raster's first move brings the arm in, and the recording
    # ends while it is still outside; the stop must go out all the same
    cfg = default_config()
    sim = SimArm(can.Bus(interface="virtual", channel="rec-out"), cfg.workspace, start_xyz=(0.6, 0.0, 0.4)).start()
    try:
        with open_arm("virtual:rec-out", config=cfg) as arm:
            st = record(tmp_path / "s.mcap", cfg, arm=arm, scan=True, duration_s=0.5)
            assert st.ended_by == "duration" and st.error == ""
            deadline = time.monotonic() + 1.0
            while sim.move is not None and time.monotonic() < deadline:
                time.sleep(0.01)
            assert sim.move is None and sim.pos[0] > cfg.workspace.x_m[1]   # stopped, still outside
            a = sim.pos.copy()
            time.sleep(0.3)
            assert sim.move is None and np.allclose(sim.pos, a)              # and no further motion
            assert not np.allclose(a, (0.6, 0.0, 0.4), atol=1e-3)            # it had moved
    finally:
        sim.close()


def test_a_stop_that_fails_is_reported_in_the_session(tmp_path, monkeypatch):
    from fusegrasp.links.errors import LinkIOError

    cfg = default_config()
    sim = _arm("rec-stopfail", cfg)
    try:
        with open_arm("virtual:rec-stopfail", config=cfg) as arm:
            def broken_stop():
                raise LinkIOError("CAN send failed (bus-off)")
            monkeypatch.setattr(arm, "stop", broken_stop)
            st = record(tmp_path / "s.mcap", cfg, arm=arm, scan=True, duration_s=0.3)
            monkeypatch.undo()
            arm.stop()
    finally:
        sim.close()
    assert st.ended_by == "duration" and "could not stop the arm" in st.error and "bus-off" in st.error
    stats = open_session(tmp_path / "s.mcap").json("/record/stats")
    assert "could not stop the arm" in stats["error"] and len(open_session(tmp_path / "s.mcap").poses()) >= 1
