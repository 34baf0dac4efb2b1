"""Gated range bins back to wavenumber samples (docs/design.md §3), and the gated path's SAR image.

Known answers: a point target's full windowed ADC chirp, FFT-ed and gated as on the firmware, rebuilds
to ``w[n_i] x[n_i]`` at ``n_i = i N / M`` (measured 1.2e-3 relative at R = 0.40 m, ≤ 2.1e-3 over
0.325–0.625 m, ≤ 6.6e-3 anywhere in the default gate); the gated image (M = 16) equals the full-band one
up to the 16× coarser k sampling (measured 0.34 % L2, 0.08 % of the peak at worst), of which the rebuild
itself contributes 1.1e-4.
"""
from __future__ import annotations

import numpy as np
import pytest

from fusegrasp.config import C, default_config, derive
from fusegrasp.radar.gated import gated_bins_to_wavenumber, range_gate, wavenumber_to_gated_bins
from fusegrasp.radar.sar import point_target_data, rma

DV = derive(default_config())
N = DV.num_samples
W = DV.window()                                   # periodic Hann (config default)
B0 = DV.cfg.gate.first_bin                        # 4
M = DV.cfg.gate.num_bins                          # 16
NI = DV.gate_sample_index                         # i N / M
n = np.arange(N)


def _chirp(range_m: float) -> np.ndarray:
    """Complex baseband ADC samples of a point target: exp(+j 2π f_b n / F_s), f_b = 2 R K / c."""
    fb = 2 * range_m * DV.slope_hz_per_s / C
    return np.exp(2j * np.pi * fb * n / DV.sample_rate_hz)


def _rebuild_error(range_m: float) -> float:
    x = _chirp(range_m)
    bins = np.fft.fft(W * x)[B0:B0 + M]
    s = gated_bins_to_wavenumber(bins, B0, N)
    ref = (W * x)[NI.astype(int)]
    return float(np.linalg.norm(s - ref) / np.linalg.norm(ref))


