"""Known-answer tests of fusegrasp.radar.calibration (paper §III-A-2, Eq. 10–11) and the S-G wrapper.

Synthetic scans follow the module's model: a static point target p seen by channel v at frame i gives
``g_v · exp(+j k (|p - tx| + |p - rx|)) · exp(+j 2π f (τ_v + τ_b))`` with per-channel gains g_v, sub-bin
delays τ_v and a common delay τ_b = 2 b / c (range bias b). Poses are perturbed by 0.1 mm (per frame,
all axes) between the data and what the estimator is told.
"""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from fusegrasp.config import C, default_config, derive, parse_cfg, to_cfg_lines
from fusegrasp.radar.calibration import (
    CalibrationParams,
    apply_calibration,
    estimate_calibration,
    measure_ranges,
    reference_signal,
    triangulate_point_target,
)
from fusegrasp.radar.filtering import fast_time_filter, savgol

CFG = default_config()
D = derive(CFG)
TX, RX = D.channel_tx_rx_m                 # (8, 3) each, radar frame
BIN_DELAY = 1.0 / D.bandwidth_hz           # delay of one range bin (c / 2B in range)
FREQS_32 = D.freqs_hz[::8]                 # 32 samples over the full band
FREQS_GATE = D.gate_freqs_hz               # 16 gated samples (DESIGN §3)
Z0 = 0.40
TARGET = np.array([0.012, -0.007, 0.02])   # corner reflector 2 cm above the table, radar at 0.40 m
BIAS = 0.007                               # common range bias, metres
POSE_NOISE = 1e-4                          # 0.1 mm


def raster(nx=31, ny=24, lx=0.24, ly=0.24, z0=Z0):
    """(nx*ny, 3) radar poses on a regular raster centred at the origin (the calibration scan)."""
    X, Y = np.meshgrid(np.linspace(-lx / 2, lx / 2, nx), np.linspace(-ly / 2, ly / 2, ny), indexing="ij")
    return np.stack([X.ravel(), Y.ravel(), np.full(X.size, z0)], axis=-1)


def antennas(poses):
    return poses[:, None, :] + TX[None], poses[:, None, :] + RX[None]


def injected(rng):
    gains = rng.uniform(0.8, 1.2, 8) * np.exp(1j * rng.uniform(-np.pi, np.pi, 8))
    tau = rng.uniform(-0.3, 0.3, 8) * BIN_DELAY
    return gains, tau


def synth(poses, freqs, gains, tau, bias, target=TARGET, noise=0.0, rng=None):
    """Samples (n_frames, 8, nf) of the point target with channel errors; amplitude falls as 1/R²."""
    tx, rx = antennas(poses)
    ref = reference_signal(target, freqs, tx, rx)
    r = np.linalg.norm(target - (tx + rx) / 2, axis=-1)
    amp = (Z0 / r) ** 2
    total = tau + 2 * bias / C
    s = amp[..., None] * gains[None, :, None] * np.exp(2j * np.pi * freqs * total[None, :, None]) * ref
    if noise:
        s = s + noise * (rng.standard_normal(s.shape) + 1j * rng.standard_normal(s.shape)) / np.sqrt(2)
    return s


def true_gains(gains, tau, bias, ref_freq_hz, reference=0):
    """The injected gains in the estimator's convention (defined at ref_freq_hz, reference channel = 1)."""
    g = gains * np.exp(2j * np.pi * ref_freq_hz * (tau + 2 * bias / C))
    return g / g[reference]


def noisy(poses, rng):
    return poses + rng.normal(0.0, POSE_NOISE, poses.shape)


# ------------------------------------------------------------------------------------ ranges

@pytest.mark.parametrize("freqs", [D.freqs_hz, FREQS_32, FREQS_GATE], ids=["nf256", "nf32", "gate16"])
def test_measure_ranges_interpolation_error_below_a_micron(freqs):
    r_true = np.linspace(0.30, 0.50, 801)
    k = 2 * np.pi * freqs / C
    s = np.exp(2j * k[None] * r_true[:, None])
    r = measure_ranges(s, freqs, pad_factor=16)
    assert r.shape == r_true.shape
    assert np.max(np.abs(r - r_true)) < 1e-6


