"""Ray-traced RGB and ground truth of one view (CPU, NumPy).

Per pixel the camera ray is traced through the scene (:mod:`.raycast`): at each surface of a
transparent object the ray splits by the exact Fresnel equations (unpolarised) into a reflected part,
taken from the environment (diffuse sky/ceiling plus the key light — the sun's glint on glass), and a
refracted part that follows **Snell's law** through every wall (outer wall, cavity, far wall, bottom:
up to ``max_bounces`` interfaces, total internal reflection included), is attenuated by the
material's absorption (Beer–Lambert, the tint) and finally lands on the table, whose texture it
samples — so the background appears displaced and distorted through thick walls, solids and at
grazing edges, not alpha-blended. Hazy plastics (PP) scatter a share of the light diffusely.
The table and opaque objects are Lambertian under the key light (with shadows) and the ambient.

Ground truth is the first surface along the camera ray, i.e. the object as an opaque replica (the
paper's painted copies, after ClearGrasp).

The camera model (:func:`expose`) turns linear radiance into 8-bit sRGB with auto-exposure, gain,
shot and read noise and motion blur (docs/references.md: in the dark auto-exposure lengthens the exposure and
drops the frame rate, the gain stays at its minimum first, so dim frames are dark, noisy and
motion-blurred; in sunlight glints saturate).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from ..scenes.backgrounds import background_texture
from ..scenes.lighting import LIGHTING
from .camera import CameraPose, Intrinsics, pixel_rays, project
from .raycast import compile_objects, intersect

__all__ = ["ViewRender", "render_view", "expose", "SensorModel", "FLOOR_Z_M"]

#: floor below the table (table height ≈ 0.75 m) [U]
FLOOR_Z_M = -0.75
_FLOOR_ALBEDO = np.array([0.12, 0.11, 0.10])


@dataclass
class ViewRender:
    """Linear radiance and ground truth of a view (all (H, W) unless noted).

    Attributes
    ----------
    radiance : (H, W, 3) linear RGB (lux-scaled units, see :func:`expose`)
    depth_gt_m : camera-frame depth of the first surface (m)
    instance : first-hit object index (−1: table/floor)
    transparent : first hit is a transparent object
    through_depth_m : camera-frame depth of the point where the refracted path ended (background seen
        through the object; equals ``depth_gt_m`` on opaque pixels)
    glint : key-light radiance reflected at the first surface (relative to the table's radiance)
    """
    radiance: np.ndarray
    depth_gt_m: np.ndarray
    instance: np.ndarray
    transparent: np.ndarray
    through_depth_m: np.ndarray
    glint: np.ndarray
    normal_w: np.ndarray


def _fresnel(cos_i, n1, n2):
    eta = n1 / n2
    s2 = eta ** 2 * (1 - cos_i ** 2)
    tir = s2 >= 1
    cos_t = np.sqrt(np.clip(1 - s2, 0, 1))
    rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t)
    rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t)
    R = np.where(tir, 1.0, 0.5 * (rs ** 2 + rp ** 2))
    return R, cos_t, tir, eta


class _Env:
    """Lighting of one view: key light direction, irradiances, environment radiance."""

    def __init__(self, lighting, azimuth):
        self.l = lighting.key_direction(azimuth)
        self.col = np.asarray(lighting.colour, float)
        E = lighting.illuminance_lux
        self.E_key = lighting.key_share * E / max(self.l[2], 0.2)      # normal irradiance of the key light
        self.E_amb = (1 - lighting.key_share) * E
        self.sigma = 0.04 if lighting.name.endswith("sun") else 0.25    # sun disc (+ blur) vs a ceiling panel [U]
        self.table_ref = 0.5 * E / np.pi                                # radiance of a 0.5-albedo table

    def sky(self, d):
        up = np.clip(d[:, 2], -1, 1)
        amb = self.E_amb / np.pi * np.where(up > 0, 0.6 + 0.4 * up, 0.25)
        return amb[:, None] * self.col

    def key_lobe(self, d):
        c = d @ self.l
        return self.E_key * np.exp((c - 1) / self.sigma ** 2) / (2 * np.pi * self.sigma ** 2)


def _table_albedo(P, tex, size):
    n = tex.shape[0]
    ix = np.clip(((P[:, 0] + size[0] / 2) / size[0] * n).astype(int), 0, n - 1)
    iy = np.clip(((P[:, 1] + size[1] / 2) / size[1] * n).astype(int), 0, n - 1)
    return tex[iy, ix]


def _shadow(P, surfaces, objects, env):
    """Light transmitted to points P from the key light (1: lit); transparent occluders pass 0.6 [U]."""
    out = np.ones(len(P))
    if env.l[2] <= 0:
        return out * 0
    for ob in objects:
        x0, x1, y0, y1, zt = ob.bbox
        # the object's shadow region: its bounding box swept along −l down to the table
        sx, sy = -env.l[0] / env.l[2] * zt, -env.l[1] / env.l[2] * zt
        sel = ((P[:, 0] >= min(x0, x0 + sx)) & (P[:, 0] <= max(x1, x1 + sx))
               & (P[:, 1] >= min(y0, y0 + sy)) & (P[:, 1] <= max(y1, y1 + sy)) & (P[:, 2] < zt))
        if not sel.any():
            continue
        own = [s for s in surfaces if s.obj == ob.index]
        t, _, _ = intersect(P[sel] + 1e-6 * env.l, np.broadcast_to(env.l, (int(sel.sum()), 3)), own)
        blocked = np.isfinite(t)
        out[np.flatnonzero(sel)[blocked]] *= 0.6 if ob.transparent else 0.0
    return out


def _lambert(P, n, albedo, surfaces, objects, env, shadow=True):
    sh = _shadow(P, surfaces, objects, env) if shadow else 1.0
    e = env.E_key * np.clip(n @ env.l, 0, None) * sh + env.E_amb
    return albedo * (e / np.pi)[:, None] * env.col


def render_view(scene, intr: Intrinsics, pose: CameraPose, *, texture: np.ndarray | None = None,
                max_bounces: int = 8) -> ViewRender:
    """Trace one view of a :class:`~fusegrasp_sim.scenes.TabletopScene`.

    Parameters
    ----------
    texture : (n, n, 3) float, optional
        The table's texture; default :func:`~fusegrasp_sim.scenes.background_texture` of the
        scene's background and texture seed.
    max_bounces : int
        Interfaces followed per ray.
    """
    light = LIGHTING[scene.lighting]
    env = _Env(light, scene.light_azimuth_rad)
    if texture is None:
        texture = background_texture(scene.background, np.random.default_rng(scene.texture_seed),
                                     size_m=scene.table_size_m[0])
    size = scene.table_size_m
    surfaces, objects = compile_objects(scene)
    H, W = intr.height, intr.width
    origin, dirs, zax = pixel_rays(intr, pose)
    dirs = dirs.reshape(-1, 3)
    npx = H * W
    rad = np.zeros((npx, 3))
    depth = np.full(npx, np.inf)
    inst = np.full(npx, -1, int)
    through = np.full(npx, np.inf)
    glint = np.zeros(npx)
    normal = np.zeros((npx, 3))
    normal[:, 2] = 1

    # pixels whose rays can meet an object: inside the projected bounding boxes (+ margin)
    cand = np.zeros((H, W), bool)
    for ob in objects:
        x0, x1, y0, y1, zt = ob.bbox
        corners = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (0.0, zt)])
        uv, zc = project(corners, intr, pose)
        if np.any(zc <= 0):
            cand[:] = True
            continue
        u0, v0 = np.floor(uv.min(0)).astype(int) - 3
        u1, v1 = np.ceil(uv.max(0)).astype(int) + 3
        cand[max(v0, 0):max(min(v1, H), 0), max(u0, 0):max(min(u1, W), 0)] = True
    cand = cand.ravel()

    def background(P, d, idx, thr):
        """Rays ending on the table/floor or leaving upwards."""
        down = d[:, 2] < -1e-9
        # rays going up never meet table or floor: t = 0 keeps their (unused) Q finite, not inf·0
        t_tab = np.where(down, -P[:, 2] / np.where(down, d[:, 2], -1), 0.0)
        Q = P + t_tab[:, None] * d
        on_tab = down & (np.abs(Q[:, 0]) <= size[0] / 2) & (np.abs(Q[:, 1]) <= size[1] / 2)
        t_fl = np.where(down, (FLOOR_Z_M - P[:, 2]) / np.where(down, d[:, 2], -1), 0.0)
        Q = np.where(on_tab[:, None], Q, P + t_fl[:, None] * d)
        col = np.zeros((len(P), 3))
        if on_tab.any():
            col[on_tab] = _lambert(Q[on_tab], np.tile([0, 0, 1.0], (int(on_tab.sum()), 1)),
                                   _table_albedo(Q[on_tab], texture, size), surfaces, objects, env)
        fl = down & ~on_tab
        if fl.any():
            col[fl] = _FLOOR_ALBEDO * ((env.E_amb * 0.3 + env.E_key * env.l[2] * 0.3) / np.pi) * env.col
        up = ~down
        if up.any():
            col[up] = env.sky(d[up]) + env.key_lobe(d[up])[:, None] * env.col
        rad[idx] += thr * col
        with np.errstate(invalid="ignore"):
            zc = np.where(down, np.nan_to_num((Q - origin) @ zax, posinf=np.inf), np.inf)
        through[idx] = np.where(np.isfinite(through[idx]), through[idx], zc)

    # rays that cannot meet an object
    far = np.flatnonzero(~cand)
    if len(far):
        P0 = np.broadcast_to(origin, (len(far), 3))
        background(P0, dirs[far], far, np.ones((len(far), 1)))
        depth[far] = through[far]

    # traced rays
    idx = np.flatnonzero(cand)
    P = np.broadcast_to(origin, (len(idx), 3)).copy()
    d = dirs[idx].copy()
    thr = np.ones((len(idx), 3))
    for bounce in range(max_bounces + 1):
        if not len(idx):
            break
        t, si, n = intersect(P, d, surfaces)
        down = d[:, 2] < -1e-9
        t_tab = np.where(down, -P[:, 2] / np.where(down, d[:, 2], -1), np.inf)
        hit = np.isfinite(t) & (t < t_tab)
        if bounce == 0:
            tt = np.where(hit, t, t_tab)
            Q = P + np.where(np.isfinite(tt), tt, 0)[:, None] * d
            depth[idx] = np.where(np.isfinite(tt), (Q - origin) @ zax, np.inf)
            obj_of = np.array([s.obj for s in surfaces] + [-1])
            inst[idx] = np.where(hit, obj_of[si], -1)
            normal[idx[hit]] = n[hit]
        if bounce == max_bounces:
            hit[:] = False
        miss = ~hit
        if miss.any():
            background(P[miss], d[miss], idx[miss], thr[miss])
        if not hit.any():
            break
        idx, P, d, thr, t, si, n = idx[hit], P[hit], d[hit], thr[hit], t[hit], si[hit], n[hit]
        Q = P + t[:, None] * d
        ob_i = np.array([surfaces[i].obj for i in si])
        transp = np.array([objects[k].transparent for k in ob_i])
        # opaque object: Lambert (+ a metal's mirror share) and stop
        op = ~transp
        if op.any():
            alb = np.array([objects[k].albedo for k in ob_i[op]])
            nn = np.where((np.einsum("ij,ij->i", n[op], d[op]) > 0)[:, None], -n[op], n[op])
            col = _lambert(Q[op], nn, alb, surfaces, objects, env, shadow=False)
            metal = np.array([objects[k].albedo[2] > objects[k].albedo[0] for k in ob_i[op]])
            if metal.any():
                dm = d[op][metal]
                rr = dm - 2 * np.einsum("ij,ij->i", dm, nn[metal])[:, None] * nn[metal]
                col[metal] = 0.3 * col[metal] + 0.5 * (env.sky(rr) + env.key_lobe(rr)[:, None] * env.col)
            rad[idx[op]] += thr[op] * col
            through[idx[op]] = np.where(np.isfinite(through[idx[op]]), through[idx[op]], (Q[op] - origin) @ zax)
            idx, P, d, thr, t, n, Q, ob_i = (a[transp] for a in (idx, P, d, thr, t, n, Q, ob_i))
        if not len(idx):
            break
        dn = np.einsum("ij,ij->i", d, n)
        leaving = dn > 0                                  # travelling along the air-side normal
        ior = np.array([objects[k].ior for k in ob_i])
        absn = np.array([objects[k].absorption_per_m for k in ob_i])
        thr = thr * np.where(leaving[:, None], np.exp(-absn * t[:, None]), 1.0)
        n1, n2 = np.where(leaving, ior, 1.0), np.where(leaving, 1.0, ior)
        nf = np.where(leaving[:, None], -n, n)            # normal facing the incoming ray
        cos_i = np.abs(dn)
        R, cos_t, tir, eta = _fresnel(cos_i, n1, n2)
        refl = d + 2 * cos_i[:, None] * nf
        if True:
            sky_r = env.sky(refl)
            key_r = env.key_lobe(refl)
            rad[idx] += thr * R[:, None] * (sky_r + key_r[:, None] * env.col) * (~tir)[:, None]
            if bounce == 0:
                glint[idx] = R * key_r / max(env.table_ref, 1e-30)
        haze = np.array([objects[k].haze for k in ob_i]) * (~leaving)
        if haze.any():
            rad[idx] += (thr * (1 - R)[:, None] * haze[:, None] * 0.5) * ((env.E_amb + 0.3 * env.E_key) / np.pi) * env.col
        refr = eta[:, None] * d + (eta * cos_i - cos_t)[:, None] * nf
        newd = np.where(tir[:, None], refl, refr)
        newd /= np.linalg.norm(newd, axis=1, keepdims=True)
        thr = thr * np.where(tir, 1.0, (1 - R) * (1 - haze))[:, None]
        P, d = Q + 1e-6 * newd, newd
    depth = np.where(np.isfinite(depth), depth, 0.0).reshape(H, W)
    through = np.where(np.isfinite(through), through, depth.ravel()).reshape(H, W)
    inst = inst.reshape(H, W)
    tr = np.array([o.transparent for o in objects] + [False])
    return ViewRender(rad.reshape(H, W, 3), depth, inst, tr[inst], through, glint.reshape(H, W),
                      normal.reshape(H, W, 3))


@dataclass(frozen=True)
class SensorModel:
    """Colour sensor and auto-exposure of the D435i's RGB camera ([U] values, typical small-pixel
    CMOS): full well 8000 e⁻, read noise 2.5 e⁻, exposure ≤ 1/15 s (AE drops the frame rate,
    docs/references.md), gain ≤ 8 raised only once the exposure is at its limit (references: gain stays at its minimum first);
    ``exposure_per_lux_s`` = π/4 makes an 18 % grey need 10 ms at 400 lux; residual wrist sway
    ``sway_m_s`` smears long exposures."""
    full_well_e: float = 8000.0
    read_noise_e: float = 2.5
    t_max_s: float = 1 / 15
    gain_max: float = 8.0
    exposure_per_lux_s: float = np.pi / 4
    target: float = 0.18
    sway_m_s: float = 0.02
    awb_strength: float = 0.8


def expose(radiance: np.ndarray, lighting, rng: np.random.Generator, *, fx_px: float = 612.0,
           depth_m: float = 0.6, sensor: SensorModel = SensorModel()):
    """Linear radiance (H, W, 3) → uint8 sRGB image and the exposure used.

    Returns
    -------
    rgb : (H, W, 3) uint8; info : dict with ``exposure_ms``, ``gain``, ``under_exposure`` (≥ 1).
    """
    col = np.asarray(lighting.colour, float)
    wb = 1.0 / (1 + sensor.awb_strength * (col / col.mean() - 1))
    lum = radiance.mean(-1)
    x_req = sensor.target / max(float(np.mean(lum)), 1e-30)
    c = sensor.exposure_per_lux_s
    t = min(x_req / c, sensor.t_max_s)
    g = float(np.clip(x_req / (c * t), 1.0, sensor.gain_max))
    x = c * t * g
    v = radiance * wb * x                                     # linear full-scale units, before noise
    blur = sensor.sway_m_s * t * fx_px / depth_m
    if blur > 1.0:
        v = uniform_filter1d(v, size=int(round(blur)), axis=1, mode="nearest")
    ne = np.clip(v / g, 0, 1.5) * sensor.full_well_e
    ne = ne + rng.standard_normal(ne.shape) * np.sqrt(ne + sensor.read_noise_e ** 2)
    v = np.clip(ne * g / sensor.full_well_e, 0, 1)
    srgb = np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1 / 2.4) - 0.055)
    rgb = np.clip(np.round(srgb * 255), 0, 255).astype(np.uint8)
    return rgb, {"exposure_ms": 1e3 * t, "gain": g, "under_exposure": x_req / x}
