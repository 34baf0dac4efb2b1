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
* a_p — each facet as an equivalent point relative to a unit point at the same place:
  a = area · ⟨lobe · visibility⟩ · (−j f_c / c) · conj Γ(f_c), the lobe (cos of the angle between the
  facet normal and the direction to the radar), back-face culling and the cavity test (open vessels'
  inner walls through the opening or through the wall) averaged over 5 × 3 positions spread over the
  aperture, weighted by the two-way antenna pattern; Γ the facet's spectral class at the band centre;
* each scatterer scaled by its own antenna pattern and spreading over the node's, (g_p/g_n)² (R_n/R_p)²,
  seen from the aperture centre (a node's PSF carries the node point's);
* the off-centre phase carrier (small-angle model along the ray through the aperture centre c): the
  image at T of a point imaged at T_p is PSF_h(T − T_p) · exp(−jβ[|T−c|² − |T−T_p|² − |T_p−c|²/m]),
  β = k_c/z0, m = z0/(z0 − h) — applied as three multiplications (point amplitude, PSF, output) so a
  (height, node) group stays one FFT convolution (over a window around its points);
* n — white complex Gaussian noise with the full path's image noise level (a noise-only scan);
* with a table: the facet → table → radar paths (as points at the wall's foot, lobe per look direction)
  and the shadow the empty-table background does not cancel (see :func:`reflectivity_points`).

Left out (so part of the stated error, docs/datasets.md has the table from
``studies/fast_radar_error.py``: 15–44 % magnitude error on tabletop scenes): the PSF's far sidelobes
beyond the ± 7.7 cm crops; the frequency dependence of Γ and of the through-wall transmission across
the band (the shadow residue is flat at f_c); the doubly mirrored table path; the shape change between
nodes 8 cm apart for isolated points ≈ 9 cm up (25–49 %); scatterers ≥ 12 cm above the table alone
(their table-plane image is a range-sidelobe haze ≈ 54 dB down: ≈ 95 % wrong, buried in a scene).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from fusegrasp.config import Config, derive
from fusegrasp.constants import C

__all__ = ["PSFBank", "make_psf_bank", "aperture_samples", "reflectivity_points", "fast_radar_image", "C"]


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
    focus_m: float = 0.0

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
                            half=self.half, node_ix=self.node_ix, node_iy=self.node_iy, focus_m=self.focus_m)

    @classmethod
    def load(cls, path) -> "PSFBank":
        z = np.load(path)
        nodes = (z["node_ix"], z["node_iy"]) if "node_ix" in z.files else (None, None)
        focus = float(z["focus_m"]) if "focus_m" in z.files else 0.0
        return cls(z["heights_m"], z["psf"], tuple(z["ref_xy_m"]), z["x_m"], z["y_m"], float(z["z0_m"]),
                   float(z["fc_hz"]), float(z["noise_std"]), int(z["half"]), *nodes, focus)


def radar_full_scale(bank: PSFBank) -> float:
    """The dataset's fixed radar full scale: a 0.01 m² reflector on the table at the aperture centre
    reads −6 dB (``labels1.json`` ``radar.full_scale``; the PNG and the network input map dB to it)."""
    return float(np.abs(bank.centre_psf(0)).max() * np.sqrt(1e-2 / (4 * np.pi)) * 2)


def _nearest(grid, v):
    return int(np.argmin(np.abs(grid - v)))


