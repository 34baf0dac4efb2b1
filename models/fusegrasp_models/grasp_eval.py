"""Grasp evaluation on held-out objects with four depth inputs: the ground truth (an upper bound), the raw
sensor depth, the camera-only CVAE's completed depth and the shipped radar-fused depth (both shipped
models run through ``fusegrasp.infer`` on the host runtime).

Per object of each view (objects with fewer than :data:`MIN_PIXELS` visible pixels at 320 × 240 are left
out: the camera does not see them), the top-1 grasp is the best decoded grasp whose centre lies on the
object; it scores

* **rect**: GR-ConvNet's rectangle metric against that object's labels;
* **3-D**: rect correct and the surfaces under both pads, read from the depth the network was given,
  within 1 cm of the label's true contact height (:func:`fusegrasp.grasp.grasp_3d_correct`).

An object with no label (``ungraspable``) or no grasp on it fails both. Results per seed, per input,
transparent and opaque objects apart, per lighting; GR-ConvNet's own per-image top-1 rectangle metric
beside them. The verdict compares the fused depth with the camera-only inputs seed by seed (the paired
gain: mean against twice its std) on transparent objects in the dim scenes.

    python -m fusegrasp_models.grasp_eval --test datasets/testg --runs 'out/grasp/seed*' --out out/grasp_eval
"""
from __future__ import annotations

import glob
import json
from pathlib import Path

import numpy as np

from fusegrasp.grasp import decode_maps, grasp_3d_correct, height_map, load_grasp_model, object_grasps, rect_correct
from fusegrasp.infer import load_depth_model, stack_inputs, view_inputs
from fusegrasp.infer.preprocess import IMAGE_SIZE
from fusegrasp.models import shipped_model

__all__ = ["INPUTS", "depth_inputs", "evaluate", "main", "MIN_PIXELS"]

INPUTS = ("gt", "raw", "camera_cvae", "fused")
INPUT_NAMES = {"gt": "ground truth", "raw": "raw sensor", "camera_cvae": "camera CVAE", "fused": "radar-fused (shipped)"}
MIN_PIXELS = 20


def depth_inputs(view: dict, models: dict, inputs=INPUTS) -> dict:
    """The depth maps (240, 320) of a view read at 320 × 240, for each of ``inputs``."""
    if "fused" in inputs and "radar" not in view:
        raise ValueError(f"{view.get('path', 'view')}: no radar image, so no fused depth (evaluate --inputs without fused)")
    x = stack_inputs([view_inputs(view, view.get("path", "view"))])
    make = {"gt": lambda: view["depth_gt"].astype(np.float32), "raw": lambda: view["depth"].astype(np.float32),
            "camera_cvae": lambda: models["camera_cvae"].predict_inputs(x)[0],
            "fused": lambda: models["fused"].predict_inputs(x)[0]}
    return {k: make[k]() for k in inputs}


def _views(test, limit):
    from fusegrasp_sim.dataset import read_view, scan_dataset
    from fusegrasp_sim.dataset.grasps import GRASPS_FILE, scale_labels

    views, intr, problems = scan_dataset(test, "test")
    if not views:
        views, intr, problems = scan_dataset(test, "train")
    if problems:
        raise ValueError(f"{test}: {problems[0]}")
    for v in views[:limit] if limit else views:
        s = read_view(v, intr, size=IMAGE_SIZE)
        g = json.loads((Path(v) / GRASPS_FILE).read_text())
        s["grasps"] = g
        s["rects320"] = scale_labels(g, IMAGE_SIZE)
        yield s


