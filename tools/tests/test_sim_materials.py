"""Materials and ITU-R P.2040 slab reflection against docs/references.md's numbers."""
import numpy as np
import pytest

from fusegrasp_sim.sim.materials import (MATERIALS, C, db, first_null_thickness_m, get_material,
                                           half_space_reflection, slab_reflection, slab_transmission)


@pytest.mark.parametrize("name, expect_db", [("soda_lime_glass", -7.3), ("pet", -11.4), ("pmma", -12.6),
                                             ("polypropylene", -14.0)])
def test_half_space_reflection_matches_facts(name, expect_db):
    r = get_material(name).reflection(62e9)
    assert abs(db(r)[0] - expect_db) < 0.15


def test_soda_lime_loss_tangent_from_itu_sigma():
    g = get_material("glass")
    sigma = 0.0036 * 62 ** 1.3394
    assert g.sigma_s_per_m(62e9) == pytest.approx(sigma)
    assert g.loss_tangent(62e9) == pytest.approx(0.041, abs=0.001)
    assert g.eps_c(62e9).imag < 0                    # ITU convention: loss is a negative imaginary part


def test_2mm_soda_lime_wall_sweeps_as_in_facts():
    g = get_material("soda_lime_glass")
    got = db(g.reflection([60e9, 62e9, 64e9], 0.002))
    np.testing.assert_allclose(got, [-18.5, -12.4, -8.5], atol=0.1)


@pytest.mark.parametrize("name, eps, null_mm", [("soda_lime_glass", 6.31, 0.96), ("pet", 3.0, 1.40),
                                                ("pmma", 2.6, 1.50), ("polypropylene", 2.27, 1.61)])
def test_first_null_thickness(name, eps, null_mm):
    d = first_null_thickness_m(eps, 62e9)
    assert d * 1e3 == pytest.approx(null_mm, abs=0.01)
    m = get_material(name)
    thick = np.linspace(0.3 * d, 1.7 * d, 2001)
    refl = np.array([abs(m.reflection(62e9, t)[0]) for t in thick])
    assert abs(thick[refl.argmin()] - d) < 0.01 * d       # the slab formula's null sits at λ/(2√ε')
    assert refl.min() < 0.2 * abs(m.reflection(62e9)[0])      # glass's loss keeps its null shallowest


def test_thin_plastic_is_flat_in_band_and_thickness_matters():
    pp = get_material("pp")
    f = np.linspace(60.2e9, 63.8e9, 33)
    r = db(pp.reflection(f, 0.0005))
    assert r.max() - r.min() < 1.0
    # 0.5 mm (towards the quarter-wave peak) vs 1.5 mm (near the 1.61 mm null): thickness, not only material
    assert db(pp.reflection(62e9, 0.0005))[0] - db(pp.reflection(62e9, 0.0015))[0] > 10.0


def test_slab_limits_and_energy():
    f = np.array([62e9])
    eps = 2.27 - 0j                                   # lossless: |Γ|² + |T|² = 1
    for d in (0.3e-3, 1e-3, 2.7e-3):
        g, t = slab_reflection(eps, d, f), slab_transmission(eps, d, f)
        assert abs(g[0]) ** 2 + abs(t[0]) ** 2 == pytest.approx(1.0, abs=1e-12)
    assert abs(slab_reflection(eps, 0.0, f)[0]) < 1e-15
    # a very thick lossy slab looks like a half-space
    lossy = get_material("table_chipboard").eps_c(62e9)
    assert slab_reflection(lossy, 0.5, f)[0] == pytest.approx(half_space_reflection(lossy), abs=1e-6)
    # oblique: TE and TM differ, agree at normal incidence
    te = half_space_reflection(6.31, np.radians(40), "TE")
    tm = half_space_reflection(6.31, np.radians(40), "TM")
    assert abs(te) > abs(tm)
    # ITU-R P.2040's TM reference directions flip the sign at normal incidence; magnitudes agree
    assert abs(half_space_reflection(6.31, 0.0, "TE")) == pytest.approx(abs(half_space_reflection(6.31, 0.0, "TM")))


def test_table_entries_and_lookup():
    for key in ("soda_lime_glass", "borosilicate_glass", "pmma", "polycarbonate", "polypropylene", "polystyrene",
                "pet", "metal", "table_chipboard", "table_wood"):
        assert key in MATERIALS and MATERIALS[key].note
    assert MATERIALS["borosilicate_glass"].unconfirmed and MATERIALS["table_chipboard"].unconfirmed
    assert get_material("metal").reflection([60e9, 64e9]).tolist() == [-1, -1]
    assert get_material("acrylic") is MATERIALS["pmma"]
    with pytest.raises(KeyError, match="unknown material"):
        get_material("unobtainium")
    assert C == 299_792_458.0
