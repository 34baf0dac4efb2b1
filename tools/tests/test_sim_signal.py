"""Forward model: range bins, gated vs full band, gated vs ADC path, materials, channel errors, noise, ADC."""
import numpy as np
import pytest

from fusegrasp.config import default_config, derive
from fusegrasp.constants import C
from fusegrasp_sim.sim import (Bowl, Cuboid, Cylinder, FrontEnd, HardwareErrors, ModelOptions, PointTarget, Scene,
                                 Table, adc_samples, adc_to_complex, antenna_positions, default_facet_spacing_m,
                                 echo_samples, gated_samples, range_fft_gate_rebuild)
from fusegrasp_sim.sim.frontend import delay_for_range_bins
from fusegrasp_sim.sim.signal import _class_spectra, gate_noise_covariance
CFG = default_config()
D = derive(CFG)
SPACING = default_facet_spacing_m(D.freqs_hz.max())
NOSG = ModelOptions(sg_response=False)
RADAR = np.array([[0.0, 0.0, 0.40], [0.013, -0.004, 0.40], [-0.02, 0.01, 0.40]])


def _beat_bin(path_m):
    return D.slope_hz_per_s * path_m / C * D.num_samples / D.sample_rate_hz


def _paths(target, pos):
    tx, rx = antenna_positions(CFG, pos)
    return np.linalg.norm(target - tx, axis=-1)[..., None] + np.linalg.norm(target - rx, axis=-1)   # (F, 2, 4)


def test_point_target_adc_peaks_at_beat_bin():
    target = np.array([0.03, -0.02, 0.05])
    cs = Scene(points=(PointTarget.from_rcs(target, 0.01),), table=None).compile(SPACING)
    x, sat = adc_samples(CFG, cs, RADAR, rng=None, noise=False, coupling=False, quantise=False)
    m_true = _beat_bin(_paths(target, RADAR))
    pad = 64
    X = np.abs(np.fft.fft(x * D.window(), n=pad * D.num_samples, axis=-1))
    m_meas = X.argmax(axis=-1) / pad
    np.testing.assert_allclose(m_meas, m_true, atol=1.5 / pad)           # m = f_b N / F_s
    assert not sat.any()
    # the full pipeline (noise, coupling, 16-bit quantisation) keeps the target at the same integer bin
    q, _ = adc_samples(CFG, cs, RADAR, rng=np.random.default_rng(1))
    Xq = np.abs(np.fft.fft(adc_to_complex(q) * D.window(), axis=-1))
    assert np.all(Xq[..., 3:40].argmax(axis=-1) + 3 == np.round(m_true))


def test_gated_samples_are_the_full_band_samples_at_ni():
    cs = Scene(points=(PointTarget.from_rcs((0.01, 0.02, 0.0), 1.0), PointTarget.from_rcs((-0.05, 0.0, 0.1), 0.1)),
               table=None).compile(SPACING)
    full = echo_samples(CFG, cs, RADAR, D.freqs_hz)
    g = gated_samples(CFG, cs, RADAR, rng=None, noise=False, options=NOSG)
    ni = D.gate_sample_index.astype(int)
    expect = (full[..., ni] * D.window()[ni]).reshape(len(RADAR), 8, -1)
    np.testing.assert_allclose(g, expect, rtol=0, atol=2e-6 * np.abs(expect).max())   # float32 trig
    np.testing.assert_allclose(D.freqs_hz[ni], D.gate_freqs_hz)


def _bowl_scene():
    return Scene(objects=(Bowl((0.0, 0.0), 0.05, 0.05, 0.004, "soda_lime_glass"),
                          Cylinder((0.06, 0.03), 0.02, 0.06, "pmma")),
                 points=(PointTarget.from_rcs((-0.06, -0.04, 0.0), 1e-3),), table=Table())


def test_adc_path_and_gated_path_agree():
    """ADC → (S-G) → window → FFT → gate → rebuild reproduces the gated path; error from leakage only."""
    cs = _bowl_scene().compile(SPACING)
    g = gated_samples(CFG, cs, RADAR, rng=None, noise=False)               # S-G gain per scatterer (default)
    x, _ = adc_samples(CFG, cs, RADAR, rng=None, noise=False, coupling=False, quantise=False)
    rebuilt = range_fft_gate_rebuild(CFG, x, sg=True).reshape(g.shape)
    err = np.linalg.norm(rebuilt - g) / np.linalg.norm(g)
    print(f"gated vs ADC-path rebuild: relative error {err:.2e}")
    assert err < 5e-3                                                      # measured ≈ 1.7e-3
    # without the S-G on either side it is the same
    g0 = gated_samples(CFG, cs, RADAR, rng=None, noise=False, options=NOSG)
    r0 = range_fft_gate_rebuild(CFG, x, sg=False).reshape(g.shape)
    assert np.linalg.norm(r0 - g0) / np.linalg.norm(g0) < 5e-3


