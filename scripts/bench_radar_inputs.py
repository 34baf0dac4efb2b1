#!/usr/bin/env python3
"""Cost of the depth network's radar inputs from a scan (prints numbers, asserts nothing).

On the default aperture (161 × 88 positions, gated path: M = 16 wavenumbers) and the padded 512 × 512
field of view, times in the same run: the table-plane ``rma`` (the reference), the z-stack at
``(0,) + RADAR_PLANES_M`` that ``fusegrasp.infer.radar_inputs`` needs, and ``radar_inputs`` itself
(six planes into the camera's 160 × 120 view, the top map, the normalisations). The scan-to-grasp
budget is "well under 1 s" on 2 cores (docs/design.md §7).

Usage: ``.venv/bin/python scripts/bench_radar_inputs.py [--repeats N]``
"""
from __future__ import annotations

import argparse

import numpy as np
from bench_sar import timeit  # this script's folder is on sys.path when it runs

from fusegrasp.config import default_config, derive
from fusegrasp.infer import RADAR_PLANES_M, radar_inputs
from fusegrasp.radar.aperture import Aperture
from fusegrasp.radar.imaging import DEFAULT_PAD, image_from_aperture


def timed(fn, repeats):
    """(min, median) seconds of ``repeats`` warm calls (one call first caches the phase factors)."""
    fn()
    return timeit(fn, repeats)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    dv = derive(default_config())
    x, y, z0, freqs = dv.aperture_x_m, dv.aperture_y_m, dv.cfg.scan.z0_m, dv.gate_freqs_hz
    ny, nx = y.size, x.size
    rng = np.random.default_rng(0)
    data = (rng.standard_normal((ny, nx, len(freqs))) + 1j * rng.standard_normal((ny, nx, len(freqs)))).astype(np.complex64)
    aper = Aperture(data, x, y, freqs, z0, np.ones((ny, nx), bool), np.zeros(3))
    heights = (0.0,) + RADAR_PLANES_M
    t_table = timed(lambda: image_from_aperture(aper, pad_to=DEFAULT_PAD), a.repeats)
    t_stack = timed(lambda: image_from_aperture(aper, pad_to=DEFAULT_PAD, heights_m=heights), a.repeats)
    img = image_from_aperture(aper, pad_to=DEFAULT_PAD, heights_m=heights)
    K = np.array([[615.0, 0, 319.5], [0, 615.0, 239.5], [0, 0, 1]])          # a D435-like 640 × 480 colour frame
    R_wc = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])
    t_inputs = timed(lambda: radar_inputs(img, K=K, image_size=(640, 480), R_wc=R_wc,
                                          position_m=np.array([0.0, 0.0, 0.45]),
                                          full_scale=float(np.abs(img.stack).max())), a.repeats)
    print(f"aperture {nx} x {ny}, {len(freqs)} wavenumbers, field {DEFAULT_PAD[0]} x {DEFAULT_PAD[1]}, z0 {z0} m; "
          f"min / median of {a.repeats} warm runs")
    print(f"  table-plane rma (reference)       {t_table[0] * 1e3:8.1f} / {t_table[1] * 1e3:8.1f} ms")
    print(f"  z-stack rma, {len(heights)} planes            {t_stack[0] * 1e3:8.1f} / {t_stack[1] * 1e3:8.1f} ms"
          f"   ({t_stack[1] / t_table[1]:.2f}x the table plane)")
    print(f"  radar_inputs (camera view, top map) {t_inputs[0] * 1e3:6.1f} / {t_inputs[1] * 1e3:8.1f} ms"
          f"   ({t_inputs[1] / t_table[1]:.2f}x the table plane)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
