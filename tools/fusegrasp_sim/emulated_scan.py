"""A simulated scan recorded through the emulator, imaged, and compared with the simulation's own image.

    python -m fusegrasp_sim.emulated_scan [--nx 161 --passes 11] [--out out/hil/fullscan]

The radar is fgdevice fed the simulator's ADC frames (real time, 100 fps), the arm the simulated arm
locked to the radar's frame clock on a python-can virtual bus; the recorder writes the session through
the same links a real rig uses. "Direct" is the same simulation written by the simulator itself
(``write_session(..., wire_from_adc=True)``: the host's reference chain, quantised with the same wire
encoder). Reported, as ‖a − b‖/‖a‖ of the complex images:

* the data path: the recording imaged on the emulated devices' true clocks (fgdevice's ticks and the
  simulated arm's stamps are both on this host's monotonic clock, so one timing path places them), against
  the two wire formats' own quantisation (radar int16 + block exponent, CAN pose 1 µm / 1 µs);
* the host's clock fits: the recording imaged as the pipeline does it, each device clock fitted to its
  jittery receive times, with the fits' offset errors; with the point scene also after each session's
  radar–arm offset is estimated from the target and removed (what calibration does).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

__all__ = ["run"]


def _quantisation(fr, arm, cfg, ref) -> dict:
    """What the two wire formats' quantisation does to the image, from the direct session's own data.

    radar: add uniform noise of one LSB (2**e of the int16 + block-exponent coding) to every profile value
    (the expected effect of one rounding step, ±LSB/2, is half of this); pose: round positions to the CAN
    format's 1 µm and the arm's stamps to its 1 µs (fusegrasp.links.arm.codec), as the recording does.
    """
    from fusegrasp.links.arm.codec import quantisation
    from fusegrasp.radar.imaging import image_from_frames
    from fusegrasp.sync import PoseTrack

    def rel(b):
        return float(np.linalg.norm(b - ref) / np.linalg.norm(ref))

    rng = np.random.default_rng(0)
    peak = np.abs(fr.profiles).reshape(len(fr.profiles), -1).max(axis=1)
    lsb = 2.0 ** np.ceil(np.log2(np.maximum(peak, 1e-30) / 32767.0))
    noisy = fr.subset(np.arange(len(fr.profiles)))
    noisy.profiles = (fr.profiles + (rng.uniform(-0.5, 0.5, fr.profiles.shape)
                                     + 1j * rng.uniform(-0.5, 0.5, fr.profiles.shape)) * lsb[:, None, None]
                      ).astype(np.complex64)
    q = quantisation()
    dev = (arm.time_s - arm.clock.offset_s) / (1.0 + arm.clock.drift) + arm.clock.device_t0_s
    dev_q = np.round(dev / q["arm_time_s"]) * q["arm_time_s"]
    arm_q = PoseTrack(arm.clock.to_host(dev_q), np.round(arm.xyz_m / q["position_m"]) * q["position_m"],
                      arm.quat_wxyz, arm.clock)
    radar = rel(image_from_frames(noisy, arm, cfg).image)
    pose = rel(image_from_frames(fr, arm_q, cfg).image)
    both = rel(image_from_frames(noisy, arm_q, cfg).image)
    return {"radar_rel": radar, "pose_rel": pose, "rel": both, "radar_db": _db(radar), "pose_db": _db(pose),
            "db": _db(both)}


def _db(x: float) -> float:
    return float(20 * np.log10(x))


def _reference_tracks(session, ref: dict):
    """The recorded frames and poses placed on the host clock by the emulated devices' true clocks."""
    from fusegrasp.links.arm.codec import ARM_TIME_WRAP_S
    from fusegrasp.sync import ClockModel, PoseTrack, pose_track_from_session, radar_frames_from_session

    fr, fitted = radar_frames_from_session(session), pose_track_from_session(session)
    radar = ClockModel(ref["radar_clock0_s"], 0.0, 0.0, 0.0, 0.0, len(fr.ticks))
    p = session.poses()
    p = p[np.argsort(p["arm_time_s"], kind="stable")]
    p = p[np.concatenate([[True], np.diff(p["arm_time_s"]) > 0])]
    mono = ref["arm_epoch_s"] + (p["arm_time_s"] - ref["arm_offset_s"]) / (1.0 + ref["arm_drift"])
    # the decoder unwraps the arm's 32-bit µs stamp from its first sample: restore the whole wraps it lacks
    mono += ARM_TIME_WRAP_S * np.round(np.median(p["host_time_s"] - mono) / ARM_TIME_WRAP_S) / (1.0 + ref["arm_drift"])
    arm = PoseTrack(mono, p["xyz_m"].copy(), p["quat_wxyz"].copy(), fitted.clock)
    return fr, arm, radar, fitted


