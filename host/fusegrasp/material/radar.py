"""The radar evidence of the material step, in the camera's view (docs/material.md §2).

One cancelled aperture of a scan is imaged three ways:

* the z-stack the depth networks take (table plane + ``RADAR_PLANES_M``), through
  :func:`fusegrasp.infer.radar_inputs`, so the completed depth the objects are found in is the one
  ``fusegrasp depth`` gives;
* the same planes in dB of the calibration's full scale (no clipping to the networks' −60…0 dB span:
  a glass wall can stand above 0 dB and a thin plastic one near −60);
* :data:`BANDS` sub-bands of the gated wavenumbers, each imaged at the same planes and scaled by its
  share of the window's weight, so a flat, frequency-independent reflector reads the same level in
  every band. A 3.6 GHz band cannot separate a wall's front and back faces (a 4 cm range bin), but the
  wall's resonance shows as a level that changes across 60–64 GHz (docs/references.md, "Reflection of
  a wall"): that slope is the evidence a brightness alone lacks.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..infer.preprocess import RADAR_PLANES_M, RADAR_SIZE
from ..infer.radar_view import camera_plane_stack, radar_inputs, to_camera_view
from ..links.camera.intrinsics import scale_intrinsics
from ..radar.aperture import Aperture
from ..radar.imaging import image_from_aperture

__all__ = ["BANDS", "STACK_HEIGHTS_M", "DB_FLOOR", "RadarEvidence", "band_weights", "radar_evidence"]

#: the gated wavenumber samples (of M = 16) that make each sub-band: the first sample carries no weight
#: under the periodic Hann window, and these three bands carry equal shares at both edges
BANDS = ((1, 2, 3, 4, 5), (6, 7, 8, 9, 10), (11, 12, 13, 14, 15))
#: the planes every map is imaged at (m above the table): the depth networks' z-stack
STACK_HEIGHTS_M = (0.0,) + tuple(RADAR_PLANES_M)
#: dB below full scale that an empty or invalid pixel reads
DB_FLOOR = -90.0


@dataclass
class RadarEvidence:
    """Radar maps of one scan in the camera's 160 × 120 radar view."""
    net_inputs: dict            # the depth networks' radar keywords (prepare_inputs)
    valid: np.ndarray           # (120, 160) bool
    stack_db: np.ndarray        # (P, 120, 160) dB of full scale at STACK_HEIGHTS_M
    bands_db: np.ndarray        # (B, P, 120, 160) dB of full scale per sub-band and plane
    band_freqs_hz: np.ndarray   # (B,) centre frequency of each band
    full_scale: float

    def arrays(self) -> dict:
        """Everything as plain arrays (for an ``.npz``)."""
        return {"valid": self.valid, "stack_db": self.stack_db.astype(np.float32),
                "bands_db": self.bands_db.astype(np.float32), "band_freqs_hz": self.band_freqs_hz,
                "full_scale": np.float64(self.full_scale),
                **{f"net_{k}": np.asarray(v) for k, v in self.net_inputs.items()}}

    @classmethod
    def from_arrays(cls, d) -> "RadarEvidence":
        net = {k[4:]: np.asarray(d[k]) for k in d if k.startswith("net_")}
        return cls(net, np.asarray(d["valid"], bool), np.asarray(d["stack_db"], float),
                   np.asarray(d["bands_db"], float), np.asarray(d["band_freqs_hz"], float), float(d["full_scale"]))


def band_weights(num_samples: int, num_bins: int, window: str = "hann") -> np.ndarray:
    """The window's weight w[n_i] at each gated wavenumber sample n_i = i·N/M (docs/design.md §3)."""
    n = np.arange(num_bins) * (num_samples // num_bins)
    if window == "hann":
        return 0.5 - 0.5 * np.cos(2 * np.pi * n / num_samples)
    if window == "rect":
        return np.ones(num_bins)
    raise ValueError(f"no band weights for window {window!r} (known: hann, rect)")


def _db(mag: np.ndarray, full_scale: float, valid: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        d = 20 * np.log10(np.maximum(np.abs(mag), 1e-30) / full_scale)
    return np.where(valid, np.maximum(d, DB_FLOOR), DB_FLOOR)


def _camera_stack(img, Kr, R_wc, position_m) -> tuple[np.ndarray, np.ndarray]:
    """(P, 120, 160) magnitudes of a z-stack image at STACK_HEIGHTS_M in the camera's radar view, and validity."""
    stack = img.stack
    table, valid = to_camera_view(stack[0], img.x_m, img.y_m, Kr, RADAR_SIZE, R_wc, position_m)
    planes, _ = camera_plane_stack(stack[1:], STACK_HEIGHTS_M[1:], img.x_m, img.y_m, Kr, RADAR_SIZE, R_wc, position_m)
    return np.concatenate([np.abs(table)[None], planes]), valid


def radar_evidence(ap: Aperture, *, K, image_size, R_wc, position_m, full_scale: float, cfg,
                   bands: bool = True) -> RadarEvidence:
    """The material step's radar maps of a (calibrated, table-cancelled) aperture.

    Parameters
    ----------
    ap : the scan's aperture (:func:`fusegrasp.radar.imaging.session_aperture`)
    K, image_size, R_wc, position_m, full_scale : as :func:`fusegrasp.infer.radar_inputs`
    cfg : the scan's configuration (its gate and window give the bands' weights)
    bands : image the sub-bands too (three more RMA passes); False leaves ``bands_db`` NaN — for a step
        that classifies nothing and reads no band feature
    """
    M = ap.data.shape[-1]
    if M != cfg.gate.num_bins or M != 16:
        raise ValueError(f"the aperture has {M} wavenumbers; the material step's bands are made for the default "
                         f"16-bin gate (the configuration's gate has {cfg.gate.num_bins})")
    img = image_from_aperture(ap, heights_m=STACK_HEIGHTS_M)
    net = radar_inputs(img, K=K, image_size=image_size, R_wc=R_wc, position_m=position_m, full_scale=full_scale)
    Kr = scale_intrinsics(K, image_size, RADAR_SIZE)
    mags, valid = _camera_stack(img, Kr, R_wc, position_m)
    w = band_weights(cfg.profile.num_adc_samples, M, cfg.processing.window)
    stack_db = _db(mags, full_scale, valid[None])
    if not bands:
        fc = [float(np.average(ap.freqs_hz[list(idx)], weights=w[list(idx)])) for idx in BANDS]
        nan = np.full((len(BANDS),) + stack_db.shape, np.nan, np.float32)
        return RadarEvidence(net, valid, stack_db, nan, np.array(fc), float(full_scale))
    bands, fc = [], []
    for idx in BANDS:
        idx = list(idx)
        sub = Aperture(ap.data[..., idx], ap.x_m, ap.y_m, ap.freqs_hz[idx], ap.z0_m, ap.filled, ap.rms_offset_m)
        b = image_from_aperture(sub, heights_m=STACK_HEIGHTS_M)
        bm, _ = _camera_stack(b, Kr, R_wc, position_m)
        bands.append(bm * (w.sum() / w[idx].sum()))
        fc.append(float(np.average(ap.freqs_hz[idx], weights=w[idx])))
    bands_db = np.stack([_db(b, full_scale, valid[None]) for b in bands])
    return RadarEvidence(net, valid, stack_db, bands_db, np.array(fc), float(full_scale))
