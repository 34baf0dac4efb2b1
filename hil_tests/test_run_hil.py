"""``fusegrasp run`` end to end: the whole cycle on a rig, the session it writes, its Foxglove channels.

The rig is the emulators (``--emulated``: fgdevice behind the emulator's taps fed the emulated table's
scans, the simulated arm and gripper on a CAN bus, the emulated table's camera) on a reduced raster
(``fusegrasp/config/run_emulated.toml``: 41 × 2 passes, so a scan is simulated and streamed in seconds),
unless ``FUSEGRASP_RUN_CONFIG`` names a run TOML of a real rig (its devices by URL): then the same test
runs the cycle on it — an operator's opt-in, since the arm moves.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
REAL = os.environ.get("FUSEGRASP_RUN_CONFIG")
SMALL_GRASP = ROOT / "hil_tests" / "fixtures" / "grasp_small" / "grasp.onnx"
SEED = 1             # the generator's scene 1: a chipboard block and a polycarbonate cylinder, dark
#: the test's limits: every class a target (the emulated radar's reduced raster is far from the material
#: models' training, so a class may come out opaque), two scans and two attempts at most, quick moves
TEST_RUN = ('targets = ["glass", "plastic", "opaque", "unknown"]\nmax_attempts = 2\nmax_scans = 2\nspeed_m_s = 0.25\n'
            'camera_timeout_s = 2.0\n')


def _config(tmp: Path, extra: str = "") -> Path:
    """The run TOML: the real rig's, or the emulated one's with the small grasp model when no grasp model
    ships with the host."""
    if REAL:
        return Path(REAL)
    from fusegrasp.models import MODELS_DIR

    text = (ROOT / "host" / "fusegrasp" / "config" / "run_emulated.toml").read_text()
    text = "\n".join(ln for ln in text.splitlines() if not ln.startswith(("max_attempts", "max_scans", "targets"))) + "\n"
    run = TEST_RUN if not extra else "\n".join(ln for ln in TEST_RUN.splitlines()
                                               if ln.split(" =")[0] not in extra) + "\n" + extra
    text = text.replace("[run]\n", "[run]\n" + run)
    if not (MODELS_DIR / "grasp.onnx").is_file():
        text = text.replace("[run]\n", f"[run]\ngrasp_model = \"{SMALL_GRASP}\"\n")
    p = tmp / f"run{abs(hash(extra)) % 1000}.toml"
    p.write_text(text)
    return p


def _run(tmp: Path, cache: Path, *extra, name="run", settings=""):
    out = tmp / name
    args = [sys.executable, "-m", "fusegrasp.cli", "run", "--config", str(_config(tmp, settings)), "--out", str(out),
            "--json", str(out / "summary.json"), "--no-progress", *extra]
    if not REAL:
        args += ["--emulated", "--scene-seed", str(SEED), "--cache", str(cache)]
    p = subprocess.run(args, capture_output=True, text=True, timeout=600)
    return p, out


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("emulated-cache")


@pytest.fixture(scope="module")
def full_run(tmp_path_factory, cache):
    tmp = tmp_path_factory.mktemp("run")
    p, out = _run(tmp, cache)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return p, out, json.loads((out / "summary.json").read_text())


def _decode_foxglove(schema, data: bytes):
    """Decode ``data`` with the protobuf schema the session itself carries (the published FileDescriptorSet)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    return cls.FromString(data)


def test_the_cycle_runs_and_reports_as_the_design_says(full_run):
    p, out, s = full_run
    # docs/design.md §6
    assert set(s) >= {"objects_found", "attempts", "peak_rss_mb", "scan_s", "compute_s"}
    assert s["objects_found"] >= 1 and s["scan_s"] > 0 and s["peak_rss_mb"] > 0
    assert s["ended_by"] in ("done", "no_grasp", "max_attempts", "max_scans"), s["ended_by"]
    for a in s["attempts"]:
        assert a["outcome"] in ("lifted", "missed", "collided", "slipped", "crushed", "toppled", "out_of_workspace",
                                "aborted") and a["why"]
    if s["attempts"]:
        assert set(s["compute_s"]) == {"image", "depth", "material", "grasp"}
        assert 0 < s["first_grasp_compute_s"] < 60
    assert "objects found" in p.stdout and "peak RSS" in p.stdout
    assert (out / "scan-1.png").stat().st_size > 20_000


