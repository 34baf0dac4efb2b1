"""The trial world in MuJoCo: the generator's tabletop scene, the table and a Franka-Hand-like gripper.

Frames and units: the world frame of docs/design.md §3 (table centre, table top z = 0, z up), SI units.

Objects (:func:`object_parts`) are the catalogue's (:mod:`fusegrasp_sim.scenes.catalogue`) at their real
dimensions. Hollow vessels are compound convex parts — their outer profile cut into bands, each band a ring
of ``segments`` boxes whose outer faces lie on the true outer surface, plus a bottom disc (and a lid for
closed bottles and boxes) — so a finger can enter a cup and a bowl's rim can be pinched. A collision wall is
at least :data:`MIN_COLLISION_WALL_M` thick (MuJoCo's contacts tunnel through thinner boxes at the closing
speeds used here), grown inwards from the true outer surface; each part's **mass** is its *true* volume
(true wall thickness) times the material's density (:data:`DENSITY`), so a 0.5 mm PP cup weighs what it
does.

Gripper (:data:`HAND`): a hand body welded to a mocap flange that the simulated arm (:mod:`.rig`) moves, with two
slide-joint fingers closing along the hand's x axis, each pushed by a motor actuator whose force the
simulated gripper controller sets (force control), and a rubber pad on each finger's inner face. Public
dimensions of the Franka Hand (docs/references.md): flange to the fingertip centre (TCP) 103.4 mm, finger
base 58.4 mm below the flange, 0–40 mm travel per finger (0–80 mm opening), 70 N continuous grasp force,
0.73 kg; pads 17 mm wide.

Contact: every pad–object and pad–table contact is an explicit ``<pair>`` with condim 4 (sliding and
torsional friction) and the pair's own coefficient (:data:`PAD_FRICTION`): MuJoCo would otherwise take the
larger friction of the two geoms, so a grippy pad would override every material. Pads take part in no other
contact (contype = conaffinity = 0). Elliptic friction cones (a true Coulomb circle, not a pyramid) and
impratio 10 keep held objects from creeping.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["DENSITY", "PAD_FRICTION", "TABLE_FRICTION", "MIN_COLLISION_WALL_M", "HAND", "Part", "ObjectModel",
           "object_parts", "object_mass", "build_world", "pad_friction", "GRASPABLE_MAX_M", "TIMESTEP_S"]

#: density (kg/m³) of each catalogue material (handbook values, docs/references.md "Trial world")
DENSITY = {
    "soda_lime_glass": 2500.0, "borosilicate_glass": 2230.0, "pmma": 1180.0, "polycarbonate": 1200.0,
    "polypropylene": 905.0, "polystyrene": 1050.0, "pet": 1380.0,
    "metal": 2700.0,            # the cans: aluminium
    "table_wood": 600.0, "table_chipboard": 650.0,
}
#: wall of the aluminium drink cans (the catalogue gives none: a can is a closed hollow cylinder) [U]
CAN_WALL_M = 0.1e-3

#: (sliding, torsional m) friction of a pad against each material class (docs/references.md "Trial world").
#: The torsional coefficient is the sliding one times (2/3)·a for a contact patch of radius a = 3 mm under
#: uniform pressure (the largest twisting moment such a patch carries is (2/3)·μ·F·a).
PAD_FRICTION = {"glass": 0.8, "plastic": 0.5, "metal": 0.6, "opaque": 0.6}
PATCH_RADIUS_M = 3e-3
#: object–table and object–object sliding friction (glass or plastic on a wooden table top) [U]
TABLE_FRICTION = 0.4

MIN_COLLISION_WALL_M = 2e-3
#: the widest body a centred grasp takes: the largest opening less 2 mm clearance on each side
GRASPABLE_MAX_M = 0.080 - 0.004
TIMESTEP_S = 1e-3
#: contact softness of every contact (geoms and pairs alike: a pair does not take its geoms' values)
SOFT = 'solref="0.004 1" solimp="0.95 0.99 0.001"'
PAIR_SOFT = SOFT


def pad_friction(label: str) -> tuple[float, float]:
    mu = PAD_FRICTION[label]
    return mu, mu * (2.0 / 3.0) * PATCH_RADIUS_M


@dataclass(frozen=True)
class _Hand:
    """Franka-Hand-like gripper geometry (metres, kilograms, newtons), in the flange frame (z up, the tool
    pointing down along −z, fingers closing along x)."""
    tcp_m: float = 0.1034                 # flange to the fingertip centre
    finger_base_m: float = 0.0584         # flange to the fingers' base
    travel_m: float = 0.040               # per finger
    max_force_n: float = 70.0             # continuous
    mass_kg: float = 0.73
    finger_mass_kg: float = 0.015         # [U]
    palm_half_m: tuple = (0.1025, 0.030, 0.0292)     # [U] the hand's housing as a box
    pad_width_m: float = 0.017            # across the closing direction
    pad_height_m: float = 0.018           # [U] along the tool axis, centred on the TCP
    pad_thickness_m: float = 0.003        # [U] rubber
    finger_thickness_m: float = 0.008     # [U] behind the pad
    finger_width_m: float = 0.020         # [U]

    @property
    def tip_below_tcp_m(self) -> float:
        return self.pad_height_m / 2


HAND = _Hand()


@dataclass
class Part:
    """One convex collision part of an object, in the object's frame (base centre at the origin)."""
    kind: str                      # "box" or "cylinder"
    size: tuple                    # MuJoCo half-sizes
    pos: tuple
    quat: tuple = (1.0, 0.0, 0.0, 0.0)
    mass: float = 0.0


