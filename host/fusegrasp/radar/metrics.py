"""Radar image quality metrics (paper Sec. V-A): entropy, mainlobe width, PSLR, an object's outer diameter.

Conventions: images are indexed ``image[j, i]`` at ``(x[i], y[j])`` (the grid of :func:`.sar.image_grid`),
complex or magnitude; every metric works on the magnitude ``|image|`` (amplitude, not power). dB levels
are amplitude dB: ``20 log10(|I| / |I_peak|)``, so -3 dB is ``|I| = 0.708 |I_peak|`` (half power) and
-6 dB is ``|I| = 0.501 |I_peak|``. Edges are located by linear interpolation of the amplitude between the
last sample above a level and the first below it; the peak is the sampled maximum, so sample the image
finely (``rma(..., upsample=4)``) when the mainlobe spans only a few pixels.
"""
from __future__ import annotations

import math
from numbers import Real

import numpy as np

__all__ = ["image_entropy", "mainlobe_width", "outer_diameter", "peak_index", "pslr_db"]


def _magnitude(image, name="image", ndim=2) -> np.ndarray:
    a = np.asarray(image)
    if not np.issubdtype(a.dtype, np.number):
        raise ValueError(f"{name} must be numeric; got dtype {a.dtype}")
    if ndim is not None and a.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-D (ny, nx); got shape {a.shape}")
    if a.size == 0:
        raise ValueError(f"{name} is empty")
    m = np.abs(a).astype(np.float64)
    if not np.all(np.isfinite(m)):
        raise ValueError(f"{name} contains NaN or inf")
    return m


def _coords(name, v, n) -> np.ndarray:
    c = np.asarray(v, dtype=np.float64)
    if c.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},) to match the image; got {c.shape}")
    if not np.all(np.isfinite(c)) or (n > 1 and np.any(np.diff(c) <= 0)):
        raise ValueError(f"{name} must be finite and strictly increasing")
    return c


def _peak(m: np.ndarray, peak) -> tuple[int, int]:
    if peak is None:
        return tuple(int(v) for v in np.unravel_index(np.argmax(m), m.shape))
    try:
        j, i = (int(v) for v in peak)
    except (TypeError, ValueError):
        raise ValueError(f"peak must be an index pair (iy, ix); got {peak!r}") from None
    if not (0 <= j < m.shape[0] and 0 <= i < m.shape[1]):
        raise ValueError(f"peak {(j, i)} is outside the image of shape {m.shape}")
    if m[j, i] <= 0:
        raise ValueError(f"the image is zero at peak {(j, i)}")
    return j, i


def _level(level_db) -> float:
    if not isinstance(level_db, (Real, np.floating, np.integer)) or isinstance(level_db, bool) \
            or not math.isfinite(level_db) or level_db >= 0:
        raise ValueError(f"level must be a finite negative dB value; got {level_db!r}")
    return 10.0 ** (float(level_db) / 20.0)


def peak_index(image) -> tuple[int, int]:
    """Index ``(iy, ix)`` of the largest magnitude of a 2-D image."""
    return _peak(_magnitude(image), None)


def image_entropy(image, *, base=None) -> float:
    """Shannon entropy of the normalised intensity of an image (lower = better focused).

    ``E = -sum p log p`` with ``p = |I|² / sum |I|²`` over every pixel (terms with p = 0 count 0), the
    image-entropy focus measure used in SAR autofocus and in the paper's Sec. V-A-2 (6.70 → 5.92).

    Parameters
    ----------
    image : array_like
        Complex or magnitude image, any shape (all elements count).
    base : float, optional
        Logarithm base: None (default) for natural log (nats), 2 for bits.

    Returns
    -------
    float
        Between 0 (all energy in one pixel) and ``log(image.size)`` (uniform intensity).

    Notes
    -----
    The value depends on the number of pixels and on the field of view, so compare entropies only
    between images on the same grid.
    """
    m = _magnitude(image, ndim=None)
    p = m.ravel() ** 2
    total = p.sum()
    if total <= 0:
        raise ValueError("image is all zero: entropy undefined")
    p = p[p > 0] / total
    e = float(-np.sum(p * np.log(p)))
    if base is not None:
        if not isinstance(base, (Real, np.floating, np.integer)) or isinstance(base, bool) or base <= 0 \
                or base == 1:
            raise ValueError(f"base must be a positive number other than 1, or None; got {base!r}")
        e /= math.log(base)
    return e