def test_measure_ranges_window_resolves_the_gate_ambiguity():
    # 16 gated samples: the profile repeats every 16 bins (≈ 0.666 m); a target at 0.70 m wraps.
    period = C / (2 * (FREQS_GATE[1] - FREQS_GATE[0]))
    s = np.exp(2j * (2 * np.pi * FREQS_GATE / C) * 0.70)
    assert measure_ranges(s, FREQS_GATE) == pytest.approx(0.70 - period, abs=1e-6)
    assert measure_ranges(s, FREQS_GATE, range_window_m=(0.15, 0.80)) == pytest.approx(0.70, abs=1e-6)


def test_measure_ranges_picks_the_strongest_target():
    k = 2 * np.pi * FREQS_32 / C
    s = 0.3 * np.exp(2j * k * 0.30) + np.exp(2j * k * 0.45)
    assert measure_ranges(s, FREQS_32) == pytest.approx(0.45, abs=2e-4)


# ------------------------------------------------------------------------------------ triangulation

def test_triangulation_recovers_target_and_bias_with_pose_noise():
    # 31 x 24 positions over 24 x 24 cm at z0 = 0.4 m; ranges exact, positions reported with 0.1 mm noise.
    rng = np.random.default_rng(7)
    poses = raster()
    d = np.linalg.norm(poses - TARGET, axis=1) + BIAS
    tri = triangulate_point_target(d, noisy(poses, rng))
    err = tri.position_m - TARGET
    assert np.linalg.norm(err) < 1e-3
    assert abs(tri.range_bias_m - BIAS) < 1e-3
    assert np.all(np.abs(err[:2]) < 0.2e-3)            # lateral: far better than height
    # the reported standard errors describe the actual error (z and bias are the weak directions)
    assert tri.position_std_m[2] < 0.3e-3 and tri.range_bias_std_m < 0.3e-3
    assert abs(err[2]) < 5 * tri.position_std_m[2]
    assert tri.residual_rms_m < 0.2e-3
    assert tri.z_bias_correlation > 0.99               # the two are strongly coupled even here


def test_triangulation_small_aperture_is_ill_conditioned_and_says_so():
    # The imaging raster's pitch (λ/4 x 8 channels) over 31 x 24 positions is only 3.7 x 2.8 cm:
    # the hyperbola's curvature is too weak to tell height from bias.
    rng = np.random.default_rng(3)
    poses = raster(31, 24, 30 * D.channel_pitch_m, 23 * D.channel_pitch_m)
    d = np.linalg.norm(poses - TARGET, axis=1) + BIAS
    tri = triangulate_point_target(d, noisy(poses, rng))
    assert tri.position_std_m[2] > 2e-3
    assert tri.z_bias_correlation > 0.999


def test_triangulation_exact_data_without_bias():
    poses = raster(9, 7, 0.1, 0.1)
    d = np.linalg.norm(poses - TARGET, axis=1)
    tri = triangulate_point_target(d, poses, fit_bias=False)
    assert np.max(np.abs(tri.position_m - TARGET)) < 1e-9
    assert tri.range_bias_m == 0.0 and tri.residual_rms_m < 1e-9


def test_triangulation_robust_loss_ignores_wrong_peaks():
    rng = np.random.default_rng(5)
    poses = raster(15, 12, 0.2, 0.2)
    d = np.linalg.norm(poses - TARGET, axis=1) + BIAS
    d[rng.choice(d.size, 8, replace=False)] += 0.04           # a few frames locked on the table
    tri = triangulate_point_target(d, poses, loss="cauchy")
    assert np.linalg.norm(tri.position_m - TARGET) < 1e-3


# ------------------------------------------------------------------------------------ estimate

