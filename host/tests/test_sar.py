"""Known-answer tests of the SAR image formers (fusegrasp.radar.sar).

Point targets are synthesised straight from docs/design.md §6's data model (``point_target_data``) with the
default configuration's frequencies (every 8th of the 256: 32 samples over the full 3.6 GHz band) and
the aperture pitch (λ/4 in x and y). Small apertures keep back-projection (the slow reference) fast.
"""
from __future__ import annotations

import numpy as np
import pytest

from fusegrasp.config import C as CONFIG_C
from fusegrasp.config import default_config, derive
from fusegrasp.radar import sar
from fusegrasp.radar.metrics import mainlobe_width, pslr_db
from fusegrasp.radar.sar import backprojection, image_coordinates, image_grid, point_target_data, rma

DV = derive(default_config())
FREQS = DV.freqs_hz[::8]                 # 32 uniform samples over the full band
DX = DV.dx_m                             # λ/4 pitch, x and y
NX, NY = 41, 32
X = (np.arange(NX) - 20) * DX            # x[20] = 0
Y = (np.arange(NY) - 16) * DX            # y[16] = 0
Z0 = 0.10                                # small aperture → small z0 keeps the targets resolved
#: pixel offsets (ix, iy) of three targets from (x[20], y[16]); far enough apart not to pull each other's peaks
OFFSETS = [(0, 0), (12, -8), (-13, 9)]
TARGETS = [(X[20 + a], Y[16 + b], Z0) for a, b in OFFSETS]


def _local_peak(img, xi, yi, px, py, radius_m=3.5 * DX):
    """(x, y) of the largest |img| within radius of (px, py)."""
    m = np.abs(img)
    sel = (np.abs(xi[None, :] - px) <= radius_m) & (np.abs(yi[:, None] - py) <= radius_m)
    j, i = np.unravel_index(np.argmax(np.where(sel, m, -1)), m.shape)
    return xi[i], yi[j]


def _corr(a, b):
    a, b = np.abs(a).ravel(), np.abs(b).ravel()
    a, b = a / a.max(), b / b.max()
    return float(a @ b / np.sqrt((a @ a) * (b @ b)))


@pytest.fixture(scope="module")
def data():
    return point_target_data(X, Y, FREQS, TARGETS)


@pytest.fixture(scope="module")
def img_rma(data):
    return rma(data, X, Y, FREQS, Z0)


@pytest.fixture(scope="module")
def img_bp(data):
    return backprojection(data, X, Y, FREQS, Z0)


# ------------------------------------------------------------------------------------- focusing

def test_speed_of_light_matches_config():
    assert sar.C == CONFIG_C


@pytest.mark.parametrize("which", ["rma", "bp"])
def test_on_grid_targets_focus_on_their_pixel(which, img_rma, img_bp):
    img = img_rma if which == "rma" else img_bp
    assert img.shape == (NY, NX)
    for px, py, _ in TARGETS:
        fx, fy = _local_peak(img, X, Y, px, py)
        assert abs(fx - px) < 1e-9 and abs(fy - py) < 1e-9, (which, (px, py), (fx, fy))


@pytest.mark.parametrize("which", ["rma", "bp"])
def test_off_grid_targets_focus_within_one_pixel(which):
    rng = np.random.default_rng(3)
    pts = [(X[20 + a] + rng.uniform(-0.5, 0.5) * DX, Y[16 + b] + rng.uniform(-0.5, 0.5) * DX, Z0)
           for a, b in OFFSETS]
    d = point_target_data(X, Y, FREQS, pts)
    img = rma(d, X, Y, FREQS, Z0) if which == "rma" else backprojection(d, X, Y, FREQS, Z0)
    for px, py, _ in pts:
        fx, fy = _local_peak(img, X, Y, px, py)
        assert abs(fx - px) <= DX and abs(fy - py) <= DX, (which, (px, py), (fx, fy))


def test_rma_matches_backprojection(img_rma, img_bp):
    # normalised magnitude correlation over the whole image (every pixel is within ~2 cm of a target)
    whole = _corr(img_rma, img_bp)
    # ... and around each target separately
    around = []
    for a, b in OFFSETS:
        win = (slice(max(16 + b - 6, 0), 16 + b + 7), slice(max(20 + a - 6, 0), 20 + a + 7))
        around.append(_corr(img_rma[win], img_bp[win]))
    print(f"\nRMA vs back-projection magnitude correlation: whole image {whole:.4f}, "
          f"around each target {' / '.join(f'{c:.4f}' for c in around)}")
    assert whole >= 0.95
    assert min(around) >= 0.95