def _edges(profile: np.ndarray, coords: np.ndarray, idx: int, thresh: float) -> tuple[float, float]:
    """Interpolated coordinates where ``profile`` first falls below ``thresh`` left and right of ``idx``."""
    out = []
    for step in (-1, +1):
        k = idx
        while 0 <= k + step < profile.size and profile[k + step] >= thresh:
            k += step
        if not 0 <= k + step < profile.size:
            raise ValueError("the mainlobe reaches the image edge before falling to the level; widen the "
                             "field of view (rma pad_to) or move the peak")
        a, b = profile[k], profile[k + step]           # a >= thresh > b
        t = (a - thresh) / (a - b)
        out.append(coords[k] + t * (coords[k + step] - coords[k]))
    return out[0], out[1]


def mainlobe_width(image, x, y, *, peak=None, level_db=-3.0) -> tuple[float, float]:
    """Mainlobe width (m) along x and along y through a peak, at ``level_db`` below it (default 3 dB).

    Parameters
    ----------
    image : array_like, shape (ny, nx)
        Complex or magnitude image on the grid ``(y, x)``.
    x, y : array_like, shape (nx,), (ny,)
        Increasing pixel coordinates (m).
    peak : (int, int), optional
        Index ``(iy, ix)`` of the peak to measure; default the image's maximum.
    level_db : float, optional
        Amplitude level in dB below the peak (negative); -3 dB is half power, the resolution convention
        of ``0.886 λ z0 / (2 L)``.

    Returns
    -------
    width_x, width_y : float
        Distance between the two interpolated crossings of the level on the row (x) and the column (y)
        through the peak.

    Raises
    ------
    ValueError
        If the mainlobe reaches the image edge before falling to the level, or on bad inputs.
    """
    m = _magnitude(image)
    xc = _coords("x", x, m.shape[1])
    yc = _coords("y", y, m.shape[0])
    j, i = _peak(m, peak)
    thresh = _level(level_db) * m[j, i]
    lx, rx = _edges(m[j, :], xc, i, thresh)
    ly, ry = _edges(m[:, i], yc, j, thresh)
    return rx - lx, ry - ly


def _pslr_1d(profile: np.ndarray, idx: int) -> float:
    lo = idx
    while lo > 0 and profile[lo - 1] <= profile[lo]:
        lo -= 1
    hi = idx
    while hi < profile.size - 1 and profile[hi + 1] <= profile[hi]:
        hi += 1
    side = np.concatenate([profile[:lo], profile[hi + 1:]])
    if side.size == 0:
        raise ValueError("no sidelobe on the cut: the mainlobe's nulls are not inside the image")
    return 20.0 * math.log10(max(float(side.max()), np.finfo(float).tiny) / profile[idx])


def pslr_db(image, *, peak=None) -> tuple[float, float]:
    """Peak sidelobe ratio (dB) along x and along y through a peak.

    The mainlobe runs from the peak to the first local minimum (null) on each side of the cut; the PSLR
    is ``20 log10(max sidelobe / peak)`` over the rest of the cut (≈ -13.3 dB for an unweighted
    aperture, ≈ -31.5 dB with a Hann window).

    Parameters
    ----------
    image : array_like, shape (ny, nx)
        Complex or magnitude image.
    peak : (int, int), optional
        Index ``(iy, ix)`` of the peak; default the image's maximum.

    Returns
    -------
    pslr_x, pslr_y : float
        Negative numbers in dB (lower is better).

    Raises
    ------
    ValueError
        If a cut has no sample beyond the mainlobe's nulls.
    """
    m = _magnitude(image)
    j, i = _peak(m, peak)
    return _pslr_1d(m[j, :], i), _pslr_1d(m[:, i], j)