@pytest.mark.parametrize("freqs", [FREQS_32, FREQS_GATE], ids=["nf32", "gate16"])
def test_estimate_calibration_recovers_injected_errors(freqs):
    rng = np.random.default_rng(11)
    gains, tau = injected(rng)
    poses = raster()
    s = synth(poses, freqs, gains, tau, BIAS, noise=0.05, rng=rng)
    tx, rx = antennas(noisy(poses, rng))
    p = estimate_calibration(s, freqs, tx, rx)

    assert np.linalg.norm(p.target_m - TARGET) < 1e-3
    # delays: zero-mean per-channel part; error < 1 % of a range bin (in practice ~1e-4)
    assert np.max(np.abs(p.delays_s - (tau - tau.mean()))) < 0.01 * BIN_DELAY
    # common bias: the injected bias plus the injected delays' mean, to the triangulation's height accuracy
    assert abs(p.range_bias_m - (BIAS + C * tau.mean() / 2)) < 1e-3
    g_true = true_gains(gains, tau, BIAS, p.ref_freq_hz)
    ratio = p.gains / g_true
    assert p.gains[0] == 1
    assert np.max(np.abs(np.angle(ratio, deg=True))) < 2.0
    assert np.max(np.abs(np.abs(ratio) - 1)) < 0.01
    assert np.min(p.diagnostics["coherence"]) > 0.9
    assert p.diagnostics["triangulation"]["position_std_m"][2] < 0.5e-3


def test_estimate_calibration_with_known_target_is_near_exact():
    rng = np.random.default_rng(2)
    gains, tau = injected(rng)
    poses = raster(15, 12, 0.2, 0.2)
    s = synth(poses, FREQS_32, gains, tau, BIAS)
    tx, rx = antennas(poses)
    p = estimate_calibration(s, FREQS_32, tx, rx, target_m=TARGET, reference_channel=3)
    assert p.diagnostics["triangulation"] is None
    assert np.max(np.abs(p.delays_s - (tau - tau.mean()))) < 1e-3 * BIN_DELAY
    assert abs(p.range_bias_m - (BIAS + C * tau.mean() / 2)) < 10e-6
    ratio = p.gains / true_gains(gains, tau, BIAS, p.ref_freq_hz, reference=3)
    assert p.gains[3] == 1 and np.max(np.abs(ratio - 1)) < 1e-3
    assert np.min(p.diagnostics["coherence"]) > 0.999


# ------------------------------------------------------------------------------------ apply

def _params_from_truth(gains, tau, bias, ref_freq_hz):
    return CalibrationParams(gains=true_gains(gains, tau, bias, ref_freq_hz), delays_s=tau - tau.mean(),
                             range_bias_m=bias + C * tau.mean() / 2, target_m=TARGET, ref_freq_hz=ref_freq_hz)


def _ideal(poses, freqs):
    return synth(poses, freqs, np.ones(8), np.zeros(8), 0.0)


def _rel_err_up_to_constant(x, ideal):
    alpha = np.vdot(ideal, x) / np.vdot(ideal, ideal)
    return np.linalg.norm(x - alpha * ideal) / np.linalg.norm(alpha * ideal)


def test_apply_calibration_with_true_params_restores_ideal_exactly():
    rng = np.random.default_rng(4)
    gains, tau = injected(rng)
    poses = raster(9, 8, 0.1, 0.1)
    s = synth(poses, FREQS_32, gains, tau, BIAS)
    before = s.copy()
    params = _params_from_truth(gains, tau, BIAS, float(FREQS_32.mean()))
    out = apply_calibration(s, params, FREQS_32)
    assert np.array_equal(s, before)                                 # pure
    assert _rel_err_up_to_constant(out, _ideal(poses, FREQS_32)) < 1e-10
    # other axis layouts give the same numbers
    alt = apply_calibration(np.moveaxis(s, (1, 2), (2, 0)), params, FREQS_32, channel_axis=2, freq_axis=0)
    assert np.allclose(np.moveaxis(alt, (2, 0), (1, 2)), out, rtol=0, atol=1e-12)


