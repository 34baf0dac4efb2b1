"""Measurements on radar images of known objects (paper Sec. V-A-1), for tests, the demo and benchmarks."""
from __future__ import annotations

import numpy as np


def ring_diameter_m(img, centre_xy_m, *, search_radius_m: float, margin_db: float = 4.0,
                    bin_m: float = 0.002, sector_deg: float = 30.0) -> float:
    """Outer diameter along the scan direction (x) of a round, open vessel (a bowl, a cup).

    Seen from above, a vessel's flat base images as a bright disc and its near-vertical rim as a
    ring around it (the wall's top edge). The profile is the mean image amplitude against radius from
    the centre, in the sectors ±``sector_deg`` about the x axis, in ``bin_m`` rings. The rim is the
    outermost local maximum in the outer half of the search radius that comes within ``margin_db`` of
    the strongest maximum there (fainter ones further out are the ring's sidelobes and clutter),
    refined by a parabola; the diameter is twice its radius. Give ``search_radius_m`` generously
    (nominal radius + 2.5 cm): the estimate can be anywhere in [search/2, search].

    Raises ValueError when no maximum lies in the outer half of the search radius.
    """
    a = np.abs(img.image)
    X, Y = np.meshgrid(img.x_m, img.y_m)
    cx, cy = centre_xy_m
    r = np.hypot(X - cx, Y - cy)
    ang = np.arctan2(Y - cy, X - cx)
    sector = np.abs(np.sin(ang)) <= np.sin(np.radians(sector_deg))
    edges = np.arange(0.0, search_radius_m + 2 * bin_m, bin_m)
    sel = sector & (r < edges[-1])
    idx = np.digitize(r[sel], edges) - 1
    sums = np.bincount(idx, weights=a[sel], minlength=len(edges))[: len(edges) - 1]
    counts = np.bincount(idx, minlength=len(edges))[: len(edges) - 1]
    prof = sums / np.maximum(counts, 1)
    centres = edges[:-1] + bin_m / 2
    if not np.any(prof > 0):
        raise ValueError(f"no signal within {search_radius_m} m of {centre_xy_m}")
    db = 20 * np.log10(np.maximum(prof, 1e-30) / prof.max())
    peaks = [i for i in range(1, len(prof) - 1)
             if prof[i] >= prof[i - 1] and prof[i] > prof[i + 1] and search_radius_m / 2 <= centres[i] <= search_radius_m]
    if not peaks:
        raise ValueError(f"no rim found between {search_radius_m / 2:.3f} and {search_radius_m:.3f} m of {centre_xy_m}")
    top = max(db[i] for i in peaks)
    i = [j for j in peaks if db[j] >= top - margin_db][-1]
    y0, y1, y2 = db[i - 1], db[i], db[i + 1]
    den = y0 - 2 * y1 + y2
    frac = 0.5 * (y0 - y2) / den if den < 0 else 0.0
    return float(2 * (centres[i] + np.clip(frac, -0.5, 0.5) * bin_m))
