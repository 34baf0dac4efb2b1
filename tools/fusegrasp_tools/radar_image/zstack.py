"""The radar's height channel: a z-stack of images focused at planes above the table, and per camera
pixel the height of the strongest return above the table (``fusegrasp.radar.imaging.top_height_map``).

Why: the table-plane image says where transparent objects stand, not how tall they are, and height
is what the camera-only depth models lack (docs/depth-model.md, "Where the limit is"). The fast path
forms each plane with its own PSF bank (``make_psf_bank(focus_m=...)``: the table-plane geometry with
the aperture ``z0 − f`` above the image plane); the full path takes the host pipeline's z-stack.
Each plane is resampled into the camera view through *its own* plane's homography, so a top at height
h lands on the pixel where the camera sees it.

Noise of the fast stack is drawn independently per plane at the bank's level (the full path's planes
share one noise draw; a simplification).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from fusegrasp.config import Config
from fusegrasp.infer.preprocess import RADAR_PLANES_M
from fusegrasp.radar.imaging import top_height_map

from .fast import PSFBank, fast_radar_image, make_psf_bank, reflectivity_points
from .view import to_camera_view

__all__ = ["HEIGHT_PLANES_M", "TOP_FLOOR_DB", "focus_banks", "fast_stack", "camera_plane_stack", "camera_top_map"]

#: focus planes above the table (m) of the height channel and the ``radar_planes`` input; the table
#: plane (0) is the stored image
HEIGHT_PLANES_M = RADAR_PLANES_M
#: heights (m above the table) each focus-plane bank tabulates its PSFs at
BANK_HEIGHTS_M = np.arange(0.0, 0.1601, 0.01)
#: a top must lie within this many dB of the radar's full scale to count: the span of the magnitude
#: channel (``fusegrasp.infer.preprocess.RADAR_DB_RANGE``). Why not a few noise std: the table's own
#: texture and the sidelobes of its strong returns stand far above the noise (a 4-σ floor gave tops on
#: 37 % of the test views' non-transparent pixels; −60 dB, after smoothing, 10 %, with 65 % of the
#: transparent ones kept: ``scripts/radar_height_channel.py stats``), and a floor tied to the full
#: scale means the same on the rig
TOP_FLOOR_DB = -60.0


def focus_banks(cfg: Config, cache_dir, planes_m=HEIGHT_PLANES_M, *, workers: int = 2, heights_m=BANK_HEIGHTS_M,
                half: int = 64, progress=None) -> list[PSFBank]:
    """One PSF bank per focus plane, loaded from ``cache_dir/psf_bank_f<plane>.npz`` or made there
    (≈ 2.3 min a plane on 2 cores; written atomically, so an interrupted run leaves no half file)."""
    cache = Path(cache_dir)
    cache.mkdir(parents=True, exist_ok=True)
    banks = []
    for f in planes_m:
        path = cache / f"psf_bank_f{f:.3f}.npz"
        if path.is_file():
            bank = PSFBank.load(path)
            if abs(bank.focus_m - f) > 1e-9:
                raise ValueError(f"{path}: a bank focused at {bank.focus_m} m, not {f} m")
        else:
            if progress:
                progress(f"PSF bank for the plane {f * 100:g} cm above the table → {path}")
            bank = make_psf_bank(cfg, heights_m, np.random.default_rng(7), workers=workers, half=half, focus_m=f)
            tmp = cache / f"psf_bank_f{f:.3f}.tmp.npz"
            bank.save(tmp)
            tmp.replace(path)
        banks.append(bank)
    return banks


def fast_stack(scene, cfg: Config, banks: list[PSFBank], rng: np.random.Generator, points=None) -> list:
    """Fast-path images of a :class:`~fusegrasp_tools.scenes.TabletopScene` at the banks' planes:
    a list of (complex image, x_m, y_m, plane height m). ``points``: the scene's
    ``reflectivity_points`` (with the table) if the caller has them already."""
    pos, amp, lobes = points if points is not None else reflectivity_points(scene.to_radar_scene(table=True), cfg)
    return [(fast_radar_image(pos, amp, b, rng, lobes=lobes), b.x_m, b.y_m, b.focus_m) for b in banks]


def camera_plane_stack(planes: list, intr, pose) -> tuple[np.ndarray, np.ndarray]:
    """The focus planes in the camera view ``intr`` / ``pose``: (P, H, W) float32 magnitudes (0 where a
    plane does not cover the pixel) and their heights above the table (P,), each plane resampled
    through its own plane's homography.

    Parameters
    ----------
    planes : list of (image, x_m, y_m, height m) on the table's world grid, ascending heights > 0
    """
    views, hs = [], []
    for img, x_m, y_m, z in planes:
        v, valid = to_camera_view(np.asarray(img, np.complex64), x_m, y_m, intr, pose, z_plane_m=z)
        views.append(np.where(valid, np.abs(v), 0.0).astype(np.float32))
        hs.append(float(z))
    if not hs or hs[0] <= 0 or np.any(np.diff(hs) <= 0):
        raise ValueError(f"plane heights must be > 0 and ascend from the table: {hs}")
    return np.stack(views), np.array(hs, np.float32)


def camera_top_map(table_view: np.ndarray, planes: list, intr, pose, *, full_scale: float,
                   floor_db: float = TOP_FLOOR_DB, stack=None) -> np.ndarray:
    """Top height above the table (m, NaN = none) per pixel of the camera view ``intr`` / ``pose``.

    Parameters
    ----------
    table_view : (H, W) complex or magnitude, the table-plane image already in the camera view
    planes : list of (image, x_m, y_m, height m) on the table's world grid, ascending heights > 0
    full_scale : the radar image's full scale (``labels1.json`` ``radar.full_scale``)
    floor_db : tops weaker than this, relative to ``full_scale``, do not count
    stack : ``camera_plane_stack(planes, intr, pose)`` if the caller has it already
    """
    mags, hs = stack if stack is not None else camera_plane_stack(planes, intr, pose)
    floor = float(full_scale) * 10 ** (floor_db / 20)
    return top_height_map(np.concatenate([np.abs(table_view)[None], mags]), np.concatenate([[0.0], hs]),
                          min_magnitude=floor).astype(np.float32)
