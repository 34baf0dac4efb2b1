"""Fast radar path vs the full simulation (docs/datasets.md, "Fast path vs full simulation"): default
scan, no table, noise off; points (0.01 m², at x, y = 4, −2 cm) and solid PMMA cylinders (r 2.5 cm, at
3, 1 cm). Prints magnitude and complex errors over pixels above −20 dB of the full image's peak."""
import numpy as np

from fusegrasp.config import default_config
from fusegrasp_tools.radar_image import fast_radar_image, image_scan, make_psf_bank, reflectivity_points
from fusegrasp_tools.sim import Cylinder, PointTarget, Scene

cfg = default_config()
bank = make_psf_bank(cfg, np.arange(0, 0.1601, 0.005), np.random.default_rng(7), workers=2)
dx = bank.x_m[1] - bank.x_m[0]


def report(name, scene, pos, amp):
    full, _ = image_scan(cfg, scene, np.random.default_rng(1), noise=False, workers=2)
    a, b = full.image, fast_radar_image(pos, amp, bank, None, noise=False)
    roi = np.abs(a) > 0.1 * np.abs(a).max()
    em = np.linalg.norm((np.abs(b) - np.abs(a))[roi]) / np.linalg.norm(np.abs(a)[roi])
    ec = np.linalg.norm((b - a)[roi]) / np.linalg.norm(a[roi])
    pk = 20 * np.log10(np.abs(b).max() / np.abs(a).max())
    ia, ib = np.unravel_index(np.abs(a).argmax(), a.shape), np.unravel_index(np.abs(b).argmax(), b.shape)
    print(f"{name}: magnitude {100 * em:.0f} %, complex {100 * ec:.0f} %, peak {pk:+.1f} dB, "
          f"peak moved {np.hypot(ia[0] - ib[0], ia[1] - ib[1]):.0f} px, full peak {20 * np.log10(np.abs(a).max()):.0f} dB",
          flush=True)


for h in (0.0, 0.03, 0.06, 0.09, 0.12, 0.15):
    p = (0.04, -0.02, h)
    report(f"point {100 * h:.0f} cm", Scene(points=(PointTarget(p, 0.01),), table=None), np.array([p]),
           np.array([0.01 + 0j]))
for h in (0.05, 0.08, 0.12):
    sc = Scene(objects=(Cylinder((0.03, 0.01), 0.025, h),), table=None)
    pos, amp = reflectivity_points(sc, cfg)
    report(f"PMMA cylinder {100 * h:.0f} cm", sc, pos, amp)