def _brute_force(cs, pos, freqs, opts, fe):
    """Straightforward evaluation of the same model: every facet, every frequency, np.exp, no culling."""
    tx, rx = antenna_positions(CFG, pos)
    spec = _class_spectra(cs, freqs)
    k = 2 * np.pi * freqs / C
    out = np.zeros(rx.shape[:3] + (len(freqs),), complex)
    gam_t = np.conj(cs.table.reflection(freqs)) if cs.table is not None else None
    paths = [(False, False, 1.0)]
    if opts.table_multipath and cs.table is not None:
        paths += [(False, True, gam_t), (True, False, gam_t), (True, True, gam_t ** 2)]
    for f in range(len(pos)):
        for c in range(rx.shape[1]):
            for mt, mr, extra in paths:
                t = tx[f, c] * [1, 1, -1 if mt else 1]
                rr = rx[f, c] * [1, 1, -1 if mr else 1]
                rc = rr.mean(0)
                use = cs.image_paths if (mt or mr) else np.ones(cs.num_facets, bool)
                P, N = cs.position_m[use], cs.normal[use]
                ut = (t - P) / np.linalg.norm(t - P, axis=1, keepdims=True)
                uc = (rc - P) / np.linalg.norm(rc - P, axis=1, keepdims=True)
                vis = (np.sum(ut * N, 1) > 0) & (np.sum(uc * N, 1) > 0)
                b = ut + uc
                lobe = np.where(vis, np.sum(b * N, 1) / np.linalg.norm(b, axis=1), 0.0)
                pat = (np.abs(ut[:, 2]) * np.abs(uc[:, 2])) ** fe.pattern_exponent
                dt = np.linalg.norm(t - P, axis=1)
                for r in range(rx.shape[2]):
                    dr = np.linalg.norm(rr[r] - P, axis=1)
                    a = cs.area_m2[use] * lobe * pat / (dt * dr)
                    ph = np.exp(1j * k[None] * (dt + dr)[:, None])
                    out[f, c, r] += np.sum(a[:, None] * spec[cs.spectral_class[use]] * ph, 0) * extra
            for q, amp in zip(cs.points_m, cs.point_amplitude_m):
                vt = tx[f, c] - q
                for r in range(rx.shape[2]):
                    vr = rx[f, c, r] - q
                    dt, dr = np.linalg.norm(vt), np.linalg.norm(vr)
                    pat = (abs(vt[2]) / dt * abs(vr[2]) / dr) ** fe.pattern_exponent
                    out[f, c, r] += amp * pat / (dt * dr) * np.exp(1j * k * (dt + dr))
    return out * fe.counts_per_field(freqs)


@pytest.mark.parametrize("freqs", ["gate", "full"])
def test_vectorised_model_matches_brute_force(freqs):
    scene = Scene(objects=(Cylinder((0.02, 0.0), 0.015, 0.04, "pmma"),
                           Cuboid((-0.03, 0.02), (0.03, 0.02, 0.02), "pet", wall_thickness_m=0.0006, yaw_rad=0.4)),
                  points=(PointTarget.from_rcs((0.0, -0.03, 0.01), 1e-3),), table=Table())
    cs = scene.compile(SPACING)
    f = D.gate_freqs_hz if freqs == "gate" else D.freqs_hz[::4]
    opts = ModelOptions(table_return=False)
    fe = FrontEnd()
    pos = np.array([[0.0, 0.0, 0.35], [0.05, 0.02, 0.35], [0.08, 0.03, 0.30]])
    ref = _brute_force(cs, pos, f, opts, fe)
    for chunk in (1, 10 ** 7):       # one frame per chunk / all frames in one chunk (pre-cull over a spread)
        got = echo_samples(CFG, cs, pos, f, options=opts, chunk_elements=chunk, workers=2)
        assert np.max(np.abs(got - ref)) < 1e-5 * np.max(np.abs(ref))


def test_table_return_image_method_level():
    """The table alone: conj(Γ_table)/L with L the TX → table → RX path (specular point under the radar)."""
    cs = Scene(table=Table()).compile(SPACING)
    pos = np.array([[0.0, 0.0, 0.4]])
    x = echo_samples(CFG, cs, pos, D.gate_freqs_hz)
    tx, rx = antenna_positions(CFG, pos)
    img = rx * [1, 1, -1]
    L = np.linalg.norm(tx[:, :, None] - img, axis=-1)[..., None]
    k = 2 * np.pi * D.gate_freqs_hz / C
    pat = (0.8 / L) ** (2 * FrontEnd().pattern_exponent)
    ref = np.conj(Table().reflection(D.gate_freqs_hz)) * pat * np.exp(1j * k * L) / L * FrontEnd().counts_per_field(
        D.gate_freqs_hz)
    np.testing.assert_allclose(x, ref, rtol=1e-6)