@dataclass
class ObjectModel:
    """The physics view of one placed object."""
    name: str
    label: str                     # glass, plastic, metal, opaque
    material: str
    parts: list = field(default_factory=list)
    hollow: bool = False
    wall_m: float | None = None    # true wall thickness
    top_m: float = 0.0

    @property
    def mass(self) -> float:
        return float(sum(p.mass for p in self.parts))


def _quat_from_matrix(r: np.ndarray) -> tuple:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(r).as_quat()
    return (float(w), float(x), float(y), float(z))


def _ring(profile_r, profile_z, t_true: float, density: float, segments: int) -> list[Part]:
    """Boxes on the outer surface of a body of revolution given by (r, z) samples, t_true thick (mass),
    at least MIN_COLLISION_WALL_M thick (collision), grown inwards."""
    tc = max(t_true, MIN_COLLISION_WALL_M)
    parts = []
    for i in range(len(profile_r) - 1):
        r0, r1, z0, z1 = profile_r[i], profile_r[i + 1], profile_z[i], profile_z[i + 1]
        slant = math.hypot(r1 - r0, z1 - z0)
        if slant <= 0:
            continue
        # in the (radial, z) plane: u along the slant, n the outward normal
        ur, uz = (r1 - r0) / slant, (z1 - z0) / slant
        nr, nz = uz, -ur
        rm, zm = 0.5 * (r0 + r1), 0.5 * (z0 + z1)
        cr, cz = rm - nr * tc / 2, zm - nz * tc / 2          # box centre: half a wall inside the surface
        width = 2 * math.pi * rm / segments
        mass = slant * width * t_true * density
        for k in range(segments):
            phi = 2 * math.pi * (k + 0.5) / segments
            c, s = math.cos(phi), math.sin(phi)
            radial = np.array([c, s, 0.0])
            tang = np.array([-s, c, 0.0])
            n = nr * radial + np.array([0, 0, nz])
            u = ur * radial + np.array([0, 0, uz])
            rot = np.column_stack([n, tang, u])             # box x: through the wall, y: around, z: along
            pos = (cr * c, cr * s, cz)
            # 8 % wider than the arc: neighbouring boxes overlap instead of leaving slits at the inner face
            parts.append(Part("box", (tc / 2, width * 0.54, slant / 2), tuple(map(float, pos)),
                              _quat_from_matrix(rot), mass))
    return parts


def _disc(radius: float, z_bottom: float, t_true: float, density: float) -> Part:
    tc = max(t_true, MIN_COLLISION_WALL_M)
    return Part("cylinder", (radius, tc / 2), (0.0, 0.0, z_bottom + tc / 2),
                mass=math.pi * radius ** 2 * t_true * density)


def _bowl_profile(spec, bands: int):
    rb = spec.bottom_radius_m
    phi = np.linspace(0.0, np.pi / 2, bands + 1)
    return rb + (spec.radius_m - rb) * np.sin(phi), spec.height_m * (1 - np.cos(phi))


