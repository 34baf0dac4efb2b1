"""Raw D435-like depth from a traced view: noise, stereo occlusion, and the failures on transparent
surfaces, per lighting scene.

Effects and where they come from (docs/references.md unless noted):

* **Noise**: active-stereo depth RMS error σ_z = z² · σ_d / (f · B), B = 50 mm, f = 385 px (depth
  intrinsics at 640 × 480), subpixel disparity noise σ_d = 0.08 px [U: Intel's D400 tuning guide's
  typical value] → 1.5 mm at 0.6 m; then 1 mm quantisation (Z16, 0.001 m units, docs/design.md §2).
* **Occlusion band**: the D435 references depth to its left imager; background points next to a
  closer object that the right imager cannot see get no depth — a band on the left of every
  foreground edge, f·B·(1/z_fg − 1/z_bg) pixels wide (geometry of the 50 mm baseline).
* **Transparent surfaces** (ClearGrasp, docs/references.md): depth returned on them is mostly the surface
  behind, distorted: here the depth where the *refracted* camera ray met the background
  (``through_depth_m``), i.e. what a matcher sees through the object; some pixels are missing; a
  few hold the object's own surface (projector dots reflected by the walls, rims, dirt); within a few
  pixels of the silhouette depth mixes foreground and background ("wrong depth near edges"), and
  glints (specular highlights) saturate the IR images and leave holes.
* **Lighting**: sunlight swamps the projector (``ir_ambient``), the matcher then relies on scene
  texture: untextured table regions lose depth and transparent objects show still more of the
  textured background through them and more holes; indoors and in the dark the projector keeps depth
  usable (librealsense issue 10022), so "no light" behaves like indoor light for depth.

Shares are drawn as spatially coherent blobs (thresholded smooth random fields), not salt-and-pepper.
The transparent-pixel parameters in :data:`TRANSPARENT_MODEL` were tuned (docs/datasets.md) so that
the share of returned transparent pixels wrong by > 5 % is ≈ 24 % indoors (ClearGrasp D435 test
23.9 %), rising towards the ClearGrasp val figure (51.3 %) in strong sunlight; no public
missing-pixel percentage exists (docs/references.md): ours are stated [U] choices.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_dilation, gaussian_filter, uniform_filter
from scipy.special import ndtr

from .camera import D435_BASELINE_M, D435_DEPTH_FX_640

__all__ = ["TransparentModel", "TRANSPARENT_MODEL", "raw_depth", "artifact_statistics", "SUBPIXEL_PX"]

SUBPIXEL_PX = 0.08


@dataclass(frozen=True)
class TransparentModel:
    """Shares on transparent pixels away from edges: ``p_missing`` (hole), ``p_surface`` (object's own
    surface), rest through-depth; ``edge_px`` band of mixed depth at silhouettes; ``glint_hole``
    glint level (relative to the table's radiance) above which IR saturates; ``texture_holes``:
    hole probability on untextured opaque surfaces when the projector is swamped."""
    p_missing: float
    p_surface: float
    edge_px: float
    glint_hole: float
    texture_holes: float


#: per lighting scene ([U] values, tuned to the public wrong-depth figures; see the module docstring)
TRANSPARENT_MODEL = {
    "strong_sun": TransparentModel(0.50, 0.0, 6.0, 5.0, 0.85),
    "weak_sun": TransparentModel(0.40, 0.08, 4.0, 8.0, 0.35),
    "indoor": TransparentModel(0.30, 0.30, 2.5, 15.0, 0.0),
    "dark": TransparentModel(0.28, 0.32, 2.5, 15.0, 0.0),
}


def _blob_uniform(shape, rng, sigma_px):
    """Spatially correlated field with uniform marginals on [0, 1]."""
    g = gaussian_filter(rng.standard_normal(shape), sigma_px)
    return ndtr(g / max(float(g.std()), 1e-12))


def _occlusion(depth, fx, baseline):
    """Pixels the right imager cannot see (left-imager reference): along each row a pixel u is
    occluded when some pixel q > u maps at or left of it in the right image (q − d_q ≤ u − d_u)."""
    disp = np.where(depth > 0, fx * baseline / np.maximum(depth, 1e-6), 0.0)
    u = np.arange(depth.shape[1])[None, :]
    x_right = u - disp
    m = np.minimum.accumulate(x_right[:, ::-1], axis=1)[:, ::-1]
    m_next = np.concatenate([m[:, 1:], np.full((depth.shape[0], 1), np.inf)], axis=1)
    return m_next < x_right - 0.5


def raw_depth(view, lighting, rng: np.random.Generator, *, rgb: np.ndarray | None = None,
              fx_px: float | None = None, width_ref: int = 640) -> np.ndarray:
    """Raw D435-like depth (m, 0 = no depth) of a :class:`~.render.ViewRender`.

    Parameters
    ----------
    view : ViewRender
    lighting : Lighting
    rng : numpy.random.Generator
    rgb : (H, W, 3) uint8, optional
        The view's colour image, whose local contrast stands in for the passive IR texture the
        matcher uses when the projector is swamped (sunlight).
    fx_px : float, optional
        Focal length of the image (for the occlusion band); default the D435 colour focal scaled
        to the image width.
    """
    m = TRANSPARENT_MODEL[lighting.name]
    H, W = view.depth_gt_m.shape
    scale = W / width_ref
    fx = fx_px if fx_px is not None else 612.0 * scale
    gt = view.depth_gt_m
    tr = view.transparent
    out = gt.copy()
    # transparent pixels: through / surface / missing, in blobs
    u = _blob_uniform((H, W), rng, 3.0 * scale)
    thr = np.where(view.through_depth_m > 0, view.through_depth_m, gt)
    apparent = np.where(tr, np.where(u < m.p_surface, gt, thr), gt)
    miss_t = tr & (_blob_uniform((H, W), rng, 2.5 * scale) < m.p_missing)
    # silhouettes of transparent objects: mixed depth in a band of edge_px
    inst = view.instance
    edge = np.zeros_like(tr)
    edge[:, 1:] |= inst[:, 1:] != inst[:, :-1]
    edge[1:, :] |= inst[1:, :] != inst[:-1, :]
    band = binary_dilation(edge, iterations=max(int(round(m.edge_px * scale)), 1)) & tr
    if band.any():
        sm = uniform_filter(np.where(gt > 0, gt, 0), size=max(int(5 * scale), 3))
        w = rng.uniform(0, 1, int(band.sum()))
        apparent[band] = w * sm[band] + (1 - w) * thr[band]
    out = apparent
    holes = miss_t | (tr & (view.glint > m.glint_hole))
    # sunlight: projector swamped, untextured surfaces lose depth
    if m.texture_holes > 0 and rgb is not None:
        g = rgb.astype(float).mean(-1)
        mu = uniform_filter(g, 7)
        contrast = np.sqrt(np.maximum(uniform_filter(g * g, 7) - mu * mu, 0)) / np.maximum(mu, 8.0)
        p = m.texture_holes * np.clip(1 - contrast / 0.08, 0, 1)
        holes |= ~tr & (_blob_uniform((H, W), rng, 6.0 * scale) < p)
    # stereo noise, occlusion band, quantisation
    sig = out ** 2 * SUBPIXEL_PX / (D435_DEPTH_FX_640 * scale * D435_BASELINE_M) * np.sqrt(scale)
    out = out + gaussian_filter(rng.standard_normal((H, W)), 0.8) * 2.0 * sig
    holes |= _occlusion(out, fx, D435_BASELINE_M)
    out = np.where(holes | (gt <= 0), 0.0, out)
    return np.round(out * 1000) / 1000


def artifact_statistics(raw: np.ndarray, gt: np.ndarray, transparent: np.ndarray, rel_tol: float = 0.05) -> dict:
    """Shares on transparent pixels: ``missing`` (no depth) of all transparent pixels, and ``wrong``
    (|raw − gt| > ``rel_tol``·gt) of the *returned* ones — the ClearGrasp/TransCG definition."""
    t = transparent & (gt > 0)
    n = int(t.sum())
    ret = t & (raw > 0)
    nr = int(ret.sum())
    wrong = int((np.abs(raw[ret] - gt[ret]) > rel_tol * gt[ret]).sum())
    return {"transparent_px": n, "missing": (n - nr) / n if n else float("nan"),
            "wrong": wrong / nr if nr else float("nan"), "returned_px": nr, "wrong_px": wrong}
