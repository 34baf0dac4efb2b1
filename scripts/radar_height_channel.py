"""Experiment: a radar *height* channel for the depth network, from a fast-path RMA z-stack.

The table-plane radar image carries where transparent objects stand, not how tall they are
(``scripts/radar_content_probe.py``); a full-path z-stack measures their tops to ≈ 1–2 cm
(``scripts/radar_height_study.py``). This script makes that channel for existing dataset views with
the fast path, one PSF bank per focus plane (``make_psf_bank(focus_m=...)``), so that a stage-2 run
can be trained on it (``radar_content_probe.py --variants radar_top``):

    # PSF banks, one per plane (≈ 2.3 min a plane on 2 cores; the table plane's bank is the dataset's)
    .venv/bin/python scripts/radar_height_channel.py banks --out out/zstack --planes 0.03,0.06,0.09,0.12,0.15
    # fast vs full z-stack on a few held-out scenes (per-object median top height)
    .venv/bin/python scripts/radar_height_channel.py compare --banks out/zstack --table-bank datasets/stage2q/_cache/psf_bank.npz
    # the channel for every view of a set: (N, 120, 160) top height (m, NaN = none) in the camera view;
    # --shard k/n runs in n processes, `merge` joins the shards in the set's order
    .venv/bin/python scripts/radar_height_channel.py maps --banks out/zstack \
        --table-bank datasets/stage2q/_cache/psf_bank.npz --set datasets/stage2q --out out/zstack/top_stage2q.npz
    .venv/bin/python scripts/radar_height_channel.py merge --set datasets/stage2q --out out/zstack/top_stage2q.npz \
        out/zstack/top_stage2q_0.npz out/zstack/top_stage2q_1.npz
    .venv/bin/python scripts/radar_height_channel.py figure --set datasets/testn --maps out/zstack/top_testn.npz \
        --out docs/figures/radar_top_channel.png
    # coverage and accuracy of the channel, and how the table-plane magnitude goes with height
    .venv/bin/python scripts/radar_height_channel.py stats --set datasets/testn --maps out/zstack/top_testn.npz

Each focus plane's image is resampled into the camera view through *its own* plane's homography, so a
top at height h lands on the pixel where the camera sees it, and ``top_height_map`` runs per camera
pixel. Noise: independent per plane at the bank's level (the full path's planes share one noise
draw; a simplification).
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
from fusegrasp_tools.radar_image.fast import PSFBank, fast_radar_image, make_psf_bank, reflectivity_points
from fusegrasp_tools.radar_image.view import RADAR_VIEW_SIZE, to_camera_view
from fusegrasp_tools.rgbd import D435_COLOR_640
from fusegrasp_tools.rgbd.camera import CameraPose

BANK_HEIGHTS_M = np.arange(0.0, 0.1601, 0.01)
NOISE_FLOOR = 4.0          # a top must reach this many noise std (bank.noise_std) to count


def load_banks(folder: Path, table_bank: Path) -> list[PSFBank]:
    banks = [PSFBank.load(table_bank)] + [PSFBank.load(p) for p in sorted(folder.glob("psf_bank_f*.npz"))]
    if len(banks) < 3:
        raise SystemExit(f"{folder}: need at least two focus-plane banks (run `banks` first)")
    return sorted(banks, key=lambda b: b.focus_m)


def fast_stack(scene, cfg, banks, rng) -> np.ndarray:
    """Complex z-stack (nz, ny, nx), one fast image per bank's focus plane."""
    pos, amp, lobes = reflectivity_points(scene.to_radar_scene(table=True), cfg)
    return np.stack([fast_radar_image(pos, amp, b, rng, lobes=lobes) for b in banks])


def camera_top_map(table_view: np.ndarray, stack: np.ndarray, banks, intr, pose) -> np.ndarray:
    """Top-height map (m, NaN = none) in the camera view from the view's table-plane radar image (as
    the dataset stores it, camera view) and a table-grid complex z-stack at the banks' planes above."""
    views = [np.abs(table_view)]
    for img, b in zip(stack, banks):
        v, valid = to_camera_view(img, b.x_m, b.y_m, intr, pose, z_plane_m=b.focus_m)
        views.append(np.where(valid, np.abs(v), 0.0))
    planes = np.array([0.0] + [b.focus_m for b in banks])
    return top_height_map(np.stack(views), planes, min_magnitude=NOISE_FLOOR * banks[0].noise_std)


