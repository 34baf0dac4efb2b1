"""Writer and loader for the TransCG folder layout (docs/design.md §6), extended for radar and labels.

Layout, as TransCG's own loader reads it: ``metadata.json`` with ``total_scenes`` (the highest scene
number: the loader opens ``scene1`` … ``scene{total_scenes}``), ``perspective_num``, ``train``, ``test``
(scene numbers), ``train_samples``, ``test_samples`` (views of both cameras);
``camera_intrinsics/1-camIntrinsics-D435.npy`` and ``2-camIntrinsics-L515.npy`` (3 × 3, for a
1280 × 720 image: an image of another size scales fx, cx by width / 1280 and fy, cy by height / 720);
``sceneN/metadata.json`` with ``type`` (``'cluttered'`` or ``'isolated'``), ``split``,
``D435_valid_perspective_list``, ``L515_valid_perspective_list``; per view ``sceneN/<view>/`` and camera
index c (1 = D435, 2 = L515): ``rgb{c}.png`` (8-bit RGB), ``depth{c}.png`` (raw), ``depth{c}-gt.png``
(uint16, D435 in 1/1000 m, L515 in 1/4000 m), ``depth{c}-gt-mask.png`` (uint8, non-zero = transparent).
Our sets hold D435 views only; their L515 matrix is NaN (TransCG loads the file whatever the views).
Our extension per view (files TransCG's loader never opens): ``instance1.png`` (uint8, object index
+ 1), ``radar1.npy`` (complex64 120 × 160 in the camera's view), ``radar1.png`` (uint16, dB, fixed full
scale), ``radar1-mask.png`` (uint8 0/255 validity), ``radar_height1.npy`` (float32 120 × 160, the
radar's top height above the table in metres, NaN = no top; ``radar_image.zstack``),
``radar_planes1.npz`` (``magnitude``: float32 P × 120 × 160, the radar images focused at the planes
``heights_m`` above the table, in the camera's view, linear like ``radar1.npy``'s magnitude),
``labels1.json`` (objects: material, class, height, mask id, grasps; camera pose; lighting; exposure).
Extra metadata keys live under ``"fusegrasp"``.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import NamedTuple

import numpy as np
from PIL import Image

from ..rgbd.camera import Intrinsics

__all__ = ["DatasetError", "write_view", "write_radar_height", "write_radar_planes", "write_scene_metadata", "write_top_metadata", "read_view", "scan_dataset",
           "load_sample", "crop_to_aspect", "CAMERAS", "DatasetView", "INTRINSICS_SIZE", "SCENE_TYPES"]

#: the image size TransCG's stored intrinsics describe
INTRINSICS_SIZE = (1280, 720)
#: TransCG's scene types (its loader tests ``type == 'cluttered'``)
SCENE_TYPES = ("cluttered", "isolated")


class Camera(NamedTuple):
    """One of TransCG's cameras: its index in a view's file names, the depth PNGs' units per metre and
    its intrinsics file under ``camera_intrinsics/``."""
    index: int
    units_per_m: float
    intrinsics_file: str

    @property
    def files(self) -> tuple[str, str, str, str]:
        """rgb, raw depth, ground-truth depth and transparent mask of a view."""
        c = self.index
        return f"rgb{c}.png", f"depth{c}.png", f"depth{c}-gt.png", f"depth{c}-gt-mask.png"


CAMERAS = {"D435": Camera(1, 1000.0, "1-camIntrinsics-D435.npy"), "L515": Camera(2, 4000.0, "2-camIntrinsics-L515.npy")}


class DatasetView(NamedTuple):
    """A view folder and the camera whose files are read there (a TransCG folder holds both cameras'
    images of a perspective); usable as the folder's path."""
    path: str
    camera: str = "D435"

    def __fspath__(self) -> str:
        return self.path

    def __str__(self) -> str:
        return self.path


class DatasetError(ValueError):
    """A broken dataset folder; the message starts with the offending path."""


def _png(path: Path, arr: np.ndarray):
    Image.fromarray(arr).save(path, compress_level=1)


def _rescaled(intr: Intrinsics, width: int, height: int) -> Intrinsics:
    """TransCG's rule between its stored 1280 × 720 intrinsics and an image of another size: fx, cx
    scale by the width ratio, fy, cy by the height ratio (used both ways, so writing then reading is exact)."""
    sx, sy = width / intr.width, height / intr.height
    return Intrinsics(intr.fx * sx, intr.fy * sy, intr.cx * sx, intr.cy * sy, int(width), int(height))


def _write_json(path: Path, obj, *, exclusive: bool = False) -> None:
    """Write ``path`` whole (temporary file, then rename); ``exclusive``: only if no file is there yet
    (another writer's file is kept)."""
    text = json.dumps(obj, indent=1)
    if exclusive:
        try:
            with open(path, "x") as f:
                f.write(text)
        except FileExistsError:
            pass
        return
    tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.json")
    tmp.write_text(text)
    tmp.replace(path)


