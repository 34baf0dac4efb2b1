"""Radar channel calibration from a static point target (paper §III-A-2, Eq. 10–11; appendix B).

Design is separate from apply, as in SciPy's ``savgol_coeffs`` / ``savgol_filter``:
:func:`estimate_calibration` turns a scan of a point target (a corner reflector on the table) into a
:class:`CalibrationParams`; :func:`apply_calibration` removes those errors from any later scan. All
functions are pure: no I/O, no hidden state; inputs are never modified.

Conventions (docs/design.md §3)
--------------------------
* ``samples`` is complex ``(n_frames, n_channels, nf)``: wavenumber-domain samples at ``freqs_hz``
  (``nf``,) — uniform, increasing, Hz; ``k = 2π f / c``. Channel ``v = 4 t + r`` for chirp slot ``t``
  (TX in ``chirp.tx_order``: TX1 then TX3) and RX ``r``.
* ``tx_m``, ``rx_m`` are ``(n_frames, n_channels, 3)``: the TX and RX antenna of every channel in
  world coordinates (metres) at each frame (arm pose + antenna offsets). A channel's monostatic
  phase centre is ``(tx + rx) / 2``.
* "Range" is half the round-trip path, so a monostatic target at distance R gives
  ``s(k) = g e^{+j 2 k R}`` and a bistatic one ``g e^{+j k (|p - tx| + |p - rx|)}``.
* The error model (paper Eq. 10) of channel ``v`` is a complex gain and a delay::

      s_v(f) = G_v · exp(+j 2π (f - f_ref) T_v) · r_v(f),   r_v(f) = exp(+j k (|p - tx_v| + |p - rx_v|))

  with ``T_v = τ_b + τ_v``: a delay ``τ_b = 2 b / c`` common to all channels (it looks exactly like a
  range bias ``b``, i.e. a height change of the radar) plus a per-channel residual ``τ_v`` (a fraction
  of a range bin). The gain is defined at the reference frequency ``f_ref`` (the band centre by
  default) rather than at f = 0: that keeps its phase well conditioned (an error δT in the delay
  turns into a phase error 2π (f - f_ref) δT, which averages to zero over the band, instead of the
  2π f δT ≈ 2π · 62 GHz · δT it would be at f = 0). The paper's ``α = e^{j2π f_0 τ_l}`` is the same
  idea with ``f_ref = f_0``.
* Only ``T_v`` is observable, so its split is a convention: ``range_bias_m = c · mean_v(T_v) / 2`` and
  ``delays_s = T_v - mean_v(T_v)`` (zero mean). Gains are normalised so that the reference channel
  (``reference_channel``, channel 0 = TX1/RX0 by default) is exactly 1: a gain common to all channels
  only scales the image. (A "mean = 1" normalisation is ill defined for random channel phases.)

Firmware / host split
---------------------
The ``compRangeBiasAndRxChanPhase`` line (:meth:`CalibrationParams.comp_line`) carries the range bias
and, per channel, the *compensation* coefficient ``1 / G_v`` that the firmware multiplies into each
channel's profile (TI's convention: the line holds multipliers, not the measured gains; Q15, scaled
together if any exceeds 1). A per-channel delay cannot be written to that line (a sub-bin delay is a
phase ramp over range bins), so the delays are always applied on the host. When the firmware has
applied the line's gains, call ``apply_calibration(..., gains=False)`` so nothing is removed twice,
and ``bias=False`` as well if it also removed the bias from the streamed profiles (TI's demo only
subtracts it from reported detections; that is the firmware's contract, the flags follow either).

Triangulation of the target (and why a wide calibration raster matters): :mod:`.ranging`.

References
----------
FuseGrasp paper (`the FuseGrasp paper`), §III-A-2 Eq. (2), (10), (11) and appendix B.
Peak interpolation: the three-point parabola through the log-magnitude (a Gaussian-lobe fit).
"""
from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fusegrasp.config import C, ConfigError, RangePhaseComp, load_limits
from fusegrasp.config.schema import read_text
from fusegrasp.config.validate import check_number

