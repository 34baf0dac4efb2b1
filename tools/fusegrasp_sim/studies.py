"""Imaging studies over many simulated scans, shared by the tests and the study scripts."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from fusegrasp.figures import save_image_grid
from fusegrasp.radar.imaging import image_session
from fusegrasp.session import Session, open_session

from .measure import ring_diameter_m
from .scenarios import GLASS_BOWL, PLASTIC_BOWL, Rig, bowls_scene, random_bowl_placement


def bowl_diameter_errors(rig: Rig, calibration, empty: Session, placements: int, rng: np.random.Generator,
                         work_dir: Path, *, example_png: Path | None = None, progress=None) -> dict[str, list]:
    """Signed diameter errors (m) of the two demo bowls over random placements, calibrated and not.

    Each placement is one simulated two-bowl scan, imaged with the empty table subtracted, once with
    ``calibration`` (channel gains/delays and the radar–arm latency) and once without either. A bowl
    whose rim is not found counts as NaN.
    """
    errs = {f"{b}, {c}": [] for c in ("calibrated", "uncalibrated") for b in ("plastic", "glass")}
    steps = progress(range(placements)) if progress else range(placements)
    for i in steps:
        p_xy, g_xy = random_bowl_placement(rng, rig.cfg)
        s = open_session(rig.scan(bowls_scene(p_xy, g_xy), Path(work_dir) / "bowls.mcap", 200 + i, workers=2))
        imgs = {"calibrated": image_session(s, calibration=calibration, background=empty).cancelled,
                "uncalibrated": image_session(s, background=empty, latency_s=0.0).cancelled}
        for tag, img in imgs.items():
            for name, xy, spec in (("plastic", p_xy, PLASTIC_BOWL), ("glass", g_xy, GLASS_BOWL)):
                try:
                    dia = ring_diameter_m(img, xy, search_radius_m=spec["radius_m"] + 0.025)
                    errs[f"{name}, {tag}"].append(dia - 2 * spec["radius_m"])
                except ValueError:
                    errs[f"{name}, {tag}"].append(float("nan"))
        if i == 0 and example_png is not None:
            save_image_grid([imgs["uncalibrated"], imgs["calibrated"]], ["uncalibrated", "calibrated"], example_png,
                            extent_m=(-0.2, 0.2, -0.2, 0.2), suptitle="PP 12 cm and glass 10 cm bowls, empty table subtracted")
    return errs


def median_abs(errors: list) -> float:
    """Median |error| with a missing measurement counted as infinitely wrong."""
    e = np.abs(np.asarray(errors, float))
    return float(np.median(np.where(np.isfinite(e), e, np.inf)))
