"""A simulated grasp (approach with a yaw, close with a force, lift, release) recorded through the link code:
its bus log decodes with the DBC into every message and signal, and the plot of it is drawn."""
import pytest

from fusegrasp.links.arm import load_dbc, tilt_yaw_deg
from fusegrasp.session import open_session
from fusegrasp_sim.sim_grasp import decode_bus_log, plot_grasp, simulated_grasp


def test_a_recorded_simulated_grasp_decodes_into_every_message_and_signal(tmp_path):
    path = tmp_path / "grasp.mcap"
    stats = simulated_grasp(path, object_width_m=0.05, yaw_deg=35.0, force_n=25.0, channel="test-grasp")
    assert stats["ended_by"] == "stopped" and not stats["error"]
    log = decode_bus_log(path)
    db = load_dbc()
    seen = {}
    for _t, name, sig in log:
        seen.setdefault(name, set()).update(sig)
    assert set(seen) == {m.name for m in db.messages}                          # every message …
    for m in db.messages:
        assert seen[m.name] == {s.name for s in m.signals}, m.name             # … with every signal
    grip = [s for _t, n, s in log if n == "GRIP_STATUS"]
    held = [s for s in grip if s["OBJECT_DETECTED"]]
    assert held and max(s["FORCE"] for s in held) == pytest.approx(25.0, abs=0.5)
    assert min(s["WIDTH"] for s in held) == pytest.approx(0.05 - 25.0 / 20_000, abs=1e-4)   # squeezed by F/k
    assert grip[-1]["WIDTH"] == pytest.approx(0.085, abs=1e-4) and not grip[-1]["OBJECT_DETECTED"]   # released
    modes = [int(s["MODE"]) for _t, n, s in log if n == "GRIP_CMD"]
    assert modes == [1, 2]                                                     # grasp, release
    poses = open_session(path).poses()
    assert tilt_yaw_deg(poses["quat_wxyz"][-1])[1] == pytest.approx(35.0, abs=0.01)        # the yaw was executed
    assert poses["xyz_m"][:, 2].min() == pytest.approx(0.20, abs=1e-4) and poses["xyz_m"][-1, 2] == pytest.approx(0.30, abs=1e-4)
    png = tmp_path / "grasp.png"
    plot_grasp(path, png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