def test_the_session_opens_with_the_reader_and_holds_every_stage(full_run):
    from fusegrasp.links.arm import check_target
    from fusegrasp.session import open_session

    _, out, s = full_run
    sess = open_session(out / "run.mcap")
    t = sess.topics
    n_frames = sum(x["frames"] for x in s["scans"])
    assert t["/radar/frames"] >= n_frames > 0 and t["/arm/pose"] > 1000 and t["/camera/color"] >= 1
    # every scan's and capture's poses, and the arm's path between them
    recorded = sum(open_session(f).topics.get("/arm/pose", 0) for f in list(out.glob("scan-*.mcap"))
                   + list(out.glob("capture-*.mcap")))
    assert t["/arm/pose"] > recorded
    assert len(sess.poses()) == t["/arm/pose"]
    for topic in ("/run/camera/color", "/run/radar/image", "/run/depth/completed", "/run/materials", "/run/grasps",
                  "/tf", "/run/log", "/run/arm/commands", "/run/events", "/run/summary"):
        assert t.get(topic, 0) >= 1, topic
    assert sess.json("/run/summary")["objects_found"] == s["objects_found"]
    # every move sent was inside the configuration's workspace, and the arm acknowledged it — or stopped
    # it in fault (the physics table's protective stop), which the run recorded as a collision
    cfg = sess.config
    from mcap.reader import make_reader

    with open(out / "run.mcap", "rb") as fh:
        cmds = [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages(topics=["/run/arm/commands"])]
    moves = [c for c in cmds if c["target"] is not None]
    assert {"observation pose", "raster start"} <= {c["command"] for c in moves}
    for c in moves:
        check_target(c["target"], cfg.workspace, label=c["command"])
        assert isinstance(c["reply"], dict) or (" fault " in c["reply"] and any(
            a["outcome"] == "collided" for a in s["attempts"])), c


def test_the_foxglove_channels_validate_against_the_published_schemas(full_run):
    from mcap.reader import make_reader

    from fusegrasp.run.session import FOXGLOVE_TOPICS

    _, out, _ = full_run
    seen = set()
    with open(out / "run.mcap", "rb") as fh:
        for schema, channel, msg in make_reader(fh).iter_messages():
            if channel.topic not in FOXGLOVE_TOPICS:
                continue
            assert channel.message_encoding == "protobuf" and schema.encoding == "protobuf"
            assert schema.name == f"foxglove.{FOXGLOVE_TOPICS[channel.topic]}"
            m = _decode_foxglove(schema, msg.data)
            seen.add(channel.topic)
            if schema.name == "foxglove.RawImage":
                bpp = {"rgb8": 3, "mono8": 1, "32FC1": 4}[m.encoding]
                assert m.step == m.width * bpp and len(m.data) == m.step * m.height
                assert (m.width, m.height) == ((160, 120) if channel.topic == "/run/radar/image" else (320, 240))
                if m.encoding == "32FC1":
                    d = np.frombuffer(m.data, "<f4")
                    assert np.isfinite(d).all() and (d >= 0).all() and (d < 3).all()
            elif schema.name == "foxglove.FrameTransforms":
                for tf in m.transforms:
                    q = np.array([tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w])
                    assert tf.parent_frame_id in ("world", "tool") and abs(np.linalg.norm(q) - 1) < 1e-6
            elif schema.name == "foxglove.SceneUpdate":
                assert all(e.frame_id == "world" and e.id for e in m.entities)
    assert seen == set(FOXGLOVE_TOPICS)


@pytest.mark.skipif(bool(REAL), reason="faults are injected on the emulated devices")
def test_a_fault_mid_run_is_handled_and_nothing_recorded_is_lost(tmp_path, cache, full_run):
    # the same table (its scans cached): the first object slips out once lifted, the camera's first read
    # times out; the run must say both, re-image, and keep every scan in its session
    # one attempt: the slip, then the image of the table after it
    p, out = _run(tmp_path, cache, "--inject", "slip", "--inject", "camera_timeout", name="faulty",
                  settings="max_attempts = 1\n")
    s = json.loads((out / "summary.json").read_text())
    assert any("camera" in f for f in s["faults"]), s["faults"]
    outcomes = [a["outcome"] for a in s["attempts"]]
    if full_run[2]["attempts"] and full_run[2]["attempts"][0]["outcome"] == "lifted":
        assert outcomes == ["slipped"] and s["ended_by"] == "max_attempts", s
    from fusegrasp.session import open_session

    sess = open_session(out / "run.mcap")
    assert sess.topics["/radar/frames"] >= sum(x["frames"] for x in s["scans"])
    assert p.returncode == 0, p.stderr[-2000:]


@pytest.mark.skipif(bool(REAL), reason="a Ctrl-C mid-scan is tested on the emulators")
def test_ctrl_c_mid_scan_halts_the_arm_and_leaves_the_session_readable(tmp_path, cache, full_run):
    import signal
    import time

    from fusegrasp.session import open_session

    out = tmp_path / "stopped"
    log = tmp_path / "log.txt"
    args = [sys.executable, "-m", "fusegrasp.cli", "run", "--config", str(_config(tmp_path)), "--out", str(out),
            "--no-progress", "--emulated", "--scene-seed", str(SEED), "--cache", str(cache)]
    with open(log, "w") as fh:
        p = subprocess.Popen(args, stdout=fh, stderr=subprocess.STDOUT, text=True)
        deadline = time.monotonic() + 300
        while "arm locked to radar frame 0" not in log.read_text():      # the scan is under way
            assert p.poll() is None and time.monotonic() < deadline, log.read_text()[-2000:]
            time.sleep(0.1)
        time.sleep(0.8)
        p.send_signal(signal.SIGINT)
        rc = p.wait(60)
    text = log.read_text()
    assert rc == 130, text[-2000:]
    assert "Traceback" not in text and "halting the arm" in text
    s = open_session(out / "run.mcap")
    assert s.json("/run/summary")["ended_by"] == "stopped"
    assert "/radar/frames" in open_session(out / "scan-1.mcap").topics      # what the scan recorded is kept