def run(nx: int | None = None, passes: int | None = None, out="out/hil/fullscan", seed: int = 1, scene: str = "bowls",
        pause_device_s: float = 0.0):
    """Record, image and compare (module docstring). ``pause_device_s``: freeze the device program that
    long (SIGSTOP/SIGCONT) one second into the recording, as a loaded host would: it loses the frames
    of the periods it missed, with their numbers, and everything else must still match."""
    from fusegrasp.config import default_config
    from fusegrasp.links.arm import open_arm
    from fusegrasp.links.radar import open_radar
    from fusegrasp.radar.imaging import image_from_frames, image_session
    from fusegrasp.session import open_session
    from fusegrasp.sync import frame_times, pose_track_from_session, radar_frames_from_session
    from fusegrasp_sim import scenarios
    from fusegrasp.record import record
    from fusegrasp_sim.sim import write_session

    from fusegrasp.emulate.emulator import Emulator

    from .emulation import simulate_for_emulation

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = default_config()
    scan = dict(cfg.scan.__dict__)
    scan.update({k: v for k, v in (("nx", nx), ("passes", passes)) if v})
    cfg = cfg.replace(scan=scan)
    sc = {"bowls": scenarios.bowls_scene, "point": scenarios.calibration_scene}[scene]()
    t0 = time.monotonic()
    plan = simulate_for_emulation(cfg, sc, seed=seed)
    t_sim = time.monotonic() - t0
    n = plan.adc.shape[0]
    direct = write_session(plan.result, out / "direct.mcap", wire_from_adc=True)
    t0 = time.monotonic()
    with Emulator(plan, arm_channel=f"fullscan-{seed}") as emu, open_radar(emu.radar_url, stall_timeout_s=5) as radar, \
            open_arm(emu.arm_url, config=cfg) as arm:
        if pause_device_s > 0:
            import os
            import signal
            import threading

            def freeze(pid=emu.device.proc.pid):
                time.sleep(1.0)
                os.kill(pid, signal.SIGSTOP)
                time.sleep(pause_device_s)
                os.kill(pid, signal.SIGCONT)

            threading.Thread(target=freeze, daemon=True).start()
        st = record(out / "recorded.mcap", cfg, radar=radar, arm=arm, frames=n, stall_timeout_s=5)
        ref_clocks = emu.reference_clocks()
        skipped = emu.frames_skipped
        arm_late = {"median_s": emu.arm_lateness_s(0.5), "p99_s": emu.arm_lateness_s(0.99)}
    t_rec = time.monotonic() - t0
    if ref_clocks is None:
        raise RuntimeError("the emulator did not lock the arm to the radar's clock (no frame 0 / no clock zero)")
    sa, sb = open_session(direct), open_session(out / "recorded.mcap")
    fa, pa = radar_frames_from_session(sa), pose_track_from_session(sa)
    # 1. the data path: the recording's frames and poses on the devices' true clocks (one timing path), so
    #    what differs is what the links carried (radar wire bytes, CAN pose frames), not the clock fits
    fb, pb_ref, radar_ref, pb_fit = _reference_tracks(sb, ref_clocks)
    # the device numbers frames from 0 in ADC order (a frame lost to a loaded host takes its number with
    # it): compare with the same ADC frames of the simulation
    fa = fa.subset(np.asarray(fb.frame_number, int)[np.asarray(fb.frame_number, int) < len(fa.frame_number)])
    a = image_from_frames(fa, pa, cfg).image
    b_ref = image_from_frames(fb, pb_ref, cfg, radar_clock=radar_ref).image
    # 2. the host's clock fits to the recording's receive times (what the pipeline does without a target)
    b_fit = image_session(sb).raw.image
    t_fit, fit_clock = frame_times(fb, cfg)
    t_true, _ = frame_times(fb, cfg, radar_ref)
    radar_fit_err = float(np.mean(t_fit - t_true))
    arm_fit_err = float(np.mean(pb_fit.time_s - pb_ref.time_s))
    aligned = None
    if scene == "point":
        # the pipeline removes the fits' radar-arm offset with the latency estimate from the point target
        from fusegrasp.sync import estimate_latency

        target = scenarios.REFLECTOR.position_m
        try:
            la = estimate_latency(fa, pa, cfg, target).latency_s
            lb = estimate_latency(fb, pb_fit, cfg, target).latency_s
        except ValueError as exc:      # fits tens of ms off on a host too loaded for its receive times
            aligned = {"error": str(exc)}
        else:
            a2 = image_from_frames(fa, pa, cfg, latency_s=la).image
            b2 = image_from_frames(fb, pb_fit, cfg, latency_s=lb).image
            aligned = {"latency_direct_s": la, "latency_recorded_s": lb,
                       "image_rel_diff_db": _db(np.linalg.norm(a2 - b2) / np.linalg.norm(a2))}
    q = _quantisation(fa, pa, cfg, a)
    # where a difference would come from: the radar data frame by frame, and the pose each chirp is given
    pd = np.linalg.norm((fb.profiles - fa.profiles).reshape(len(fa.profiles), -1), axis=1) \
        / np.maximum(np.linalg.norm(fa.profiles.reshape(len(fa.profiles), -1), axis=1), 1e-30)
    ta, _ = frame_times(fa, cfg)
    tb, _ = frame_times(fb, cfg, radar_ref)
    inside = (ta.min(1) >= pa.t_first) & (ta.max(1) <= pa.t_last) & (tb.min(1) >= pb_ref.t_first) \
        & (tb.max(1) <= pb_ref.t_last)
    dp = np.linalg.norm(pa.at(ta[inside])[0] - pb_ref.at(tb[inside])[0], axis=-1)
    diag = {"profile_rel_max_db": _db(max(pd.max(), 1e-30)), "worst_profile_frame": int(pd.argmax()),
            "pose_diff_rms_um": float(1e6 * np.sqrt(np.mean(dp ** 2))), "pose_diff_max_um": float(1e6 * dp.max()),
            "worst_pose_frame": int(np.nonzero(inside)[0][dp.max(axis=1).argmax()]),
            "frame_numbers_recorded": [int(fb.frame_number[0]), int(fb.frame_number[-1])],
            "arm_sample_gap_max_ms": float(1e3 * np.diff(pb_ref.time_s).max())}
    rel_ref = float(np.linalg.norm(a - b_ref) / np.linalg.norm(a))
    rel_fit = float(np.linalg.norm(a - b_fit) / np.linalg.norm(a))
    res = {"aperture": [cfg.scan.nx, cfg.scan.passes * 8], "adc_frames": n, "recorded": st.to_dict(),
           "device_skipped": skipped,
           "aperture_frames": int(cfg.scan.nx * cfg.scan.passes),
           "image_rel_diff": rel_ref, "image_rel_diff_db": _db(rel_ref),
           "quantisation": q, "wire_quantisation_rel": q["radar_rel"], "wire_quantisation_db": q["radar_db"],
           "fitted_clocks": {"image_rel_diff": rel_fit, "image_rel_diff_db": _db(rel_fit),
                             "radar_offset_error_s": radar_fit_err, "arm_offset_error_s": arm_fit_err,
                             "radar_minus_arm_s": radar_fit_err - arm_fit_err,
                             "radar_residual_rms_s": fit_clock.residual_rms_s,
                             "arm_residual_rms_s": pb_fit.clock.residual_rms_s,
                             "emulated_arm_late": arm_late},
           "reference_clocks": ref_clocks,
           "peak_direct": list(map(int, np.unravel_index(np.abs(a).argmax(), a.shape))),
           "peak_recorded": list(map(int, np.unravel_index(np.abs(b_ref).argmax(), b_ref.shape))),
           "aligned": aligned, "diagnostics": diag, "simulate_s": t_sim, "record_s": t_rec}
    (out / "fullscan.json").write_text(json.dumps(res, indent=1, default=str))
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nx", type=int)
    ap.add_argument("--passes", type=int)
    ap.add_argument("--scene", choices=("bowls", "point"), default="bowls")
    ap.add_argument("--out", default="out/hil/fullscan")
    a = ap.parse_args(argv)
    r = run(a.nx, a.passes, a.out, scene=a.scene)
    print(json.dumps({k: v for k, v in r.items() if k != "recorded"}, indent=1, default=str))
    rec, q, f = r["recorded"], r["quantisation"], r["fitted_clocks"]
    print(f"recorded {rec['radar_frames']} radar frames ({rec['radar_missing']} missing, {rec['radar_dropped_bytes']} B "
          f"dropped), {rec['arm_samples']} arm samples ({rec['arm_missing']} missing)")
    print(f"image, recording on the devices' clocks vs simulation: {r['image_rel_diff_db']:.1f} dB; quantisation "
          f"{q['db']:.1f} dB (radar wire {q['radar_db']:.1f}, CAN pose {q['pose_db']:.1f})")
    print(f"image with the host's clock fits: {f['image_rel_diff_db']:.1f} dB (radar-arm offset of the fits "
          f"{f['radar_minus_arm_s'] * 1e6:+.1f} us)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