def make_psf_bank(cfg: Config, heights_m, rng: np.random.Generator, *, half: int = 64, workers: int = 2,
                  errors=None, node_step_m: float | None = 0.08, node_extent_m: float = 0.24,
                  stride: int = 3, focus_m: float = 0.0) -> PSFBank:
    """Image unit points at ``heights_m`` with the full path (no table, no noise) and one noise-only
    scan.

    ``focus_m`` > 0: the images are formed at the plane ``focus_m`` above the table instead of the
    table (one plane of an RMA z-stack). The geometry is the table-plane case with the aperture
    ``z0 − focus_m`` above the image plane, so the bank stores its heights relative to the focus plane
    (negative below it) and that distance as ``z0_m``; :func:`fast_radar_image` shifts the scatterers
    by ``focus_m``.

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
    planes = None if focus_m == 0 else [float(focus_m)]
    # the noise-only scan first: it gives the image grid, and the reference point sits on a grid node
    # nearest the aperture centre (no sub-pixel offset between a PSF and its centre pixel)
    noise_img, _ = image_scan(cfg, Scene(table=None), rng, errors=errors, workers=workers, noise=True, name="noise",
                              heights_m=planes)
    z0f = noise_img.z0_m - focus_m                 # aperture to image plane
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
    beta = kc / z0f
    H = half
    u = (np.arange(2 * H) - H) * dx
    v = (np.arange(2 * H) - H) * (yg[1] - yg[0])
    psf = np.zeros((len(heights), len(niy), len(nix), 2 * H, 2 * H), np.complex64)
    for hi_, h in enumerate(heights):
        m = z0f / (z0f - (h - focus_m))
        for sy in range(stride):
            for sx in range(stride):
                js, ks = np.arange(sy, len(niy), stride), np.arange(sx, len(nix), stride)
                pts = tuple(PointTarget((cx + (xg[nix[k]] - cx) / m, cy + (yg[niy[j]] - cy) / m, float(h)), 1.0)
                            for j in js for k in ks)
                img, _ = image_scan(cfg, Scene(points=pts, table=None), rng, errors=errors, workers=workers,
                                    noise=False, name=f"psf_{h:.3f}_{sy}{sx}", heights_m=planes)
                pad = np.pad(img.image, H)
                for j in js:
                    for k in ks:
                        tx, ty = xg[nix[k]] - cx, yg[niy[j]] - cy           # the node's image offset T_p − c
                        crop = pad[niy[j]:niy[j] + 2 * H, nix[k]:nix[k] + 2 * H]
                        # divide the node's carrier out: exp(+jβ[|T−c|² − |T−T_p|² − |T_p−c|²/m])
                        tt = (ty + v[:, None]) ** 2 + (tx + u[None, :]) ** 2
                        car = np.exp(1j * beta * (tt - (v[:, None] ** 2 + u[None, :] ** 2) - (tx ** 2 + ty ** 2) / m))
                        psf[hi_, j, k] = crop * car
    return PSFBank(heights - focus_m, psf, (cx, cy), xg, yg, z0f, float(d.centre_freq_hz), noise_std, half,
                   nix, niy, float(focus_m))


def aperture_samples(cfg: Config, n: tuple[int, int] = (5, 3)) -> np.ndarray:
    """(n_x · n_y, 3) radar positions on a coarse grid over the synthetic aperture (its cell centres)."""
    d = derive(cfg)
    lx, ly = d.aperture_size_m
    cx, cy = cfg.scan.centre_xy_m
    gx = cx + ((np.arange(n[0]) + 0.5) / n[0] - 0.5) * lx
    gy = cy + ((np.arange(n[1]) + 0.5) / n[1] - 0.5) * ly
    X, Y = np.meshgrid(gx, gy)
    return np.stack([X.ravel(), Y.ravel(), np.full(X.size, cfg.scan.z0_m)], axis=1)


def _facet_lobes(cs, cfg: Config, samples, pattern_exponent: float, mirrored: bool):
    """Aperture-averaged lobe × visibility of every facet: direct path (``mirrored`` False) or via the
    table (the radar mirrored in z = 0 on one leg: lobe about the bisector of the two directions)."""
    pos, nor = cs.position_m, cs.normal
    lobe_sum = np.zeros(len(pos))
    w_sum = np.zeros(len(pos))
    for ap in aperture_samples(cfg, samples):
        u = ap - pos
        u /= np.linalg.norm(u, axis=1)[:, None]
        cos_t = np.einsum("ij,ij->i", nor, u)
        vis = cos_t > 0
        if mirrored:
            um = u * np.array([1.0, 1.0, -1.0])              # to the radar's mirror image
            cos_m = np.einsum("ij,ij->i", nor, um)
            vis &= cos_m > 0
            b = u + um
            cos_l = np.einsum("ij,ij->i", nor, b) / np.maximum(np.linalg.norm(b, axis=1), 1e-12)
        else:
            cos_l = cos_t
        # cavity facets: 'open' copies are seen through the rim opening, 'through' copies otherwise
        for ci, cav in enumerate(cs.cavities):
            _, ccx, ccy, z_rim, r_open, mode = cav
            sel = cs.cavity == ci
            t = (z_rim - pos[sel, 2]) / np.maximum(u[sel, 2], 1e-9)
            q = pos[sel, :2] + t[:, None] * u[sel, :2]
            inside = np.hypot(q[:, 0] - ccx, q[:, 1] - ccy) <= r_open
            vis[sel] &= inside if mode == "open" else ~inside
        w = np.clip(u[:, 2], 0, None) ** (2 * pattern_exponent)
        lobe_sum += w * np.where(vis, np.clip(cos_l, 0, None), 0.0)
        w_sum += w
    return lobe_sum / np.maximum(w_sum, 1e-30)


def reflectivity_points(sim_scene, cfg: Config, *, spacing_m: float | None = None, pattern_exponent: float = 1.25,
                        samples: tuple[int, int] = (5, 3), directional: str = "table"):
    """Equivalent point scatterers of a simulator scene, relative to a unit point target.

    * Facets: a facet's echo differs from a point's at the same place by area · lobe · (−j f/c) · conj Γ
      (signal.py), where the lobe (cos of the angle between its normal and the direction to the radar)
      and its visibility (back faces, cavity walls through the opening or the wall) change over the
      aperture: a vertical wall is seen at grazing angles from the aperture centre, far less so from its
      edges. The image's level is the aperture-weighted sum of those terms, so lobe × visibility is
      averaged over ``samples`` positions spread over the aperture, weighted by the two-way antenna
      pattern (cos^q from boresight, q = ``pattern_exponent``); the pattern itself is the PSF's.
    * With a table (``sim_scene.table``), as the full path models it and after its empty-table
      background is subtracted:
      - facet → table → radar (both one-bounce legs, × conj Γ_table): path |s − p| + |s − p'| with p' the
        facet mirrored in the table ≈ 2|s − q| + 2 h_q for q = (x, y, h_q), h_q = z²/z0 (second order in
        the lateral offset), so a point at q with the extra path as phase — a wall's foot lights up
        (the wall–table corner);
      - the table seen through an object minus the clear table (the shadow the background scan does
        not cancel): table facets at z = 0 over the object's footprint within the aperture's own
        footprint (the table is specular: only the part straight under the aperture returns), amplitude
        area · (−j f/c) · (conj(Γ_t T²) − conj Γ_t).
      Facet → table → facet → radar (both legs mirrored, a point below the table) is left out: the
      PSF bank holds heights ≥ 0 only.

    ``directional``: which facets (outside cavities) get their lobe per look direction instead of the
    aperture average — applied by :func:`fast_radar_image`, facets grouped by normal (16 azimuths ×
    wall / slanted, plus up and down), so a facet seen from part of the aperture images with that
    part: ``"table"`` (default) the paths via the table, which dominate a scene's image (a can on the
    table: 70 → 37 % magnitude error; also for the direct paths, ``"all"``, 37 %, at twice the time),
    ``"none"`` none.

    Returns
    -------
    pos : (P, 3) m; amp : (P,) complex (m, a point target's amplitude unit); lobes : :class:`Lobes`
    (pass as ``fast_radar_image(pos, amp, bank, rng, lobes=lobes)``).
    """
    from ..sim.scene import SpectralClass, default_facet_spacing_m, inside_footprint

    d = derive(cfg)
    fc = float(d.centre_freq_hz)
    kc = 2 * np.pi * fc / C
    spacing = spacing_m or default_facet_spacing_m(float(np.max(d.freqs_hz)))
    cs = sim_scene.compile(spacing)
    out_pos, out_amp = [cs.points_m.reshape(-1, 3)], [np.asarray(cs.point_amplitude_m, complex)]
    out_lid = [np.full(len(cs.points_m), -1)]
    normals, mirrored = [], []
    if directional not in ("none", "table", "all"):
        raise ValueError(f"directional must be 'none', 'table' or 'all', got {directional!r}")

    def directional_ids(sel, nor, mirror):
        """Lobe ids of the facets ``sel`` (normal bins; cavity facets −1: their lobe stays averaged)."""
        ids = np.full(sel.sum(), -1)
        if directional == "none" or (directional == "table" and not mirror):
            return ids
        n = nor[sel]
        flat = cs.cavity[sel] < 0
        az = np.round(np.arctan2(n[:, 1], n[:, 0]) / (2 * np.pi / 16)).astype(int) % 16
        el = np.digitize(n[:, 2], [-0.95, -0.5, 0.5, 0.95])          # down, slanted down, wall, slanted up, up
        key = np.where((el == 0) | (el == 4), el * 100, el * 100 + az)
        for kk in np.unique(key[flat]):
            m = flat & (key == kk)
            v = n[m].mean(axis=0)
            ids[m] = len(normals)
            normals.append(v / np.linalg.norm(v))
            mirrored.append(mirror)
        return ids

    if len(cs.position_m):
        pos = cs.position_m
        gam = np.array([c.itu_factor(np.array([fc]), cs.table)[0] for c in cs.classes])
        spec = -1j * fc / C * np.conj(gam[cs.spectral_class])
        lobe = _facet_lobes(cs, cfg, samples, pattern_exponent, mirrored=False)
        keep = lobe > 0
        ids = directional_ids(keep, cs.normal, False)
        out_pos.append(pos[keep])
        out_amp.append(np.where(ids >= 0, 1.0, lobe[keep]) * (cs.area_m2 * spec)[keep])
        out_lid.append(ids)
        if cs.table is not None and cs.image_paths.any():
            g_t = np.conj(SpectralClass("table").itu_factor(np.array([fc]), cs.table)[0])
            lobe_m = _facet_lobes(cs, cfg, samples, pattern_exponent, mirrored=True)
            keep = (lobe_m > 0) & cs.image_paths & (pos[:, 2] > 0)
            ids = directional_ids(keep, cs.normal, True)
            h_q = pos[keep, 2] ** 2 / cfg.scan.z0_m
            out_pos.append(np.stack([pos[keep, 0], pos[keep, 1], h_q], axis=1))
            lm = np.where(ids >= 0, 1.0, lobe_m[keep])
            out_amp.append(2 * cs.area_m2[keep] * lm * spec[keep] * g_t * np.exp(2j * kc * h_q))
            out_lid.append(ids)
    if cs.table is not None and cs.footprints:
        lx, ly = d.aperture_size_m
        cx, cy = cfg.scan.centre_xy_m
        gx = np.arange(cx - lx / 2, cx + lx / 2 + 1e-9, spacing)
        gy = np.arange(cy - ly / 2, cy + ly / 2 + 1e-9, spacing)
        X, Y = np.meshgrid(gx, gy)
        xy = np.stack([X.ravel(), Y.ravel()], axis=1)
        taken = np.zeros(len(xy), bool)
        clear = np.conj(SpectralClass("table").itu_factor(np.array([fc]), cs.table)[0])
        for fp, under in zip(cs.footprints, cs.under_table_classes):
            inside = inside_footprint(fp, xy) & ~taken
            taken |= inside
            if not inside.any():
                continue
            seen = np.conj(under.itu_factor(np.array([fc]), cs.table)[0])
            out_pos.append(np.concatenate([xy[inside], np.zeros((inside.sum(), 1))], axis=1))
            out_amp.append(np.full(inside.sum(), spacing ** 2 * (-1j * fc / C) * (seen - clear)))
            out_lid.append(np.full(inside.sum(), -1))
    lobes = Lobes(np.concatenate(out_lid), np.array(normals).reshape(-1, 3), np.array(mirrored, bool))
    return np.concatenate(out_pos), np.concatenate(out_amp), lobes


def _node_coord(f, nodes):
    """Fractional node index of fractional pixel positions ``f`` on a regular node grid ``nodes``."""
    if len(nodes) < 2:
        return np.zeros_like(f)
    return (f - nodes[0]) / (nodes[1] - nodes[0])


@dataclass
class Lobes:
    """Facets whose lobe depends on the look direction: ``index`` (P,) into ``normals`` (B, 3) and
    ``mirrored`` (B,) (−1: the amplitude already holds the aperture-averaged lobe)."""
    index: np.ndarray
    normals: np.ndarray
    mirrored: np.ndarray


def _lobe_kernel(psf, lobes: Lobes, b: int, node_offset, beta: float, kc: float, dx: float, dy: float):
    """The node PSF filtered by lobe ``b`` in its spatial spectrum.

    The node's raw image carries the linear-phase carrier that was divided out of the bank's PSF
    (exp −jβ 2 u·(T_n − c)); a raw image's local spatial frequency K is the two-way wavevector of the
    aperture position that sees it, K = 2k u_xy (u: unit vector from the scatterer to the radar; the
    sign is the carrier's, which was checked against the full path: at the node's carrier frequency
    −2β(T_n − c), u points from the node towards the aperture centre), so each spectral component of
    the PSF is weighted by the lobe × visibility of its own direction.
    """
    n2y, n2x = psf.shape
    ox, oy = node_offset
    # the carrier that was divided out, exp(−jβ 2 u·(T_n − c)), as a spectral shift
    kx = 2 * np.pi * np.fft.fftfreq(n2x, dx) - 2 * beta * ox
    ky = 2 * np.pi * np.fft.fftfreq(n2y, dy) - 2 * beta * oy
    ux, uy = np.meshgrid(kx / (2 * kc), ky / (2 * kc))
    r2 = ux * ux + uy * uy
    inside = r2 < 1.0
    uz = np.sqrt(np.clip(1.0 - r2, 0.0, None))
    n = lobes.normals[b]
    cos_d = n[0] * ux + n[1] * uy + n[2] * uz
    if lobes.mirrored[b]:
        cos_m = n[0] * ux + n[1] * uy - n[2] * uz
        rho = np.sqrt(np.maximum(r2, 1e-12))
        w = np.clip((n[0] * ux + n[1] * uy) / rho, 0.0, None) * (cos_d > 0) * (cos_m > 0)
    else:
        w = np.clip(cos_d, 0.0, None)
    return sfft.ifft2(sfft.fft2(psf) * (w * inside))


def fast_radar_image(pos: np.ndarray, amp: np.ndarray, bank: PSFBank, rng: np.random.Generator | None, *,
                     noise: bool = True, pattern_exponent: float = 1.25, lobes: "Lobes | None" = None) -> np.ndarray:
    """Complex table-plane image on ``bank``'s grid (same grid and units as the full path); with a
    bank made with ``focus_m``, the image at that plane above the table.

    Parameters
    ----------
    pos, amp : from :func:`reflectivity_points`.
    rng : numpy.random.Generator or None
        Noise draws (required when ``noise``).
    pattern_exponent : float
        q of the one-way antenna pattern cos^q (``FrontEnd.pattern_exponent``): a node's PSF carries the
        pattern and spreading loss at the node's point, so each scatterer is scaled by its own over the
        node's, (g_p / g_n)² (R_n / R_p)², as seen from the aperture centre.
    lobes : Lobes, optional
        Facets whose lobe is applied per look direction (from :func:`reflectivity_points`): each such
        group's PSF is filtered in its spatial spectrum by the lobe × visibility of the direction that
        spectral component is seen from (:func:`_lobe_kernel`), so a wall seen from one side of the
        aperture images with that side's sub-aperture.
    """
    if bank.focus_m:
        pos = pos - np.array([0.0, 0.0, bank.focus_m])     # heights relative to the bank's image plane
    ny, nx = len(bank.y_m), len(bank.x_m)
    lid = lobes.index if lobes is not None else np.full(len(pos), -1)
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
    kernels = {}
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
                zn = bank.z0_m - bank.heights_m[k]
                rn2 = (ntx - cx) ** 2 + (nty - cy) ** 2 + zn ** 2
                rp2 = (pos[sel, 0] - cx) ** 2 + (pos[sel, 1] - cy) ** 2 + (bank.z0_m - pos[sel, 2]) ** 2
                gain = ((bank.z0_m - pos[sel, 2]) ** 2 / rp2 / (zn ** 2 / rn2)) ** pattern_exponent * (rn2 / rp2)
                aa = a0[sel] * nw[sel] * gain * np.exp(1j * beta * ((qx - cx) ** 2 + (qy - cy) ** 2) / mag[sel])
                fx, fy = (qx - bank.x_m[0]) / dx, (qy - bank.y_m[0]) / dy
                ix, iy = np.floor(fx).astype(int), np.floor(fy).astype(int)
                wx, wy = fx - ix, fy - iy
                pix, piy, pa, pl = [], [], [], []
                for ox, oy, w in ((0, 0, (1 - wx) * (1 - wy)), (1, 0, wx * (1 - wy)), (0, 1, (1 - wx) * wy),
                                  (1, 1, wx * wy)):
                    gx, gy = ix + ox, iy + oy
                    ok = (gx >= 0) & (gx < nx) & (gy >= 0) & (gy < ny)
                    pix.append(gx[ok]); piy.append(gy[ok]); pa.append((aa * w)[ok]); pl.append(lid[sel][ok])
                pix, piy, pa, pl = np.concatenate(pix), np.concatenate(piy), np.concatenate(pa), np.concatenate(pl)
                if len(pa) == 0:
                    continue
                x0, y0 = pix.min(), piy.min()
                wxn, wyn = pix.max() - x0 + 1, piy.max() - y0 + 1
                sh = (sfft.next_fast_len(wyn + 2 * H), sfft.next_fast_len(wxn + 2 * H))
                psf = bank.psf[k, node // nnx, node % nnx]
                spec = 0
                for b in np.unique(pl):
                    mloc = np.zeros((wyn, wxn), complex)
                    m = pl == b
                    np.add.at(mloc, (piy[m] - y0, pix[m] - x0), pa[m])
                    key = (k, node, int(b))
                    if key not in kernels:          # a node serves up to four corners: filter its PSF once
                        ker = psf if b < 0 else _lobe_kernel(psf, lobes, int(b), (tnx - cx, tny - cy), beta, kc,
                                                             dx, dy)
                        kernels[key] = ker * kchirp
                    spec = spec + sfft.fft2(mloc, sh) * sfft.fft2(kernels[key], sh)
                out = sfft.ifft2(spec)[:wyn + 2 * H, :wxn + 2 * H]
                acc[y0:y0 + wyn + 2 * H, x0:x0 + wxn + 2 * H] += out
    img = acc[H:H + ny, H:H + nx]
    img *= np.exp(-1j * beta * ((bank.y_m[:, None] - cy) ** 2 + (bank.x_m[None, :] - cx) ** 2))
    if noise:
        if rng is None:
            raise ValueError("noise=True needs an rng")
        img = img + bank.noise_std / np.sqrt(2) * (rng.standard_normal(img.shape) + 1j * rng.standard_normal(img.shape))
    return img
