#!/usr/bin/env python3
"""Benchmark of the SAR image formers (prints numbers, asserts nothing): ``make bench``.

Times ``fusegrasp.radar.sar.rma`` on the default aperture (161 × 88 positions) for

* the full band (256 wavenumbers) and the gated path (M = 16 rebuilt wavenumbers at gate_freqs_hz),
* on the aperture's own grid and on the default padded field of view (512 × 512),

against one plain ``scipy.fft.fft2`` pass over the same cube (axes y, x; same dtype, same workers) and
against back-projection, which is far too slow to run on the whole grid: it is timed on a small pixel
subgrid and scaled by the pixel count (its cost is linear in pixels). Memory: the tracemalloc peak of
NumPy allocations during the call (pocketfft's internal scratch is not tracked) and, in a fresh child
process, the growth of peak RSS over one cold call (everything: scratch, threads, the phase cache).
Cold = first call for a geometry (phase factors computed), warm = cached phase factors.

Two sections come first: the peak error of single point targets 2-34 mm off centre in y (on pixel
centres, every 8th frequency) on the aperture's own FFT grid (no wrap guard), on the default FFT grid and
at 512 × 512, with the default grid's cost against the own one (back-to-back pairs); and the phase cache
under calls alternating between geometries: how many phase-factor chunks the rounds compute, and each
call's time against the same geometry repeated and against no cache, all in the same rounds.

Usage: ``.venv/bin/python scripts/bench_sar.py [--repeats N] [--quick]``
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "host"))

import numpy as np  # noqa: E402
import scipy  # noqa: E402
import scipy.fft as sfft  # noqa: E402

from fusegrasp.config import default_config, derive  # noqa: E402
from fusegrasp.radar import sar  # noqa: E402


def timeit(fn, repeats):
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return min(ts), statistics.median(ts)


def paired(fn_a, fn_b, repeats):
    """Time a and b alternately; (min, median) of each and the median of the per-pair ratios a / b.

    This VM's speed drifts by 2-4x over seconds, so a ratio of neighbouring runs is steadier than a
    ratio of separately taken minima.
    """
    ta, tb = [], []
    for _ in range(repeats):
        for fn, ts in ((fn_a, ta), (fn_b, tb)):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
    ratio = statistics.median(a / b for a, b in zip(ta, tb))
    return (min(ta), statistics.median(ta)), (min(tb), statistics.median(tb)), ratio


def peak_alloc(fn):
    tracemalloc.start()
    tracemalloc.reset_peak()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak


def bp_scaled(data, x, y, freqs, z0, pad_to, sub):
    """Back-projection on a sub × sub pixel patch of the output grid, scaled to the whole grid."""
    xi, yi = sar.image_grid(x, y, pad_to=pad_to)
    cx, cy = xi.size // 2, yi.size // 2
    xs, ys = xi[cx - sub // 2: cx - sub // 2 + sub], yi[cy - sub // 2: cy - sub // 2 + sub]
    t0 = time.perf_counter()
    sar.backprojection(data, x, y, freqs, z0, x_img=xs, y_img=ys)
    t = time.perf_counter() - t0
    return t * (xi.size * yi.size) / (sub * sub), t, sub * sub, xi.size * yi.size


def _cube(ny, nx, nf, seed=0):
    """Random complex64 cube, filled row by row (no complex128 temporaries to inflate peak RSS)."""
    rng = np.random.default_rng(seed)
    cube = np.empty((ny, nx, nf), np.complex64)
    for j in range(ny):
        cube[j].real = rng.standard_normal((nx, nf), np.float32)
        cube[j].imag = rng.standard_normal((nx, nf), np.float32)
    return cube


def _peak_rss_kib() -> int:
    from fusegrasp.memory import peak_rss_mb

    return int(peak_rss_mb() * 1024)


def child(case: str) -> int:
    """One cold rma call in a fresh process; print the growth of peak RSS (KiB) as JSON."""
    dv = derive(default_config())
    gated, padded = case.split(",")
    freqs = dv.gate_freqs_hz if gated == "gated" else dv.freqs_hz
    pad = (512, 512) if padded == "pad" else None
    x, y = dv.aperture_x_m, dv.aperture_y_m
    cube = _cube(y.size, x.size, freqs.size)
    sar.rma(cube[:2, :2, :1], x[:2], y[:2], freqs[:1], 0.4)          # threads, imports, small buffers
    before = _peak_rss_kib()
    sar.rma(cube, x, y, freqs, dv.cfg.scan.z0_m, pad_to=pad)
    after = _peak_rss_kib()
    print(json.dumps({"before_kib": before, "after_kib": after}))
    return 0


def rss_growth_mib(gated: bool, padded: bool) -> float:
    case = f"{'gated' if gated else 'full'},{'pad' if padded else 'own'}"
    out = subprocess.run([sys.executable, __file__, "--child", case], capture_output=True, text=True, check=True)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    return (r["after_kib"] - r["before_kib"]) / 1024


def _subpixel_peak(img, xi, yi):
    """Magnitude peak refined per axis by a parabola through the log-magnitudes of it and its neighbours."""
    m = np.log(np.abs(img))
    j, i = np.unravel_index(np.argmax(m), m.shape)
    (a, b, c), (d, e, f) = m[j, i - 1:i + 2], m[j - 1:j + 2, i]
    return xi[i] + 0.5 * (a - c) / (a - 2 * b + c) * (xi[1] - xi[0]), yi[j] + 0.5 * (d - f) / (d - 2 * e + f) * (yi[1] - yi[0])


def _no_wrap_guard(fn):
    """Run fn with the RMA's FFT grid at the output size (rounded to a fast length), as before the guard."""
    default = sar._WRAP_DEPTHS
    sar._WRAP_DEPTHS = 0.0
    try:
        return fn()
    finally:
        sar._WRAP_DEPTHS = default


