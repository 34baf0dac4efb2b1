"""Procedural table-top textures: the paper's backgrounds (none, simple, complex — hard cardboard
with wall stickers, §VI-D — and a fourth, "more"), plus two held-out families for the test set.

A texture is a linear-RGB image over the table (1 mm per pixel by default), indexed
``tex[iy, ix]`` with ``x = -L/2 + (ix + 0.5)·pitch`` (world x) and the same for y; the renderer
samples it where (refracted) rays hit the table, so transparent objects distort it. Textures are
pure functions of ``(name, rng)``.
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter

__all__ = ["BACKGROUNDS", "TRAIN_BACKGROUNDS", "TEST_BACKGROUNDS", "background_texture"]

TRAIN_BACKGROUNDS = ("none", "simple", "complex", "more")
TEST_BACKGROUNDS = ("dots", "marble")
BACKGROUNDS = TRAIN_BACKGROUNDS + TEST_BACKGROUNDS


def _grid(n: int, pitch: float):
    c = (np.arange(n) + 0.5) * pitch - n * pitch / 2
    return np.meshgrid(c, c)


def background_texture(name: str, rng: np.random.Generator, *, size_m: float = 0.5,
                       pitch_m: float = 1e-3) -> np.ndarray:
    """Linear-RGB texture (n, n, 3) float32 in [0, 1] over a ``size_m`` square table.

    Parameters
    ----------
    name : str
        One of :data:`BACKGROUNDS`.
    rng : numpy.random.Generator
        Colours, orientations and placements of the pattern.
    """
    if name not in BACKGROUNDS:
        raise ValueError(f"unknown background {name!r}; known: {BACKGROUNDS}")
    n = int(round(size_m / pitch_m))
    x, y = _grid(n, pitch_m)
    base = rng.uniform(0.45, 0.8) * np.array([1.0, rng.uniform(0.92, 1.0), rng.uniform(0.82, 0.98)])
    tex = np.broadcast_to(base, (n, n, 3)).copy()
    # every board: faint low-frequency shading (fibres, dirt) — no texture a stereo matcher can use
    tex *= 1 + 0.02 * gaussian_filter(rng.standard_normal((n, n)), 25)[..., None] * 10
    if name == "simple":                   # broad stripes in two colours
        ang = rng.uniform(0, np.pi)
        period = rng.uniform(0.04, 0.08)
        u = x * np.cos(ang) + y * np.sin(ang)
        c2 = rng.uniform(0.1, 0.9, 3)
        tex = np.where(((u / period) % 1.0 < 0.5)[..., None], tex, c2)
    elif name == "complex":                # poster-like: many coloured blobs and lines
        for _ in range(40):
            cx, cy = rng.uniform(-size_m / 2, size_m / 2, 2)
            a, b = rng.uniform(0.005, 0.05, 2)
            th = rng.uniform(0, np.pi)
            u = (x - cx) * np.cos(th) + (y - cy) * np.sin(th)
            v = -(x - cx) * np.sin(th) + (y - cy) * np.cos(th)
            tex[(u / a) ** 2 + (v / b) ** 2 < 1] = rng.uniform(0.05, 0.95, 3)
        for _ in range(25):
            th = rng.uniform(0, np.pi)
            off = rng.uniform(-size_m / 2, size_m / 2)
            d = np.abs(x * np.cos(th) + y * np.sin(th) - off)
            tex[d < rng.uniform(0.001, 0.004)] = rng.uniform(0.0, 1.0, 3)
    elif name == "more":                   # wood grain with small print: fine texture everywhere
        th = rng.uniform(0, np.pi)
        u = x * np.cos(th) + y * np.sin(th)
        warp = gaussian_filter(rng.standard_normal((n, n)), 12) * 60
        grain = 0.5 + 0.5 * np.sin(2 * np.pi * (u / 0.006 + warp))
        wood = np.array([0.55, 0.36, 0.2]) * rng.uniform(0.7, 1.2)
        tex = wood * (0.7 + 0.3 * grain[..., None])
        ink = gaussian_filter(rng.standard_normal((n, n)), 1.2) > 0.35
        tex[ink] *= 0.25
    elif name == "dots":                   # held out: polka dots on a coloured board
        period = rng.uniform(0.02, 0.035)
        r = period * rng.uniform(0.2, 0.35)
        gx, gy = (x / period) % 1.0 - 0.5, (y / period + 0.5 * np.floor(x / period)) % 1.0 - 0.5
        tex = np.where((np.hypot(gx, gy) * period < r)[..., None], rng.uniform(0.0, 1.0, 3), tex)
    elif name == "marble":                 # held out: veined stone
        f = gaussian_filter(rng.standard_normal((n, n)), 20) * 40 + gaussian_filter(rng.standard_normal((n, n)), 4) * 6
        vein = np.abs(np.sin(x * 40 + f))
        tex = tex * (0.6 + 0.4 * vein[..., None] ** 0.3)
    return np.clip(tex, 0, 1).astype(np.float32)
