"""The radar *height* channel: how it compares with the full path, what it looks like, how good it is.

The channel itself is made by the dataset generator (``radar_height1.npy`` next to ``radar1.npy``;
``fusegrasp_sim.radar_image.zstack``) or added to an existing set with
``fusegrasp dataset add-height <set>``. This script checks it:

    # fast vs full z-stack on a few held-out scenes (per-object median top height, table grid)
    .venv/bin/python studies/radar_height_channel.py compare --cache datasets/stage2q/_cache
    # RGB, true height, table-plane radar and the channel as the network sees it, a few test views
    .venv/bin/python studies/radar_height_channel.py figure --set datasets/testn --out docs/figures/radar_top_channel.png
    # the focus planes themselves (the radar_planes input), a few test views
    .venv/bin/python studies/radar_height_channel.py planes --set datasets/testn --out docs/figures/radar_planes.png
    # coverage and accuracy of the channel, and how the table-plane magnitude goes with height
    .venv/bin/python studies/radar_height_channel.py stats --set datasets/testn

The figure and stats read the set through ``fusegrasp_models.data.load_set``, i.e. after
``radar_height_input`` (7 × 7 smoothing), as training and the host see it.
"""
from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
from tqdm import tqdm

from fusegrasp.config import default_config
from fusegrasp.radar.imaging import top_height_map
from fusegrasp_sim.radar_image.fast import PSFBank, fast_radar_image, radar_full_scale, reflectivity_points
from fusegrasp_sim.radar_image.zstack import TOP_FLOOR_DB, fast_stack, focus_banks


def cmd_compare(a) -> None:
    from fusegrasp_sim.radar_image.full import image_scan
    from fusegrasp_sim.scenes import random_scene
    from fusegrasp_sim.sim import Scene

    cfg = default_config()
    table_bank = PSFBank.load(Path(a.cache) / "psf_bank.npz")
    banks = focus_banks(cfg, a.cache, workers=a.workers)
    planes = np.array([0.0] + [b.focus_m for b in banks])
    floor = radar_full_scale(table_bank) * 10 ** (TOP_FLOOR_DB / 20)
    rng = np.random.default_rng(a.seed)
    rows = []
    with tempfile.TemporaryDirectory(prefix="fg_zcmp_") as tmp:
        _, bg = image_scan(cfg, Scene(), np.random.default_rng(8), workdir=tmp, name="background", workers=a.workers)
        for s in tqdm(range(a.scenes), desc="scenes"):
            scene = random_scene(rng, split="test")
            full, _ = image_scan(cfg, scene.to_radar_scene(table=True), rng, background_path=bg, workers=a.workers,
                                 workdir=tmp, name=f"s{s}", heights_m=planes)
            pos, amp, lobes = reflectivity_points(scene.to_radar_scene(table=True), cfg)
            table = fast_radar_image(pos, amp, table_bank, rng, lobes=lobes)
            stack = fast_stack(scene, cfg, banks, rng, (pos, amp, lobes))
            fast = np.abs(np.stack([table] + [p[0] for p in stack]))
            x, y = full.x_m, full.y_m
            tops = {"full": top_height_map(full.stack_magnitude, planes, min_magnitude=floor),
                    "fast": top_height_map(fast, planes, min_magnitude=floor)}
            for po in scene.objects:
                if not po.spec.transparent:
                    continue
                cx, cy = po.centre_xy_m
                fp = (x[None, :] - cx) ** 2 + (y[:, None] - cy) ** 2 <= po.spec.footprint_radius_m ** 2
                r = {"scene": s, "name": po.spec.name, "shape": po.spec.shape, "true_m": float(po.spec.top_m)}
                for k, t in tops.items():
                    v = t[fp][np.isfinite(t[fp])]
                    r[k] = float(np.median(v)) if v.size else 0.0
                    r[f"{k}_share"] = float(v.size / fp.sum())
                rows.append(r)
    print(f"{'object':22s} {'true':>5s} {'full':>5s} {'fast':>5s} (cm)  share full/fast")
    for r in rows:
        print(f"{r['name']:22s} {r['true_m'] * 100:5.1f} {r['full'] * 100:5.1f} {r['fast'] * 100:5.1f}      "
              f"{r['full_share']:.2f}/{r['fast_share']:.2f}")
    t = np.array([r["true_m"] for r in rows])
    for k in ("full", "fast"):
        e = np.array([r[k] for r in rows]) - t
        print(f"{k}: RMSE {np.sqrt(np.mean(e ** 2)) * 100:.1f} cm, bias {e.mean() * 100:+.1f} cm")
    d = np.array([r["fast"] - r["full"] for r in rows])
    print(f"fast − full: RMSE {np.sqrt(np.mean(d ** 2)) * 100:.1f} cm over {len(rows)} objects")
    if a.out:
        Path(a.out).write_text(json.dumps(rows, indent=1))


