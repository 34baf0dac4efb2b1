"""SAR image formation on a planar, monostatic, uniformly sampled aperture.

Two image formers share one data model and one output grid (docs/design.md §3, §6):

* :func:`rma` — the range migration algorithm of the paper (Eq. 8): a 2-D FFT over the aperture for each
  wavenumber, a phase shift ``exp(-j kz z0)`` to the image plane, a sum over wavenumbers and one inverse
  2-D FFT. Fast; the one the host uses.
* :func:`backprojection` — the direct matched-filter sum over every aperture position and frequency.
  Slow (O(pixels × positions × frequencies)); the reference the fast path is checked against.

Conventions
-----------
Data model (docs/design.md §6). ``data[j, i, n]`` is the monostatic-equivalent sample at aperture position
``(x[i], y[j], 0)`` and frequency ``freqs[n]``::

    s(x_i, y_j, f_n) = sum_p g_p * exp(+1j * (2 pi f_n / c) * 2 * R),   R = |(x_i, y_j, 0) - p|

i.e. axis order (y, x, f), phase sign ``+j 2 k R`` with ``k = 2 pi f / c`` (paper Eq. 3), no amplitude
fall-off. ``x`` and ``y`` are uniform and increasing (metres), ``freqs`` uniform (Hz); the image plane is
``z = z0`` (metres, > 0, measured from the aperture plane towards the scene).

Output grid. By default the image is sampled on the aperture's own grid: ``image[j, i]`` is the
reflectivity at ``(x[i], y[j], z0)``. ``pad_to`` widens the field of view on the same pitch (the aperture
sits in the middle of the larger grid) and ``upsample`` refines the pitch by an integer factor;
:func:`image_grid` (from the options) and :func:`image_coordinates` (from an image's shape)
return the coordinates of any such grid. Both image formers use that same grid.

Matched filter and scale. Back-projection is ``sum_{i,j,n} w_ij s_ijn exp(-1j 2 k_n R_ij(pixel))``, so a
unit point target focused on a pixel gives ``sum(w) * nf`` (real, positive). The RMA is Eq. 8 with each
wavenumber's term scaled by ``pi z0 / (1j k dx dy)`` (the stationary-phase amplitude of the plane-wave
spectrum of a spherical wave): a unit point target then gives ``≈ sum_ij w_ij z0² / R_ij²`` per
frequency, i.e. the back-projection value up to the obliquity factor (≈ 0.97 for the default
aperture), with the same phase.

State: none that changes results. :func:`rma` keeps a bounded LRU cache of its phase factors
(:func:`set_phase_cache_limit`, :func:`clear_phase_cache`). docs/sar.md has the derivation and numbers.
"""
from __future__ import annotations

import math
import os
import threading
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from numbers import Integral, Real

import numpy as np
import scipy.fft as sfft

from ..constants import C


#: Aperture windows accepted by name (``None`` is the same as ``"rect"``)
WINDOWS = ("rect", "hann", "hamming", "blackman")
#: Arithmetic precisions of :func:`rma`
PRECISIONS = ("single", "double")

#: Relative tolerance on the spacing of x, y and freqs (``|diff - mean diff| <= tol * |mean diff|``)
UNIFORM_RTOL = 1e-6

#: Working-set target of one chunk of wavenumbers in :func:`rma` (bytes per thread, per array)
_CHUNK_BYTES = 4 << 20
#: Working-set target of one block of aperture positions × pixels in :func:`backprojection` (elements)
_BP_BLOCK_ELEMENTS = 1 << 21
#: The FFT period of each axis spans at least this many image depths, so that the periodic copies of a
#: target lie at least z0 away from it (rma Notes: their point-spread tails pull its peak)
_WRAP_DEPTHS = 1.0
#: ... but at most this many times the output size (bounds the cost of depths far beyond the aperture's size)
_WRAP_MAX_FACTOR = 8
#: Back-projection recomputes exp(-j 2 k R) exactly every this many frequencies (bounds recurrence drift)
_BP_RESYNC = 64

__all__ = ["C", "PHASE_CACHE_DEFAULT_BYTES", "PRECISIONS", "WINDOWS", "backprojection", "clear_phase_cache",
           "image_coordinates", "image_grid", "point_target_data", "rma", "set_phase_cache_limit"]


# ---------------------------------------------------------------------------------------- validation

