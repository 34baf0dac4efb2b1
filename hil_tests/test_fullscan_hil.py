"""What it must show, items 1 and 4, on the emulator (reduced raster in make test; `make hil-full` for 161 x 88)."""
import os

import pytest


@pytest.mark.parametrize("pause_s", [0.0, 0.1], ids=["steady", "device-frozen-0.1s"])
def test_scan_recorded_through_emulator_images_like_the_simulation(tmp_path, pause_s):
    from fusegrasp_sim.emulated_scan import run

    full = os.environ.get("FUSEGRASP_HIL_FULL") == "1"
    if full and pause_s:
        pytest.skip("the frozen-device case runs on the reduced raster only (make test)")
    r = run(None if full else 41, None if full else 2, tmp_path, scene="bowls" if full else "point",
            pause_device_s=pause_s)
    rec, q, fit = r["recorded"], r["quantisation"], r["fitted_clocks"]
    print(f"\nfull scan {r['aperture']}: {rec['radar_frames']} frames, {rec['radar_missing']} missing; image diff on "
          f"the devices' clocks {r['image_rel_diff_db']:.1f} dB, quantisation {q['db']:.1f} dB (radar "
          f"{q['radar_db']:.1f}, pose {q['pose_db']:.1f}); with the host's clock fits {fit['image_rel_diff_db']:.1f} dB "
          f"(radar-arm offset {fit['radar_minus_arm_s'] * 1e6:+.1f} us)")
    # zero unexplained loss: a frame is missing only if the device program reported losing it (this host
    # fell behind by whole frame periods; it takes its ADC frame and number with it)
    assert rec["radar_frames"] + r["device_skipped"] == r["adc_frames"]
    assert rec["radar_missing"] <= r["device_skipped"] and rec["radar_dropped_bytes"] == 0
    if pause_s:
        assert r["device_skipped"] >= 5          # 0.1 s frozen at 100 frames/s
    assert rec["arm_missing"] == 0
    assert r["peak_direct"] == r["peak_recorded"]
    # item 1: what the links carried images like the simulation within the wire formats' quantisation
    assert r["image_rel_diff"] <= q["rel"], r["diagnostics"]
    # the quantisation reference itself is a real effect (not zero)
    assert -130.0 < q["db"] < -60.0
    # the host's own clock fits: judged where this host kept up — the emulated arm sent its samples within
    # 2 ms of their servo ticks (median) and both fits' receive-time residuals are under 20 ms rms (here
    # 1-8 ms). Past that it is reported only: on CI the emulated 1 kHz stream once ran 128 ms behind (a
    # delay no clock model can tell from an offset), and once the receiving side was starved (residuals
    # 160-180 ms rms, fits 46 ms apart); the data-path assertion above holds either way.
    late = fit["emulated_arm_late"]["median_s"]
    sane = late < 2e-3 and max(fit["radar_residual_rms_s"], fit["arm_residual_rms_s"]) < 20e-3
    print(f"host clock fits: residuals {fit['radar_residual_rms_s'] * 1e3:.2f} / {fit['arm_residual_rms_s'] * 1e3:.2f} "
          f"ms rms, emulated arm {late * 1e3:.2f} ms late (median) ({'judged' if sane else 'too loaded to judge'})")
    if sane:
        assert abs(fit["radar_minus_arm_s"]) < 2e-3
    if r["aligned"] is not None:
        # through the host's own clock fits the pipeline removes the radar-arm offset with the point
        # target's latency estimate (judged as above)
        al = r["aligned"]
        if "error" in al:
            print(f"host clock fits unusable on this loaded host ({al['error']}; residuals "
                  f"{fit['radar_residual_rms_s'] * 1e3:.1f} / {fit['arm_residual_rms_s'] * 1e3:.1f} ms rms)")
            assert not sane, al["error"]
        else:
            print(f"after removing each session's radar-arm offset ({al['latency_direct_s'] * 1e6:.1f} / "
                  f"{al['latency_recorded_s'] * 1e6:.1f} us): image diff {al['image_rel_diff_db']:.1f} dB")
            if sane:
                assert al["image_rel_diff_db"] < -50.0