def test_estimated_calibration_transfers_to_gated_frequencies():
    # Calibrate on 32 samples of the full band, apply to the 16 gated samples of another scan.
    rng = np.random.default_rng(8)
    gains, tau = injected(rng)
    cal_poses = raster()
    s_cal = synth(cal_poses, FREQS_32, gains, tau, BIAS, noise=0.05, rng=rng)
    tx, rx = antennas(noisy(cal_poses, rng))
    params = estimate_calibration(s_cal, FREQS_32, tx, rx)

    scene = raster(21, 16, 0.1, 0.08)
    other = np.array([-0.02, 0.03, 0.0])
    s = synth(scene, FREQS_GATE, gains, tau, BIAS, target=other)
    raw_err = _rel_err_up_to_constant(s, synth(scene, FREQS_GATE, np.ones(8), np.zeros(8), 0.0, target=other))
    out = apply_calibration(s, params, FREQS_GATE)
    err = _rel_err_up_to_constant(out, synth(scene, FREQS_GATE, np.ones(8), np.zeros(8), 0.0, target=other))
    assert raw_err > 0.5
    assert err < 0.03                     # ≈ 1.7 %: the bias error left by the triangulated height (~0.2 mm)
    # each part matters: leaving out the bias (7 mm) or the sub-bin delays leaves > 10 % mismatch
    ideal = synth(scene, FREQS_GATE, np.ones(8), np.zeros(8), 0.0, target=other)
    assert _rel_err_up_to_constant(apply_calibration(s, params, FREQS_GATE, bias=False), ideal) > 0.1
    assert _rel_err_up_to_constant(apply_calibration(s, params, FREQS_GATE, delays=False), ideal) > 0.1


def test_comp_line_round_trips_through_parse_cfg_and_firmware_split():
    rng = np.random.default_rng(9)
    gains, tau = injected(rng)
    params = _params_from_truth(gains, tau, BIAS, float(FREQS_32.mean()))
    comp = params.comp((1, 3))
    lines = to_cfg_lines(CFG, comp)
    assert params.comp_line((1, 3)) in lines
    parsed = parse_cfg("\n".join(lines)).comp
    assert parsed.range_bias_m == pytest.approx(params.range_bias_m, abs=1e-5)
    coeffs = parsed.channel_gains((1, 3))                  # what the firmware multiplies each channel by
    scale = np.vdot(params.compensation(), coeffs) / np.vdot(params.compensation(), params.compensation())
    assert abs(scale.imag) < 1e-4 * abs(scale) and scale.real > 0
    assert np.max(np.abs(coeffs - scale * params.compensation())) < 2 ** -15 * 2
    assert np.max(np.abs(coeffs)) <= 1.0
    # TX2 (not used in the chirp order) stays the identity, up to the common scale
    tx2 = np.asarray(parsed.gains[4:8])
    assert np.allclose(tx2, tx2[0]) and abs(tx2[0].imag) < 1e-4

    # firmware applied the line (gains on chip), host removes delays and bias
    poses = raster(9, 8, 0.1, 0.1)
    s = synth(poses, FREQS_GATE, gains, tau, BIAS) * coeffs[None, :, None]
    out = apply_calibration(s, params, FREQS_GATE, gains=False)
    assert _rel_err_up_to_constant(out, _ideal(poses, FREQS_GATE)) < 1e-3


