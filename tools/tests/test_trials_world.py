"""The MuJoCo trial world: walls at least 2 mm, density masses, per-pair pad friction, the hold threshold of
a lifted object against the Coulomb estimate, and the wall's crush judgement."""
from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from fusegrasp_sim.scenes import CATALOGUE, PlacedObject, TabletopScene, get_entry  # noqa: E402
from fusegrasp_sim.trials.physics import TrialPhysics  # noqa: E402
from fusegrasp_sim.trials.policies import hold_force  # noqa: E402
from fusegrasp_sim.trials.wall import crush_force, ring_stiffness  # noqa: E402
from fusegrasp_sim.trials.world import (DENSITY, HAND, MIN_COLLISION_WALL_M, PAD_FRICTION, build_world,  # noqa: E402
                                        object_parts)


def _scene(*names):
    return TabletopScene(tuple(PlacedObject(get_entry(n), (0.1 * k - 0.05 * (len(names) - 1), 0.0), 0.3)
                               for k, n in enumerate(names)))


@pytest.mark.parametrize("name", sorted(CATALOGUE))
def test_collision_walls_are_thick_enough_and_masses_follow_density(name):
    spec = get_entry(name)
    m = object_parts(spec)
    for p in m.parts:
        thin = min(p.size) * 2 if p.kind == "box" else 2 * p.size[1]
        assert thin >= MIN_COLLISION_WALL_M - 1e-12, (name, p)
    rho = DENSITY[spec.material]
    if spec.shape in ("cup", "glass", "vase"):
        # frustum shell of the true wall plus the base disc
        slant = math.hypot(spec.radius_m - spec.bottom_radius_m, spec.height_m)
        expect = rho * spec.wall_m * (math.pi * (spec.radius_m + spec.bottom_radius_m) * slant
                                      + math.pi * spec.bottom_radius_m ** 2)
        assert m.mass == pytest.approx(expect, rel=0.02)
    elif spec.shape == "cylinder":
        assert m.mass == pytest.approx(rho * math.pi * spec.radius_m ** 2 * spec.height_m, rel=1e-9)
    elif spec.shape in ("cuboid", "block"):
        assert m.mass == pytest.approx(rho * float(np.prod(spec.size_m)), rel=1e-9)
    assert m.hollow == bool(spec.wall_m or spec.shape == "can")


def test_pad_contacts_are_pairs_with_the_materials_friction():
    import mujoco

    xml, models, _q0 = build_world(_scene("glass_a_glass", "glass_a_plastic"))
    model = mujoco.MjModel.from_xml_string(xml)
    for pad in ("pad_l", "pad_r"):
        g = model.geom(pad)
        assert g.contype[0] == 0 and g.conaffinity[0] == 0         # no contact but the pairs
    n_obj_geoms = sum(len(m.parts) for m in models)
    assert model.npair == 2 * (n_obj_geoms + 1)
    for k in range(model.npair):
        assert model.pair_dim[k] >= 4
        g1, g2 = model.pair_geom1[k], model.pair_geom2[k]
        pads = {model.geom("pad_l").id, model.geom("pad_r").id}
        assert (g1 in pads) != (g2 in pads)                                  # one pad, one other geom
        g = g2 if g1 in pads else g1
        if model.geom(g).name == "table":
            continue
        body = model.body(model.geom_bodyid[g]).name                         # obj{i}
        label = models[int(body[3:])].label
        assert model.pair_friction[k][0] == pytest.approx(PAD_FRICTION[label])
        assert model.pair_friction[k][2] > 0                        # torsional friction


@pytest.mark.parametrize("name", ["cylinder_a_glass", "cuboid_a_plastic"])
def test_hold_threshold_of_a_lifted_object_matches_coulomb(name):
    """Grasp, lift, then lower the grip force slowly: the force at which the object starts to slide is
    m·g / (2μ) within 10 %."""
    ph = TrialPhysics(_scene(name), hand_xyz=(-0.0, 0.0, 0.3))
    spec = get_entry(name)
    z = spec.top_m / 2
    yaw = 0.3 if spec.size_m is None else 0.3          # the jaws across the cuboid's x side (0.06 m)
    q = (math.cos(yaw / 2), 0, 0, math.sin(yaw / 2))

    def go(p, seconds):
        p0 = ph.data.mocap_pos[ph.mocap].copy()
        n = int(seconds / ph.model.opt.timestep)
        for k in range(n):
            ph.set_flange(p0 + (np.asarray(p) - p0) * (k + 1) / n, q)
            ph.step()

    go((0, 0, z + HAND.tcp_m + 0.05), 1.0)
    go((0, 0, z + HAND.tcp_m), 1.0)
    ph.command_fingers(None, 0.1, 30.0)
    for _ in range(1200):
        ph.step()
    assert ph.held() == {0}
    go((0, 0, z + HAND.tcp_m + 0.05), 1.0)
    assert ph.object_pose(0)[0][2] > 0.045
    f = 30.0
    while f > 0.1:
        f -= 0.004
        ph.command_fingers(None, 0.1, f)
        ph.step()
        if ph.data.qvel[ph.obj_dadr[0] + 2] < -0.01:       # sliding down out of the jaws
            break
    expect = hold_force(ph.objects[0].mass, spec.label)
    assert f == pytest.approx(expect, rel=0.10), (f, expect)


def test_crush_force_follows_the_ring_at_the_true_thickness():
    thin, thick = get_entry("bottle_a_plastic"), get_entry("bottle_a_glass")
    z = 0.07
    f_thin = crush_force(thin, z, thin.wall_m)
    assert 1.0 < f_thin < 20.0                 # a 0.4 mm PET bottle dents under a few newtons
    assert crush_force(thick, z, thick.wall_m) > HAND.max_force_n
    # P0 ∝ t² (and the decay length): doubling the wall more than triples the collapse load
    assert crush_force(thin, z, 2 * thin.wall_m) > 3 * f_thin
    assert ring_stiffness(thin, z, 2 * thin.wall_m) > 7 * ring_stiffness(thin, z, thin.wall_m)
