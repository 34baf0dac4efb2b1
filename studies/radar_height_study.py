"""Study: how well does a radar z-stack measure the height of transparent objects?

The depth network's radar input is the table-plane image (docs/design.md §3), which carries where the
objects stand but hardly how tall they are (``studies/radar_content_probe.py``: a true-height input
would cut the fused model's error by about half, a true footprint only a little). The RMA can focus
at any plane (``fusegrasp.radar.sar.rma(z_planes=...)``); this study images held-out test scenes with
the **full path** (simulated scan, host pipeline, background cancellation) as a z-stack every
``--step`` from the table up and, per transparent object, compares the radar's height estimates
with the object's true height:

* ``brightest``: the height of the brightest plane at the object's brightest pixel
  (``fusegrasp.radar.imaging.peak_height_map``) — the table-plane return wins there;
* ``top``: the strongest return above the table in the object's profile (per plane, the largest
  magnitude over its footprint), ``fusegrasp.radar.imaging.top_height_map``;
* ``top_px``: the median of the per-pixel ``top_height_map`` over the footprint pixels that have one.

    .venv/bin/python studies/radar_height_study.py --scenes 12 --out out/radar_height \
        --figure docs/figures/radar_height.png

Prints per-object errors and their RMSE against the spread of the true heights (what always
guessing the mean height would score). ≈ 40 s a scene on 2 cores.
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
from fusegrasp_sim.radar_image.full import image_scan
from fusegrasp_sim.scenes import random_scene
from fusegrasp_sim.sim import Scene

SHOW_DB = -35.0           # the figure's height map hides pixels this far below the image's peak
ESTIMATES = ("brightest_m", "top_m", "top_px_m")


def object_rows(scene, img, top_px, heights) -> list[dict]:
    mag, hmap, x, y = np.abs(img.image), img.height_m, img.x_m, img.y_m
    rows = []
    for po in scene.objects:
        if not po.spec.transparent:
            continue
        cx, cy = po.centre_xy_m
        fp = (x[None, :] - cx) ** 2 + (y[:, None] - cy) ** 2 <= po.spec.footprint_radius_m ** 2
        if not fp.any():
            continue
        m = np.where(fp, mag, 0)
        j, i = np.unravel_index(np.argmax(m), m.shape)
        profile = img.stack_magnitude[:, fp].max(axis=1)
        top = float(top_height_map(profile[:, None, None], heights)[0, 0])
        tp = top_px[fp]
        tp = tp[np.isfinite(tp)]
        rows.append({"name": po.spec.name, "shape": po.spec.shape, "material": po.spec.material,
                     "true_m": float(po.spec.top_m), "brightest_m": float(hmap[j, i]),
                     # no return above the table: the estimate is the table (0)
                     "top_m": top if np.isfinite(top) else 0.0,
                     "top_px_m": float(np.median(tp)) if tp.size else 0.0, "top_px_share": float(tp.size / fp.sum()),
                     "profile_db": np.round(20 * np.log10(profile / profile.max()), 2).tolist()})
    return rows


def summarise(rows: list[dict]) -> dict:
    t = np.array([r["true_m"] for r in rows])
    out = {"objects": len(rows), "true_std_m": float(t.std())}
    for k in ESTIMATES:
        e = np.array([r[k] for r in rows]) - t
        out[k] = {"rmse_m": float(np.sqrt(np.mean(e ** 2))), "mae_m": float(np.mean(np.abs(e))),
                  "bias_m": float(e.mean()), "corr": float(np.corrcoef(t, t + e)[0, 1]) if len(t) > 2 else None}
    return out


def figure(saved: list[Path], rows: list[dict], path: Path, n: int = 3) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = min(n, len(saved))
    fig, axs = plt.subplots(n + 1, 2, figsize=(8, 3.4 * (n + 1)), squeeze=False)
    for r, f in enumerate(saved[:n]):
        z = np.load(f)
        mag, hm, x, y = z["mag"], z["top"], z["x"], z["y"]
        db = 20 * np.log10(np.maximum(mag / mag.max(), 1e-6))
        ext = [x[0] * 100, x[-1] * 100, y[0] * 100, y[-1] * 100]
        a = axs[r, 0].imshow(db, vmin=-40, vmax=0, cmap="magma", origin="lower", extent=ext)
        axs[r, 0].set_title(f"scene {f.stem}: z-stack MIP (dB)", fontsize=8)
        fig.colorbar(a, ax=axs[r, 0], fraction=0.04)
        b = axs[r, 1].imshow(np.where(db > SHOW_DB, hm * 100, np.nan), vmin=0, vmax=16, cmap="viridis",
                             origin="lower", extent=ext)
        axs[r, 1].set_title(f"top_height_map (cm), where > {SHOW_DB:.0f} dB", fontsize=8)
        fig.colorbar(b, ax=axs[r, 1], fraction=0.04)
        for c in (0, 1):
            axs[r, c].set_xlabel("x (cm)", fontsize=7)
            axs[r, c].set_ylabel("y (cm)", fontsize=7)
    t = np.array([q["true_m"] for q in rows]) * 100
    panels = ((("brightest_m", "brightest plane"), ("top_m", "top of the footprint's profile")),
              (("top_px_m", "median of the per-pixel top map"),))
    rs = np.random.default_rng(0).uniform(-0.3, 0.3, t.size)         # spread the four catalogue heights
    for c, sets in enumerate(panels):
        ax = axs[n, c]
        for k, label in sets:
            ax.scatter(t + rs, np.array([q[k] for q in rows]) * 100, s=12, label=label)
        ax.plot([0, 18], [0, 18], "k--", lw=0.8)
        ax.set_xlabel("true object height (cm)", fontsize=8)
        ax.set_ylabel("radar height (cm)", fontsize=8)
        ax.set_title("per transparent object", fontsize=8)
        ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    print(f"wrote {path}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", type=int, default=12)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--step", type=float, default=0.01, help="z-stack plane spacing (m)")
    ap.add_argument("--top", type=float, default=0.20, help="highest plane above the table (m)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", required=True)
    ap.add_argument("--figure")
    ap.add_argument("--replot", action="store_true", help="only redraw --figure from the results in --out")
    a = ap.parse_args()
    out = Path(a.out)
    if a.replot:
        figure(sorted(out.glob("[0-9]*.npz")), json.loads((out / "results.json").read_text())["rows"], Path(a.figure))
        return
    out.mkdir(parents=True, exist_ok=True)
    cfg = default_config()
    heights = np.arange(0.0, a.top + 1e-9, a.step)
    rng = np.random.default_rng(a.seed)
    rows, saved = [], []
    with tempfile.TemporaryDirectory(prefix="fg_height_") as tmp:
        _, bg = image_scan(cfg, Scene(), np.random.default_rng(8), workdir=tmp, name="background", workers=a.workers)
        for s in tqdm(range(a.scenes), desc="scenes", unit="scene"):
            scene = random_scene(rng, split="test")
            img, _ = image_scan(cfg, scene.to_radar_scene(table=True), rng, background_path=bg, workers=a.workers,
                                workdir=tmp, name=f"scene{s}", heights_m=heights)
            top_px = top_height_map(img.stack_magnitude, heights)
            f = out / f"{s:03d}.npz"
            np.savez_compressed(f, mag=np.abs(img.image).astype(np.float32), top=top_px.astype(np.float32),
                                x=img.x_m, y=img.y_m)
            saved.append(f)
            for r in object_rows(scene, img, top_px, heights):
                rows.append({"scene": s, **r})
    summ = summarise(rows)
    (out / "results.json").write_text(json.dumps({"rows": rows, "summary": summ, "heights_m": heights.tolist()},
                                                 indent=1))
    print(f"{'object':24s} {'shape':8s} {'true':>6s} {'bright':>6s} {'top':>6s} {'top_px':>6s}  (cm)")
    for r in rows:
        print(f"{r['name']:24s} {r['shape']:8s} " + " ".join(f"{r[k] * 100:6.1f}" for k in ("true_m",) + ESTIMATES))
    print(f"{summ['objects']} transparent objects; true heights' std {summ['true_std_m'] * 100:.1f} cm "
          "(the RMSE of always guessing the mean)")
    for k in ESTIMATES:
        q = summ[k]
        print(f"{k[:-2]:9s}: RMSE {q['rmse_m'] * 100:.1f} cm, MAE {q['mae_m'] * 100:.1f} cm, bias "
              f"{q['bias_m'] * 100:+.1f} cm, corr " + ("–" if q["corr"] is None else f"{q['corr']:.2f}"))
    if a.figure:
        figure(saved, rows, Path(a.figure))


if __name__ == "__main__":
    main()
