"""The imaging pipeline: session → synchronised frames → calibrated monostatic aperture → RMA image.

``image_session`` is what ``fusegrasp image`` runs. The stages are the pure functions of
:mod:`fusegrasp.sync`, :mod:`.aperture`, :mod:`.calibration`, :mod:`.background` and :mod:`.sar`; this
module only strings them together in the order of docs/design.md §4.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from ..config import Config
from ..session import Session
from ..sync.streams import PoseTrack, RadarFrames, pose_track_from_session, radar_frames_from_session, synchronise
from .aperture import Aperture, channel_positions, grid_aperture, to_monostatic, wavenumber_samples

log = logging.getLogger(__name__)

#: default image size: 512 × 512 × 1.21 mm ≈ 62 cm covers the 50 × 50 cm workspace (docs/design.md §3)
DEFAULT_PAD = (512, 512)


@dataclass
class RadarImage:
    """Complex reflectivity ``image`` (ny, nx) at the table plane on the grid ``x_m`` × ``y_m``; from a
    z-stack (planes ``info["heights_m"]`` above the table), ``height_m`` (ny, nx) is each pixel's height
    of its brightest plane, ``stack`` (nz, ny, nx, complex64) the planes' images and ``stack_magnitude``
    (float32) their magnitude."""
    image: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    z0_m: float
    info: dict = field(default_factory=dict)
    height_m: np.ndarray | None = None
    stack_magnitude: np.ndarray | None = None
    stack: np.ndarray | None = None

    @property
    def magnitude_db(self) -> np.ndarray:
        a = np.abs(self.image)
        return 20 * np.log10(np.maximum(a / max(a.max(), 1e-30), 1e-6))

    @property
    def pixel_m(self) -> tuple[float, float]:
        return float(self.x_m[1] - self.x_m[0]), float(self.y_m[1] - self.y_m[0])


def firmware_gains(session: Session) -> np.ndarray | None:
    """The 8 channel gains the radar multiplies in, from the session's ``compRangeBiasAndRxChanPhase``
    (as the device quantises them), or None when the radar was sent none or the identity."""
    text = session.ti_cfg
    if not text:
        return None
    from ..config import parse_cfg

    comp = parse_cfg(text, base=session.config, source=f"{session.path}:/config/cfg").comp
    if np.allclose(comp.gains, 1.0, atol=1e-4):
        return None
    return comp.device_gains(session.config.chirp.tx_order)


def firmware_applies_gains(session: Session) -> bool:
    """Whether the radar was sent a non-identity ``compRangeBiasAndRxChanPhase`` (then the streamed
    bins already carry the channel gains, and the host applies only delays and the range bias)."""
    return firmware_gains(session) is not None


def chip_gain_scale(calibration, chip_gains: np.ndarray, where: str = "") -> complex:
    """The common factor between the host's compensation ``1 / gains`` and the gains the radar applied.

    ``RangePhaseComp`` scales all channels down together to fit Q15, which changes the image level but
    nothing else; multiplying it back makes an image of on-chip-calibrated data equal to one calibrated on
    the host (the radar full scale is measured on the latter). A spread between channels means the radar
    holds another calibration than this one: warned, since the image then keeps that mismatch."""
    ratio = np.asarray(calibration.compensation(), complex) / np.asarray(chip_gains, complex)
    k = complex(np.median(ratio.real) + 1j * np.median(ratio.imag))
    spread = float(np.max(np.abs(ratio / k - 1)))
    if spread > 0.02:
        log.warning("%sthe radar's compRangeBiasAndRxChanPhase is not this calibration's (channels differ by up "
                    "to %.0f%% after the common scale): send the calibration's comp line again", where,
                    100 * spread)
    return k


@dataclass
class SyncedSamples:
    """Wavenumber samples (n, 8, M) at ``freqs_hz`` with each channel's world TX/RX positions (n, 8, 3)."""
    samples: np.ndarray
    freqs_hz: np.ndarray
    tx_m: np.ndarray
    rx_m: np.ndarray


def synced_samples(frames: RadarFrames, arm: PoseTrack, cfg: Config, *, latency_s: float = 0.0,
                   method: str = "interp", radar_clock=None) -> SyncedSamples:
    """Synchronise frames with the arm and rebuild their wavenumber samples (the calibration-free part).
    ``radar_clock``: a known tick → host-time model instead of the fit (:func:`~fusegrasp.sync.frame_times`)."""
    scan = synchronise(frames, arm, cfg, latency_s=latency_s, method=method, radar_clock=radar_clock)
    s, freqs = wavenumber_samples(scan.frames, cfg)
    tx, rx = channel_positions(scan, cfg)
    return SyncedSamples(s, freqs, tx, rx)


