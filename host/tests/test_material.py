"""fusegrasp.material on its own: the grip force policy, the classifier's manifest checks, the object
finding and features on synthetic views, the radar bands."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from fusegrasp.config import ConfigError, config_from_dict, default_config
from fusegrasp.infer.runtime import ModelError
from fusegrasp.material import ForceError, grip_force, load_material_model, after_test_lift
from fusegrasp.material.force import G, crush_cap_n, mass_upper_bound_kg, slip_force_n
from fusegrasp.material.objects import FEATURES, feature_names, find_objects, match_objects, object_features
from fusegrasp.material.radar import BANDS, STACK_HEIGHTS_M, band_weights
from fusegrasp.models import MODELS_DIR

CFG = default_config()


# ------------------------------------------------------------------------------------------- force
def test_slip_limit_is_the_formula_and_grows_with_the_moment_terms():
    g = CFG.grip
    f0 = slip_force_n(0.3, 0.4, g)
    assert f0 == pytest.approx(g.safety_factor * 0.3 * (G + g.accel_m_s2) / (2 * 0.4))
    assert slip_force_n(0.6, 0.4, g) == pytest.approx(2 * f0)             # linear in the mass
    assert slip_force_n(0.3, 0.8, g) == pytest.approx(f0 / 2)             # inverse in the friction
    # an offset along the closing axis (a rim pinch) adds the tipping term 3·d/b per unit weight
    along = slip_force_n(0.3, 0.4, g, offset_along_m=0.04)
    assert along - f0 == pytest.approx(g.safety_factor * 0.3 * (G + g.accel_m_s2) * 3 * 0.04 / g.pad_height_m)
    # across it, torsional friction (4/3)·μ·r per unit force
    across = slip_force_n(0.3, 0.4, g, offset_across_m=0.01)
    assert across - f0 == pytest.approx(g.safety_factor * 0.3 * (G + g.accel_m_s2) * 0.01 / (4 / 3 * 0.4 * g.pad_radius_m))
    with pytest.raises(ForceError, match="offset along"):
        slip_force_n(0.3, 0.4, g, offset_along_m=-0.01)


def test_mass_bound_and_crush_cap_follow_their_formulas():
    g = CFG.grip
    D, h = 0.08, 0.10
    m = mass_upper_bound_kg(D, h, "glass", g)
    assert m == pytest.approx((np.pi * D * h + np.pi * D ** 2 / 4) * g.glass_wall_max_m * g.glass_density_kg_m3)
    assert mass_upper_bound_kg(D, h, "plastic", g) < m
    cap = crush_cap_n(D, g)
    I = g.pad_height_m * g.crush_wall_m ** 3 / 12
    assert cap == pytest.approx(g.crush_deflection_m * g.crush_modulus_pa * I / (0.1488 * (D / 2) ** 3))
    assert crush_cap_n(D / 2, g) == pytest.approx(8 * cap)          # a ring half as wide is 8 times stiffer


def test_grip_force_per_class_and_the_low_confidence_rule():
    glass = grip_force("glass", 0.95, 0.07, 0.12, CFG)
    plastic = grip_force("plastic", 0.95, 0.07, 0.12, CFG)
    lo, hi = CFG.gripper.force_n
    assert lo <= plastic.force_n <= glass.force_n <= hi and not glass.test_lift and not plastic.test_lift
    assert plastic.crush_cap_n is not None and glass.crush_cap_n is None
    assert grip_force("opaque", 0.99, 0.07, 0.12, CFG).force_n is None
    unsure = grip_force("glass", 0.55, 0.07, 0.12, CFG)
    assert unsure.test_lift and unsure.force_n == plastic.force_n and unsure.regrasp_force_n == pytest.approx(glass.force_n)
    w = 0.07
    # the width closing by more than slip_width_m during the test lift → regrasp with the glass force
    assert after_test_lift(unsure, w, w - 2 * CFG.grip.slip_width_m, CFG) == pytest.approx(glass.force_n)
    assert after_test_lift(unsure, w, w - 0.5 * CFG.grip.slip_width_m, CFG) is None
    assert after_test_lift(glass, w, w - 0.01, CFG) is None
    with pytest.raises(ForceError, match="gripper.opening_m"):
        after_test_lift(unsure, 0.5, 0.07, CFG)
    # wider than the gripper opens: a rim pinch, whose moment term raises the force
    assert grip_force("glass", 0.95, 0.12, 0.05, CFG).force_n > grip_force("glass", 0.95, 0.12, 0.05, CFG,
                                                                           rim_pinch=False).force_n


def test_a_force_over_the_gripper_limit_is_an_error_not_a_value():
    weak = config_from_dict({"gripper": {"force_n": [1.0, 8.0]}})
    with pytest.raises(ForceError, match=r"over the gripper's limit gripper.force_n = \[1, 8\] N; nothing is sent"):
        grip_force("glass", 0.95, 0.08, 0.12, weak)
    with pytest.raises(ForceError, match="unknown material"):
        grip_force("wood", 0.9, 0.08, 0.1, CFG)
    with pytest.raises(ForceError, match="confidence"):
        grip_force("glass", 1.5, 0.08, 0.1, CFG)
    with pytest.raises(ForceError, match="diameter"):
        grip_force("glass", 0.9, float("nan"), 0.1, CFG)


@pytest.mark.parametrize("grip,where", [({"friction_glass": 0.0}, "grip.friction_glass"),
                                        ({"safety_factor": 0.5}, "grip.safety_factor"),
                                        ({"accel_m_s2": 0.5}, "grip.accel_m_s2"),
                                        ({"min_confidence": 1.5}, "grip.min_confidence")])
def test_bad_grip_policies_are_refused_by_key(grip, where):
    with pytest.raises(ConfigError, match=where.replace(".", r"\.")):
        config_from_dict({"grip": grip})


# ------------------------------------------------------------------------------------------- model
def _copy_model(tmp_path, **manifest_changes):
    src = MODELS_DIR / "material_radar_rgb.onnx"
    dst = tmp_path / "m.onnx"
    shutil.copy(src, dst)
    man = json.loads(src.with_suffix(".json").read_text())
    man.update(manifest_changes)
    (tmp_path / "m.json").write_text(json.dumps(man))
    return dst


def test_the_shipped_material_models_load_and_give_probabilities():
    for kind in ("radar", "radar_rgb"):
        m = load_material_model(MODELS_DIR / f"material_{kind}.onnx", kind=kind)
        x = np.random.default_rng(0).normal(size=(5, len(m.features))).astype(np.float32)
        p = m.predict(x)
        assert p.shape == (5, 3) and np.allclose(p.sum(1), 1, atol=1e-5)
        with pytest.raises(ValueError, match="features per object"):
            m.predict(x[:, :-1])


@pytest.mark.parametrize("change,message", [
    ({"format": "fusegrasp-depth-model/1"}, "a model of another kind or version"),
    ({"format": "fusegrasp-material-model/2"}, "a model of another kind or version"),
    ({"features": feature_names("radar_rgb")[:-1]}, "a model of another version"),
    ({"kind": "radar"}, "another version"),
    ({"sha256": "0" * 64}, "sha256 does not match"),
])
def test_material_model_manifests_are_checked(tmp_path, change, message):
    with pytest.raises(ModelError, match=message):
        load_material_model(_copy_model(tmp_path, **change))


def test_a_model_of_the_wrong_kind_is_refused(tmp_path):
    with pytest.raises(ModelError, match="a 'radar_rgb' material model where a 'radar' one is needed"):
        load_material_model(_copy_model(tmp_path), kind="radar")
    p = _copy_model(tmp_path)
    p.with_suffix(".json").unlink()
    with pytest.raises(ModelError, match="manifest is missing"):
        load_material_model(p)


# ----------------------------------------------------------------------------------------- objects
def _view(objs):
    """A 320 × 240 top-down view 0.6 m over the table; ``objs``: (u, v, radius px, height m, raw seen)."""
    K = np.array([[300.0, 0, 159.5], [0, 300.0, 119.5], [0, 0, 1]])
    R = np.diag([1.0, -1.0, -1.0])
    pos = np.array([0.0, 0.0, 0.6])
    v, u = np.mgrid[0:240, 0:320]
    comp = np.full((240, 320), 0.6, np.float32)
    raw = np.full((240, 320), 0.6, np.float32)
    stack = np.full((len(STACK_HEIGHTS_M), 120, 160), -70.0)
    truth = np.full((240, 320), -1, int)
    for k, (uc, vc, r, h, seen) in enumerate(objs):
        m = (u - uc) ** 2 + (v - vc) ** 2 <= r ** 2
        comp[m] = 0.6 - h
        raw[m] = 0.6 - h if seen else 0.0
        stack[1:, m[::2, ::2]] = -20.0
        truth[m] = k
    rgb = np.full((240, 320, 3), 120, np.uint8)
    return dict(K=K, R=R, pos=pos, comp=comp, raw=raw, stack=stack, truth=truth, rgb=rgb)


def test_objects_are_found_from_the_depth_and_confirmed_by_the_radar():
    w = _view([(100, 80, 20, 0.10, False), (220, 160, 14, 0.06, True)])
    dets = find_objects(w["comp"], w["raw"], w["K"], w["R"], w["pos"], w["stack"])
    pairs, spurious, missed = match_objects(dets, w["truth"], 2)
    assert len(dets) == 2 and not spurious and not missed and sorted(k for _, k in pairs) == [0, 1]
    # an object in the completed depth alone, with no radar echo near it, is not taken
    w2 = _view([(100, 80, 20, 0.10, False)])
    w2["stack"][:] = -70.0
    assert find_objects(w2["comp"], w2["raw"], w2["K"], w2["R"], w2["pos"], w2["stack"]) == []
    # geometry features: the height and the footprint of the disc
    det = dets[[i for i, k in pairs if k == 0][0]]
    bands = np.repeat(w["stack"][None], len(BANDS), 0)
    f = object_features(det, rgb=w["rgb"], depth_raw=w["raw"], depth=w["comp"], K=w["K"], R_wc=w["R"],
                        position_m=w["pos"], stack_db=w["stack"], bands_db=bands,
                        radar_top_m=np.zeros((120, 160)), heights_m=STACK_HEIGHTS_M)
    assert set(f) == {n for g in FEATURES.values() for n in g}
    assert f["height_m"] == pytest.approx(0.10, abs=0.005)
    r_m = 20 * 0.5 / 300                                      # 20 px at 0.5 m depth
    assert f["area_cm2"] == pytest.approx(np.pi * r_m ** 2 * 1e4, rel=0.15)
    assert f["peak_db"] == pytest.approx(-20.0) and f["raw_depth_share"] == 0.0


def test_bands_share_the_window_weight_equally_at_both_edges():
    w = band_weights(256, 16, "hann")
    sums = [w[list(b)].sum() for b in BANDS]
    assert sums[0] == pytest.approx(sums[2]) and sums[1] > sums[0]
    with pytest.raises(ValueError, match="window"):
        band_weights(256, 16, "kaiser")
