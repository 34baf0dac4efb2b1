"""Fast radar path: the system's point-spread function, which depends on a scatterer's height above
the table because the image is focused at the table plane (a point h above it is defocused by about
±h·L/(2 z0)), applied to a reflectivity map built from the scene's facets, plus noise.

Model: image(x) ≈ Σ_p a_p · PSF_{h(p)}(x − x_p) · e^{−j 2 k_c (z_p − h(p))} + n(x), with

* the image of a scatterer at (x, y, h) sits at its projection from the aperture centre onto the
  table plane, x_c + (x − x_c)·z0/(z0 − h) (measured with the full path: see ``fast_radar_image``);
* PSF_h — the **full path's** image of a unit point target (``PointTarget``, amplitude 1 m) at
  height h over the aperture centre: simulator + host pipeline, no table, no noise (so link budget,
  antenna pattern, gate window, S-G gain and RMA are all in it); tabulated every ``dh`` and taken at
  the nearest height, the sub-step height difference kept as the phase factor (k_c at the band
  centre);
* a_p — each facet as an equivalent point (signal.py's facet amplitude over a point's):
  a = area · cos θ · (−j f_c / c) · conj Γ(f_c) · g(θ_p)² / g(θ_ref)² with θ the angle between the
  facet normal and the direction to the aperture centre (back faces dropped), Γ the facet's spectral
  class at the band centre, cavity facets kept as "open" or "through the wall" as seen from the
  aperture centre;
* the off-centre phase carrier (small-angle model along the ray through the aperture centre c): the
  image at T of a point imaged at T_p is PSF_h(T − T_p) · exp(−jβ[|T−c|² − |T−T_p|² − |T_p−c|²/m]),
  β = k_c/z0, m = z0/(z0 − h) — applied as three multiplications (point amplitude, PSF, output) so a
  height slice stays one FFT convolution;
* n — white complex Gaussian noise with the full path's image noise level (a noise-only scan).

Left out (so part of the stated error, docs/datasets.md has the table from
``scripts/fast_radar_error.py``): the change of the PSF's shape (not only its phase) away from the
centre, which leaves scatterers ≥ 12 cm above the table wrong; per-position visibility and lobe (each
facet is weighted as seen from the aperture centre), the frequency dependence of Γ across the band,
table multipath and the table-shadow residue of background cancellation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusegrasp.config import Config, derive

__all__ = ["PSFBank", "make_psf_bank", "reflectivity_points", "fast_radar_image", "C"]

C = 299_792_458.0


@dataclass
class PSFBank:
    """Tabulated PSFs: ``psf[i]`` (2·half, 2·half) complex for a unit point at ``heights_m[i]``, centred
    on the pixel of the point's true (x, y) (index ``half``); ``x_m``, ``y_m`` the image grid; ``noise_std``
    per-pixel complex noise std of the full path's image."""
    heights_m: np.ndarray
    psf: np.ndarray
    ref_xy_m: tuple
    x_m: np.ndarray
    y_m: np.ndarray
    z0_m: float
    fc_hz: float
    noise_std: float
    half: int

    def save(self, path):
        np.savez_compressed(path, heights_m=self.heights_m, psf=self.psf, ref_xy_m=np.array(self.ref_xy_m),
                            x_m=self.x_m, y_m=self.y_m, z0_m=self.z0_m, fc_hz=self.fc_hz, noise_std=self.noise_std,
                            half=self.half)

    @classmethod
    def load(cls, path) -> "PSFBank":
        z = np.load(path)
        return cls(z["heights_m"], z["psf"], tuple(z["ref_xy_m"]), z["x_m"], z["y_m"], float(z["z0_m"]),
                   float(z["fc_hz"]), float(z["noise_std"]), int(z["half"]))


def _nearest(grid, v):
    return int(np.argmin(np.abs(grid - v)))


