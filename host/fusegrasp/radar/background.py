"""Workspace background cancellation (paper appendix B, step 3).

The arm first sweeps the empty workspace; that scan is the background. Three ways to remove it,
chosen by a mode string checked up front:

``"complex"`` (default) — coherent subtraction of the wavenumber samples, per aperture position,
    channel and frequency, *before* imaging. Imaging is linear, so ``image(scan - empty) =
    image(scan) - image(empty)``: the table, the TX→RX coupling and any fixed clutter cancel
    exactly, with no interference term, and the result can still be focused and calibrated. It
    requires the two scans to be position-aligned on the same aperture grid (same frame ↔ same
    position). The residual of a background return shifted by δ in range is
    ``|1 - e^{j 2 k δ}| = 2 |sin(k δ)|`` of its amplitude (:func:`coherent_residual_fraction`):
    26 % (-12 dB) for δ = 0.1 mm at 62 GHz, 5 % (-26 dB) for 20 µm. Lateral misregistration does not
    matter for the coupling (position-independent) or for a flat table's specular return (always
    straight below), only for discrete clutter. Hence the default: when the arm repeats the raster
    (same commanded grid, the sync step puts both scans on it) this is the only mode that removes the
    table completely, which is what the paper's figure needs (the table return is strong and close
    to the objects).
``"image"`` — subtract the empty scan's *magnitude image* from the object scan's magnitude image
    (the paper's wording). Robust to sub-millimetre misregistration (a magnitude image hardly changes
    when shifted by a fraction of its resolution), but where background and object overlap
    ``|a + b| - |a|`` lies anywhere in ``[-|b|, |b|]`` depending on their phase difference: interference
    remains. Use it when positions do not repeat. Negative values are clipped to 0 by default.
``"static"`` — remove what is the same at every aperture position: the mean over the aperture axes,
    per channel and frequency. That removes the coupling and the specular return of a flat table
    parallel to the aperture exactly, needs no separate empty scan (it can be estimated from the
    object scan itself) and no alignment; it also removes the aperture mean of each target (small for
    a target whose phase varies over the aperture). The slow-time "clutter removal" of TI's demos.

All functions are pure; inputs are not modified.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusegrasp.config import C

__all__ = ["MODES", "Background", "coherent_residual_fraction", "estimate_background", "subtract_background"]

#: Valid background modes (the first is the default).
MODES = ("complex", "image", "static")


def _check_mode(mode: str) -> str:
    if mode not in MODES:
        raise ValueError(f"mode: {mode!r} is not one of {MODES}")
    return mode


def _finite(name: str, value) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype == object or not np.issubdtype(arr.dtype, np.number):
        raise ValueError(f"{name}: expected a numeric array, got dtype {arr.dtype}")
    if not np.all(np.isfinite(arr)):
        bad = int(arr.size - np.count_nonzero(np.isfinite(arr)))
        raise ValueError(f"{name}: {bad} non-finite value(s) (NaN or inf)")
    return arr


def _axes(name: str, axes, ndim: int) -> tuple[int, ...]:
    axes = (axes,) if isinstance(axes, (int, np.integer)) else tuple(axes)
    out = []
    for a in axes:
        if not isinstance(a, (int, np.integer)) or not -ndim <= a < ndim:
            raise ValueError(f"{name}: axis {a!r} is out of range for an array with {ndim} dimensions")
        out.append(int(a) % ndim)
    if len(set(out)) != len(out) or not out:
        raise ValueError(f"{name}: expected distinct axes, got {axes!r}")
    return tuple(sorted(out))


def coherent_residual_fraction(shift_m: float | np.ndarray, freq_hz: float = 62e9) -> float | np.ndarray:
    """Fraction of a background return left by coherent subtraction when it moved ``shift_m`` in range.

    ``|1 - e^{j 2 k δ}| = 2 |sin(k δ)|`` with ``k = 2π f / c`` (range = half the round-trip path).
    """
    k = 2 * np.pi * np.asarray(freq_hz, float) / C
    return 2 * np.abs(np.sin(k * np.asarray(shift_m, float)))


@dataclass(frozen=True, eq=False)
class Background:
    """An estimated background (the output of :func:`estimate_background`).

    Attributes
    ----------
    mode : str
        One of :data:`MODES`; :func:`subtract_background` uses it.
    data : ndarray
        ``"complex"``: complex samples, the shape of a scan. ``"image"``: a real magnitude image.
        ``"static"``: complex, the scan's shape with size 1 along ``aperture_axes``.
    positions_m : ndarray or None
        Aperture positions of the empty scan (``"complex"`` only), for the alignment check.
    n_scans : int
        Number of empty scans averaged.
    aperture_axes : tuple of int
        The axes averaged in ``"static"`` mode (empty otherwise).
    """
    mode: str
    data: np.ndarray
    positions_m: np.ndarray | None = None
    n_scans: int = 1
    aperture_axes: tuple[int, ...] = ()


def estimate_background(empty: np.ndarray, *, mode: str = "complex", scan_axis: int | None = None,
                        positions_m: np.ndarray | None = None,
                        aperture_axes: int | tuple[int, ...] = 0) -> Background:
    """Background from a scan (or repeated scans) of the empty workspace.

    Parameters
    ----------
    empty : array_like
        ``"complex"`` and ``"static"``: complex wavenumber samples, e.g. ``(n_frames, n_channels, nf)``
        (calibrated or not — but treat the object scan the same way). ``"image"``: a radar image of the
        empty workspace (complex or magnitude), e.g. ``(ny, nx)``.
    mode : {"complex", "image", "static"}, optional
        See the module docstring. Default ``"complex"``.
    scan_axis : int, optional
        Axis of ``empty`` that stacks repeated empty scans; they are averaged (complex mean for
        ``"complex"``/``"static"``, mean magnitude for ``"image"``) and the axis is dropped. Repeats
        must be position-aligned too.
    positions_m : array_like, optional
        ``"complex"`` only: the empty scan's aperture positions, shape ``lead + (3,)`` where ``lead``
        is a prefix of the (averaged) data's shape, e.g. ``(n_frames, 3)`` or
        ``(n_frames, n_channels, 3)``. Stored for :func:`subtract_background`'s alignment check.
    aperture_axes : int or tuple of int, optional
        ``"static"`` only: the axes over which the background is constant (default 0, the frames),
        counted after ``scan_axis`` is dropped.

    Returns
    -------
    Background

    Raises
    ------
    ValueError
        Unknown mode, non-finite data, bad axes, positions of the wrong shape.
    """
    _check_mode(mode)
    x = _finite("empty", empty)
    n_scans = 1
    if scan_axis is not None:
        (sa,) = _axes("scan_axis", scan_axis, x.ndim)
        n_scans = x.shape[sa]
        if n_scans < 1:
            raise ValueError("empty: scan_axis has length 0")
        x = np.abs(x).mean(axis=sa) if mode == "image" else x.mean(axis=sa)
    if x.ndim < 1 or x.size == 0:
        raise ValueError(f"empty: expected a non-empty array, got shape {x.shape}")
    pos = None
    if positions_m is not None:
        if mode != "complex":
            raise ValueError(f"positions_m: only used in mode 'complex', not {mode!r}")
        pos = _check_positions("positions_m", positions_m, x.shape)
    if mode == "complex":
        return Background("complex", np.array(x, dtype=complex), pos, n_scans)
    if mode == "image":
        return Background("image", np.abs(x) if scan_axis is None else np.array(x, float), None, n_scans)
    ax = _axes("aperture_axes", aperture_axes, x.ndim)
    return Background("static", np.asarray(x, complex).mean(axis=ax, keepdims=True), None, n_scans, ax)


def _check_positions(name: str, positions, data_shape: tuple[int, ...]) -> np.ndarray:
    p = _finite(name, positions)
    if np.iscomplexobj(p):
        raise ValueError(f"{name}: expected real positions")
    lead = p.shape[:-1]
    if p.ndim < 2 or p.shape[-1] != 3 or tuple(data_shape[:len(lead)]) != lead:
        raise ValueError(f"{name}: expected shape (..., 3) whose leading dimensions prefix the data shape "
                         f"{tuple(data_shape)}, got {p.shape}")
    return np.array(p, float)


def subtract_background(data: np.ndarray, background: Background, *, positions_m: np.ndarray | None = None,
                        max_misregistration_m: float = 0.1e-3, clip: bool = True) -> np.ndarray:
    """Remove ``background`` from a scan (or, in ``"image"`` mode, from its image).

    Parameters
    ----------
    data : array_like
        ``"complex"``: complex samples of the object scan, the same shape as ``background.data``
        (same aperture grid, same frame order). ``"image"``: the object scan's image (complex or
        magnitude), the background image's shape. ``"static"``: complex samples whose shape matches
        ``background.data`` except along its aperture axes.
    background : Background or array_like
        From :func:`estimate_background`; its ``mode`` selects the method. A plain array is taken
        as a ``"complex"`` background (``estimate_background(array)``), the common case of
        subtracting an aligned empty scan.
    positions_m : array_like, optional
        ``"complex"``: the object scan's positions. When both scans carry positions, the largest
        distance between corresponding positions must not exceed ``max_misregistration_m``.
    max_misregistration_m : float, optional
        Alignment tolerance (default 0.1 mm, where coherent subtraction leaves up to ~26 % of a
        return that moved in range; see :func:`coherent_residual_fraction`).
    clip : bool, optional
        ``"image"``: clip negative differences to 0 (default True).

    Returns
    -------
    ndarray
        ``"complex"``/``"static"``: complex samples; ``"image"``: a real magnitude image. A new array.

    Raises
    ------
    ValueError
        Shape mismatch, non-finite data, misaligned positions, a background that is neither a
        Background nor an array.
    """
    if not isinstance(background, Background):
        if isinstance(background, (np.ndarray, list, tuple)):
            background = estimate_background(_finite("background", background), mode="complex")
        else:
            raise ValueError("background: expected a Background from estimate_background or an array, "
                             f"got {type(background).__name__}")
    _check_mode(background.mode)
    x = _finite("data", data)
    bg = background.data
    if background.mode == "complex":
        if x.shape != bg.shape:
            raise ValueError(f"data: shape {x.shape} differs from the background's {bg.shape}; complex subtraction "
                             "needs both scans on the same aperture grid (use mode 'image' otherwise)")
        if positions_m is not None and background.positions_m is not None:
            p = _check_positions("positions_m", positions_m, x.shape)
            if p.shape != background.positions_m.shape:
                raise ValueError(f"positions_m: shape {p.shape} differs from the background's {background.positions_m.shape}")
            worst = float(np.max(np.linalg.norm(p - background.positions_m, axis=-1)))
            if worst > max_misregistration_m:
                left = float(coherent_residual_fraction(worst))
                raise ValueError(
                    f"positions_m: the scans are misaligned by up to {worst * 1e3:.3f} mm (> {max_misregistration_m * 1e3:.3f} mm); "
                    f"coherent subtraction could leave up to {100 * min(left, 2):.0f} % of the background; "
                    "re-scan on the same grid or use mode 'image'")
        return x - bg
    if background.mode == "image":
        if x.shape != bg.shape:
            raise ValueError(f"data: image shape {x.shape} differs from the background image's {bg.shape}")
        out = np.abs(x) - bg
        return np.maximum(out, 0.0) if clip else out
    # static
    ok = x.ndim == bg.ndim and all(b == 1 or b == n for b, n in zip(bg.shape, x.shape))
    ok = ok and all(x.shape[a] == n for a, n in enumerate(bg.shape) if a not in background.aperture_axes)
    if not ok:
        raise ValueError(f"data: shape {x.shape} does not match the static background {bg.shape} "
                         f"(aperture axes {background.aperture_axes})")
    return x - bg