def peak_errors(dv, z0, reps):
    """Print the largest |peak - truth| (mm) of single off-centre targets for three FFT grids, and the cost
    of the default grid against the aperture's own one (paired, same run)."""
    x, y, freqs = dv.aperture_x_m, dv.aperture_y_m, dv.freqs_hz[::8]
    steps = [(0, 2), (5, 8), (-20, -14), (40, 20), (-60, 28), (10, -28), (25, -2), (-35, 24)]
    ox = [abs(x[80 + a] - x[80]) * 1e3 for a, _ in steps]
    oy = [abs(y[44 + b] - y[44]) * 1e3 for _, b in steps]
    print(f"peak error of a single point target on a pixel centre, {len(steps)} positions "
          f"{min(oy):.1f}-{max(oy):.1f} mm off centre in y, {min(ox):.1f}-{max(ox):.1f} mm in x; z0 = {z0} m, "
          f"nf = {freqs.size} (every 8th frequency), parabolic sub-pixel peak:")
    for label, pad, guard in [("own grid, no wrap guard (old default)", None, False), ("rma default", None, True),
                              ("pad_to=(512, 512)", (512, 512), True)]:
        py, px = (y.size, x.size) if pad is None else pad

        def run():
            err = []
            for a, b in steps:
                p = (x[80 + a], y[44 + b], z0)
                img = sar.rma(sar.point_target_data(x, y, freqs, [p]), x, y, freqs, z0, pad_to=pad)
                xi, yi = sar.image_coordinates(x, y, img.shape)
                ex, ey = _subpixel_peak(img, xi, yi)
                err.append((abs(ex - p[0]) * 1e3, abs(ey - p[1]) * 1e3))
            return np.max(err, axis=0), sar._fft_len(py, y[1] - y[0], z0), sar._fft_len(px, x[1] - x[0], z0)

        e, fy, fx = run() if guard else _no_wrap_guard(run)
        print(f"  {label:38s} FFT grid {fy}x{fx}: max |error| x {e[0]:.4f} mm, y {e[1]:.4f} mm")
    cube = _cube(y.size, x.size, dv.freqs_hz.size, seed=2)
    for label, f in (("full band", dv.freqs_hz), ("gated M=16", dv.gate_freqs_hz)):
        c = cube[:, :, :f.size]
        sar.clear_phase_cache()
        (dmin, dmed), (omin, omed), ratio = paired(lambda: sar.rma(c, x, y, f, z0),
                                                   lambda: _no_wrap_guard(lambda: sar.rma(c, x, y, f, z0)), reps)
        print(f"  cost, {label} (nf={f.size}), own output grid, warm: default {dmin * 1e3:.1f} / {dmed * 1e3:.1f} ms, "
              f"no wrap guard {omin * 1e3:.1f} / {omed * 1e3:.1f} ms (min / median); default / no guard "
              f"{ratio:.2f}x (median of back-to-back pairs)")
    sar.clear_phase_cache()
    print()


