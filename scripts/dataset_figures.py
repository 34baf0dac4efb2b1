"""docs/figures/dataset_samples.png (one scene under the four lighting scenes: RGB, raw depth, GT
depth, mask, radar) and the simulated depth-artifact statistics per lighting scene (printed, and
written to out/dataset_stats.json)."""
import argparse
import json
from dataclasses import replace
from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from fusegrasp_sim.dataset.generate import _Radar
from fusegrasp_sim.radar_image import to_camera_view, fast_radar_image, reflectivity_points
from fusegrasp_sim.rgbd import D435_COLOR_640, artifact_statistics, capture_pose, expose, raw_depth, render_view
from fusegrasp_sim.scenes import LIGHTING, random_scene

ap = argparse.ArgumentParser()
ap.add_argument("--stats-scenes", type=int, default=24)
ap.add_argument("--out", default="docs/figures/dataset_samples.png")
args = ap.parse_args()
rng = np.random.default_rng(6)
intr = D435_COLOR_640
scene = random_scene(np.random.default_rng(11), n_objects=3, background="complex")
rad = _Radar("fast", Path("out/dataset_cache"), 2)
pos, amp, lobes = reflectivity_points(scene.to_radar_scene(table=True), rad.cfg)
rimg = fast_radar_image(pos, amp, rad.bank, rng, lobes=lobes)
fig, axes = plt.subplots(4, 5, figsize=(15, 9.6))
for r, L in enumerate(LIGHTING):
    s = replace(scene, lighting=L)
    pose = capture_pose()
    v = render_view(s, intr, pose)
    rgb, info = expose(v.radiance, LIGHTING[L], rng)
    raw = raw_depth(v, LIGHTING[L], rng, rgb=rgb)
    rv, valid = to_camera_view(rimg, rad.bank.x_m, rad.bank.y_m, D435_COLOR_640.scaled(160, 120), pose)
    db = 20 * np.log10(np.maximum(np.abs(rv), 1e-30) / np.abs(rv).max())
    for c, (im, title, kw) in enumerate([
            (rgb, f"RGB — {L} ({info['exposure_ms']:.1f} ms, gain {info['gain']:.1f})", {}),
            (np.where(raw > 0, raw, np.nan), "raw depth (white: none)", dict(cmap="viridis", vmin=0.42, vmax=0.62)),
            (v.depth_gt_m, "GT depth", dict(cmap="viridis", vmin=0.42, vmax=0.62)),
            (v.transparent, "transparent mask", dict(cmap="gray")),
            (np.where(valid, db, np.nan), "radar 160x120 (dB, fast path)", dict(cmap="magma", vmin=-30, vmax=0))]):
        axes[r, c].imshow(im, **kw)
        axes[r, c].set_title(title, fontsize=8)
        axes[r, c].axis("off")
fig.suptitle("objects: " + ", ".join(o.spec.name for o in scene.objects) + f"; background {scene.background}")
fig.tight_layout()
fig.savefig(args.out, dpi=80)
print("wrote", args.out)
# artifact statistics per lighting scene, same scenes under each light
sc = [random_scene(np.random.default_rng(100 + k)) for k in range(args.stats_scenes)]
i320 = D435_COLOR_640.scaled(320, 240)
res = {}
for L in LIGHTING:
    acc = np.zeros(3)
    for s in sc:
        s = replace(s, lighting=L)
        v = render_view(s, i320, capture_pose())
        rgb, _ = expose(v.radiance, LIGHTING[L], rng, fx_px=i320.fx)
        a = artifact_statistics(raw_depth(v, LIGHTING[L], rng, rgb=rgb), v.depth_gt_m, v.transparent)
        acc += (a["transparent_px"], a["returned_px"], a["wrong_px"])
    res[L] = {"missing": 1 - acc[1] / acc[0], "wrong": acc[2] / acc[1], "transparent_px": int(acc[0])}
    print(f"{L:11s} missing {100 * res[L]['missing']:.1f} %  wrong (>5 %, of returned) {100 * res[L]['wrong']:.1f} %")
Path("out").mkdir(exist_ok=True)
Path("out/dataset_stats.json").write_text(json.dumps(res, indent=1))
