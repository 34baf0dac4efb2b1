"""Range-gated profiles back to wavenumber samples, and the inverse (docs/design.md §3 "Gated profiles back to k").

The firmware windows each chirp's N fast-time samples, takes the N_fft-point range FFT with NumPy's sign
convention ``X[m] = sum_n w[n] x[n] exp(-j 2 pi m n / N_fft)`` and streams only the M bins
``X[b0 : b0 + M]`` (the range gate). A target at range R sits at bin ``m = f_b N_fft / F_s`` with
``f_b = 2 R K / c``, so the gate keeps every target between the ranges of bins b0 and b0 + M - 1.

Keeping only the gate's bins and inverting the DFT at M evenly spaced fast-time instants
``n_i = i N_fft / M`` (i = 0 … M-1) rebuilds M samples of the windowed chirp::

    s_g[i] = exp(+j 2 pi b0 i / M) * IFFT_M(X[b0 : b0 + M])[i] * M / N_fft  ≈  w[n_i] x[n_i]

(the inverse DFT of the gated spectrum, evaluated at n_i, where the full inverse DFT's kernel
``exp(+j 2 pi (b0 + q) n_i / N_fft)`` factors into the modulation ``exp(+j 2 pi b0 i / M)`` and an M-point
inverse DFT). The only error is the target's spectral leakage past the gate's edges. The rebuilt samples
sit at the frequencies ``f(n_i)`` (``derive(cfg).gate_freqs_hz``): a uniform wavenumber grid with M points
over the full band, so the SAR image keeps the full range resolution, with a range ambiguity of M bins
(the gate's own length) and the window's taper over k.
"""
from __future__ import annotations

from numbers import Integral

import numpy as np
import scipy.fft as sfft

__all__ = ["gated_bins_to_wavenumber", "range_gate", "wavenumber_to_gated_bins"]


def _check(a, first_bin, n_fft, axis, what):
    arr = np.asarray(a)
    if arr.ndim == 0:
        raise ValueError(f"{what} must have at least one dimension (the gate axis)")
    if not np.issubdtype(arr.dtype, np.number):
        raise ValueError(f"{what} must be numeric; got dtype {arr.dtype}")
    if isinstance(axis, (bool, np.bool_)) or not isinstance(axis, (Integral, np.integer)) \
            or not -arr.ndim <= axis < arr.ndim:
        raise ValueError(f"axis {axis!r} is out of range for {what} with {arr.ndim} dimension(s)")
    m = arr.shape[axis]
    for name, v in (("first_bin", first_bin), ("n_fft", n_fft)):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (Integral, np.integer)):
            raise ValueError(f"{name} must be an integer; got {v!r}")
    first_bin, n_fft = int(first_bin), int(n_fft)
    if m < 1:
        raise ValueError(f"{what} has no samples along axis {axis}")
    if n_fft < m:
        raise ValueError(f"n_fft ({n_fft}) must be at least the gate length M ({m})")
    if first_bin < 0 or first_bin + m > n_fft:
        raise ValueError(f"gate bins {first_bin} … {first_bin + m - 1} must lie inside 0 … {n_fft - 1}")
    return arr, m, first_bin, n_fft


def _modulation(m: int, first_bin: int, ndim: int, axis: int, sign: float) -> np.ndarray:
    i = np.arange(m)
    mod = np.exp(sign * 2j * np.pi * ((first_bin * i) % m) / m)
    shape = [1] * ndim
    shape[axis] = m
    return mod.reshape(shape)


def gated_bins_to_wavenumber(bins, first_bin, n_fft, axis=-1) -> np.ndarray:
    """Rebuild M wavenumber (fast-time) samples from M gated range-FFT bins.

    Parameters
    ----------
    bins : array_like, complex
        Gated bins ``X[first_bin : first_bin + M]`` of an ``n_fft``-point range FFT (NumPy's sign,
        unnormalised), M along ``axis``.
    first_bin : int
        Index b0 of the gate's first bin.
    n_fft : int
        Length of the range FFT (N_fft; the number of ADC samples N on the IWR6843 firmware).
    axis : int, optional
        The gate axis (default last).

    Returns
    -------
    samples : ndarray, complex128, same shape as ``bins``
        ``s_g[i] = exp(+j 2 pi b0 i / M) IFFT_M(X[b0 : b0 + M])[i] M / N_fft ≈ w[n_i] x[n_i]`` at the
        fast-time instants ``n_i = i N_fft / M``, i.e. at the frequencies ``derive(cfg).gate_freqs_hz``.

    Raises
    ------
    ValueError
        If the gate does not fit in ``0 … n_fft - 1``, n_fft < M, or axis is out of range.

    Notes
    -----
    Exact for a windowed chirp whose spectrum lies entirely inside the gate; otherwise the leakage past
    the gate aliases in. A point target in the middle of a 16-bin gate with the Hann window rebuilds to
    ≈ 1e-3 relative error (tests/test_gated.py states the measured value).
    """
    arr, m, b0, n = _check(bins, first_bin, n_fft, axis, "bins")
    out = sfft.ifft(arr.astype(np.complex128, copy=False), axis=axis)
    out *= _modulation(m, b0, arr.ndim, axis, +1.0) * (m / n)
    return out