from .ranging import (TriangulationResult, _check_freqs, _check_pad, _finite_array, _refined_peak, measure_ranges,
                      triangulate_point_target)

#: measure_ranges, triangulate_point_target and TriangulationResult live in :mod:`.ranging` and are
#: re-exported here, since the calibration is built on them
__all__ = [
    "CalibrationParams",
    "TriangulationResult",
    "apply_calibration",
    "estimate_calibration",
    "load_calibration",
    "measure_ranges",
    "reference_signal",
    "triangulate_point_target",
]

_FORMAT = "fusegrasp.calibration/1"

# Bounds a calibration file's values must keep (tabled in docs/configuration.md): physically sensible for the
# ISK on a wrist, so that a corrupt or hand-edited file is refused instead of imaging garbage.
#: The common range bias is the radar's internal path (feed lines, on-chip delays): centimetres. Half
#: a metre would be a wrong height of the whole rig (z0 is 0.4 m), not a channel error.
MAX_RANGE_BIAS_M = 0.5
#: Per-channel residual delays are fractions of a range bin (1 / B ≈ 0.28 ns at B = 3.6 GHz); 1 ns is
#: 15 cm of path, far beyond what the estimator's search (±2 bins in all) can return.
MAX_CHANNEL_DELAY_S = 1e-9
#: Gain magnitudes relative to the reference channel: the receive chains of one chip differ by a few
#: dB; outside ±40 dB a channel is dead or disconnected, and its 1 / G compensation would swamp the
#: others (the comp line scales every channel by the largest).
GAIN_MAGNITUDE_RANGE = (1e-2, 1e2)
#: The calibration target sits on the table, within the arm's reach (the workspace bound).
MAX_TARGET_M = 2.0
#: The radar–arm latency left after the clock model is milliseconds (the estimator searches ±30 ms).
MAX_LATENCY_S = 0.5


def calibration_limits() -> dict[str, tuple[float, float, str, str]]:
    """``(lo, hi, unit, source)`` of every number a calibration file holds, by key (``[i]``: each
    entry). :meth:`CalibrationParams.from_dict` checks each value against its entry, and the table
    in docs/configuration.md is made from this (``python -m fusegrasp.config.limits_doc``)."""
    rf = load_limits()["rf"]
    glo, ghi = GAIN_MAGNITUDE_RANGE
    project = "project limit"
    return {
        "gains[i][0], gains[i][1]": (-ghi, ghi, "", project),
        "gains[i] magnitude": (glo, ghi, "", "relative to the reference channel"),
        "delays_s[i]": (-MAX_CHANNEL_DELAY_S, MAX_CHANNEL_DELAY_S, "s", project),
        "range_bias_m": (-MAX_RANGE_BIAS_M, MAX_RANGE_BIAS_M, "m", project),
        "target_m[i]": (-MAX_TARGET_M, MAX_TARGET_M, "m", project),
        "ref_freq_hz": (rf["freq_min_ghz"] * 1e9, rf["freq_max_ghz"] * 1e9, "Hz",
                        "IWR6843 limits: rf.freq_min_ghz, rf.freq_max_ghz"),
        "diagnostics.latency_s": (-MAX_LATENCY_S, MAX_LATENCY_S, "s", project),
    }


# ---------------------------------------------------------------------------------------- model

def reference_signal(target_m: np.ndarray, freqs_hz: np.ndarray, tx_m: np.ndarray, rx_m: np.ndarray) -> np.ndarray:
    """Ideal bistatic point-target signal ``exp(+j k (|p - tx| + |p - rx|))`` (paper Eq. 2).

    Parameters
    ----------
    target_m : array_like, shape (3,)
        Point target (world frame, metres).
    freqs_hz : array_like, shape (nf,)
        Frequencies in Hz.
    tx_m, rx_m : array_like, shape (..., 3)
        Antenna positions (world frame, metres), same shape.

    Returns
    -------
    ndarray, complex, shape (..., nf)
        Unit-amplitude reference.
    """
    p = np.asarray(target_m, float).reshape(3)
    tx = np.asarray(tx_m, float)
    rx = np.asarray(rx_m, float)
    f = np.asarray(freqs_hz, float)
    path = np.linalg.norm(p - tx, axis=-1) + np.linalg.norm(p - rx, axis=-1)
    return np.exp(1j * (2 * np.pi / C) * path[..., None] * f)