def _as_axis(name: str, v) -> tuple[np.ndarray, float]:
    """Validate a 1-D uniform increasing coordinate axis; return it (float64) and its pitch."""
    a = np.asarray(v)
    if a.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array of positions (m); got shape {a.shape}")
    if not np.issubdtype(a.dtype, np.number) or np.iscomplexobj(a):
        raise ValueError(f"{name} must be real numbers (m); got dtype {a.dtype}")
    a = a.astype(np.float64)
    if a.size < 2:
        raise ValueError(f"{name} needs at least 2 positions to form an aperture; got {a.size}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or inf")
    d = np.diff(a)
    pitch = float((a[-1] - a[0]) / (a.size - 1))
    if pitch <= 0 or np.any(d <= 0):
        raise ValueError(f"{name} must be strictly increasing")
    if np.max(np.abs(d - pitch)) > UNIFORM_RTOL * pitch:
        raise ValueError(f"{name} must be uniformly spaced: spacing varies from {d.min():.6g} to {d.max():.6g} m "
                         f"(tolerance {UNIFORM_RTOL:g} relative)")
    return a, pitch


def _as_freqs(v) -> tuple[np.ndarray, float]:
    f = np.asarray(v)
    if f.ndim != 1:
        raise ValueError(f"freqs must be a 1-D array of frequencies (Hz); got shape {f.shape}")
    if not np.issubdtype(f.dtype, np.number) or np.iscomplexobj(f):
        raise ValueError(f"freqs must be real numbers (Hz); got dtype {f.dtype}")
    f = f.astype(np.float64)
    if f.size < 1:
        raise ValueError("freqs must hold at least one frequency")
    if not np.all(np.isfinite(f)):
        raise ValueError("freqs contains NaN or inf")
    if np.any(f <= 0):
        raise ValueError(f"freqs must be positive (Hz); got min {f.min():.6g}")
    if f.size == 1:
        return f, 0.0
    d = np.diff(f)
    step = float((f[-1] - f[0]) / (f.size - 1))
    if step <= 0 or np.any(d <= 0):
        raise ValueError("freqs must be strictly increasing")
    if np.max(np.abs(d - step)) > UNIFORM_RTOL * step:
        raise ValueError(f"freqs must be uniformly spaced: spacing varies from {d.min():.6g} to {d.max():.6g} Hz "
                         f"(tolerance {UNIFORM_RTOL:g} relative)")
    return f, step


def _as_depth(name: str, z) -> float:
    if isinstance(z, (bool, np.bool_)) or not isinstance(z, (Real, np.floating, np.integer)):
        a = np.asarray(z)
        if a.ndim != 0 or not np.issubdtype(a.dtype, np.number) or np.iscomplexobj(a):
            raise ValueError(f"{name} must be a real scalar depth (m); got {z!r}")
        z = a.item()
    z = float(z)
    if not math.isfinite(z) or z <= 0:
        raise ValueError(f"{name} must be a finite depth > 0 (m) from the aperture plane to the image plane; "
                         f"got {z!r}")
    return z


def _as_planes(z_planes) -> np.ndarray:
    zp = np.asarray(z_planes)
    if zp.ndim != 1 or zp.size == 0:
        raise ValueError(f"z_planes must be a non-empty 1-D sequence of depths (m); got shape {zp.shape}")
    if not np.issubdtype(zp.dtype, np.number) or np.iscomplexobj(zp):
        raise ValueError(f"z_planes must be real depths (m); got dtype {zp.dtype}")
    zp = zp.astype(np.float64)
    if not np.all(np.isfinite(zp)) or np.any(zp <= 0):
        raise ValueError(f"z_planes must be finite depths > 0 (m); got {zp}")
    return zp


def _as_data(data, ny: int, nx: int, nf: int) -> np.ndarray:
    d = np.asarray(data)
    if d.ndim != 3:
        raise ValueError(f"data must be 3-D (ny, nx, nf) = (len(y), len(x), len(freqs)); got {d.ndim}-D shape "
                         f"{d.shape}")
    if d.shape != (ny, nx, nf):
        raise ValueError(f"data shape {d.shape} does not match (len(y), len(x), len(freqs)) = ({ny}, {nx}, {nf}); "
                         "the axis order is (y, x, f)")
    if not np.issubdtype(d.dtype, np.number):
        raise ValueError(f"data must be numeric (complex samples); got dtype {d.dtype}")
    if not _all_finite(d):
        raise ValueError("data contains NaN or inf")
    return d


def _all_finite(a: np.ndarray) -> bool:
    """Exact finiteness test with a fast path: one BLAS reduction, the full check only if it overflows."""
    if a.size == 0:
        return True
    if a.dtype.kind in "fc" and a.flags.c_contiguous:
        flat = a.ravel()
        if np.isfinite(np.vdot(flat, flat)):
            return True
    return bool(np.all(np.isfinite(a)))