def test_scale_unit_point_target():
    """BP gives nf * positions exactly; the RMA gives nf * sum(z0²/R²) (stationary phase), same phase."""
    d = point_target_data(X, Y, FREQS, [(0.0, 0.0, Z0)])
    b = backprojection(d, X, Y, FREQS, Z0)[16, 20]
    a = rma(d, X, Y, FREQS, Z0, precision="double")[16, 20]
    assert b == pytest.approx(NX * NY * FREQS.size, rel=1e-9)
    r2 = X[None, :] ** 2 + Y[:, None] ** 2 + Z0 ** 2
    expect = FREQS.size * np.sum(Z0 ** 2 / r2)
    assert abs(a) == pytest.approx(expect, rel=0.05)
    assert abs(np.angle(a)) < 0.15


def test_resolution_matches_theory_default_aperture():
    """Centre target, default 161 × 88 aperture at z0 = 0.4 m: 3 dB widths ≈ 0.886 λc z0 / (2 L) per axis."""
    x, y = DV.aperture_x_m, DV.aperture_y_m
    z0 = 0.40
    p = (x[80], y[44], z0)
    d = point_target_data(x, y, FREQS, [p])
    img = rma(d, x, y, FREQS, z0, upsample=4)
    xi, yi = image_grid(x, y, upsample=4)
    lam = sar.C / DV.centre_freq_hz              # λc at the band's centre (61.99 GHz)
    rx = 0.886 * lam * z0 / (2 * x.size * DV.dx_m)
    ry = 0.886 * lam * z0 / (2 * y.size * DV.channel_pitch_m)
    assert rx == pytest.approx(4.4e-3, abs=0.1e-3) and ry == pytest.approx(8.06e-3, abs=0.1e-3)
    wx, wy = mainlobe_width(img, xi, yi)
    print(f"\n3 dB width, centre target, 161 x 88 at z0 = 0.40 m: x {wx * 1e3:.2f} mm ({wx / rx:.3f}x theory "
          f"{rx * 1e3:.2f} mm), y {wy * 1e3:.2f} mm ({wy / ry:.3f}x theory {ry * 1e3:.2f} mm)")
    assert wx == pytest.approx(rx, rel=0.15)        # measured: 1.03 rx
    assert wy == pytest.approx(ry, rel=0.15)        # measured: 1.02 ry
    px_, py_ = pslr_db(img)
    assert -14.5 < px_ < -12.0 and -14.5 < py_ < -12.0   # sinc: -13.26 dB
    # Hann over the aperture: wider mainlobe (≈ 1.63× for a Hann-weighted sinc), far lower sidelobes
    img_h = rma(d, x, y, FREQS, z0, upsample=4, window="hann")
    wxh, wyh = mainlobe_width(img_h, xi, yi)
    assert 1.4 < wxh / wx < 1.9 and 1.4 < wyh / wy < 1.9
    assert max(pslr_db(img_h)) < -25.0


def _subpixel_peak(img, xi, yi):
    """(x, y) of the magnitude peak, refined by a parabola through the log-magnitudes either side per axis
    (exact for a peak symmetric about its sample, as a point on a pixel centre gives)."""
    m = np.log(np.abs(img))
    j, i = np.unravel_index(np.argmax(m), m.shape)

    def vertex(a, b, c):
        return 0.5 * (a - c) / (a - 2 * b + c)

    return (xi[i] + vertex(*m[j, i - 1:i + 2]) * (xi[1] - xi[0]),
            yi[j] + vertex(*m[j - 1:j + 2, i]) * (yi[1] - yi[0]))