# ---------------------------------------------------------------------------------------- params

@dataclass(frozen=True, eq=False)
class CalibrationParams:
    """Per-channel calibration of the radar (the output of :func:`estimate_calibration`).

    The error model is ``s_v(f) = gains[v] · exp(+j 2π (f - ref_freq_hz) T_v) · r_v(f)`` with
    ``T_v = delays_s[v] + 2 range_bias_m / c`` (module docstring).

    Attributes
    ----------
    gains : ndarray, complex, shape (n_channels,)
        Channel gains at ``ref_freq_hz``; ``gains[reference_channel] == 1``.
    delays_s : ndarray, float, shape (n_channels,)
        Per-channel residual delays (seconds, zero mean).
    range_bias_m : float
        Common range bias, metres (measured minus true range; ``c · mean(T_v) / 2``).
    target_m : ndarray, shape (3,)
        The calibration target used (given or triangulated).
    ref_freq_hz : float
        Frequency at which ``gains`` are defined.
    reference_channel : int
        Channel whose gain is 1.
    full_scale : float or None
        The radar image's full scale on this rig (:mod:`.full_scale`; ``calibrate --reflector-rcs``), the
        ``full_scale`` that ``fusegrasp.infer.radar_inputs`` takes; None when not measured.
    diagnostics : dict
        JSON-friendly extras: ``coherence`` (per channel, |Σ model-corrected product| / Σ|product|, 1 for
        a perfect point target), ``residual_phase_rms_rad`` (per channel), ``n_frames``, and
        ``triangulation`` (a :meth:`TriangulationResult.to_dict`, or None when the target was given).
    """
    gains: np.ndarray
    delays_s: np.ndarray
    range_bias_m: float
    target_m: np.ndarray
    ref_freq_hz: float
    reference_channel: int = 0
    diagnostics: dict = field(default_factory=dict)
    full_scale: float | None = None

    @property
    def n_channels(self) -> int:
        return int(self.gains.size)

    @property
    def total_delays_s(self) -> np.ndarray:
        """``T_v = delays_s + 2 range_bias_m / c`` per channel (seconds)."""
        return self.delays_s + 2 * self.range_bias_m / C

    def compensation(self) -> np.ndarray:
        """Per-channel multipliers ``1 / gains`` (what the firmware's comp line holds, before Q15 scaling)."""
        return 1.0 / self.gains

    def comp(self, tx_order: tuple[int, ...] = (1, 3)) -> RangePhaseComp:
        """The firmware's :class:`~fusegrasp.config.RangePhaseComp` (range bias and ``1 / gains``)."""
        return RangePhaseComp.from_channel_gains(self.range_bias_m, self.compensation(), tx_order)

    def comp_line(self, tx_order: tuple[int, ...] = (1, 3)) -> str:
        """The ``compRangeBiasAndRxChanPhase`` CLI line. Per-channel delays are not in it (host-side)."""
        return self.comp(tx_order).line()

    def to_dict(self) -> dict:
        """JSON-friendly dict (complex gains as ``[re, im]`` pairs); inverse of :meth:`from_dict`."""
        return {
            "format": _FORMAT,
            "gains": [[float(g.real), float(g.imag)] for g in self.gains],
            "delays_s": [float(v) for v in self.delays_s],
            "range_bias_m": float(self.range_bias_m),
            "target_m": [float(v) for v in self.target_m],
            "ref_freq_hz": float(self.ref_freq_hz),
            "reference_channel": int(self.reference_channel),
            "full_scale": None if self.full_scale is None else float(self.full_scale),
            "diagnostics": _jsonable(self.diagnostics),
        }

    @classmethod
    def from_dict(cls, data: dict) -> "CalibrationParams":
        """Rebuild from :meth:`to_dict`'s output. Every value is checked: its type, finite, and within
        the bounds of :func:`calibration_limits`; a bad one raises :class:`ConfigError`
        naming its key (``calibration.gains[3]``)."""
        if not isinstance(data, dict):
            raise ConfigError("calibration", f"expected a JSON object, got {type(data).__name__}")
        if data.get("format") != _FORMAT:
            raise ConfigError("calibration.format", f"{str(data.get('format'))[:40]!r} is not {_FORMAT!r}")
        missing = [k for k in ("gains", "delays_s", "range_bias_m", "target_m", "ref_freq_hz") if k not in data]
        if missing:
            raise ConfigError("calibration", f"missing key(s) {missing}")
        lim = calibration_limits()

        def number(key: str, value: Any, limit: str, *, integer: bool = False) -> float:
            lo, hi, unit, source = lim[limit]
            return check_number(f"calibration.{key}", value, lo, hi, unit, source, integer=integer)

        def numbers(key: str, value: Any, n: int, limit: str) -> list:
            return [number(f"{key}[{i}]", v, limit) for i, v in enumerate(_array(f"calibration.{key}", value, n))]

        pairs = _array("calibration.gains", data["gains"])
        if not pairs:
            raise ConfigError("calibration.gains", "no channels")
        gains = []
        for i, pair in enumerate(pairs):
            g = complex(*numbers(f"gains[{i}]", pair, 2, "gains[i][0], gains[i][1]"))
            number(f"gains[{i}]: magnitude", abs(g), "gains[i] magnitude")
            gains.append(g)
        delays = numbers("delays_s", data["delays_s"], len(gains), "delays_s[i]")
        target = numbers("target_m", data["target_m"], 3, "target_m[i]")
        fs = data.get("full_scale")
        if fs is not None:
            check_number("calibration.full_scale", fs, 0.0, sys.float_info.max)    # a float once read
            if not fs > 0:
                raise ConfigError("calibration.full_scale", f"{fs} must be > 0 (or null: not measured)")
        diagnostics = data.get("diagnostics") or {}
        if not isinstance(diagnostics, dict):
            raise ConfigError("calibration.diagnostics", f"expected a JSON object, got {type(diagnostics).__name__}")
        if "latency_s" in diagnostics:
            number("diagnostics.latency_s", diagnostics["latency_s"], "diagnostics.latency_s")
        return cls(
            gains=np.array(gains, complex),
            delays_s=np.array(delays, float),
            range_bias_m=float(number("range_bias_m", data["range_bias_m"], "range_bias_m")),
            target_m=np.array(target, float),
            ref_freq_hz=float(number("ref_freq_hz", data["ref_freq_hz"], "ref_freq_hz")),
            reference_channel=int(check_number("calibration.reference_channel", data.get("reference_channel", 0), 0,
                                               len(gains) - 1, integer=True)),
            diagnostics=dict(diagnostics),
            full_scale=None if fs is None else float(fs),
        )


