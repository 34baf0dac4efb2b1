"""Objects found from the sensors alone, and the per-object evidence the classifier reads
(docs/material.md §2).

Objects are what stands above the table in the completed depth (RGB-D + radar) or in the raw depth,
over the table: the union of the two, opened, split into connected regions. No simulator truth is
read here; the dataset's instance maps are used only to score the result (``match_objects``).

Feature groups (:data:`FEATURES`), all from one object's region:

* ``radar``: calibrated reflectivity (dB of the calibration's full scale) at its peak over the z-stack,
  at the table plane and above it, the peak's plane height, the radar's top height and cover, and the
  peak in each 60–64 GHz sub-band with the band slope;
* ``geometry``: height and footprint from a completed depth, the raw depth's cover (a surface the depth
  camera sees is no transparent one);
* ``rgb``: colour and texture of the crop relative to a ring of table around it (the lighting cancels).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

__all__ = ["FEATURES", "MODEL_FEATURES", "Detection", "height_map", "find_objects", "object_features", "feature_names",
           "feature_vector", "match_objects", "table_mask"]

FEATURES = {
    "radar": ["peak_db", "p90_db", "table_peak_db", "upper_peak_db", "peak_plane_m", "radar_top_m",
              "radar_top_share", "band0_db", "band1_db", "band2_db", "band_slope_db"],
    "geometry": ["height_m", "area_cm2", "diameter_cm", "raw_depth_share"],
    "rgb": ["ratio_r", "ratio_g", "ratio_b", "contrast", "saturation", "highlight_share", "brightness", "edges"],
}
#: the feature groups each model kind reads (and which completed depth its geometry comes from)
MODEL_FEATURES = {"radar": ("radar", "geometry"), "radar_rgb": ("radar", "geometry", "rgb"),
                  "rgb": ("rgb",), "rgbd": ("rgb", "geometry")}
#: what stands this far above the table counts as an object (m)
MIN_HEIGHT_M = 0.012
#: the least region kept: a 4 cm wide object at 0.6 m covers about 300 pixels of the 320 × 240 view
MIN_PIXELS = 150
#: an echo above the table this strong (dB of full scale, 3 × 3 mean) confirms the completed depth's object:
#: about the 95th percentile of the empty table's residual in the planes above it
RADAR_FLOOR_DB = -38.0


@dataclass
class Detection:
    mask: np.ndarray         # (240, 320) bool
    bbox: tuple              # (u0, v0, u1, v1) colour-image pixels of the 320 × 240 view, exclusive ends


def height_map(depth_m, K, R_wc, position_m) -> np.ndarray:
    """Height above the table (m) of each pixel's depth (0 where the depth is 0)."""
    depth_m = np.asarray(depth_m, float)
    H, W = depth_m.shape
    v, u = np.mgrid[0:H, 0:W].astype(float)
    rays = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(np.asarray(K, float)).T
    dz = rays @ np.asarray(R_wc, float)[2]
    h = float(np.asarray(position_m, float)[2]) + depth_m * dz
    return np.where(depth_m > 0, h, 0.0)


def _up2(a: np.ndarray, shape) -> np.ndarray:
    """A 160 × 120 radar map at the camera's 320 × 240 (each cell twice)."""
    b = np.repeat(np.repeat(a, 2, axis=-2), 2, axis=-1)
    return b[..., :shape[0], :shape[1]]


def table_mask(shape, K, R_wc, position_m, table_size_m) -> np.ndarray:
    """Pixels whose ray meets the table plane inside the table (less a 3 cm margin: the completed depth is least sure at the table edge)."""
    from ..infer.radar_view import plane_homography

    H, W = shape
    v, u = np.mgrid[0:H, 0:W].astype(float)
    w = np.stack([u, v, np.ones_like(u)], -1) @ plane_homography(K, R_wc, position_m).T
    x, y = w[..., 0] / w[..., 2], w[..., 1] / w[..., 2]
    hx, hy = table_size_m[0] / 2 - 0.03, table_size_m[1] / 2 - 0.03
    return (np.abs(x) < hx) & (np.abs(y) < hy)


def find_objects(depth_completed, depth_raw, K, R_wc, position_m, stack_db=None,
                 table_size_m=(0.5, 0.5)) -> list[Detection]:
    """Regions over the table standing above it in the raw depth, or in the completed depth where the
    radar's planes above the table (``stack_db``, 160 × 120) also hold an echo near them."""
    hc = height_map(depth_completed, K, R_wc, position_m)
    hr = height_map(depth_raw, K, R_wc, position_m)
    hc = ndimage.median_filter(hc, size=5)
    fc = hc > MIN_HEIGHT_M
    if stack_db is not None:
        up = _up2(ndimage.uniform_filter(np.asarray(stack_db, float)[1:].max(0), 3), hc.shape)
        fc &= ndimage.binary_dilation(up > RADAR_FLOOR_DB, np.ones((11, 11), bool))
    fg = (fc | (hr > MIN_HEIGHT_M)) & table_mask(hc.shape, K, R_wc, position_m, table_size_m)
    # a thin-walled object's completed depth can be a ring (a plate, a bowl's rim): close and fill it
    fg = ndimage.binary_fill_holes(ndimage.binary_closing(fg, np.ones((7, 7), bool)))
    fg = ndimage.binary_opening(fg, np.ones((5, 5), bool))
    lab, n = ndimage.label(fg)
    out = []
    for k, sl in enumerate(ndimage.find_objects(lab), start=1):
        m = lab == k
        if m.sum() < MIN_PIXELS:
            continue
        out.append(Detection(m, (sl[1].start, sl[0].start, sl[1].stop, sl[0].stop)))
    return out


