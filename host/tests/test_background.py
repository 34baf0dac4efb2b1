"""Known-answer tests of fusegrasp.radar.background (paper appendix B, "workspace background cancellation").

Synthetic scene, per frame / channel / frequency (wavenumber domain, bistatic, DESIGN §3 signs):

* TX→RX coupling: a per-channel return at 1.5 cm, the same at every position;
* the table: a flat plane at z = 0 seen by specular reflection (image method: path |tx - mirror(rx)|),
  also the same at every position of a level raster;
* table clutter: a few point scatterers on the table (screw heads, edges): position-dependent;
* the object: a weak point scatterer 5 cm above the table.

The raster is the imaging one: 31 positions along x at λ/4, 3 passes of 8 channels (24 in y).
"""
from __future__ import annotations

import numpy as np
import pytest

from fusegrasp.config import C, default_config, derive
from fusegrasp.radar.background import (
    MODES,
    Background,
    coherent_residual_fraction,
    estimate_background,
    subtract_background,
)
from fusegrasp.radar.calibration import estimate_calibration, reference_signal

CFG = default_config().replace(scan={"nx": 31, "passes": 3})
D = derive(CFG)
TX, RX = D.channel_tx_rx_m
FREQS = D.gate_freqs_hz
Z0 = CFG.scan.z0_m
OBJECT = np.array([0.004, -0.002, 0.05])
CLUTTER = np.array([[0.03, 0.02, 0.0], [-0.025, -0.01, 0.0], [0.01, -0.03, 0.0]])


def raster_poses(dz=0.0, d=D):
    """(n_frames, 3) radar poses of the imaging raster (serpentine order does not matter here)."""
    X, Y = np.meshgrid(d.aperture_x_m, d.pass_y_m, indexing="ij")
    return np.stack([X.ravel(), Y.ravel(), np.full(X.size, Z0 + dz)], axis=-1)


def antennas(poses):
    return poses[:, None, :] + TX[None], poses[:, None, :] + RX[None]


def parts(poses, freqs=FREQS, rng=None):
    """Dict of the scene's components, each complex (n_frames, 8, nf)."""
    rng = rng or np.random.default_rng(0)
    tx, rx = antennas(poses)
    k = 2 * np.pi * freqs / C
    coupling_gain = 3.0 * np.exp(1j * rng.uniform(-np.pi, np.pi, 8))
    coupling = coupling_gain[None, :, None] * np.exp(2j * k * 0.015)[None, None, :] * np.ones((len(poses), 1, 1))
    mirror = rx * np.array([1.0, 1.0, -1.0])
    table = 2.0 * np.exp(1j * k * np.linalg.norm(tx - mirror, axis=-1)[..., None])
    clutter = sum(0.3 * reference_signal(p, freqs, tx, rx) for p in CLUTTER)
    target = 0.1 * reference_signal(OBJECT, freqs, tx, rx)
    return {"coupling": coupling, "table": table, "clutter": clutter, "target": target}


def noise(shape, sigma, rng):
    return sigma * (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2)


def backprojection_image(s, poses, z, half=0.02, n=21, freqs=FREQS):
    """Small direct-sum bistatic back-projection onto the plane at height z (test-side reference imager)."""
    tx, rx = antennas(poses)
    g = np.linspace(-half, half, n)
    img = np.zeros((n, n), complex)
    k = 2 * np.pi * freqs / C
    for iy, y in enumerate(g):
        pts = np.stack([g, np.full(n, y), np.full(n, z)], axis=-1)                     # (n, 3)
        path = (np.linalg.norm(pts[:, None, None] - tx[None], axis=-1)
                + np.linalg.norm(pts[:, None, None] - rx[None], axis=-1))              # (n, frames, 8)
        img[iy] = np.einsum("fvn,pfvn->p", s, np.exp(-1j * k * path[..., None]))
    return img


# ------------------------------------------------------------------------------------ complex mode

def test_complex_subtraction_removes_table_coupling_and_clutter_leaving_the_target():
    rng = np.random.default_rng(1)
    poses = raster_poses()
    p = parts(poses)
    empty = p["coupling"] + p["table"] + p["clutter"]
    sigma = 1e-3
    scan = empty + p["target"] + noise(empty.shape, sigma, rng)
    empty_meas = empty + noise(empty.shape, sigma, rng)
    bg = estimate_background(empty_meas, positions_m=poses)
    assert bg.mode == "complex" == MODES[0]
    out = subtract_background(scan, bg, positions_m=poses)
    err = np.linalg.norm(out - p["target"]) / np.linalg.norm(p["target"])
    assert err < 0.02                                   # only the two scans' noise (√2 σ / 0.1) is left
    assert np.linalg.norm(scan - p["target"]) / np.linalg.norm(p["target"]) > 30   # before: background ~36x the target
    # a plain aligned array works as the background too
    assert np.array_equal(subtract_background(scan, empty_meas), out)