def cache_alternation(dv, z0, reps):
    """Geometries called in turn: phase factors computed per round, and per-call times against the same
    geometry called twice in a row and against no cache (back-to-back pairs in the same rounds)."""
    from fusegrasp.infer.preprocess import RADAR_PLANES_M

    x, y = dv.aperture_x_m, dv.aperture_y_m
    full, gated = _cube(y.size, x.size, dv.freqs_hz.size), _cube(y.size, x.size, dv.gate_freqs_hz.size, seed=1)
    depths = z0 - np.array((0.0,) + tuple(RADAR_PLANES_M))
    calls = {"full band, own grid": lambda: sar.rma(full, x, y, dv.freqs_hz, z0),
             "gated, 512x512": lambda: sar.rma(gated, x, y, dv.gate_freqs_hz, z0, pad_to=(512, 512)),
             f"gated, 512x512, {depths.size} planes": lambda: sar.rma(gated, x, y, dv.gate_freqs_hz, z0,
                                                                      pad_to=(512, 512), z_planes=depths)}
    computed = [0]
    real = sar._phase_factors

    def counting(*a):
        computed[0] += 1
        return real(*a)

    sar._phase_factors = counting
    try:
        sar.clear_phase_cache()
        size = {}
        for label, fn in calls.items():
            before = sar._phase_cache_bytes
            fn()
            size[label] = (sar._phase_cache_bytes - before) / 2**20
        held = sar._phase_cache_bytes / 2**20
        computed[0] = 0

        def rounds():
            """Per round, each geometry twice: the first call follows another geometry (in turn), the
            second the same one (repeated)."""
            turn, rep, ratio = ({label: [] for label in calls} for _ in range(3))
            for _ in range(reps):
                for label, fn in calls.items():
                    for ts in (turn, rep):
                        t0 = time.perf_counter()
                        fn()
                        ts[label].append(time.perf_counter() - t0)
                    ratio[label].append(turn[label][-1] / rep[label][-1])
            return {label: (statistics.median(turn[label]), statistics.median(rep[label]),
                            statistics.median(ratio[label])) for label in calls}

        cached = rounds()
        n_cached = computed[0]
        sar.set_phase_cache_limit(0)
        try:
            computed[0] = 0
            uncached = rounds()
            n_uncached = computed[0]
        finally:
            sar.set_phase_cache_limit(sar.PHASE_CACHE_DEFAULT_BYTES)
    finally:
        sar._phase_factors = real
        sar.clear_phase_cache()
    print(f"phase cache, {len(calls)} geometries called in turn ({reps} rounds; limit "
          f"{sar.PHASE_CACHE_DEFAULT_BYTES / 2**20:.0f} MiB, holding {held:.1f} MiB after one call each): "
          f"phase-factor chunks computed in the rounds: cache on {n_cached}, cache off {n_uncached}")
    print("  per-call medians (ms), in turn / repeated, and the median ratio of back-to-back pairs:")
    for label in calls:
        t, r, q = cached[label]
        tu, ru, qu = uncached[label]
        print(f"  {label:30s} cached {size[label]:5.1f} MiB: cache on {t * 1e3:6.1f} / {r * 1e3:6.1f} ({q:.2f}x); "
              f"cache off {tu * 1e3:6.1f} / {ru * 1e3:6.1f} ({qu:.2f}x); cache off / on (in turn) {tu / t:.2f}x")
    print()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15, help="timed repeats per case (min and median printed)")
    ap.add_argument("--quick", action="store_true", help="fewer repeats, smaller back-projection patches")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return child(args.child)
    reps = 3 if args.quick else args.repeats

    dv = derive(default_config())
    x, y, z0 = dv.aperture_x_m, dv.aperture_y_m, dv.cfg.scan.z0_m
    rng = np.random.default_rng(0)
    ny, nx = y.size, x.size
    print(f"SAR benchmark: aperture {nx} x {ny}, z0 = {z0} m, {os.cpu_count()} CPU(s), "
          f"{platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"NumPy {np.__version__}, SciPy {scipy.__version__}")
    print("rma: precision single, workers -1 (all CPUs), default chunking; times are min / median of "
          f"{reps} runs (ms; a quarter as many runs for the padded full band)\n")

    peak_errors(dv, z0, reps)
    cache_alternation(dv, z0, reps)

    cases = [("full band", dv.freqs_hz), ("gated M=16", dv.gate_freqs_hz)]
    rows = []
    for label, freqs in cases:
        nf = freqs.size
        cube128 = (rng.standard_normal((ny, nx, nf)) + 1j * rng.standard_normal((ny, nx, nf)))
        cube64 = cube128.astype(np.complex64)
        for pad in (None, (512, 512)):
            grid = f"{nx}x{ny}" if pad is None else "512x512 pad"
            r = max(2, reps // (4 if pad and nf > 16 else 1))
            sar.clear_phase_cache()
            t0 = time.perf_counter()
            sar.rma(cube64, x, y, freqs, z0, pad_to=pad)
            cold = time.perf_counter() - t0
            cached_mib = sar._phase_cache_bytes / 2**20
            fy, fx = (ny, nx) if pad is None else pad
            warm64, fft64, ratio64 = paired(lambda: sar.rma(cube64, x, y, freqs, z0, pad_to=pad),
                                            lambda: sfft.fft2(cube64, s=(fy, fx), axes=(0, 1), workers=-1), r)
            warm128, fft128, ratio128 = paired(lambda: sar.rma(cube128, x, y, freqs, z0, pad_to=pad),
                                               lambda: sfft.fft2(cube128, s=(fy, fx), axes=(0, 1), workers=-1), r)
            mem = peak_alloc(lambda: sar.rma(cube64, x, y, freqs, z0, pad_to=pad))
            rss = rss_growth_mib(nf == 16, pad is not None)
            sub = (8 if args.quick else 16) if nf > 16 else (16 if args.quick else 32)
            bp_est, bp_t, bp_pix, all_pix = bp_scaled(cube64, x, y, freqs, z0, pad, sub)
            rows.append((label, grid, nf, cold, warm64, ratio64, mem, rss, bp_est))
            print(f"[{label}, {grid}, nf={nf}]  FFT grid {sar._fft_len(fy, y[1] - y[0], z0)}x"
                  f"{sar._fft_len(fx, x[1] - x[0], z0)}, phase factors cached {cached_mib:.1f} MiB")
            print(f"  rma complex64 input : cold {cold * 1e3:8.1f}   warm {warm64[0] * 1e3:8.1f} / "
                  f"{warm64[1] * 1e3:8.1f}")
            print(f"  rma complex128 input:                 warm {warm128[0] * 1e3:8.1f} / {warm128[1] * 1e3:8.1f}")
            print(f"  one scipy.fft.fft2 pass over the cube (zero-padded to {fy}x{fx}): complex64 "
                  f"{fft64[0] * 1e3:.1f} / {fft64[1] * 1e3:.1f}, complex128 {fft128[0] * 1e3:.1f} / "
                  f"{fft128[1] * 1e3:.1f}")
            print(f"  rma / fft2 pass (same dtype, median of back-to-back pairs): complex64 {ratio64:.2f}x, "
                  f"complex128 {ratio128:.2f}x")
            print(f"  back-projection: {bp_t:.2f} s on a {sub}x{sub} patch ({bp_pix} px), "
                  f"scaled x{all_pix / bp_pix:.0f} to {all_pix} px = {bp_est:.0f} s (estimate) "
                  f"-> rma is {bp_est / warm64[0]:.0f}x faster")
            print(f"  memory: peak NumPy allocation during a warm rma (tracemalloc, input excluded) "
                  f"{mem / 2**20:.1f} MiB; peak-RSS growth over a cold call in a fresh process {rss:.1f} MiB; "
                  f"input cube {cube64.nbytes / 2**20:.1f} MiB (c64)\n")
    cached = sum(sum(a.nbytes for a in v) for v in sar._phase_cache.values())
    print(f"phase cache now holds {cached / 2**20:.1f} MiB "
          f"(limit {sar._phase_cache_limit / 2**20:.0f} MiB)")
    print(f"this process's peak RSS (the baselines' complex128 padded cube dominates it): "
          f"{_peak_rss_kib() / 1024:.0f} MiB\n")
    print("summary (warm, complex64 input, min ms):  target: full band < 100 ms, gated < 20 ms (own grid, 2 cores)")
    targets = {("full band", "own"): 0.100, ("gated M=16", "own"): 0.020}
    for label, grid, nf, cold, w64, ratio, mem, rss, bpe in rows:
        target = targets.get((label, "pad" if "pad" in grid else "own"))
        verdict = "" if target is None else f", target {'met' if w64[0] < target else 'MISSED'}"
        print(f"  {label:11s} {grid:12s} rma {w64[0] * 1e3:7.1f} ms (median {w64[1] * 1e3:7.1f}, "
              f"cold {cold * 1e3:7.1f}) = {ratio:.2f}x one fft2 pass, "
              f"1/{bpe / w64[0]:.0f} of back-projection (scaled), +{rss:.0f} MiB RSS{verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