def evaluate(test, runs: list, *, limit: int | None = None, progress: bool = True, inputs=INPUTS) -> dict:
    """Per-object records for every (seed run, input); see the module docstring."""
    from tqdm import tqdm

    dms = {"camera_cvae": load_depth_model(shipped_model("camera_cvae")), "fused": load_depth_model(shipped_model("fusegrasp"))}
    gms = {Path(r).name: load_grasp_model(Path(r) / "grasp.onnx") for r in runs}
    records, images = [], []
    views = list(_views(test, limit))
    for s in tqdm(views, desc="grasp eval", unit="view", disable=not progress):
        lab = s["labels"]
        K = s["intrinsics"].matrix
        R, pos = lab["camera_pose"]["R_wc"], lab["camera_pose"]["position_m"]
        depths = depth_inputs(s, dms, inputs)
        g = s["grasps"]
        ids = np.asarray(g["object_ids"], int)
        zs = np.asarray(g["contact_z_m"], float)
        rects = s["rects320"]
        for name, d in depths.items():
            heights = height_map(d, K, R, pos)
            for run, gm in gms.items():
                maps = gm.predict_one(d, s["rgb"])
                cands = decode_maps(maps["quality"], maps["cos2t"], maps["sin2t"], maps["width"],
                                    width_scale_px=gm.width_scale_px, depth_m=d, K=K, k=30,
                                    pad_width_m=gm.pad_width_m)
                images.append({"view": s["path"], "input": name, "run": run, "lighting": lab["lighting"],
                               "top1_rect": bool(cands) and rect_correct(cands[0].rect, list(rects))})
                for k, o in enumerate(lab["objects"]):
                    if int((s["instance"] == k).sum()) < MIN_PIXELS:
                        continue
                    mine = ids == k
                    on = object_grasps(cands, s["instance"], k)
                    ok_r = ok_3 = False
                    if mine.any() and on:
                        ok_r, ok_3 = grasp_3d_correct(on[0].rect, list(rects[mine]), list(zs[mine]), heights)
                    records.append({"view": s["path"], "object": o["name"], "transparent": bool(o["transparent"]),
                                    "lighting": lab["lighting"], "group": lab["group"], "input": name, "run": run,
                                    "graspable": bool(mine.any()), "proposed": bool(on), "rect": bool(ok_r),
                                    "3d": bool(ok_3)})
    return {"records": records, "images": images, "runs": sorted(gms), "views": len(views), "test": str(test),
            "inputs": list(inputs)}


def _rate(rs, key):
    return 100.0 * float(np.mean([r[key] for r in rs])) if rs else float("nan")


def summarise(res: dict) -> dict:
    """Rates (%) per run, input and split; mean ± std over runs; paired gains of ``fused`` over the others."""
    recs = res["records"]
    inputs = res.get("inputs", INPUTS)
    lights = sorted({r["lighting"] for r in recs})
    splits = {"transparent": lambda r: r["transparent"], "opaque": lambda r: not r["transparent"]}
    for li in lights:
        splits[f"transparent {li}"] = lambda r, li=li: r["transparent"] and r["lighting"] == li
    splits["transparent dim"] = lambda r: r["transparent"] and r["group"] == "dim"
    splits["transparent, graspable only"] = lambda r: r["transparent"] and r["graspable"]
    per = {}
    for run in res["runs"]:
        for inp in inputs:
            rs = [r for r in recs if r["run"] == run and r["input"] == inp]
            ims = [i for i in res["images"] if i["run"] == run and i["input"] == inp]
            d = {sp: {"n": sum(map(f, rs)), "rect": _rate([r for r in rs if f(r)], "rect"),
                      "3d": _rate([r for r in rs if f(r)], "3d")} for sp, f in splits.items()}
            d["image top-1 (GR-ConvNet)"] = {"n": len(ims), "rect": _rate(ims, "top1_rect"), "3d": float("nan")}
            per.setdefault(run, {})[inp] = d
    table = {}
    for inp in inputs:
        for sp in next(iter(per.values()))[inp]:
            for m in ("rect", "3d"):
                v = np.array([per[run][inp][sp][m] for run in res["runs"]])
                table.setdefault(sp, {}).setdefault(inp, {})[m] = (float(np.mean(v)), float(np.std(v)))
                table[sp][inp]["n"] = per[res["runs"][0]][inp][sp]["n"]
    gains = {}
    for sp in ("transparent", "transparent dim", "opaque"):
        for base in ("camera_cvae", "raw"):
            if "fused" not in inputs or base not in inputs:
                continue
            g = np.array([per[r]["fused"][sp]["3d"] - per[r][base][sp]["3d"] for r in res["runs"]])
            gains[f"{sp}: fused − {base} (3-D)"] = {"mean": float(np.mean(g)), "std": float(np.std(g)),
                                                     "ahead_seeds": int((g > 0).sum()), "seeds": len(g),
                                                     "pass": bool(np.mean(g) > 2 * np.std(g))}
    ungr = sorted({r["object"] for r in recs if not r["graspable"]})
    return {"per_run": per, "table": table, "gains": gains, "ungraspable_objects": ungr, "inputs": list(inputs)}