@pytest.mark.parametrize("steps", [(0, 2), (5, 8), (-20, -14), (40, 20), (-60, 28), (10, -28)])
def test_default_grid_does_not_bias_off_centre_peaks(steps):
    """One point target 2-34 mm off centre (on a pixel centre, default 161 × 88 aperture at z0 = 0.4 m),
    imaged at the defaults, peaks within 0.02 mm of the truth: the FFT grid's periodic copies of the target
    are far enough away that their point-spread tails do not pull the peak (on the aperture's own FFT
    grid they sat 0.11 m away in y and shifted the peak by up to 0.18 mm)."""
    x, y = DV.aperture_x_m, DV.aperture_y_m
    z0 = 0.40
    p = (x[80 + steps[0]], y[44 + steps[1]], z0)
    img = rma(point_target_data(x, y, FREQS, [p]), x, y, FREQS, z0)
    assert img.shape == (y.size, x.size)
    px_, py_ = _subpixel_peak(img, x, y)
    print(f"\npeak position error at the defaults, target {(p[0] - x[80]) * 1e3:+.1f} / {(p[1] - y[44]) * 1e3:+.1f} mm "
          f"off centre (x / y): |error| x {abs(px_ - p[0]) * 1e3:.4f} mm, y {abs(py_ - p[1]) * 1e3:.4f} mm")
    assert abs(px_ - p[0]) < 0.02e-3 and abs(py_ - p[1]) < 0.02e-3


def test_alternating_geometries_keep_their_phase_factors(monkeypatch):
    """Two geometries used in turn stay cached (a quadrant each, so both fit a limit that one full grid of
    factors would nearly fill): the second round computes no phase factors, and results do not change."""
    d = point_target_data(X, Y, FREQS, TARGETS)
    pad = (96, 96)                                            # periods >= z0 at both depths: no extra padding
    full_grid = pad[0] * pad[1] * FREQS.size * 8              # one depth's factors on the whole grid (complex64)
    calls = []
    real = sar._phase_factors
    monkeypatch.setattr(sar, "_phase_factors", lambda *a: calls.append(a[3]) or real(*a))
    sar.clear_phase_cache()
    sar.set_phase_cache_limit(int(1.5 * full_grid))
    try:
        first = [rma(d, X, Y, FREQS, z, pad_to=pad) for z in (Z0, 0.09)]
        computed = len(calls)
        again = [rma(d, X, Y, FREQS, z, pad_to=pad) for z in (Z0, 0.09)]
    finally:
        sar.set_phase_cache_limit(sar.PHASE_CACHE_DEFAULT_BYTES)
        sar.clear_phase_cache()
    assert computed > 0 and set(calls) == {Z0, 0.09}
    assert len(calls) == computed                               # no recomputation in the second round
    for a, b in zip(first, again):
        np.testing.assert_array_equal(a, b)


def test_transfer_function_is_eq8():
    """An impulse at the first aperture position has a flat spectrum, so the image's 2-D spectrum is the
    RMA's transfer function itself: pi z0 / (j k dx dy) exp(-j kz z0) where 4k² >= kx² + ky², 0 elsewhere."""
    nx, ny = 96, 84                                           # FFT-friendly, periods >= z0: no internal padding
    x, y = np.arange(nx) * DX, np.arange(ny) * DX
    f = np.array([60.2e9, 61.0e9])
    d = np.zeros((ny, nx, 2), complex)
    d[0, 0, 0] = 1.0                                          # one frequency only
    img = rma(d, x, y, f, Z0, precision="double")
    spec = np.fft.fft2(img)
    k = 2 * np.pi * f[0] / sar.C
    kx = 2 * np.pi * np.fft.fftfreq(nx, DX)
    ky = 2 * np.pi * np.fft.fftfreq(ny, DX)
    kz2 = 4 * k ** 2 - kx[None, :] ** 2 - ky[:, None] ** 2
    prop = kz2 >= 0
    assert 0.2 < (~prop).mean() < 0.5                         # dx = λ/4 at 62 GHz: corners are evanescent at 60.2
    expect = np.where(prop, np.pi * Z0 / (1j * k * DX * DX) * np.exp(-1j * np.sqrt(np.abs(kz2)) * Z0), 0)
    np.testing.assert_allclose(spec, expect, atol=1e-9 * np.abs(expect).max())


# ------------------------------------------------------------------------------------- options

