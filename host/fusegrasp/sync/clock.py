"""Map a device clock (radar ticks, arm timestamps) onto host time (docs/design.md §3 "Timing").

A message stamped ``d`` seconds on the device clock (ticks / tick rate) arrives at host time
``h = offset + (1 + drift) · d + latency + airtime + jitter``, where airtime is the UART time of the
frame (bytes × 10 / baud, known), latency the constant part of the transport and jitter ≥ 0. We fit
``offset`` and ``drift`` to the lower envelope of ``h − airtime`` (the least-delayed messages), which is
robust to jitter's one-sided tail; the constant latency left in ``offset`` is indistinguishable from a
clock offset here and is removed later from the data itself (``fusegrasp.sync.latency``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ClockModel:
    """host_time = offset_s + (1 + drift) · device_time  (device_time in seconds since device zero)."""
    offset_s: float
    drift: float
    device_t0_s: float          # reference for numerical conditioning
    residual_rms_s: float       # rms of (h − airtime − model): how far plain receive times stray from the model
    residual_max_s: float       # largest such residual (the worst jitter a receive-time stamp would carry)
    n: int

    def to_host(self, device_time_s: np.ndarray) -> np.ndarray:
        d = np.asarray(device_time_s, float) - self.device_t0_s
        return self.offset_s + (1.0 + self.drift) * d

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("offset_s", "drift", "device_t0_s", "residual_rms_s",
                                              "residual_max_s", "n")}


def fit_clock(device_time_s: np.ndarray, host_rx_time_s: np.ndarray, airtime_s: np.ndarray | float = 0.0,
              *, envelope_quantile: float = 0.1, window: int = 200) -> ClockModel:
    """Fit a :class:`ClockModel` to matched device stamps and host receive times.

    Parameters
    ----------
    device_time_s : (n,) device timestamps in seconds (radar: ticks / tick rate; arm: its own stamps).
    host_rx_time_s : (n,) host receive time of the same messages (seconds, host clock).
    airtime_s : scalar or (n,) transfer time to subtract (UART airtime of each frame).
    envelope_quantile : share of the least-delayed messages per window used for the fit.
    window : messages per window when picking the lower envelope.

    Raises
    ------
    ValueError
        For mismatched lengths, fewer than 3 messages, NaNs, or device times that do not increase.
    """
    d = np.asarray(device_time_s, float)
    h = np.asarray(host_rx_time_s, float) - np.broadcast_to(np.asarray(airtime_s, float), np.shape(host_rx_time_s))
    if d.shape != h.shape or d.ndim != 1:
        raise ValueError(f"device and host times must be matching 1-D arrays, got {d.shape} and {h.shape}")
    if d.size < 3:
        raise ValueError(f"need at least 3 timestamped messages to fit a clock, got {d.size}")
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(h))):
        raise ValueError("timestamps contain NaN or inf")
    if np.any(np.diff(d) <= 0):
        bad = int(np.argmax(np.diff(d) <= 0))
        raise ValueError(f"device timestamps do not increase at message {bad + 1} ({d[bad]:.6f} -> {d[bad + 1]:.6f} s)")
    t0 = d[0]
    x = d - t0
    # first pass: least squares; then keep the lower envelope in each window and refit
    A = np.stack([np.ones_like(x), x], axis=1)
    coef, *_ = np.linalg.lstsq(A, h, rcond=None)
    keep = np.zeros(d.size, bool)
    for start in range(0, d.size, window):
        sl = slice(start, min(start + window, d.size))
        r = h[sl] - A[sl] @ coef
        thr = np.quantile(r, envelope_quantile)
        keep[sl] = r <= thr
    coef, *_ = np.linalg.lstsq(A[keep], h[keep], rcond=None)
    # shift onto the envelope: the least-delayed messages define the offset
    r = h - A @ coef
    coef[0] += np.quantile(r, 0.01)
    r = h - A @ coef
    return ClockModel(float(coef[0]), float(coef[1] - 1.0), float(t0), float(np.sqrt(np.mean(r ** 2))),
                      float(np.max(np.abs(r))), int(d.size))
