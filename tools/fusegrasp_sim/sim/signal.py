"""Forward model: radar positions + compiled scene → wavenumber samples, gated samples, raw ADC.

Signal model (docs/design.md §3, paper Eq. 2–3). For virtual channel v (chirp slot t: TX ``tx_order[t]``,
RX r; v = 4 t + r) at sample n of the chirp, frequency ``f_n = f_start + K (t_adc_start + n/F_s)``,
``k_n = 2π f_n / c``, the noiseless sample in ADC counts is

    x_v[n] = S λ_n/(4π) · Σ_p A_p · F_p(f_n) · e^{+j k_n D_p},   D_p = |p − tx_v| + |p − rx_v|,

i.e. ``exp(+j 2π f_b n / F_s + phase)`` with ``f_b = K D / c`` per scatterer — the beat signal,
with the residual video phase neglected (paper Eq. 2). ``S`` is the link-budget scale
(:class:`~.frontend.FrontEnd`), A_p the geometric amplitude, F_p(f) the spectral factor:

* point target: ``A = a · g_t g_r / (R_t R_r)``, ``F = 1``;
* facet (physical optics, Kirchhoff): ``A = area · cos^q(θ_b) · g_t g_r / (R_t R_r)`` and
  ``F = −j (f / c) · conj(Γ(f))`` — θ_b is the angle between the facet normal and the bisector of
  the directions to TX and RX, q = ``ModelOptions.lobe_exponent`` (1: PO obliquity), Γ the ITU-R
  P.2040 reflection of the facet's wall (conjugated: the beat signal is the conjugate of the
  e^{+jωt} transfer function). A facet contributes only if it faces both antennas (back-face
  culling). Summed coherently at ≤ λ/2 spacing, facets give the specular lobes of the real surface:
  an infinite plane at height h gives conj(Γ)/(2h), exactly the image-method result;
* the table (image method): ``A = g_t g_r / L``, ``L = |rx − tx′|`` with ``tx′`` the TX mirrored in
  z = 0, ``F = conj(Γ_table(f) · T_obj(f)²)`` where T_obj is the excess two-way transmission
  through an object standing over the specular point (else 1); no return if the specular point is
  off the table;
* table multipath of outer facets: the same facet with TX and/or RX mirrored in the table, times
  conj(Γ_table) per bounce;
* inner (cavity) facets of open vessels: visible directly when the ray to the radar leaves through
  the opening, otherwise through the wall (× conj(T_wall²)).

g_t, g_r are the one-way amplitude patterns cos^q_a of the angle from boresight (−z; +z for mirrored
antennas). Lobe, patterns and cavity tests use each chirp's array centre (the antennas are within
1.5 cm; the error is < 1e-3 relative at 0.2 m); path lengths and 1/(R_t R_r) are exact per channel.

Evaluation: sums over scatterers for uniform frequency grids use the recurrence
``e^{j k_{i+1} D} = e^{j k_i D} e^{j Δk D}`` (two complex exponentials per scatterer, then one
multiply per frequency), in chunks of frames × facets (bounded memory), facets invisible in a whole
chunk skipped, chunks spread over threads (NumPy releases the GIL).
"""
from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from fusegrasp.config import Config, derive

from .frontend import FrontEnd, HardwareErrors, ModelOptions
from .materials import C
from .scene import CompiledScene, inside_footprint

__all__ = [
    "antenna_positions", "echo_samples", "gated_samples", "adc_samples", "adc_to_complex", "gate_noise_covariance",
    "range_fft_gate_rebuild", "sg_gain",
]


