"""Session format: round trip of every stream, missing streams, crash-truncated files."""
import numpy as np
import pytest

from fusegrasp.config import default_config
from fusegrasp.session import SessionError, SessionWriter, open_session
from fusegrasp.wire import decode_frames, encode_frame


def _write(path, n_frames=50, n_poses=600, **kw):
    cfg = default_config().replace(scan={"nx": 21, "passes": 2})
    rng = np.random.default_rng(1)
    with SessionWriter(path, cfg, metadata={"source": "test"}, **kw) as w:
        w.write_ti_cfg(["sensorStop", "sensorStart"])
        for i in range(n_poses):
            w.write_pose(i, i * 1e-3, i * 1e-3 + 2e-4, (i * 1e-4, 0.01, 0.4), (1, 0, 0, 0))
        for i in range(n_frames):
            p = rng.standard_normal((8, 16)) + 1j * rng.standard_normal((8, 16))
            w.write_radar_frame(encode_frame(i, i * 2_000_000, 200_000_000, [0, 13800], 4, p * 100), i * 0.01 + 0.005, i * 0.01)
        adc = (rng.integers(-2000, 2000, (2, 4, 256)) + 1j * rng.integers(-2000, 2000, (2, 4, 256)))
        w.write_adc_frame(adc, 3, 6_000_000, 200_000_000, 0.03)
        w.write_calibration({"gains": [1, 2]})
        w.write_truth({"latency_s": 0.008, "points": np.eye(3)})
    return cfg, adc


def test_round_trip(tmp_path):
    cfg, adc = _write(tmp_path / "s.mcap")
    s = open_session(tmp_path / "s.mcap")
    assert not s.truncated
    assert s.config == cfg
    assert s.metadata["source"] == "test"
    assert s.topics["/arm/pose"] == 600 and s.topics["/radar/frames"] == 50
    poses = s.poses()
    assert poses["seq"][10] == 10 and poses["arm_time_s"][10] == pytest.approx(0.010)
    assert poses["host_time_s"][10] == pytest.approx(0.0102)
    assert np.allclose(poses["xyz_m"][10], (1e-3, 0.01, 0.4))
    msgs = s.radar_messages()
    assert msgs[7].host_time_s == pytest.approx(0.075) and msgs[7].device_time_s == pytest.approx(0.07)
    assert decode_frames(msgs[7].data)[0].frame_number == 7
    a = next(s.adc_frames())
    assert a.frame_number == 3 and a.tick_rate_hz == 200_000_000 and np.array_equal(a.adc, adc.astype(np.complex64))
    assert s.calibration == {"gains": [1, 2]}
    assert s.truth["latency_s"] == 0.008 and s.truth["points"][1] == [0, 1, 0]
    assert s.ti_cfg.startswith("sensorStop")


def test_truncated_file_keeps_complete_chunks(tmp_path):
    _write(tmp_path / "s.mcap", n_poses=5000, chunk_size=8 * 1024)
    data = (tmp_path / "s.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])   # as if the writer died half-way
    s = open_session(cut)
    assert s.truncated
    n = s.topics["/arm/pose"]
    assert 1000 < n < 5000
    assert np.all(np.diff(s.poses()["seq"]) == 1)   # what survives is contiguous from the start


def test_a_corrupt_chunk_costs_only_its_own_messages(tmp_path):
    _write(tmp_path / "s.mcap", n_poses=5000, chunk_size=8 * 1024)
    data = bytearray((tmp_path / "s.mcap").read_bytes())
    data[len(data) // 3] ^= 0xFF                    # one flipped byte inside a chunk (a bad sector, a bad copy)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    s = open_session(bad)
    assert not s.truncated and s.bad_chunks == 1
    seq = s.poses()["seq"]
    assert 4000 < len(seq) < 5000 and seq[-1] == 4999      # the chunks after the bad one are kept
    assert s.topics["/radar/frames"] == 50


def test_missing_stream_and_bad_files(tmp_path):
    cfg = default_config()
    with SessionWriter(tmp_path / "empty.mcap", cfg):
        pass
    s = open_session(tmp_path / "empty.mcap")
    with pytest.raises(SessionError, match=r"no /arm/pose stream.*holds /config"):
        s.poses()
    with pytest.raises(SessionError, match="does not exist"):
        open_session(tmp_path / "nope.mcap")
    (tmp_path / "junk.mcap").write_bytes(b"hello world, not mcap")
    with pytest.raises(SessionError, match="not an MCAP file"):
        open_session(tmp_path / "junk.mcap")


def test_camera_frames_read_back_from_the_middle_of_shared_chunks(tmp_path):
    from fusegrasp.session import TOPIC_COLOR, TOPIC_DEPTH

    path = tmp_path / "cam.mcap"
    with SessionWriter(path, default_config()) as w:           # 64 KiB chunks: ~80 of these frames each
        for i in range(300):
            w.write_image(TOPIC_DEPTH, np.full((16, 24), i, np.uint16), b"Z16 ", 1000 + i, i / 30, i / 30)
            if i % 3 == 0:
                w.write_image(TOPIC_COLOR, np.full((16, 24, 3), i % 256, np.uint8), b"RGB8", i, i / 30, i / 30)
    s = open_session(path)
    assert len(set(s._chunk_of[TOPIC_DEPTH])) < 10                 # frames share chunks
    got = list(s.images(TOPIC_DEPTH, [257, 3, -1, 100]))          # any order asked; file order given
    assert [f[0] for f in got] == [1003, 1100, 1257, 1299]
    assert [int(f[4][0, 0]) for f in got] == [3, 100, 257, 299]
    assert int(s.image(TOPIC_COLOR, 40)[4][0, 0, 0]) == 120 and s.image(TOPIC_COLOR, 40)[0] == 120
    with pytest.raises(SessionError, match="has 300 frames; no frame 300"):
        s.image(TOPIC_DEPTH, 300)
    with pytest.raises(SessionError, match="/arm/pose is not a camera topic"):
        s.image_headers("/arm/pose")
