"""The radar's height channel: a z-stack of images focused at planes above the table, and per camera
pixel the height of the strongest return above the table (``fusegrasp.radar.imaging.top_height_map``).

Why: the table-plane image says where transparent objects stand, not how tall they are, and height
is what the camera-only depth models lack (docs/depth-model.md, "Tried and not shipped": the oracle
radar inputs). The fast path forms each plane with its own PSF bank (``make_psf_bank(focus_m=...)``:
the table-plane geometry with the aperture ``z0 − f`` above the image plane); the full path takes the
host pipeline's z-stack.
Each plane is resampled into the camera view through *its own* plane's homography, so a top at height
h lands on the pixel where the camera sees it.

Noise of the fast stack is drawn independently per plane at the bank's level (the full path's planes
share one noise draw; a simplification).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from fusegrasp.config import Config
from fusegrasp.infer import radar_view
from fusegrasp.infer.preprocess import RADAR_PLANES_M

from .fast import PSFBank, fast_radar_image, make_psf_bank, reflectivity_points

__all__ = ["TOP_FLOOR_DB", "focus_banks", "fast_stack", "camera_plane_stack", "camera_top_map"]

#: heights (m above the table) each focus-plane bank tabulates its PSFs at
BANK_HEIGHTS_M = np.arange(0.0, 0.1601, 0.01)
#: the −60 dB floor of a top (why: ``fusegrasp.infer.radar_view.TOP_FLOOR_DB``)
TOP_FLOOR_DB = radar_view.TOP_FLOOR_DB


def focus_banks(cfg: Config, cache_dir, planes_m=RADAR_PLANES_M, *, workers: int = 2, heights_m=BANK_HEIGHTS_M,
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
            tmp = cache / f"psf_bank_f{f:.3f}.{os.getpid()}.tmp.npz"    # one per process: shards may share the cache
            bank.save(tmp)
            tmp.replace(path)
        banks.append(bank)
    return banks


def fast_stack(scene, cfg: Config, banks: list[PSFBank], rng: np.random.Generator, points=None) -> list:
    """Fast-path images of a :class:`~fusegrasp_sim.scenes.TabletopScene` at the banks' planes:
    a list of (complex image, x_m, y_m, plane height m). ``points``: the scene's
    ``reflectivity_points`` (with the table) if the caller has them already."""
    pos, amp, lobes = points if points is not None else reflectivity_points(scene.to_radar_scene(table=True), cfg)
    return [(fast_radar_image(pos, amp, b, rng, lobes=lobes), b.x_m, b.y_m, b.focus_m) for b in banks]


def camera_plane_stack(planes: list, intr, pose) -> tuple[np.ndarray, np.ndarray]:
    """The focus planes in the camera view ``intr`` / ``pose``: (P, H, W) float32 magnitudes (0 where a
    plane does not cover the pixel) and their heights above the table (P,), each plane resampled
    through its own plane's homography (``fusegrasp.infer.radar_view.camera_plane_stack``).

    Parameters
    ----------
    planes : list of (image, x_m, y_m, height m) on the table's world grid, ascending heights > 0
    """
    if not planes:
        raise ValueError("plane heights must be > 0 and ascend from the table: no planes")
    _, x_m, y_m, _ = planes[0]
    if any(not (np.array_equal(p[1], x_m) and np.array_equal(p[2], y_m)) for p in planes):
        raise ValueError("the focus planes must share one world grid")
    return radar_view.camera_plane_stack([np.asarray(p[0], np.complex64) for p in planes], [p[3] for p in planes],
                                         x_m, y_m, intr.matrix, (intr.width, intr.height), pose.R_wc, pose.position_m)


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
    return radar_view.camera_top_map(table_view, mags, hs, full_scale=full_scale, floor_db=floor_db)
