"""A simulated scan recorded through the emulator, imaged, and compared with the simulation's own image.

    python -m fusegrasp_tools.emulate.fullscan [--nx 161 --passes 11] [--out out/hil/fullscan]

The radar is fgdevice fed the simulator's ADC frames (real time, 100 fps), the arm the simulated arm
locked to the radar's frames on a python-can virtual bus; the recorder writes the session through
the same links a real rig uses. "Direct" is the same simulation written by the simulator itself
(``write_session(..., wire_from_adc=True)``: the host's reference chain, quantised with the same wire
encoder). Reported: frames and losses, and the image difference ‖a − b‖/‖a‖ against the wire format's
own quantisation error (the direct image from float profiles vs from int16 + block exponent). With the
point scene also the difference after each session's radar–arm offset is estimated and removed (the
recording's clocks are fitted to jittery real receive times: tens of µs of offset remain otherwise).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

__all__ = ["run"]


def _requant(fr, arm, cfg, ref) -> float:
    from fusegrasp.radar.imaging import image_from_frames

    # the quantisation error of the int16 profiles: add uniform noise of one LSB (2**e) to each value and
    # see what it does to the image (the expected effect of one rounding step, ±LSB/2, is half of this)
    rng = np.random.default_rng(0)
    peak = np.abs(fr.profiles).reshape(len(fr.profiles), -1).max(axis=1)
    lsb = 2.0 ** np.ceil(np.log2(np.maximum(peak, 1e-30) / 32767.0))
    noisy = fr.profiles + (rng.uniform(-0.5, 0.5, fr.profiles.shape) + 1j * rng.uniform(-0.5, 0.5, fr.profiles.shape)) \
        * lsb[:, None, None]
    fr2 = fr.subset(np.arange(len(fr.profiles)))
    fr2.profiles = noisy.astype(np.complex64)
    b = image_from_frames(fr2, arm, cfg).image
    return float(np.linalg.norm(b - ref) / np.linalg.norm(ref))


def run(nx: int | None = None, passes: int | None = None, out="out/hil/fullscan", seed: int = 1, scene: str = "bowls"):
    from fusegrasp.config import default_config
    from fusegrasp.links.arm import open_arm
    from fusegrasp.links.radar import open_radar
    from fusegrasp.radar.imaging import image_session
    from fusegrasp.session import open_session
    from fusegrasp_tools import scenarios
    from fusegrasp_tools.record import record
    from fusegrasp_tools.sim import write_session

    from .emulator import Emulator, simulate_for_emulation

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
        st = record(out / "recorded.mcap", cfg, radar=radar, arm=arm, frames=n, stall_timeout_s=5)
    t_rec = time.monotonic() - t0
    sa, sb = open_session(direct), open_session(out / "recorded.mcap")
    a = image_session(sa).raw.image
    b = image_session(sb).raw.image
    rel = float(np.linalg.norm(a - b) / np.linalg.norm(a))
    aligned = None
    if scene == "point":
        # each session's clocks are fitted to its own receive times (real loopback jitter for the recording),
        # which leaves a constant radar-arm offset of tens of µs between them; remove it as the pipeline
        # does, with the latency estimate from the point target, and compare again
        from fusegrasp.sync import estimate_latency, pose_track_from_session, radar_frames_from_session

        target = scenarios.REFLECTOR.position_m
        la = estimate_latency(radar_frames_from_session(sa), pose_track_from_session(sa), cfg, target).latency_s
        lb = estimate_latency(radar_frames_from_session(sb), pose_track_from_session(sb), cfg, target).latency_s
        a2 = image_session(sa, latency_s=la).raw.image
        b2 = image_session(sb, latency_s=lb).raw.image
        aligned = {"latency_direct_s": la, "latency_recorded_s": lb,
                   "image_rel_diff_db": 20 * np.log10(np.linalg.norm(a2 - b2) / np.linalg.norm(a2))}
    q = _requant_from(direct)
    res = {"aperture": [cfg.scan.nx, cfg.scan.passes * 8], "adc_frames": n, "recorded": st.to_dict(),
           "aperture_frames": int(cfg.scan.nx * cfg.scan.passes),
           "image_rel_diff": rel, "image_rel_diff_db": 20 * np.log10(rel),
           "wire_quantisation_rel": q, "wire_quantisation_db": 20 * np.log10(q),
           "peak_direct": list(map(int, np.unravel_index(np.abs(a).argmax(), a.shape))),
           "peak_recorded": list(map(int, np.unravel_index(np.abs(b).argmax(), b.shape))),
           "aligned": aligned, "simulate_s": t_sim, "record_s": t_rec}
    (out / "fullscan.json").write_text(json.dumps(res, indent=1, default=str))
    return res


def _requant_from(path) -> float:
    from fusegrasp.session import open_session
    from fusegrasp.sync import pose_track_from_session, radar_frames_from_session
    from fusegrasp.radar.imaging import image_from_frames

    s = open_session(path)
    fr, arm = radar_frames_from_session(s), pose_track_from_session(s)
    ref = image_from_frames(fr, arm, s.config).image
    return _requant(fr, arm, s.config, ref)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nx", type=int)
    ap.add_argument("--passes", type=int)
    ap.add_argument("--scene", choices=("bowls", "point"), default="bowls")
    ap.add_argument("--out", default="out/hil/fullscan")
    a = ap.parse_args(argv)
    r = run(a.nx, a.passes, a.out, scene=a.scene)
    print(json.dumps({k: v for k, v in r.items() if k != "recorded"}, indent=1, default=str))
    rec = r["recorded"]
    print(f"recorded {rec['radar_frames']} radar frames ({rec['radar_missing']} missing, {rec['radar_dropped_bytes']} B "
          f"dropped), {rec['arm_samples']} arm samples ({rec['arm_missing']} missing)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