def cmd_figure(a) -> None:
    """RGB, true height above the table, table-plane radar image and the top-height channel."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from fusegrasp_models.data import load_set

    ds = load_set(a.set, a.split)
    if ds.radar_height is None:
        raise SystemExit(f"{a.set}: no height channel (fusegrasp dataset add-height {a.set})")
    top = np.where(ds.radar_height > 0, ds.radar_height.astype(float), np.nan)
    idx = np.linspace(0, len(ds) - 1, a.rows).round().astype(int)
    fig, axs = plt.subplots(len(idx), 4, figsize=(10, 1.9 * len(idx)), squeeze=False)
    for r, i in enumerate(idx):
        gt = ds.gt_mm[i] / 1000
        table = np.median(gt[(~ds.mask[i]) & (gt > 0)])
        panels = [("RGB", ds.rgb[i].transpose(1, 2, 0), {}),
                  ("true height above table (cm)", np.where(gt > 0, (table - gt) * 100, np.nan),
                   dict(vmin=0, vmax=16, cmap="viridis")),
                  ("radar, table plane (norm. dB)", ds.radar[i].astype(float), dict(vmin=0, vmax=1, cmap="magma")),
                  ("radar height channel (cm)", top[i] * 100, dict(vmin=0, vmax=16, cmap="viridis"))]
        for c, (title, im, kw) in enumerate(panels):
            h = axs[r, c].imshow(im, **kw)
            axs[r, c].set_title(title, fontsize=7)
            axs[r, c].axis("off")
            if r == 0 and c in (1, 3):
                fig.colorbar(h, ax=axs[r, c], fraction=0.04)
    fig.tight_layout()
    fig.savefig(a.out, dpi=80)
    print(f"wrote {a.out}")


def cmd_planes(a) -> None:
    """RGB, true height above the table and the focus planes as the network sees them (``radar_planes``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from fusegrasp.infer import RADAR_PLANES_M
    from fusegrasp_models.data import load_set

    ds = load_set(a.set, a.split)
    if ds.radar_planes is None:
        raise SystemExit(f"{a.set}: no focus planes (fusegrasp dataset add-height {a.set})")
    idx = np.linspace(0, len(ds) - 1, a.rows).round().astype(int)
    n = 2 + len(RADAR_PLANES_M)
    fig, axs = plt.subplots(len(idx), n, figsize=(1.9 * n, 1.6 * len(idx)), squeeze=False)
    for r, i in enumerate(idx):
        gt = ds.gt_mm[i] / 1000
        table = np.median(gt[(~ds.mask[i]) & (gt > 0)])
        panels = [("RGB", ds.rgb[i].transpose(1, 2, 0), {}),
                  ("true height (cm)", np.where(gt > 0, (table - gt) * 100, np.nan), dict(vmin=0, vmax=16, cmap="viridis"))]
        panels += [(f"plane {z * 100:.0f} cm (norm. dB)", ds.radar_planes[i, k].astype(float),
                    dict(vmin=0, vmax=1, cmap="magma")) for k, z in enumerate(RADAR_PLANES_M)]
        for c, (title, im, kw) in enumerate(panels):
            axs[r, c].imshow(im, **kw)
            axs[r, c].contour(ds.mask[i][::2, ::2] if c >= 2 else ds.mask[i], [0.5], colors="c", linewidths=0.5)
            axs[r, c].set_title(title, fontsize=7)
            axs[r, c].axis("off")
    fig.tight_layout()
    fig.savefig(a.out, dpi=80)
    print(f"wrote {a.out} (cyan: transparent objects)")


def cmd_stats(a) -> None:
    """The numbers docs/depth-model.md quotes about the radar inputs of a set."""
    from fusegrasp_models.data import load_set

    ds = load_set(a.set, a.split)
    top = None if ds.radar_height is None else np.where(ds.radar_height > 0, ds.radar_height.astype(float), np.nan)
    gt = ds.gt_mm.astype(float) / 1000
    hs, mags = [], []                                 # per transparent object: true height, mean magnitude
    for i, meta in enumerate(ds.meta):
        for o in meta["objects"]:
            px = (ds.instance[i] == o["mask_id"] - 1) & ds.mask[i]
            if o.get("transparent") and px.sum() >= 50:
                hs.append(o["height_m"])
                mags.append(ds.radar[i].astype(float)[px.reshape(120, 2, 160, 2).any(axis=(1, 3))].mean())
    print(f"{len(hs)} transparent objects: corr(table-plane magnitude, height) {np.corrcoef(hs, mags)[0, 1]:+.2f}")
    if top is None:
        return
    obj = ds.mask.reshape(-1, 120, 2, 160, 2).mean(axis=(2, 4)) > 0.5
    has = np.isfinite(top)
    gated = has & (ds.radar.astype(float) >= a.gate)
    print(f"top defined on {has[obj].mean() * 100:.0f} % of transparent and {has[~obj].mean() * 100:.0f} % of "
          f"other pixels; gated at {a.gate}: {gated[obj].mean() * 100:.0f} % / {gated[~obj].mean() * 100:.1f} %")
    truth, est = [], []
    for i in range(len(ds)):
        table = np.median(gt[i][(~ds.mask[i]) & (gt[i] > 0)])
        h = (table - gt[i]).reshape(120, 2, 160, 2).mean(axis=(1, 3))
        sel = obj[i] & has[i]
        truth.append(h[sel])
        est.append(top[i][sel])
    t, e = np.concatenate(truth), np.concatenate(est)
    print(f"per transparent pixel with a top: corr with true height {np.corrcoef(t, e)[0, 1]:.2f}, RMSE "
          f"{np.sqrt(np.mean((e - t) ** 2)) * 100:.1f} cm, bias {np.mean(e - t) * 100:+.1f} cm")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("compare")
    c.add_argument("--cache", required=True, help="a fast-path set's _cache (table and focus-plane PSF banks)")
    c.add_argument("--scenes", type=int, default=4)
    c.add_argument("--seed", type=int, default=11)
    c.add_argument("--workers", type=int, default=2)
    c.add_argument("--out")
    f = sub.add_parser("figure")
    f.add_argument("--set", required=True)
    f.add_argument("--split")
    f.add_argument("--rows", type=int, default=4)
    f.add_argument("--out", required=True)
    p = sub.add_parser("planes")
    p.add_argument("--set", required=True)
    p.add_argument("--split")
    p.add_argument("--rows", type=int, default=4)
    p.add_argument("--out", required=True)
    t = sub.add_parser("stats")
    t.add_argument("--set", required=True)
    t.add_argument("--split")
    t.add_argument("--gate", type=float, default=0.2, help="table-plane level of radar_content_probe's gated variant")
    a = ap.parse_args()
    {"compare": cmd_compare, "figure": cmd_figure, "planes": cmd_planes, "stats": cmd_stats}[a.cmd](a)


if __name__ == "__main__":
    main()