def test_params_to_dict_from_dict_round_trip():
    rng = np.random.default_rng(1)
    gains, tau = injected(rng)
    poses = raster(11, 9, 0.2, 0.2)
    s = synth(poses, FREQS_32, gains, tau, BIAS)
    tx, rx = antennas(poses)
    p = estimate_calibration(s, FREQS_32, tx, rx)
    text = json.dumps(p.to_dict())
    q = CalibrationParams.from_dict(json.loads(text))
    assert np.array_equal(q.gains, p.gains) and np.array_equal(q.delays_s, p.delays_s)
    assert q.range_bias_m == p.range_bias_m and np.array_equal(q.target_m, p.target_m)
    assert q.ref_freq_hz == p.ref_freq_hz and q.reference_channel == p.reference_channel
    assert q.diagnostics["triangulation"]["position_m"] == list(p.target_m)
    assert q.comp_line() == p.comp_line()
    with pytest.raises(ValueError, match="format"):
        CalibrationParams.from_dict({"gains": []})
    bad = p.to_dict()
    bad["delays_s"] = bad["delays_s"][:-1]
    with pytest.raises(ValueError, match="delays"):
        CalibrationParams.from_dict(bad)
    # the radar full scale: absent (older files), measured, or refused when not a positive number
    assert q.full_scale is None and CalibrationParams.from_dict({k: v for k, v in p.to_dict().items()
                                                                 if k != "full_scale"}).full_scale is None
    p = dataclasses.replace(p, full_scale=1.5e8)
    assert CalibrationParams.from_dict(json.loads(json.dumps(p.to_dict()))).full_scale == 1.5e8
    for v in (0, -1.0, "big", True, float("nan")):
        with pytest.raises(ValueError, match="full_scale"):
            CalibrationParams.from_dict({**p.to_dict(), "full_scale": v})


def _valid_calibration_dict() -> dict:
    gains, tau = injected(np.random.default_rng(3))
    d = _params_from_truth(gains, tau, BIAS, float(FREQS_32.mean())).to_dict()
    d["diagnostics"] = {"latency_s": 0.004}
    return d


def _set(d: dict, key: str, value) -> dict:
    """A copy of the calibration dict ``d`` with ``key`` (``gains``, ``gains.3``, ``diagnostics.latency_s``) set."""
    d = json.loads(json.dumps(d))
    *path, last = key.split(".")
    node = d
    for k in path:
        node = node[int(k)] if isinstance(node, list) else node[k]
    node[int(last) if isinstance(node, list) else last] = value
    return d


@pytest.mark.parametrize("key,value,match", [
    # out of the physical bounds (calibration_limits; tabled in docs/configuration.md)
    ("range_bias_m", 1e9, r"calibration.range_bias_m: 1e\+09 m is outside \[-0.5, 0.5\] m"),
    ("delays_s.2", 1.0, r"calibration.delays_s\[2\]: 1 s is outside \[-1e-09, 1e-09\] s"),
    ("ref_freq_hz", 0, r"calibration.ref_freq_hz: 0 Hz is outside \[6e\+10, 6.4e\+10\] Hz"),
    ("gains.1", [1e300, 0.0], r"calibration.gains\[1\]\[0\]: 1e\+300 is outside \[-100, 100\]"),
    ("gains.1", [1e-4, 0.0], r"calibration.gains\[1\]: magnitude: 0.0001 is outside \[0.01, 100\]"),
    ("target_m", [0.0, 0.0, 40.0], r"calibration.target_m\[2\]: 40 m is outside \[-2, 2\] m"),
    ("reference_channel", 8, r"calibration.reference_channel: 8 is outside \[0, 7\]"),
    ("diagnostics.latency_s", 30.0, r"calibration.diagnostics.latency_s: 30 s is outside \[-0.5, 0.5\] s"),
    # not finite
    ("range_bias_m", float("nan"), r"calibration.range_bias_m: nan m must be finite"),
    ("delays_s.0", float("inf"), r"calibration.delays_s\[0\]: inf s must be finite"),
    # wrong types: a one-line error naming the key, not a traceback
    ("range_bias_m", "abc", r"calibration.range_bias_m: expected a number, got 'abc'"),
    ("range_bias_m", None, r"calibration.range_bias_m: expected a number, got None"),
    ("ref_freq_hz", [62e9], r"calibration.ref_freq_hz: expected a number, got \[62000000000.0\]"),
    ("reference_channel", 1.5, r"calibration.reference_channel: expected an integer, got 1.5"),
    ("reference_channel", "0", r"calibration.reference_channel: expected an integer, got '0'"),
    ("gains", "x", r"calibration.gains: expected an array, got str"),
    ("gains.0", [1.0], r"calibration.gains\[0\]: expected 2 values, got 1"),
    ("gains.0", True, r"calibration.gains\[0\]: expected an array, got bool"),
    ("delays_s", [[0.0]] * 8, r"calibration.delays_s\[0\]: expected a number, got \[0.0\]"),
    ("target_m", {"x": 1}, r"calibration.target_m: expected an array, got dict"),
    ("diagnostics", [1, 2], r"calibration.diagnostics: expected a JSON object, got list"),
    ("diagnostics.latency_s", "4 ms", r"calibration.diagnostics.latency_s: expected a number, got '4 ms'"),
])
def test_calibration_values_are_type_and_range_checked(tmp_path, key, value, match):
    from fusegrasp.config import ConfigError
    from fusegrasp.radar.calibration import load_calibration

    bad = _set(_valid_calibration_dict(), key, value)
    with pytest.raises(ConfigError, match=match):
        CalibrationParams.from_dict(bad)
    path = tmp_path / "cal.json"
    path.write_text(json.dumps(bad))
    with pytest.raises(ConfigError, match=match + r".*\(in .*cal.json\)$"):
        load_calibration(path)


