"""Imaging from simulated sessions, through the whole host pipeline (issue "host radar imaging",
items 2–4 and 6): calibration, latency, bowl diameters, arm noise, bad sessions; and the radar full
scale measured from the calibration reflector.

Every scan is simulated, written as an MCAP session and read back, so the wire format, sessions,
clock model, sync, calibration and RMA are all in the loop. Figures go to out/test-figures/.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from fusegrasp.config import RangePhaseComp, default_config, derive
from fusegrasp.figures import save_cdf, save_image_grid
from fusegrasp.radar.calibrate_scan import calibrate_session
from fusegrasp.radar.full_scale import aperture_gain, measure_full_scale, refined_peak
from fusegrasp.radar.imaging import (chip_gain_scale, firmware_applies_gains, firmware_gains, form_aperture,
                                    image_from_aperture, image_session)
from fusegrasp.radar.metrics import image_entropy, mainlobe_width, pslr_db
from fusegrasp.session import SessionError, SessionWriter, open_session
from fusegrasp.sync import radar_frames_from_session, pose_track_from_session, synchronise
from fusegrasp_sim.radar_image.fast import make_psf_bank, radar_full_scale
from fusegrasp_sim.sim import HardwareErrors, PointTarget, Scene, simulate_scan, write_session
from fusegrasp_sim.scenarios import REFLECTOR, Rig, calibration_scene, empty_scene
from fusegrasp_sim.studies import bowl_diameter_errors, median_abs

FIG = Path(__file__).resolve().parents[2] / "out" / "test-figures"
ROI = 0.03   # half-size of the window (m) around a point target where image metrics are taken


def _crop(img, centre, half=ROI):
    sx = (img.x_m > centre[0] - half) & (img.x_m < centre[0] + half)
    sy = (img.y_m > centre[1] - half) & (img.y_m < centre[1] + half)
    return img.image[np.ix_(sy, sx)], img.x_m[sx], img.y_m[sy]


def _reflector_image(session, calibration=None, latency_s=0.0):
    """Image focused at the reflector's own height (it stands 5 cm above the table plane)."""
    frames, arm = radar_frames_from_session(session), pose_track_from_session(session)
    ap = form_aperture(frames, arm, session.config, latency_s=latency_s, calibration=calibration)
    ap = dataclasses.replace(ap, z0_m=ap.z0_m - REFLECTOR.position_m[2])
    return image_from_aperture(ap, pad_to=None)


def _point_metrics(img, centre):
    a, x, y = _crop(img, centre)
    wx, wy = mainlobe_width(a, x, y)
    return {"width_x_mm": wx * 1e3, "width_y_mm": wy * 1e3, "entropy": image_entropy(a),
            "pslr_x_db": pslr_db(a)[0]}


@pytest.fixture(scope="module")
def rig():
    return Rig.make(11)


@pytest.fixture(scope="module")
def reflector_session(rig, tmp_path_factory):
    """The calibration reflector on a stand over an absorber (no table): full default raster."""
    return open_session(rig.scan(calibration_scene(table=False), tmp_path_factory.mktemp("cal") / "cal.mcap", 1,
                                 workers=2))


@pytest.fixture(scope="module")
def calibration(reflector_session):
    return calibrate_session(reflector_session)


# ------------------------------------------------------------------------------------ item 2
def test_calibration_focuses_the_reflector(reflector_session, calibration, rig):
    truth = np.asarray(REFLECTOR.position_m)
    raw = _reflector_image(reflector_session)
    fixed = _reflector_image(reflector_session, calibration.params, calibration.latency.latency_s)
    before, after = _point_metrics(raw, truth), _point_metrics(fixed, truth)
    print(f"\nreflector image before calibration: {before}\nafter calibration:  {after}")
    assert after["entropy"] < before["entropy"] - 0.2
    assert after["width_x_mm"] < before["width_x_mm"]
    # after calibration the mainlobe is the theoretical one, 0.886 λ z / (2 L), at the reflector's depth
    d = derive(rig.cfg)
    depth = d.cfg.scan.z0_m - truth[2]
    for axis, length in (("x", d.aperture_size_m[0]), ("y", d.aperture_size_m[1])):
        theory_mm = 0.886 * d.wavelength_m * depth / (2 * length) * 1e3
        assert after[f"width_{axis}_mm"] == pytest.approx(theory_mm, rel=0.15)
    # (before it, channel phase errors split the y mainlobe into ghosts: its -3 dB core can look narrow)
    err = np.linalg.norm(np.asarray(calibration.params.target_m) - truth)
    print(f"triangulated target {np.round(np.asarray(calibration.params.target_m) * 1e3, 3)} mm, error {err * 1e3:.3f} mm "
          f"(arm noise {rig.errors.position_noise_std_m * 1e3:.1f} mm)")
    assert err < 1e-3
    # the recovered channel gains match the injected ones (up to the common reference channel)
    g_true = np.asarray(rig.errors.gains(8)) * np.exp(2j * np.pi * calibration.params.ref_freq_hz * rig.errors.delays_s(8))
    g_true = g_true / g_true[0]
    assert np.max(np.abs(np.angle(calibration.params.gains / g_true))) < np.radians(5)
    save_image_grid([raw, fixed], ["before calibration", "after calibration"], FIG / "calibration_reflector.png",
                    extent_m=(-0.04, 0.04, -0.04, 0.04), suptitle="corner reflector, 8 channels with sub-bin delays")