def test_gate_sample_index_is_integer_for_default():
    assert np.array_equal(NI, np.arange(M) * (N // M))


def test_point_target_rebuilds_windowed_chirp():
    assert _rebuild_error(0.40) < 2e-3                           # measured 1.21e-3
    mid = [_rebuild_error(r) for r in np.linspace(0.325, 0.625, 13)]
    assert max(mid) < 3e-3                                       # measured 2.1e-3
    whole = [_rebuild_error(r) for r in np.linspace(0.25, 0.70, 19)]
    assert max(whole) < 1e-2                                     # measured 6.6e-3 (R = 0.275 m, near the edge)
    # a target on a bin centre has no leakage past the gate (Hann's spectrum is 3 bins wide)
    assert _rebuild_error(10 * DV.range_resolution_m) < 1e-12
    # ... and one outside the gate does not rebuild
    assert _rebuild_error(1.2) > 0.5


def test_rebuilt_samples_sit_at_gate_freqs():
    """x[n_i] of the full-phase model exp(+j 2 k_n R) is exp(+j 2 k(f(n_i)) R): the rebuild's frequencies."""
    r = 0.43
    x = np.exp(2j * (2 * np.pi * DV.freqs_hz / C) * r)
    s = gated_bins_to_wavenumber(range_gate(x, B0, M, window=W), B0, N)
    ref = W[NI.astype(int)] * np.exp(2j * (2 * np.pi * DV.gate_freqs_hz / C) * r)
    assert np.linalg.norm(s - ref) / np.linalg.norm(ref) < 2e-3


def test_in_gate_spectrum_rebuilds_exactly():
    rng = np.random.default_rng(0)
    full = np.zeros(N, complex)
    full[B0:B0 + M] = rng.standard_normal(M) + 1j * rng.standard_normal(M)
    y = np.fft.ifft(full)                                        # a signal whose spectrum is all in the gate
    s = gated_bins_to_wavenumber(full[B0:B0 + M], B0, N)
    np.testing.assert_allclose(s, y[NI.astype(int)], atol=1e-15)


def test_round_trips_and_axis():
    rng = np.random.default_rng(1)
    bins = rng.standard_normal((8, M)) + 1j * rng.standard_normal((8, M))
    s = gated_bins_to_wavenumber(bins, B0, N)
    np.testing.assert_allclose(wavenumber_to_gated_bins(s, B0, N), bins, atol=1e-12)
    np.testing.assert_allclose(gated_bins_to_wavenumber(wavenumber_to_gated_bins(s, B0, N), B0, N), s, atol=1e-12)
    np.testing.assert_allclose(gated_bins_to_wavenumber(bins.T, B0, N, axis=0), s.T, atol=1e-15)
    np.testing.assert_allclose(wavenumber_to_gated_bins(s.T, B0, N, axis=0), bins.T, atol=1e-12)
    # non-integer n_i (N_fft not a multiple of M) and b0 >= M are handled by the same formula
    full = np.zeros(250, complex)
    full[21:33] = rng.standard_normal(12) + 1j * rng.standard_normal(12)
    y = np.fft.ifft(full)
    s2 = gated_bins_to_wavenumber(full[21:33], 21, 250)
    t = np.arange(12) * 250 / 12
    ref = np.array([np.sum(full * np.exp(2j * np.pi * np.arange(250) * ti / 250)) / 250 for ti in t])
    np.testing.assert_allclose(s2, ref, atol=1e-14)
    assert np.allclose(s2[0], y[0])


def test_range_gate_matches_numpy_fft():
    x = _chirp(0.37) * (1 + 0.1j)
    np.testing.assert_allclose(range_gate(x, B0, M, window=W), np.fft.fft(W * x)[B0:B0 + M], atol=1e-10)
    x2 = np.stack([x, 2 * x])
    np.testing.assert_allclose(range_gate(x2.T, B0, M, axis=0).T[1], 2 * np.fft.fft(x)[B0:B0 + M], atol=1e-9)


@pytest.mark.parametrize("args, message", [
    ((np.zeros(16), 250, 256), r"gate bins 250 … 265 must lie inside 0 … 255"),
    ((np.zeros(16), -1, 256), r"gate bins -1"),
    ((np.zeros(16), 0, 8), r"n_fft \(8\) must be at least the gate length M \(16\)"),
    ((np.zeros(16), 1.5, 256), r"first_bin must be an integer"),
    ((np.zeros(16), 0, 256.0), r"n_fft must be an integer"),
    ((np.array(1.0), 0, 256), r"at least one dimension"),
    ((np.array(["a"] * 16), 0, 256), r"numeric"),
])
def test_bad_inputs(args, message):
    for fn in (gated_bins_to_wavenumber, wavenumber_to_gated_bins):
        with pytest.raises(ValueError, match=message):
            fn(*args)


def test_bad_axis_and_gate():
    with pytest.raises(ValueError, match="axis 2 is out of range"):
        gated_bins_to_wavenumber(np.zeros((8, 16)), 0, 256, axis=2)
    with pytest.raises(ValueError, match="must lie inside"):
        range_gate(np.zeros(256), 250, 16)
    with pytest.raises(ValueError, match=r"window must have shape \(256,\)"):
        range_gate(np.zeros(256), 4, 16, window=np.ones(255))


def test_gated_image_matches_full_band_image():
    """Default 161 × 88 aperture, z0 = 0.40 m, three point targets: RMA of the full windowed band (256 k)
    vs RMA of the M = 16 samples rebuilt from the gate, at gate_freqs_hz."""
    x, y, z0, dx = DV.aperture_x_m, DV.aperture_y_m, 0.40, DV.dx_m
    pts = [(x[80], y[44], z0), (x[80] + 30 * dx, y[44] - 20 * dx, z0), (x[80] - 40 * dx, y[44] + 25 * dx, z0)]
    full = point_target_data(x, y, DV.freqs_hz, pts) * W                # w[n] x[n] on every position
    gated = gated_bins_to_wavenumber(range_gate(full, B0, M), B0, N)     # firmware gate → host rebuild
    assert gated.shape == (y.size, x.size, M)
    img_full = rma(full, x, y, DV.freqs_hz, z0)
    img_gate = rma(gated, x, y, DV.gate_freqs_hz, z0)
    # the k-sum over every 16th wavenumber is 1/16 of the full one
    scale = np.vdot(img_gate, img_full) / np.vdot(img_gate, img_gate)
    diff = img_gate * (N / M) - img_full
    rel_l2 = np.linalg.norm(diff) / np.linalg.norm(img_full)
    rel_peak = np.abs(diff).max() / np.abs(img_full).max()
    # the rebuild itself is almost exact: compare with the windowed samples taken directly at n_i
    img_direct = rma(full[:, :, NI.astype(int)], x, y, DV.gate_freqs_hz, z0)
    rebuild = np.linalg.norm(img_gate - img_direct) / np.linalg.norm(img_direct)
    print(f"\ngated (M = {M}) vs full-band image: fitted scale {abs(scale):.4f}, difference after N/M "
          f"{rel_l2 * 100:.2f} % (L2), {rel_peak * 100:.2f} % of the peak at worst; rebuild vs samples at n_i "
          f"{rebuild:.1e} (L2)")
    assert abs(scale - N / M) < 0.01 * N / M                              # measured 16.0007
    assert rel_l2 < 0.02                                                   # measured 0.0034
    assert rel_peak < 0.005                                                # measured 0.0008
    assert rebuild < 1e-3                                                  # measured 1.1e-4
