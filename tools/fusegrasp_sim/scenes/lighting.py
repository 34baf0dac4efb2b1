"""The paper's four lighting scenes (Table V / §VII: strong sunlight, weak sunlight, indoor light,
no light) with the physical quantities the camera models need.

Groups: the first three form the paper's "normal" group, no light the "dim" group.

Quantities and sources:

* ``illuminance_lux`` on the table [U]: direct sun through a window ≈ 10 klux (outdoor sun
  30–100 klux), weak/overcast sun ≈ 2 klux, office lighting 300–500 lux (EN 12464-1's recommended
  task illuminance), "no light" ≈ 0.5 lux of stray light (standby LEDs, a window at night).
* ``ir_ambient`` (0–1): how much ambient near-infrared competes with the D435's 850 nm projector.
  Sunlight swamps the IR pattern, so the stereo matcher falls back on scene texture and IR images may
  saturate (docs/references.md, librealsense issue 2875); indoor LEDs emit almost no 850 nm; in the
  dark the projector alone makes depth work (docs/references.md; librealsense issue 10022).
* ``key_share``: share of the light that is directional (sun: hard, low; indoor: a ceiling panel,
  softer, from above), which sets shading contrast and glints on glass.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Lighting", "LIGHTING", "LIGHTING_NAMES"]


@dataclass(frozen=True)
class Lighting:
    """One lighting scene.

    Parameters
    ----------
    name : str
    group : str
        ``'normal'`` or ``'dim'`` (the paper's two groups).
    illuminance_lux : float
        Illuminance on the table [U].
    ir_ambient : float
        Ambient 850 nm level relative to the projector's contrast (0: none, 1: swamped).
    key_share : float
        Directional fraction of the light (the rest is diffuse ambient).
    key_elevation_deg : float
        Elevation of the key light above the table.
    colour : tuple
        Linear RGB of the light (white balance is applied by the camera model).
    """
    name: str
    group: str
    illuminance_lux: float
    ir_ambient: float
    key_share: float
    key_elevation_deg: float
    colour: tuple

    def key_direction(self, azimuth_rad: float) -> np.ndarray:
        """Unit vector from the table towards the key light, world frame."""
        e = np.deg2rad(self.key_elevation_deg)
        return np.array([np.cos(e) * np.cos(azimuth_rad), np.cos(e) * np.sin(azimuth_rad), np.sin(e)])


LIGHTING: dict[str, Lighting] = {
    "strong_sun": Lighting("strong_sun", "normal", 10000.0, 1.0, 0.85, 40.0, (1.0, 0.97, 0.90)),
    "weak_sun": Lighting("weak_sun", "normal", 2000.0, 0.35, 0.55, 30.0, (0.95, 0.97, 1.0)),
    "indoor": Lighting("indoor", "normal", 400.0, 0.02, 0.45, 75.0, (1.0, 0.88, 0.72)),
    "dark": Lighting("dark", "dim", 0.5, 0.0, 0.2, 60.0, (0.75, 0.85, 1.0)),
}
LIGHTING_NAMES = tuple(LIGHTING)