def _array(key: str, value: Any, n: int | None = None) -> list:
    """A JSON array (of ``n`` entries if given)."""
    if not isinstance(value, list):
        raise ConfigError(key, f"expected an array, got {type(value).__name__}")
    if n is not None and len(value) != n:
        raise ConfigError(key, f"expected {n} values, got {len(value)}")
    return value


def load_calibration(path: str | Path) -> CalibrationParams:
    """Read a calibration JSON file (``fusegrasp calibrate --out``). A missing, unreadable or
    malformed file, or a bad value, raises :class:`ConfigError` naming the file and the key or line."""
    text = read_text(path, "calibration file")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}:{exc.lineno}", f"not valid JSON: {exc.msg} (column {exc.colno})") from None
    except (ValueError, RecursionError) as exc:    # an integer beyond Python's digit limit; nesting too deep
        raise ConfigError(str(path), f"not valid JSON: {exc}") from None
    try:
        return CalibrationParams.from_dict(data)
    except ConfigError as exc:
        raise exc.located(path) from None


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (complex, np.complexfloating)):
        return [float(obj.real), float(obj.imag)]
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating,)):
        return float(obj)
    return obj


# ---------------------------------------------------------------------------------------- estimate

def estimate_calibration(samples: np.ndarray, freqs_hz: np.ndarray, tx_m: np.ndarray, rx_m: np.ndarray,
                         target_m: np.ndarray | None = None, *, pad_factor: int = 16, reference_channel: int = 0,
                         ref_freq_hz: float | None = None, range_window_m: tuple[float, float] | None = None,
                         initial: np.ndarray | None = None, max_delay_bins: float = 2.0) -> CalibrationParams:
    """Estimate per-channel gains, delays and the range bias from a scan of a static point target.

    Steps (paper §III-A-2):

    1. Target position (skipped when ``target_m`` is given): per frame, the range of the strongest
       peak (:func:`measure_ranges`) averaged over the channels — the paper's "averaging the distances
       reported by adjacent antennas", which also turns the per-channel delays into one common bias —
       then :func:`triangulate_point_target` on the frames' mean phase centres with a fitted bias.
    2. Reference ``r_v(f)`` for that target (Eq. 2) and, per channel, the conjugate product
       ``z = s · r*`` over frames and k (Eq. 11's integrand).
    3. Delay ``T_v`` (Eq. 11): the peak over delay of ``Σ_frames |W(τ)|²`` with ``W`` the zero-padded FFT
       of ``z`` over k (``pad_factor``), refined by a log-parabola. Summing power over frames keeps
       the estimate robust to per-frame phase errors (pose noise).
    4. Gain ``G_v``: the least-squares complex amplitude of ``z`` once ``exp(+j 2π (f - f_ref) T_v)``
       is removed (Eq. 10's residual complex gain), normalised so ``G_ref = 1``.
    5. Split ``T_v`` into the common bias ``c · mean(T_v) / 2`` and zero-mean residual delays.

    Parameters
    ----------
    samples : array_like, complex, shape (n_frames, n_channels, nf)
        Calibration scan (after frame decoding and pose sync), frequency last.
    freqs_hz : array_like, shape (nf,)
        Uniform increasing frequencies (``derive(cfg).freqs_hz`` or ``gate_freqs_hz``).
    tx_m, rx_m : array_like, shape (n_frames, n_channels, 3)
        TX and RX positions of each channel at each frame, world frame, metres.
    target_m : array_like, shape (3,), optional
        Known target position; triangulated from the data when omitted.
    pad_factor : int, optional
        Zero-padding factor for both FFTs (16).
    reference_channel : int, optional
        Channel whose gain is normalised to 1 (0: TX1/RX0).
    ref_freq_hz : float, optional
        Frequency at which the gains are defined; default the mean of ``freqs_hz``.
    range_window_m : (float, float), optional
        Range window for the peak search of step 1 (see :func:`measure_ranges`).
    initial : array_like, shape (3,), optional
        Starting point of the triangulation.
    max_delay_bins : float, optional
        Largest ``|T_v|`` searched, in range bins (``1 / B`` with B the sampled bandwidth); keeps the
        delay peak from locking on clutter. Default 2 (≈ 8 cm of bias).

    Returns
    -------
    CalibrationParams

    Raises
    ------
    ValueError
        Mismatched shapes, non-finite values, non-uniform frequencies, a bad reference channel.
    """
    s = _finite_array("samples", samples)
    if s.ndim != 3:
        raise ValueError(f"samples: expected shape (n_frames, n_channels, nf), got {s.shape}")
    n_frames, n_ch, nf = s.shape
    f = _check_freqs(freqs_hz, nf)
    tx = _finite_array("tx_m", tx_m, complex_ok=False).astype(float)
    rx = _finite_array("rx_m", rx_m, complex_ok=False).astype(float)
    for name, a in (("tx_m", tx), ("rx_m", rx)):
        if a.shape != (n_frames, n_ch, 3):
            raise ValueError(f"{name}: expected shape {(n_frames, n_ch, 3)} to match samples {s.shape}, got {a.shape}")
    if not (isinstance(reference_channel, (int, np.integer)) and 0 <= reference_channel < n_ch):
        raise ValueError(f"reference_channel: expected an integer in [0, {n_ch}), got {reference_channel!r}")
    pad = _check_pad(pad_factor)
    f_ref = float(f.mean()) if ref_freq_hz is None else float(ref_freq_hz)
    if not np.isfinite(f_ref):
        raise ValueError(f"ref_freq_hz: expected a finite frequency, got {ref_freq_hz!r}")
    if not max_delay_bins > 0:
        raise ValueError(f"max_delay_bins: expected a positive number, got {max_delay_bins!r}")

    tri = None
    if target_m is None:
        ranges = measure_ranges(s, f, pad_factor=pad, range_window_m=range_window_m)   # (n_frames, n_ch)
        centres = ((tx + rx) / 2).mean(axis=1)                                          # (n_frames, 3)
        tri = triangulate_point_target(ranges.mean(axis=1), centres, fit_bias=True, initial=initial)
        target = tri.position_m
    else:
        target = _finite_array("target_m", target_m, complex_ok=False).astype(float).ravel()
        if target.size != 3:
            raise ValueError(f"target_m: expected 3 coordinates, got {target.size}")

    ref = reference_signal(target, f, tx, rx)                    # (n_frames, n_ch, nf)
    z = s * np.conj(ref)

    # Eq. 11: W(τ) = Σ_k z(k) e^{-j 2π f τ}; the FFT over the uniform f-grid evaluates it at
    # τ_m = m / (Δf · npad) (circular in τ with period 1 / Δf).
    df = f[1] - f[0]
    npad = nf * pad
    power = (np.abs(np.fft.fft(z, n=npad, axis=-1)) ** 2).sum(axis=0)      # (n_ch, npad)
    tau_step = 1.0 / (df * npad)
    bin_delay = 1.0 / (nf * df)                                            # one range bin, in delay
    m = np.arange(npad)
    tau_grid = np.where(m < npad / 2, m, m - npad) * tau_step
    search = np.abs(tau_grid) <= max_delay_bins * bin_delay
    mi = _refined_peak(power, search)
    mi = np.where(mi >= npad / 2, mi - npad, mi)
    total_delay = mi * tau_step                                            # T_v, seconds

    steer = np.exp(-2j * np.pi * (f - f_ref)[None, :] * total_delay[:, None])     # (n_ch, nf)
    zc = z * steer[None]
    g_raw = zc.sum(axis=(0, 2)) / np.sum(np.abs(ref) ** 2, axis=(0, 2))
    coherence = np.abs(zc.sum(axis=(0, 2))) / np.maximum(np.abs(zc).sum(axis=(0, 2)), np.finfo(float).tiny)
    resid = np.angle(zc / g_raw[None, :, None])
    weights = np.abs(zc)
    resid_rms = np.sqrt((weights * resid ** 2).sum(axis=(0, 2)) / np.maximum(weights.sum(axis=(0, 2)), 1e-300))
    if g_raw[reference_channel] == 0:
        raise ValueError(f"reference_channel {reference_channel} has no signal from the target")
    gains = g_raw / g_raw[reference_channel]
    gains[reference_channel] = 1.0                     # exactly, not 1 + 1e-17j
    mean_delay = float(total_delay.mean())
    diagnostics = {
        "coherence": coherence.tolist(),
        "residual_phase_rms_rad": resid_rms.tolist(),
        "n_frames": int(n_frames),
        "range_bin_delay_s": float(bin_delay),
        "triangulation": None if tri is None else tri.to_dict(),
    }
    return CalibrationParams(
        gains=gains,
        delays_s=total_delay - mean_delay,
        range_bias_m=C * mean_delay / 2,
        target_m=np.asarray(target, float).copy(),
        ref_freq_hz=f_ref,
        reference_channel=int(reference_channel),
        diagnostics=diagnostics,
    )


