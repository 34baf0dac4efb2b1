"""The radar image's full scale, measured on the rig from a reflector of known radar cross-section.

The depth networks take the radar in dB below a fixed full scale (``fusegrasp.infer.radar_inputs``'s
``full_scale``). The training sets define it: a 0.01 m² point reflector on the table plane at the
aperture centre has an image peak of half the full scale (−6.02 dB) in the table-plane image
(``fusegrasp_sim.radar_image.fast.radar_full_scale``). A real rig's front-end gain differs from the
simulator's, so the rig's full scale has to be measured. This module does it from the calibration
scan (``fusegrasp calibrate --reflector-rcs``/``--reflector-edge``): image the calibrated scan at the
reflector's own height, read its peak (refined between pixels), and scale it to the definition's
reflector and place.

The reflector usually stands above the table (on a stand over an absorber, so the table's echo does not
swamp it) and a little off-centre. Each aperture position sees a point with amplitude ∝ √σ / R²
(radar equation in amplitude; antenna pattern left out) and the RMA weights it by z′² / R² (its
stationary-phase scale, :mod:`.sar`, z′ the image plane's depth below the aperture), so a focused peak
is ∝ √σ · Σ z′² / R⁴ over the aperture positions (:func:`aperture_gain`). Against the simulator (its
antennas have a cos^1.25 pattern) the predicted ratio between a reflector 5 cm and 0 cm above the table
is within 0.1 dB of the imaged one, at 10 cm within 0.25 dB (``tools/tests/test_imaging_scan.py``).

The full scale holds for scans with the calibration scan's raster, profile and gate (the image level
scales with the number of aperture positions and samples); the measurement stores them and
:func:`full_scale_for` refuses a configuration that differs.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..config import Config, derive

log = logging.getLogger(__name__)

#: The full-scale definition the training sets use: a 0.01 m² point's peak is half the full scale.
REFERENCE_RCS_M2 = 1e-2
REFERENCE_DB = 20 * np.log10(0.5)
#: Where the reflector may stand: the place correction is checked to 0.25 dB at 10 cm; a reflector on
#: the table may triangulate a few mm below it.
HEIGHT_RANGE_M = (-0.005, 0.1)
#: Plausible RCS of a calibration reflector (m²): catches a value given in cm² or mm².
RCS_RANGE_M2 = (1e-5, 10.0)


def reflector_rcs(edge_m: float, cfg: Config) -> float:
    """Peak RCS (m²) of a triangular trihedral corner reflector of inner edge ``edge_m`` (the edges that
    meet at the corner) at the band centre: σ = 4π a⁴ / (3 λ²) (Knott, *Radar Cross Section*, 2nd ed.,
    Table 6.1). Valid in its far field, 2 D² / λ with D ≈ a√2 the aperture: a 1.5 cm edge (≈ 0.01 m²)
    is in it from ≈ 0.19 m, a 3 cm edge only from ≈ 0.74 m."""
    if not (np.isfinite(edge_m) and 0.002 <= edge_m <= 0.2):
        raise ValueError(f"reflector edge {edge_m} m: expected 0.002…0.2 m (the inner edge, in metres)")
    lam = derive(cfg).wavelength_m
    return float(4 * np.pi * edge_m ** 4 / (3 * lam ** 2))


def check_rcs(rcs_m2) -> float:
    lo, hi = RCS_RANGE_M2
    if rcs_m2 is None or not (np.isfinite(rcs_m2) and lo <= rcs_m2 <= hi):
        raise ValueError(f"reflector RCS {rcs_m2} m² is outside {lo:g}…{hi:g} m² (a calibration reflector; "
                         "give it in m²)")
    return float(rcs_m2)


def raster_fingerprint(cfg: Config) -> dict:
    """What the image level depends on besides the target: raster, profile and gate."""
    p, s, g = cfg.profile, cfg.scan, cfg.gate
    return {"nx": s.nx, "passes": s.passes, "dx_m": s.dx_m, "z0_m": s.z0_m, "first_bin": g.first_bin,
            "num_bins": g.num_bins, "num_adc_samples": p.num_adc_samples, "rx_gain_db": p.rx_gain_db,
            "freq_slope_mhz_per_us": p.freq_slope_mhz_per_us, "start_freq_ghz": p.start_freq_ghz,
            "tx_channel_en": cfg.chirp.tx_channel_en}


@dataclass(frozen=True)
class FullScaleMeasurement:
    full_scale: float          # linear image magnitude that maps to 0 dB
    peak: float                # the reflector's imaged peak (calibrated image, its own height, refined)
    correction_db: float       # 20 log10 of the aperture-gain ratio: reflector's place → the definition's
    rcs_m2: float
    target_m: tuple
    raster: dict

    def to_dict(self) -> dict:
        return {"full_scale": self.full_scale, "peak": self.peak, "correction_db": self.correction_db,
                "rcs_m2": self.rcs_m2, "target_m": list(self.target_m), "raster": dict(self.raster),
                "definition": f"a {REFERENCE_RCS_M2} m2 point on the table at the aperture centre peaks at "
                              "half the full scale"}


def aperture_gain(cfg: Config, point_m) -> float:
    """Σ over the synthetic aperture's positions of z′² / R⁴ to ``point_m`` (world metres, table at z = 0;
    z′ the point's depth below the aperture): proportional to a point reflector's focused RMA peak."""
    d = derive(cfg)
    x, y = np.meshgrid(d.aperture_x_m, d.aperture_y_m)
    p = np.asarray(point_m, float)
    dz2 = (cfg.scan.z0_m - p[2]) ** 2
    r2 = (x - p[0]) ** 2 + (y - p[1]) ** 2 + dz2
    return float(np.sum(dz2 / r2 ** 2))


def check_reflector_place(cfg: Config, target_m) -> np.ndarray:
    """The reflector must stand under the aperture and within :data:`HEIGHT_RANGE_M` of the table."""
    t = np.asarray(target_m, float).ravel()
    if t.size != 3 or not np.all(np.isfinite(t)):
        raise ValueError(f"reflector position must be 3 finite values (m), got {target_m}")
    d = derive(cfg)
    (lx, ly), (cx, cy) = d.aperture_size_m, cfg.scan.centre_xy_m
    if abs(t[0] - cx) > lx / 2 or abs(t[1] - cy) > ly / 2:
        raise ValueError(f"the reflector at ({t[0]:.3f}, {t[1]:.3f}) m is outside the aperture's footprint "
                         f"(x {cx - lx / 2:.3f}…{cx + lx / 2:.3f}, y {cy - ly / 2:.3f}…{cy + ly / 2:.3f} m): "
                         "put it under the scan")
    lo, hi = HEIGHT_RANGE_M
    if not lo <= t[2] <= hi:
        raise ValueError(f"the reflector is {t[2] * 1e3:.1f} mm above the table; the full-scale correction holds "
                         f"for {lo * 1e3:.0f}…{hi * 1e3:.0f} mm")
    return t


def full_scale_from_peak(cfg: Config, peak: float, target_m, rcs_m2: float) -> FullScaleMeasurement:
    """The full scale at which a ``REFERENCE_RCS_M2`` point at the aperture centre on the table peaks at
    ``REFERENCE_DB``, given a reflector of ``rcs_m2`` at ``target_m`` that imaged to ``peak``."""
    rcs_m2 = check_rcs(rcs_m2)
    if not (np.isfinite(peak) and peak > 0):
        raise ValueError(f"the reflector's imaged peak must be > 0, got {peak}: is the reflector in the scan?")
    t = check_reflector_place(cfg, target_m)
    cx, cy = cfg.scan.centre_xy_m
    ratio = aperture_gain(cfg, (cx, cy, 0.0)) / aperture_gain(cfg, t)
    ref_peak = peak * np.sqrt(REFERENCE_RCS_M2 / rcs_m2) * ratio
    fs = float(ref_peak / 10 ** (REFERENCE_DB / 20))
    return FullScaleMeasurement(fs, float(peak), float(20 * np.log10(ratio)), rcs_m2, tuple(map(float, t)),
                                raster_fingerprint(cfg))


def refined_peak(magnitude: np.ndarray) -> float:
    """Peak of a sampled mainlobe between pixels: a parabola through the log-magnitudes of the maximum and
    its neighbours along each axis (a Gaussian fit, separable lobe), so the value barely depends on where
    the point falls on the grid (a sinc lobe three pixels to its first null, half a pixel off in x and y:
    +0.08 dB, against −0.6 dB for the nearest pixel alone)."""
    a = np.log(np.maximum(np.asarray(magnitude, float), 1e-300))
    j, i = np.unravel_index(int(np.argmax(a)), a.shape)
    p0 = a[j, i]

    def axis_peak(m1, p1):
        den = m1 - 2 * p0 + p1
        if den >= 0:                       # not a maximum (flat): no refinement
            return p0
        return p0 - 0.125 * (m1 - p1) ** 2 / den

    px = axis_peak(a[j, i - 1], a[j, i + 1]) if 0 < i < a.shape[1] - 1 else p0
    py = axis_peak(a[j - 1, i], a[j + 1, i]) if 0 < j < a.shape[0] - 1 else p0
    return float(np.exp(px + py - p0))


def measure_full_scale(session, calibration, *, rcs_m2: float, target_m=None, background=None,
                       latency_s: float | None = None, window_m: float = 0.02) -> FullScaleMeasurement:
    """Full scale from a calibration scan: the calibrated (and, with ``background``, table-cancelled) image
    at the reflector's height, its peak within ``window_m`` of the reflector (``target_m``: default the
    calibration's triangulated target). Refuses saturated frames (they read low)."""
    from ..sync.streams import radar_frames_from_session
    from .imaging import image_session

    rcs_m2 = check_rcs(rcs_m2)
    t = check_reflector_place(session.config, calibration.target_m if target_m is None else target_m)
    sat = int(np.count_nonzero(radar_frames_from_session(session).saturation_mask))
    if sat:
        raise ValueError(f"{sat} frames of {session.path} report ADC saturation: the reflector's peak would read "
                         "low; lower profileCfg rxGain or use a smaller reflector")
    imgs = image_session(session, calibration=calibration, background=background, latency_s=latency_s,
                         heights_m=[float(t[2])], final_only=True)
    img = imgs.final
    sx = np.abs(img.x_m - t[0]) <= window_m
    sy = np.abs(img.y_m - t[1]) <= window_m
    if not sx.any() or not sy.any():
        raise ValueError(f"the reflector at ({t[0]:.3f}, {t[1]:.3f}) m is outside the radar image")
    peak = refined_peak(np.abs(img.stack[0][np.ix_(sy, sx)]))
    m = full_scale_from_peak(session.config, peak, t, rcs_m2)
    log.info("full scale %.4g (reflector %.3g m², peak %.4g, place correction %+.2f dB)", m.full_scale, rcs_m2,
             peak, m.correction_db)
    return m


def full_scale_for(calibration, cfg: Config) -> float:
    """The calibration's full scale for scans made with ``cfg``: refused when it was not measured or was
    measured with another raster, profile or gate."""
    fs = getattr(calibration, "full_scale", None)
    if fs is None:
        raise ValueError("the calibration has no radar full scale: rerun `fusegrasp calibrate` with "
                         "--reflector-rcs or --reflector-edge")
    stored = (getattr(calibration, "diagnostics", {}) or {}).get("full_scale", {}).get("raster")
    now = raster_fingerprint(cfg)
    if stored is not None:
        diff = {k: (stored.get(k), v) for k, v in now.items() if stored.get(k) != v}
        if diff:
            raise ValueError("the radar full scale was measured with another scan configuration ("
                             + ", ".join(f"{k}: {a} then, {b} now" for k, (a, b) in diff.items())
                             + "): calibrate again with this one")
    return float(fs)