def _read_json(path: Path, what: str) -> dict:
    if not path.is_file():
        raise DatasetError(f"{path}: missing ({what})")
    try:
        meta = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DatasetError(f"{path}: not JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise DatasetError(f"{path}: {what} must be a JSON object, found {type(meta).__name__}")
    return meta


def write_view(view_dir, *, rgb, depth_m, depth_gt_m, transparent_mask, instance=None, radar=None,
               radar_png=None, radar_valid=None, radar_height=None, radar_planes=None, labels=None):
    """Write one D435 view (perspective) folder; depths in metres are stored as uint16 millimetres."""
    d = Path(view_dir)
    d.mkdir(parents=True, exist_ok=True)
    cam = CAMERAS["D435"]
    f_rgb, f_depth, f_gt, f_mask = cam.files
    _png(d / f_rgb, np.asarray(rgb, np.uint8))
    for name, depth in ((f_depth, depth_m), (f_gt, depth_gt_m)):
        _png(d / name, np.clip(np.round(np.asarray(depth) * cam.units_per_m), 0, 65535).astype(np.uint16))
    _png(d / f_mask, (np.asarray(transparent_mask) > 0).astype(np.uint8) * 255)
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


def _scene_metadata(split, views, scene_type, extra=None) -> dict:
    if scene_type not in SCENE_TYPES:
        raise ValueError(f"scene type must be one of {SCENE_TYPES}, not {scene_type!r}")
    meta = {"type": scene_type, "split": split, "D435_valid_perspective_list": [int(v) for v in views],
            "L515_valid_perspective_list": []}
    if extra:
        meta["fusegrasp"] = extra
    return meta


def write_scene_metadata(scene_dir, *, split, views, scene_type="cluttered", extra=None):
    """``sceneN/metadata.json`` as TransCG has it, D435 views only (written whole: temporary file, then rename)."""
    _write_json(Path(scene_dir, "metadata.json"), _scene_metadata(split, views, scene_type, extra))


def write_top_metadata(root, *, scenes_by_split: dict, views_per_scene: dict, intrinsics: Intrinsics, extra=None):
    """Top-level ``metadata.json`` and ``camera_intrinsics/`` (the D435 matrix at 1280 × 720, see
    :func:`_rescaled`; NaN for the L515, which our sets lack). TransCG's loader opens every scene from
    1 to ``total_scenes``, so a lower-numbered scene this folder lacks (skipped, or another shard's not yet
    written) gets a ``metadata.json`` with no views; the scene's own writer replaces it."""
    root = Path(root)
    (root / "camera_intrinsics").mkdir(parents=True, exist_ok=True)
    np.save(root / "camera_intrinsics" / CAMERAS["D435"].intrinsics_file,
            _rescaled(intrinsics, *INTRINSICS_SIZE).matrix)
    np.save(root / "camera_intrinsics" / CAMERAS["L515"].intrinsics_file, np.full((3, 3), np.nan))
    allsc = sorted(int(s) for v in scenes_by_split.values() for s in v)
    meta = {"total_scenes": max(allsc, default=0), "perspective_num": max(views_per_scene.values(), default=0),
            "train": sorted(scenes_by_split.get("train", [])), "test": sorted(scenes_by_split.get("test", []))}
    for split in ("train", "test"):
        meta[f"{split}_samples"] = int(sum(views_per_scene[s] for s in meta[split]))
    absent = _scene_metadata(next(iter(scenes_by_split), "train"), [], "cluttered",
                             {"absent": "not in this folder: skipped, or another shard's"})
    for sid in sorted(set(range(1, meta["total_scenes"] + 1)) - set(allsc)):
        (root / f"scene{sid}").mkdir(exist_ok=True)
        _write_json(root / f"scene{sid}" / "metadata.json", absent, exclusive=True)
    if extra:
        meta["fusegrasp"] = extra
    _write_json(root / "metadata.json", meta)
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


def read_view(view, intrinsics=None, *, size: tuple[int, int] | None = (320, 240), camera: str | None = None) -> dict:
    """Read one camera's images of a view folder (ours or real TransCG), centre-cropped to 4:3 and
    resized to ``size``.

    Parameters
    ----------
    view : a :class:`DatasetView` (from :func:`scan_dataset`) or a view folder's path
    intrinsics : :class:`Intrinsics` of the camera, or {camera: Intrinsics} as :func:`scan_dataset`
        returns them; taken for an image of their own size (TransCG's 1280 × 720) and scaled to the
        image's by TransCG's rule
    camera : ``'D435'`` or ``'L515'``; default the view's camera (a path: D435)

    Returns
    -------
    dict: ``rgb`` (H, W, 3) uint8, ``depth``/``depth_gt`` (H, W) float32 m (0 = none), ``mask`` (H, W)
    bool (transparent), ``intrinsics`` (Intrinsics of the returned images, or None), ``camera``, and when
    present ``instance``, ``radar`` (complex64, 120 × 160), ``radar_valid``, ``radar_height`` (float32, m,
    NaN = none), ``labels``.

    Raises
    ------
    DatasetError
        Missing file, unreadable PNG, wrong PNG type or image sizes that disagree; the message names
        the file.
    """
    camera = camera or getattr(view, "camera", "D435")
    if camera not in CAMERAS:
        raise DatasetError(f"{view}: unknown camera {camera!r}; TransCG has {', '.join(CAMERAS)}")
    cam = CAMERAS[camera]
    if isinstance(intrinsics, dict):
        intrinsics = intrinsics.get(camera)
    d = Path(view)
    if not d.is_dir():
        raise DatasetError(f"{d}: view folder missing")
    f_rgb, f_depth, f_gt, f_mask = cam.files
    rgb = _open(d / f_rgb, ("RGB", "RGBA"), "8-bit colour")[..., :3]
    depth_what = f"16-bit depth in 1/{cam.units_per_m:.0f} m"
    dep = _open(d / f_depth, ("I;16", "I;16B", "I", "I;16L"), depth_what)
    gt = _open(d / f_gt, ("I;16", "I;16B", "I", "I;16L"), depth_what)
    mask = _open(d / f_mask, ("L", "1", "P", "I;16", "I"), "mask")
    H, W = rgb.shape[:2]
    for name, a in ((f_depth, dep), (f_gt, gt), (f_mask, mask)):
        if a.shape[:2] != (H, W):
            raise DatasetError(f"{d / name}: size {a.shape[1]}x{a.shape[0]} differs from {f_rgb} {W}x{H}")
    x0, y0, cw, ch = crop_to_aspect(W, H)
    sl = (slice(y0, y0 + ch), slice(x0, x0 + cw))
    intr = _rescaled(intrinsics, W, H).cropped(x0, y0, cw, ch) if intrinsics is not None else None
    out_size = size or (cw, ch)
    res = {
        "rgb": _resize(np.ascontiguousarray(rgb[sl]), out_size, False),
        "depth": _resize(np.ascontiguousarray(dep[sl]).astype(np.float32), out_size, True) / cam.units_per_m,
        "depth_gt": _resize(np.ascontiguousarray(gt[sl]).astype(np.float32), out_size, True) / cam.units_per_m,
        "mask": _resize((np.ascontiguousarray(mask[sl]) != 0).astype(np.uint8), out_size, True) > 0,
        "intrinsics": intr.scaled(*out_size) if intr is not None else None,
        "camera": camera,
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


def _ids(meta: dict, key: str, where: Path) -> list[int]:
    ids = meta.get(key, [])
    if not isinstance(ids, list) or not all(type(i) is int for i in ids):
        raise DatasetError(f"{where}: {key} must be a list of integers, found {str(ids)[:60]}")
    return ids


def _intrinsics_file(path: Path) -> Intrinsics:
    try:
        k = np.load(path)
    except Exception as exc:     # noqa: BLE001 - any decoder failure is a broken file
        raise DatasetError(f"{path}: unreadable ({exc})") from None
    if k.shape != (3, 3) or not np.issubdtype(k.dtype, np.number) or not np.isfinite(k).all() or k[0, 0] <= 0 or k[1, 1] <= 0:
        raise DatasetError(f"{path}: expected a finite 3 x 3 camera matrix with fx, fy > 0, found {k.dtype} {k.shape}")
    return Intrinsics.from_matrix(k, *INTRINSICS_SIZE)


def scan_dataset(root, split: str = "train") -> tuple[list[DatasetView], dict, list[str]]:
    """The views of ``split`` as TransCG's loader lists them (per scene of the split, its D435 views then
    its L515 views), the intrinsics of the cameras those views use ({camera: Intrinsics at 1280 × 720}),
    and the problems found (missing scene metadata, view files or intrinsics, with their paths).

    Raises
    ------
    DatasetError
        The top-level ``metadata.json`` is missing, not a JSON object or its ``split`` entry is not a list
        of scene numbers.
    """
    root = Path(root)
    meta = _read_json(root / "metadata.json", "top-level metadata")
    views, problems = [], []
    for sid in _ids(meta, split, root / "metadata.json"):
        sdir = root / f"scene{sid}"
        try:
            smeta = _read_json(sdir / "metadata.json", "scene metadata")
            lists = {name: _ids(smeta, f"{name}_valid_perspective_list", sdir / "metadata.json") for name in CAMERAS}
        except DatasetError as exc:
            problems.append(str(exc))
            continue
        for name, cam in CAMERAS.items():
            for v in lists[name]:
                vd = sdir / str(v)
                missing = [f for f in cam.files if not (vd / f).is_file()]
                if missing:
                    problems.append(f"{vd}: missing {', '.join(missing)} ({name})")
                    continue
                views.append(DatasetView(str(vd), name))
    intr = {}
    for name in dict.fromkeys(v.camera for v in views):
        kf = root / "camera_intrinsics" / CAMERAS[name].intrinsics_file
        if not kf.is_file():
            problems.append(f"{kf}: missing ({name} intrinsics for 1280 x 720)")
            continue
        try:
            intr[name] = _intrinsics_file(kf)
        except DatasetError as exc:
            problems.append(str(exc))
    return views, intr, problems


def load_sample(view, intrinsics=None, size=(320, 240)) -> dict:
    """Alias of :func:`read_view` for training code."""
    return read_view(view, intrinsics, size=size)
