"""Serpentine trajectory and the simulated radar/arm clocks."""
import numpy as np
import pytest

from fusegrasp.config import default_config, derive
from fusegrasp_sim.sim import SimClocks, serpentine_trajectory, simulate_timing

CFG = default_config()
D = derive(CFG)


def test_serpentine_passes_alternate_and_tile_the_aperture():
    tr = serpentine_trajectory(CFG)
    lines = tr.line_intervals()
    assert len(lines) == CFG.scan.passes
    v = D.scan_speed_m_s
    for i, (p, direction, t0, t1) in enumerate(lines):
        assert p == i and direction == (1 if i % 2 == 0 else -1)
        t = np.linspace(t0, t1, 50)
        vel = tr.velocity(t)
        np.testing.assert_allclose(vel[:, 0], direction * v, rtol=1e-9)       # constant speed along x
        np.testing.assert_allclose(vel[:, 1:], 0.0, atol=1e-12)
        pos = tr.position(t)
        np.testing.assert_allclose(pos[:, 1], D.pass_y_m[i])                  # pass y
        np.testing.assert_allclose(pos[:, 2], CFG.scan.z0_m)
        x = tr.position(np.array([t0, t1]))[:, 0]
        assert min(x) < D.aperture_x_m[0] - D.dx_m and max(x) > D.aperture_x_m[-1] + D.dx_m
    assert np.allclose(np.diff(D.pass_y_m), D.pass_step_m)                    # stepped by 8 · λ/4


def test_trajectory_within_workspace_and_limits():
    tr = serpentine_trajectory(CFG)
    ws = CFG.workspace
    for ax, (lo, hi) in enumerate((ws.x_m, ws.y_m, ws.z_m)):
        assert lo <= tr.xyz_m[:, ax].min() and tr.xyz_m[:, ax].max() <= hi
    t = np.linspace(0, tr.duration_s, 200_001)
    speed = np.linalg.norm(tr.velocity(t), axis=1)
    acc = np.linalg.norm(tr.acceleration(t), axis=1)
    assert speed.max() <= ws.max_speed_m_s and acc.max() <= ws.max_accel_m_s2 * 1.05
    # smooth: position and velocity continuous across segment joins
    for tj in tr.t0_s[1:]:
        np.testing.assert_allclose(tr.position(tj - 1e-9), tr.position(tj + 1e-9), atol=1e-9)
        np.testing.assert_allclose(tr.velocity(tj - 1e-9), tr.velocity(tj + 1e-9), atol=1e-6)
    # at rest at both ends, samples at 1 kHz
    assert np.allclose(tr.velocity(np.array([0.0, tr.duration_s])), 0.0, atol=1e-12)
    assert np.allclose(np.diff(tr.t_s), 1e-3)
    # about the design's duration: 11 passes × 161 frames / 100 fps plus turns
    assert 18.0 < tr.duration_s < 27.0


def test_trajectory_rejects_a_raster_outside_the_workspace():
    with pytest.raises(ValueError, match="workspace"):
        serpentine_trajectory(CFG.replace(scan={"nx": 161, "passes": 11, "centre_xy_m": (0.30, 0.0)}))


def test_clocks_airtime_latency_drift_and_ticks():
    clocks = SimClocks(radar_drift_ppm=40.0, arm_drift_ppm=-20.0, host_jitter_s=0.0, tick_rate_hz=123_456_789)
    tl = simulate_timing(CFG, 5.0, clocks, np.random.default_rng(0))
    air = D.frame_bytes * 10 / CFG.link.data_baud
    np.testing.assert_allclose(tl.airtime_s, air)                               # bytes × 10 / baud
    assert air == pytest.approx(6.944e-3, rel=1e-3)      # 640 B frames
    # host receive = true + arm latency + radar–arm latency + airtime (no jitter here)
    radar_delay = tl.host_time_s - clocks.host_epoch_s - tl.t_true_s - tl.airtime_s
    arm_delay = tl.arm_host_time_s - clocks.host_epoch_s - tl.arm_t_true_s
    np.testing.assert_allclose(arm_delay, clocks.arm_latency_s, atol=1e-9)
    np.testing.assert_allclose(radar_delay - clocks.arm_latency_s, 8e-3, atol=1e-9)
    # device ticks: 64-bit, beyond 2**32, rate carried; the oscillator runs 40 ppm fast
    assert tl.device_ticks.dtype == np.uint64 and tl.device_ticks[0] > 2 ** 32 and tl.tick_rate_hz == 123_456_789
    dev_s = (tl.device_ticks - tl.device_ticks[0]).astype(float) / tl.tick_rate_hz
    slope = np.polyfit(tl.t_true_s - tl.t_true_s[0], dev_s, 1)[0]
    assert (slope - 1) * 1e6 == pytest.approx(40.0, abs=0.01)
    assert np.all(np.diff(tl.frame_number) == 1) and tl.frame_number[0] == clocks.first_frame_number
    # the radar starts before the arm and the frames cover the motion
    assert tl.t_true_s[0] < tl.arm_t_true_s[0] and tl.t_true_s[-1] > 5.0
    # arm: 1 kHz on its own clock, which runs 20 ppm slow
    assert np.allclose(np.diff(tl.arm_time_s), 1e-3)
    arm_slope = np.polyfit(tl.arm_t_true_s, tl.arm_time_s, 1)[0]
    assert (arm_slope - 1) * 1e6 == pytest.approx(-20.0, abs=0.01)
    # chirp offsets: TX3's chirp one chirp period (idle + ramp) after TX1's
    p = CFG.profile
    assert tl.chirp_offsets_ticks.tolist() == [0, round((p.idle_time_us + p.ramp_end_time_us) * 1e-6 * 123_456_789)]


def test_receive_jitter_is_one_sided_and_frames_do_not_overlap():
    clocks = SimClocks(host_jitter_s=1e-3)
    tl = simulate_timing(CFG, 2.0, clocks, np.random.default_rng(1))
    extra = tl.host_time_s - clocks.host_epoch_s - tl.t_true_s - tl.airtime_s - clocks.arm_latency_s - 8e-3
    assert extra.min() >= -1e-12 and extra.max() <= 1e-3 + 1e-12
    assert np.all(np.diff(tl.host_time_s) >= tl.airtime_s[1:] - 1e-12)