def wavenumber_to_gated_bins(samples, first_bin, n_fft, axis=-1) -> np.ndarray:
    """Gated range-FFT bins whose rebuild is ``samples``: the exact inverse of :func:`gated_bins_to_wavenumber`.

    ``X[b0 + q] = (N_fft / M) FFT_M(exp(-j 2 pi b0 i / M) s[i])[q]``, q = 0 … M-1. Used by the simulator to
    produce the firmware's gated output from M windowed samples ``w[n_i] x[n_i]`` at the gate's
    frequencies, without synthesising all N_fft bins. Range content outside the gate aliases into it
    (modulo M bins), as it would not on the device.

    Parameters
    ----------
    samples : array_like, complex
        M windowed fast-time samples at ``n_i = i N_fft / M`` along ``axis``.
    first_bin, n_fft, axis
        As for :func:`gated_bins_to_wavenumber`.

    Returns
    -------
    bins : ndarray, complex128, same shape as ``samples``
    """
    arr, m, b0, n = _check(samples, first_bin, n_fft, axis, "samples")
    tmp = arr.astype(np.complex128) * _modulation(m, b0, arr.ndim, axis, -1.0)
    out = sfft.fft(tmp, axis=axis, overwrite_x=True)
    out *= n / m
    return out


def range_gate(samples, first_bin, num_bins, *, window=None, axis=-1) -> np.ndarray:
    """Reference for the firmware's window + range FFT + gate (without its DC removal and S-G filter).

    Parameters
    ----------
    samples : array_like, complex
        N fast-time ADC samples along ``axis`` (complex baseband, ``∝ exp(+j 2 pi f_b n / F_s)``).
    first_bin, num_bins : int
        The gate: bins ``first_bin … first_bin + num_bins - 1`` of the N-point FFT.
    window : array_like, shape (N,), optional
        Fast-time window ``w[n]`` (e.g. ``derive(cfg).window()``); default rectangular.
    axis : int, optional
        Fast-time axis (default last).

    Returns
    -------
    bins : ndarray, complex128
        ``X[first_bin : first_bin + num_bins]`` with ``X[m] = sum_n w[n] x[n] exp(-j 2 pi m n / N)``.
    """
    arr = np.asarray(samples)
    if arr.ndim == 0 or not np.issubdtype(arr.dtype, np.number):
        raise ValueError("samples must be a numeric array with a fast-time axis")
    if isinstance(axis, (bool, np.bool_)) or not isinstance(axis, (Integral, np.integer)) \
            or not -arr.ndim <= axis < arr.ndim:
        raise ValueError(f"axis {axis!r} is out of range for samples with {arr.ndim} dimension(s)")
    n = arr.shape[axis]
    for name, v in (("first_bin", first_bin), ("num_bins", num_bins)):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (Integral, np.integer)):
            raise ValueError(f"{name} must be an integer; got {v!r}")
    if num_bins < 1 or first_bin < 0 or first_bin + num_bins > n:
        raise ValueError(f"gate bins {first_bin} … {first_bin + num_bins - 1} must lie inside 0 … {n - 1}")
    x = arr.astype(np.complex128)
    if window is not None:
        w = np.asarray(window, np.float64)
        if w.shape != (n,):
            raise ValueError(f"window must have shape ({n},) (the fast-time length); got {w.shape}")
        shape = [1] * arr.ndim
        shape[axis] = n
        x = x * w.reshape(shape)
    spec = sfft.fft(x, axis=axis, overwrite_x=True)
    return np.take(spec, np.arange(first_bin, first_bin + num_bins), axis=axis)