def test_chunked_equals_unchunked(data, img_rma):
    ref = rma(data, X, Y, FREQS, Z0, chunk=FREQS.size, workers=1)
    scale = np.abs(ref).max()
    for kw in ({"chunk": 1}, {"chunk": 7}, {"chunk": 7, "workers": 2}, {"chunk": 5, "workers": 3}, {}):
        out = rma(data, X, Y, FREQS, Z0, **kw)
        assert np.max(np.abs(out - ref)) <= 1e-5 * scale, kw
    dbl = rma(data, X, Y, FREQS, Z0, precision="double", chunk=3)
    assert dbl.dtype == np.complex128 and img_rma.dtype == np.complex64
    assert np.max(np.abs(dbl - ref)) <= 1e-5 * scale


def test_phase_cache_does_not_change_results(data, img_rma):
    sar.set_phase_cache_limit(0)
    try:
        out = rma(data, X, Y, FREQS, Z0)
    finally:
        sar.set_phase_cache_limit(sar.PHASE_CACHE_DEFAULT_BYTES)
    assert np.max(np.abs(out - img_rma)) <= 1e-6 * np.abs(img_rma).max()


def test_z_planes_focus_best_at_the_true_depth(data, img_rma):
    zs = np.array([0.07, 0.085, 0.10, 0.115, 0.13])
    stack = rma(data, X, Y, FREQS, Z0, z_planes=zs)
    assert stack.shape == (zs.size, NY, NX)
    peak = np.abs(stack).max(axis=(1, 2))
    assert np.argmax(peak) == 2
    assert peak[0] < peak[1] < peak[2] > peak[3] > peak[4]         # falls off on both sides
    assert peak[2] > 1.1 * max(peak[1], peak[3])                   # measured 1.25 (range cell c/2B = 4.2 cm)
    # a plane of the stack is the single-plane image at its depth, on the same FFT grid (the stack's grid
    # spans its deepest plane; a field of view wider than that makes both grids the same)
    wide = (112, 112)
    one = rma(data, X, Y, FREQS, Z0, pad_to=wide)
    np.testing.assert_allclose(rma(data, X, Y, FREQS, Z0, z_planes=zs, pad_to=wide)[2], one,
                               atol=1e-6 * np.abs(one).max())
    assert _corr(stack[2], img_rma) > 0.999
    # a single target at another depth: the stack's sharpest plane moves with it
    d2 = point_target_data(X, Y, FREQS, [(0.0, 0.0, 0.115)])
    assert np.argmax(np.abs(rma(d2, X, Y, FREQS, Z0, z_planes=zs)).max(axis=(1, 2))) == 3


def test_z_stack_height_map_finds_a_point_between_planes():
    from fusegrasp.radar.aperture import Aperture
    from fusegrasp.radar.imaging import image_from_aperture, peak_height_map

    h_true = 0.034                                     # 3.4 cm above the table, between the 1 cm planes
    d = point_target_data(X, Y, FREQS, [(0.0, 0.0, Z0 - h_true)])
    ap = Aperture(d, X, Y, FREQS, Z0, np.ones((NY, NX), bool), np.zeros(3))
    heights = np.arange(0.0, 0.0701, 0.01)
    im = image_from_aperture(ap, pad_to=None, heights_m=heights)
    j, i = np.unravel_index(np.argmax(np.abs(im.image)), im.image.shape)
    assert (i, j) == (20, 16)
    assert abs(im.height_m[j, i] - h_true) < 0.003        # plane quantisation alone: 4 mm
    assert image_from_aperture(ap, pad_to=None).height_m is None
    # the parabola's vertex, checked on a synthetic stack; peaks on the end planes are not refined
    prof = np.exp(-((heights - 0.047) / 0.03) ** 2)
    st = np.stack([prof, prof[::-1]], axis=1)[:, :, None]   # (nz, 2, 1)
    hm = peak_height_map(st, heights)
    assert abs(hm[0, 0] - 0.047) < 0.002 and abs(hm[1, 0] - 0.023) < 0.002
    edge = np.linspace(1, 0, heights.size)[:, None, None]
    assert peak_height_map(edge, heights)[0, 0] == 0.0
    with pytest.raises(ValueError, match="does not match"):
        peak_height_map(st, heights[:-1])