def outer_diameter(image, x, y, *, threshold_db=-6.0, roi=None, axis="x") -> float:
    """Outer diameter (m) of a round object along the scan direction, from its radar image (Sec. V-A-1).

    The object's profile along ``axis`` is the largest amplitude over the other axis (inside ``roi``):
    for a round object (a bowl's rim images as a ring or a disc) its extent is the chord through the
    centre. The diameter is the distance between the profile's outermost samples at or above
    ``threshold_db`` relative to the object's peak, each edge refined by linear interpolation of the
    amplitude to the threshold. Breaks in the rim's image (uneven brightness round the ring) do not
    matter; other objects and strong clutter must be kept out with ``roi``.

    Parameters
    ----------
    image : array_like, shape (ny, nx)
        Complex or magnitude image on the grid ``(y, x)``.
    x, y : array_like, shape (nx,), (ny,)
        Increasing pixel coordinates (m).
    threshold_db : float, optional
        Edge level relative to the object's peak, amplitude dB (negative; default -6 dB = half amplitude).
    roi : (x_min, x_max, y_min, y_max), optional
        Box (m) holding the object and nothing else bright; default the whole image.
    axis : {'x', 'y'}, optional
        Direction of the diameter (default 'x', the arm's scan direction).

    Returns
    -------
    float
        Estimated outer diameter (m).

    Raises
    ------
    ValueError
        If the object reaches the edge of the image or ROI at the threshold, the ROI holds no pixel or
        no signal, or on bad inputs.

    Notes
    -----
    The image's point-spread function widens the object: the estimate exceeds the true outer diameter
    by about the point-target mainlobe width at ``threshold_db`` along ``axis`` (``mainlobe_width(...,
    level_db=threshold_db)``; ≈ 1.2 λ z0 / (2 L), 6 mm along x for the default scan at -6 dB).
    """
    if axis not in ("x", "y"):
        raise ValueError(f"axis must be one of 'x', 'y'; got {axis!r}")
    m = _magnitude(image)
    xc = _coords("x", x, m.shape[1])
    yc = _coords("y", y, m.shape[0])
    if roi is not None:
        try:
            x0, x1, y0, y1 = (float(v) for v in roi)
        except (TypeError, ValueError):
            raise ValueError(f"roi must be (x_min, x_max, y_min, y_max) in metres; got {roi!r}") from None
        cols = np.flatnonzero((xc >= x0) & (xc <= x1))
        rows = np.flatnonzero((yc >= y0) & (yc <= y1))
        if cols.size == 0 or rows.size == 0:
            raise ValueError(f"roi {roi!r} holds no pixel of the image")
        m = m[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
        xc, yc = xc[cols[0]:cols[-1] + 1], yc[rows[0]:rows[-1] + 1]
    prof, coords = (m.max(axis=0), xc) if axis == "x" else (m.max(axis=1), yc)
    peak = prof.max()
    if peak <= 0:
        raise ValueError("no signal in the image (or roi)")
    thresh = _level(threshold_db) * peak
    above = np.flatnonzero(prof >= thresh)
    lo, hi = int(above[0]), int(above[-1])
    if lo == 0 or hi == prof.size - 1:
        raise ValueError(f"the object reaches the edge of the image (or roi) along {axis} at {threshold_db} dB; "
                         "widen the field of view (rma pad_to) or the roi")
    left = coords[lo] + (prof[lo] - thresh) / (prof[lo] - prof[lo - 1]) * (coords[lo - 1] - coords[lo])
    right = coords[hi] + (prof[hi] - thresh) / (prof[hi] - prof[hi + 1]) * (coords[hi + 1] - coords[hi])
    return float(right - left)
