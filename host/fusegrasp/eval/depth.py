"""Depth completion metrics with TransCG semantics (docs/design.md §6, paper §V-B).

Every metric is computed on the pixels of one image that are inside ``mask`` (the transparent
region) *and* have valid ground truth (finite, > 0), then averaged over the images that have at least
one such pixel. Depths are in metres; δ thresholds are percentages of pixels with
``max(pred / gt, gt / pred) < δ`` for δ = 1.05, 1.10, 1.25 (a prediction ≤ 0 or non-finite never
counts as within δ; a non-finite one's error is taken against 0 m).

On the same pixels the values are TransCG's (its masked metrics). Where TransCG differs — a negative
prediction counts within δ there, a non-finite prediction outside the mask drops the image from its
RMSE / MAE / REL, an image set without a valid pixel scores 0, ground truth below 1 cm is left out —
the choices here and the reasons are in docs/datasets.md, "Depth metrics beside TransCG's".
"""
from __future__ import annotations

import numpy as np

__all__ = ["DEPTH_METRIC_KEYS", "depth_metrics", "depth_metrics_per_image"]

DEPTH_METRIC_KEYS = ("rmse", "mae", "rel", "d105", "d110", "d125")


def _as_batch(a, name):
    a = np.asarray(a)
    if a.ndim == 2:
        a = a[None]
    if a.ndim != 3:
        raise ValueError(f"{name} must be (H, W) or (B, H, W); got shape {a.shape}")
    return a


def depth_metrics_per_image(pred, gt, mask) -> dict:
    """Per-image metrics.

    Parameters
    ----------
    pred, gt : array_like, (H, W) or (B, H, W)
        Predicted and ground-truth depth in metres (``gt`` ≤ 0 or non-finite = no ground truth).
    mask : array_like of bool, same shape
        Region to evaluate (the transparent-object mask).

    Returns
    -------
    dict
        ``rmse``, ``mae``, ``rel``, ``d105``, ``d110``, ``d125``: float arrays (B,), NaN for an image
        without a single evaluated pixel; ``pixels``: int array (B,), evaluated pixels per image.
    """
    p = _as_batch(pred, "pred").astype(np.float64)
    g = _as_batch(gt, "gt").astype(np.float64)
    m = _as_batch(mask, "mask").astype(bool)
    if not (p.shape == g.shape == m.shape):
        raise ValueError(f"pred {p.shape}, gt {g.shape} and mask {m.shape} must have the same shape")
    valid = m & np.isfinite(g) & (g > 0)
    pf = np.where(np.isfinite(p), p, 0.0)
    n = valid.sum(axis=(1, 2))
    err = np.where(valid, pf - g, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        nn = np.where(n > 0, n, np.nan)
        out = {"rmse": np.sqrt((err ** 2).sum(axis=(1, 2)) / nn),
               "mae": np.abs(err).sum(axis=(1, 2)) / nn,
               "rel": np.where(valid, np.abs(err) / np.where(valid, g, 1.0), 0.0).sum(axis=(1, 2)) / nn}
        ratio = np.where(valid & (pf > 0), np.maximum(pf / np.where(valid, g, 1.0), np.where(valid, g, 1.0)
                                                       / np.where(pf > 0, pf, 1.0)), np.inf)
        for key, d in (("d105", 1.05), ("d110", 1.10), ("d125", 1.25)):
            out[key] = 100.0 * (valid & (ratio < d)).sum(axis=(1, 2)) / nn
    out["pixels"] = n.astype(int)
    return out


def depth_metrics(pred, gt, mask) -> dict:
    """TransCG depth metrics, per image then averaged over images (docs/design.md §6).

    Parameters
    ----------
    pred, gt : array_like, (H, W) or (B, H, W)
        Predicted and ground-truth depth in metres.
    mask : array_like of bool, same shape
        Transparent region; pixels without valid ground truth are left out as well.

    Returns
    -------
    dict
        ``rmse``, ``mae`` (m), ``rel`` (fraction), ``d105``, ``d110``, ``d125`` (%), each the mean over
        the images with at least one evaluated pixel; NaN when no image has one.
    """
    per = depth_metrics_per_image(pred, gt, mask)
    has = per["pixels"] > 0
    return {k: (float(np.mean(per[k][has])) if has.any() else float("nan")) for k in DEPTH_METRIC_KEYS}