def test_top_height_map_finds_the_weaker_return_above_the_table():
    from fusegrasp.radar.imaging import top_height_map

    h = np.arange(0.0, 0.1601, 0.01)
    table = np.exp(-(h / 0.03) ** 2)                        # the table-plane return, decaying upwards
    top = 0.1 * np.exp(-((h - 0.114) / 0.02) ** 2)           # an object's top, 20 dB weaker
    cols = np.stack([table + top, table, table + 0.1 * np.exp(-((h - 0.01) / 0.02) ** 2)], axis=1)[:, :, None]
    out = top_height_map(cols, h)
    assert abs(out[0, 0] - 0.114) < 0.003                   # the brightest plane would say 0
    assert np.isnan(out[1, 0])                             # nothing above the table
    assert np.isnan(out[2, 0])                             # a bump below min_height_m does not count
    assert np.isnan(top_height_map(cols, h, prominence_db=40)[0, 0])
    assert np.isnan(top_height_map(cols, h, min_magnitude=0.2)[0, 0])      # the top is 0.1: below the floor


def test_smooth_top_map_averages_dense_tops_and_drops_isolated_ones():
    from fusegrasp.radar.imaging import smooth_top_map

    t = np.full((30, 30), np.nan)
    t[5:15, 5:15] = 0.10
    t[5:15:2, 5:15:2] = np.nan                         # speckle: a quarter of the object's pixels miss
    t[8, 8] = 0.14
    t[25, 25] = 0.12                                   # an isolated sidelobe "top"
    out = smooth_top_map(t, size=5, min_share=0.5)
    assert np.isfinite(out[10, 10]) and abs(out[10, 10] - 0.10) < 0.005      # hole filled, near 10 cm
    assert out[8, 8] < 0.12                                                # outlier pulled towards its neighbours
    assert np.isnan(out[25, 25]) and np.isnan(out[0, 0])
    assert np.isnan(smooth_top_map(np.full((9, 9), np.nan))).all()


def test_padding_keeps_peaks_in_place_and_widens_the_field_of_view(data, img_rma):
    pad = (64, 96)
    img = rma(data, X, Y, FREQS, Z0, pad_to=pad)
    xi, yi = image_grid(X, Y, pad_to=pad)
    assert img.shape == pad and xi.shape == (96,) and yi.shape == (64,)
    assert np.allclose(np.diff(xi), DX) and np.allclose(np.diff(yi), DX)
    # the aperture sits in the middle of the padded grid
    ox, oy = (96 - NX) // 2, (64 - NY) // 2
    np.testing.assert_allclose(xi[ox:ox + NX], X, atol=1e-12)
    np.testing.assert_allclose(yi[oy:oy + NY], Y, atol=1e-12)
    for px, py, _ in TARGETS:
        fx, fy = _local_peak(img, xi, yi, px, py)
        assert abs(fx - px) < 1e-9 and abs(fy - py) < 1e-9
    assert _corr(img[oy:oy + NY, ox:ox + NX], img_rma) > 0.95
    # a target outside the aperture's footprint, inside the padded field of view, images in place
    far = (X[-1] + 15 * DX, Y[0] - 10 * DX, Z0)
    img2 = rma(point_target_data(X, Y, FREQS, [far]), X, Y, FREQS, Z0, pad_to=pad)
    j, i = np.unravel_index(np.argmax(np.abs(img2)), img2.shape)
    assert abs(xi[i] - far[0]) <= DX and abs(yi[j] - far[1]) <= DX
    # the back-projection on the same padded grid agrees
    win = (slice(max(j - 10, 0), j + 11), slice(i - 10, min(i + 11, pad[1])))
    bp2 = backprojection(point_target_data(X, Y, FREQS, [far]), X, Y, FREQS, Z0, x_img=xi[win[1]],
                         y_img=yi[win[0]])
    assert _corr(img2[win], bp2) > 0.95