def cmd_banks(a) -> None:
    cfg = default_config()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    for f in tqdm([float(x) for x in a.planes.split(",")], desc="focus planes"):
        path = out / f"psf_bank_f{f:.3f}.npz"
        if path.is_file():
            continue
        bank = make_psf_bank(cfg, BANK_HEIGHTS_M, np.random.default_rng(7), workers=a.workers, focus_m=f)
        tmp = out / f"psf_bank_f{f:.3f}.tmp.npz"
        bank.save(tmp)
        tmp.replace(path)


def cmd_compare(a) -> None:
    from fusegrasp_tools.radar_image.full import image_scan
    from fusegrasp_tools.scenes import random_scene
    from fusegrasp_tools.sim import Scene

    cfg = default_config()
    banks = load_banks(Path(a.banks), Path(a.table_bank))
    planes = np.array([b.focus_m for b in banks])
    rng = np.random.default_rng(a.seed)
    rows = []
    with tempfile.TemporaryDirectory(prefix="fg_zcmp_") as tmp:
        _, bg = image_scan(cfg, Scene(), np.random.default_rng(8), workdir=tmp, name="background", workers=a.workers)
        for s in tqdm(range(a.scenes), desc="scenes"):
            scene = random_scene(rng, split="test")
            full, _ = image_scan(cfg, scene.to_radar_scene(table=True), rng, background_path=bg, workers=a.workers,
                                 workdir=tmp, name=f"s{s}", heights_m=planes)
            fast = np.abs(fast_stack(scene, cfg, banks, rng))
            x, y = full.x_m, full.y_m
            floor = NOISE_FLOOR * banks[0].noise_std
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


def cmd_maps(a) -> None:
    from fusegrasp_tools.scenes import TabletopScene

    cfg = default_config()
    banks = load_banks(Path(a.banks), Path(a.table_bank))[1:]      # the table plane is the stored image
    root = Path(a.set)
    views = _set_views(root, a.split)
    k, n = map(int, a.shard.split("/"))
    views = views[k::n]
    rw, rh = RADAR_VIEW_SIZE
    intr = D435_COLOR_640.scaled(rw, rh)
    tops = np.full((len(views), rh, rw), np.nan, np.float32)
    cache: dict = {}
    rng = np.random.default_rng(a.seed)
    for i, v in enumerate(tqdm(views, desc=f"top maps {root.name}")):
        lab = json.loads((Path(v) / "labels1.json").read_text()) if (Path(v) / "labels1.json").is_file() else None
        if lab is None:
            lab = json.loads(next(Path(v).glob("labels*.json")).read_text())
        key = json.dumps(lab["scene"], sort_keys=True)
        if key not in cache:              # views of one scene share its scan
            cache = {key: fast_stack(TabletopScene.from_dict(lab["scene"]), cfg, banks, rng)}
        pose = CameraPose(np.array(lab["camera_pose"]["R_wc"]), np.array(lab["camera_pose"]["position_m"]))
        tops[i] = camera_top_map(np.load(Path(v) / "radar1.npy"), cache[key], banks, intr, pose)
    np.savez_compressed(a.out, top_m=tops, views=np.array([str(v) for v in views]),
                        planes_m=np.array([0.0] + [b.focus_m for b in banks]))
    print(f"wrote {a.out}: {len(views)} views, top defined on {np.isfinite(tops).mean() * 100:.1f} % of pixels")


def _set_views(root: Path, split: str | None) -> list[str]:
    from fusegrasp_tools.dataset import scan_dataset

    meta = json.loads((root / "metadata.json").read_text())
    split = split or ("test" if meta.get("test") and not meta.get("train") else "train")
    views, _, problems = scan_dataset(root, split)
    if problems:
        raise SystemExit(f"{root}: {problems[0]}")
    return [str(v) for v in views]


