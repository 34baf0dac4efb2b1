"""The radar image's full scale, measured on the rig from a reflector of known radar cross-section.

The depth networks take the radar in dB below a fixed full scale (``fusegrasp.infer.radar_inputs``'s
``full_scale``). The training sets define it: a 0.01 m² point reflector on the table plane at the
aperture centre reads −6 dB in the table-plane image. A real rig's front-end gain differs from the
simulator's, so the rig's full scale has to be measured. This module does it from the calibration
scan (``fusegrasp calibrate --reflector-rcs``): image the calibrated scan at the reflector's own
height, read its peak, and scale it to the definition's reflector and place.

The reflector usually stands above the table (on a stand over an absorber, so the table's echo does not
swamp it), and off-centre by a little. A point's focused peak is the coherent sum of its echoes over the
aperture, each of amplitude ∝ √σ / (R_t R_r) (radar equation in amplitude; antenna pattern left out),
so the peak at another place follows from the ratio of Σ 1/R² over the aperture positions
(:func:`aperture_gain`). Checked against the scene simulator (its antennas have a cos^1.25 pattern):
the predicted ratio between a reflector 5 cm and 0 cm above the table is 1.296, the imaged one 1.274
(0.15 dB); at 10 cm 1.745 against 1.670 (0.4 dB).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..config import Config, derive

log = logging.getLogger(__name__)

#: The full-scale definition the training sets use (tools/fusegrasp_tools/radar_image/fast.py).
REFERENCE_RCS_M2 = 1e-2
REFERENCE_DB = -6.0
#: How far above the table the reflector may stand: the geometric correction is checked to 0.4 dB at 10 cm.
MAX_REFLECTOR_HEIGHT_M = 0.1


@dataclass(frozen=True)
class FullScaleMeasurement:
    full_scale: float          # linear image magnitude that maps to 0 dB
    peak: float                # the reflector's imaged peak (calibrated image, its own height)
    correction_db: float       # 20 log10 of the aperture-gain ratio: reflector's place → the definition's
    rcs_m2: float
    target_m: tuple

    def to_dict(self) -> dict:
        return {"full_scale": self.full_scale, "peak": self.peak, "correction_db": self.correction_db,
                "rcs_m2": self.rcs_m2, "target_m": list(self.target_m),
                "definition": f"a {REFERENCE_RCS_M2} m2 reflector on the table at the aperture centre reads "
                              f"{REFERENCE_DB:+.0f} dB"}


def aperture_gain(cfg: Config, point_m) -> float:
    """Σ over the synthetic aperture's positions of 1 / R² to ``point_m`` (world metres, table at z = 0):
    proportional to a point reflector's focused peak."""
    d = derive(cfg)
    x, y = np.meshgrid(d.aperture_x_m, d.aperture_y_m)
    p = np.asarray(point_m, float)
    r2 = (x - p[0]) ** 2 + (y - p[1]) ** 2 + (cfg.scan.z0_m - p[2]) ** 2
    return float(np.sum(1.0 / r2))


def full_scale_from_peak(cfg: Config, peak: float, target_m, rcs_m2: float) -> FullScaleMeasurement:
    """The full scale that makes a ``REFERENCE_RCS_M2`` reflector at the aperture centre on the table
    read ``REFERENCE_DB``, given a reflector of ``rcs_m2`` at ``target_m`` that imaged to ``peak``."""
    if not (np.isfinite(rcs_m2) and rcs_m2 > 0):
        raise ValueError(f"reflector RCS must be > 0 m², got {rcs_m2}")
    if not (np.isfinite(peak) and peak > 0):
        raise ValueError(f"the reflector's imaged peak must be > 0, got {peak}: is the reflector in the scan?")
    t = np.asarray(target_m, float).ravel()
    if t.size != 3 or not np.all(np.isfinite(t)):
        raise ValueError(f"reflector position must be 3 finite values (m), got {target_m}")
    d = derive(cfg)
    (lx, ly), (cx, cy) = d.aperture_size_m, cfg.scan.centre_xy_m
    if abs(t[0] - cx) > lx / 2 or abs(t[1] - cy) > ly / 2:
        raise ValueError(f"the reflector at ({t[0]:.3f}, {t[1]:.3f}) m is outside the aperture's footprint "
                         f"(x {cx - lx / 2:.3f}…{cx + lx / 2:.3f}, y {cy - ly / 2:.3f}…{cy + ly / 2:.3f} m): "
                         "put it under the scan")
    if not 0 <= t[2] <= MAX_REFLECTOR_HEIGHT_M:
        raise ValueError(f"the reflector is {t[2] * 1e3:.0f} mm above the table; the full-scale correction holds "
                         f"for 0…{MAX_REFLECTOR_HEIGHT_M * 1e3:.0f} mm")
    ratio = aperture_gain(cfg, (cx, cy, 0.0)) / aperture_gain(cfg, t)
    ref_peak = peak * np.sqrt(REFERENCE_RCS_M2 / rcs_m2) * ratio
    fs = float(ref_peak / 10 ** (REFERENCE_DB / 20))
    return FullScaleMeasurement(fs, float(peak), float(20 * np.log10(ratio)), float(rcs_m2), tuple(map(float, t)))


def measure_full_scale(session, calibration, *, rcs_m2: float, target_m=None, background=None,
                       latency_s: float | None = None, window_m: float = 0.02) -> FullScaleMeasurement:
    """Full scale from a calibration scan: the calibrated (and, with ``background``, table-cancelled) image
    at the reflector's height, its peak within ``window_m`` of the reflector (``target_m``: default the
    calibration's triangulated target)."""
    from .imaging import image_session

    t = np.asarray(calibration.target_m if target_m is None else target_m, float)
    imgs = image_session(session, calibration=calibration, background=background, latency_s=latency_s,
                         heights_m=[float(t[2])])
    img = imgs.final
    sx = np.abs(img.x_m - t[0]) <= window_m
    sy = np.abs(img.y_m - t[1]) <= window_m
    if not sx.any() or not sy.any():
        raise ValueError(f"the reflector at ({t[0]:.3f}, {t[1]:.3f}) m is outside the radar image")
    peak = float(np.abs(img.stack[0][np.ix_(sy, sx)]).max())
    m = full_scale_from_peak(session.config, peak, t, rcs_m2)
    log.info("full scale %.4g (reflector %.3g m², peak %.4g, place correction %+.2f dB)", m.full_scale, rcs_m2,
             peak, m.correction_db)
    return m