def test_upsample_interpolates_the_same_image(data, img_rma):
    img = rma(data, X, Y, FREQS, Z0, upsample=3)
    xi, yi = image_grid(X, Y, upsample=3)
    assert img.shape == (3 * (NY - 1) + 1, 3 * (NX - 1) + 1) == (yi.size, xi.size)
    assert xi[0] == pytest.approx(X[0]) and xi[-1] == pytest.approx(X[-1])
    # every 3rd sample is the coarse image (Fourier interpolation passes through the samples)
    np.testing.assert_allclose(img[::3, ::3], img_rma, atol=2e-6 * np.abs(img_rma).max())
    # back-projection on the same upsampled, padded grid agrees
    p = (0.37 * DX, -0.41 * DX, Z0)
    d = point_target_data(X, Y, FREQS, [p])
    up = rma(d, X, Y, FREQS, Z0, upsample=4, pad_to=(NY + 1, NX + 1))
    xu, yu = image_grid(X, Y, upsample=4, pad_to=(NY + 1, NX + 1))
    win = (slice(32, 97), slice(50, 115))                       # ±8 coarse pixels around the target
    bp = backprojection(d, X, Y, FREQS, Z0, x_img=xu[win[1]], y_img=yu[win[0]])
    assert _corr(up[win], bp) > 0.95


