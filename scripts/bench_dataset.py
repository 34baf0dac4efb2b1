"""Dataset generation throughput: RGB-D views per second per core (one process), radar pairs per
minute on the fast and full paths. ``--no-full`` skips the ~1 min full-path scan."""
import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from fusegrasp.config import default_config
from fusegrasp_sim.dataset.generate import SETS, _one_scene, _Radar
from fusegrasp_sim.radar_image import fast_radar_image, full_radar_image, reflectivity_points
from fusegrasp_sim.scenes import random_scene

ap = argparse.ArgumentParser()
ap.add_argument("--scenes", type=int, default=6)
ap.add_argument("--no-full", action="store_true")
ap.add_argument("--workers", type=int, default=2)
ap.add_argument("--bank", help="a PSF bank file to reuse (skips its 4.5 min build), e.g. out/psf_bank_lateral.npz")
args = ap.parse_args()
with tempfile.TemporaryDirectory() as tmp:
    out = Path(tmp)
    for name in ("stage1", "stage2"):
        spec = SETS[name]
        t = time.process_time(); w = time.time(); nv = 0
        for k in range(args.scenes):
            lights = ["strong_sun", "weak_sun", "indoor", "dark"][: spec.views_per_scene]
            nv += _one_scene(spec, k + 1, lights, None, out / name, None, 99)[1]
        cpu = time.process_time() - t
        print(f"{name} RGB-D ({spec.size[0]}x{spec.size[1]}, written): {nv / cpu:.2f} views/s/core "
              f"({nv} views, {cpu:.1f} CPU-s, {time.time() - w:.1f} s wall)")
    if args.bank:
        import shutil

        (out / "_cache").mkdir(parents=True, exist_ok=True)
        shutil.copy(args.bank, out / "_cache" / "psf_bank.npz")
    rad = _Radar("fast", out, args.workers)
    cfg = default_config()
    rng = np.random.default_rng(0)
    scenes = [random_scene(rng, n_objects=3) for _ in range(args.scenes)]
    w = time.time()
    for s in scenes:
        pos, amp, lobes = reflectivity_points(s.to_radar_scene(table=True), cfg)
        fast_radar_image(pos, amp, rad.bank, rng, lobes=lobes)
    dt = time.time() - w
    print(f"radar fast path: {60 * len(scenes) / dt:.1f} pairs/min ({dt / len(scenes):.2f} s a pair, 1 process; "
          f"PSF bank built once per output folder)")
    if not args.no_full:
        from fusegrasp_sim.radar_image.full import image_scan
        from fusegrasp_sim.sim import Scene

        _, bg = image_scan(cfg, Scene(), np.random.default_rng(1), workdir=tmp, name="bg", workers=args.workers)
        w = time.time()
        full_radar_image(scenes[0], cfg, rng, background_path=bg, workers=args.workers)
        dt = time.time() - w
        print(f"radar full path: {60 / dt:.2f} pairs/min ({dt:.0f} s a pair, {args.workers} worker processes, "
              f"{len(scenes[0].objects)} objects)")