def object_features(det: Detection, *, rgb, depth_raw, depth, K, R_wc, position_m, stack_db, bands_db,
                    radar_top_m, heights_m) -> dict:
    """Every feature of :data:`FEATURES` of one detection (``depth``: the completed depth the geometry
    is read from; radar maps in the 160 × 120 view)."""
    m = det.mask
    shape = m.shape
    mr = m[::2, ::2] if m.shape[0] >= 2 * stack_db.shape[1] else m
    if not mr.any():
        mr = ndimage.zoom(m.astype(float), 0.5, order=0) > 0
    hs = np.asarray(heights_m, float)
    st = stack_db[:, mr]                                    # (P, n)
    best = st.max(0)
    peak_plane = int(np.argmax(st.max(1)))
    bd = bands_db[:, :, mr].max(axis=(1, 2))                # (B,)
    top = np.nan_to_num(np.asarray(radar_top_m, float))[mr]
    f = {"peak_db": float(best.max()), "p90_db": float(np.percentile(best, 90)), "table_peak_db": float(st[0].max()),
         "upper_peak_db": float(st[1:].max()), "peak_plane_m": float(hs[peak_plane]),
         "radar_top_m": float(np.median(top[top > 0])) if (top > 0).any() else 0.0,
         "radar_top_share": float(np.mean(top > 0)),
         **{f"band{i}_db": float(v) for i, v in enumerate(bd)}, "band_slope_db": float(bd[-1] - bd[0])}
    # the camera features on a crop around the object (the ring of table around it included)
    u0, v0, u1, v1 = det.bbox
    u0, v0 = max(u0 - 10, 0), max(v0 - 10, 0)
    u1, v1 = min(u1 + 10, shape[1]), min(v1 + 10, shape[0])
    m = m[v0:v1, u0:u1]
    Kc = np.array(K, float)
    Kc[0, 2] -= u0
    Kc[1, 2] -= v0
    depth = np.asarray(depth)[v0:v1, u0:u1]
    h = height_map(depth, Kc, R_wc, position_m)[m]
    z = float(np.median(depth[m][depth[m] > 0])) if (depth[m] > 0).any() else 0.6
    px_m = z / float(Kc[0, 0])
    area = float(m.sum()) * px_m ** 2
    f.update({"height_m": float(np.percentile(h, 95)) if h.size else 0.0, "area_cm2": area * 1e4,
              "diameter_cm": 2 * np.sqrt(area / np.pi) * 100,
              "raw_depth_share": float(np.mean(np.asarray(depth_raw)[v0:v1, u0:u1][m] > 0))})
    img = np.asarray(rgb, float)[v0:v1, u0:u1] / 255.0
    ring = ndimage.binary_dilation(m, np.ones((13, 13), bool)) & ~ndimage.binary_dilation(m, np.ones((3, 3), bool))
    inside = img[m]
    around = img[ring] if ring.any() else img.reshape(-1, 3)
    ref = np.maximum(around.mean(0), 1e-3)
    lum = inside.mean(1)
    mx, mn = inside.max(1), inside.min(1)
    gy, gx = np.gradient(img.mean(2))
    f.update({"ratio_r": float(inside[:, 0].mean() / ref[0]), "ratio_g": float(inside[:, 1].mean() / ref[1]),
              "ratio_b": float(inside[:, 2].mean() / ref[2]), "contrast": float(lum.std() / max(ref.mean(), 1e-3)),
              "saturation": float(np.mean((mx - mn) / np.maximum(mx, 1e-3))),
              "highlight_share": float(np.mean(lum > 0.95)), "brightness": float(lum.mean()),
              "edges": float(np.hypot(gx, gy)[m].mean() / max(ref.mean(), 1e-3))})
    return f


def feature_vector(feats: dict, kind: str) -> np.ndarray:
    """The float32 input row of a model of ``kind`` (:data:`MODEL_FEATURES`)."""
    if kind not in MODEL_FEATURES:
        raise ValueError(f"unknown material model kind {kind!r}; known: {sorted(MODEL_FEATURES)}")
    names = [n for g in MODEL_FEATURES[kind] for n in FEATURES[g]]
    return np.array([feats[n] for n in names], np.float32)


def feature_names(kind: str) -> list[str]:
    return [n for g in MODEL_FEATURES[kind] for n in FEATURES[g]]


def match_objects(dets: list[Detection], instance: np.ndarray, n_truth: int, iou_min: float = 0.3):
    """Greedy one-to-one matching of detections to the truth instance masks by IoU: (pairs (det, truth),
    unmatched detections, unmatched truths). For scoring only."""
    cand = []
    for i, d in enumerate(dets):
        for k in range(n_truth):
            t = instance == k
            inter = np.logical_and(d.mask, t).sum()
            if inter:
                iou = inter / np.logical_or(d.mask, t).sum()
                if iou >= iou_min:
                    cand.append((iou, i, k))
    used_d, used_t, pairs = set(), set(), []
    for _, i, k in sorted(cand, reverse=True):
        if i not in used_d and k not in used_t:
            pairs.append((i, k))
            used_d.add(i)
            used_t.add(k)
    return pairs, [i for i in range(len(dets)) if i not in used_d], [k for k in range(n_truth) if k not in used_t]