def test_upsampled_peak_locates_off_grid_targets():
    """On a 64 × 64 aperture (mainlobe ≈ 2.3 px) the upsample=4 peak is within a fine pixel of the truth
    (measured ≤ 0.14 coarse pixels over random offsets and paddings)."""
    n = 64
    x = y = (np.arange(n) - n // 2) * DX
    rng = np.random.default_rng(7)
    for pad in (None, (n + 1, n + 1), (96, 80)):
        p = (rng.uniform(-0.5, 0.5) * DX, rng.uniform(-0.5, 0.5) * DX, Z0)
        up = rma(point_target_data(x, y, FREQS, [p]), x, y, FREQS, Z0, upsample=4, pad_to=pad)
        xu, yu = image_coordinates(x, y, up.shape, upsample=4)
        j, i = np.unravel_index(np.argmax(np.abs(up)), up.shape)
        assert abs(xu[i] - p[0]) <= DX / 4 and abs(yu[j] - p[1]) <= DX / 4, (pad, p)


def test_window_matches_backprojection(data):
    a = rma(data, X, Y, FREQS, Z0, window="hann")
    b = backprojection(data, X, Y, FREQS, Z0, window="hann")
    assert _corr(a, b) > 0.95
    w = np.outer(np.hanning(NY), np.hanning(NX))
    np.testing.assert_allclose(rma(data, X, Y, FREQS, Z0, window=w), a, atol=1e-5 * np.abs(a).max())
    assert _corr(a, rma(data, X, Y, FREQS, Z0)) < 0.99       # the window changes the image


def test_image_coordinates_and_grid_agree():
    for pad, up in ((None, 1), ((40, 50), 1), ((40, 50), 3), (None, 2)):
        xg, yg = image_grid(X, Y, pad_to=pad, upsample=up)
        shape = (yg.size, xg.size)
        xc, yc = image_coordinates(X, Y, shape, upsample=up)
        np.testing.assert_array_equal(xc, xg)
        np.testing.assert_array_equal(yc, yg)
        assert rma(np.zeros((NY, NX, 2), complex), X, Y, FREQS[:2], Z0, pad_to=pad, upsample=up).shape == shape
    xg, yg = image_grid(X, Y)
    np.testing.assert_allclose(xg, X, atol=1e-15)
    np.testing.assert_allclose(yg, Y, atol=1e-15)
    with pytest.raises(ValueError, match="upsample=3"):
        image_coordinates(X, Y, (32, 41), upsample=3)


def test_gated_frequency_grid_images(data):
    """M = 16 wavenumbers at gate_freqs_hz (every 16th over the band) focus like the full band."""
    gf = DV.gate_freqs_hz
    d = point_target_data(X, Y, gf, TARGETS)
    img = rma(d, X, Y, gf, Z0)
    for px, py, _ in TARGETS:
        fx, fy = _local_peak(img, X, Y, px, py)
        assert abs(fx - px) < 1e-9 and abs(fy - py) < 1e-9


def test_real_and_complex64_inputs_accepted():
    d = point_target_data(X, Y, FREQS, [(0.0, 0.0, Z0)])
    a = rma(d, X, Y, FREQS, Z0)
    b = rma(d.astype(np.complex64), X, Y, FREQS, Z0)
    np.testing.assert_allclose(a, b, atol=1e-5 * np.abs(a).max())
    assert np.isfinite(rma(d.real, X, Y, FREQS, Z0)).all()


# ------------------------------------------------------------------------------------- bad inputs

def _good():
    return dict(data=np.zeros((NY, NX, 4), complex), x=X, y=Y, freqs=FREQS[:4], z0=Z0)


BAD = [
    ({"data": np.zeros((NY, NX), complex)}, r"3-D \(ny, nx, nf\)"),
    ({"data": np.zeros((NX, NY, 4), complex)}, r"does not match \(len\(y\), len\(x\), len\(freqs\)\)"),
    ({"data": np.zeros((NY, NX, 5), complex)}, r"does not match"),
    ({"data": np.full((NY, NX, 4), np.nan, complex)}, r"data contains NaN or inf"),
    ({"data": np.where(np.arange(4) == 2, np.inf, 0.0) * np.ones((NY, NX, 4))}, r"data contains NaN or inf"),
    ({"data": np.zeros((NY, NX, 4), object)}, r"numeric"),
    ({"x": X[:1], "data": np.zeros((NY, 1, 4))}, r"x needs at least 2 positions"),
    ({"x": np.r_[X[:10], X[10:] + 0.1 * DX]}, r"x must be uniformly spaced"),
    ({"y": Y[::-1]}, r"y must be strictly increasing"),
    ({"y": Y.reshape(2, -1)}, r"y must be a 1-D array"),
    ({"x": np.r_[X[:-1], np.nan]}, r"x contains NaN or inf"),
    ({"freqs": np.array([60e9, 61e9, 61.5e9, 63e9])}, r"freqs must be uniformly spaced"),
    ({"freqs": -FREQS[:4]}, r"freqs must be positive"),
    ({"freqs": FREQS[:4][::-1]}, r"freqs must be strictly increasing"),
    ({"z0": 0.0}, r"z0 must be a finite depth > 0"),
    ({"z0": -0.4}, r"z0 must be a finite depth > 0"),
    ({"z0": np.inf}, r"z0 must be a finite depth > 0"),
    ({"z0": np.array([0.1, 0.2])}, r"z0 must be a real scalar"),
    ({"window": "kaiser"}, r"window must be one of 'rect', 'hann', 'hamming', 'blackman'"),
    ({"window": np.ones((NX, NY))}, r"window array must be real with shape \(ny, nx\)"),
    ({"window": -np.ones((NY, NX))}, r"non-negative"),
    ({"pad_to": (NY - 1, NX)}, r"pad_to .* must be at least the aperture size"),
    ({"pad_to": (64,)}, r"pad_to must be an int or a pair"),
    ({"upsample": 0}, r"upsample must be an integer >= 1"),
    ({"upsample": 1.5}, r"upsample must be an integer >= 1"),
]
BAD_RMA_ONLY = [
    ({"precision": "half"}, r"precision must be one of 'single', 'double'"),
    ({"chunk": 0}, r"chunk must be an integer >= 1"),
    ({"workers": 0}, r"workers must be >= 1, or -1"),
    ({"z_planes": []}, r"z_planes must be a non-empty 1-D"),
    ({"z_planes": [0.1, -0.2]}, r"z_planes must be finite depths > 0"),
]


@pytest.mark.parametrize("change, message", BAD + BAD_RMA_ONLY)
def test_rma_rejects_bad_inputs(change, message):
    kw = _good()
    kw.update(change)
    with pytest.raises(ValueError, match=message):
        rma(kw.pop("data"), kw.pop("x"), kw.pop("y"), kw.pop("freqs"), kw.pop("z0"), **kw)


@pytest.mark.parametrize("change, message", BAD + [
    ({"x_img": np.zeros(3)}, r"x_img and y_img must be given together"),
    ({"x_img": np.zeros(3), "y_img": np.array([np.nan])}, r"y_img must be a non-empty finite real 1-D"),
])
def test_backprojection_rejects_bad_inputs(change, message):
    kw = _good()
    kw.update(change)
    with pytest.raises(ValueError, match=message):
        backprojection(kw.pop("data"), kw.pop("x"), kw.pop("y"), kw.pop("freqs"), kw.pop("z0"), **kw)


def test_backprojection_explicit_pixels(data, img_bp):
    out = backprojection(data, X, Y, FREQS, Z0, x_img=X[15:26], y_img=Y[10:20])
    np.testing.assert_allclose(out, img_bp[10:20, 15:26], rtol=1e-10, atol=1e-9 * np.abs(img_bp).max())