def test_complex_residual_follows_two_sin_k_delta_for_a_height_misregistration():
    poses = raster_poses()
    for dz in (20e-6, 0.1e-3):
        table = parts(poses)["table"]
        table_shifted = parts(raster_poses(dz))["table"]            # the empty scan flew dz higher
        resid = subtract_background(table, estimate_background(table_shifted))
        measured = np.linalg.norm(resid) / np.linalg.norm(table)
        predicted = np.sqrt(np.mean(coherent_residual_fraction(dz, FREQS) ** 2))
        assert measured == pytest.approx(predicted, rel=0.02)
    assert coherent_residual_fraction(0.1e-3) == pytest.approx(0.26, abs=0.005)


def test_complex_mode_refuses_misaligned_positions():
    poses = raster_poses()
    empty = parts(poses)["table"]
    bg = estimate_background(empty, positions_m=poses)
    with pytest.raises(ValueError, match=r"misaligned by up to 0\.300 mm.*mode 'image'"):
        subtract_background(empty, bg, positions_m=poses + np.array([0.0, 0.0, 0.3e-3]))
    # within tolerance is fine, and the tolerance is the caller's
    subtract_background(empty, bg, positions_m=poses + 0.05e-3)
    with pytest.raises(ValueError, match="misaligned"):
        subtract_background(empty, bg, positions_m=poses + 0.05e-3, max_misregistration_m=0.01e-3)


def test_repeated_empty_scans_are_averaged():
    rng = np.random.default_rng(2)
    poses = raster_poses()
    empty = parts(poses)["table"]
    reps = np.stack([empty + noise(empty.shape, 0.1, rng) for _ in range(4)])
    bg = estimate_background(reps, scan_axis=0)
    assert bg.n_scans == 4 and bg.data.shape == empty.shape
    one = np.linalg.norm(reps[0] - empty)
    assert np.linalg.norm(bg.data - empty) == pytest.approx(one / 2, rel=0.1)     # σ / √4


# ------------------------------------------------------------------------------------ image mode

def test_image_mode_is_robust_to_misregistration_but_leaves_interference():
    poses = raster_poses()
    p = parts(poses)
    background = p["table"] + p["clutter"] + p["coupling"]
    p_shift = parts(raster_poses(0.1e-3))
    background_shifted = p_shift["table"] + p_shift["clutter"] + p_shift["coupling"]
    z = 0.0                                                       # image the table plane (clutter in focus)
    img_bg = backprojection_image(background, poses, z)
    img_bg_shifted = backprojection_image(background_shifted, poses, z)
    img_scan_shifted = backprojection_image(background_shifted + p["target"], poses, z)
    img_target = backprojection_image(p["target"], poses, z)

    # misregistered by 0.1 mm: complex subtraction leaves ~26 % of the background; image mode far less
    res_complex = np.abs(backprojection_image(
        subtract_background(background_shifted, estimate_background(background)), poses, z))
    res_image = subtract_background(img_bg_shifted, estimate_background(img_bg, mode="image"), clip=False)
    peak_bg = np.abs(img_bg).max()
    assert res_complex.max() > 0.15 * peak_bg
    assert np.abs(res_image).max() < 0.03 * peak_bg

    # but magnitude subtraction is not linear: the object's image is distorted where it overlaps
    # the background, while (aligned) complex subtraction returns it exactly
    out_img = subtract_background(img_scan_shifted, estimate_background(img_bg_shifted, mode="image"), clip=False)
    err_image = np.abs(out_img - np.abs(img_target)).max() / np.abs(img_target).max()
    out_cplx = backprojection_image(subtract_background(background_shifted + p["target"], background_shifted), poses, z)
    err_cplx = np.abs(np.abs(out_cplx) - np.abs(img_target)).max() / np.abs(img_target).max()
    assert err_cplx < 1e-9
    assert err_image > 0.05
    # clipping keeps the result a magnitude
    clipped = subtract_background(img_scan_shifted, estimate_background(img_bg_shifted, mode="image"))
    assert clipped.min() >= 0 and np.isrealobj(clipped)


# ------------------------------------------------------------------------------------ static mode

def _kept(out, target):
    """Share of the target's energy that survives, and the correlation of the result with it."""
    corr = abs(np.vdot(out, target)) / (np.linalg.norm(out) * np.linalg.norm(target))
    return np.linalg.norm(out) ** 2 / np.linalg.norm(target) ** 2, corr