def object_parts(spec, *, segments: int = 20, bowl_bands: int = 4) -> ObjectModel:
    """The catalogue object ``spec`` (:class:`~fusegrasp_sim.scenes.ObjectSpec`) as convex parts with masses."""
    rho = DENSITY[spec.material]
    m = ObjectModel(spec.name, spec.label, spec.material, top_m=float(spec.top_m), wall_m=spec.wall_m)
    sh = spec.shape
    if sh in ("cup", "glass", "vase", "bowl", "plate"):
        t = float(spec.wall_m)
        if sh in ("bowl", "plate"):
            r, z = _bowl_profile(spec, bowl_bands)
        else:
            r = np.array([spec.bottom_radius_m, spec.radius_m])
            z = np.array([0.0, spec.height_m])
        m.parts += _ring(r, z, t, rho, segments)
        m.parts.append(_disc(float(r[0]), 0.0, t, rho))
        m.hollow = True
    elif sh == "bottle" or (sh == "can"):
        t = float(spec.wall_m) if spec.wall_m else CAN_WALL_M
        tc = max(t, MIN_COLLISION_WALL_M)
        m.parts += _ring(np.array([spec.radius_m, spec.radius_m]), np.array([tc, spec.height_m - tc]), t, rho,
                         segments)
        m.parts.append(_disc(spec.radius_m, 0.0, t, rho))
        m.parts.append(_disc(spec.radius_m, spec.height_m - tc, t, rho))
        m.hollow, m.wall_m = True, t
    elif sh == "cylinder":
        m.parts.append(Part("cylinder", (spec.radius_m, spec.height_m / 2), (0.0, 0.0, spec.height_m / 2),
                            mass=math.pi * spec.radius_m ** 2 * spec.height_m * rho))
    elif sh in ("box", "cuboid", "block"):
        lx, ly, lz = spec.size_m
        if spec.wall_m:
            t = float(spec.wall_m)
            tc = max(t, MIN_COLLISION_WALL_M)
            # two side walls across x, two across y (between them), bottom and lid
            for sx in (-1, 1):
                m.parts.append(Part("box", (tc / 2, ly / 2, lz / 2), (sx * (lx / 2 - tc / 2), 0.0, lz / 2),
                                    mass=ly * lz * t * rho))
            for sy in (-1, 1):
                m.parts.append(Part("box", (lx / 2 - tc, tc / 2, lz / 2), (0.0, sy * (ly / 2 - tc / 2), lz / 2),
                                    mass=(lx - 2 * t) * lz * t * rho))
            for zc in (tc / 2, lz - tc / 2):
                m.parts.append(Part("box", (lx / 2 - tc, ly / 2 - tc, tc / 2), (0.0, 0.0, zc),
                                    mass=(lx - 2 * t) * (ly - 2 * t) * t * rho))
            m.hollow = True
        else:
            m.parts.append(Part("box", (lx / 2, ly / 2, lz / 2), (0.0, 0.0, lz / 2), mass=lx * ly * lz * rho))
    else:
        raise ValueError(f"{spec.name}: no trial-world model for shape {sh!r}")
    return m


def object_mass(spec) -> float:
    return object_parts(spec).mass


def _f(v) -> str:
    return " ".join(f"{float(x):.6g}" for x in v)