# ---------------------------------------------------------------------------------------- apply

def apply_calibration(samples: np.ndarray, params: CalibrationParams, freqs_hz: np.ndarray, *,
                      channel_axis: int = 1, freq_axis: int = -1, gains: bool = True, delays: bool = True,
                      bias: bool = True) -> np.ndarray:
    """Remove the channel errors of ``params`` from wavenumber-domain samples.

    Multiplies channel ``v`` by ``exp(-j 2π (f - f_ref) D_v) / G_v`` with ``D_v`` the parts selected
    (``delays_s[v]`` and/or ``2 range_bias_m / c``) and ``G_v = gains[v]`` (or 1). The result equals the
    ideal signal up to one complex constant common to every channel (the normalisation).

    Parameters
    ----------
    samples : array_like, complex
        Any shape with a channel axis of length ``params.n_channels`` and a frequency axis of
        length ``len(freqs_hz)``.
    params : CalibrationParams
    freqs_hz : array_like, shape (nf,)
        Frequencies of ``samples`` (they may differ from the calibration scan's, e.g. gated).
    channel_axis, freq_axis : int, optional
        Axes of ``samples`` (default 1 and -1: ``(n_frames, n_channels, nf)``).
    gains, delays, bias : bool, optional
        Which parts to remove. After firmware that applied the gains of
        :meth:`CalibrationParams.comp_line`, use ``gains=False`` (plus ``bias=False`` if it also removed
        the bias from the profiles); the delays are host-only.

    Returns
    -------
    ndarray, complex
        A new array; ``samples`` is not modified.

    Raises
    ------
    ValueError
        Wrong axis lengths, non-finite input, or identical axes.
    """
    if not isinstance(params, CalibrationParams):
        raise ValueError(f"params: expected CalibrationParams, got {type(params).__name__}")
    x = _finite_array("samples", samples)
    f = _finite_array("freqs_hz", freqs_hz, complex_ok=False).astype(float)
    if f.ndim != 1:
        raise ValueError(f"freqs_hz: expected a 1-D array, got shape {f.shape}")
    ca = _axis("channel_axis", channel_axis, x.ndim)
    fa = _axis("freq_axis", freq_axis, x.ndim)
    if ca == fa:
        raise ValueError(f"channel_axis and freq_axis are the same axis ({ca})")
    if x.shape[ca] != params.n_channels:
        raise ValueError(f"samples: channel axis {ca} has length {x.shape[ca]}, params have {params.n_channels} channels")
    if x.shape[fa] != f.size:
        raise ValueError(f"samples: frequency axis {fa} has length {x.shape[fa]}, freqs_hz has {f.size}")
    delay = np.zeros(params.n_channels)
    if delays:
        delay = delay + params.delays_s
    if bias:
        delay = delay + 2 * params.range_bias_m / C
    corr = np.exp(-2j * np.pi * delay[:, None] * (f - params.ref_freq_hz)[None, :])      # (n_ch, nf)
    if gains:
        corr = corr / params.gains[:, None]
    if ca > fa:
        corr = corr.T
    shape = [1] * x.ndim
    shape[ca] = params.n_channels
    shape[fa] = f.size
    return x * corr.reshape(shape)


def _axis(name: str, axis: int, ndim: int) -> int:
    if not isinstance(axis, (int, np.integer)) or not -ndim <= axis < ndim:
        raise ValueError(f"{name}: {axis!r} is out of range for an array with {ndim} dimensions")
    return int(axis) % ndim
