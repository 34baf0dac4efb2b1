"""Fast radar path vs the full simulation (docs/datasets.md, "Fast path vs full simulation"): default
scan, no table, noise off; points (0.01 m², at x, y = 4, −2 cm and 10, 7 cm) and solid PMMA cylinders
(r 2.5 cm, at 3, 1 cm and 9, −7 cm). Prints magnitude and complex errors over pixels above −20 dB of the
full image's peak, for the lateral PSF bank (7 × 7 nodes every 8 cm) and for the centre-only bank (one
PSF per height, before). ≈ 6 min on 2 cores (the lateral bank is ≈ 300 scans)."""
import time

import numpy as np

from fusegrasp.config import default_config
from fusegrasp_tools.radar_image import fast_radar_image, image_scan, make_psf_bank, reflectivity_points
from fusegrasp_tools.sim import Cylinder, PointTarget, Scene

cfg = default_config()
heights = np.arange(0, 0.1601, 0.005)
t = time.time()
bank = make_psf_bank(cfg, heights, np.random.default_rng(7), workers=2)
print(f"lateral bank: {bank.psf.shape}, {time.time() - t:.0f} s, {bank.psf.nbytes / 1e6:.0f} MB", flush=True)
bank0 = make_psf_bank(cfg, heights, np.random.default_rng(7), workers=2, node_step_m=None)
times = {0: [], 1: []}


def errors(a, b):
    roi = np.abs(a) > 0.1 * np.abs(a).max()
    em = np.linalg.norm((np.abs(b) - np.abs(a))[roi]) / np.linalg.norm(np.abs(a)[roi])
    ec = np.linalg.norm((b - a)[roi]) / np.linalg.norm(a[roi])
    pk = 20 * np.log10(np.abs(b).max() / np.abs(a).max())
    ia, ib = np.unravel_index(np.abs(a).argmax(), a.shape), np.unravel_index(np.abs(b).argmax(), b.shape)
    return em, ec, pk, np.hypot(ia[0] - ib[0], ia[1] - ib[1])


def report(name, scene, pos, amp):
    full, _ = image_scan(cfg, scene, np.random.default_rng(1), noise=False, workers=2)
    out = []
    for i, bk in enumerate((bank, bank0)):
        t = time.time()
        b = fast_radar_image(pos, amp, bk, None, noise=False)
        times[i].append(time.time() - t)
        em, ec, pk, mv = errors(full.image, b)
        out.append(f"magnitude {100 * em:.0f} %, complex {100 * ec:.0f} %, peak {pk:+.1f} dB, peak moved {mv:.0f} px")
    print(f"{name}: lateral bank: {out[0]} | centre only: {out[1]} | full peak "
          f"{20 * np.log10(np.abs(full.image).max()):.0f} dB", flush=True)


for xy in ((0.04, -0.02), (0.10, 0.07)):
    for h in (0.0, 0.03, 0.06, 0.09, 0.12, 0.15):
        p = (*xy, h)
        report(f"point {100 * h:.0f} cm at {100 * xy[0]:.0f}, {100 * xy[1]:.0f} cm",
               Scene(points=(PointTarget(p, 0.01),), table=None), np.array([p]), np.array([0.01 + 0j]))
for xy in ((0.03, 0.01), (0.09, -0.07)):
    for h in (0.05, 0.08, 0.12):
        sc = Scene(objects=(Cylinder(xy, 0.025, h),), table=None)
        pos, amp = reflectivity_points(sc, cfg)
        report(f"PMMA cylinder {100 * h:.0f} cm at {100 * xy[0]:.0f}, {100 * xy[1]:.0f} cm", sc, pos, amp)
print(f"fast_radar_image, mean over the scenes: lateral bank {np.mean(times[0]):.2f} s, centre only "
      f"{np.mean(times[1]):.2f} s", flush=True)