def build_world(scene, *, hand_xyz=(0.0, 0.0, 0.40), opening_m: float = 0.08, segments: int = 20):
    """MJCF text of the trial world for the :class:`~fusegrasp_sim.scenes.TabletopScene` ``scene`` and the
    object models (list of :class:`ObjectModel`, in the scene's order).

    Bodies ``obj{i}`` (free joints ``obj{i}_free``, geoms ``obj{i}_p{k}``), ``hand`` (mocap), fingers
    ``finger_l``/``finger_r`` with slide joints ``jl``/``jr`` (the pad face's distance from the hand's axis)
    and motors ``al``/``ar`` (positive: opening), pads ``pad_l``/``pad_r``, table geom ``table``."""
    h = HAND
    models = [object_parts(o.spec, segments=segments) for o in scene.objects]
    lx, ly = scene.table_size_m
    out = ['<mujoco model="fusegrasp-trial">',
           f'  <option timestep="{TIMESTEP_S}" cone="elliptic" impratio="10" integrator="implicitfast"/>',
           '  <size memory="64M"/>',
           '  <default><geom condim="3" friction="%g 0.005 0.0001" %s/>'
           '</default>' % (TABLE_FRICTION, SOFT),
           '  <worldbody>',
           f'    <geom name="table" type="box" size="{lx / 2} {ly / 2} 0.01" pos="0 0 -0.01" rgba="0.6 0.45 0.3 1"/>',
           '    <geom name="floor" type="plane" size="2 2 0.1" pos="0 0 -0.4" rgba="0.3 0.3 0.3 1"/>']
    for i, (o, m) in enumerate(zip(scene.objects, models)):
        cx, cy = o.centre_xy_m
        c, s = math.cos(o.yaw_rad / 2), math.sin(o.yaw_rad / 2)
        rgba = {"glass": "0.6 0.85 0.9 0.5", "plastic": "0.9 0.9 0.7 0.5"}.get(m.label, "0.5 0.5 0.5 1")
        out.append(f'    <body name="obj{i}" pos="{cx:.6g} {cy:.6g} 0.0005" quat="{c:.8g} 0 0 {s:.8g}">')
        out.append(f'      <freejoint name="obj{i}_free"/>')
        for k, p in enumerate(m.parts):
            out.append(f'      <geom name="obj{i}_p{k}" type="{p.kind}" size="{_f(p.size)}" pos="{_f(p.pos)}" '
                       f'quat="{_f(p.quat)}" mass="{p.mass:.6g}" rgba="{rgba}"/>')
        out.append('    </body>')
    q0 = min(opening_m, 2 * h.travel_m) / 2
    fx = h.finger_thickness_m
    finger_len = h.tcp_m + h.tip_below_tcp_m - h.finger_base_m
    # The arm sets the mocap body; the hand follows it through a stiff weld, so it has a real velocity
    # (a mocap body is moved by teleporting, and friction, which acts on velocities, could not carry an
    # object in fingers attached to it directly).
    out += [f'    <body name="flange" mocap="true" pos="{_f(hand_xyz)}"/>',
            f'    <body name="hand" pos="{_f(hand_xyz)}" gravcomp="1">',
            '      <freejoint name="hand_free"/>',
            f'      <geom name="palm" type="box" size="{_f(h.palm_half_m)}" pos="0 0 {-h.palm_half_m[2]:.6g}" '
            f'mass="{h.mass_kg}" rgba="0.9 0.9 0.9 1"/>',
            f'      <site name="tcp" pos="0 0 {-h.tcp_m}" size="0.003"/>']
    for side, sgn in (("l", 1), ("r", -1)):
        out += [f'      <body name="finger_{side}" pos="0 0 {-h.finger_base_m}" gravcomp="1">',
                f'        <joint name="j{side}" type="slide" axis="{sgn} 0 0" range="0 {h.travel_m}" damping="2" '
                f'armature="0.01" ref="0"/>',
                f'        <geom name="finger_{side}_body" type="box" size="{fx / 2} {h.finger_width_m / 2} '
                f'{finger_len / 2}" pos="{sgn * (h.pad_thickness_m + fx / 2):.6g} 0 {-finger_len / 2:.6g}" '
                f'mass="{h.finger_mass_kg}" rgba="0.2 0.2 0.2 1"/>',
                f'        <geom name="pad_{side}" type="box" contype="0" conaffinity="0" size="{h.pad_thickness_m / 2} '
                f'{h.pad_width_m / 2} {h.pad_height_m / 2}" pos="{sgn * h.pad_thickness_m / 2:.6g} 0 '
                f'{-(h.tcp_m - h.finger_base_m):.6g}" mass="0.002" rgba="0.1 0.1 0.1 1"/>',
                '      </body>']
    out += ['    </body>', '  </worldbody>', '  <contact>']
    mu_t = pad_friction("opaque")
    for side in ("l", "r"):
        out.append(f'    <pair geom1="pad_{side}" geom2="table" condim="4" {PAIR_SOFT} friction="{mu_t[0]} {mu_t[0]} {mu_t[1]:.6g} '
                   f'0.0001 0.0001"/>')
        for i, m in enumerate(models):
            mu, tors = pad_friction(m.label)
            for k in range(len(m.parts)):
                out.append(f'    <pair geom1="pad_{side}" geom2="obj{i}_p{k}" condim="4" {PAIR_SOFT} '
                           f'friction="{mu} {mu} {tors:.6g} 0.0001 0.0001"/>')
    out += ['    <exclude body1="finger_l" body2="finger_r"/>', '    <exclude body1="hand" body2="finger_l"/>',
            '    <exclude body1="hand" body2="finger_r"/>', '  </contact>',
            '  <equality><weld body1="flange" body2="hand" solref="0.005 1" solimp="0.95 0.99 0.001"/></equality>',
            '  <actuator>',
            f'    <motor name="al" joint="jl" ctrlrange="{-2 * h.max_force_n} {2 * h.max_force_n}"/>',
            f'    <motor name="ar" joint="jr" ctrlrange="{-2 * h.max_force_n} {2 * h.max_force_n}"/>',
            '  </actuator>', '</mujoco>']
    return "\n".join(out), models, q0