def aperture_from_samples(ss: SyncedSamples, cfg: Config, *, calibration=None, gains_on_chip: bool = False,
                          chip_gains: np.ndarray | None = None) -> Aperture:
    """Calibrate (if given), convert to monostatic and grid.

    ``gains_on_chip``: the firmware already multiplied the channel gains in (``firmware_applies_gains``);
    per-channel delays and the range bias are always the host's (firmware/docs/cli.md). ``chip_gains``
    (``firmware_gains``): the gains it applied, whose common Q15 scale is then undone
    (:func:`chip_gain_scale`), so the image level is the host-calibrated one.
    """
    from .calibration import apply_calibration

    s = ss.samples
    if calibration is not None:
        s = apply_calibration(s, calibration, ss.freqs_hz, channel_axis=1, gains=not gains_on_chip)
        if gains_on_chip and chip_gains is not None:
            s = s * chip_gain_scale(calibration, chip_gains)
    mono, centres = to_monostatic(s, ss.tx_m, ss.rx_m, ss.freqs_hz)
    ap = grid_aperture(mono, centres, ss.freqs_hz, cfg)
    if ap.fill_ratio < 0.9:
        log.warning("only %.0f%% of the aperture grid received samples (dropped frames or a short scan)",
                    100 * ap.fill_ratio)
    return ap


def form_aperture(frames: RadarFrames, arm: PoseTrack, cfg: Config, *, latency_s: float = 0.0,
                  calibration=None, method: str = "interp", gains_on_chip: bool = False,
                  chip_gains: np.ndarray | None = None, radar_clock=None) -> Aperture:
    """Synchronise, rebuild k samples, calibrate (if given), convert to monostatic and grid."""
    return aperture_from_samples(synced_samples(frames, arm, cfg, latency_s=latency_s, method=method,
                                                radar_clock=radar_clock), cfg,
                                 calibration=calibration, gains_on_chip=gains_on_chip, chip_gains=chip_gains)


def image_from_aperture(ap: Aperture, *, pad_to: tuple[int, int] | None = DEFAULT_PAD,
                        window: str | None = None, heights_m=None) -> RadarImage:
    """RMA image at the table plane; with ``heights_m`` (above the table) the maximum-intensity
    projection of a z-stack, which keeps objects' rims sharp (a rim h above the table is blurred by
    about ±h·L/(2 z0) in the table-plane image), and the height map of :func:`peak_height_map`."""
    from .sar import image_coordinates, rma

    info = {"fill_ratio": ap.fill_ratio, "rms_offset_m": ap.rms_offset_m.tolist()}
    if heights_m is None:
        img = rma(ap.data, ap.x_m, ap.y_m, ap.freqs_hz, ap.z0_m, pad_to=pad_to, window=window)
    else:
        depths = ap.z0_m - np.asarray(heights_m, float)
        stack = rma(ap.data, ap.x_m, ap.y_m, ap.freqs_hz, ap.z0_m, pad_to=pad_to, window=window, z_planes=depths)
        mag = np.abs(stack).astype(np.float32)
        img = np.take_along_axis(stack, np.argmax(mag, axis=0)[None], axis=0)[0]
        info["heights_m"] = list(map(float, heights_m))
        height = peak_height_map(mag, heights_m)
    x, y = image_coordinates(ap.x_m, ap.y_m, img.shape)
    if heights_m is None:
        return RadarImage(img, x, y, ap.z0_m, info)
    return RadarImage(img, x, y, ap.z0_m, info, height, mag, stack.astype(np.complex64))


def peak_height_map(magnitude_stack: np.ndarray, heights_m) -> np.ndarray:
    """Per pixel, the height of the magnitude peak along a z-stack (nz, ny, nx) imaged at ``heights_m``
    (increasing), refined between planes by a parabola through the peak and its neighbours (planes
    closer than the range cell c/2B sample the peak's lobe, so the vertex is a better estimate than the
    plane); a peak on the first or last plane is not refined. The range resolution sets the accuracy
    only for one scatterer per pixel: two at different heights in one pixel give the stronger one."""
    h = _check_stack(magnitude_stack, heights_m)
    return _refined_height(magnitude_stack, h, np.argmax(magnitude_stack, axis=0))