def make_psf_bank(cfg: Config, heights_m, rng: np.random.Generator, *, half: int = 64, workers: int = 2,
                  errors=None) -> PSFBank:
    """Image unit points at ``heights_m`` with the full path (no table, no noise) and one noise-only
    scan; ≈ 1.5 s per height for the default 161 × 88 scan on 2 cores."""
    from ..sim import PointTarget, Scene
    from .full import image_scan

    heights = np.asarray(heights_m, float)
    # the noise-only scan first: it gives the image grid, and the reference point sits on a grid node
    # nearest the aperture centre (no sub-pixel offset between a PSF and its centre pixel)
    noise_img, _ = image_scan(cfg, Scene(table=None), rng, errors=errors, workers=workers, noise=True, name="noise")
    noise_std = float(np.sqrt(np.mean(np.abs(noise_img.image) ** 2)))
    ix, iy = _nearest(noise_img.x_m, cfg.scan.centre_xy_m[0]), _nearest(noise_img.y_m, cfg.scan.centre_xy_m[1])
    cx, cy = float(noise_img.x_m[ix]), float(noise_img.y_m[iy])
    psfs = []
    for h in heights:
        img, _ = image_scan(cfg, Scene(points=(PointTarget((cx, cy, float(h)), 1.0),), table=None), rng,
                            errors=errors, workers=workers, noise=False, name=f"psf_{h:.3f}")
        pad = np.pad(img.image, half)
        psfs.append(pad[iy:iy + 2 * half, ix:ix + 2 * half])
    grid = noise_img
    d = derive(cfg)
    return PSFBank(heights, np.array(psfs), (cx, cy), grid.x_m, grid.y_m, grid.z0_m, float(d.centre_freq_hz),
                   noise_std, half)


def reflectivity_points(sim_scene, cfg: Config, *, spacing_m: float | None = None, pattern_exponent: float = 1.25):
    """Equivalent point scatterers of a simulator scene's facets as seen from the aperture centre.

    Returns
    -------
    pos : (P, 3) m; amp : (P,) complex (m), see the module docstring.
    """
    from ..sim.scene import default_facet_spacing_m

    d = derive(cfg)
    fc = float(d.centre_freq_hz)
    cs = sim_scene.compile(spacing_m or default_facet_spacing_m(float(np.max(d.freqs_hz))))
    cx, cy = cfg.scan.centre_xy_m
    ap = np.array([cx, cy, cfg.scan.z0_m])
    pos, nor = cs.position_m, cs.normal
    if len(pos) == 0:
        return cs.points_m.copy(), cs.point_amplitude_m.copy()
    u = ap - pos
    R = np.linalg.norm(u, axis=1)
    u /= R[:, None]
    cos_t = np.einsum("ij,ij->i", nor, u)
    keep = cos_t > 0
    # cavity facets: 'open' copies are seen through the rim opening, 'through' copies otherwise
    for ci, cav in enumerate(cs.cavities):
        _, ccx, ccy, z_rim, r_open, mode = cav
        sel = cs.cavity == ci
        s = (z_rim - pos[sel, 2]) / np.maximum(u[sel, 2], 1e-9)
        q = pos[sel, :2] + s[:, None] * u[sel, :2]
        inside = np.hypot(q[:, 0] - ccx, q[:, 1] - ccy) <= r_open
        keep[sel] &= inside if mode == "open" else ~inside
    gam = np.array([c.itu_factor(np.array([fc]), cs.table)[0] for c in cs.classes])
    boresight = u[:, 2]                          # cos of the angle from the radar's boresight (−z)
    ref = 1.0
    amp = (cs.area_m2 * np.clip(cos_t, 0, None) * (-1j * fc / C) * np.conj(gam[cs.spectral_class])
           * (np.clip(boresight, 0, None) ** pattern_exponent) ** 2 / ref)
    pts = cs.points_m
    if len(pts):
        pos = np.concatenate([pos[keep], pts])
        amp = np.concatenate([amp[keep], cs.point_amplitude_m])
        return pos, amp
    return pos[keep], amp[keep]