def test_static_mode_removes_coupling_and_flat_table_without_an_empty_scan():
    # The default raster (161 x 88 positions, 19.5 x 10.6 cm): a target's aperture mean is small.
    full = raster_poses(d=derive(default_config()))
    pf = parts(full)
    scan_full = pf["coupling"] + pf["table"] + pf["target"]
    out_full = subtract_background(scan_full, estimate_background(scan_full, mode="static"))
    kept, corr = _kept(out_full, pf["target"])
    assert kept > 0.99 and corr > 0.99

    poses = raster_poses()
    p = parts(poses)
    scan = p["coupling"] + p["table"] + p["target"]
    bg = estimate_background(scan, mode="static")                  # from the object scan itself
    assert bg.data.shape == (1, 8, FREQS.size) and bg.aperture_axes == (0,)
    out = subtract_background(scan, bg)
    # what is left is the target minus its own aperture mean: exact ...
    expected = p["target"] - p["target"].mean(axis=0, keepdims=True)
    assert np.allclose(out, expected, atol=1e-9)
    # ... but on this small 3.7 x 2.9 cm raster a near-nadir target's phase hardly varies, so most of it
    # is "static" too and goes with the background: the mode's limit
    kept_small, _ = _kept(out, p["target"])
    assert kept_small < 0.5
    # it does not remove position-dependent clutter (that needs an empty scan, mode "complex")
    with_clutter = scan + p["clutter"]
    left = subtract_background(with_clutter, estimate_background(with_clutter, mode="static")) - expected
    assert np.linalg.norm(left) > 0.5 * np.linalg.norm(p["clutter"])
    # an empty scan's static background applies to another raster (no alignment needed)
    other = parts(raster_poses()[::2])
    bg_empty = estimate_background(p["coupling"] + p["table"], mode="static")
    out2 = subtract_background(other["coupling"] + other["table"] + other["target"], bg_empty)
    assert np.allclose(out2, other["target"], atol=1e-9)


# ------------------------------------------------------------------------------------ with calibration

def test_background_then_calibration_on_a_point_target_over_the_table():
    # The calibration reflector sits on the table, 2 cm above it: half a range bin from the table's
    # strong return. Subtracting the empty table first lets estimate_calibration see the reflector alone.
    rng = np.random.default_rng(3)
    nx, ny, l_ = 31, 24, 0.24
    X, Y = np.meshgrid(np.linspace(-l_ / 2, l_ / 2, nx), np.linspace(-l_ / 2, l_ / 2, ny), indexing="ij")
    poses = np.stack([X.ravel(), Y.ravel(), np.full(X.size, Z0)], axis=-1)
    freqs = D.freqs_hz[::8]
    tx, rx = antennas(poses)
    bin_delay = 1 / D.bandwidth_hz
    gains = rng.uniform(0.8, 1.2, 8) * np.exp(1j * rng.uniform(-np.pi, np.pi, 8))
    tau = rng.uniform(-0.3, 0.3, 8) * bin_delay
    err = gains[None, :, None] * np.exp(2j * np.pi * freqs * tau[None, :, None])   # the radar's channel errors
    target = np.array([0.01, 0.005, 0.02])
    p = parts(poses, freqs)
    empty = (p["coupling"] + 1.5 * p["table"]) * err
    cal_scan = empty + reference_signal(target, freqs, tx, rx) * err
    empty_meas = empty + noise(empty.shape, 0.01, rng)
    cal_meas = cal_scan + noise(empty.shape, 0.01, rng)
    clean = subtract_background(cal_meas, estimate_background(empty_meas))
    params = estimate_calibration(clean, freqs, tx, rx, range_window_m=(0.1, 0.8))
    assert np.linalg.norm(params.target_m - target) < 1e-3
    assert np.max(np.abs(params.delays_s - (tau - tau.mean()))) < 0.01 * bin_delay
    g = gains * np.exp(2j * np.pi * params.ref_freq_hz * tau)
    assert np.max(np.abs(np.angle(params.gains / (g / g[0]), deg=True))) < 2.0
    # without the subtraction the table's return wrecks the triangulation, and the diagnostics show it
    bad = estimate_calibration(cal_meas, freqs, tx, rx, range_window_m=(0.1, 0.8))
    assert np.linalg.norm(bad.target_m - target) > 5e-3
    assert min(bad.diagnostics["coherence"]) < min(params.diagnostics["coherence"])


# ------------------------------------------------------------------------------------ bad inputs

def test_bad_inputs_raise_value_errors_naming_the_problem():
    poses = raster_poses()
    empty = parts(poses)["table"]
    with pytest.raises(ValueError, match=r"mode: 'coherent' is not one of \('complex', 'image', 'static'\)"):
        estimate_background(empty, mode="coherent")
    nan = empty.copy()
    nan[1, 2, 3] = np.nan
    with pytest.raises(ValueError, match="empty: 1 non-finite"):
        estimate_background(nan)
    bg = estimate_background(empty)
    with pytest.raises(ValueError, match="data: 1 non-finite"):
        subtract_background(nan, bg)
    with pytest.raises(ValueError, match="same aperture grid"):
        subtract_background(empty[:-1], bg)
    with pytest.raises(ValueError, match="positions_m: expected shape"):
        estimate_background(empty, positions_m=poses[:-1])
    with pytest.raises(ValueError, match="positions_m: only used in mode 'complex'"):
        estimate_background(empty, mode="static", positions_m=poses)
    with pytest.raises(ValueError, match="image shape"):
        subtract_background(np.ones((5, 5)), estimate_background(np.ones((5, 6)), mode="image"))
    with pytest.raises(ValueError, match="static background"):
        subtract_background(empty[:, :4], estimate_background(empty, mode="static"))
    with pytest.raises(ValueError, match="aperture_axes"):
        estimate_background(empty, mode="static", aperture_axes=3)
    with pytest.raises(ValueError, match="background: expected a Background"):
        subtract_background(empty, "empty.mcap")
    with pytest.raises(ValueError, match="mode"):
        subtract_background(empty, Background("magnitude", empty))