def test_full_scale_from_the_reflector_matches_the_datasets_definition(reflector_session, calibration, rig):
    """The rig's full scale, measured from its calibration reflector (0.01 m², 5 cm up on a stand), against
    the training sets' own definition (``radar_full_scale`` of a PSF bank: the same reflector on the table
    plane at the aperture centre, ideal channels, no noise, peaks at half the full scale). The rig's
    channels carry the reference channel's gain |G_0| after calibration, so its full scale is |G_0| times
    the definition's."""
    m = measure_full_scale(reflector_session, calibration.params, rcs_m2=4 * np.pi * abs(REFLECTOR.amplitude_m) ** 2,
                           latency_s=calibration.latency.latency_s)
    bank = make_psf_bank(rig.cfg, (0.0,), np.random.default_rng(0), node_step_m=None)
    definition = radar_full_scale(bank) * abs(rig.errors.gains(8)[0])
    err_db = 20 * np.log10(m.full_scale / definition)
    print(f"\nfull scale measured {m.full_scale:.4g} (place correction {m.correction_db:+.2f} dB), "
          f"definition {definition:.4g}: {err_db:+.2f} dB")
    # what is left is mostly the rig's 0.1 mm arm noise (phase error 2k·0.1 mm ≈ 0.25 rad rms, a coherent
    # loss e^(−σ²/2) ≈ −0.27 dB that the definition's ideal scan does not have) and the place model
    assert abs(err_db) < 0.5
    # without the place correction the 5 cm stand alone would put it about 2 dB off
    assert abs(err_db - m.correction_db) > 1.5


def test_the_place_correction_follows_the_imaged_peaks(tmp_path):
    """The Σ z′²/R⁴ model against imaged peaks of one 0.01 m² point at 0, 5 and 10 cm above the table and
    6 cm off-centre (ideal channels, no noise, no table; the simulator's antennas have a cos^1.25 pattern
    that the model leaves out)."""
    cfg = default_config()
    ideal = HardwareErrors()
    peaks = {}
    for xyz in ((0.0, 0.0, 0.0), (0.0, 0.0, 0.05), (0.0, 0.0, 0.1), (0.06, 0.0, 0.0)):
        scene = Scene(points=(PointTarget.from_rcs(xyz, 1e-2),), table=None)
        path = tmp_path / f"p{len(peaks)}.mcap"
        write_session(simulate_scan(cfg, scene, errors=ideal, rng=np.random.default_rng(0), workers=2, noise=False),
                      path)
        img = image_session(open_session(path), latency_s=ideal.clocks.radar_arm_latency_s, heights_m=[xyz[2]]).final
        peaks[xyz] = refined_peak(np.abs(img.stack[0]))
    ref = (0.0, 0.0, 0.0)
    for xyz, tol_db in (((0.0, 0.0, 0.05), 0.1), ((0.0, 0.0, 0.1), 0.25), ((0.06, 0.0, 0.0), 0.25)):
        imaged = peaks[xyz] / peaks[ref]
        model = aperture_gain(cfg, xyz) / aperture_gain(cfg, ref)
        print(f"\n{xyz}: imaged ratio {imaged:.3f}, model {model:.3f} ({20 * np.log10(model / imaged):+.2f} dB)")
        assert abs(20 * np.log10(model / imaged)) < tol_db