def fast_radar_image(pos: np.ndarray, amp: np.ndarray, bank: PSFBank, rng: np.random.Generator | None, *,
                     noise: bool = True) -> np.ndarray:
    """Complex table-plane image on ``bank``'s grid (same grid and units as the full path).

    Parameters
    ----------
    pos, amp : from :func:`reflectivity_points`.
    rng : numpy.random.Generator or None
        Noise draws (required when ``noise``).
    """
    ny, nx = len(bank.y_m), len(bank.x_m)
    dx, dy = bank.x_m[1] - bank.x_m[0], bank.y_m[1] - bank.y_m[0]
    kc = 2 * np.pi * bank.fc_hz / C
    hi = np.abs(pos[:, 2:3] - bank.heights_m[None]).argmin(1)
    a = amp * np.exp(-2j * kc * (pos[:, 2] - bank.heights_m[hi]))
    # a raised scatterer's defocused image sits on its projection from the aperture centre onto the
    # table plane (measured: a point 13 cm up, 4–8 cm off centre, lands at 1.45–1.55 × its offset,
    # z0 / (z0 − h) = 1.48)
    cx, cy = bank.ref_xy_m
    mag = bank.z0_m / np.maximum(bank.z0_m - pos[:, 2], 1e-3)
    px, py = cx + (pos[:, 0] - cx) * mag, cy + (pos[:, 1] - cy) * mag
    fx = (px - bank.x_m[0]) / dx
    fy = (py - bank.y_m[0]) / dy
    ix, iy = np.floor(fx).astype(int), np.floor(fy).astype(int)
    wx, wy = fx - ix, fy - iy
    # focused-image phase of an off-centre scatterer (paraxial, ray through the aperture centre): its
    # image at T carries exp(−j β [|T−c|² − |T−T_p|² − |T_p−c|²/m]) relative to the centre PSF placed at
    # T_p, β = k_c / z0 — a carrier that grows with the offset. It factors exactly into an input chirp
    # (per point), a kernel chirp (per PSF) and an output chirp (once), so the sum stays a convolution.
    beta = kc / bank.z0_m
    a = a * np.exp(1j * beta * ((px - cx) ** 2 + (py - cy) ** 2) / mag)
    H = bank.half
    uu = (np.arange(2 * H) - H) * dx
    vv = (np.arange(2 * H) - H) * dy
    kchirp = np.exp(1j * beta * (vv[:, None] ** 2 + uu[None, :] ** 2))
    shape = (ny + 2 * H, nx + 2 * H)
    acc = np.zeros(shape, complex)
    for k in np.unique(hi):
        sel = hi == k
        m = np.zeros((ny, nx), complex)
        for ox, oy, w in ((0, 0, (1 - wx) * (1 - wy)), (1, 0, wx * (1 - wy)), (0, 1, (1 - wx) * wy), (1, 1, wx * wy)):
            jx, jy = ix[sel] + ox, iy[sel] + oy
            ok = (jx >= 0) & (jx < nx) & (jy >= 0) & (jy < ny)
            np.add.at(m, (jy[ok], jx[ok]), (a[sel] * w[sel])[ok])
        psf = np.zeros(shape, complex)
        psf[:2 * H, :2 * H] = bank.psf[k] * kchirp
        acc += np.fft.fft2(m, shape) * np.fft.fft2(psf)
    img = np.fft.ifft2(acc)[H:H + ny, H:H + nx]
    img *= np.exp(-1j * beta * ((bank.y_m[:, None] - cy) ** 2 + (bank.x_m[None, :] - cx) ** 2))
    if noise:
        if rng is None:
            raise ValueError("noise=True needs an rng")
        img = img + bank.noise_std / np.sqrt(2) * (rng.standard_normal(img.shape) + 1j * rng.standard_normal(img.shape))
    return img
