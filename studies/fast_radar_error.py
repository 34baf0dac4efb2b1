"""Fast radar path vs the full simulation (docs/datasets.md, "Fast path vs full simulation").

Default 161 x 88 scan, noise off. Errors over the pixels above -20 dB of the full image's peak:
magnitude ||fast| - |full|| / ||full||, complex ||fast - full|| / ||full||, and the peak ratio.

1. points (0.01 m^2) at 0-15 cm above the table, near (4, -2 cm) and off (10, 7 cm) the aperture centre,
   no table;
2. single catalogue objects of 2.5-15 cm height standing on the table: the full path with the table and
   its empty-table background subtracted, as the dataset generator's ``--radar full`` makes them;
3. random training scenes (1-4 objects) the same way.

    python studies/fast_radar_error.py [--bank out/psf_bank_lateral.npz] [--figure docs/figures/fast_vs_full.png]

About 13 min on 2 cores (4.5 min of it the PSF bank, reused from --bank when that file exists).
"""
import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from fusegrasp.config import default_config
from fusegrasp_sim.radar_image import PSFBank, fast_radar_image, image_scan, make_psf_bank, reflectivity_points
from fusegrasp_sim.scenes.catalogue import get_entry
from fusegrasp_sim.scenes.placement import PlacedObject, TabletopScene, random_scene
from fusegrasp_sim.sim import PointTarget, Scene

OBJECTS = [("plate_a_glass", (0.03, 0.01)), ("bowl_a_plastic", (0.10, -0.06)), ("cylinder_a_glass", (0.03, 0.01)),
           ("cup_a_glass", (-0.09, 0.07)), ("can_metal", (0.03, 0.01)), ("cylinder_t_glass", (0.12, 0.05)),
           ("glass_a_glass", (0.03, 0.01)), ("vase_a_plastic", (-0.06, -0.10))]


def errors(a, b):
    roi = np.abs(a) > 0.1 * np.abs(a).max()
    em = np.linalg.norm((np.abs(b) - np.abs(a))[roi]) / np.linalg.norm(np.abs(a)[roi])
    ec = np.linalg.norm((b - a)[roi]) / np.linalg.norm(a[roi])
    pk = 20 * np.log10(np.abs(b).max() / np.abs(a).max())
    return em, ec, pk


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bank", default="out/psf_bank_lateral.npz", help="PSF bank cache (built when missing)")
    ap.add_argument("--figure", default="out/fast_vs_full.png")
    ap.add_argument("--scenes", type=int, default=4)
    a = ap.parse_args(argv)
    cfg = default_config()
    t = time.time()
    if Path(a.bank).is_file():
        bank = PSFBank.load(a.bank)
    else:
        bank = make_psf_bank(cfg, np.arange(0, 0.1601, 0.005), np.random.default_rng(7), workers=2)
        Path(a.bank).parent.mkdir(parents=True, exist_ok=True)
        bank.save(a.bank)
    print(f"PSF bank {bank.psf.shape}: {time.time() - t:.0f} s", flush=True)
    work = tempfile.TemporaryDirectory(prefix="fast_err_")
    bg = Path(work.name) / "background.mcap"
    image_scan(cfg, Scene(), np.random.default_rng(8), workdir=work.name, name="background", noise=False)
    rows, shown, times = [], [], []

    def compare(name, height, full, pos, amp, lobes=None):
        t0 = time.time()
        fast = fast_radar_image(pos, amp, bank, None, noise=False, lobes=lobes)
        times.append(time.time() - t0)
        em, ec, pk = errors(full, fast)
        rows.append((name, height, em, ec, pk))
        print(f"| {name} | {100 * height:.1f} cm | {100 * em:.0f} % | {100 * ec:.0f} % | {pk:+.1f} dB |", flush=True)
        return fast

    print("| scatterer | height | magnitude error | complex error | peak |\n|---|---|---|---|---|")
    for xy in ((0.04, -0.02), (0.10, 0.07)):
        for h in (0.0, 0.03, 0.06, 0.09, 0.12, 0.15):
            p = (*xy, h)
            full, _ = image_scan(cfg, Scene(points=(PointTarget(p, 0.01),), table=None), np.random.default_rng(1),
                                 noise=False)
            compare(f"point at {100 * xy[0]:.0f}, {100 * xy[1]:.0f} cm, no table", h, full.image, np.array([p]),
                    np.array([0.01 + 0j]))

    def on_table(name, scene: TabletopScene, height):
        full, _ = image_scan(cfg, scene.to_radar_scene(table=True), np.random.default_rng(1), background_path=bg,
                             noise=False, workdir=work.name, name="scene")
        pos, amp, lobes = reflectivity_points(scene.to_radar_scene(table=True), cfg)
        fast = compare(name, height, full.image, pos, amp, lobes)
        shown.append((name, full.image, fast))

    for key, xy in OBJECTS:
        spec = get_entry(key)
        on_table(f"{key} at {100 * xy[0]:.0f}, {100 * xy[1]:.0f} cm, on the table", TabletopScene((PlacedObject(spec, xy),)),
                 spec.height_m or spec.size_m[2])
    for i in range(a.scenes):
        sc = random_scene(np.random.default_rng(100 + i), split="train")
        hs = [o.spec.height_m or o.spec.size_m[2] for o in sc.objects]
        on_table(f"random scene {i}: " + ", ".join(o.spec.name for o in sc.objects), sc, max(hs))
    print(f"fast_radar_image: {np.mean(times):.2f} s a scene on average (1 process)")
    _figure(shown, a.figure)


def _figure(shown, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pick = [s for s in shown if "random" not in s[0]][::2][:3] + [s for s in shown if "random" in s[0]][:2]
    fig, ax = plt.subplots(len(pick), 2, figsize=(7, 3.2 * len(pick)))
    for r, (name, full, fast) in enumerate(pick):
        pk = np.abs(full).max()
        for c, (img, what) in enumerate(((full, "full path"), (fast, "fast path"))):
            ax[r, c].imshow(20 * np.log10(np.abs(img) / pk + 1e-9), vmin=-35, vmax=0, origin="lower", cmap="viridis")
            ax[r, c].set_title(f"{what}: {name[:38]}", fontsize=7)
            ax[r, c].axis("off")
    fig.suptitle("table-plane radar image, dB re the full path's peak (35 dB range)", fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    print(f"figure: {path}")


if __name__ == "__main__":
    main()
