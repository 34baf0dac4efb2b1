"""What it must show, items 1 and 4, on the emulator (reduced raster in make test; `make hil-full` for 161 x 88)."""
import os



def test_scan_recorded_through_emulator_images_like_the_simulation(tmp_path):
    from fusegrasp_tools.emulate.fullscan import run

    full = os.environ.get("FUSEGRASP_HIL_FULL") == "1"
    r = run(None if full else 41, None if full else 2, tmp_path, scene="bowls" if full else "point")
    rec = r["recorded"]
    print(f"\nfull scan {r['aperture']}: {rec['radar_frames']} frames, {rec['radar_missing']} missing; image diff "
          f"{r['image_rel_diff_db']:.1f} dB, wire quantisation {r['wire_quantisation_db']:.1f} dB")
    assert rec["radar_frames"] == r["adc_frames"] and rec["radar_missing"] == 0 and rec["radar_dropped_bytes"] == 0
    assert rec["arm_missing"] == 0
    assert r["peak_direct"] == r["peak_recorded"]
    if r["aligned"] is not None:
        # the remaining difference is the clock fits' constant radar-arm offset, which the pipeline removes
        al = r["aligned"]
        print(f"after removing each session's radar-arm offset ({al['latency_direct_s'] * 1e6:.1f} / "
              f"{al['latency_recorded_s'] * 1e6:.1f} us): image diff {al['image_rel_diff_db']:.1f} dB")
        assert al["image_rel_diff_db"] < -50.0
    else:
        assert r["image_rel_diff_db"] < -40.0
