"""Ranging and triangulation of a point target (paper §III-A-2, the least-squares position fit).

:func:`measure_ranges` finds the strongest target's range in each wavenumber-domain profile;
:func:`triangulate_point_target` fits its position (and a range bias common to all channels) to the
ranges seen from many aperture positions. :mod:`.calibration` builds the channel calibration on them;
:mod:`fusegrasp.sync.latency` uses them for a first guess of the target. Conventions as in
:mod:`.calibration` ("range" is half the round-trip path).

Triangulation conditioning
--------------------------
From ranges alone, a planar aperture at height ``h`` above the target sees
``d(ρ) = sqrt(h² + ρ²) + b ≈ (h + b) + ρ² / (2 h)``: the constant term cannot tell the height from the
bias; only the curvature of the hyperbola ``1 / (2 h)`` over the aperture separates them. For a
square aperture of side L with K positions and range noise σ_d the height's standard error is about
``σ_h ≈ 2 h² σ_d · 9.5 / (L² √K)`` (9.5 = √90 from the spread of ρ² over the square): it falls with
the *square* of the aperture size. At h = 0.4 m, σ_d = 0.1 mm (pose noise) and 31 × 24 positions:
≈ 9 mm over the 3.7 × 2.8 cm imaging pitch, 0.44 mm over 15 × 15 cm, 0.18 mm over 24 × 24 cm; the
default 161 × 88 raster (19.5 × 10.6 cm) gives ≈ 0.09 mm. :class:`TriangulationResult` reports the
standard errors and the height–bias correlation from the Jacobian so a caller can see when a
calibration scan is too small. The positions need not be dense (no imaging happens here): a coarse
raster over a wide area is best (docs/calibration.md has the table).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from fusegrasp.config import C

__all__ = ["TriangulationResult", "measure_ranges", "triangulate_point_target"]

_WINDOWS = ("hann", "rect")


# ---------------------------------------------------------------------------------------- checks

def _finite_array(name: str, value: Any, *, complex_ok: bool = True) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
        raise ValueError(f"{name}: expected a numeric array, got dtype {arr.dtype}")
    if not complex_ok and np.iscomplexobj(arr):
        raise ValueError(f"{name}: expected real values, got a complex array")
    if not np.all(np.isfinite(arr)):
        bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        raise ValueError(f"{name}: {bad} non-finite value(s) (NaN or inf)")
    return arr


def _check_freqs(freqs_hz: Any, nf: int | None = None) -> np.ndarray:
    f = _finite_array("freqs_hz", freqs_hz, complex_ok=False).astype(float)
    if f.ndim != 1 or f.size < 2:
        raise ValueError(f"freqs_hz: expected a 1-D array of at least 2 frequencies, got shape {f.shape}")
    if nf is not None and f.size != nf:
        raise ValueError(f"freqs_hz has {f.size} frequencies but the samples' frequency axis has {nf}")
    df = np.diff(f)
    if np.any(df <= 0) or np.ptp(df) > 1e-6 * abs(df.mean()):
        raise ValueError("freqs_hz: frequencies must be uniformly spaced and increasing")
    return f


def _check_window(window: str) -> None:
    if window not in _WINDOWS:
        raise ValueError(f"window: {window!r} is not one of {_WINDOWS}")


def _check_pad(pad_factor: int) -> int:
    if int(pad_factor) != pad_factor or pad_factor < 1:
        raise ValueError(f"pad_factor: expected a positive integer, got {pad_factor!r}")
    return int(pad_factor)


def _parabolic_peak(y_m1: np.ndarray, y_0: np.ndarray, y_p1: np.ndarray) -> np.ndarray:
    """Offset in (-0.5, 0.5) of the vertex of the parabola through (-1, y_m1), (0, y_0), (1, y_p1)."""
    den = y_m1 - 2 * y_0 + y_p1
    with np.errstate(divide="ignore", invalid="ignore"):
        off = np.where(den < 0, 0.5 * (y_m1 - y_p1) / den, 0.0)
    return np.clip(off, -0.5, 0.5)


def _refined_peak(power: np.ndarray, search: np.ndarray | None = None) -> np.ndarray:
    """Fractional index of the maximum of ``power`` along its last axis (circular), log-parabola refined.

    ``search`` (boolean, last-axis length) restricts where the maximum may be.
    """
    p = np.asarray(power, float)
    n = p.shape[-1]
    masked = p if search is None else np.where(search, p, -np.inf)
    i0 = np.argmax(masked, axis=-1)
    tiny = np.finfo(float).tiny
    take = lambda i: np.log(np.maximum(np.take_along_axis(p, (i % n)[..., None], -1)[..., 0], tiny))
    off = _parabolic_peak(take(i0 - 1), take(i0), take(i0 + 1))
    return i0 + off


# ---------------------------------------------------------------------------------------- ranges

def measure_ranges(samples: np.ndarray, freqs_hz: np.ndarray, *, pad_factor: int = 16,
                   window: str = "hann", range_window_m: tuple[float, float] | None = None) -> np.ndarray:
    """Range of the strongest target in each range profile.

    The profile is the zero-padded FFT over the wavenumber samples (a target ``e^{+j 2 k R}`` lands at
    a positive bin, NumPy's forward sign); its peak is refined by a three-point parabola through the
    log-magnitude.

    Parameters
    ----------
    samples : array_like, complex, shape (..., nf)
        Wavenumber-domain samples; the last axis is frequency.
    freqs_hz : array_like, shape (nf,)
        Uniform, increasing sample frequencies in Hz.
    pad_factor : int, optional
        Zero-padding factor of the FFT (16: a padded bin is 1/16 of a range bin; the parabola then
        leaves a bias far below 1e-3 of a range bin).
    window : {"hann", "rect"}, optional
        Taper over k before the FFT (suppresses sidelobes of nearby clutter).
    range_window_m : (float, float), optional
        Only look for the peak between these ranges (metres). The profile is periodic in range with
        period ``c / (2 Δf)`` (``Δf`` the frequency step; 16 × 4.16 cm for a 16-bin gate): a range
        outside ``[0, c / (2 Δf))`` is reported modulo that period, shifted into ``range_window_m``
        when one is given.

    Returns
    -------
    ranges_m : ndarray, float, shape (...)
        Half the round-trip path (metres) of the strongest target in each profile.

    Raises
    ------
    ValueError
        Non-finite samples or frequencies, non-uniform frequencies, mismatched lengths, an unknown
        window, or an empty search window.
    """
    x = _finite_array("samples", samples)
    if x.ndim < 1:
        raise ValueError("samples: expected an array whose last axis is frequency")
    f = _check_freqs(freqs_hz, x.shape[-1])
    _check_window(window)
    pad = _check_pad(pad_factor)
    nf = f.size
    df = f[1] - f[0]
    unamb = C / (2 * df)                              # range period of the profile
    npad = nf * pad
    taper = np.hanning(nf + 2)[1:-1] if window == "hann" else np.ones(nf)
    power = np.abs(np.fft.fft(x * taper, n=npad, axis=-1)) ** 2
    r_bin = unamb / npad                              # range step of a padded bin
    search = None
    lo = 0.0
    if range_window_m is not None:
        lo, hi = (float(v) for v in range_window_m)
        if not hi > lo:
            raise ValueError(f"range_window_m: expected (low, high) with high > low, got {range_window_m!r}")
        r = lo + np.mod(np.arange(npad) * r_bin - lo, unamb)   # each bin's range, mapped into [lo, lo + unamb)
        search = r <= hi
        if not np.any(search):
            raise ValueError(f"range_window_m {range_window_m!r} contains no profile bin")
    m = _refined_peak(power, search)
    return lo + np.mod(m * r_bin - lo, unamb)


# ---------------------------------------------------------------------------------------- triangulation

@dataclass(frozen=True, eq=False)
class TriangulationResult:
    """Result of :func:`triangulate_point_target`.

    Attributes
    ----------
    position_m : ndarray, shape (3,)
        Target position (world frame, metres).
    range_bias_m : float
        Fitted range bias (measured minus geometric range); 0 when ``fit_bias=False``.
    residual_rms_m : float
        RMS of the range residuals at the solution.
    position_std_m : ndarray, shape (3,)
        Standard errors of the position from the Jacobian and the residual RMS.
    range_bias_std_m : float
        Standard error of the bias (0 when not fitted).
    z_bias_correlation : float
        Correlation of the height and bias estimates (near ±1: the aperture is too small to tell a
        height change from a delay; 0 when the bias is not fitted).
    """
    position_m: np.ndarray
    range_bias_m: float
    residual_rms_m: float
    position_std_m: np.ndarray
    range_bias_std_m: float
    z_bias_correlation: float

    def to_dict(self) -> dict:
        return {
            "position_m": [float(v) for v in self.position_m],
            "range_bias_m": float(self.range_bias_m),
            "residual_rms_m": float(self.residual_rms_m),
            "position_std_m": [float(v) for v in self.position_std_m],
            "range_bias_std_m": float(self.range_bias_std_m),
            "z_bias_correlation": float(self.z_bias_correlation),
        }


def triangulate_point_target(ranges_m: np.ndarray, phase_centres_m: np.ndarray, *, fit_bias: bool = True,
                             initial: np.ndarray | None = None, loss: str = "linear",
                             f_scale_m: float = 1e-3) -> TriangulationResult:
    """Least-squares position of a point target from ranges measured at known positions.

    Solves ``min Σ_i (|p - c_i| + b - d_i)²`` over ``p`` (and the common range bias ``b`` when
    ``fit_bias``) with :func:`scipy.optimize.least_squares` — the paper's
    ``(x_k - x̂)² + (y_k - ŷ)² + (z_k - ẑ)² = d_k²`` with an offset term.

    A bias common to all ranges looks like a height change; for a planar aperture the two are told
    apart only by the curvature of the range hyperbola over the aperture (module docstring,
    "Triangulation conditioning"). Use a wide aperture; check ``position_std_m`` and
    ``z_bias_correlation``.

    Parameters
    ----------
    ranges_m : array_like, shape (K,)
        Measured range (half round-trip path) at each position, metres.
    phase_centres_m : array_like, shape (K, 3)
        Monostatic phase centre of each measurement (world frame, metres).
    fit_bias : bool, optional
        Also fit a range bias common to all measurements (default True).
    initial : array_like, shape (3,) or (4,), optional
        Starting position (and bias). By default: the position with the smallest range, moved
        that range along -z (the radar looks down at a target below the aperture; a planar
        aperture cannot tell the target from its mirror image above, so pass ``initial`` for any
        other geometry).
    loss : str, optional
        Passed to :func:`scipy.optimize.least_squares` (e.g. ``"cauchy"`` if some ranges may be
        from the wrong peak).
    f_scale_m : float, optional
        Residual scale of a robust ``loss`` (metres, default 1 mm: residuals well above it count as
        outliers). Ignored for ``"linear"``.

    Returns
    -------
    TriangulationResult

    Raises
    ------
    ValueError
        Mismatched shapes, non-finite values, or fewer positions than unknowns.
    """
    d = _finite_array("ranges_m", ranges_m, complex_ok=False).astype(float).ravel()
    c = _finite_array("phase_centres_m", phase_centres_m, complex_ok=False).astype(float)
    if c.ndim != 2 or c.shape[1] != 3:
        raise ValueError(f"phase_centres_m: expected shape (K, 3), got {c.shape}")
    if c.shape[0] != d.size:
        raise ValueError(f"ranges_m has {d.size} values but phase_centres_m has {c.shape[0]} positions")
    n_par = 4 if fit_bias else 3
    if d.size < n_par + 1:
        raise ValueError(f"ranges_m: need more than {n_par} positions to fit {n_par} unknowns, got {d.size}")
    if initial is None:
        i = int(np.argmin(d))
        x0 = np.array([c[i, 0], c[i, 1], c[i, 2] - d[i], 0.0])
    else:
        x0 = _finite_array("initial", initial, complex_ok=False).astype(float).ravel()
        if x0.size not in (3, 4):
            raise ValueError(f"initial: expected 3 (position) or 4 (position, bias) values, got {x0.size}")
        x0 = np.append(x0, 0.0) if x0.size == 3 else x0
    x0 = x0[:n_par]

    def residuals(q: np.ndarray) -> np.ndarray:
        r = np.linalg.norm(c - q[:3], axis=1) - d
        return r + q[3] if fit_bias else r

    def jacobian(q: np.ndarray) -> np.ndarray:
        diff = q[:3] - c
        u = diff / np.linalg.norm(diff, axis=1, keepdims=True)
        return np.hstack([u, np.ones((d.size, 1))]) if fit_bias else u

    if not f_scale_m > 0:
        raise ValueError(f"f_scale_m: expected a positive scale in metres, got {f_scale_m!r}")
    sol = least_squares(residuals, x0, jac=jacobian, loss=loss, f_scale=f_scale_m, x_scale="jac",
                        xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
    res = residuals(sol.x)
    rms = float(np.sqrt(np.mean(res ** 2)))
    jac = jacobian(sol.x)
    dof = max(d.size - n_par, 1)
    sigma2 = float(res @ res) / dof
    try:
        cov = np.linalg.inv(jac.T @ jac) * sigma2
        std = np.sqrt(np.maximum(np.diag(cov), 0.0))
        corr = float(cov[2, 3] / (std[2] * std[3])) if fit_bias and std[2] > 0 and std[3] > 0 else 0.0
    except np.linalg.LinAlgError:
        std = np.full(n_par, np.inf)
        corr = 1.0 if fit_bias else 0.0
    return TriangulationResult(
        position_m=sol.x[:3].copy(),
        range_bias_m=float(sol.x[3]) if fit_bias else 0.0,
        residual_rms_m=rms,
        position_std_m=std[:3].copy(),
        range_bias_std_m=float(std[3]) if fit_bias else 0.0,
        z_bias_correlation=corr,
    )


