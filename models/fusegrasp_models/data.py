"""Training and test data: the generated datasets (docs/datasets.md) read through the host's readers
and preprocessing.

:func:`load_set` reads a TransCG-layout folder with ``fusegrasp_sim.dataset.scan_dataset`` /
``read_view`` (ours or a real TransCG download) at 320 × 240, turns every view into network inputs
with ``fusegrasp.infer.view_inputs`` (the host's ``prepare_inputs`` of the radar in dB of the view's
stored full scale, the height channel where the set has ``radar_height1.npy``, the focus planes where
it has ``radar_planes1.npz``) and keeps them
compactly in memory (:class:`DepthSet`: RGB uint8, depths uint16 mm).
:func:`synthetic_set` makes a small set of the same shapes for tests (planes with cylinders whose
radar echo depends on their height), so tests run without a generated dataset.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from fusegrasp.infer.preprocess import IMAGE_SIZE, RADAR_PLANES_M, RADAR_SIZE, radar_top_depth, view_camera, view_inputs

__all__ = ["DepthSet", "load_set", "synthetic_set", "batch_tensors", "top_depth"]


@dataclass
class DepthSet:
    """N samples in memory.

    Attributes
    ----------
    rgb : (N, 3, 240, 320) uint8
    depth_mm, gt_mm : (N, 240, 320) uint16, raw and ground-truth depth in mm (0 = none)
    mask : (N, 240, 320) bool, transparent pixels
    radar : (N, 120, 160) float16 normalised radar magnitude (0…1); radar_mask (N, 120, 160) bool
    instance : (N, 240, 320) int8, object index (−1 = table) or None
    meta : list of per-sample dicts (``path``, ``lighting``, ``group``, ``objects``, and for radar views
        ``camera``: ``fusegrasp.infer.view_camera`` of the view's labels, which turns the height channel
        into ``radar_top_depth`` in :func:`batch_tensors`)
    radar_height : (N, 120, 160) float16, the radar's top height above the table in metres (0 = no
        top), or None where the set has no height channel (the networks then get zeros)
    radar_planes : (N, P, 120, 160) float16, the z-stack's focus planes (``radar_planes_input``), or
        None where the set has none (the networks then get zeros)
    """
    rgb: np.ndarray
    depth_mm: np.ndarray
    gt_mm: np.ndarray
    mask: np.ndarray
    radar: np.ndarray
    radar_mask: np.ndarray
    instance: np.ndarray | None = None
    meta: list = field(default_factory=list)
    radar_height: np.ndarray | None = None
    radar_planes: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.rgb)

    @property
    def has_radar(self) -> bool:
        return bool(self.radar_mask.any())

    #: per-sample arrays that a set may lack (None); saved as empty arrays
    OPTIONAL = ("instance", "radar_height", "radar_planes")
    ARRAYS = ("rgb", "depth_mm", "gt_mm", "mask", "radar", "radar_mask") + OPTIONAL

    def subset(self, idx) -> "DepthSet":
        idx = np.asarray(idx)
        arrays = {k: None if getattr(self, k) is None else getattr(self, k)[idx] for k in self.ARRAYS}
        return DepthSet(**arrays, meta=[self.meta[i] for i in idx])

    def save(self, path) -> None:
        """Write to a temporary name beside ``path``, then rename: a crash, or two training processes
        starting at once, never leave a half-written cache under the name the loader reads."""
        path = Path(path)
        arrays = {k: np.zeros(0) if getattr(self, k) is None else getattr(self, k) for k in self.ARRAYS}
        tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
        try:
            np.savez(tmp, **arrays, meta=np.array(json.dumps(self.meta)))
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)

    @classmethod
    def load(cls, path) -> "DepthSet":
        z = np.load(path)
        arrays = {k: z[k] if k in z and z[k].size else None for k in cls.OPTIONAL}
        arrays.update({k: z[k] for k in cls.ARRAYS if k not in cls.OPTIONAL})
        return cls(**arrays, meta=json.loads(str(z["meta"])))


def _mm(a):
    return np.clip(np.round(np.asarray(a, np.float64) * 1000), 0, 65535).astype(np.uint16)


def load_set(root, split: str | None = None, *, limit: int | None = None, cache: bool = True) -> DepthSet:
    """Read a dataset folder (the generator's layout or real TransCG) into a :class:`DepthSet`.

    Parameters
    ----------
    root : dataset folder (with ``metadata.json``)
    split : ``"train"`` / ``"test"``; default: the split the metadata lists scenes for
    limit : first ``limit`` views only
    cache : keep an ``_cache/depthset-<split>-<n>.npz`` next to the data (re-read when missing)
    """
    from fusegrasp_sim.dataset import scan_dataset, read_view

    root = Path(root)
    if split is None:
        meta = json.loads((root / "metadata.json").read_text())
        split = "test" if meta.get("test") and not meta.get("train") else "train"
    views, intr, problems = scan_dataset(root, split)
    if problems:
        raise ValueError(f"{root}: {len(problems)} broken entries, first: {problems[0]}")
    if not views:
        raise ValueError(f"{root}: no {split} views (metadata.json lists none for that split)")
    if limit:
        views = views[:limit]
    with_height = [(Path(v) / "radar_height1.npy").is_file() for v in views]
    if any(with_height) and not all(with_height):
        raise ValueError(f"{views[with_height.index(False)]}: no radar_height1.npy, while {sum(with_height)} of the "
                         f"set's {len(views)} views have one (finish `fusegrasp dataset add-height {root}`)")
    has_height = bool(views) and all(with_height)
    with_planes = [(Path(v) / "radar_planes1.npz").is_file() for v in views]
    if any(with_planes) and not all(with_planes):
        raise ValueError(f"{views[with_planes.index(False)]}: no radar_planes1.npz, while {sum(with_planes)} of the "
                         f"set's {len(views)} views have one (finish `fusegrasp dataset add-height {root}`)")
    has_planes = bool(views) and all(with_planes)
    tag = ("-h" if has_height else "") + ("-p" if has_planes else "")
    cf = root / "_cache" / f"depthset-{split}-{len(views)}{tag}.npz"
    if cache and cf.is_file():
        ds = DepthSet.load(cf)
        if has_height and any("camera" not in m for m in ds.meta):      # caches written before the field
            for m in ds.meta:
                m["camera"] = view_camera(json.loads((Path(m["path"]) / "labels1.json").read_text()))
        return ds
    W, H = IMAGE_SIZE
    rw, rh = RADAR_SIZE
    n = len(views)
    ds = DepthSet(np.zeros((n, 3, H, W), np.uint8), np.zeros((n, H, W), np.uint16), np.zeros((n, H, W), np.uint16),
                  np.zeros((n, H, W), bool), np.zeros((n, rh, rw), np.float16), np.zeros((n, rh, rw), bool),
                  np.full((n, H, W), -1, np.int8), [], np.zeros((n, rh, rw), np.float16) if has_height else None,
                  np.zeros((n, len(RADAR_PLANES_M), rh, rw), np.float16) if has_planes else None)
    for i, v in enumerate(views):
        s = read_view(v, intr, size=IMAGE_SIZE)
        lab = s.get("labels", {})
        x = view_inputs(s, str(v))
        ds.rgb[i] = s["rgb"].transpose(2, 0, 1)
        ds.depth_mm[i] = _mm(x["depth"][0])
        ds.gt_mm[i] = _mm(s["depth_gt"])
        ds.mask[i] = s["mask"]
        ds.radar[i] = x["radar"][0]
        ds.radar_mask[i] = x["radar_mask"][0] > 0
        if has_height:
            ds.radar_height[i] = x["radar_height"][0]
        if has_planes:
            ds.radar_planes[i] = x["radar_planes"]
        if "instance" in s:
            ds.instance[i] = s["instance"]
        objs = [{"name": o.get("name"), "material": o.get("material"), "class": o.get("class"),
                 "transparent": o.get("transparent"), "height_m": o.get("height_m"), "mask_id": o.get("mask_id")}
                for o in lab.get("objects", [])]
        ds.meta.append({"path": str(v), "lighting": lab.get("lighting"), "group": lab.get("group"), "objects": objs,
                        **({"camera": view_camera(lab)} if has_height else {})})
    if cache:
        cf.parent.mkdir(parents=True, exist_ok=True)
        ds.save(cf)
    return ds


#: the synthetic set's camera: straight down from 0.6 m (its table depth), radar grid 160 × 120
SYNTHETIC_CAMERA = {"R_wc": [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]], "position_m": [0.0, 0.0, 0.6],
                    "K_radar": [[153.0, 0.0, 79.5], [0.0, 153.0, 59.5], [0.0, 0.0, 1.0]]}


def top_depth(ds: DepthSet, idx) -> np.ndarray:
    """(B, 1, 120, 160) float32 ``radar_top_depth`` of samples ``idx`` from their height channel and the
    view's camera (zeros where the set has no height channel)."""
    rh, rw = ds.radar.shape[-2:]
    out = np.zeros((len(idx), 1, rh, rw), np.float32)
    if ds.radar_height is None:
        return out
    for j, i in enumerate(idx):
        cam = ds.meta[i].get("camera")
        if cam is None:
            raise ValueError(f"{ds.meta[i].get('path')}: a radar height channel without the view's camera pose")
        out[j, 0] = radar_top_depth(ds.radar_height[i].astype(np.float32), cam["K_radar"], cam["R_wc"],
                                    cam["position_m"])
    return out


def synthetic_set(n: int, rng: np.random.Generator, *, radar: bool = True, dim_share: float = 0.3) -> DepthSet:
    """A small stand-in set with the real shapes: a table plane at 0.6 m with 1–2 upright cylinders
    (2–15 cm tall), transparent in the mask; the raw depth reads through them (the table's depth) in
    random blobs; "dim" samples have darker, noisier RGB; the radar shows a blob at each cylinder
    whose strength grows with its height, so radar carries information the camera lacks, its
    height channel reads each cylinder's height (± 1 cm) over most of its footprint, and its focus
    planes show the blob brightest in the planes nearest that height."""
    W, H = IMAGE_SIZE
    rw, rh = RADAR_SIZE
    ds = DepthSet(np.zeros((n, 3, H, W), np.uint8), np.zeros((n, H, W), np.uint16), np.zeros((n, H, W), np.uint16),
                  np.zeros((n, H, W), bool), np.zeros((n, rh, rw), np.float16), np.zeros((n, rh, rw), bool),
                  np.full((n, H, W), -1, np.int8), [], np.zeros((n, rh, rw), np.float16) if radar else None,
                  np.zeros((n, len(RADAR_PLANES_M), rh, rw), np.float16) if radar else None)
    planes_m = np.array(RADAR_PLANES_M)
    vv, uu = np.mgrid[0:H, 0:W]
    rv, ru = np.mgrid[0:rh, 0:rw]
    for i in range(n):
        dim = rng.random() < dim_share
        gt = np.full((H, W), 0.6)
        img = np.full((H, W, 3), 150.0) + rng.normal(0, 20, (1, 1, 3))
        rad = np.zeros((rh, rw))
        stack = np.zeros((len(planes_m), rh, rw))
        objs = []
        for k in range(int(rng.integers(1, 3))):
            cu, cv, r = rng.uniform(60, W - 60), rng.uniform(50, H - 50), rng.uniform(15, 35)
            h = rng.uniform(0.02, 0.15)
            m = (uu - cu) ** 2 + (vv - cv) ** 2 < r ** 2
            gt[m] = 0.6 - h
            ds.mask[i] |= m
            ds.instance[i][m] = k
            img[m] = img[m] * 0.8 + 40
            blob = np.exp(-((ru - cu / 2) ** 2 + (rv - cv / 2) ** 2) / (2 * (r / 2) ** 2))
            rad += (0.3 + 3 * h) * blob
            stack += 0.6 * np.exp(-(planes_m - h) ** 2 / (2 * 0.03 ** 2))[:, None, None] * blob
            if radar:
                top = ((ru - cu / 2) ** 2 + (rv - cv / 2) ** 2 < (r / 2) ** 2) & (rng.random((rh, rw)) < 0.8)
                ds.radar_height[i][top] = np.clip(h + rng.normal(0, 0.01, top.sum()), 0, None)
            objs.append({"name": f"cyl{k}", "material": "glass" if rng.random() < 0.5 else "plastic", "class": "glass",
                         "transparent": True, "height_m": h, "mask_id": k + 1})
        raw = gt + rng.normal(0, 0.002, gt.shape)
        through = ds.mask[i] & (rng.random((H, W)) < 0.7)
        raw[through] = 0.6
        raw[ds.mask[i] & (rng.random((H, W)) < 0.2)] = 0
        if dim:
            img = img * 0.15 + rng.normal(0, 12, img.shape)
        ds.rgb[i] = np.clip(img, 0, 255).astype(np.uint8).transpose(2, 0, 1)
        ds.depth_mm[i] = _mm(raw)
        ds.gt_mm[i] = _mm(gt)
        if radar:
            ds.radar[i] = np.clip(0.2 + rad + rng.normal(0, 0.02, rad.shape), 0, 1)
            ds.radar_mask[i] = True
            ds.radar_planes[i] = np.clip(0.2 + stack + rng.normal(0, 0.02, stack.shape), 0, 1)
        ds.meta.append({"path": f"synthetic/{i}", "lighting": "dark" if dim else "indoor", "group": "dim" if dim else
                        "normal", "objects": objs, **({"camera": SYNTHETIC_CAMERA} if radar else {})})
    return ds


def batch_tensors(ds: DepthSet, idx) -> tuple[dict, torch.Tensor, torch.Tensor]:
    """Network inputs (dict of float32 tensors), ground truth (B, 1, H, W) m and transparent mask
    (B, 1, H, W) bool for samples ``idx``."""
    idx = np.asarray(idx)
    x = {"rgb": torch.from_numpy(ds.rgb[idx].astype(np.float32) / 255.0),
         "depth": torch.from_numpy(ds.depth_mm[idx].astype(np.float32)[:, None] / 1000.0),
         "radar": torch.from_numpy(ds.radar[idx].astype(np.float32)[:, None]),
         "radar_mask": torch.from_numpy(ds.radar_mask[idx].astype(np.float32)[:, None])}
    x["radar_height"] = torch.zeros_like(x["radar"]) if ds.radar_height is None else \
        torch.from_numpy(ds.radar_height[idx].astype(np.float32)[:, None])
    x["radar_planes"] = torch.zeros(len(idx), len(RADAR_PLANES_M), *x["radar"].shape[-2:]) if ds.radar_planes is None \
        else torch.from_numpy(ds.radar_planes[idx].astype(np.float32))
    x["radar_top_depth"] = torch.from_numpy(top_depth(ds, idx)) * x["radar_mask"]
    gt = torch.from_numpy(ds.gt_mm[idx].astype(np.float32)[:, None] / 1000.0)
    return x, gt, torch.from_numpy(ds.mask[idx][:, None])
