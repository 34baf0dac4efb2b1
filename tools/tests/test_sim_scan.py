"""Whole simulated scans and their session files."""
import numpy as np
import pytest

from fusegrasp.config import default_config, derive
from fusegrasp_sim.sim import (Bowl, Cup, HardwareErrors, PointTarget, Scene, SimClocks, Table, simulate_scan,
                                 write_session)

CFG = default_config().replace(scan={"nx": 21, "passes": 2})
D = derive(CFG)


def _scene():
    return Scene(objects=(Bowl((0.0, 0.0), 0.03, 0.025, 0.003, "soda_lime_glass"),
                          Cup((0.04, 0.02), 0.02, 0.04, 0.0005, "polypropylene")),
                 points=(PointTarget.from_rcs((-0.04, -0.02, 0.0), 1e-3),), table=Table())


def test_gated_scan_and_session_round_trip(tmp_path):
    from fusegrasp.session import open_session
    from fusegrasp.wire import decode_frames

    rng = np.random.default_rng(7)
    errors = HardwareErrors.random(rng, position_noise_std_m=20e-6, pose_report_noise_std_m=10e-6)
    r = simulate_scan(CFG, _scene(), rng=rng, errors=errors)
    n = len(r.timeline.t_true_s)
    assert r.gated.shape == (n, 8, CFG.gate.num_bins) and r.adc is None
    assert r.poses.shape == r.timeline.seq.shape and np.all(r.poses["quat_wxyz"][:, 0] == 1)
    out = write_session(r, tmp_path / "scan.mcap", metadata={"seed": 7})
    s = open_session(out)
    assert s.topics["/radar/frames"] == n and s.topics["/arm/pose"] == len(r.poses)
    msgs = s.radar_messages()
    f = decode_frames(b"".join(m.data for m in msgs[:3]))
    assert [x.frame_number for x in f] == r.timeline.frame_number[:3].tolist()
    assert f[0].frame_start_ticks == int(r.timeline.device_ticks[0]) and f[0].tick_rate_hz == 200_000_000
    # the wire bins rebuild the gated samples (up to int16 block-exponent quantisation)
    from fusegrasp.radar.gated import gated_bins_to_wavenumber
    k = int(np.argmax(np.abs(r.gated).sum(axis=(1, 2))))
    fk = decode_frames(msgs[k].data)[0]
    back = gated_bins_to_wavenumber(fk.profiles, fk.first_bin, D.num_samples)
    assert np.max(np.abs(back - r.gated[k])) < 2e-4 * np.max(np.abs(r.gated[k])) + 2.0 ** fk.block_exponent
    assert len(msgs[0].data) == D.frame_bytes
    truth = s.truth
    assert truth["radar_arm_latency_s"] == pytest.approx(8e-3) and truth["scene"]["objects"][0]["type"] == "Bowl"
    assert len(truth["errors"]["channel_delay_s"]) == 8


def test_scan_is_deterministic_for_a_seed_and_workers():
    a = simulate_scan(CFG, _scene(), rng=np.random.default_rng(3), frame_indices=np.arange(40, 60))
    b = simulate_scan(CFG, _scene(), rng=np.random.default_rng(3), frame_indices=np.arange(40, 60), workers=2)
    np.testing.assert_array_equal(a.timeline.host_time_s, b.timeline.host_time_s)
    np.testing.assert_allclose(a.gated, b.gated, rtol=0, atol=1e-9)


def test_adc_scan_writes_raw_frames(tmp_path):
    from fusegrasp.session import open_session

    r = simulate_scan(CFG, _scene(), path="adc", rng=np.random.default_rng(0), frame_indices=np.arange(100, 104),
                      errors=HardwareErrors(clocks=SimClocks(tick_rate_hz=50_000_000)))
    assert r.adc.shape == (4, 2, 4, 256, 2) and r.adc.dtype == np.int16
    out = write_session(r, tmp_path / "adc.mcap", wire_from_adc=True)
    s = open_session(out)
    assert s.topics["/radar/adc"] == 4 and s.topics["/radar/frames"] == 4
    first = next(iter(s.adc_frames()))
    assert first.tick_rate_hz == 50_000_000


def test_true_positions_follow_the_trajectory_and_latency_is_in_the_data():
    """Frames' true positions come from the trajectory at each chirp's true time; the reported arm
    poses, mapped through the host receive times, lag by the arm latency and lead the radar by δt."""
    r = simulate_scan(CFG, Scene(table=None), rng=np.random.default_rng(0), noise=False)
    tl = r.timeline
    np.testing.assert_allclose(r.radar_xyz_m, r.trajectory.position(tl.chirp_t_true_s))
    ck = SimClocks()
    radar_host_minus_true = tl.host_time_s - tl.airtime_s - ck.host_epoch_s - tl.t_true_s
    arm_host_minus_true = tl.arm_host_time_s - ck.host_epoch_s - tl.arm_t_true_s
    lag = np.min(radar_host_minus_true) - np.min(arm_host_minus_true)
    assert lag == pytest.approx(ck.radar_arm_latency_s, abs=0.05e-3)
