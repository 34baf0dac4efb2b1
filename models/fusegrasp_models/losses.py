"""Training loss of the paper, Eq. 12–13: L = L_d + α L_KL + β L_sn (α = 0.1, β = 0.01).

Every term is a **sum over pixels (latent elements) per image**, as Eq. 12 writes it, averaged over
the batch. Eq. 12 states no unit for the depth error, and the unit sets the balance against the KL
term: we read L_d as a Gaussian log-likelihood, the squared error in units of a depth noise
``depth_sigma_m`` (default 1 cm). With the error in metres (σ = 1 m) the KL term outweighs L_d and
the CVAE collapses (mu ≈ 0, σ ≈ 1: the decoder's output no longer depends on its input, and the
radar has nothing to correct); with σ = 1 cm the latent carries the scene. A KL warm-up
(:func:`kl_warmup_scale`, used by runs from scratch) guards the first steps. Eq. 12 writes L_d against the *input* depth D̂; we
read that as the ground truth (a loss against the raw input would teach the network to copy it).

* ``L_d``: squared depth error / σ² over the valid pixels (ground truth inside the valid depth range
  [lo, hi], default the paper's [0.3, 0.6] m).
* ``L_sn``: 1 − cos between the surface normals of prediction and ground truth, the normals being the
  cross product of the back-projected point map's gradients along height and width (pinhole
  intrinsics of the 320 × 240 input), over pixels whose ground truth and both forward neighbours are
  valid.
* ``L_KL``: KL divergence of N(mu, exp(logvar)) from N(0, 1), (0 for networks without a latent).

:func:`check_depth_range` compares the range with the capture height.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import torch

__all__ = ["LossConfig", "valid_pixels", "depth_loss", "normal_loss", "kl_loss", "total_loss", "check_depth_range",
           "surface_normals", "kl_warmup_scale"]


@dataclass
class LossConfig:
    """Loss weights, valid depth range (metres) and the intrinsics of the 320 × 240 input (pixels)."""
    alpha: float = 0.1
    beta: float = 0.01
    depth_sigma_m: float = 0.01
    transparent_weight: float = 1.0
    depth_lo_m: float = 0.3
    depth_hi_m: float = 0.6
    fx: float = 306.0
    fy: float = 305.5
    cx: float = 156.75
    cy: float = 118.75

    def to_dict(self) -> dict:
        return asdict(self)


def check_depth_range(cfg: LossConfig, capture_height_m: float, max_object_height_m: float = 0.16,
                      min_object_height_m: float = 0.02) -> list[str]:
    """Check the valid depth range against the capture geometry (camera ``capture_height_m`` above
    the table, looking down).

    Returns
    -------
    list of str: notes (e.g. the table plane lying on the range's edge, so about half its pixels drop
    out of the loss).

    Raises
    ------
    ValueError
        The range excludes object surfaces (between the tallest and the lowest object top), or lo ≥ hi.
    """
    lo, hi = cfg.depth_lo_m, cfg.depth_hi_m
    if not lo < hi:
        raise ValueError(f"valid depth range [{lo}, {hi}] m is empty")
    top, low = capture_height_m - max_object_height_m, capture_height_m - min_object_height_m
    if lo > top or hi < low:
        raise ValueError(f"valid depth range [{lo}, {hi}] m excludes object surfaces at {top:.3f}…{low:.3f} m "
                         f"(capture height {capture_height_m} m, objects {min_object_height_m}…{max_object_height_m} m)")
    notes = []
    if abs(hi - capture_height_m) < 0.02:
        notes.append(f"the table plane (depth ≈ {capture_height_m} m) lies on the range's upper edge {hi} m: "
                     "about half of the table pixels are excluded from the loss (the paper's choice)")
    elif hi < capture_height_m:
        notes.append(f"the table plane ({capture_height_m} m) is outside the range: only objects enter the loss")
    return notes


def valid_pixels(gt: torch.Tensor, cfg: LossConfig) -> torch.Tensor:
    """Bool (B, 1, H, W): ground truth inside [lo, hi]."""
    return (gt >= cfg.depth_lo_m) & (gt <= cfg.depth_hi_m)


def depth_loss(pred, gt, valid, sigma_m: float) -> torch.Tensor:
    """Squared depth error in units of ``sigma_m`` (dimensionless: a Gaussian likelihood), summed over
    ``valid`` pixels (or weighted by a float ``valid``) per image, mean over the batch."""
    e = ((pred - gt) / sigma_m) ** 2
    return (e * valid).sum() / pred.shape[0]


def surface_normals(depth: torch.Tensor, cfg: LossConfig) -> torch.Tensor:
    """Unnormalised normals (B, 3, H−1, W−1): (∂P/∂h) × (∂P/∂w) of the back-projected points P."""
    B, _, H, W = depth.shape
    v = torch.arange(H, dtype=depth.dtype, device=depth.device).view(1, 1, H, 1)
    u = torch.arange(W, dtype=depth.dtype, device=depth.device).view(1, 1, 1, W)
    P = torch.cat([(u - cfg.cx) / cfg.fx * depth, (v - cfg.cy) / cfg.fy * depth, depth], 1)
    dh = P[:, :, 1:, :-1] - P[:, :, :-1, :-1]
    dw = P[:, :, :-1, 1:] - P[:, :, :-1, :-1]
    return torch.cross(dh, dw, dim=1)


def normal_loss(pred, gt, valid, cfg: LossConfig) -> torch.Tensor:
    """1 − cos(n_pred, n_gt) summed over pixels whose own and forward neighbours' GT are valid
    (per image, mean over the batch)."""
    v = valid[:, :, :-1, :-1] & valid[:, :, 1:, :-1] & valid[:, :, :-1, 1:]
    npred, ngt = surface_normals(pred, cfg), surface_normals(gt, cfg)
    cos = torch.nn.functional.cosine_similarity(npred, ngt, dim=1, eps=1e-12).unsqueeze(1)
    return ((1 - cos) * v).sum() / pred.shape[0]


def kl_loss(mu, logvar) -> torch.Tensor:
    """KL(N(mu, e^logvar) ‖ N(0, 1)) summed over latent elements per image, mean over the batch."""
    return -0.5 * torch.sum(1 + logvar - mu ** 2 - logvar.exp()) / mu.shape[0]


def kl_warmup_scale(step: int, warmup_steps: int) -> float:
    """KL weight factor at optimiser step ``step`` (0-based): linear from 0 to 1 over ``warmup_steps``
    (1 throughout when ``warmup_steps`` ≤ 0).

    Why: with the full α from the first step, the KL term can pull every latent to the prior before
    the decoder has learnt to read it (posterior collapse: mu ≈ 0, σ ≈ 1, one mean depth image
    whatever the input). Annealing the KL weight from zero is the usual guard (Bowman et al.,
    "Generating Sentences from a Continuous Space", CoNLL 2016). It does not replace the loss unit: with
    L_d in metres the CVAE collapses with a warm-up too (``depth_sigma_m`` sets the balance).
    """
    if warmup_steps <= 0:
        return 1.0
    return min(1.0, step / warmup_steps)


def total_loss(out: dict, gt: torch.Tensor, cfg: LossConfig, kl_scale: float = 1.0,
               transparent: torch.Tensor | None = None) -> tuple[torch.Tensor, dict]:
    """Eq. 13. ``out`` is a network's output dict; ``gt`` (B, 1, H, W) metres; ``kl_scale`` (0…1)
    multiplies α during a KL warm-up (:func:`kl_warmup_scale`); ``transparent`` (B, 1, H, W) bool: where
    ``cfg.transparent_weight`` ≠ 1, L_d counts those pixels that many times (1 = the paper's sum).

    Returns
    -------
    (loss, parts) with ``parts`` = floats ``depth``, ``normal``, ``kl``, ``total``.
    """
    valid = valid_pixels(gt, cfg)
    weight = valid.to(gt.dtype)
    if cfg.transparent_weight != 1.0:
        if transparent is None:
            raise ValueError("LossConfig.transparent_weight needs the transparent mask")
        weight = weight * (1 + (cfg.transparent_weight - 1) * transparent.to(gt.dtype))
    ld = depth_loss(out["depth"], gt, weight, cfg.depth_sigma_m)
    ln = normal_loss(out["depth"], gt, valid, cfg)
    lk = kl_loss(out["mu"], out["logvar"]) if "mu" in out else torch.zeros((), dtype=gt.dtype)
    loss = ld + kl_scale * cfg.alpha * lk + cfg.beta * ln
    return loss, {k: float(v.detach()) for k, v in (("depth", ld), ("normal", ln), ("kl", lk), ("total", loss))}
