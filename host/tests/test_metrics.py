"""Known-answer tests of the radar image metrics (fusegrasp.radar.metrics)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fusegrasp.config import default_config, derive
from fusegrasp.radar.metrics import image_entropy, mainlobe_width, outer_diameter, peak_index, pslr_db
from fusegrasp.radar.sar import image_grid, point_target_data, rma

DV = derive(default_config())


def _sinc2d(ax, ay, n=(201, 301), d=1e-4, x0=0.0, y0=0.0):
    x = (np.arange(n[1]) - n[1] // 2) * d
    y = (np.arange(n[0]) - n[0] // 2) * d
    img = np.sinc((y[:, None] - y0) / ay) * np.sinc((x[None, :] - x0) / ax)
    return img, x, y


# ------------------------------------------------------------------------------------------ entropy

def test_entropy_known_values():
    assert image_entropy(np.ones((8, 16))) == pytest.approx(math.log(128))
    assert image_entropy(np.ones((8, 16)), base=2) == pytest.approx(7.0)
    spike = np.zeros((5, 5))
    spike[2, 3] = 4.0
    assert image_entropy(spike) == 0.0
    two = np.zeros((5, 5), complex)
    two[0, 0], two[4, 4] = 1.0, 1j                 # equal power → ln 2, whatever the phase
    assert image_entropy(two) == pytest.approx(math.log(2))
    # p = |I|² / Σ|I|²: amplitudes 1 and √3 → p = 1/4, 3/4
    expect = -(0.25 * math.log(0.25) + 0.75 * math.log(0.75))
    assert image_entropy(np.array([1.0, math.sqrt(3)])) == pytest.approx(expect)


def test_entropy_scale_invariant_and_lower_when_focused():
    rng = np.random.default_rng(0)
    img = rng.standard_normal((20, 30)) + 1j * rng.standard_normal((20, 30))
    assert image_entropy(7.5 * img) == pytest.approx(image_entropy(img))
    assert image_entropy(np.abs(img)) == pytest.approx(image_entropy(img))
    # a focused point-target image has lower entropy than a defocused one (wrong z0)
    x, y, f = DV.aperture_x_m[::2], DV.aperture_y_m[::2], DV.gate_freqs_hz
    d = point_target_data(x, y, f, [(0.0, 0.0, 0.4)])
    assert image_entropy(rma(d, x, y, f, 0.4)) < image_entropy(rma(d, x, y, f, 0.3)) - 0.5


def test_entropy_rejects_bad_input():
    with pytest.raises(ValueError, match="all zero"):
        image_entropy(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="NaN or inf"):
        image_entropy(np.array([1.0, np.nan]))
    with pytest.raises(ValueError, match="base must be"):
        image_entropy(np.ones(3), base=1)


# ------------------------------------------------------------------------------------ mainlobe, PSLR

def test_mainlobe_width_of_a_sinc():
    img, x, y = _sinc2d(ax=4e-3, ay=7e-3)
    wx, wy = mainlobe_width(img, x, y)
    assert wx == pytest.approx(0.8859 * 4e-3, rel=2e-3)        # |sinc| half power at ±0.4429
    assert wy == pytest.approx(0.8859 * 7e-3, rel=2e-3)
    wx6, _ = mainlobe_width(img, x, y, level_db=-6.0)
    assert wx6 == pytest.approx(1.2067 * 4e-3, rel=2e-3)       # half amplitude at ±0.6034
    # coarse sampling (3.6 px per width, like the default RMA grid) stays within a few per cent
    img_c, xc, yc = _sinc2d(ax=4.4e-3, ay=8e-3, n=(41, 61), d=1.2088e-3)
    wxc, wyc = mainlobe_width(img_c, xc, yc)
    assert wxc == pytest.approx(0.8859 * 4.4e-3, rel=0.05)
    assert wyc == pytest.approx(0.8859 * 8e-3, rel=0.05)


def test_mainlobe_width_around_a_chosen_peak():
    img, x, y = _sinc2d(ax=4e-3, ay=4e-3)
    sigma = 1e-3
    blob = 2 * np.exp(-((x[None, :] - 0.01) ** 2 + y[:, None] ** 2) / (2 * sigma ** 2))
    both = img + blob                                          # the global max is the (narrower) blob
    j, i = peak_index(both)
    assert x[i] == pytest.approx(0.01)
    u3 = math.sqrt(2 * math.log(10 ** (3 / 20)))               # Gaussian amplitude at -3 dB: u3 σ off centre
    assert mainlobe_width(both, x, y)[0] == pytest.approx(2 * u3 * sigma, rel=0.03)   # sinc sidelobe adds 1 %
    assert mainlobe_width(both, x, y, peak=(100, 150))[0] == pytest.approx(0.8859 * 4e-3, rel=0.01)


def test_pslr_known_values():
    img, x, y = _sinc2d(ax=4e-3, ay=7e-3)
    px, py = pslr_db(img)
    assert px == pytest.approx(-13.26, abs=0.05) and py == pytest.approx(-13.26, abs=0.05)
    # a Hann-weighted aperture: the DFT of a Hann window, finely zero-padded
    n, pad = 64, 64 * 32
    w = np.hanning(n)
    prof = np.abs(np.fft.fftshift(np.fft.fft(w, pad)))
    px, py = pslr_db(np.outer(prof, prof))
    assert px == pytest.approx(-31.5, abs=0.3) and py == pytest.approx(-31.5, abs=0.3)


def test_width_and_pslr_reject_bad_input():
    img, x, y = _sinc2d(ax=4e-3, ay=7e-3)
    with pytest.raises(ValueError, match="image edge"):
        mainlobe_width(img[95:106, 145:156], x[145:156], y[95:106])
    with pytest.raises(ValueError, match="no sidelobe"):
        pslr_db(img[95:106, 145:156])
    with pytest.raises(ValueError, match=r"x must have shape \(301,\)"):
        mainlobe_width(img, x[:-1], y)
    with pytest.raises(ValueError, match="strictly increasing"):
        mainlobe_width(img, x[::-1], y)
    with pytest.raises(ValueError, match="negative dB"):
        mainlobe_width(img, x, y, level_db=3.0)
    with pytest.raises(ValueError, match="outside the image"):
        pslr_db(img, peak=(500, 0))
    with pytest.raises(ValueError, match="2-D"):
        pslr_db(img[0])


def test_rma_point_target_metrics():
    """The default scan's centre target: 3 dB widths ≈ 4.4 mm × 8.1 mm, PSLR ≈ -13.3 dB."""
    x, y, f, z0 = DV.aperture_x_m, DV.aperture_y_m, DV.gate_freqs_hz, 0.40
    img = rma(point_target_data(x, y, f, [(x[80], y[44], z0)]), x, y, f, z0, upsample=4)
    xi, yi = image_grid(x, y, upsample=4)
    rx, ry = DV.cross_range_resolution_m()
    wx, wy = mainlobe_width(img, xi, yi)
    assert wx == pytest.approx(rx, rel=0.1) and wy == pytest.approx(ry, rel=0.1)
    assert all(-14.5 < v < -12.0 for v in pslr_db(img))


