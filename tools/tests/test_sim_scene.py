"""Scene facets: spacing ≤ λ/2, areas, normals, classes; physical-optics normalisation vs the image method."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from fusegrasp.config import default_config, derive
from fusegrasp_sim.sim import (Bowl, Cuboid, Cup, Cylinder, FrontEnd, ModelOptions, PointTarget, Scene,
                                 antenna_positions, default_facet_spacing_m, echo_samples)

CFG = default_config()
D = derive(CFG)
LAM_HALF = default_facet_spacing_m(D.freqs_hz.max())


def test_default_spacing_is_half_wavelength_at_band_top():
    assert LAM_HALF == pytest.approx(299_792_458.0 / D.freqs_hz.max() / 2)
    assert 2.3e-3 < LAM_HALF < 2.4e-3


def _random_points_cylinder(rng, cx, cy, r, h, n):
    phi = rng.uniform(0, 2 * np.pi, n)
    side = np.column_stack([cx + r * np.cos(phi), cy + r * np.sin(phi), rng.uniform(0, h, n)])
    rr = r * np.sqrt(rng.uniform(0, 1, n))
    ph2 = rng.uniform(0, 2 * np.pi, n)
    top = np.column_stack([cx + rr * np.cos(ph2), cy + rr * np.sin(ph2), np.full(n, h)])
    return side, top


def test_facets_cover_surfaces_at_half_wavelength():
    rng = np.random.default_rng(0)
    cyl = Cylinder((0.01, -0.02), 0.03, 0.06, "pmma")
    cs = Scene(objects=(cyl,)).compile(LAM_HALF)
    tree = cKDTree(cs.position_m)
    # nearest-neighbour pitch ≤ λ/2, and every point of the surface within λ/2 · √2/2 of a facet centre
    nn = tree.query(cs.position_m, k=2)[0][:, 1]
    assert nn.max() <= LAM_HALF * (1 + 1e-9)
    for pts in _random_points_cylinder(rng, 0.01, -0.02, 0.03, 0.06, 3000):
        dist = tree.query(pts)[0]
        assert dist.max() <= LAM_HALF / np.sqrt(2) * 1.02
    # area: side + top (the bottom lies on the table)
    assert cs.area_m2.sum() == pytest.approx(2 * np.pi * 0.03 * 0.06 + np.pi * 0.03 ** 2, rel=1e-3)
    # outward normals: side facets point away from the axis, top facets up
    side = np.abs(cs.normal[:, 2]) < 1e-9
    radial = cs.position_m[side, :2] - np.array([0.01, -0.02])
    assert np.all(np.einsum("pk,pk->p", radial, cs.normal[side, :2]) > 0)
    np.testing.assert_allclose(np.linalg.norm(cs.normal, axis=1), 1.0)


@pytest.mark.parametrize("obj", [
    Cup((0.0, 0.0), 0.035, 0.09, 0.002, "soda_lime_glass"),
    Cup((0.0, 0.0), 0.04, 0.10, 0.0005, "polypropylene", bottom_radius_m=0.03),
    Bowl((0.02, 0.01), 0.06, 0.05, 0.001, "polypropylene"),
    Cuboid((0.0, 0.0), (0.08, 0.05, 0.04), "pet", wall_thickness_m=0.0006, yaw_rad=0.3),
])
def test_vessel_and_box_facet_pitch(obj):
    cs = Scene(objects=(obj,)).compile(LAM_HALF)
    for mode in set(range(-1, len(cs.cavities))):
        sel = cs.cavity == mode
        if not sel.any():
            continue
        nn = cKDTree(cs.position_m[sel]).query(cs.position_m[sel], k=2)[0][:, 1]
        assert nn.max() <= LAM_HALF * (1 + 1e-9)
    assert np.all(cs.area_m2 > 0) and np.all(cs.area_m2 <= LAM_HALF ** 2 * 1.01)


def test_cup_areas_and_classes():
    R, h, t = 0.035, 0.09, 0.002
    cs = Scene(objects=(Cup((0.0, 0.0), R, h, t, "soda_lime_glass"),)).compile(LAM_HALF)
    outer = cs.cavity == -1
    inner_open = np.array([cs.cavities[c][-1] == "open" if c >= 0 else False for c in cs.cavity])
    ri = R - t
    assert cs.area_m2[outer].sum() == pytest.approx(2 * np.pi * R * h + np.pi * (R ** 2 - ri ** 2), rel=1e-3)
    assert cs.area_m2[inner_open].sum() == pytest.approx(2 * np.pi * ri * (h - t) + np.pi * ri ** 2, rel=1e-3)
    # inner normals point into the cavity (towards the axis or up)
    p, n = cs.position_m[inner_open], cs.normal[inner_open]
    wall = np.abs(n[:, 2]) < 1e-9
    assert np.all(np.einsum("pk,pk->p", p[wall, :2], n[wall, :2]) < 0)
    assert np.all(n[~wall, 2] > 0.99)
    kinds = {(c.kind, c.material, c.thickness_m) for c in cs.classes}
    assert ("reflect", "soda_lime_glass", t) in kinds and ("reflect_through", "soda_lime_glass", t) in kinds
    assert np.all(np.diff(cs.spectral_class) >= 0)          # sorted into contiguous class blocks


def test_bowl_area_matches_profile_integral():
    b = Bowl((0.0, 0.0), 0.06, 0.05, 0.003, "soda_lime_glass")
    r, z = b.profile(20001)
    ds = np.hypot(np.diff(r), np.diff(z))
    area = np.sum(2 * np.pi * (r[1:] + r[:-1]) / 2 * ds)
    cs = Scene(objects=(b,)).compile(LAM_HALF)
    wall = (cs.cavity == -1) & (cs.position_m[:, 2] < b.height_m - 1e-9)
    assert cs.area_m2[wall].sum() == pytest.approx(area, rel=2e-3)


def test_point_target_rcs_amplitude():
    p = PointTarget.from_rcs((0, 0, 0), 4 * np.pi, phase_rad=0.5)
    assert p.amplitude_m == pytest.approx(np.exp(0.5j))
    d = Scene(objects=(Cup((0, 0), 0.03, 0.05, 0.002),), points=(p,)).to_dict()
    assert d["objects"][0]["type"] == "Cup" and d["points"][0]["amplitude_m"]["im"] == pytest.approx(np.sin(0.5))


def test_physical_optics_plate_matches_image_method():
    """A 30 × 30 cm metal plate's facet sum ≈ the image-method return −1/L of an infinite conductor."""
    top = 0.001
    scene = Scene(objects=(Cuboid((0, 0), (0.3, 0.3, top), "metal"),), table=None)
    cs = scene.compile(LAM_HALF)
    pos = np.array([[0.0, 0.0, 0.4], [0.004, -0.003, 0.4]])
    x = echo_samples(CFG, cs, pos, D.gate_freqs_hz, options=ModelOptions(table_multipath=False))
    tx, rx = antenna_positions(CFG, pos)
    img = rx.copy()
    img[..., 2] = 2 * top - img[..., 2]
    L = np.linalg.norm(tx[:, :, None, :] - img, axis=-1)[..., None]
    k = 2 * np.pi * D.gate_freqs_hz / 299_792_458.0
    ref = -np.exp(1j * k * L) / L * FrontEnd().counts_per_field(D.gate_freqs_hz)
    ratio = x / ref
    assert abs(np.mean(np.abs(ratio)) - 1) < 0.03          # measured 1.010 (edge ripple ±5 %)
    assert np.std(np.abs(ratio)) < 0.08
    assert abs(np.mean(np.angle(ratio))) < 0.05
