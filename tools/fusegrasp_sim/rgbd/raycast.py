"""Analytic ray caster for the tabletop scenes (NumPy only).

Why analytic primitives and not a mesh library: every catalogue object is a surface of revolution
(cups, glasses, vases, bowls, plates, bottles, cylinders — piecewise-linear profiles, i.e. cone
frusta and discs) or a box; ray–quadric and ray–slab intersections are closed-form, exact (no
tessellation error on the silhouettes that depth completion is scored on), vectorise over rays in
NumPy, and add no dependency. trimesh+embree or Open3D would bring large binary wheels for
geometry we can write in ~200 lines; Mitsuba/pybullet would also need scene export. The same
geometry (dimensions, wall thicknesses) feeds the radar simulator (:meth:`PlacedObject.to_sim`).

Every surface is an interface between a material and air; its normal points **into the air**
(outer walls: away from the axis; inner walls of a shell: into the cavity). A ray that meets a
surface against its normal enters the material, along it leaves the material.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Surface", "OpticalObject", "compile_objects", "intersect", "first_hit"]

EPS = 1e-7


@dataclass
class Surface:
    """One analytic surface.

    ``kind`` 'cone': frustum around the vertical axis (cx, cy): radius r0 at z0 to r1 at z1,
    ``sign`` +1 air outside, −1 air inside. 'disc': plane z with rin ≤ radius ≤ rout, ``sign`` +1
    air above, −1 below. 'box': yaw-rotated box half-sizes (hx, hy) from z0 to z1, ``sign`` +1 air
    outside, −1 inside.
    """
    kind: str
    obj: int
    p: tuple
    sign: float


@dataclass
class OpticalObject:
    index: int
    transparent: bool
    ior: float
    absorption_per_m: np.ndarray
    haze: float
    albedo: np.ndarray
    bbox: tuple           # (xmin, xmax, ymin, ymax, zmax)


def _offset(r, z, t):
    dr, dz = np.gradient(r), np.gradient(z)
    L = np.hypot(dr, dz)
    return r - t * dz / L, z + t * dr / L


def _revolved_profile(spec):
    """Outer profile (r, z) polyline of a revolved catalogue object (same shapes as the simulator)."""
    if spec.shape in ("bowl", "plate"):
        phi = np.linspace(0.0, np.pi / 2, 7)
        rb = spec.bottom_radius_m
        return rb + (spec.radius_m - rb) * np.sin(phi), spec.height_m * (1 - np.cos(phi))
    return np.array([spec.bottom_radius_m, spec.radius_m]), np.array([0.0, spec.height_m])


def compile_objects(scene) -> tuple[list[Surface], list[OpticalObject]]:
    """Surfaces and optical properties of a :class:`~fusegrasp_sim.scenes.TabletopScene`."""
    from ..scenes.catalogue import optical_properties

    surfs: list[Surface] = []
    objs: list[OpticalObject] = []
    zb = 1e-5                                    # bottoms just above the table (they win the tie)
    for k, po in enumerate(scene.objects):
        s = po.spec
        op = optical_properties(s.material)
        if s.absorption_per_m is not None:
            op["absorption_per_m"] = np.asarray(s.absorption_per_m, float)
        if s.haze is not None:
            op["haze"] = float(s.haze)
        cx, cy = po.centre_xy_m
        R = s.footprint_radius_m
        objs.append(OpticalObject(k, op["transparent"], op["ior"], op["absorption_per_m"], op["haze"], op["albedo"],
                                  (cx - R, cx + R, cy - R, cy + R, s.top_m)))
        if s.size_m is not None:
            hx, hy, h = s.size_m[0] / 2, s.size_m[1] / 2, s.size_m[2]
            surfs.append(Surface("box", k, (cx, cy, po.yaw_rad, hx, hy, zb, h), +1))
            if s.wall_m:
                t = s.wall_m
                surfs.append(Surface("box", k, (cx, cy, po.yaw_rad, hx - t, hy - t, t, h - t), -1))
            continue
        r, z = _revolved_profile(s)
        for i in range(len(r) - 1):
            surfs.append(Surface("cone", k, (cx, cy, max(z[i], zb), z[i + 1], r[i], r[i + 1]), +1))
        surfs.append(Surface("disc", k, (cx, cy, zb, 0.0, r[0]), -1))
        t = s.wall_m
        closed = s.shape in ("bottle", "cylinder", "can")
        if t is None:                              # solid: top cap
            surfs.append(Surface("disc", k, (cx, cy, s.height_m, 0.0, s.radius_m), +1))
            continue
        if closed:                                 # closed hollow cylinder (bottle)
            ri = s.radius_m - t
            surfs += [Surface("disc", k, (cx, cy, s.height_m, 0.0, s.radius_m), +1),
                      Surface("cone", k, (cx, cy, t, s.height_m - t, ri, ri), -1),
                      Surface("disc", k, (cx, cy, s.height_m - t, 0.0, ri), -1),
                      Surface("disc", k, (cx, cy, t, 0.0, ri), +1)]
            continue
        # open vessel: rim annulus, inner wall from the inner bottom (z = t) to the rim, inner bottom
        surfs.append(Surface("disc", k, (cx, cy, s.height_m, s.radius_m - t, s.radius_m), +1))
        if s.shape in ("bowl", "plate"):
            ri, zi = _offset(r, z, t)
            keep = zi >= t
            ri, zi = np.concatenate([[np.interp(t, zi, ri)], ri[keep]]), np.concatenate([[t], zi[keep]])
            ri[-1], zi[-1] = s.radius_m - t, s.height_m
        else:
            ri, zi = np.array([s.bottom_radius_m - t, s.radius_m - t]), np.array([t, s.height_m])
        for i in range(len(ri) - 1):
            if zi[i + 1] > zi[i]:
                surfs.append(Surface("cone", k, (cx, cy, zi[i], zi[i + 1], ri[i], ri[i + 1]), -1))
        surfs.append(Surface("disc", k, (cx, cy, t, 0.0, ri[0]), +1))
    return surfs, objs


def _hit_cone(o, d, p):
    cx, cy, z0, z1, r0, r1 = p
    b = (r1 - r0) / (z1 - z0)
    a = r0 - b * z0
    X0, Y0 = o[:, 0] - cx, o[:, 1] - cy
    rz = a + b * o[:, 2]
    A = d[:, 0] ** 2 + d[:, 1] ** 2 - b * b * d[:, 2] ** 2
    B = 2 * (X0 * d[:, 0] + Y0 * d[:, 1] - b * rz * d[:, 2])
    Cc = X0 ** 2 + Y0 ** 2 - rz ** 2
    disc = B * B - 4 * A * Cc
    ok = disc >= 0
    sq = np.sqrt(np.where(ok, disc, 0.0))
    small = np.abs(A) < 1e-12
    Asafe = np.where(small, 1.0, A)
    t1 = np.where(small, -Cc / np.where(B == 0, 1e-30, B), (-B - sq) / (2 * Asafe))
    t2 = np.where(small, np.inf, (-B + sq) / (2 * Asafe))
    lo, hi = np.minimum(t1, t2), np.maximum(t1, t2)
    best = np.full(len(o), np.inf)
    for t in (hi, lo):                               # lo wins where both valid
        zt = o[:, 2] + t * d[:, 2]
        v = ok & (t > EPS) & (zt >= z0) & (zt <= z1) & (a + b * zt > 0)
        best = np.where(v, t, best)
    P = o + best[:, None] * d
    n = np.stack([P[:, 0] - cx, P[:, 1] - cy, -(a + b * P[:, 2]) * b], -1)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    return best, n


def _hit_disc(o, d, p):
    cx, cy, z, rin, rout = p
    dz = np.where(np.abs(d[:, 2]) < 1e-15, 1e-15, d[:, 2])
    t = (z - o[:, 2]) / dz
    P = o[:, :2] + t[:, None] * d[:, :2]
    rr = np.hypot(P[:, 0] - cx, P[:, 1] - cy)
    v = (t > EPS) & (rr <= rout) & (rr >= rin)
    n = np.zeros_like(o)
    n[:, 2] = 1.0
    return np.where(v, t, np.inf), n


def _hit_box(o, d, p):
    cx, cy, yaw, hx, hy, z0, z1 = p
    c, s = np.cos(yaw), np.sin(yaw)
    ox, oy = o[:, 0] - cx, o[:, 1] - cy
    lo_ = np.stack([c * ox + s * oy, -s * ox + c * oy, o[:, 2]], -1)
    ld = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], -1)
    bmin = np.array([-hx, -hy, z0])
    bmax = np.array([hx, hy, z1])
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.where(np.abs(ld) < 1e-15, 1e-15, ld)
        ta, tb = (bmin - lo_) * inv, (bmax - lo_) * inv
    tmin, tmax = np.minimum(ta, tb), np.maximum(ta, tb)
    tn, tf = tmin.max(1), tmax.min(1)
    an, af = tmin.argmax(1), tmax.argmin(1)
    hit = tf >= np.maximum(tn, EPS)
    use_near = tn > EPS
    t = np.where(hit, np.where(use_near, tn, tf), np.inf)
    axis = np.where(use_near, an, af)
    ln = np.zeros_like(lo_)
    idx = np.arange(len(o))
    ln[idx, axis] = np.sign(ld[idx, axis]) * np.where(use_near, -1.0, 1.0)   # outward at that face
    n = np.stack([c * ln[:, 0] - s * ln[:, 1], s * ln[:, 0] + c * ln[:, 1], ln[:, 2]], -1)
    return t, n


_HIT = {"cone": _hit_cone, "disc": _hit_disc, "box": _hit_box}


def intersect(o: np.ndarray, d: np.ndarray, surfaces: list[Surface]):
    """Nearest hit of rays (o, d) (N, 3) with ``surfaces``.

    Returns
    -------
    t : (N,) distance (inf: no hit); surface : (N,) index (−1); normal : (N, 3) pointing into the air.
    """
    n_r = len(d)
    o = np.broadcast_to(o, d.shape)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return _intersect(o, d, surfaces, n_r)


def _bound(s: Surface) -> tuple[float, float, float, float, float]:
    """(cx, cy, z_lo, z_hi, radius) of a vertical cylinder holding surface ``s``."""
    p = s.p
    if s.kind == "cone":
        return p[0], p[1], p[2], p[3], max(p[4], p[5])
    if s.kind == "disc":
        return p[0], p[1], p[2], p[2], p[4]
    return p[0], p[1], p[5], p[6], float(np.hypot(p[3], p[4]))


def _object_spheres(surfaces):
    """Bounding sphere (centre, radius) of each object's surfaces, and each surface's object group."""
    groups: dict[int, list[int]] = {}
    for i, s in enumerate(surfaces):
        groups.setdefault(s.obj, []).append(i)
    out = []
    for members in groups.values():
        b = np.array([_bound(surfaces[i]) for i in members])
        c = np.array([b[:, 0].mean(), b[:, 1].mean(), 0.5 * (b[:, 2].min() + b[:, 3].max())])
        lat = np.max(np.hypot(b[:, 0] - c[0], b[:, 1] - c[1]) + b[:, 4])
        r = float(np.hypot(lat, 0.5 * (b[:, 3].max() - b[:, 2].min()))) * 1.001 + 1e-6
        out.append((c, r, members))
    return out


def _intersect(o, d, surfaces, n_r):
    best = np.full(n_r, np.inf)
    idx = np.full(n_r, -1)
    nor = np.zeros((n_r, 3))
    dn = np.linalg.norm(d, axis=1)
    for c, r, members in _object_spheres(surfaces):
        # only the rays that pass the object's bounding sphere (most camera rays miss every object)
        w = c[None, :] - o
        along = np.einsum("ij,ij->i", w, d) / np.maximum(dn, 1e-30)
        near = (np.einsum("ij,ij->i", w, w) - along ** 2 <= r * r) & (along > -r)
        if not near.any():
            continue
        rays = np.nonzero(near)[0]
        oo, dd = o[rays], d[rays]
        for i in members:
            s = surfaces[i]
            t, n = _HIT[s.kind](oo, dd, s.p)
            closer = t < best[rays]
            if closer.any():
                sel = rays[closer]
                best[sel] = t[closer]
                idx[sel] = i
                nor[sel] = n[closer] * s.sign
    return best, idx, nor


def first_hit(o, d, surfaces, objects):
    """First surface along each ray with the object id (−1: none) — the "opaque replica" view."""
    t, si, n = intersect(o, d, surfaces)
    obj = np.where(si >= 0, np.array([s.obj for s in surfaces] + [-1])[si], -1)
    return t, obj, n