# ------------------------------------------------------------------------------------ outer diameter

def _grid(n=241, d=1e-3):
    c = (np.arange(n) - n // 2) * d
    return c, c


def test_outer_diameter_of_a_disc_with_linear_edge():
    x, y = _grid()
    r = np.hypot(x[None, :] - 0.004, y[:, None] + 0.002)
    a, ramp = 0.05, 0.004                                      # amplitude 1 → 0 linearly over a ± ramp
    img = np.clip((a + ramp - r) / (2 * ramp), 0, 1)
    # -6 dB (amplitude 0.501) lies at r = a + 0.0000 (≈ 2·ramp·(0.5 - 0.501)): diameter 2a
    assert outer_diameter(img, x, y) == pytest.approx(2 * a, abs=2e-5)
    assert outer_diameter(img, x, y, axis="y") == pytest.approx(2 * a, abs=2e-5)
    # -20 dB (0.1) lies further out: r = a + 0.8 ramp
    assert outer_diameter(img, x, y, threshold_db=-20) == pytest.approx(2 * (a + 0.8 * ramp), abs=2e-5)


def test_outer_diameter_of_a_broken_ring():
    """A ring (Gaussian rim, σ) with uneven brightness: the -6 dB edge sits at a + σ·sqrt(ln 2)·... outside."""
    x, y = _grid()
    r = np.hypot(x[None, :], y[:, None])
    theta = np.arctan2(y[:, None], x[None, :])
    a, sigma = 0.06, 0.003
    bright = 0.55 + 0.45 * np.cos(theta) ** 2                  # brightest at the x-extremes, dim at the top
    img = bright * np.exp(-((r - a) / sigma) ** 2)
    edge = a + sigma * math.sqrt(math.log(2))                  # exp(-u²) = 1/2
    # amplitude 0.5012 (-6 dB) rather than 0.5: u = sqrt(-ln 0.5012); linear interpolation on a 1 mm grid
    u = math.sqrt(-math.log(10 ** (-6 / 20)))
    assert outer_diameter(img, x, y) == pytest.approx(2 * (a + sigma * u), abs=1e-4)
    assert outer_diameter(img, x, y) == pytest.approx(2 * edge, abs=1e-4)
    # a second, brighter object is excluded by the roi
    other = 3 * np.exp(-((x[None, :] - 0.1) ** 2 + (y[:, None] - 0.1) ** 2) / (2 * sigma ** 2))
    assert outer_diameter(img + other, x, y, roi=(-0.08, 0.08, -0.08, 0.08)) == pytest.approx(2 * edge, abs=1e-4)


def test_outer_diameter_rejects_bad_input():
    x, y = _grid(41)
    with pytest.raises(ValueError, match="edge of the image"):
        outer_diameter(np.ones((41, 41)), x, y)
    with pytest.raises(ValueError, match="no signal"):
        outer_diameter(np.zeros((41, 41)), x, y)
    with pytest.raises(ValueError, match="axis must be one of 'x', 'y'"):
        outer_diameter(np.ones((41, 41)), x, y, axis="z")
    with pytest.raises(ValueError, match="holds no pixel"):
        outer_diameter(np.ones((41, 41)), x, y, roi=(1, 2, 1, 2))


def test_outer_diameter_of_imaged_bowl_rims():
    """RMA images of 10 cm and 12 cm rims (rings of point scatterers, 2 mm apart) at z0 = 0.40 m, gated
    band: the estimate is the diameter plus about the -6 dB mainlobe width along x (measured +5.9 mm and
    +5.7 mm against a 6.2 mm width)."""
    x, y, f, z0 = DV.aperture_x_m, DV.aperture_y_m, DV.gate_freqs_hz, 0.40
    pad = (160, 224)                                           # the rims reach past the 10.6 cm aperture in y
    xi, yi = image_grid(x, y, pad_to=pad)
    psf = rma(point_target_data(x, y, f, [(0.0, 0.0, z0)]), x, y, f, z0, pad_to=pad, upsample=2)
    w6 = mainlobe_width(psf, *image_grid(x, y, pad_to=pad, upsample=2), level_db=-6)[0]
    est = {}
    for diameter in (0.10, 0.12):
        a = diameter / 2
        npts = int(2 * np.pi * a / 0.002)
        th = np.arange(npts) * 2 * np.pi / npts
        pts = np.c_[a * np.cos(th), a * np.sin(th), np.full(npts, z0)]
        img = rma(point_target_data(x, y, f, pts), x, y, f, z0, pad_to=pad)
        est[diameter] = outer_diameter(img, xi, yi)
        assert est[diameter] - diameter == pytest.approx(w6, abs=1.5e-3)
        assert abs(est[diameter] - w6 - diameter) < 1.5e-3
    assert est[0.12] - est[0.10] == pytest.approx(0.02, abs=1e-3)