def top_height_map(magnitude_stack: np.ndarray, heights_m, *, min_height_m: float = 0.02,
                   prominence_db: float = 3.0, min_magnitude: float = 0.0) -> np.ndarray:
    """Per pixel, the height of the strongest return *above* the table plane: the largest local
    maximum along z at or above ``min_height_m`` that stands ``prominence_db`` over the weakest
    level between it and the table and reaches ``min_magnitude`` (e.g. a multiple of the image noise,
    so that noise-only pixels stay empty), refined as in :func:`peak_height_map`; NaN where there is
    none.

    Why not the brightest plane: after background cancellation the strongest return over an object is
    at the table plane (the wall–table corners and the table's shadow, which the empty-table scan
    cannot cancel); an object's top shows as a second, weaker peak at its height (full path, 12 cm
    cylinders: 20 dB below the table-plane return, 6–9 dB over the dip beneath it)."""
    h = _check_stack(magnitude_stack, heights_m)
    m = magnitude_stack
    if h.size < 3:
        return np.full(m.shape[1:], np.nan)
    floor = np.minimum.accumulate(m, axis=0)                         # weakest level from the table up
    locmax = np.zeros(m.shape, bool)
    locmax[1:-1] = (m[1:-1] >= m[:-2]) & (m[1:-1] >= m[2:])
    locmax[-1] = m[-1] > m[-2]
    with np.errstate(divide="ignore"):
        prom = 20 * np.log10(np.maximum(m, 1e-30) / np.maximum(floor, 1e-30))
    cand = locmax & (h[:, None, None] >= min_height_m - 1e-12) & (prom >= prominence_db) & (m >= min_magnitude)
    best = np.argmax(np.where(cand, m, -np.inf), axis=0)
    out = _refined_height(m, h, best)
    return np.where(cand.any(axis=0), out, np.nan)


def smooth_top_map(top_m: np.ndarray, size: int = 7, min_share: float = 0.5) -> np.ndarray:
    """Local mean of a :func:`top_height_map` over ``size`` × ``size`` pixels, kept where at least
    ``min_share`` of the window has a top (NaN elsewhere).

    Why: per pixel the map is speckled (an object's top is found on some pixels and not their
    neighbours; a sidelobe gives an isolated top). On the simulated test views (maps with a 4-σ
    floor) a 7 × 7 window at 0.5 took its correlation with the true height on transparent pixels
    from 0.26 to 0.53 and its error there from 4.5 to 3.4 cm; the dataset channel (−60 dB floor)
    through it correlates 0.67 (``studies/radar_height_channel.py stats``)."""
    from scipy.ndimage import uniform_filter

    t = np.asarray(top_m, float)
    has = np.isfinite(t)
    share = uniform_filter(has.astype(float), size, mode="constant")
    total = uniform_filter(np.where(has, t, 0.0), size, mode="constant")
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = total / share
    return np.where(share >= min_share - 1e-9, mean, np.nan)


def _check_stack(magnitude_stack: np.ndarray, heights_m) -> np.ndarray:
    h = np.asarray(heights_m, float)
    if magnitude_stack.ndim != 3 or magnitude_stack.shape[0] != h.size:
        raise ValueError(f"stack {magnitude_stack.shape} does not match {h.size} heights")
    return h


def _refined_height(magnitude_stack: np.ndarray, h: np.ndarray, best: np.ndarray) -> np.ndarray:
    """h[best] moved to the vertex of the parabola through the peak plane and its two neighbours."""
    if h.size < 3:
        return h[best]
    k = np.clip(best, 1, h.size - 2)
    a, b, c = (np.take_along_axis(magnitude_stack, (k + o)[None], axis=0)[0] for o in (-1, 0, 1))
    den = a - 2 * b + c
    with np.errstate(invalid="ignore", divide="ignore"):
        off = np.where(den < 0, 0.5 * (a - c) / den, 0.0)
    off = np.where(best == k, np.clip(off, -0.5, 0.5), 0.0)
    # non-uniform planes: step to the neighbour on the side the vertex lies
    step = np.where(off >= 0, h[np.minimum(k + 1, h.size - 1)] - h[k], h[k] - h[k - 1])
    return h[best] + off * step


def image_from_frames(frames: RadarFrames, arm: PoseTrack, cfg: Config, **kw) -> RadarImage:
    pad = kw.pop("pad_to", DEFAULT_PAD)
    return image_from_aperture(form_aperture(frames, arm, cfg, **kw), pad_to=pad)