def _as_int(name: str, v, minimum: int) -> int:
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (Integral, np.integer)):
        raise ValueError(f"{name} must be an integer >= {minimum}; got {v!r}")
    v = int(v)
    if v < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}; got {v}")
    return v


def _as_pad(pad_to, ny: int, nx: int) -> tuple[int, int]:
    if pad_to is None:
        return ny, nx
    if isinstance(pad_to, (Integral, np.integer)) and not isinstance(pad_to, (bool, np.bool_)):
        py = px = int(pad_to)
    else:
        try:
            py, px = pad_to
        except (TypeError, ValueError):
            raise ValueError(f"pad_to must be an int or a pair (ny_out, nx_out); got {pad_to!r}") from None
        py = _as_int("pad_to[0] (ny_out)", py, 1)
        px = _as_int("pad_to[1] (nx_out)", px, 1)
    if py < ny or px < nx:
        raise ValueError(f"pad_to {(py, px)} must be at least the aperture size (ny, nx) = ({ny}, {nx})")
    return py, px


def _as_workers(workers) -> int:
    if workers is None:
        return 1
    if isinstance(workers, (bool, np.bool_)) or not isinstance(workers, (Integral, np.integer)):
        raise ValueError(f"workers must be an integer (>= 1, or -1 for every CPU); got {workers!r}")
    w = int(workers)
    if w == -1:
        return max(1, os.cpu_count() or 1)
    if w < 1:
        raise ValueError(f"workers must be >= 1, or -1 for every CPU; got {w}")
    return w


def _window_weights(window, ny: int, nx: int) -> np.ndarray | None:
    """(ny, nx) non-negative aperture weights, or None for the rectangular window."""
    if window is None:
        return None
    if isinstance(window, str):
        name = window.lower()
        if name not in WINDOWS:
            raise ValueError(f"window must be one of {', '.join(map(repr, WINDOWS))}, None or an (ny, nx) array; "
                             f"got {window!r}")
        if name == "rect":
            return None
        return np.outer(_window_1d(name, ny), _window_1d(name, nx))
    w = np.asarray(window)
    if w.shape != (ny, nx) or not np.issubdtype(w.dtype, np.number) or np.iscomplexobj(w):
        raise ValueError(f"window array must be real with shape (ny, nx) = ({ny}, {nx}); got {w.dtype} {w.shape}")
    w = w.astype(np.float64)
    if not np.all(np.isfinite(w)) or np.any(w < 0) or not np.any(w > 0):
        raise ValueError("window array must be finite, non-negative and not all zero")
    return w


def _window_1d(name: str, n: int) -> np.ndarray:
    """Symmetric (aperture) windows: the end positions sit on the window's ends."""
    t = 2 * np.pi * np.arange(n) / (n - 1)
    if name == "hann":
        return 0.5 - 0.5 * np.cos(t)
    if name == "hamming":
        return 0.54 - 0.46 * np.cos(t)
    return 0.42 - 0.5 * np.cos(t) + 0.08 * np.cos(2 * t)   # blackman


# -------------------------------------------------------------------------------------------- grid