def test_documented_calibration_limits_are_the_ones_enforced():
    """Each bound of the calibration table in docs/configuration.md: the value at it loads, just
    outside it is refused naming the key."""
    import re
    from pathlib import Path

    from fusegrasp.config import ConfigError

    doc = (Path(__file__).resolve().parents[2] / "docs" / "configuration.md").read_text()
    block = re.search(r"<!-- limits:calibration -->\n(.*?)<!-- /limits:calibration -->", doc, re.S).group(1)
    rows = {}
    for line in block.splitlines()[2:]:
        key, lo, hi = (cell.strip() for cell in line.strip("|").split("|")[:3])
        rows[key.strip("`")] = (float(lo), float(hi))
    # where in the file each documented number sits (the second entry of an array)
    paths = {"delays_s[i]": "delays_s.1", "range_bias_m": "range_bias_m",
             "target_m[i]": "target_m.1", "ref_freq_hz": "ref_freq_hz", "diagnostics.latency_s": "diagnostics.latency_s"}
    assert set(rows) == set(paths) | {"gains[i][0], gains[i][1]", "gains[i] magnitude"}
    good = _valid_calibration_dict()
    for key, (lo, hi) in rows.items():
        for bound, outside in ((lo, -1), (hi, 1)):
            beyond = bound + outside * max(abs(bound), 1e-12) * 1e-3
            if key.startswith("gains"):   # a real gain: its magnitude is its real part
                at, out = _set(good, "gains.1", [bound, 0.0]), _set(good, "gains.1", [beyond, 0.0])
                name = "gains[1]" if "magnitude" in key else "gains[1][0]"
            else:
                at, out, name = _set(good, paths[key], bound), _set(good, paths[key], beyond), paths[key]
                name = re.sub(r"\.(\d+)", r"[\1]", name)
            CalibrationParams.from_dict(at)
            with pytest.raises(ConfigError, match=r"is outside") as info:
                CalibrationParams.from_dict(out)
            assert info.value.key.startswith(f"calibration.{name}"), (key, str(info.value))


def test_calibration_file_that_cannot_be_read_names_the_file(tmp_path):
    from fusegrasp.config import ConfigError
    from fusegrasp.radar.calibration import load_calibration

    good = tmp_path / "good.json"
    good.write_text(json.dumps(_valid_calibration_dict()))
    params = load_calibration(good)
    assert params.n_channels == 8 and params.diagnostics["latency_s"] == 0.004
    (tmp_path / "dir.json").mkdir()
    cases = {"missing.json": (None, r"missing.json: calibration file does not exist"),
             "dir.json": (None, r"dir.json: is a directory, not a calibration file"),
             "latin1.json": (b'{"format": "caf\xe9"}', r"latin1.json:1: byte 0xe9 at offset 15 is not UTF-8"),
             "broken.json": (b'{"gains": [1, 2,\n', r"broken.json:2: not valid JSON: Expecting value"),
             "deep.json": (b"[" * 100_000, r"deep.json: not valid JSON: maximum recursion depth"),
             "digits.json": (b"[" + b"9" * 5000 + b"]", r"digits.json: not valid JSON: Exceeds the limit"),
             "list.json": (b"[]", r"calibration: expected a JSON object, got list \(in .*list.json\)")}
    for name, (content, match) in cases.items():
        if content is not None:
            (tmp_path / name).write_bytes(content)
        with pytest.raises(ConfigError, match=match):
            load_calibration(tmp_path / name)