@dataclass
class SessionImages:
    raw: RadarImage | None
    calibrated: RadarImage | None = None
    cancelled: RadarImage | None = None

    @property
    def final(self) -> RadarImage:
        return self.cancelled or self.calibrated or self.raw


def image_session(session: Session, *, calibration=None, background: Session | None = None,
                  latency_s: float | None = None, pad_to: tuple[int, int] | None = DEFAULT_PAD,
                  method: str = "interp", heights_m=None, final_only: bool = False) -> SessionImages:
    """Raw, calibrated and background-cancelled images of a scan session.

    ``final_only``: form only the last of them (``.final``; the others stay None): a z-stack is a few
    tens of MB, which the host's 400 MB need not hold three times.

    ``latency_s`` None takes the calibration's estimate (0 without calibration). The background is a
    scan of the empty workspace with the same raster; it is subtracted as complex aperture data
    (:mod:`.background` explains why).
    """
    from .background import subtract_background

    cfg = session.config
    frames, arm = radar_frames_from_session(session), pose_track_from_session(session)
    if latency_s is None:
        latency_s = float(getattr(calibration, "diagnostics", {}).get("latency_s", 0.0)) if calibration else 0.0
    ss = synced_samples(frames, arm, cfg, latency_s=latency_s, method=method)
    raw_ap = aperture_from_samples(ss, cfg)
    skip_raw = final_only and (calibration is not None or background is not None)
    out = SessionImages(None if skip_raw else image_from_aperture(raw_ap, pad_to=pad_to, heights_m=heights_m))
    if calibration is None and background is None:
        return out
    chip = firmware_gains(session)
    cal_ap = aperture_from_samples(ss, cfg, calibration=calibration, gains_on_chip=chip is not None, chip_gains=chip) \
        if calibration is not None else raw_ap
    if calibration is not None and not (final_only and background is not None):
        out.calibrated = image_from_aperture(cal_ap, pad_to=pad_to, heights_m=heights_m)
    if background is not None:
        bcfg, bchip = background.config, firmware_gains(background)
        bg_ap = form_aperture(radar_frames_from_session(background), pose_track_from_session(background), bcfg,
                              latency_s=latency_s, calibration=calibration, method=method,
                              gains_on_chip=bchip is not None, chip_gains=bchip)
        if bg_ap.data.shape != cal_ap.data.shape:
            raise ValueError(f"background scan {background.path} has aperture {bg_ap.data.shape}, the scan "
                             f"{session.path} {cal_ap.data.shape}: they must use the same raster")
        cancelled = Aperture(subtract_background(cal_ap.data, bg_ap.data), cal_ap.x_m, cal_ap.y_m, cal_ap.freqs_hz,
                             cal_ap.z0_m, cal_ap.filled & bg_ap.filled, cal_ap.rms_offset_m)
        out.cancelled = image_from_aperture(cancelled, pad_to=pad_to, heights_m=heights_m)
    return out


def session_aperture(session: Session, *, calibration=None, background: Session | None = None,
                     latency_s: float | None = None, method: str = "interp") -> Aperture:
    """The aperture :func:`image_session` images last (``.final``): calibrated when a calibration is
    given and table-cancelled when a background is; for the steps that image it more than once (a
    z-stack and sub-band images of one scan, ``fusegrasp.material``)."""
    from .background import subtract_background

    cfg = session.config
    if latency_s is None:
        latency_s = float(getattr(calibration, "diagnostics", {}).get("latency_s", 0.0)) if calibration else 0.0
    ss = synced_samples(radar_frames_from_session(session), pose_track_from_session(session), cfg,
                        latency_s=latency_s, method=method)
    chip = firmware_gains(session)
    ap = aperture_from_samples(ss, cfg, calibration=calibration, gains_on_chip=chip is not None, chip_gains=chip)
    if background is None:
        return ap
    bchip = firmware_gains(background)
    bg_ap = form_aperture(radar_frames_from_session(background), pose_track_from_session(background),
                          background.config, latency_s=latency_s, calibration=calibration, method=method,
                          gains_on_chip=bchip is not None, chip_gains=bchip)
    if bg_ap.data.shape != ap.data.shape:
        raise ValueError(f"background scan {background.path} has aperture {bg_ap.data.shape}, the scan "
                         f"{session.path} {ap.data.shape}: they must use the same raster")
    return Aperture(subtract_background(ap.data, bg_ap.data), ap.x_m, ap.y_m, ap.freqs_hz, ap.z0_m,
                    ap.filled & bg_ap.filled, ap.rms_offset_m)
