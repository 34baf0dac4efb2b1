#!/usr/bin/env python3
"""Benchmark of the scan simulator (prints numbers, asserts nothing).

Times a full default scan (161 × 88 aperture positions: 11 serpentine passes; every radar frame of the
session, turns and the radar's pre-roll included) of the three-object demo scene (glass bowl, PP bowl,
glass tumbler on the table) on

* the gated path (M = 16 gated wavenumber samples per channel and frame), all frames;
* the raw-ADC path (2 chirps × 4 RX × 256 samples per frame), timed on a subset of frames spread over
  the scan and **scaled** to the whole session by the frame count (its cost is linear in frames);

with and without the table-multipath image paths, on ``--workers`` processes. Wall time depends on
what else runs on the machine: the load average and CPU seconds (this process + workers) are printed
with every number.

Usage: ``.venv/bin/python scripts/bench_sim.py [--workers 2] [--adc-frames 120] [--quick]``
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "host"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

import numpy as np  # noqa: E402

from fusegrasp.config import default_config, derive  # noqa: E402
from fusegrasp_sim.sim import ModelOptions, simulate_scan  # noqa: E402
from fusegrasp_sim.sim.cli import preset_scene  # noqa: E402


def _cpu() -> float:
    s = resource.getrusage(resource.RUSAGE_SELF)
    c = resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def _run(cfg, scene, path, opts, workers, frames=None):
    t0, c0 = time.perf_counter(), _cpu()
    res = simulate_scan(cfg, scene, path=path, rng=np.random.default_rng(0), options=opts, workers=workers,
                        frame_indices=frames)
    return res, time.perf_counter() - t0, _cpu() - c0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--adc-frames", type=int, default=120, help="frames timed on the ADC path (then scaled)")
    ap.add_argument("--quick", action="store_true", help="gated path on a subset too (scaled)")
    args = ap.parse_args()

    cfg = default_config()
    d = derive(cfg)
    scene = preset_scene("three")
    compiled = scene.compile(299_792_458.0 / d.freqs_hz.max() / 2)
    print(f"scene: 3 objects, {compiled.num_facets} facets at {compiled.spacing_m * 1e3:.2f} mm (λ/2), "
          f"{len(compiled.classes)} spectral classes; aperture {cfg.scan.nx} × {d.ny} positions")
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start; workers {args.workers}")

    probe = simulate_scan(cfg, preset_scene("empty"), rng=np.random.default_rng(0), noise=False,
                          frame_indices=np.arange(1))
    n_frames = len(probe.timeline.t_true_s)
    print(f"session: {n_frames} radar frames ({cfg.scan.nx * cfg.scan.passes} on the aperture lines, the rest "
          f"turns, holds and the radar's pre-/post-roll), {probe.trajectory.duration_s:.1f} s of motion")

    for mp in (True, False):
        opts = ModelOptions(table_multipath=mp)
        tag = "with table multipath" if mp else "direct + table return only"
        if args.quick:
            sub = np.linspace(0, n_frames - 1, 200).astype(int)
            _, wall, cpu = _run(cfg, compiled, "gated", opts, args.workers, sub)
            scale = n_frames / len(sub)
            print(f"gated path, {tag}: {len(sub)} frames in {wall:.2f} s → full scan ≈ {wall * scale:.1f} s "
                  f"(scaled), {len(sub) / wall:.1f} frames/s, {cpu / len(sub) * 1e3:.1f} CPU-ms/frame "
                  f"[load {os.getloadavg()[0]:.2f}]")
        else:
            res, wall, cpu = _run(cfg, compiled, "gated", opts, args.workers)
            print(f"gated path, {tag}: full scan {res.n_frames} frames in {wall:.1f} s, "
                  f"{res.n_frames / wall:.1f} frames/s, {cpu / res.n_frames * 1e3:.1f} CPU-ms/frame "
                  f"[load {os.getloadavg()[0]:.2f}]")
        sub = np.linspace(0, n_frames - 1, args.adc_frames).astype(int)
        _, wall, cpu = _run(cfg, compiled, "adc", opts, args.workers, sub)
        scale = n_frames / len(sub)
        print(f"ADC path, {tag}: {len(sub)} frames in {wall:.2f} s → full scan ≈ {wall * scale:.1f} s "
              f"(scaled from the subset), {len(sub) / wall:.1f} frames/s, {cpu / len(sub) * 1e3:.1f} "
              f"CPU-ms/frame [load {os.getloadavg()[0]:.2f}]")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
