"""Measurements on radar images of known objects (paper Sec. V-A-1), for tests, the demo and benchmarks."""
from __future__ import annotations

import numpy as np

from fusegrasp.config import Derived
from fusegrasp.radar.metrics import outer_diameter

#: -6 dB width of the point-spread function in units of λ z0 / (2 L) (uniform aperture, sinc mainlobe)
PSF_6DB_FACTOR = 1.207


def bowl_diameter_m(img, centre_xy_m, radius_m: float, d: Derived, *, threshold_db: float = -6.0,
                    margin_m: float = 0.025) -> float:
    """Outer diameter along the scan direction of a round object at a known centre.

    The image's -6 dB extent, less the point-spread function's -6 dB width along x (the blur each edge
    adds: ``1.207 λ z0 / (2 L_x)``), inside a box of the object's radius plus ``margin_m``.
    """
    cx, cy = centre_xy_m
    r = radius_m + margin_m
    raw = outer_diameter(img.image, img.x_m, img.y_m, threshold_db=threshold_db, roi=(cx - r, cx + r, cy - r, cy + r))
    psf = PSF_6DB_FACTOR * d.wavelength_m * img.z0_m / (2 * d.aperture_size_m[0])
    return float(raw - psf)
