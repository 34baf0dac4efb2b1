"""Grasp-and-force policies for the trials: a callable ``policy(view) -> GraspPlan | None``.

A policy sees a :class:`TrialView` (the scene as the generator drew it, which objects are still on the
table, the attempt) and answers with one grasp: where the TCP goes, the jaw's yaw, the opening, the
grasp force and the material it assumed. ``None`` means it finds nothing to grasp (the attempt is
"aborted"). The trial checks every value against the configuration's limits before anything moves.

Shipped here:

* :class:`GroundTruthPolicy` — the generator's analytic knowledge of each object (true pose read off the
  physics, true dimensions, material and mass): an **upper bound**, not a pipeline. Its force holds the
  object against gravity and the hold's shake with a safety factor, below the wall's crush force.
* ``GroundTruthPolicy(fixed_force_n=F)`` — the same grasps with one fixed force for every object: the
  force ablation.

The depth pipelines (raw depth, camera-only CVAE, radar-fused, ground-truth depth) with the grasp network,
and the material module's force policy, plug in as further policies of the same signature: such a policy
renders ``view.scene`` with the generator (RGB-D for ``view.scene.lighting``, the simulated radar scan
imaged by the host pipeline), runs the pipeline, and turns the best ``fusegrasp grasp`` result
(``pose_base``, ``opening_m``) and ``fusegrasp material``'s ``force_n`` into a :class:`GraspPlan`. Such a
policy must not read ``view.poses`` (the physics' truth); only the ground-truth policies do.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .wall import crush_force, radius_at
from .world import GRASPABLE_MAX_M, HAND, object_parts, pad_friction

__all__ = ["GraspPlan", "TrialView", "GroundTruthPolicy", "grasp_geometry", "hold_force", "SHAKE_ACCEL_M_S2",
           "SAFETY_FACTOR"]

#: the largest acceleration of the hold's shake (the arm's commanded acceleration, docs/trials.md)
SHAKE_ACCEL_M_S2 = 1.0
SAFETY_FACTOR = 2.0
#: clearance between an open pad and the object's surface
CLEARANCE_M = 0.004


@dataclass(frozen=True)
class GraspPlan:
    """One grasp: TCP position (world, m), yaw of the closing direction from world +x (rad), opening before
    closing (m), the object width the jaws expect (m), grasp force per pad (N), and what the policy assumed."""
    tcp_xyz: tuple
    yaw_rad: float
    opening_m: float
    width_m: float
    force_n: float
    object_index: int | None = None
    material: str = ""
    kind: str = ""           # "across" (pads on opposite sides) or "pinch" (one wall between the pads)
    why: str = ""
    #: the low-confidence rule: after a test lift that slips, grasp again with this force (None: no test lift)
    regrasp_force_n: float | None = None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["tcp_xyz"] = [round(float(v), 6) for v in self.tcp_xyz]
        return d


@dataclass
class TrialView:
    """What a policy is given for one attempt. ``poses``: true (position, quaternion) of every object,
    read off the physics — for the ground-truth policies only. ``record``: the rig's recordings of the
    table as it is now (:meth:`.sensors.TrialSensors.record`) — what the pipeline policies read."""
    scene: object
    remaining: list
    attempt: int
    tries: dict
    poses: dict
    record: object = None


def hold_force(mass_kg: float, label: str) -> float:
    """The least pad force (N) that holds ``mass_kg`` between two pads (Coulomb: 2·μ·F = m·g)."""
    return mass_kg * 9.81 / (2 * pad_friction(label)[0])


def _yaw_of(quat_wxyz) -> float:
    w, x, y, z = quat_wxyz
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def _wrap_half_turn(a: float) -> float:
    """Into (−π/2, π/2]: a parallel gripper is symmetric under a half turn."""
    a = (a + math.pi / 2) % math.pi - math.pi / 2
    return a if a > -math.pi / 2 else a + math.pi


def grasp_geometry(spec, centre_xyz, quat_wxyz, toward_xy=(0.0, 0.0)):
    """(tcp_xyz, yaw, opening, width, kind, z above the base) of the analytic grasp of an upright object,
    or None when no grasp of an 80 mm parallel gripper fits it."""
    cx, cy, cz = map(float, centre_xyz)
    half_pad = HAND.pad_height_m / 2
    top = float(spec.top_m)
    max_open = 2 * HAND.travel_m
    if spec.size_m is not None:                      # boxes, cuboids, blocks: across the narrower side
        lx, ly, _lz = spec.size_m
        yaw0 = _yaw_of(quat_wxyz)
        side, yaw = (lx, yaw0) if lx <= ly else (ly, yaw0 + math.pi / 2)
        if side + 2 * CLEARANCE_M > max_open:
            return None
        z = max(top - half_pad - 0.01, half_pad + 0.003)
        return (cx, cy, cz + z), _wrap_half_turn(yaw), side + 2 * CLEARANCE_M, side, "across", z
    # revolved: across the body where the fingers can pass everything above the grasp
    if spec.shape in ("cup", "glass", "vase", "bottle", "cylinder", "can"):
        for z in np.arange(top - half_pad - 0.01, half_pad + 0.002, -0.005):
            widest = max(radius_at(spec, zz) for zz in np.linspace(z - half_pad, top, 12))
            if 2 * widest + 2 * CLEARANCE_M <= max_open:
                w = 2 * radius_at(spec, z)
                return (cx, cy, cz + z), 0.0, 2 * widest + 2 * CLEARANCE_M, w, "across", float(z)
    if spec.wall_m and spec.shape in ("cup", "glass", "vase", "bowl", "plate"):
        # pinch the rim: the closing direction radial, on the side facing ``toward_xy`` (the robot)
        phi = math.atan2(toward_xy[1] - cy, toward_xy[0] - cx)
        wall = max(spec.wall_m, 2e-3)                 # the collision wall (world.MIN_COLLISION_WALL_M)
        r = spec.radius_m - wall / 2
        # the inner pad (its face 8 mm inside the wall) must stay above where the wall curves in under it
        # (a bowl's or plate's profile), with 2 mm to spare
        zz = np.linspace(0.0, top, 200)
        under = [z_ for z_ in zz if radius_at(spec, z_) < spec.radius_m - 0.006]
        z_clear = max(under) if under else 0.0
        z = min(max(top - half_pad - 0.002, z_clear + half_pad + 0.002), top - 0.003)
        return ((cx + r * math.cos(phi), cy + r * math.sin(phi), cz + z), _wrap_half_turn(phi),
                wall + 2 * 0.008, wall, "pinch", float(z))
    return None


class GroundTruthPolicy:
    """The analytic grasp of the next object still on the table (fewest tries first, then scene order).

    ``fixed_force_n``: one force for every object (the ablation); None: the object's own hold force times
    :data:`SAFETY_FACTOR` (gravity plus the shake), at least the gripper's minimum, at most half the wall's
    crush force where that is larger than the minimum."""

    def __init__(self, gripper, *, fixed_force_n: float | None = None):
        self.gripper = gripper
        self.fixed = fixed_force_n
        self.name = "ground_truth" if fixed_force_n is None else f"ground_truth_fixed_{fixed_force_n:g}N"

    def force_for(self, spec, kind: str, z: float) -> float:
        lo, hi = self.gripper.force_n
        if self.fixed is not None:
            return float(self.fixed)
        m = object_parts(spec).mass
        f = SAFETY_FACTOR * hold_force(m, spec.label) * (9.81 + SHAKE_ACCEL_M_S2) / 9.81
        if kind == "pinch":
            # the object hangs off the pads, its centre a rim radius away: the pads' friction, acting over
            # about half a pad's height, must carry the moment m·(g + a)·R
            f = max(f, SAFETY_FACTOR * m * (9.81 + SHAKE_ACCEL_M_S2) * spec.radius_m
                    / (pad_friction(spec.label)[0] * HAND.pad_height_m / 2))
        f = max(f, lo)
        if kind == "across" and spec.wall_m:
            fc = crush_force(spec, z, spec.wall_m)
            if fc / 2 > lo:
                f = min(f, fc / 2)
        return float(min(f, hi, HAND.max_force_n))

    def __call__(self, view: TrialView) -> GraspPlan | None:
        for i in sorted(view.remaining, key=lambda j: (view.tries.get(j, 0), j)):
            o = view.scene.objects[i]
            pos, quat = view.poses[i]
            g = grasp_geometry(o.spec, pos, quat)
            if g is None:
                continue
            tcp, yaw, opening, width, kind, z = g
            opening = float(min(opening, self.gripper.opening_m[1], 2 * HAND.travel_m))
            return GraspPlan(tuple(float(v) for v in tcp), float(yaw), opening, float(width),
                             self.force_for(o.spec, kind, z), i, o.spec.label, kind,
                             f"{o.spec.name}: {kind} grasp {z * 100:.1f} cm above its base")
        return None


__all__ += ["GRASPABLE_MAX_M"]
