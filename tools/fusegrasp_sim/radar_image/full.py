"""Full radar path: simulate the serpentine scan of a scene (``fusegrasp_sim.sim``), write the
session, form the image with the host pipeline (``fusegrasp.radar.imaging.image_session``) and
cancel the empty-table background scanned with the same rig (paper §III-A / appendix)."""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from fusegrasp.config import Config

__all__ = ["image_scan", "full_radar_image"]


def image_scan(cfg: Config, sim_scene, rng: np.random.Generator, *, errors=None, background_path=None,
               workers: int = 2, noise: bool = True, workdir=None, name: str = "scan", heights_m=None):
    """Scan ``sim_scene`` and image it at the table plane (with ``heights_m``: a z-stack's
    maximum-intensity projection and height map, ``fusegrasp.radar.imaging.image_from_aperture``).

    Parameters
    ----------
    cfg : Config
    sim_scene : fusegrasp_sim.sim.Scene
    rng : numpy.random.Generator
    errors : HardwareErrors, optional
        The rig's hardware errors (None: ideal channels; the radar–arm latency of its clocks is
        removed with its known value, as a calibration would).
    background_path : path, optional
        Session of the empty table with the same rig: subtracted as complex aperture data.

    Returns
    -------
    fusegrasp.radar.imaging.RadarImage (complex, table plane, the pipeline's 512 × 512 grid) and the
    session path.
    """
    from fusegrasp.radar.imaging import image_session
    from fusegrasp.session import open_session

    from ..sim import HardwareErrors, simulate_scan, write_session

    errors = errors if errors is not None else HardwareErrors()
    tmp = None
    if workdir is None:
        tmp = tempfile.TemporaryDirectory(prefix="fg_radar_")
        workdir = tmp.name
    path = Path(workdir) / f"{name}.mcap"
    res = simulate_scan(cfg, sim_scene, errors=errors, rng=rng, workers=workers, noise=noise)
    write_session(res, path)
    bg = open_session(background_path) if background_path else None
    imgs = image_session(open_session(path), background=bg, latency_s=errors.clocks.radar_arm_latency_s,
                         heights_m=heights_m)
    img = imgs.final
    if tmp is not None:
        tmp.cleanup()
    return img, path


def full_radar_image(scene, cfg: Config, rng: np.random.Generator, *, background_path=None, errors=None,
                     workers: int = 2, workdir=None):
    """Full-path radar image of a :class:`~fusegrasp_sim.scenes.TabletopScene` (with its table)."""
    img, _ = image_scan(cfg, scene.to_radar_scene(table=True), rng, errors=errors, background_path=background_path,
                        workers=workers, workdir=workdir)
    return img