def test_on_chip_gains_give_the_host_calibrated_image_level(reflector_session, calibration, rig, tmp_path):
    """The same scan with the calibration's gains applied by the radar (the printed comp line, scaled down
    together to fit Q15) images at the level of the host-calibrated one, which the full scale is
    measured on."""
    p = calibration.params
    comp = RangePhaseComp.from_channel_gains(p.range_bias_m, p.compensation(), rig.cfg.chirp.tx_order)
    res = simulate_scan(rig.cfg, calibration_scene(table=False), errors=rig.errors, rng=np.random.default_rng(1),
                        workers=2)
    chip = open_session(write_session(res, tmp_path / "chip.mcap", comp=comp))
    assert firmware_applies_gains(chip)
    k = chip_gain_scale(p, firmware_gains(chip))
    assert abs(abs(k) - 1) > 0.05                  # the Q15 scaling is real: without undoing it the level would move
    lat = calibration.latency.latency_s
    host = image_session(reflector_session, calibration=p, latency_s=lat, heights_m=[0.05]).calibrated
    onchip = image_session(chip, calibration=p, latency_s=lat, heights_m=[0.05]).calibrated
    a, b = refined_peak(np.abs(host.stack[0])), refined_peak(np.abs(onchip.stack[0]))
    print(f"\nhost-calibrated peak {a:.4g}, on-chip {b:.4g} ({20 * np.log10(b / a):+.3f} dB); Q15 scale {abs(k):.3f}")
    assert abs(20 * np.log10(b / a)) < 0.05


def test_latency_is_estimated_and_removed(calibration, rig, reflector_session, tmp_path_factory):
    true = rig.errors.clocks.radar_arm_latency_s
    est = calibration.latency.latency_s
    print(f"\ninjected radar-arm latency {true * 1e3:.3f} ms, estimated {est * 1e3:.3f} ms")
    assert abs(est - true) < 0.2e-3
    # removing it puts the chirps where they truly were; interpolating the 1 kHz poses at each chirp beats
    # taking the nearest arm sample (the paper's choice) — worst errors printed both ways
    frames, arm = radar_frames_from_session(reflector_session), pose_track_from_session(reflector_session)
    truth = reflector_session.truth["frames"]
    t_true = dict(zip(truth["frame_number"], np.asarray(truth["radar_xyz_m"])))
    worst = {}
    for method in ("interp", "nearest"):
        scan = synchronise(frames, arm, rig.cfg, latency_s=est, method=method)
        err = np.array([np.linalg.norm(scan.chirp_xyz_m[i] - t_true[f], axis=-1)
                        for i, f in enumerate(scan.frames.frame_number) if f in t_true])
        worst[method] = float(err.max())
        if method == "interp":
            # what is left is the arm's own 0.1 mm noise (true position vs reported), which no sync removes
            assert np.sqrt(np.mean(err ** 2)) < rig.errors.position_noise_std_m * 2.5
    noiseless = Rig(rig.cfg, dataclasses.replace(rig.errors, position_noise_std_m=0.0))
    s0 = open_session(noiseless.scan(calibration_scene(table=False), tmp_path_factory.mktemp("sync") / "s.mcap", 5,
                                     frame_indices=np.arange(100, 2300, 20)))
    f0, a0 = radar_frames_from_session(s0), pose_track_from_session(s0)
    t0 = dict(zip(s0.truth["frames"]["frame_number"], np.asarray(s0.truth["frames"]["radar_xyz_m"])))
    for method in ("interp", "nearest"):
        scan = synchronise(f0, a0, rig.cfg, latency_s=true, method=method)
        err = np.array([np.linalg.norm(scan.chirp_xyz_m[i] - t0[f], axis=-1)
                        for i, f in enumerate(scan.frames.frame_number) if f in t0])
        worst[f"{method}, no arm noise"] = float(err.max())
    print("worst chirp position error (um): " + ", ".join(f"{k} {v * 1e6:.1f}" for k, v in worst.items()))
    assert worst["interp, no arm noise"] < 10e-6
    assert worst["nearest, no arm noise"] > 3 * worst["interp, no arm noise"]


# ------------------------------------------------------------------------------------ item 3
N_PLACEMENTS = 20


@pytest.fixture(scope="module")
def bowl_rig(rig):
    """The default 161-frame passes (x resolution 4.4 mm) but 7 passes instead of 11 (6.8 cm in y):
    20 two-bowl scans stay affordable in `make test`; the diameter is measured along x."""
    return Rig(rig.cfg.replace(scan={"passes": 7}), rig.errors)


