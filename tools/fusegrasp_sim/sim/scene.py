"""Scene description for the scan simulator: point targets, objects on a table, sampled as facets.

World frame (docs/design.md §3): origin at the table centre, table surface z = 0, z up; the radar scans
above at z0 looking down.

Scatterers
----------
* :class:`PointTarget` — an isotropic point with a complex scattering amplitude ``a`` (m), defined so
  the echo field ratio is ``a · e^{+jk(R_t+R_r)} / (R_t R_r)``; ``|a|² = σ / 4π`` for an RCS σ.
* Objects — :class:`Cup`, :class:`Bowl` (open-top vessels), :class:`Cylinder`, :class:`Cuboid`
  (closed; solid when ``wall_thickness_m`` is None, else hollow). :meth:`Scene.compile` samples every
  visible-from-above surface as facets at ≤ ``spacing_m`` (λ/2 of the highest swept frequency by
  default) with outward normals and areas. Each facet belongs to a *spectral class*: the material's
  reflection over the band (ITU-R P.2040 slab formula for walls, half-space for solids), optionally
  times the two-way transmission through a wall it is seen through.
* :class:`Table` — a flat dielectric slab top at z = 0 (image method in :mod:`.signal`).

The facet scattering model itself (physical-optics amplitude, cos^q lobe, visibility) is applied in
:mod:`fusegrasp_sim.sim.signal`; this module only describes geometry and materials.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Union

import numpy as np

from .materials import C, Material, get_material

__all__ = [
    "PointTarget", "Cup", "Bowl", "Cylinder", "Cuboid", "Table", "Scene", "CompiledScene",
    "SpectralClass", "default_facet_spacing_m",
]


# ------------------------------------------------------------------------------------------ objects
@dataclass(frozen=True)
class PointTarget:
    """An isotropic point scatterer.

    Parameters
    ----------
    position_m : (3,) float
        World position (m).
    amplitude_m : complex
        Scattering amplitude a (m): echo field ratio ``a e^{+jk(R_t+R_r)} / (R_t R_r)``; ``|a|² = σ/4π``.
    """
    position_m: tuple[float, float, float]
    amplitude_m: complex = 1.0 + 0j

    @classmethod
    def from_rcs(cls, position_m, rcs_m2: float, phase_rad: float = 0.0) -> "PointTarget":
        """A point of radar cross-section ``rcs_m2`` (m²) and scattering phase ``phase_rad``."""
        return cls(tuple(map(float, position_m)), complex(np.sqrt(rcs_m2 / (4 * np.pi)) * np.exp(1j * phase_rad)))


@dataclass(frozen=True)
class _Vessel:
    centre_xy_m: tuple[float, float]
    radius_m: float                      # outer radius at the rim
    height_m: float
    wall_thickness_m: float
    material: str = "soda_lime_glass"
    bottom_radius_m: float | None = None  # outer radius at the base (None: shape default)
    bottom_thickness_m: float | None = None  # None: = wall_thickness_m
    z_m: float = 0.0                     # height of the base above the table

    def _check(self):
        if self.radius_m <= 0 or self.height_m <= 0 or self.wall_thickness_m <= 0:
            raise ValueError(f"{type(self).__name__}: radius, height and wall thickness must be > 0")
        if self.wall_thickness_m >= min(self.radius_m, self.height_m) / 2:
            raise ValueError(f"{type(self).__name__}: wall_thickness_m {self.wall_thickness_m} too large")


@dataclass(frozen=True)
class Cup(_Vessel):
    """Open-top vessel with a straight (optionally tapered) wall and a flat bottom (a tumbler).

    ``bottom_radius_m`` None means a straight wall (= ``radius_m``).
    """

    def profile(self, n: int = 2):
        rb = self.radius_m if self.bottom_radius_m is None else self.bottom_radius_m
        s = np.linspace(0.0, 1.0, n)
        return rb + (self.radius_m - rb) * s, self.height_m * s


@dataclass(frozen=True)
class Bowl(_Vessel):
    """Open-top vessel whose outer wall is a quarter ellipse from the foot to a vertical rim.

    Outer profile ``r(φ) = r_b + (R − r_b) sin φ``, ``z(φ) = h (1 − cos φ)``, φ ∈ [0, π/2]: flat at the
    foot (radius ``bottom_radius_m``, default 0.45 R), vertical at the rim.
    """

    def profile(self, n: int = 257):
        rb = 0.45 * self.radius_m if self.bottom_radius_m is None else self.bottom_radius_m
        phi = np.linspace(0.0, np.pi / 2, n)
        return rb + (self.radius_m - rb) * np.sin(phi), self.height_m * (1 - np.cos(phi))


@dataclass(frozen=True)
class Cylinder:
    """Closed upright cylinder; solid when ``wall_thickness_m`` is None, else a hollow closed container."""
    centre_xy_m: tuple[float, float]
    radius_m: float
    height_m: float
    material: str = "pmma"
    wall_thickness_m: float | None = None
    z_m: float = 0.0


@dataclass(frozen=True)
class Cuboid:
    """Closed box, axis-aligned then turned by ``yaw_rad`` about z; solid or hollow (``wall_thickness_m``)."""
    centre_xy_m: tuple[float, float]
    size_m: tuple[float, float, float]
    material: str = "pmma"
    wall_thickness_m: float | None = None
    yaw_rad: float = 0.0
    z_m: float = 0.0


SceneObject = Union[Cup, Bowl, Cylinder, Cuboid]


@dataclass(frozen=True)
class Table:
    """The table top: a dielectric slab at z = 0 with its upper face at z = 0.

    ``material`` defaults to laminated chipboard ([U], see :mod:`.materials`), 18 mm thick [U].
    """
    material: str = "table_chipboard"
    thickness_m: float | None = 0.018
    size_m: tuple[float, float] = (0.50, 0.50)
    centre_xy_m: tuple[float, float] = (0.0, 0.0)

    def reflection(self, freqs_hz) -> np.ndarray:
        """Reflection coefficient (ITU convention) over ``freqs_hz``."""
        return get_material(self.material).reflection(freqs_hz, self.thickness_m)

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """Whether points ``xy`` (…, 2) lie on the table top."""
        xy = np.asarray(xy)
        return ((np.abs(xy[..., 0] - self.centre_xy_m[0]) <= self.size_m[0] / 2)
                & (np.abs(xy[..., 1] - self.centre_xy_m[1]) <= self.size_m[1] / 2))


# ------------------------------------------------------------------------------- spectral classes
@dataclass(frozen=True)
class SpectralClass:
    """Frequency dependence shared by a group of facets (or of the table return).

    ``kind``:
      * ``'reflect'``: reflection of ``material`` (slab of ``thickness_m``; None: half-space);
      * ``'reflect_through'``: the same, times the two-way excess transmission through a wall of
        ``through_material``/``through_thickness_m`` (an inner surface seen through the near wall);
      * ``'point'``: 1 (point targets);
      * ``'table'``: the table's reflection times the two-way excess transmission through
        ``through_*`` (None: nothing in the way).
    """
    kind: str
    material: str | None = None
    thickness_m: float | None = None
    through_material: str | None = None
    through_thickness_m: float | None = None
    through_count: int = 1   # walls crossed each way

    def itu_factor(self, freqs_hz: np.ndarray, table: Table | None = None) -> np.ndarray:
        """Complex factor in the ITU convention (reflection × transmissions), (nf,)."""
        f = np.atleast_1d(np.asarray(freqs_hz, float))
        if self.kind == "point":
            return np.ones(f.shape, complex)
        if self.kind == "table":
            if table is None:
                raise ValueError("a 'table' spectral class needs the Table")
            g = table.reflection(f)
        else:
            g = get_material(self.material).reflection(f, self.thickness_m)
        if self.through_material is not None:
            g = g * excess_transmission(self.through_material, self.through_thickness_m, f) ** (2 * self.through_count)
        return g


def excess_transmission(material: str | Material, thickness_m: float, freqs_hz: np.ndarray) -> np.ndarray:
    """One-way slab transmission relative to the air path it replaces (ITU convention), (nf,)."""
    f = np.atleast_1d(np.asarray(freqs_hz, float))
    k0 = 2 * np.pi * f / C
    return get_material(material).transmission(f, thickness_m) * np.exp(1j * k0 * thickness_m)


# ------------------------------------------------------------------------------- facet sampling
def default_facet_spacing_m(max_freq_hz: float) -> float:
    """λ/2 at the highest swept frequency (m): the sampling that keeps grating lobes at grazing."""
    return C / max_freq_hz / 2


def _resample_profile(r: np.ndarray, z: np.ndarray, spacing: float):
    """Midpoints, unit tangents and lengths of ≤ ``spacing`` arc elements of the polyline (r, z)."""
    seg = np.hypot(np.diff(r), np.diff(z))
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(int(np.ceil(s[-1] / spacing)), 1)
    edges = np.linspace(0.0, s[-1], n + 1)
    mid = (edges[:-1] + edges[1:]) / 2
    rm, zm = np.interp(mid, s, r), np.interp(mid, s, z)
    # tangent from a small central difference on the polyline
    h = min(spacing, s[-1]) * 1e-3
    ra, za = np.interp(mid - h, s, r), np.interp(mid - h, s, z)
    rb, zb = np.interp(mid + h, s, r), np.interp(mid + h, s, z)
    t = np.stack([rb - ra, zb - za], -1)
    t /= np.linalg.norm(t, axis=-1, keepdims=True)
    return rm, zm, t, np.full(n, s[-1] / n)


def _revolve(rm, zm, tangent, ds, spacing, outward_sign: float):
    """Sample the surface of revolution of profile midpoints (rm, zm) about the z axis.

    The profile normal is the tangent turned by −90° (pointing to larger r for a profile going up)
    times ``outward_sign``. Returns positions (P, 3), normals (P, 3), areas (P,) about the origin.
    """
    pos, nor, area = [], [], []
    for r, z, (tr, tz), d in zip(rm, zm, tangent, ds):
        nr, nz = tz * outward_sign, -tr * outward_sign
        if r < 1e-9:
            pos.append(np.array([[0.0, 0.0, z]]))
            nor.append(np.array([[0.0, 0.0, np.sign(nz) or 1.0]]))
            area.append(np.array([np.pi * (d / 2) ** 2]))
            continue
        nphi = max(int(np.ceil(2 * np.pi * r / spacing)), 3)
        phi = (np.arange(nphi) + 0.5) * 2 * np.pi / nphi
        c, s = np.cos(phi), np.sin(phi)
        pos.append(np.stack([r * c, r * s, np.full(nphi, z)], -1))
        nor.append(np.stack([nr * c, nr * s, np.full(nphi, nz)], -1))
        area.append(np.full(nphi, 2 * np.pi * r * d / nphi))
    return np.concatenate(pos), np.concatenate(nor), np.concatenate(area)


def _disc(radius: float, z: float, spacing: float, up: bool, r_inner: float = 0.0):
    """Annulus/disc r_inner ≤ r ≤ radius at height z with normal ±z."""
    if radius <= r_inner:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
    n = max(int(np.ceil((radius - r_inner) / spacing)), 1)
    edges = np.linspace(r_inner, radius, n + 1)
    rm = (edges[:-1] + edges[1:]) / 2
    sgn = 1.0 if up else -1.0
    pos, nor, area = [], [], []
    for i, r in enumerate(rm):
        a_ring = np.pi * (edges[i + 1] ** 2 - edges[i] ** 2)
        nphi = max(int(np.ceil(2 * np.pi * r / spacing)), 1 if r < spacing else 3)
        phi = (np.arange(nphi) + 0.5) * 2 * np.pi / nphi
        rr = r if nphi > 1 else 0.0
        pos.append(np.stack([rr * np.cos(phi), rr * np.sin(phi), np.full(nphi, z)], -1))
        nor.append(np.tile([0.0, 0.0, sgn], (nphi, 1)))
        area.append(np.full(nphi, a_ring / nphi))
    return np.concatenate(pos), np.concatenate(nor), np.concatenate(area)


def _rect(u_len: float, v_len: float, spacing: float):
    """Grid of cell centres on a u_len × v_len rectangle centred at 0: (P, 2) and the cell area."""
    nu, nv = max(int(np.ceil(u_len / spacing)), 1), max(int(np.ceil(v_len / spacing)), 1)
    u = (np.arange(nu) + 0.5) / nu * u_len - u_len / 2
    v = (np.arange(nv) + 0.5) / nv * v_len - v_len / 2
    uu, vv = np.meshgrid(u, v, indexing="ij")
    return np.stack([uu.ravel(), vv.ravel()], -1), (u_len / nu) * (v_len / nv)


def _box_faces(lx, ly, lz, z0, spacing, inward: bool):
    """Top and four side faces of an axis-aligned box centred on x = y = 0, base at z0 (bottom left out).

    ``inward``: normals point into the box (inner surfaces of a hollow box; the top then faces down
    and is left out, the bottom's inner face is added instead).
    """
    pos, nor, area = [], [], []
    sgn = -1.0 if inward else 1.0
    # horizontal face: outer top (normal +z) or inner bottom (normal +z, at the floor)
    uv, a = _rect(lx, ly, spacing)
    zf = z0 if inward else z0 + lz
    pos.append(np.column_stack([uv, np.full(len(uv), zf)]))
    nor.append(np.tile([0.0, 0.0, 1.0], (len(uv), 1)))
    area.append(np.full(len(uv), a))
    for axis, half in ((0, lx / 2), (1, ly / 2)):
        other = ly if axis == 0 else lx
        uv, a = _rect(other, lz, spacing)
        for side in (-1.0, 1.0):
            p = np.zeros((len(uv), 3))
            p[:, axis] = side * half
            p[:, 1 - axis] = uv[:, 0]
            p[:, 2] = z0 + lz / 2 + uv[:, 1]
            n = np.zeros((len(uv), 3))
            n[:, axis] = side * sgn
            pos.append(p)
            nor.append(n)
            area.append(np.full(len(uv), a))
    return np.concatenate(pos), np.concatenate(nor), np.concatenate(area)


def _offset_profile(r, z, t):
    """Offset the polyline (r, z) by t along its left-hand (inward/upward) normal."""
    dr, dz = np.gradient(r), np.gradient(z)
    L = np.hypot(dr, dz)
    nr, nz = -dz / L, dr / L          # left normal of a profile going outwards-up: towards the axis/up
    return r + t * nr, z + t * nz


@dataclass
class _Surface:
    pos: np.ndarray
    nor: np.ndarray
    area: np.ndarray
    spectral: SpectralClass
    object_id: int
    image_paths: bool = True         # also scatters via the table (outer surfaces)
    cavity: tuple | None = None      # ('circle', cx, cy, z_rim, r_open) for the open/through split


def _object_surfaces(obj, oid: int, spacing: float) -> list[_Surface]:
    """The facet surfaces of one object (positions in world coordinates)."""
    out: list[_Surface] = []
    if isinstance(obj, (Cup, Bowl)):
        obj._check()
        mat, t = obj.material, obj.wall_thickness_m
        tb = obj.bottom_thickness_m or t
        cx, cy = obj.centre_xy_m
        r, z = obj.profile()
        wall = SpectralClass("reflect", mat, t)
        # outer wall (normal away from the axis); the outer bottom lies on the table and is left out
        rm, zm, tan, ds = _resample_profile(r, z, spacing)
        p, n, a = _revolve(rm, zm, tan, ds, spacing, +1.0)
        out.append(_Surface(p, n, a, wall, oid, True))
        # rim annulus (normal up)
        p, n, a = _disc(obj.radius_m, obj.height_m, spacing, True, r_inner=obj.radius_m - t)
        out.append(_Surface(p, n, a, wall, oid, True))
        # inner wall and inner bottom: seen through the opening, or through the near wall
        ri, zi = _offset_profile(r, z, t)
        keep = zi >= tb
        ri, zi = ri[keep], zi[keep]
        if isinstance(obj, Cup):
            ri = np.array([obj.profile()[0][0] - t, obj.radius_m - t])
            zi = np.array([tb, obj.height_m])
        r_open = obj.radius_m - t
        cav = ("circle", cx, cy, obj.z_m + obj.height_m, r_open)
        inner_pieces = []
        rm, zm, tan, ds = _resample_profile(ri, zi, spacing)
        inner_pieces.append(_revolve(rm, zm, tan, ds, spacing, -1.0))
        inner_pieces.append(_disc(float(ri[0]), tb, spacing, True))
        bottom_cls = SpectralClass("reflect", mat, tb)
        for k, (p, n, a) in enumerate(inner_pieces):
            cls_open = wall if k == 0 else bottom_cls
            cls_thru = SpectralClass("reflect_through", mat, cls_open.thickness_m, mat, t)
            out.append(_Surface(p, n, a, cls_open, oid, False, cav + ("open",)))
            out.append(_Surface(p, n, a, cls_thru, oid, False, cav + ("through",)))
        for s in out:
            s.pos = s.pos + np.array([cx, cy, obj.z_m]) if s.pos.size else s.pos
    elif isinstance(obj, Cylinder):
        cx, cy = obj.centre_xy_m
        t = obj.wall_thickness_m
        outer = SpectralClass("reflect", obj.material, t)
        rm, zm, tan, ds = _resample_profile(np.array([obj.radius_m, obj.radius_m]), np.array([0.0, obj.height_m]),
                                            spacing)
        p, n, a = _revolve(rm, zm, tan, ds, spacing, +1.0)
        out.append(_Surface(p, n, a, outer, oid, True))
        p, n, a = _disc(obj.radius_m, obj.height_m, spacing, True)
        out.append(_Surface(p, n, a, outer, oid, True))
        if t is not None:
            thru = SpectralClass("reflect_through", obj.material, t, obj.material, t)
            ri = obj.radius_m - t
            rm, zm, tan, ds = _resample_profile(np.array([ri, ri]), np.array([t, obj.height_m - t]), spacing)
            p, n, a = _revolve(rm, zm, tan, ds, spacing, -1.0)
            out.append(_Surface(p, n, a, thru, oid, False, ("circle", cx, cy, obj.z_m + obj.height_m, 0.0, "through")))
            p, n, a = _disc(ri, t, spacing, True)
            out.append(_Surface(p, n, a, thru, oid, False, ("circle", cx, cy, obj.z_m + obj.height_m, 0.0, "through")))
        for s in out:
            s.pos = s.pos + np.array([cx, cy, obj.z_m])
    elif isinstance(obj, Cuboid):
        lx, ly, lz = obj.size_m
        t = obj.wall_thickness_m
        outer = SpectralClass("reflect", obj.material, t)
        c, s_ = np.cos(obj.yaw_rad), np.sin(obj.yaw_rad)
        rot = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1.0]])
        shift = np.array([obj.centre_xy_m[0], obj.centre_xy_m[1], obj.z_m])
        p, n, a = _box_faces(lx, ly, lz, 0.0, spacing, inward=False)
        out.append(_Surface(p @ rot.T + shift, n @ rot.T, a, outer, oid, True))
        if t is not None:
            thru = SpectralClass("reflect_through", obj.material, t, obj.material, t)
            p, n, a = _box_faces(lx - 2 * t, ly - 2 * t, lz - 2 * t, t, spacing, inward=True)
            cav = ("circle", obj.centre_xy_m[0], obj.centre_xy_m[1], obj.z_m + lz, 0.0, "through")
            out.append(_Surface(p @ rot.T + shift, n @ rot.T, a, thru, oid, False, cav))
    else:
        raise TypeError(f"unknown scene object {obj!r}")
    return out


def _footprint(obj) -> tuple:
    """('circle', cx, cy, r) or ('rect', cx, cy, hx, hy, yaw) of the object's shadow on the table."""
    if isinstance(obj, (Cup, Bowl, Cylinder)):
        return ("circle", obj.centre_xy_m[0], obj.centre_xy_m[1], obj.radius_m)
    return ("rect", obj.centre_xy_m[0], obj.centre_xy_m[1], obj.size_m[0] / 2, obj.size_m[1] / 2, obj.yaw_rad)


def _under_table_class(obj) -> SpectralClass:
    """Table return seen through the object (two-way), for specular points inside its footprint."""
    if isinstance(obj, (Cup, Bowl)):
        return SpectralClass("table", through_material=obj.material,
                             through_thickness_m=obj.bottom_thickness_m or obj.wall_thickness_m)
    h = obj.height_m if isinstance(obj, Cylinder) else obj.size_m[2]
    if obj.wall_thickness_m is None:
        return SpectralClass("table", through_material=obj.material, through_thickness_m=h)
    return SpectralClass("table", through_material=obj.material, through_thickness_m=obj.wall_thickness_m,
                         through_count=2)


def inside_footprint(fp: tuple, xy: np.ndarray) -> np.ndarray:
    """Whether points ``xy`` (…, 2) fall inside footprint ``fp`` (see :func:`_footprint`)."""
    xy = np.asarray(xy, float)
    if fp[0] == "circle":
        return np.hypot(xy[..., 0] - fp[1], xy[..., 1] - fp[2]) <= fp[3]
    _, cx, cy, hx, hy, yaw = fp
    dx, dy = xy[..., 0] - cx, xy[..., 1] - cy
    c, s = np.cos(yaw), np.sin(yaw)
    u, v = c * dx + s * dy, -s * dx + c * dy
    return (np.abs(u) <= hx) & (np.abs(v) <= hy)


# ------------------------------------------------------------------------------------------ scene
@dataclass(frozen=True)
class Scene:
    """Everything the radar sees: objects, point targets and (optionally) the table.

    Parameters
    ----------
    objects : tuple of Cup, Bowl, Cylinder, Cuboid
    points : tuple of PointTarget
    table : Table or None
        None: no table (free space below the objects).
    """
    objects: tuple = ()
    points: tuple = ()
    table: Table | None = field(default_factory=Table)

    def to_dict(self) -> dict:
        """JSON-ready description (for the session's /truth)."""
        def one(o):
            d = asdict(o)
            d["type"] = type(o).__name__
            if "amplitude_m" in d:
                d["amplitude_m"] = {"re": float(np.real(o.amplitude_m)), "im": float(np.imag(o.amplitude_m))}
            return d
        return {"objects": [one(o) for o in self.objects], "points": [one(p) for p in self.points],
                "table": None if self.table is None else one(self.table)}

    def compile(self, spacing_m: float) -> "CompiledScene":
        """Sample all surfaces at ≤ ``spacing_m`` and group facets by spectral class.

        Parameters
        ----------
        spacing_m : float
            Largest facet pitch (m); use :func:`default_facet_spacing_m` (λ/2 at the top of the band).
        """
        if spacing_m <= 0:
            raise ValueError("spacing_m must be > 0")
        surfaces: list[_Surface] = []
        for oid, obj in enumerate(self.objects):
            surfaces.extend(s for s in _object_surfaces(obj, oid, spacing_m) if len(s.area))
        classes: list[SpectralClass] = []
        cavities: list[tuple] = []
        rows = []
        for s in surfaces:
            if s.spectral not in classes:
                classes.append(s.spectral)
            ci = classes.index(s.spectral)
            cav = -1
            if s.cavity is not None:
                if s.cavity not in cavities:
                    cavities.append(s.cavity)
                cav = cavities.index(s.cavity)
            rows.append((ci, s, cav))
        rows.sort(key=lambda r: r[0])
        if rows:
            pos = np.concatenate([r[1].pos for r in rows])
            nor = np.concatenate([r[1].nor for r in rows])
            area = np.concatenate([r[1].area for r in rows])
            cls = np.concatenate([np.full(len(r[1].area), r[0]) for r in rows])
            oid = np.concatenate([np.full(len(r[1].area), r[1].object_id) for r in rows])
            img = np.concatenate([np.full(len(r[1].area), r[1].image_paths) for r in rows])
            cav = np.concatenate([np.full(len(r[1].area), r[2]) for r in rows])
        else:
            pos = nor = np.zeros((0, 3))
            area = np.zeros(0)
            cls = oid = cav = np.zeros(0, int)
            img = np.zeros(0, bool)
        nor = nor / np.linalg.norm(nor, axis=-1, keepdims=True) if len(nor) else nor
        pts = np.array([p.position_m for p in self.points], float).reshape(-1, 3)
        amp = np.array([p.amplitude_m for p in self.points], complex)
        footprints = [_footprint(o) for o in self.objects]
        under = [_under_table_class(o) for o in self.objects]
        return CompiledScene(pos, nor, area, cls.astype(int), oid.astype(int), img.astype(bool), cav.astype(int),
                             classes, cavities, pts, amp, self.table, footprints, under, spacing_m)


@dataclass
class CompiledScene:
    """Facets and point targets as arrays (see :meth:`Scene.compile`).

    Attributes
    ----------
    position_m, normal : (P, 3) float
        Facet centres (m) and unit outward normals (into the cavity for inner surfaces).
    area_m2 : (P,) float
    spectral_class : (P,) int
        Index into ``classes``; facets are sorted by it (contiguous blocks).
    object_id : (P,) int
    image_paths : (P,) bool
        Facet also scatters via the table (TX→facet→table→RX etc.).
    cavity : (P,) int
        −1, or index into ``cavities``: (``'circle'``, cx, cy, z_rim, r_open, mode) where mode
        ``'open'`` means "visible only when the ray leaves through the opening" and ``'through'``
        "visible only through the wall" (the complementary copy of the same facet).
    points_m : (Q, 3), point_amplitude_m : (Q,) complex
    table : Table or None
    footprints, under_table_classes : per object, its shadow on the table and the table-return class there.
    spacing_m : float
    """
    position_m: np.ndarray
    normal: np.ndarray
    area_m2: np.ndarray
    spectral_class: np.ndarray
    object_id: np.ndarray
    image_paths: np.ndarray
    cavity: np.ndarray
    classes: list
    cavities: list
    points_m: np.ndarray
    point_amplitude_m: np.ndarray
    table: Table | None
    footprints: list
    under_table_classes: list
    spacing_m: float

    @property
    def num_facets(self) -> int:
        return len(self.area_m2)

    def class_starts(self) -> np.ndarray:
        """(C,) first facet index of every spectral class (classes with facets, in order)."""
        return np.searchsorted(self.spectral_class, np.arange(len(self.classes)))
