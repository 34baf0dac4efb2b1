"""Scenes, ray caster, renderer and raw-depth model on small views."""
import numpy as np
import pytest

from fusegrasp_sim.rgbd import (D435_COLOR_640, artifact_statistics, capture_pose, expose, project, raw_depth,
                                  render_view, table_homography)
from fusegrasp_sim.scenes import CATALOGUE, LIGHTING, PlacedObject, TabletopScene, catalogue_split, random_scene
from fusegrasp_sim.scenes.placement import objects_overlap

INTR = D435_COLOR_640.scaled(160, 120)


def test_placement_never_interpenetrates_and_splits_are_disjoint():
    rng = np.random.default_rng(0)
    for _ in range(60):
        s = random_scene(rng)
        assert 1 <= len(s.objects) <= 4 and any(o.spec.transparent for o in s.objects)
        for i, a in enumerate(s.objects):
            for b in s.objects[i + 1:]:
                assert not objects_overlap(a, b)
    train = {e.name for e in catalogue_split("train")}
    test = {e.name for e in catalogue_split("test")}
    assert not train & test
    s = random_scene(rng, split="test")
    assert all(o.spec.name in test for o in s.objects) and s.background in ("dots", "marble")


def test_look_alike_pairs_share_geometry_and_differ_in_material():
    pairs = {}
    for e in CATALOGUE.values():
        if e.pair:
            pairs.setdefault(e.pair, []).append(e)
    assert len(pairs) >= 10
    for p in pairs.values():
        g, pl = sorted(p, key=lambda e: e.label)
        assert {g.label, pl.label} == {"glass", "plastic"}
        assert (g.radius_m, g.height_m, g.size_m, g.shape) == (pl.radius_m, pl.height_m, pl.size_m, pl.shape)


def _one(name, xy=(0.0, 0.0), lighting="indoor", bg="complex"):
    return TabletopScene((PlacedObject(CATALOGUE[name], xy),), bg, 3, lighting, 0.5)


def test_gt_depth_of_a_solid_top_and_table_and_homography():
    s = _one("cylinder_a_plastic")
    pose = capture_pose()
    v = render_view(s, INTR, pose)
    (u, w), z = project(np.array([0.0, 0.0, 0.08]), INTR, pose)
    assert v.depth_gt_m[int(round(w)), int(round(u))] == pytest.approx(0.6 - 0.08, abs=1e-6)
    assert v.transparent[int(round(w)), int(round(u))] and not v.transparent[60, 20]
    assert v.depth_gt_m[60, 20] == pytest.approx(0.6, abs=1e-6)      # table (x ≈ −0.23 m)
    assert v.depth_gt_m[60, 2] == pytest.approx(0.6 + 0.75, abs=1e-6)  # floor beyond the 50 cm table
    H = table_homography(INTR, pose)
    p = H @ np.array([10.0, 20.0, 1.0])
    (u2, v2), _ = project(np.array([p[0] / p[2], p[1] / p[2], 0.0]), INTR, pose)
    assert (u2, v2) == pytest.approx((10.0, 20.0), abs=1e-9)


def test_refraction_displaces_the_background_through_a_solid():
    """Through a solid PMMA cylinder the rays are bent (Snell): the background point they reach is not
    the one straight below, and the colour is not an alpha blend of the background pixel behind."""
    s = _one("cylinder_a_plastic")
    empty = TabletopScene((), "complex", 3, "indoor", 0.5)
    pose = capture_pose()
    v, e = render_view(s, INTR, pose), render_view(empty, INTR, pose)
    m = v.transparent
    assert m.sum() > 50
    ratio = v.radiance[m] / np.maximum(e.radiance[m], 1e-9)
    assert np.std(ratio) > 0.2            # not a constant transmission over the same background pixel


def test_dark_frames_are_darker_and_noisier():
    s = _one("cup_a_glass")
    rng = np.random.default_rng(1)
    out = {}
    for L in ("indoor", "dark"):
        v = render_view(TabletopScene(s.objects, "none", 3, L, 0.5), INTR, capture_pose())
        rgb, info = expose(v.radiance, LIGHTING[L], rng, fx_px=INTR.fx)
        flat = rgb[:20, 60:100].astype(float).mean(-1)
        out[L] = (flat.mean(), flat.std() / flat.mean(), info)
    assert out["dark"][0] < 0.7 * out["indoor"][0]
    assert out["dark"][1] > 2 * out["indoor"][1]
    assert out["dark"][2]["gain"] > 1 and out["indoor"][2]["gain"] == 1


def test_raw_depth_artifacts_follow_lighting():
    rng = np.random.default_rng(2)
    scenes = [random_scene(rng, n_objects=3, background="none") for _ in range(3)]
    st = {}
    for L in ("indoor", "strong_sun"):
        acc = np.zeros(3)
        opaque_holes = []
        for s in scenes:
            s = TabletopScene(s.objects, s.background, s.texture_seed, L, s.light_azimuth_rad)
            v = render_view(s, INTR, capture_pose())
            rgb, _ = expose(v.radiance, LIGHTING[L], rng, fx_px=INTR.fx)
            raw = raw_depth(v, LIGHTING[L], rng, rgb=rgb)
            a = artifact_statistics(raw, v.depth_gt_m, v.transparent)
            acc += (a["transparent_px"], a["returned_px"], a["wrong_px"])
            opaque_holes.append(((raw == 0) & ~v.transparent).mean())
        st[L] = (1 - acc[1] / acc[0], acc[2] / acc[1], np.mean(opaque_holes))
    assert 0.2 < st["indoor"][0] < 0.6 and 0.1 < st["indoor"][1] < 0.45
    assert st["strong_sun"][0] > st["indoor"][0] and st["strong_sun"][1] > st["indoor"][1]
    assert st["strong_sun"][2] > 2 * st["indoor"][2]          # untextured table loses depth in sunlight