# the longest test (two bowls × 20 placements, scanned): the suite-wide 600 s timeout is a hang guard, and on a loaded 2-core
# machine this test alone has passed it (fresh-clone CI beside two training processes)
@pytest.mark.timeout(1800)
def test_bowl_diameters_over_random_placements(bowl_rig, calibration, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bowls")
    empty = open_session(bowl_rig.scan(empty_scene(), tmp / "empty.mcap", 100, workers=2))
    errs = bowl_diameter_errors(bowl_rig, calibration.params, empty, N_PLACEMENTS, np.random.default_rng(2026), tmp,
                                example_png=FIG / "bowls_placement0.png")
    med = {k: median_abs(v) for k, v in errs.items()}
    print("\nmedian |diameter error| over %d placements (cm): " % N_PLACEMENTS
          + ", ".join(f"{k} {v * 100:.2f}" for k, v in med.items()))
    save_cdf({k: np.nan_to_num(np.abs(np.asarray(v)), nan=0.1) * 100 for k, v in errs.items()},
             FIG / "bowl_diameter_cdf.png", "|diameter error| (cm)",
             f"bowl diameters along x, {N_PLACEMENTS} random placements")
    assert med["plastic, calibrated"] < 0.01 and med["glass, calibrated"] < 0.01
    assert med["plastic, uncalibrated"] > med["plastic, calibrated"]
    assert med["glass, uncalibrated"] > med["glass, calibrated"]


# ------------------------------------------------------------------------------------ item 4
NOISE_LEVELS_M = (0.1e-3, 0.5e-3, 1.0e-3)
N_SEEDS = 10


def test_image_quality_degrades_with_arm_noise(rig, calibration, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("noise")
    truth = np.asarray(REFLECTOR.position_m)
    rows, examples = {}, []
    for level in NOISE_LEVELS_M:
        r = rig.with_noise(level)
        m = []
        for seed in range(N_SEEDS):
            s = open_session(r.scan(calibration_scene(table=False), tmp / f"n{level}_{seed}.mcap", 300 + seed, workers=2))
            img = _reflector_image(s, calibration.params, calibration.latency.latency_s)
            a, x, y = _crop(img, truth)
            m.append((image_entropy(a), float(np.abs(a).max() / np.sqrt(np.mean(np.abs(img.image) ** 2)))))
            if seed == 0:
                examples.append(img)
        rows[level] = np.mean(m, axis=0)
    print("\narm noise (mm): mean entropy, peak-to-rms")
    for level, (ent, p2r) in rows.items():
        print(f"  {level * 1e3:.1f}: {ent:.3f}, {p2r:.1f}")
    ents = [rows[lv][0] for lv in NOISE_LEVELS_M]
    p2rs = [rows[lv][1] for lv in NOISE_LEVELS_M]
    assert ents[0] < ents[1] < ents[2]
    assert p2rs[0] > p2rs[1] > p2rs[2]
    save_image_grid(examples, [f"arm noise {lv * 1e3:.1f} mm" for lv in NOISE_LEVELS_M], FIG / "arm_noise.png",
                    extent_m=(-0.04, 0.04, -0.04, 0.04), suptitle="reflector image vs arm precision")


# ------------------------------------------------------------------------------------ item 6
def test_bad_sessions_are_clear_errors(rig, tmp_path, reflector_session):
    with SessionWriter(tmp_path / "radar_only.mcap", rig.cfg) as w:
        for m in reflector_session.radar_messages()[:50]:
            w.write_radar_frame(m.data, m.host_time_s, m.device_time_s)
    with pytest.raises(SessionError, match=r"no /arm/pose stream"):
        image_session(open_session(tmp_path / "radar_only.mcap"))
    # the arm's clock span does not overlap the radar's
    poses = reflector_session.poses()
    with SessionWriter(tmp_path / "disjoint.mcap", rig.cfg) as w:
        for m in reflector_session.radar_messages()[:200]:
            w.write_radar_frame(m.data, m.host_time_s, m.device_time_s)
        for p in poses[:100]:
            w.write_pose(int(p["seq"]), float(p["arm_time_s"]), float(p["host_time_s"]) + 3600.0, p["xyz_m"])
    with pytest.raises(SessionError, match=r"do not overlap"):
        image_session(open_session(tmp_path / "disjoint.mcap"))
    # frames with garbage only
    with SessionWriter(tmp_path / "garbage.mcap", rig.cfg) as w:
        w.write_radar_frame(b"\x00" * 700, 0.0, 0.0)
        for p in poses[:100]:
            w.write_pose(int(p["seq"]), float(p["arm_time_s"]), float(p["host_time_s"]), p["xyz_m"])
    with pytest.raises(SessionError, match=r"none of its 1 radar messages holds a valid frame"):
        image_session(open_session(tmp_path / "garbage.mcap"))