def image_grid(x, y, *, pad_to=None, upsample=1) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates of the image grid that :func:`rma` and :func:`backprojection` return.

    Parameters
    ----------
    x, y : array_like, shape (nx,) and (ny,)
        Uniform, increasing aperture positions (m).
    pad_to : int or (int, int), optional
        Size ``(ny_out, nx_out)`` of a larger field of view on the aperture's pitch; the aperture is
        centred in it (it starts ``(nx_out - nx) // 2`` pixels in). An int pads both axes to that size.
    upsample : int, optional
        Integer refinement of the pitch (``dx / upsample``). The refined grid spans exactly the same
        extent as the coarse one: ``upsample * (n - 1) + 1`` samples per axis.

    Returns
    -------
    x_img, y_img : ndarray
        Pixel centres (m); the image's axis order is ``(y_img, x_img)``.
    """
    x, dx = _as_axis("x", x)
    y, dy = _as_axis("y", y)
    u = _as_int("upsample", upsample, 1)
    py, px = _as_pad(pad_to, y.size, x.size)
    return _grid_axis(x[0], dx, x.size, px, u), _grid_axis(y[0], dy, y.size, py, u)


def image_coordinates(x, y, shape, *, upsample=1) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates of an image returned by :func:`rma` / :func:`backprojection`, from its shape.

    Parameters
    ----------
    x, y : array_like, shape (nx,), (ny,)
        The aperture positions the image was formed from (m).
    shape : tuple of int
        The image's shape; its last two entries are ``(ny_img, nx_img)`` (a z-stack's leading axis is
        ignored).
    upsample : int, optional
        The ``upsample`` the image was formed with (the padded size is ``(n_img - 1) / upsample + 1``).

    Returns
    -------
    x_img, y_img : ndarray
        As :func:`image_grid` with the matching ``pad_to``.
    """
    u = _as_int("upsample", upsample, 1)
    try:
        ny_img, nx_img = (int(v) for v in tuple(shape)[-2:])
    except (TypeError, ValueError):
        raise ValueError(f"shape must be a tuple ending in (ny_img, nx_img); got {shape!r}") from None
    if (ny_img - 1) % u or (nx_img - 1) % u:
        raise ValueError(f"image shape {(ny_img, nx_img)} is not an upsample={u} grid (n = u (N - 1) + 1)")
    return image_grid(x, y, pad_to=((ny_img - 1) // u + 1, (nx_img - 1) // u + 1), upsample=u)


def _grid_axis(first: float, pitch: float, n: int, n_out: int, u: int) -> np.ndarray:
    off = (n_out - n) // 2
    return first + (np.arange(u * (n_out - 1) + 1) / u - off) * pitch


# -------------------------------------------------------------------------------------- phase cache

_cache_lock = threading.Lock()
_phase_cache: "OrderedDict[tuple, np.ndarray]" = OrderedDict()
_phase_cache_bytes = 0
#: Default limit of the phase cache: room for the default aperture's full band on its default grid and
#: the host's gated 512 × 512 z-stack together (sizes: ``scripts/bench_sar.py``)
PHASE_CACHE_DEFAULT_BYTES = 128 << 20
_phase_cache_limit = PHASE_CACHE_DEFAULT_BYTES


def set_phase_cache_limit(nbytes: int) -> None:
    """Set the memory the RMA may keep for precomputed ``exp(-j kz z0)`` factors (0 disables the cache).

    The cache only saves time: results are the same with or without it. Default
    :data:`PHASE_CACHE_DEFAULT_BYTES` (128 MiB); a geometry
    takes a quadrant of its FFT grid × the number of frequencies × 8 bytes (complex64), which
    ``scripts/bench_sar.py`` prints per case.
    """
    global _phase_cache_limit
    _phase_cache_limit = _as_int("nbytes", nbytes, 0)
    with _cache_lock:
        _evict(0)


def clear_phase_cache() -> None:
    """Drop every cached RMA phase factor."""
    global _phase_cache_bytes
    with _cache_lock:
        _phase_cache.clear()
        _phase_cache_bytes = 0


def _evict(incoming: int) -> None:
    global _phase_cache_bytes
    while _phase_cache and _phase_cache_bytes + incoming > _phase_cache_limit:
        _, old = _phase_cache.popitem(last=False)
        _phase_cache_bytes -= sum(a.nbytes for a in old)


def _phase_factors(k: np.ndarray, kx2: np.ndarray, ky2: np.ndarray, z: float, dx: float, dy: float,
                   real_dtype) -> np.ndarray:
    """Quadrant ``(Ny // 2 + 1, Nx // 2 + 1, len(k))`` of the factors ``pi z / (1j k dx dy) * exp(-1j kz z)``,
    zero where ``4k² < kx² + ky²``.

    ``kx2``, ``ky2`` are squared FFT-ordered wavenumbers (``fftfreq``), symmetric under i -> N - i, so the
    quadrant of non-negative indices holds every distinct factor (4x fewer sines and cosines, and a quarter
    of the memory to cache); :func:`_accumulate` applies it to the whole grid.
    """
    ny, nx = ky2.size, kx2.size
    kxy2 = ky2[: ny // 2 + 1, None] + kx2[None, : nx // 2 + 1]
    kz2 = (4.0 * k * k)[None, None, :] - kxy2[:, :, None]          # float64: the phase is ~1000 rad
    evanescent = kz2 < 0
    np.maximum(kz2, 0.0, out=kz2)
    np.sqrt(kz2, out=kz2)
    kz2 *= z
    phi = kz2.astype(real_dtype, copy=False)
    amp = np.empty(phi.shape, real_dtype)
    amp[...] = (-np.pi * z / (k * dx * dy)).astype(real_dtype)     # pi z / (j k dx dy) = -j pi z / (k dx dy)
    amp[evanescent] = 0
    cdt = np.complex64 if real_dtype == np.float32 else np.complex128
    quad = np.empty(phi.shape, cdt)
    # (1/j) exp(-j phi) = -sin(phi) - j cos(phi)
    np.multiply(np.sin(phi), amp, out=quad.real)
    np.multiply(np.cos(phi), amp, out=quad.imag)
    return quad


def _mirror_halves(n: int) -> tuple[tuple[slice, slice], tuple[slice, slice]]:
    """(grid indices, quadrant indices) of an FFT axis of length n, as slices (views, no copies): indices
    0 .. n//2 are their own, the negative frequencies q .. n-1 (q = n//2 + 1) use n-q .. 1 (i -> n - i)."""
    q = n // 2 + 1
    return (slice(0, q), slice(0, q)), (slice(q, n), slice(n - q, 0, -1))


def _accumulate(acc: np.ndarray, spec: np.ndarray, quad: np.ndarray) -> None:
    """``acc += sum over k of spec * factors``, the factors given by their quadrant (:func:`_phase_factors`)."""
    ny, nx = acc.shape
    for rows, qrows in _mirror_halves(ny):
        for cols, qcols in _mirror_halves(nx):
            acc[rows, cols] += np.einsum("ijk,ijk->ij", spec[rows, cols], quad[qrows, qcols])


class _Phase:
    """Phase-factor chunks for one (grid, depth, chunking): cached when they fit, else computed per chunk.

    Chunks are contiguous quadrants (Ny // 2 + 1, Nx // 2 + 1, kc), the layout the reduction over k wants.
    """

    def __init__(self, freqs, starts, kc, kx2, ky2, z, dx, dy, real_dtype, nplanes=1):
        global _phase_cache_bytes
        self.k = 2 * np.pi * freqs / C
        self.starts, self.kc = starts, kc
        self.kx2, self.ky2, self.z, self.dx, self.dy, self.real_dtype = kx2, ky2, z, dx, dy, real_dtype
        self.chunks = None
        itemsize = 2 * np.dtype(real_dtype).itemsize
        nbytes = (ky2.size // 2 + 1) * (kx2.size // 2 + 1) * freqs.size * itemsize
        if nplanes * nbytes <= _phase_cache_limit:          # a z-stack is cached only if all its planes fit
            key = (freqs.tobytes(), kc, kx2.size, ky2.size, float(dx), float(dy), float(z),
                   np.dtype(real_dtype).str)
            with _cache_lock:
                hit = _phase_cache.get(key)
                if hit is not None:
                    _phase_cache.move_to_end(key)
            if hit is None:
                hit = tuple(self._compute(i) for i in range(len(starts)))
                size = sum(a.nbytes for a in hit)
                with _cache_lock:
                    if key not in _phase_cache:
                        _evict(size)
                        _phase_cache[key] = hit
                        _phase_cache_bytes += size
            self.chunks = hit

    def _compute(self, i: int) -> np.ndarray:
        k0 = self.starts[i]
        return _phase_factors(self.k[k0:k0 + self.kc], self.kx2, self.ky2, self.z, self.dx, self.dy,
                              self.real_dtype)

    def chunk(self, i: int) -> np.ndarray:
        return self.chunks[i] if self.chunks is not None else self._compute(i)


# --------------------------------------------------------------------------------------------- RMA

def rma(data, x, y, freqs, z0, *, pad_to=None, window=None, upsample=1, z_planes=None, chunk=None,
        precision="single", workers=-1) -> np.ndarray:
    """Range migration algorithm: complex reflectivity at the plane ``z = z0`` (paper Eq. 8).

    For each wavenumber ``k = 2 pi f / c`` the aperture data are 2-D Fourier transformed to (kx, ky),
    multiplied by ``exp(-j kz z0)`` with ``kz = sqrt(4k² - kx² - ky²)`` (evanescent components, where
    ``4k² < kx² + ky²``, are set to zero) and by the scale ``pi z0 / (j k dx dy)``; the products are summed
    over k and one inverse 2-D FFT gives the image. Wavenumbers are processed in chunks, so memory grows
    with the chunk, not with ``nf`` × the padded size.

    Parameters
    ----------
    data : array_like, complex, shape (ny, nx, nf)
        Monostatic samples ``s(x_i, y_j, f_n) = sum_p g_p exp(+j (2 pi f_n / c) 2 R)`` on the aperture
        ``z = 0``; axis order (y, x, f). Bistatic offsets must already be corrected.
    x : array_like, shape (nx,)
        Uniform, increasing aperture x positions (m).
    y : array_like, shape (ny,)
        Uniform, increasing aperture y positions (m).
    freqs : array_like, shape (nf,)
        Uniform, increasing frequencies (Hz), e.g. ``derive(cfg).freqs_hz`` or ``gate_freqs_hz``.
    z0 : float
        Depth of the image plane below the aperture (m, > 0).
    pad_to : int or (int, int), optional
        Output size ``(ny_out, nx_out)`` >= ``(ny, nx)``: a larger field of view on the same pitch with
        the aperture centred (see :func:`image_grid`). Default: the aperture's own grid. The FFT grid
        behind it may be larger (see Notes).
    window : {None, 'rect', 'hann', 'hamming', 'blackman'} or ndarray (ny, nx), optional
        Aperture weighting (separable symmetric window over y and x, or explicit non-negative weights),
        applied to the data before the FFT. Lowers sidelobes, widens the mainlobe.
    upsample : int, optional
        Pixel pitch refinement by an integer factor, by zero-filling the image spectrum (exact band-limited
        interpolation of the periodic image). Output size ``upsample * (n_out - 1) + 1`` per axis.
    z_planes : array_like of float, optional
        Depths (m, > 0) of several image planes formed from one forward FFT per wavenumber. When given,
        the result is (nz, ny_out, nx_out) and ``z0`` is not used for imaging.
    chunk : int, optional
        Wavenumbers per chunk. Default: about 4 MiB of working set per chunk and thread.
    precision : {'single', 'double'}, optional
        Arithmetic: complex64 (default, fast) or complex128.
    workers : int, optional
        Threads (each FFT-ing its own chunks); -1 (default) uses every CPU, 1 (or None) runs inline.

    Returns
    -------
    image : ndarray, complex64 or complex128, shape (ny_out, nx_out) or (nz, ny_out, nx_out)
        ``image[..., j, i]`` is the reflectivity at ``(x_img[i], y_img[j])`` of :func:`image_grid`; by
        default the aperture's own ``(y, x)`` grid. Its magnitude peaks at ``(x_p, y_p)`` for a point at
        depth z0; a unit point gives ≈ ``nf * sum(w z0² / R²)`` there (see the module notes on scale).

    Raises
    ------
    ValueError
        Wrong shapes or dimensions, non-uniform or non-increasing x, y or freqs, fewer than 2 positions
        per axis, z0 <= 0, NaN or inf anywhere, or an unknown option value.

    Notes
    -----
    The image is periodic with the FFT grid, so every target also has copies one period away, and the
    tails of their point spreads reach back and pull its peak (by up to 0.18 mm in y, a sixth of a
    pixel, for the default aperture's own 88 × 162 grid at z0 = 0.4 m). Internally each axis is
    therefore padded to a period of at least the deepest image plane's depth (capped at 8 × the output
    size), rounded up to a fast FFT length, and cropped back to the output grid: for the default aperture
    at 0.4 m a 336 × 336 grid, which puts a target's peak within 0.02 mm of the truth
    (``scripts/bench_sar.py`` prints both). Targets outside that period wrap around. Identical results (to
    rounding) for any ``chunk`` and ``workers``. The phase factors of a geometry (freqs, pitch, grid,
    depth, chunking) are cached, one quadrant each, while they fit the cache limit
    (:func:`set_phase_cache_limit`, default 128 MiB; least recently used ones go first): repeated calls
    skip their computation.

    References
    ----------
    FuseGrasp paper, Sec. II-A, Eq. 3-8; J. M. Lopez-Sanchez and J. Fortuny-Guasch, "3-D radar imaging
    using range migration techniques", IEEE TAP 48(5), 2000 (the paper's [3DRIED]).
    """
    x, dx = _as_axis("x", x)
    y, dy = _as_axis("y", y)
    freqs, _ = _as_freqs(freqs)
    z0 = _as_depth("z0", z0)
    zs = _as_planes(z_planes) if z_planes is not None else np.array([z0])
    ny, nx, nf = y.size, x.size, freqs.size
    py, px = _as_pad(pad_to, ny, nx)
    u = _as_int("upsample", upsample, 1)
    if not isinstance(precision, str) or precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {', '.join(map(repr, PRECISIONS))}; got {precision!r}")
    nthreads = _as_workers(workers)
    weights = _window_weights(window, ny, nx)
    if chunk is not None:
        chunk = _as_int("chunk", chunk, 1)
    d = _as_data(data, ny, nx, nf)

    real_dt = np.float32 if precision == "single" else np.float64
    cplx_dt = np.complex64 if precision == "single" else np.complex128
    fy, fx = _fft_len(py, dy, zs.max()), _fft_len(px, dx, zs.max())
    kx2 = (2 * np.pi * sfft.fftfreq(fx, dx)) ** 2
    ky2 = (2 * np.pi * sfft.fftfreq(fy, dy)) ** 2
    w3 = None if weights is None else weights.astype(real_dt)[:, :, None]

    per_k = fy * fx * np.dtype(cplx_dt).itemsize
    kc = chunk if chunk is not None else max(1, _CHUNK_BYTES // per_k)
    kc = min(kc, nf)
    starts = list(range(0, nf, kc))
    nthreads = min(nthreads, len(starts))
    phases = [_Phase(freqs, starts, kc, kx2, ky2, float(z), dx, dy, real_dt, nplanes=zs.size) for z in zs]

    def work(part: int) -> np.ndarray:
        acc = np.zeros((len(zs), fy, fx), cplx_dt)
        for i in range(part, len(starts), nthreads):
            k0 = starts[i]
            blk = d[:, :, k0:k0 + kc]
            own = blk.dtype != cplx_dt or w3 is not None
            if own:
                blk = blk.astype(cplx_dt)
                if w3 is not None:
                    blk *= w3
            # x first: only the ny aperture rows need it; then y over every column of the padded grid
            spec = sfft.fft(blk, n=fx, axis=1, workers=1, overwrite_x=own and fx == nx)
            spec = sfft.fft(spec, n=fy, axis=0, workers=1, overwrite_x=True)
            for iz, ph in enumerate(phases):
                _accumulate(acc[iz], spec, ph.chunk(i))
        return acc

    if nthreads == 1:
        spectrum = work(0)
    else:
        with ThreadPoolExecutor(nthreads) as ex:
            parts = list(ex.map(work, range(nthreads)))
        spectrum = parts[0]
        for p in parts[1:]:
            spectrum += p

    if u > 1:
        spectrum = _zero_fill(_zero_fill(spectrum, u, axis=1), u, axis=2)
    img = sfft.ifft2(spectrum, axes=(1, 2), workers=nthreads, overwrite_x=True)
    if u > 1:
        img *= u * u
    iy = (np.arange(u * (py - 1) + 1) - u * ((py - ny) // 2)) % (u * fy)
    ix = (np.arange(u * (px - 1) + 1) - u * ((px - nx) // 2)) % (u * fx)
    img = img[:, iy[:, None], ix[None, :]]
    return img if z_planes is not None else img[0]


def _fft_len(n_out: int, pitch: float, z: float) -> int:
    """Length of one axis of the RMA's FFT grid: the output size, widened to a period of ``_WRAP_DEPTHS``
    image depths (at most ``_WRAP_MAX_FACTOR`` times the output), rounded up to a fast FFT length."""
    guard = min(math.ceil(_WRAP_DEPTHS * z / pitch), _WRAP_MAX_FACTOR * n_out)
    return sfft.next_fast_len(max(n_out, guard))


def _zero_fill(spec: np.ndarray, u: int, axis: int) -> np.ndarray:
    """Embed an FFT-ordered spectrum in one ``u`` times longer along ``axis`` (Nyquist bin split in halves)."""
    n = spec.shape[axis]
    shape = list(spec.shape)
    shape[axis] = u * n
    out = np.zeros(shape, spec.dtype)
    npos = (n + 1) // 2                      # frequencies 0 .. npos-1
    nneg = n // 2                            # frequencies -nneg .. -1 (includes Nyquist when n is even)

    def sl(a, b):
        s = [slice(None)] * spec.ndim
        s[axis] = slice(a, b)
        return tuple(s)

    out[sl(0, npos)] = spec[sl(0, npos)]
    out[sl(u * n - nneg, u * n)] = spec[sl(n - nneg, n)]
    if n % 2 == 0 and n > 1:
        nyq = spec[sl(n // 2, n // 2 + 1)] * 0.5
        out[sl(u * n - nneg, u * n - nneg + 1)] = nyq
        out[sl(n // 2, n // 2 + 1)] = nyq
    return out


# -------------------------------------------------------------------------------------- back-projection

def backprojection(data, x, y, freqs, z0, *, pad_to=None, window=None, upsample=1, x_img=None, y_img=None,
                   chunk=None) -> np.ndarray:
    """Direct matched-filter (back-projection) image at the plane ``z = z0``: the slow reference.

    ``image(p) = sum_{i, j, n} w_ij data[j, i, n] exp(-j (2 pi f_n / c) 2 |(x_i, y_j, 0) - p|)`` for every
    pixel ``p = (x_img, y_img, z0)``. Vectorised over pixels; loops over frequencies (a phase recurrence,
    re-synchronised exactly every 64 steps) and over blocks of aperture positions. Always complex128.

    Parameters
    ----------
    data, x, y, freqs, z0
        As for :func:`rma`.
    pad_to, window, upsample
        As for :func:`rma`: the default output grid is :func:`image_grid` ``(x, y, pad_to, upsample)``.
    x_img, y_img : array_like, optional
        Explicit pixel coordinates (m), 1-D, given together; override pad_to and upsample.
    chunk : int, optional
        Aperture positions per block (default: about 2M position-pixel pairs per block).

    Returns
    -------
    image : ndarray, complex128, shape (len(y_img), len(x_img))
        A unit point target focused on a pixel gives ``nf * sum(w)`` there (real, positive).

    Raises
    ------
    ValueError
        As for :func:`rma`; also for x_img/y_img that are not finite 1-D arrays given together.
    """
    x, dx = _as_axis("x", x)
    y, dy = _as_axis("y", y)
    freqs, df = _as_freqs(freqs)
    z0 = _as_depth("z0", z0)
    ny, nx, nf = y.size, x.size, freqs.size
    weights = _window_weights(window, ny, nx)
    if (x_img is None) != (y_img is None):
        raise ValueError("x_img and y_img must be given together")
    if x_img is None:
        xi, yi = image_grid(x, y, pad_to=pad_to, upsample=upsample)
    else:
        xi, yi = np.asarray(x_img), np.asarray(y_img)
        for name, a in (("x_img", xi), ("y_img", yi)):
            if a.ndim != 1 or a.size == 0 or not np.issubdtype(a.dtype, np.number) or np.iscomplexobj(a) \
                    or not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be a non-empty finite real 1-D array (m)")
        xi, yi = xi.astype(np.float64), yi.astype(np.float64)
    if chunk is not None:
        chunk = _as_int("chunk", chunk, 1)
    d = _as_data(data, ny, nx, nf)

    s = d.reshape(ny * nx, nf).astype(np.complex128)
    if weights is not None:
        s = s * weights.reshape(-1, 1)
    ax = np.broadcast_to(x[None, :], (ny, nx)).ravel()
    ay = np.broadcast_to(y[:, None], (ny, nx)).ravel()
    px_, py_ = np.meshgrid(xi, yi)
    px_, py_ = px_.ravel(), py_.ravel()
    npix = px_.size
    block = chunk if chunk is not None else max(1, _BP_BLOCK_ELEMENTS // npix)
    k0 = 2 * np.pi * freqs[0] / C
    dk = 2 * np.pi * df / C
    out = np.zeros(npix, np.complex128)
    for a0 in range(0, ny * nx, block):
        a1 = min(a0 + block, ny * nx)
        r = np.sqrt((ax[a0:a1, None] - px_[None, :]) ** 2 + (ay[a0:a1, None] - py_[None, :]) ** 2 + z0 * z0)
        step = np.exp(-2j * dk * r) if nf > 1 else None
        sb = s[a0:a1]
        for n in range(nf):
            if n % _BP_RESYNC == 0:
                e = np.exp(-2j * (k0 + n * dk) * r)
            else:
                e *= step
            out += sb[:, n] @ e
    return out.reshape(yi.size, xi.size)


# ------------------------------------------------------------------------------------------- synthesis

def point_target_data(x, y, freqs, points, amplitudes=None) -> np.ndarray:
    """Aperture data of ideal point scatterers in the §6 data model (for tests and examples).

    Parameters
    ----------
    x, y : array_like, shape (nx,), (ny,)
        Aperture positions (m) on the plane z = 0 (need not be uniform here).
    freqs : array_like, shape (nf,)
        Frequencies (Hz).
    points : array_like, shape (P, 3)
        Scatterer positions (x, y, z) in metres (z > 0 is below the aperture, towards the scene).
    amplitudes : array_like, shape (P,), optional
        Complex reflectivities g_p (default 1).

    Returns
    -------
    data : ndarray, complex128, shape (ny, nx, nf)
        ``sum_p g_p exp(+j (2 pi f_n / c) 2 R_p)``, ``R_p = |(x_i, y_j, 0) - p|``.
    """
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    k = 2 * np.pi * np.asarray(freqs, np.float64) / C
    pts = np.atleast_2d(np.asarray(points, np.float64))
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (P, 3); got {pts.shape}")
    g = np.ones(len(pts), np.complex128) if amplitudes is None else np.asarray(amplitudes, np.complex128)
    if g.shape != (len(pts),):
        raise ValueError(f"amplitudes must have shape ({len(pts)},); got {g.shape}")
    out = np.zeros((y.size, x.size, k.size), np.complex128)
    for (px_, py_, pz), gp in zip(pts, g):
        r = np.sqrt((x[None, :] - px_) ** 2 + (y[:, None] - py_) ** 2 + pz * pz)
        out += gp * np.exp(2j * r[:, :, None] * k[None, None, :])
    return out