# ------------------------------------------------------------------------------------- geometry
def antenna_positions(cfg: Config, radar_xyz_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World TX and RX positions for every chirp of every frame.

    Parameters
    ----------
    cfg : Config
    radar_xyz_m : (F, n_chirps, 3) or (F, 3)
        Radar-frame origin per chirp (or per frame) in world coordinates (m); the radar frame is
        aligned with the world (the board looks down, array line along y).

    Returns
    -------
    tx : (F, n_chirps, 3)  TX of each chirp (chirp t uses ``tx_order[t % n_tx]``)
    rx : (F, n_chirps, n_rx, 3)
    """
    d = derive(cfg)
    p = np.asarray(radar_xyz_m, float)
    if p.ndim == 2:
        p = np.repeat(p[:, None, :], d.num_chirps, axis=1)
    n_tx = len(cfg.chirp.tx_order)
    tx_off = d.tx_positions_m[np.arange(d.num_chirps) % n_tx]
    tx = p + tx_off[None]
    rx = p[:, :, None, :] + d.rx_positions_m[None, None]
    return tx, rx


def _check_uniform(freqs: np.ndarray) -> float:
    f = np.asarray(freqs, float)
    if f.size == 1:
        return 0.0
    df = np.diff(f)
    if not np.allclose(df, df[0], rtol=1e-9, atol=1.0):
        raise ValueError("freqs_hz must be uniformly spaced")
    return float(df[0])


def sg_gain(cfg: Config, beat_bin: np.ndarray) -> np.ndarray:
    """Real gain of the config's fast-time Savitzky–Golay smoother at beat bin m (cycles/sample m/N).

    The smoother is a symmetric FIR h (``scipy.signal.savgol_coeffs``), so its response to
    ``e^{+j2π m n / N}`` is the real ``H(m/N) = Σ_k h_k cos(2π k m / N)``; evaluated on a fine grid
    and interpolated. Returns ones when ``processing.sg_window_length`` is 0.
    """
    pr = cfg.processing
    m = np.asarray(beat_bin, float)
    if pr.sg_window_length <= 0:
        return np.ones(m.shape)
    grid, resp = _sg_table(pr.sg_window_length, pr.sg_polyorder, cfg.profile.num_adc_samples)
    return np.interp(m, grid, resp)


@lru_cache(maxsize=8)
def _sg_table(window: int, polyorder: int, n: int):
    from scipy.signal import savgol_coeffs
    h = savgol_coeffs(window, polyorder)
    k = np.arange(len(h)) - (len(h) - 1) / 2
    grid = np.linspace(-n, n, 16 * n + 1)
    return grid, np.cos(2 * np.pi * grid[:, None] * k[None, :] / n) @ h


# ------------------------------------------------------------------------------------- the core
@dataclass
class _Work:
    """Static inputs of the per-chunk kernel."""
    k0: float
    dk: float
    nk: int
    split: tuple                 # (n1, n2) with n1 · n2 = nk: frequency index n = a · n2 + b
    freqs: np.ndarray
    beat_per_m: float            # beat bin per metre of path D
    gate_bins: tuple | None      # (lo, hi) in beat bins, or None
    sg: bool
    cfg: Config
    opts: ModelOptions
    q_ant: float


def _split(nk: int) -> tuple[int, int]:
    """Factor nk = n1 · n2 with n2 the largest divisor ≤ √nk."""
    n2 = max(d for d in range(1, int(np.sqrt(nk)) + 1) if nk % d == 0)
    return nk // n2, n2


_tls = threading.local()


def _buffer(name: str, shape: tuple) -> np.ndarray:
    """Thread-local reusable complex work array (avoids page-faulting fresh memory every chunk)."""
    n = int(np.prod(shape))
    cur = getattr(_tls, name, None)
    if cur is None or cur.size < n:
        cur = np.empty(max(n, 1), complex)
        setattr(_tls, name, cur)
    return cur[:n].reshape(shape)


def _cis(x: np.ndarray, exact: bool = False) -> np.ndarray:
    """e^{jx} for real x: argument reduced to [−π, π] in float64, then float32 SIMD sin/cos.

    About 4× faster than ``np.exp(1j * x)``; the error is that of float32 trigonometry on a reduced
    argument, ≈ 1e-7 (absolute, per term), independent of |x|. ``exact``: float64 sin/cos (for
    factors that are raised to high powers).
    """
    out = np.empty(x.shape, complex)
    if exact:
        out.real = np.cos(x)
        out.imag = np.sin(x)
        return out
    y = (x - np.rint(x * (1 / (2 * np.pi))) * (2 * np.pi)).astype(np.float32)
    out.real = np.cos(y)
    out.imag = np.sin(y)
    return out


def _norm(v: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("...k,...k->...", v, v))


def _phase_sum(D: np.ndarray, A: np.ndarray, starts: np.ndarray, w: _Work) -> np.ndarray:
    """Σ over the last axis, per class block, of A e^{j k_i D}: (F, P) → (F, C, nk).

    With k_n = k0 + n Δk and n = a n2 + b: ``A e^{j k_n D} = (A e^{j k0 D} u^a) · v^b`` with
    ``v = e^{jΔk D}``, ``u = v^{n2}``, so each class block is one batched matrix product
    (n1 × P) @ (P × n2): about n1 + n2 multiplies per scatterer instead of nk, and BLAS for the rest.
    """
    F, P = D.shape
    n1, n2 = w.split
    C_ = len(starts)
    out = np.empty((F, C_, w.nk), complex)
    z = _cis(w.k0 * D)
    z *= A
    if w.nk == 1:
        out[..., 0] = np.add.reduceat(z, starts, axis=-1)
        return out
    U = _buffer("U", (F, n1, P))
    V = _buffer("V", (F, n2, P))
    # the step factors are raised to powers up to n1, n2: float32 trig error would grow with them
    exact = max(n1, n2) > 8
    v = _cis(w.dk * D, exact)
    V[:, 0] = 1.0
    if n2 > 1:
        V[:, 1] = v
        for b in range(2, n2):
            np.multiply(V[:, b - 1], v, out=V[:, b])
    U[:, 0] = z
    if n1 > 1:
        if n2 <= 8:
            u = V[:, n2 - 1] * v                  # v^{n2}, error ≤ n2 × float32 trig error
        else:
            u = _cis((w.dk * n2) * D, exact)
        for a in range(1, n1):
            np.multiply(U[:, a - 1], u, out=U[:, a])
    ends = np.r_[starts[1:], P]
    for ci, (s0, s1) in enumerate(zip(starts, ends)):
        out[:, ci] = np.matmul(U[:, :, s0:s1], V[:, :, s0:s1].transpose(0, 2, 1)).reshape(F, w.nk)
    return out


def _in_gate(D: np.ndarray, A: np.ndarray, w: _Work) -> np.ndarray:
    if w.gate_bins is None:
        return A
    m = D * w.beat_per_m
    return np.where((m >= w.gate_bins[0]) & (m <= w.gate_bins[1]), A, 0.0)


def _gate_and_sg(D: np.ndarray, A: np.ndarray, w: _Work) -> np.ndarray:
    A = _in_gate(D, A, w)
    return A * sg_gain(w.cfg, D * w.beat_per_m) if w.sg else A


def _precull(cs: CompiledScene, idx: np.ndarray, txe: np.ndarray, rc: np.ndarray, w: _Work) -> np.ndarray:
    """Facets (subset of ``idx``) that may be visible from some frame of the chunk (conservative).

    Uses the chunk's mean TX and RX-centre positions; a facet is dropped only if it faces away from
    them by more than the angle the chunk's spread subtends, or lies outside the gate by more than
    the spread allows.
    """
    P, N = cs.position_m[idx], cs.normal[idx]
    ct, cr = txe.mean(axis=0), rc.mean(axis=0)
    rt = np.max(_norm(txe - ct)) + 1e-4
    rr = np.max(_norm(rc - cr)) + 0.02          # RX centre spread + the array's own extent
    vt, vr = ct - P, cr - P
    dt, dr = _norm(vt), _norm(vr)
    ok = (np.einsum("pk,pk->p", vt, N) / dt > -(rt / dt) * 1.5 - 1e-6) & \
         (np.einsum("pk,pk->p", vr, N) / dr > -(rr / dr) * 1.5 - 1e-6)
    if w.gate_bins is not None:
        m = (dt + dr) * w.beat_per_m
        slack = 2 * (rt + rr) * w.beat_per_m + 1.0
        ok &= (m >= w.gate_bins[0] - slack) & (m <= w.gate_bins[1] + slack)
    return idx[ok]


def _facet_block(tx: np.ndarray, rx: np.ndarray, cs: CompiledScene, w: _Work, n_classes: int,
                 mirror_tx: bool, mirror_rx: bool) -> np.ndarray:
    """Facet sums for one chirp slot and one path type: (F, n_rx, n_classes, nk).

    Geometry is done component-wise on (F, P) arrays. The RX distances are exact:
    ``|rx_r − p|² = |c − p|² + 2 (c − p)·o_r + |o_r|²`` with c the RX centre and o_r = rx_r − c.
    """
    F, nrx = rx.shape[:2]
    out = np.zeros((F, nrx, n_classes, w.nk), complex)
    idx = np.arange(cs.num_facets) if not (mirror_tx or mirror_rx) else np.nonzero(cs.image_paths)[0]
    if not len(idx):
        return out
    txe = tx.copy()
    rxe = rx.copy()
    if mirror_tx:
        txe[..., 2] *= -1
    if mirror_rx:
        rxe[..., 2] *= -1
    rc = rxe.mean(axis=1)                                    # (F, 3) RX centre
    idx = _precull(cs, idx, txe, rc, w)
    if not len(idx):
        return out
    P, N = cs.position_m[idx], cs.normal[idx]
    tX, tY, tZ = (txe[:, k, None] - P[None, :, k] for k in range(3))
    cX, cY, cZ = (rc[:, k, None] - P[None, :, k] for k in range(3))
    nt = tX * N[:, 0] + tY * N[:, 1] + tZ * N[:, 2]
    nc = cX * N[:, 0] + cY * N[:, 1] + cZ * N[:, 2]
    vis = (nt > 0) & (nc > 0)
    # cavity facets: the open copy is visible iff the ray to the array centre leaves through the opening
    cav = cs.cavity[idx]
    if (cav >= 0).any():
        centre = (txe + rc) / 2
        for ci in np.unique(cav[cav >= 0]):
            _, cx, cy, zr, ropen, mode = cs.cavities[ci]
            m = np.nonzero(cav == ci)[0]
            Pm = P[m]
            dz = centre[:, None, 2] - Pm[None, :, 2]
            safe = np.where(np.abs(dz) > 1e-12, dz, 1.0)
            s = np.where(np.abs(dz) > 1e-12, (zr - Pm[None, :, 2]) / safe, -1.0)
            qx = Pm[None, :, 0] + s * (centre[:, None, 0] - Pm[None, :, 0]) - cx
            qy = Pm[None, :, 1] + s * (centre[:, None, 1] - Pm[None, :, 1]) - cy
            through_open = (qx * qx + qy * qy < ropen * ropen) & (s > 0) & (s <= 1)
            vis[:, m] &= through_open if mode == "open" else ~through_open
    dt = np.sqrt(tX * tX + tY * tY + tZ * tZ)
    dc2 = cX * cX + cY * cY + cZ * cZ
    dc = np.sqrt(dc2)
    if w.gate_bins is not None:
        mc = (dt + dc) * w.beat_per_m
        vis &= (mc >= w.gate_bins[0] - 0.5) & (mc <= w.gate_bins[1] + 0.5)
    keep = vis.any(axis=0)
    if not keep.any():
        return out
    if not keep.all():
        kidx = np.nonzero(keep)[0]
        vis, nt, nc, dt, dc, dc2 = vis[:, kidx], nt[:, kidx], nc[:, kidx], dt[:, kidx], dc[:, kidx], dc2[:, kidx]
        tX, tY, tZ, cX, cY, cZ = (a[:, kidx] for a in (tX, tY, tZ, cX, cY, cZ))
    else:
        kidx = np.arange(len(idx))
    # lobe: cos of the angle between the normal and the bisector (u_t + u_c) / |u_t + u_c|
    cos_tc = (tX * cX + tY * cY + tZ * cZ) / (dt * dc)
    cosb = (nt / dt + nc / dc) / np.sqrt(np.maximum(2 + 2 * cos_tc, 1e-24))
    lobe = np.where(vis, np.maximum(cosb, 0.0), 0.0)
    if w.opts.lobe_exponent != 1.0:
        lobe = lobe ** w.opts.lobe_exponent
    pat = np.abs(tZ * cZ) / (dt * dc)
    if w.q_ant != 1.0:
        pat = pat ** w.q_ant
    amp = cs.area_m2[idx[kidx]][None] * lobe * pat                           # (F, P')
    if w.sg:
        amp = amp * sg_gain(w.cfg, (dt + dc) * w.beat_per_m)                  # S-G gain on the centre path
    cls = cs.spectral_class[idx[kidx]]
    starts = np.nonzero(np.r_[True, cls[1:] != cls[:-1]])[0]
    ucls = cls[starts]
    off = rxe - rc[:, None, :]                                                # (F, n_rx, 3) RX offsets
    for r in range(nrx):
        o = off[:, r]
        dr2 = dc2 + np.sum(o * o, axis=-1)[:, None]
        for k, ck in ((0, cX), (1, cY), (2, cZ)):
            if np.any(o[:, k] != 0):
                dr2 = dr2 + 2 * ck * o[:, k, None]
        dr = np.sqrt(dr2)
        D = dt + dr
        A = amp / (dt * dr) if w.opts.spreading else amp
        A = _in_gate(D, A, w)
        out[:, r][:, ucls] = _phase_sum(D, A, starts, w)
    return out


def _point_block(tx, rx, cs: CompiledScene, w: _Work) -> np.ndarray:
    """Point-target sums for one chirp slot: (F, n_rx, nk)."""
    F, nrx = rx.shape[:2]
    if len(cs.points_m) == 0:
        return np.zeros((F, nrx, w.nk), complex)
    P = cs.points_m
    vt = tx[:, None, :] - P[None]
    dt = np.linalg.norm(vt, axis=-1)
    pat_t = (np.abs(vt[..., 2]) / dt) ** w.q_ant
    out = np.empty((F, nrx, w.nk), complex)
    for r in range(nrx):
        vr = rx[:, r, None, :] - P[None]
        dr = np.linalg.norm(vr, axis=-1)
        pat_r = (np.abs(vr[..., 2]) / dr) ** w.q_ant
        A = cs.point_amplitude_m[None] * pat_t * pat_r
        if w.opts.spreading:
            A = A / (dt * dr)
        D = dt + dr
        A = _gate_and_sg(D, A, w)
        out[:, r] = _phase_sum(D, A, np.array([0]), w)[:, 0, :]
    return out


def _table_block(tx, rx, cs: CompiledScene, w: _Work, table_spectra: np.ndarray) -> np.ndarray:
    """Table specular return for one chirp slot: (F, n_rx, nk). ``table_spectra`` (1 + n_obj, nk)."""
    F, nrx = rx.shape[:2]
    out = np.zeros((F, nrx, w.nk), complex)
    if cs.table is None:
        return out
    for r in range(nrx):
        rxi = rx[:, r].copy()
        rxi[:, 2] *= -1
        v = rxi - tx
        L = np.linalg.norm(v, axis=-1)
        s = tx[:, 2] / np.maximum(tx[:, 2] + rx[:, r, 2], 1e-12)
        spec_xy = tx[:, :2] + s[:, None] * (rx[:, r, :2] - tx[:, :2])
        on = cs.table.contains(spec_xy) & (tx[:, 2] > 0) & (rx[:, r, 2] > 0)
        cosang = np.abs(v[:, 2]) / L
        A = np.where(on, cosang ** (2 * w.q_ant), 0.0)
        if w.opts.spreading:
            A = A / L
        A = _gate_and_sg(L, A, w)
        which = np.zeros(F, int)
        for oi, fp in enumerate(cs.footprints):
            which = np.where((which == 0) & inside_footprint(fp, spec_xy), oi + 1, which)
        ph = _cis((w.k0 + w.dk * np.arange(w.nk))[None, :] * L[:, None])
        out[:, r] = A[:, None] * ph * table_spectra[which]
    return out


def _class_spectra(cs: CompiledScene, freqs: np.ndarray) -> np.ndarray:
    """(C, nf) beat-convention spectral factor of every facet class (−j f/c conj Γ …)."""
    rows = [np.conj(c.itu_factor(freqs, cs.table)) for c in cs.classes]
    spec = np.array(rows).reshape(len(cs.classes), len(freqs))
    return -1j * (freqs / C)[None, :] * spec


def _table_spectra(cs: CompiledScene, freqs: np.ndarray) -> np.ndarray:
    """(1 + n_obj, nf): table reflection clear, and seen through each object (beat convention)."""
    from .scene import SpectralClass
    if cs.table is None:
        return np.zeros((1 + len(cs.footprints), len(freqs)), complex)
    rows = [np.conj(SpectralClass("table").itu_factor(freqs, cs.table))]
    rows += [np.conj(u.itu_factor(freqs, cs.table)) for u in cs.under_table_classes]
    return np.array(rows)


def echo_samples(cfg: Config, scene: CompiledScene, radar_xyz_m: np.ndarray, freqs_hz: np.ndarray, *,
                 frontend: FrontEnd = FrontEnd(), options: ModelOptions = ModelOptions(),
                 gate_bins: tuple[float, float] | None = None, sg: bool = False, workers: int = 1,
                 chunk_elements: int = 400_000) -> np.ndarray:
    """Noiseless, error-free samples of every chirp and RX at the given frequencies (ADC counts).

    Parameters
    ----------
    cfg : Config
    scene : CompiledScene
        From :meth:`Scene.compile`.
    radar_xyz_m : (F, n_chirps, 3) or (F, 3)
        True radar-frame origin per chirp (m).
    freqs_hz : (nf,)
        Uniformly spaced frequencies (Hz), e.g. ``derive(cfg).freqs_hz`` or ``gate_freqs_hz``.
    frontend : FrontEnd
        Link budget and antenna pattern.
    options : ModelOptions
    gate_bins : (lo, hi) or None
        Keep only scatterers whose beat bin ``m = K D N / (c F_s)`` lies in [lo, hi].
    sg : bool
        Multiply each scatterer by the S-G smoother's gain at its beat frequency.
    workers : int
        Worker processes (forked; threads where fork is unavailable) over frame chunks.
    chunk_elements : int
        Frames × facets per chunk (memory bound: roughly 100 bytes each).

    Returns
    -------
    (F, n_chirps, n_rx, nf) complex
        Samples in ADC counts (before window, errors, coupling, noise and quantisation).
    """
    d = derive(cfg)
    freqs = np.atleast_1d(np.asarray(freqs_hz, float))
    df = _check_uniform(freqs)
    tx, rx = antenna_positions(cfg, radar_xyz_m)
    F, nch, nrx = rx.shape[:3]
    w = _Work(k0=2 * np.pi * freqs[0] / C, dk=2 * np.pi * df / C, nk=len(freqs), split=_split(len(freqs)), freqs=freqs,
              beat_per_m=d.slope_hz_per_s / C * d.num_samples / d.sample_rate_hz, gate_bins=gate_bins, sg=sg,
              cfg=cfg, opts=options, q_ant=frontend.pattern_exponent)
    nclass = len(scene.classes)
    cspec = _class_spectra(scene, freqs)                 # (C, nf)
    tspec = _table_spectra(scene, freqs)
    tbl = scene.table
    tbl_gamma = np.conj(tbl.reflection(freqs)) if tbl is not None else np.zeros(len(freqs))
    paths = [(False, False, None)]
    if options.table_multipath and tbl is not None:
        paths += [(False, True, tbl_gamma), (True, False, tbl_gamma), (True, True, tbl_gamma ** 2)]
    per_frame = max(scene.num_facets + len(scene.points_m), 1)
    fchunk = int(np.clip(chunk_elements // per_frame, 1, F))
    scale = frontend.counts_per_field(freqs)             # (nf,)

    def run(sl: slice) -> np.ndarray:
        res = np.zeros((sl.stop - sl.start, nch, nrx, len(freqs)), complex)
        for c in range(nch):
            t_c, r_c = tx[sl, c], rx[sl, c]
            acc = np.zeros((sl.stop - sl.start, nrx, len(freqs)), complex)
            if scene.num_facets:
                for mt, mr, extra in paths:
                    blk = _facet_block(t_c, r_c, scene, w, nclass, mt, mr)
                    contrib = np.einsum("frck,ck->frk", blk, cspec)
                    acc += contrib if extra is None else contrib * extra
            acc += _point_block(t_c, r_c, scene, w)
            if options.table_return:
                acc += _table_block(t_c, r_c, scene, w, tspec)
            res[:, c] = acc * scale
        return res

    slices = [slice(i, min(i + fchunk, F)) for i in range(0, F, fchunk)]
    parts = _map_chunks(run, slices, workers)
    return np.concatenate(parts, axis=0) if parts else np.zeros((0, nch, nrx, len(freqs)), complex)


_JOBS: dict = {}


def _run_job(key: int, sl: slice) -> np.ndarray:
    return _JOBS[key](sl)


def _map_chunks(fn, slices: list, workers: int) -> list:
    """Evaluate ``fn`` on every slice: in forked worker processes when ``workers`` > 1 (the scene and
    positions are inherited, only the slices and results travel), else in this process. Falls back to
    threads where fork is unavailable. Results come back in order, so the output does not depend on
    ``workers``."""
    if workers <= 1 or len(slices) <= 1:
        return [fn(s) for s in slices]
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor
    if "fork" not in mp.get_all_start_methods():
        with ThreadPoolExecutor(max_workers=workers) as ex:
            return list(ex.map(fn, slices))
    key = id(fn)
    _JOBS[key] = fn
    try:
        with ProcessPoolExecutor(max_workers=min(workers, len(slices)), mp_context=mp.get_context("fork")) as ex:
            return list(ex.map(_run_job, [key] * len(slices), slices))
    finally:
        _JOBS.pop(key, None)


# ---------------------------------------------------------------------------------- gated path
def gate_noise_covariance(cfg: Config, noise_power: float) -> np.ndarray:
    """(M, M) covariance of the rebuilt gated samples for white complex noise of power ``noise_power``.

    The rebuild s_g[i] = (1/N) Σ_{b∈gate} X[b] e^{j2π b n_i / N} of the windowed FFT is linear in the
    raw samples: s_g = A diag(w) x with A[i, n] = (1/N) Σ_b e^{j2π b (n_i − n)/N}, so the covariance is
    ``σ² A diag(w²) A^H``.
    """
    d = derive(cfg)
    N = d.num_samples
    b = d.gate_bins
    ni = d.gate_sample_index
    n = np.arange(N)
    A = np.exp(2j * np.pi * b[None, None, :] * (ni[:, None, None] - n[None, :, None]) / N).sum(-1) / N
    w2 = d.window() ** 2
    return noise_power * (A * w2[None]) @ A.conj().T


def gated_samples(cfg: Config, scene: CompiledScene, radar_xyz_m: np.ndarray, *, rng: np.random.Generator | None,
                  frontend: FrontEnd = FrontEnd(), options: ModelOptions = ModelOptions(),
                  errors: HardwareErrors | None = None, noise: bool = True, workers: int = 1,
                  chunk_elements: int = 400_000) -> np.ndarray:
    """Gated wavenumber samples as the host rebuilds them from the wire frames.

    ``s_v[i] ≈ w[n_i] · x_v[n_i]`` at ``gate_freqs_hz`` (docs/design.md §3), with only the scatterers whose
    beat bin lies in the gate (± ``options.gate_margin_bins``; the TX→RX coupling is outside it),
    the S-G gain per scatterer when ``options.sg_response``, per-channel errors, and thermal noise
    with the exact covariance of the window + FFT + gate + rebuild chain.

    Parameters
    ----------
    cfg, scene, radar_xyz_m, frontend, options, workers, chunk_elements : see :func:`echo_samples`
    rng : numpy.random.Generator or None
        Noise draws (None only with ``noise=False``).
    errors : HardwareErrors or None
        Channel gains and delays (None: none).
    noise : bool

    Returns
    -------
    (F, n_channels, M) complex
        Channels v = 4 t + r (loops of the same TX averaged).
    """
    d = derive(cfg)
    g = cfg.gate
    mg = options.gate_margin_bins
    sg = options.sg_response and cfg.processing.sg_window_length > 0
    x = echo_samples(cfg, scene, radar_xyz_m, d.gate_freqs_hz, frontend=frontend, options=options,
                     gate_bins=(g.first_bin - mg, g.first_bin + g.num_bins - 1 + mg), sg=sg, workers=workers,
                     chunk_elements=chunk_elements)
    s = _channels(cfg, x)
    if errors is not None:
        s = s * errors.channel_response(d.gate_freqs_hz, s.shape[1])[None]
    idx = np.round(d.gate_sample_index).astype(int)
    s = s * d.window()[idx][None, None, :]
    if noise:
        if rng is None:
            raise ValueError("noise=True needs an rng")
        nloops = cfg.chirp.num_loops
        cov = gate_noise_covariance(cfg, frontend.noise_rms_counts(d.sample_rate_hz) ** 2 / nloops)
        L = np.linalg.cholesky(cov + 1e-12 * np.trace(cov).real / len(cov) * np.eye(len(cov)))
        z = (rng.standard_normal(s.shape) + 1j * rng.standard_normal(s.shape)) / np.sqrt(2)
        s = s + z @ L.T
    return s


def _channels(cfg: Config, x: np.ndarray) -> np.ndarray:
    """(F, n_chirps, n_rx, nf) → (F, n_tx · n_rx, nf), averaging the loops of each TX."""
    n_tx = len(cfg.chirp.tx_order)
    F, nch, nrx, nf = x.shape
    loops = nch // n_tx
    return x.reshape(F, loops, n_tx, nrx, nf).mean(axis=1).reshape(F, n_tx * nrx, nf)


# ------------------------------------------------------------------------------------ ADC path
def adc_samples(cfg: Config, scene: CompiledScene, radar_xyz_m: np.ndarray, *, rng: np.random.Generator | None,
                frontend: FrontEnd = FrontEnd(), options: ModelOptions = ModelOptions(),
                errors: HardwareErrors | None = None, noise: bool = True, coupling: bool = True,
                quantise: bool = True, workers: int = 1,
                chunk_elements: int = 100_000) -> tuple[np.ndarray, np.ndarray]:
    """Raw ADC frames: every chirp × RX × sample, as the radar's ADC buffer holds them.

    Parameters
    ----------
    cfg, scene, radar_xyz_m, frontend, options, workers, chunk_elements : see :func:`echo_samples`
    rng : numpy.random.Generator or None
    errors : HardwareErrors or None
        Per-channel gain and delay (applied to everything the channel receives, coupling included).
    noise, coupling, quantise : bool
        Thermal noise; TX→RX coupling at near range; rounding to the ADC step and int16 saturation.

    Returns
    -------
    adc : (F, n_chirps, n_rx, N, 2) int16 (I, Q) when ``quantise``, else (F, n_chirps, n_rx, N) complex
    saturated : (F,) bool — any sample of the frame clipped
    """
    d = derive(cfg)
    f = d.freqs_hz
    x = echo_samples(cfg, scene, radar_xyz_m, f, frontend=frontend, options=options, workers=workers,
                     chunk_elements=chunk_elements)
    F, nch, nrx, N = x.shape
    n_tx = len(cfg.chirp.tx_order)
    v = (np.arange(nch) % n_tx)[:, None] * nrx + np.arange(nrx)[None, :]      # (n_chirps, n_rx) channel
    if coupling:
        tx, rx = d.channel_tx_rx_m
        paths, amps = frontend.coupling_terms((tx, rx), d.centre_freq_hz)
        cpl = (amps[:, :, None] * np.exp(2j * np.pi * f[None, None, :] * paths[:, :, None] / C)).sum(1)  # (8, N)
        x = x + cpl[v][None]
    if errors is not None:
        resp = errors.channel_response(f, n_tx * nrx)
        x = x * resp[v][None]
    if noise:
        if rng is None:
            raise ValueError("noise=True needs an rng")
        sigma = frontend.noise_rms_counts(d.sample_rate_hz) / np.sqrt(2)
        x = x + sigma * (rng.standard_normal(x.shape) + 1j * rng.standard_normal(x.shape))
    if not quantise:
        return x, np.zeros(F, bool)
    step = frontend.quantum_counts()
    iq = np.stack([x.real, x.imag], axis=-1) / step
    iq = np.round(iq) * step
    sat = (iq > 32767) | (iq < -32768)
    saturated = sat.reshape(F, -1).any(axis=1)
    return np.clip(iq, -32768, 32767).astype(np.int16), saturated


def adc_to_complex(adc: np.ndarray) -> np.ndarray:
    """int16 (…, 2) I/Q pairs → complex128 (…)."""
    a = np.asarray(adc)
    return a[..., 0].astype(float) + 1j * a[..., 1].astype(float)


def range_fft_gate_rebuild(cfg: Config, adc_complex: np.ndarray, *, sg: bool = False,
                           dc_removal: bool = False) -> np.ndarray:
    """Reference fast-time chain on raw samples → gated wavenumber samples (for tests/comparisons).

    (optional DC removal, optional S-G smoothing) → window → N-point FFT → bins b0…b0+M−1 →
    ``s_g[i] = e^{+j2π b0 i / M} · IFFT_M(X[b0:b0+M])[i] · M / N`` (docs/design.md §3).

    Parameters
    ----------
    cfg : Config
    adc_complex : (…, N) complex
    sg, dc_removal : bool

    Returns
    -------
    (…, M) complex
    """
    d = derive(cfg)
    x = np.asarray(adc_complex, complex)
    if dc_removal:
        x = x - x.mean(axis=-1, keepdims=True)
    if sg and cfg.processing.sg_window_length > 0:
        from scipy.signal import savgol_filter
        x = savgol_filter(x.real, cfg.processing.sg_window_length, cfg.processing.sg_polyorder, axis=-1) + \
            1j * savgol_filter(x.imag, cfg.processing.sg_window_length, cfg.processing.sg_polyorder, axis=-1)
    X = np.fft.fft(x * d.window(), axis=-1)
    b0, M, N = cfg.gate.first_bin, cfg.gate.num_bins, d.num_samples
    i = np.arange(M)
    return np.exp(2j * np.pi * b0 * i / M) * np.fft.ifft(X[..., b0:b0 + M], axis=-1) * M / N
