"""Measurements on radar images of known objects (paper Sec. V-A-1), for tests, the demo and benchmarks."""
from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from fusegrasp.config import Derived
from fusegrasp.radar.metrics import outer_diameter


def psf_width_factor(level_db: float) -> float:
    """Full width of the sinc mainlobe at ``level_db`` (amplitude) in units of λ z0 / (2 L)."""
    target = 10 ** (level_db / 20)
    u = brentq(lambda v: np.sinc(v) - target, 1e-6, 1.0)
    return 2 * u


def bowl_diameter_m(img, centre_xy_m, radius_m: float, d: Derived, *, threshold_db: float = -10.0,
                    margin_m: float = 0.02, strip_m: float = 0.01) -> float:
    """Outer diameter along the scan direction (x) of a round object at a known centre.

    The extent at ``threshold_db`` below the object's peak of the image's profile through the centre
    (a strip ±``strip_m`` in y, ±(radius + ``margin_m``) in x), less the point-spread function's width
    at that level along x (the blur each edge adds). A bowl's flat base images brighter than its
    near-vertical rim, hence the default -10 dB rather than -6 dB.
    """
    cx, cy = centre_xy_m
    r = radius_m + margin_m
    raw = outer_diameter(img.image, img.x_m, img.y_m, threshold_db=threshold_db,
                         roi=(cx - r, cx + r, cy - strip_m, cy + strip_m))
    psf = psf_width_factor(threshold_db) * d.wavelength_m * img.z0_m / (2 * d.aperture_size_m[0])
    return float(raw - psf)
