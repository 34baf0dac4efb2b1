"""Writer and loader for the TransCG folder layout (DESIGN.md §6), extended for radar and labels.

Layout (real TransCG: ``metadata.json`` with ``total_scenes``, ``perspective_num``, ``train``,
``test``, ``train_samples``, ``test_samples``; ``camera_intrinsics/camIntrinsics-D435.npy``;
``sceneN/metadata.json`` with ``type``, ``split``, ``D435_valid_perspective_list``,
``L515_valid_perspective_list``; ``sceneN/<view>/rgb1.png`` (8-bit RGB), ``depth1.png`` (raw, uint16
mm), ``depth1-gt.png`` (uint16 mm), ``depth1-gt-mask.png`` (uint8, non-zero = transparent)).
Our extension per view: ``instance1.png`` (uint8, object index + 1), ``radar1.npy`` (complex64
120 × 160 in the camera's view), ``radar1.png`` (uint16, dB, fixed full scale), ``radar1-mask.png``
(uint8 0/255 validity), ``radar_height1.npy`` (float32 120 × 160, the radar's top height above
the table in metres, NaN = no top; ``radar_image.zstack``), ``radar_planes1.npz`` (``magnitude``:
float32 P × 120 × 160, the radar images focused at the planes ``heights_m`` above the table, in the
camera's view, linear like ``radar1.npy``'s magnitude), ``labels1.json`` (objects: material, class, height, mask id, grasps; camera
pose; lighting; exposure). Extra top-level keys live under ``"fusegrasp"``.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image

from ..rgbd.camera import Intrinsics

__all__ = ["DatasetError", "write_view", "write_radar_height", "write_radar_planes", "write_scene_metadata", "write_top_metadata", "read_view", "scan_dataset",
           "load_sample", "crop_to_aspect", "REQUIRED_FILES"]

REQUIRED_FILES = ("rgb1.png", "depth1.png", "depth1-gt.png", "depth1-gt-mask.png")
INTRINSICS_FILE = "camIntrinsics-D435.npy"


class DatasetError(ValueError):
    """A broken dataset folder; the message starts with the offending path."""


def _png(path: Path, arr: np.ndarray):
    Image.fromarray(arr).save(path, compress_level=1)


def write_view(view_dir, *, rgb, depth_m, depth_gt_m, transparent_mask, instance=None, radar=None,
               radar_png=None, radar_valid=None, radar_height=None, radar_planes=None, labels=None):
    """Write one view (perspective) folder; depths in metres are stored as uint16 millimetres."""
    d = Path(view_dir)
    d.mkdir(parents=True, exist_ok=True)
    _png(d / "rgb1.png", np.asarray(rgb, np.uint8))
    _png(d / "depth1.png", np.clip(np.round(np.asarray(depth_m) * 1000), 0, 65535).astype(np.uint16))
    _png(d / "depth1-gt.png", np.clip(np.round(np.asarray(depth_gt_m) * 1000), 0, 65535).astype(np.uint16))
    _png(d / "depth1-gt-mask.png", (np.asarray(transparent_mask) > 0).astype(np.uint8) * 255)
    if instance is not None:
        _png(d / "instance1.png", (np.asarray(instance) + 1).astype(np.uint8))
    if radar is not None:
        np.save(d / "radar1.npy", np.asarray(radar, np.complex64))
    if radar_png is not None:
        _png(d / "radar1.png", np.asarray(radar_png, np.uint16))
    if radar_valid is not None:
        _png(d / "radar1-mask.png", np.asarray(radar_valid).astype(np.uint8) * 255)
    if radar_height is not None:
        write_radar_height(d, radar_height)
    if radar_planes is not None:
        write_radar_planes(d, *radar_planes)
    if labels is not None:
        (d / "labels1.json").write_text(json.dumps(labels, indent=1))


def write_radar_height(view_dir, height_m) -> None:
    """``radar_height1.npy`` of one view, written whole or not at all (temporary file, then rename)."""
    h = np.asarray(height_m, np.float32)
    if h.ndim != 2:
        raise ValueError(f"radar height channel must be 2-D, got {h.shape}")
    path = Path(view_dir) / "radar_height1.npy"
    tmp = path.with_name("radar_height1.tmp.npy")
    np.save(tmp, h)
    tmp.replace(path)


def write_radar_planes(view_dir, magnitude, heights_m) -> None:
    """``radar_planes1.npz`` of one view (the z-stack's planes in the camera view), written whole or not
    at all (temporary file, then rename)."""
    m = np.asarray(magnitude, np.float32)
    h = np.asarray(heights_m, np.float32)
    if m.ndim != 3 or h.shape != (m.shape[0],):
        raise ValueError(f"radar planes must be (P, H, W) with P heights, got {m.shape} and {h.shape}")
    path = Path(view_dir) / "radar_planes1.npz"
    tmp = path.with_name("radar_planes1.tmp.npz")
    np.savez(tmp, magnitude=m, heights_m=h)
    tmp.replace(path)


def write_scene_metadata(scene_dir, *, split, views, scene_type=1, extra=None):
    """``sceneN/metadata.json`` as TransCG has it (no L515 views here)."""
    meta = {"type": int(scene_type), "split": split, "D435_valid_perspective_list": [int(v) for v in views],
            "L515_valid_perspective_list": []}
    if extra:
        meta["fusegrasp"] = extra
    Path(scene_dir, "metadata.json").write_text(json.dumps(meta, indent=1))


def write_top_metadata(root, *, scenes_by_split: dict, views_per_scene: dict, intrinsics: Intrinsics, extra=None):
    """Top-level ``metadata.json`` and ``camera_intrinsics/camIntrinsics-D435.npy``."""
    root = Path(root)
    (root / "camera_intrinsics").mkdir(parents=True, exist_ok=True)
    np.save(root / "camera_intrinsics" / INTRINSICS_FILE, intrinsics.matrix)
    allsc = sorted(s for v in scenes_by_split.values() for s in v)
    meta = {"total_scenes": len(allsc), "perspective_num": max(views_per_scene.values(), default=0),
            "train": sorted(scenes_by_split.get("train", [])), "test": sorted(scenes_by_split.get("test", []))}
    for split in ("train", "test"):
        meta[f"{split}_samples"] = int(sum(views_per_scene[s] for s in meta[split]))
    meta["image_size"] = [intrinsics.width, intrinsics.height]
    if extra:
        meta["fusegrasp"] = extra
    (root / "metadata.json").write_text(json.dumps(meta, indent=1))
    return meta


# ------------------------------------------------------------------------------------------- loading
def _open(path: Path, mode_ok, what):
    if not path.is_file():
        raise DatasetError(f"{path}: missing ({what})")
    try:
        im = Image.open(path)
        im.load()
    except Exception as exc:       # noqa: BLE001 - any decoder failure is a broken file
        raise DatasetError(f"{path}: not a readable PNG ({exc})") from None
    if im.mode not in mode_ok:
        raise DatasetError(f"{path}: {what} must be PNG mode {'/'.join(mode_ok)}, found {im.mode}")
    return np.array(im)


def crop_to_aspect(width: int, height: int, aspect: float = 4 / 3) -> tuple[int, int, int, int]:
    """Centred crop window (x0, y0, w, h) of a ``width`` × ``height`` image with ``aspect`` = w / h."""
    if width / height > aspect:
        w = int(round(height * aspect))
        return (width - w) // 2, 0, w, height
    h = int(round(width / aspect))
    return 0, (height - h) // 2, width, h


def _resize(arr, size, nearest):
    im = Image.fromarray(arr)
    return np.array(im.resize(size, Image.NEAREST if nearest else Image.BILINEAR))


def read_view(view_dir, intrinsics: Intrinsics | None = None, *, size: tuple[int, int] | None = (320, 240)) -> dict:
    """Read one view folder (ours or real TransCG), centre-cropped to 4:3 and resized to ``size``.

    Returns
    -------
    dict: ``rgb`` (H, W, 3) uint8, ``depth``/``depth_gt`` (H, W) float32 m (0 = none), ``mask`` (H, W)
    bool (transparent), ``intrinsics`` (Intrinsics of the returned images, or None), and when present
    ``instance``, ``radar`` (complex64, 120 × 160), ``radar_valid``, ``radar_height`` (float32, m, NaN =
    none), ``labels``.

    Raises
    ------
    DatasetError
        Missing file, unreadable PNG, wrong PNG type or image sizes that disagree; the message names
        the file.
    """
    d = Path(view_dir)
    if not d.is_dir():
        raise DatasetError(f"{d}: view folder missing")
    rgb = _open(d / "rgb1.png", ("RGB", "RGBA"), "8-bit colour")[..., :3]
    dep = _open(d / "depth1.png", ("I;16", "I;16B", "I", "I;16L"), "16-bit depth in mm")
    gt = _open(d / "depth1-gt.png", ("I;16", "I;16B", "I", "I;16L"), "16-bit depth in mm")
    mask = _open(d / "depth1-gt-mask.png", ("L", "1", "P", "I;16", "I"), "mask")
    H, W = rgb.shape[:2]
    for name, a in (("depth1.png", dep), ("depth1-gt.png", gt), ("depth1-gt-mask.png", mask)):
        if a.shape[:2] != (H, W):
            raise DatasetError(f"{d / name}: size {a.shape[1]}x{a.shape[0]} differs from rgb1.png {W}x{H}")
    x0, y0, cw, ch = crop_to_aspect(W, H)
    sl = (slice(y0, y0 + ch), slice(x0, x0 + cw))
    intr = intrinsics.cropped(x0, y0, cw, ch) if intrinsics is not None and intrinsics.width == W else None
    out_size = size or (cw, ch)
    res = {
        "rgb": _resize(np.ascontiguousarray(rgb[sl]), out_size, False),
        "depth": _resize(np.ascontiguousarray(dep[sl]).astype(np.float32), out_size, True) / 1000.0,
        "depth_gt": _resize(np.ascontiguousarray(gt[sl]).astype(np.float32), out_size, True) / 1000.0,
        "mask": _resize((np.ascontiguousarray(mask[sl]) != 0).astype(np.uint8), out_size, True) > 0,
        "intrinsics": intr.scaled(*out_size) if intr is not None else None,
        "path": str(d),
    }
    if (d / "instance1.png").is_file():
        res["instance"] = _resize(np.ascontiguousarray(_open(d / "instance1.png", ("L",), "instances")[sl]), out_size,
                                  True).astype(int) - 1
    if (d / "radar1.npy").is_file():
        try:
            r = np.load(d / "radar1.npy")
        except Exception as exc:     # noqa: BLE001
            raise DatasetError(f"{d / 'radar1.npy'}: unreadable ({exc})") from None
        if r.ndim != 2 or not np.iscomplexobj(r):
            raise DatasetError(f"{d / 'radar1.npy'}: expected a complex 2-D array, found {r.dtype} {r.shape}")
        res["radar"] = r
        res["radar_valid"] = _open(d / "radar1-mask.png", ("L",), "radar validity") > 0
    if (d / "radar_height1.npy").is_file():
        try:
            h = np.load(d / "radar_height1.npy")
        except Exception as exc:     # noqa: BLE001
            raise DatasetError(f"{d / 'radar_height1.npy'}: unreadable ({exc})") from None
        if h.ndim != 2 or not np.issubdtype(h.dtype, np.floating) or ("radar" in res and h.shape != res["radar"].shape):
            raise DatasetError(f"{d / 'radar_height1.npy'}: expected a float 2-D array the radar image's size, "
                               f"found {h.dtype} {h.shape}")
        res["radar_height"] = h
    if (d / "radar_planes1.npz").is_file():
        f = d / "radar_planes1.npz"
        try:
            with np.load(f) as z:
                m, hs = z["magnitude"], z["heights_m"]
        except Exception as exc:     # noqa: BLE001
            raise DatasetError(f"{f}: unreadable ({exc})") from None
        if (m.ndim != 3 or hs.shape != (m.shape[0],) or not np.issubdtype(m.dtype, np.floating)
                or ("radar" in res and m.shape[1:] != res["radar"].shape)):
            raise DatasetError(f"{f}: expected float planes (P, H, W) the radar image's size and P heights, "
                               f"found {m.dtype} {m.shape} and heights {hs.shape}")
        res["radar_planes"], res["radar_plane_heights_m"] = m, hs
    if (d / "labels1.json").is_file():
        try:
            res["labels"] = json.loads((d / "labels1.json").read_text())
        except json.JSONDecodeError as exc:
            raise DatasetError(f"{d / 'labels1.json'}: not JSON ({exc})") from None
    return res


def scan_dataset(root, split: str = "train") -> tuple[list[str], Intrinsics | None, list[str]]:
    """The view folders of ``split`` listed by the metadata (ours or real TransCG), the stored
    intrinsics, and the problems found (missing scene metadata or view folders, with their paths)."""
    root = Path(root)
    top = root / "metadata.json"
    if not top.is_file():
        raise DatasetError(f"{top}: missing (top-level metadata)")
    meta = json.loads(top.read_text())
    views, problems = [], []
    for sid in meta.get(split, []):
        sdir = root / f"scene{sid}"
        sm = sdir / "metadata.json"
        if not sm.is_file():
            problems.append(f"{sm}: missing (scene metadata)")
            continue
        smeta = json.loads(sm.read_text())
        for v in smeta.get("D435_valid_perspective_list", []):
            vd = sdir / str(v)
            missing = [f for f in REQUIRED_FILES if not (vd / f).is_file()]
            if missing:
                problems.append(f"{vd}: missing {', '.join(missing)}")
                continue
            views.append(str(vd))
    kf = root / "camera_intrinsics" / INTRINSICS_FILE
    intr = None
    if kf.is_file():
        K = np.load(kf)
        size = meta.get("image_size")
        if size is None and views:                 # real TransCG: take the size from the first image
            with Image.open(Path(views[0]) / "rgb1.png") as im:
                size = im.size
        if size is not None:
            intr = Intrinsics.from_matrix(K, *size)
    else:
        problems.append(f"{kf}: missing (camera intrinsics)")
    return views, intr, problems


def load_sample(view_dir, intrinsics=None, size=(320, 240)) -> dict:
    """Alias of :func:`read_view` for training code."""
    return read_view(view_dir, intrinsics, size=size)