# ------------------------------------------------------------------------------------ bad inputs

def test_bad_inputs_raise_value_errors_naming_the_problem():
    poses = raster(5, 4, 0.1, 0.1)
    s = synth(poses, FREQS_32, np.ones(8), np.zeros(8), 0.0)
    tx, rx = antennas(poses)
    with pytest.raises(ValueError, match="tx_m"):
        estimate_calibration(s, FREQS_32, tx[:, :4], rx)
    with pytest.raises(ValueError, match="freqs_hz"):
        estimate_calibration(s, FREQS_32[:-1], tx, rx)
    with pytest.raises(ValueError, match="uniformly"):
        estimate_calibration(s, FREQS_32 ** 1.01, tx, rx)
    nan = s.copy()
    nan[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="samples.*non-finite"):
        estimate_calibration(nan, FREQS_32, tx, rx)
    with pytest.raises(ValueError, match="reference_channel"):
        estimate_calibration(s, FREQS_32, tx, rx, reference_channel=8)
    with pytest.raises(ValueError, match="samples: expected shape"):
        estimate_calibration(s[0], FREQS_32, tx, rx)
    with pytest.raises(ValueError, match="window"):
        measure_ranges(s, FREQS_32, window="hamming")
    with pytest.raises(ValueError, match="range_window_m"):
        measure_ranges(s, FREQS_32, range_window_m=(0.5, 0.4))
    with pytest.raises(ValueError, match="phase_centres_m"):
        triangulate_point_target(np.ones(10), np.zeros((9, 3)))
    with pytest.raises(ValueError, match="ranges_m.*non-finite"):
        triangulate_point_target(np.full(10, np.nan), np.zeros((10, 3)))
    params = _params_from_truth(np.ones(8), np.zeros(8), 0.0, float(FREQS_32.mean()))
    with pytest.raises(ValueError, match="channel axis"):
        apply_calibration(s[:, :4], params, FREQS_32)
    with pytest.raises(ValueError, match="frequency axis"):
        apply_calibration(s, params, FREQS_GATE)
    with pytest.raises(ValueError, match="channel_axis"):
        apply_calibration(s, params, FREQS_32, channel_axis=5)


# ------------------------------------------------------------------------------------ S-G filter

def test_savgol_complex_is_real_and_imaginary_parts_filtered():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((3, 64)) + 1j * rng.standard_normal((3, 64))
    from scipy.signal import savgol_filter
    y = savgol(x, 7, 2, axis=-1)
    assert np.allclose(y, savgol_filter(x.real, 7, 2) + 1j * savgol_filter(x.imag, 7, 2))
    assert np.allclose(savgol(x.T, 7, 2, axis=0), y.T)
    with pytest.raises(ValueError, match="non-finite"):
        savgol(np.array([1.0, np.nan, 2.0, 3.0, 4.0]), 3, 1)


def test_fast_time_filter_removes_dc_keeps_beat_tone_and_can_be_disabled():
    n = np.arange(256)
    beat = np.exp(2j * np.pi * 10 * n / 256)                   # a target in bin 10
    x = 3.0 + 0.5j + beat
    y = fast_time_filter(x, 7, 2)
    assert abs(y.mean()) < 1e-3
    assert np.max(np.abs(y[8:-8] - beat[8:-8])) < 0.02         # S-G(7, 2) passes a low beat frequency
    z = fast_time_filter(x, 0, 2)
    assert np.allclose(z, beat) and z is not x