def test_glass_and_plastic_bowls_give_different_spectra():
    pos = np.array([[0.0, 0.0, 0.40]])
    spectra = {}
    for name, mat, t in (("glass4", "soda_lime_glass", 0.004), ("glass3", "soda_lime_glass", 0.003),
                         ("pp1", "polypropylene", 0.001)):
        cs = Scene(objects=(Bowl((0.0, 0.0), 0.06, 0.05, t, mat),), table=None).compile(SPACING)
        spectra[name] = echo_samples(CFG, cs, pos, D.freqs_hz[::8])[0].mean(axis=(0, 1))
    ratio_db = 20 * np.log10(np.abs(spectra["glass4"] / spectra["pp1"]))
    ratio_t = 20 * np.log10(np.abs(spectra["glass4"] / spectra["glass3"]))
    print(f"glass 4 mm / PP 1 mm echo: {ratio_db.min():.1f} … {ratio_db.max():.1f} dB over the band; "
          f"glass 4 mm / 3 mm: {ratio_t.min():.1f} … {ratio_t.max():.1f} dB")
    assert ratio_db.max() - ratio_db.min() > 3.0      # not a constant scale: the wall's Γ(f) differs
    assert ratio_t.max() - ratio_t.min() > 3.0        # and thickness changes it too


def test_injected_channel_delay_and_gain():
    cs = Scene(points=(PointTarget.from_rcs((0.0, 0.0, 0.0), 0.01),), table=None).compile(SPACING)
    pos = RADAR[:1]
    tau = np.zeros(8)
    tau[3] = delay_for_range_bins(0.3, D.range_resolution_m)
    gain = np.ones(8, complex)
    gain[5] = 2 * np.exp(1j * np.radians(30))
    err = HardwareErrors(channel_gain=tuple(gain), channel_delay_s=tuple(tau))
    clean = gated_samples(CFG, cs, pos, rng=None, noise=False)
    bad = gated_samples(CFG, cs, pos, rng=None, noise=False, errors=err)
    ratio = (bad[..., 1:] / clean[..., 1:])[0]                              # w[n_0] = 0 (Hann)
    slope = np.polyfit(D.gate_freqs_hz[1:], np.unwrap(np.angle(ratio[3])), 1)[0]
    assert slope == pytest.approx(2 * np.pi * tau[3], rel=1e-6)             # e^{+j 2π f τ}
    np.testing.assert_allclose(ratio[5], gain[5])
    np.testing.assert_allclose(np.delete(ratio, [3, 5], axis=0), 1.0)
    # on the ADC path the target moves by 0.3 range bins on channel 3
    pad = 64
    xs = [adc_samples(CFG, cs, pos, rng=None, noise=False, coupling=False, quantise=False, errors=e)[0]
          for e in (None, err)]
    peaks = [np.abs(np.fft.fft(x[0, 0, 3] * D.window(), n=pad * 256)).argmax() / pad for x in xs]
    assert peaks[1] - peaks[0] == pytest.approx(0.3, abs=0.03)


def test_noise_levels_gated_and_adc_consistent():
    fe = FrontEnd()
    sigma2 = fe.noise_rms_counts(D.sample_rate_hz) ** 2
    cs = Scene(table=None).compile(SPACING)
    pos = np.zeros((400, 3)) + [0, 0, 0.4]
    rng = np.random.default_rng(3)
    g = gated_samples(CFG, cs, pos, rng=rng)
    cov = gate_noise_covariance(CFG, sigma2)
    emp = np.einsum("fvi,fvj->ij", g, g.conj()) / (g.shape[0] * g.shape[1])
    np.testing.assert_allclose(np.diag(emp).real, np.diag(cov).real, rtol=0.1)
    x, _ = adc_samples(CFG, cs, pos[:100], rng=rng, coupling=False, quantise=False)
    assert np.var(x) == pytest.approx(sigma2, rel=0.05)
    r = range_fft_gate_rebuild(CFG, x)
    assert np.mean(np.abs(r) ** 2) == pytest.approx(np.trace(cov).real / cov.shape[0], rel=0.1)
    # link budget: thermal noise kT·F_s·NF at −20 dBm full scale is ≈ 5.5 counts rms
    assert fe.noise_rms_counts(D.sample_rate_hz) == pytest.approx(5.5, abs=0.2)


def test_coupling_quantisation_and_saturation():
    fe = FrontEnd(adc_bits=12)
    cs = Scene(table=None).compile(SPACING)
    x, sat = adc_samples(CFG, cs, RADAR[:1], rng=np.random.default_rng(0), frontend=fe)
    assert x.dtype == np.int16 and x.shape == (1, 2, 4, 256, 2)
    assert np.all(x % 16 == 0) and not sat.any()                             # 12-bit steps in 16-bit words
    X = np.abs(np.fft.fft(adc_to_complex(x) * D.window(), axis=-1))
    peak = X.argmax(axis=-1)
    assert np.all(D.range_of_bin(peak) <= 0.05)                              # coupling at 0 … 5 cm
    assert np.ptp(X.max(axis=-1)) > 0                                         # differs per channel
    big = Scene(points=(PointTarget.from_rcs((0, 0, 0.3), 1e3),), table=None).compile(SPACING)
    _, sat = adc_samples(CFG, big, RADAR[:1], rng=np.random.default_rng(0))
    assert sat.all()