def cmd_merge(a) -> None:
    parts = [np.load(p) for p in a.parts]
    got = {str(v): t for p in parts for v, t in zip(p["views"], p["top_m"])}
    views = _set_views(Path(a.set), a.split)
    missing = [v for v in views if v not in got]
    if missing:
        raise SystemExit(f"{len(missing)} views of {a.set} are in none of the parts, first {missing[0]}")
    np.savez_compressed(a.out, top_m=np.stack([got[v] for v in views]), views=np.array(views),
                        planes_m=parts[0]["planes_m"])
    print(f"wrote {a.out}: {len(views)} views")


def cmd_figure(a) -> None:
    """RGB, true height above the table, table-plane radar image and the top-height channel."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from fusegrasp_models.data import load_set

    ds = load_set(a.set, a.split)
    top = np.load(a.maps)["top_m"]
    idx = np.linspace(0, len(ds) - 1, a.rows).round().astype(int)
    fig, axs = plt.subplots(len(idx), 4, figsize=(10, 1.9 * len(idx)), squeeze=False)
    for r, i in enumerate(idx):
        gt = ds.gt_mm[i] / 1000
        table = np.median(gt[(~ds.mask[i]) & (gt > 0)])
        panels = [("RGB", ds.rgb[i].transpose(1, 2, 0), {}),
                  ("true height above table (cm)", np.where(gt > 0, (table - gt) * 100, np.nan),
                   dict(vmin=0, vmax=16, cmap="viridis")),
                  ("radar, table plane (norm. dB)", ds.radar[i].astype(float), dict(vmin=0, vmax=1, cmap="magma")),
                  ("radar top height (cm)", top[i] * 100, dict(vmin=0, vmax=16, cmap="viridis"))]
        for c, (title, im, kw) in enumerate(panels):
            h = axs[r, c].imshow(im, **kw)
            axs[r, c].set_title(title, fontsize=7)
            axs[r, c].axis("off")
            if r == 0 and c in (1, 3):
                fig.colorbar(h, ax=axs[r, c], fraction=0.04)
    fig.tight_layout()
    fig.savefig(a.out, dpi=80)
    print(f"wrote {a.out}")


def cmd_stats(a) -> None:
    """The numbers docs/depth-model.md quotes about the radar inputs of a set."""
    from fusegrasp_models.data import load_set

    ds = load_set(a.set, a.split)
    top = np.load(a.maps)["top_m"] if a.maps else None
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
    b = sub.add_parser("banks")
    b.add_argument("--out", required=True)
    b.add_argument("--planes", default="0.03,0.06,0.09,0.12,0.15")
    b.add_argument("--workers", type=int, default=2)
    c = sub.add_parser("compare")
    c.add_argument("--banks", required=True)
    c.add_argument("--table-bank", required=True)
    c.add_argument("--scenes", type=int, default=4)
    c.add_argument("--seed", type=int, default=11)
    c.add_argument("--workers", type=int, default=2)
    c.add_argument("--out")
    m = sub.add_parser("maps")
    m.add_argument("--banks", required=True)
    m.add_argument("--table-bank", required=True)
    m.add_argument("--set", required=True)
    m.add_argument("--split")
    m.add_argument("--seed", type=int, default=5)
    m.add_argument("--shard", default="0/1", help="k/n: every n-th view from the k-th (parallel processes)")
    m.add_argument("--out", required=True)
    g = sub.add_parser("merge")
    g.add_argument("--set", required=True)
    g.add_argument("--split")
    g.add_argument("--out", required=True)
    g.add_argument("parts", nargs="+")
    f = sub.add_parser("figure")
    f.add_argument("--set", required=True)
    f.add_argument("--split")
    f.add_argument("--maps", required=True)
    f.add_argument("--rows", type=int, default=4)
    f.add_argument("--out", required=True)
    t = sub.add_parser("stats")
    t.add_argument("--set", required=True)
    t.add_argument("--split")
    t.add_argument("--maps", help="top-height maps of the set (else only the table-plane statistics)")
    t.add_argument("--gate", type=float, default=0.2, help="table-plane level of radar_content_probe's gated variant")
    a = ap.parse_args()
    {"banks": cmd_banks, "compare": cmd_compare, "maps": cmd_maps, "merge": cmd_merge, "figure": cmd_figure,
     "stats": cmd_stats}[a.cmd](a)


if __name__ == "__main__":
    main()
