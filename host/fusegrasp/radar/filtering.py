"""Savitzky–Golay filtering on the host (paper §III-A-2: "an S-G filter is further applied to remove DC
and high-frequency components").

The firmware runs DC removal and an S-G filter over fast time before the range FFT
(``sgFilterCfg <window_length> <polyorder>``; 0 disables it). The host needs the same operation when
it processes raw-ADC sessions, and S-G smoothing of range profiles. This module is a thin wrapper
of :func:`scipy.signal.savgol_filter` that accepts complex data (real and imaginary parts are
filtered separately — the filter is linear and real); coefficients come from
:func:`scipy.signal.savgol_coeffs`, which is not re-wrapped here.
"""
from __future__ import annotations

import numpy as np
from scipy.signal import savgol_filter

__all__ = ["fast_time_filter", "savgol"]


def savgol(data: np.ndarray, window_length: int, polyorder: int, *, axis: int = -1, deriv: int = 0,
           delta: float = 1.0, mode: str = "interp", cval: float = 0.0) -> np.ndarray:
    """Savitzky–Golay filter of real or complex ``data`` along ``axis``.

    Parameters are those of :func:`scipy.signal.savgol_filter` (``mode`` one of ``"mirror"``,
    ``"constant"``, ``"nearest"``, ``"wrap"``, ``"interp"``; SciPy checks it and the window).

    Returns
    -------
    ndarray
        Filtered copy, same shape; complex if ``data`` is complex.

    Raises
    ------
    ValueError
        Non-finite data, or whatever SciPy rejects (window longer than the data in ``"interp"``
        mode, ``polyorder >= window_length``, unknown mode).
    """
    x = np.asarray(data)
    if not np.all(np.isfinite(x)):
        raise ValueError("data: non-finite value(s) (NaN or inf)")
    kw = dict(window_length=window_length, polyorder=polyorder, deriv=deriv, delta=delta, axis=axis, mode=mode,
              cval=cval)
    if np.iscomplexobj(x):
        return savgol_filter(x.real, **kw) + 1j * savgol_filter(x.imag, **kw)
    return savgol_filter(x, **kw)


def fast_time_filter(adc: np.ndarray, window_length: int, polyorder: int, *, axis: int = -1,
                     remove_dc: bool = True, mode: str = "interp") -> np.ndarray:
    """Host mirror of the firmware's fast-time pre-processing: DC removal, then S-G smoothing.

    Parameters
    ----------
    adc : array_like, real or complex
        Raw ADC samples, fast time along ``axis`` (e.g. ``(n_frames, n_channels, n_samples)``).
    window_length, polyorder : int
        As ``processing.sg_window_length`` / ``sg_polyorder`` of the configuration;
        ``window_length == 0`` disables the S-G stage (the config's convention).
    axis : int, optional
        Fast-time axis (default last).
    remove_dc : bool, optional
        Subtract the mean along ``axis`` first (default True).
    mode : str, optional
        Edge handling, passed to :func:`scipy.signal.savgol_filter`.

    Returns
    -------
    ndarray
        A filtered copy.
    """
    x = np.asarray(adc)
    if not np.all(np.isfinite(x)):
        raise ValueError("adc: non-finite value(s) (NaN or inf)")
    if remove_dc:
        x = x - x.mean(axis=axis, keepdims=True)
    if window_length == 0:
        return np.array(x, copy=True)
    return savgol(x, window_length, polyorder, axis=axis, mode=mode)