def table_md(summary: dict, runs: int) -> str:
    t = summary["table"]
    inputs = summary["inputs"]
    lines = [f"Success (%), mean ± std over {runs} seed(s) of the grasp network; per object, top-1 grasp on it.", "",
             "| split (objects) | " + " | ".join(f"{INPUT_NAMES[i]}: rect / 3-D" for i in inputs) + " |",
             "|---|" + "---|" * len(inputs)]
    for sp, row in t.items():
        cells = []
        for i in inputs:
            (rm, rs), (dm, ds) = row[i]["rect"], row[i]["3d"]
            cells.append(f"{rm:.1f} ± {rs:.1f} / " + ("–" if np.isnan(dm) else f"**{dm:.1f}** ± {ds:.1f}"))
        lines.append(f"| {sp} ({row[inputs[0]]['n']}) | " + " | ".join(cells) + " |")
    if summary["gains"]:
        lines += ["", "| paired gain (points, 3-D metric) | mean ± std | seeds ahead | > 2 std |", "|---|---|---|---|"]
    for k, g in summary["gains"].items():
        lines.append(f"| {k} | {g['mean']:+.1f} ± {g['std']:.1f} | {g['ahead_seeds']}/{g['seeds']} | "
                     f"{'PASS' if g['pass'] else 'no'} |")
    lines += ["", "Ungraspable objects (no label fits the hand; failures above): "
              + (", ".join(summary["ungraspable_objects"]) or "none") + "."]
    return "\n".join(lines) + "\n"


def figure(summary: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = summary["table"]
    inputs = summary["inputs"]
    splits = [s for s in t if s.startswith("transparent ") and "graspable" not in s] + ["transparent", "opaque"]
    fig, axs = plt.subplots(1, 2, figsize=(12, 3.8), dpi=110, layout="constrained", sharey=True)
    w = 0.8 / len(inputs)
    for ax, m in zip(axs, ("rect", "3d")):
        for j, inp in enumerate(inputs):
            mu = [t[s][inp][m][0] for s in splits]
            sd = [t[s][inp][m][1] for s in splits]
            ax.bar(np.arange(len(splits)) + (j - (len(inputs) - 1) / 2) * w, mu, w, yerr=sd, label=INPUT_NAMES[inp], capsize=2)
        ax.set_xticks(np.arange(len(splits)), [s.replace("transparent ", "transp.\n") for s in splits], fontsize=8)
        ax.set_title("rectangle metric" if m == "rect" else "3-D metric (rect + pad height within 1 cm)")
        ax.set_ylim(0, 100)
        ax.grid(axis="y", alpha=0.3)
    axs[0].set_ylabel("objects grasped (%)")
    axs[0].legend(fontsize=7, loc="upper left")
    fig.suptitle("grasp network on held-out objects, by depth input (mean ± std over seeds)")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m fusegrasp_models.grasp_eval", description=__doc__.split("\n")[0])
    ap.add_argument("--test", required=True, action="append", help="test set(s) with grasps1.json (held-out objects)")
    ap.add_argument("--runs", required=True, nargs="+", help="seed folders holding grasp.onnx (globs allowed)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--limit", type=int)
    ap.add_argument("--figure", help="also write the metric figure here")
    ap.add_argument("--inputs", default=",".join(INPUTS), help=f"depth inputs, of {','.join(INPUTS)}")
    a = ap.parse_args(argv)
    runs = sorted({p for r in a.runs for p in glob.glob(r)})
    if not runs:
        ap.error("no run folder matched")
    inputs = a.inputs.split(",")
    if not inputs or any(i not in INPUTS for i in inputs):
        ap.error(f"--inputs: choose from {','.join(INPUTS)}")
    res = {"records": [], "images": [], "runs": [Path(r).name for r in runs], "views": 0, "test": a.test,
           "inputs": inputs}
    for t in a.test:
        r = evaluate(t, runs, limit=a.limit, inputs=inputs)
        res["records"] += r["records"]
        res["images"] += r["images"]
        res["views"] += r["views"]
    s = summarise(res)
    md = table_md(s, len(runs))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps({"summary": s, "table_md": md, "runs": runs, "test": a.test,
                                                  "views": res["views"]}, indent=1))
    (out / "records.json").write_text(json.dumps(res["records"]))
    (out / "tables.md").write_text(md)
    figure(s, a.figure or out / "grasp_metrics.png")
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
