"""Fast radar path: the system's point-spread function, which depends on a scatterer's height above
the table because the image is focused at the table plane (a point h above it is defocused by about
±h·L/(2 z0)), applied to a reflectivity map built from the scene's facets, plus noise.

Model: image(x) ≈ Σ_p a_p · Σ_n w_n(p) PSF_{h(p),n}(x − x_p) · e^{−j 2 k_c (z_p − h(p))} + n(x)
(carrier below), with

* the image of a scatterer at (x, y, h) sits at its projection from the aperture centre onto the
  table plane, x_c + (x − x_c)·z0/(z0 − h) (measured with the full path: see ``fast_radar_image``);
* PSF_{h,n} — the **full path's** image of a unit point target (``PointTarget``, amplitude 1 m) at
  height h whose projection lands on lateral node n: simulator + host pipeline, no table, no noise
  (so link budget, antenna pattern, gate window, S-G gain and RMA are all in it), with the node's
  off-centre carrier divided out; tabulated every ``dh`` in height (nearest height taken, the sub-step
  height difference kept as the phase factor, k_c at the band centre) and on a 7 × 7 grid of nodes
  every 8 cm of the image plane (± 24 cm), each scatterer's image being the bilinear blend (weights by
  its projected position) of the images the four nearest nodes' PSFs give it — the PSF's *shape*
  changes away from the aperture centre (a point 6 cm up at 10, 7 cm: 62 % magnitude error with the
  centre PSF alone, 13 % with the nodes);
* a_p — each facet as an equivalent point (signal.py's facet amplitude over a point's):
  a = area · cos θ · (−j f_c / c) · conj Γ(f_c) · g(θ_p)² / g(θ_ref)² with θ the angle between the
  facet normal and the direction to the aperture centre (back faces dropped), Γ the facet's spectral
  class at the band centre, cavity facets kept as "open" or "through the wall" as seen from the
  aperture centre;
* the off-centre phase carrier (small-angle model along the ray through the aperture centre c): the
  image at T of a point imaged at T_p is PSF_h(T − T_p) · exp(−jβ[|T−c|² − |T−T_p|² − |T_p−c|²/m]),
  β = k_c/z0, m = z0/(z0 − h) — applied as three multiplications (point amplitude, PSF, output) so a
  (height, node) group stays one FFT convolution (over a window around its points);
* n — white complex Gaussian noise with the full path's image noise level (a noise-only scan).

Left out (so part of the stated error, docs/datasets.md has the table from
``scripts/fast_radar_error.py``): the shape change between nodes 8 cm apart, which the bilinear blend
does not follow at ≈ 9 cm (24–49 % magnitude error there); scatterers ≥ 12 cm above the table (their
table-plane image is a range-sidelobe haze over the whole field, beyond any PSF crop: ≈ 95 % wrong);
per-position visibility and lobe (each facet is weighted as seen from the aperture centre: tall
objects 11–13 dB low near the centre), the frequency dependence of Γ across the band, table multipath
and the table-shadow residue of background cancellation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from fusegrasp.config import Config, derive

__all__ = ["PSFBank", "make_psf_bank", "reflectivity_points", "fast_radar_image", "C"]

C = 299_792_458.0


@dataclass
class PSFBank:
    """Tabulated PSFs over (height, lateral node): ``psf[i, j, k]`` (2·half, 2·half) complex for a unit
    point at ``heights_m[i]`` whose image (its projection from the aperture centre) lands on the node
    pixel (``node_iy[j]``, ``node_ix[k]``) of the image grid, centred on that pixel (index ``half``) and with
    the off-centre carrier of that node divided out (so the centre node's PSF is the raw image);
    ``x_m``, ``y_m`` the image grid; ``noise_std`` per-pixel complex noise std of the full path's image.
    A bank with one node (the centre) is the old one-PSF-per-height model."""
    heights_m: np.ndarray
    psf: np.ndarray
    ref_xy_m: tuple
    x_m: np.ndarray
    y_m: np.ndarray
    z0_m: float
    fc_hz: float
    noise_std: float
    half: int
    node_ix: np.ndarray = None
    node_iy: np.ndarray = None

    def __post_init__(self):
        if self.psf.ndim == 3:           # a one-node (centre only) bank, as cached before lateral nodes
            self.psf = self.psf[:, None, None]
        if self.node_ix is None:
            self.node_ix = np.array([_nearest(self.x_m, self.ref_xy_m[0])])
            self.node_iy = np.array([_nearest(self.y_m, self.ref_xy_m[1])])

    def centre_psf(self, i: int) -> np.ndarray:
        """The PSF at height index ``i`` of the node nearest the aperture centre."""
        j = int(np.argmin(np.abs(self.y_m[self.node_iy] - self.ref_xy_m[1])))
        k = int(np.argmin(np.abs(self.x_m[self.node_ix] - self.ref_xy_m[0])))
        return self.psf[i, j, k]

    def save(self, path):
        np.savez_compressed(path, heights_m=self.heights_m, psf=self.psf, ref_xy_m=np.array(self.ref_xy_m),
                            x_m=self.x_m, y_m=self.y_m, z0_m=self.z0_m, fc_hz=self.fc_hz, noise_std=self.noise_std,
                            half=self.half, node_ix=self.node_ix, node_iy=self.node_iy)

    @classmethod
    def load(cls, path) -> "PSFBank":
        z = np.load(path)
        nodes = (z["node_ix"], z["node_iy"]) if "node_ix" in z.files else (None, None)
        return cls(z["heights_m"], z["psf"], tuple(z["ref_xy_m"]), z["x_m"], z["y_m"], float(z["z0_m"]),
                   float(z["fc_hz"]), float(z["noise_std"]), int(z["half"]), *nodes)


def _nearest(grid, v):
    return int(np.argmin(np.abs(grid - v)))


def make_psf_bank(cfg: Config, heights_m, rng: np.random.Generator, *, half: int = 64, workers: int = 2,
                  errors=None, node_step_m: float | None = 0.08, node_extent_m: float = 0.24,
                  stride: int = 3) -> PSFBank:
    """Image unit points at ``heights_m`` with the full path (no table, no noise) and one noise-only
    scan.

    Lateral nodes: a square grid of image-plane pixels every ≈ ``node_step_m`` (a whole number of
    pixels) out to ± ``node_extent_m`` around the aperture centre (``node_step_m=None``: the centre
    only). At each height the point for a node is put where its projection from the aperture centre
    lands exactly on the node pixel; the nodes are imaged ``stride`` × ``stride`` scans per height, each
    scan holding the nodes ``stride`` steps apart (the scan is linear in the scene; measured at 9 cm:
    nodes 16 cm apart leak into each other's crops, 47 % error at a node, 24 cm apart as clean as one
    node a scan). ≈ 0.9 s a scan for the default 161 × 88 scan on 2 cores: 7 × 7 nodes, 9 scans a
    height, 33 heights ≈ 4.5 min."""
    from ..sim import PointTarget, Scene
    from .full import image_scan

    heights = np.asarray(heights_m, float)
    # the noise-only scan first: it gives the image grid, and the reference point sits on a grid node
    # nearest the aperture centre (no sub-pixel offset between a PSF and its centre pixel)
    noise_img, _ = image_scan(cfg, Scene(table=None), rng, errors=errors, workers=workers, noise=True, name="noise")
    noise_std = float(np.sqrt(np.mean(np.abs(noise_img.image) ** 2)))
    xg, yg = noise_img.x_m, noise_img.y_m
    ix, iy = _nearest(xg, cfg.scan.centre_xy_m[0]), _nearest(yg, cfg.scan.centre_xy_m[1])
    cx, cy = float(xg[ix]), float(yg[iy])
    dx = xg[1] - xg[0]
    if node_step_m is None:
        stride, kk = 1, np.array([0])
    else:
        sp = max(1, int(round(node_step_m / dx)))
        K = int(node_extent_m / (sp * dx) + 1e-9)
        kk = np.arange(-K, K + 1) * sp
    nix = np.clip(ix + kk, 0, len(xg) - 1)
    niy = np.clip(iy + kk, 0, len(yg) - 1)
    stride = min(stride, len(kk))
    d = derive(cfg)
    kc = 2 * np.pi * float(d.centre_freq_hz) / C
    beta = kc / noise_img.z0_m
    H = half
    u = (np.arange(2 * H) - H) * dx
    v = (np.arange(2 * H) - H) * (yg[1] - yg[0])
    psf = np.zeros((len(heights), len(niy), len(nix), 2 * H, 2 * H), np.complex64)
    for hi_, h in enumerate(heights):
        m = noise_img.z0_m / (noise_img.z0_m - h)
        for sy in range(stride):
            for sx in range(stride):
                js, ks = np.arange(sy, len(niy), stride), np.arange(sx, len(nix), stride)
                pts = tuple(PointTarget((cx + (xg[nix[k]] - cx) / m, cy + (yg[niy[j]] - cy) / m, float(h)), 1.0)
                            for j in js for k in ks)
                img, _ = image_scan(cfg, Scene(points=pts, table=None), rng, errors=errors, workers=workers,
                                    noise=False, name=f"psf_{h:.3f}_{sy}{sx}")
                pad = np.pad(img.image, H)
                for j in js:
                    for k in ks:
                        tx, ty = xg[nix[k]] - cx, yg[niy[j]] - cy           # the node's image offset T_p − c
                        crop = pad[niy[j]:niy[j] + 2 * H, nix[k]:nix[k] + 2 * H]
                        # divide the node's carrier out: exp(+jβ[|T−c|² − |T−T_p|² − |T_p−c|²/m])
                        tt = (ty + v[:, None]) ** 2 + (tx + u[None, :]) ** 2
                        car = np.exp(1j * beta * (tt - (v[:, None] ** 2 + u[None, :] ** 2) - (tx ** 2 + ty ** 2) / m))
                        psf[hi_, j, k] = crop * car
    return PSFBank(heights, psf, (cx, cy), xg, yg, noise_img.z0_m, float(d.centre_freq_hz), noise_std, half,
                   nix, niy)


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


def _node_coord(f, nodes):
    """Fractional node index of fractional pixel positions ``f`` on a regular node grid ``nodes``."""
    if len(nodes) < 2:
        return np.zeros_like(f)
    return (f - nodes[0]) / (nodes[1] - nodes[0])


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
    a0 = amp * np.exp(-2j * kc * (pos[:, 2] - bank.heights_m[hi]))
    cx, cy = bank.ref_xy_m
    mag = bank.z0_m / np.maximum(bank.z0_m - pos[:, 2], 1e-3)
    px, py = cx + (pos[:, 0] - cx) * mag, cy + (pos[:, 1] - cy) * mag
    beta = kc / bank.z0_m
    H = bank.half
    uu = (np.arange(2 * H) - H) * dx
    vv = (np.arange(2 * H) - H) * dy
    kchirp = np.exp(1j * beta * (vv[:, None] ** 2 + uu[None, :] ** 2))
    fnx = _node_coord((px - bank.x_m[0]) / dx, bank.node_ix)
    fny = _node_coord((py - bank.y_m[0]) / dy, bank.node_iy)
    nnx, nny = len(bank.node_ix), len(bank.node_iy)
    kx = np.clip(np.floor(fnx).astype(int), 0, max(nnx - 2, 0))
    ky = np.clip(np.floor(fny).astype(int), 0, max(nny - 2, 0))
    ux, uy = np.clip(fnx - kx, 0, 1), np.clip(fny - ky, 0, 1)
    acc = np.zeros((ny + 2 * H, nx + 2 * H), complex)
    ncorn = [(0, 0, (1 - ux) * (1 - uy)), (1, 0, ux * (1 - uy)), (0, 1, (1 - ux) * uy), (1, 1, ux * uy)]
    for k in np.unique(hi):
        sk = hi == k
        mk = bank.z0_m / (bank.z0_m - bank.heights_m[k])
        for nxo, nyo, nw in ncorn:
            jx, jy = np.minimum(kx + nxo, nnx - 1), np.minimum(ky + nyo, nny - 1)
            for node in np.unique((jy * nnx + jx)[sk & (nw > 0)]):
                sel = sk & (nw > 0) & (jy * nnx + jx == node)
                tnx, tny = bank.x_m[bank.node_ix[node % nnx]], bank.y_m[bank.node_iy[node // nnx]]
                ntx, nty = cx + (tnx - cx) / mk, cy + (tny - cy) / mk       # the node point's true x, y
                # placed at the point's projection, taken relative to the node (= c + m (p − c)); placing
                # it by the foot offset instead (p − node's true x, y) is worse (measured: 6 cm, 50–60 %)
                qx, qy = tnx + mag[sel] * (pos[sel, 0] - ntx), tny + mag[sel] * (pos[sel, 1] - nty)
                aa = a0[sel] * nw[sel] * np.exp(1j * beta * ((qx - cx) ** 2 + (qy - cy) ** 2) / mag[sel])
                fx, fy = (qx - bank.x_m[0]) / dx, (qy - bank.y_m[0]) / dy
                ix, iy = np.floor(fx).astype(int), np.floor(fy).astype(int)
                wx, wy = fx - ix, fy - iy
                pix, piy, pa = [], [], []
                for ox, oy, w in ((0, 0, (1 - wx) * (1 - wy)), (1, 0, wx * (1 - wy)), (0, 1, (1 - wx) * wy),
                                  (1, 1, wx * wy)):
                    gx, gy = ix + ox, iy + oy
                    ok = (gx >= 0) & (gx < nx) & (gy >= 0) & (gy < ny)
                    pix.append(gx[ok]); piy.append(gy[ok]); pa.append((aa * w)[ok])
                pix, piy, pa = np.concatenate(pix), np.concatenate(piy), np.concatenate(pa)
                if len(pa) == 0:
                    continue
                x0, y0 = pix.min(), piy.min()
                wxn, wyn = pix.max() - x0 + 1, piy.max() - y0 + 1
                sh = (sfft.next_fast_len(wyn + 2 * H), sfft.next_fast_len(wxn + 2 * H))
                mloc = np.zeros((wyn, wxn), complex)
                np.add.at(mloc, (piy - y0, pix - x0), pa)
                ker = bank.psf[k, node // nnx, node % nnx] * kchirp
                out = sfft.ifft2(sfft.fft2(mloc, sh) * sfft.fft2(ker, sh))[:wyn + 2 * H, :wxn + 2 * H]
                acc[y0:y0 + wyn + 2 * H, x0:x0 + wxn + 2 * H] += out
    img = acc[H:H + ny, H:H + nx]
    img *= np.exp(-1j * beta * ((bank.y_m[:, None] - cy) ** 2 + (bank.x_m[None, :] - cx) ** 2))
    if noise:
        if rng is None:
            raise ValueError("noise=True needs an rng")
        img = img + bank.noise_std / np.sqrt(2) * (rng.standard_normal(img.shape) + 1j * rng.standard_normal(img.shape))
    return img
