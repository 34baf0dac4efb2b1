"""Material classifiers (docs/material.md): training, ONNX export with a manifest, evaluation.

Rows come from the material sets of ``fusegrasp_sim.material_set`` through the host's own object
finding and features (``fusegrasp.material.objects``), so a model sees at training what the host
computes at run time. Four kinds (``MODEL_FEATURES``): ``radar`` (radar evidence + geometry from the
completed depth, the paper's radar-only module with the size the issue asks for), ``radar_rgb`` (+ the
RGB crop), and the camera baselines ``rgb`` and ``rgbd`` (RGB + geometry from the camera-only
completed depth), all the same network and the same step budget.

Network: the feature standardisation (training mean and std, as constants), two hidden layers of 32
ReLU units, three logits, divided by a temperature fitted on held-back training scenes (the
confidence's calibration), softmax. Scoring: detections matched to the true footprints (IoU ≥ 0.3);
a missed or a spurious object counts as an error; 95 % intervals by bootstrap over objects.

``python -m fusegrasp_models.material run --train DIR --test DIR --out DIR [--seeds 0 1 2] [--steps N]``
"""
from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path

import numpy as np

from fusegrasp.config import default_config
from fusegrasp.material.model import CLASSES, MANIFEST_FORMAT
from fusegrasp.material.objects import (MODEL_FEATURES, feature_names, feature_vector, find_objects, match_objects,
                                        object_features)
from fusegrasp.material.radar import STACK_HEIGHTS_M
from fusegrasp.radar.full_scale import raster_fingerprint

__all__ = ["scene_rows", "load_rows", "train_model", "export_model", "evaluate", "bootstrap_ci", "main"]

KINDS = ("radar", "radar_rgb", "rgb", "rgbd")
#: which completed depth a kind's geometry is read from
DEPTH_OF = {"radar": "depth_fused", "radar_rgb": "depth_fused", "rgb": "depth_fused", "rgbd": "depth_camera"}


def scene_rows(npz_path) -> tuple[list[dict], list[dict]]:
    """(detections with features and their matched truth, truths no detection matched) of one scene."""
    p = Path(npz_path)
    d = np.load(p)
    lab = json.loads(p.with_suffix(".json").read_text())
    K, R, pos = d["K"], d["R_wc"], d["position_m"]
    dets = find_objects(d["depth_fused"], d["depth_raw"], K, R, pos, d["stack_db"])
    truths = lab["objects"]
    pairs, spurious, missed = match_objects(dets, d["instance"], len(truths))
    truth_of = dict(pairs)
    rows = []
    for i, det in enumerate(dets):
        feats = {}
        for src in ("depth_fused", "depth_camera"):
            feats[src] = object_features(det, rgb=d["rgb"], depth_raw=d["depth_raw"], depth=d[src], K=K, R_wc=R,
                                         position_m=pos, stack_db=d["stack_db"], bands_db=d["bands_db"],
                                         radar_top_m=d["net_radar_height_m"], heights_m=STACK_HEIGHTS_M)
        t = truths[truth_of[i]] if i in truth_of else None
        rows.append({"scene": lab["scene"], "lighting": lab["lighting"], "bbox": list(map(int, det.bbox)),
                     "truth": t, "label": t["class"] if t else None, "features": feats})
    miss = [dict(truths[k], scene=lab["scene"], lighting=lab["lighting"]) for k in missed]
    return rows, miss


def load_rows(folder) -> tuple[list[dict], list[dict]]:
    """Every scene of a material set folder (rows, missed truths), cached in ``rows.json`` beside them."""
    folder = Path(folder)
    files = sorted(folder.glob("scene*.npz"), key=lambda f: int(f.stem[5:]))
    if not files:
        raise ValueError(f"{folder}: no material scenes (scene*.npz; fusegrasp_sim.material_set)")
    import fusegrasp.material.objects as objects_module

    stamp = hashlib.sha256(repr([(f.name, f.stat().st_size) for f in files]).encode()
                           + Path(objects_module.__file__).read_bytes()).hexdigest()[:16]
    cache = folder / "rows.json"
    if cache.is_file():
        c = json.loads(cache.read_text())
        if c.get("stamp") == stamp:
            return c["rows"], c["missed"]
    rows, missed = [], []
    for f in files:
        r, m = scene_rows(f)
        rows += r
        missed += m
    cache.write_text(json.dumps({"stamp": stamp, "rows": rows, "missed": missed}))
    return rows, missed


def design(rows, kind: str) -> np.ndarray:
    src = DEPTH_OF[kind]
    return np.stack([feature_vector(r["features"][src], kind) for r in rows]).astype(np.float32)


def labels_of(rows) -> np.ndarray:
    return np.array([CLASSES.index(r["label"]) for r in rows])


def _net(n_in: int, mean, std, hidden: int = 32):
    import torch
    from torch import nn

    class Net(nn.Module):
        def __init__(self):
            super().__init__()
            self.register_buffer("mean", torch.as_tensor(mean, dtype=torch.float32))
            self.register_buffer("std", torch.as_tensor(std, dtype=torch.float32))
            self.register_buffer("temperature", torch.ones(()))
            self.body = nn.Sequential(nn.Linear(n_in, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(),
                                      nn.Linear(hidden, len(CLASSES)))

        def logits(self, x):
            return self.body((x - self.mean) / self.std)

        def forward(self, x):
            return torch.softmax(self.logits(x) / self.temperature, dim=1)

    return Net()


def train_model(X: np.ndarray, y: np.ndarray, *, seed: int, steps: int, X_val=None, y_val=None,
                lr: float = 3e-3, weight_decay: float = 1e-3):
    """A classifier trained full-batch for ``steps`` Adam steps; its temperature fitted on (X_val, y_val)."""
    import torch

    torch.set_num_threads(1)
    torch.manual_seed(seed)
    mean, std = X.mean(0), X.std(0) + 1e-6
    net = _net(X.shape[1], mean, std)
    opt = torch.optim.Adam(net.parameters(), lr=lr, weight_decay=weight_decay)
    xt, yt = torch.as_tensor(X), torch.as_tensor(y)
    # classes weighted by their inverse frequency: the sets hold more transparent objects than opaque ones
    w = torch.as_tensor(len(y) / (len(CLASSES) * np.maximum(np.bincount(y, minlength=len(CLASSES)), 1)), dtype=torch.float32)
    gen = torch.Generator().manual_seed(seed)
    for _ in range(steps):
        opt.zero_grad()
        noise = 0.05 * torch.randn(xt.shape, generator=gen)          # a little input noise against overfitting
        loss = torch.nn.functional.cross_entropy(net.logits(xt + noise * torch.as_tensor(std)), yt, weight=w)
        loss.backward()
        opt.step()
    net.eval()
    if X_val is not None and len(y_val):
        with torch.no_grad():
            lv = net.logits(torch.as_tensor(X_val))
            ts = np.exp(np.linspace(np.log(0.3), np.log(10), 60))
            nll = [float(torch.nn.functional.cross_entropy(lv / t, torch.as_tensor(y_val))) for t in ts]
            net.temperature.fill_(float(ts[int(np.argmin(nll))]))
    return net


def predict_torch(net, X) -> np.ndarray:
    import torch

    with torch.no_grad():
        return net(torch.as_tensor(np.asarray(X, np.float32))).numpy()


def export_model(net, kind: str, out, *, training: dict, test: dict | None = None) -> dict:
    """``out.onnx`` and its manifest ``out.json``; returns the manifest (with the ONNX–torch parity)."""
    import onnxruntime as ort
    import torch

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    n = len(feature_names(kind))
    x = torch.zeros(2, n) + net.mean
    torch.onnx.export(net, (x,), str(out.with_suffix(".onnx")), input_names=["features"], output_names=["probs"],
                      dynamic_axes={"features": {0: "N"}, "probs": {0: "N"}}, opset_version=17, dynamo=False)
    onnx_path = out.with_suffix(".onnx")
    rng = np.random.default_rng(0)
    probe = (net.mean.numpy() + net.std.numpy() * rng.normal(size=(64, n))).astype(np.float32)
    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    parity = float(np.abs(sess.run(["probs"], {"features": probe})[0] - predict_torch(net, probe)).max())
    man = {"format": MANIFEST_FORMAT, "file": onnx_path.name,
           "sha256": hashlib.sha256(onnx_path.read_bytes()).hexdigest(), "bytes": onnx_path.stat().st_size,
           "kind": kind, "classes": list(CLASSES), "features": feature_names(kind),
           "temperature": float(net.temperature), "inputs": {"features": {"shape": ["N", n], "dtype": "float32",
                                                                          "meaning": "raw feature values (the graph standardises)"}},
           "outputs": {"probs": {"shape": ["N", 3], "meaning": "calibrated class probabilities"}},
           "onnx_torch_max_abs_diff": parity, "training": training, "test": test or {}}
    out.with_suffix(".json").write_text(json.dumps(man, indent=1))
    return man


# ------------------------------------------------------------------------------------------- scoring
def bootstrap_ci(correct: np.ndarray, n_boot: int = 2000, seed: int = 0) -> tuple[float, float]:
    """95 % interval of the mean of per-object 0/1 outcomes, resampling objects."""
    c = np.asarray(correct, float)
    if c.size == 0:
        return (float("nan"), float("nan"))
    rng = np.random.default_rng(seed)
    means = c[rng.integers(0, c.size, (n_boot, c.size))].mean(1)
    return float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def outcomes(rows, missed, pred: np.ndarray) -> list[dict]:
    """One outcome per scored unit: each true object (matched or missed) and each spurious detection."""
    out = []
    for r, p in zip(rows, pred):
        if r["truth"] is None:
            out.append({"true": "none", "pred": CLASSES[p], "correct": False, "lighting": r["lighting"], "truth": None})
        else:
            out.append({"true": r["label"], "pred": CLASSES[p], "correct": r["label"] == CLASSES[p],
                        "lighting": r["lighting"], "truth": r["truth"]})
    for m in missed:
        out.append({"true": m["class"], "pred": "missed", "correct": False, "lighting": m["lighting"], "truth": m})
    return out


def summarise(outs: list[dict]) -> dict:
    c = np.array([o["correct"] for o in outs], float)
    res = {"n": len(outs), "accuracy": float(c.mean()) if len(c) else float("nan"), "ci95": bootstrap_ci(c)}
    for cl in CLASSES:
        sel = [o for o in outs if o["true"] == cl]
        res[f"recall_{cl}"] = float(np.mean([o["correct"] for o in sel])) if sel else float("nan")
    preds = list(CLASSES) + ["missed"]
    trues = list(CLASSES) + ["none"]
    res["confusion"] = {t: {p: sum(1 for o in outs if o["true"] == t and o["pred"] == p) for p in preds} for t in trues}
    return res


def evaluate(outs: list[dict]) -> dict:
    """Overall, per lighting, and against wall thickness and object height (transparent objects)."""
    res = {"all": summarise(outs),
           # the classifier alone: the true objects that a detection matched
           "matched": summarise([o for o in outs if o["true"] != "none" and o["pred"] != "missed"]),
           "transparent_matched": summarise([o for o in outs if o["true"] in ("glass", "plastic") and o["pred"] != "missed"])}
    for light in sorted({o["lighting"] for o in outs}):
        res[f"lighting:{light}"] = summarise([o for o in outs if o["lighting"] == light])
    tr = [o for o in outs if o["truth"] is not None and o["truth"].get("transparent")]
    for name, key, edges in (("wall_mm", "wall_m", [0, 1.0, 2.0, 3.0, 10.0]), ("height_cm", "top_m", [0, 6, 9, 12, 20])):
        for lo, hi in zip(edges[:-1], edges[1:]):
            scale = 1e3 if name == "wall_mm" else 1e2
            sel = [o for o in tr if o["truth"].get(key) is not None and lo <= o["truth"][key] * scale < hi]
            if sel:
                res[f"{name}:{lo}-{hi}"] = {"n": len(sel), "accuracy": float(np.mean([o["correct"] for o in sel])),
                                            "ci95": bootstrap_ci([o["correct"] for o in sel])}
        sel = [o for o in tr if o["truth"].get(key) is None]
        if sel and name == "wall_mm":
            res["wall_mm:solid"] = {"n": len(sel), "accuracy": float(np.mean([o["correct"] for o in sel])),
                                    "ci95": bootstrap_ci([o["correct"] for o in sel])}
    return res


# ------------------------------------------------------------------------------------ physical ceiling
def noise_free_evidence(material: str, wall_m: float | None) -> np.ndarray:
    """|Γ| in dB at the three sub-bands' frequencies (normal incidence): a slab, or a half-space for a solid."""
    from fusegrasp_sim.sim.materials import get_material

    f = np.array([60.86e9, 61.99e9, 63.11e9])
    m = get_material(material)
    g = m.reflection(f) if wall_m is None else m.reflection(f, thickness_m=wall_m)
    return 20 * np.log10(np.abs(g))


def physical_ceiling(test_truths: list[dict], n_draws: int = 4000, seed: int = 0, bands=(0, 1, 2)) -> dict:
    """Accuracy of a Bayes (k-nearest-neighbour, k = 25) classifier on the noise-free band evidence of
    the test objects, trained on draws of the training distribution (walls, materials): what an ideal
    radar-only classifier reaches on evidence without noise, clutter or geometry."""
    from fusegrasp_sim.material_set import draw_object
    from fusegrasp_sim.scenes.catalogue import material_pairs

    rng = np.random.default_rng(seed)
    pairs = material_pairs("train")
    X, y = [], []
    for _ in range(n_draws):
        spec = pairs[int(rng.integers(len(pairs)))][int(rng.integers(2))]
        s, dr = draw_object(spec, rng)
        X.append(noise_free_evidence(dr["material"], s.wall_m))
        y.append(0 if spec.label == "glass" else 1)
    X, y = np.array(X)[:, list(bands)], np.array(y)
    correct = []
    for t in test_truths:
        if not t.get("transparent"):
            continue
        e = noise_free_evidence(t["material"], t.get("wall_m"))[list(bands)]
        nn = np.argsort(((X - e) ** 2).sum(1))[:25]
        pred = int(np.round(y[nn].mean()))
        correct.append(pred == (0 if t["class"] == "glass" else 1))
    c = np.array(correct, float)
    return {"n": int(c.size), "accuracy": float(c.mean()), "ci95": bootstrap_ci(c)}


# --------------------------------------------------------------------------------------------- figures
def confusion_png(results: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = list(results)
    fig, axs = plt.subplots(1, len(kinds), figsize=(3.3 * len(kinds), 3.2))
    for ax, k in zip(np.atleast_1d(axs), kinds):
        cm = results[k]["all"]["confusion"]
        trues, preds = list(cm), list(next(iter(cm.values())))
        M = np.array([[cm[t][p] for p in preds] for t in trues])
        ax.imshow(M, cmap="Blues")
        for i in range(M.shape[0]):
            for j in range(M.shape[1]):
                ax.text(j, i, str(M[i, j]), ha="center", va="center", fontsize=8)
        ax.set_xticks(range(len(preds)), preds, rotation=45, fontsize=7)
        ax.set_yticks(range(len(trues)), trues, fontsize=7)
        a = results[k]["all"]
        ax.set_title(f"{k}: {100 * a['accuracy']:.0f} % [{100 * a['ci95'][0]:.0f}, {100 * a['ci95'][1]:.0f}]", fontsize=8)
        ax.set_xlabel("predicted", fontsize=7)
    np.atleast_1d(axs)[0].set_ylabel("true (none = spurious detection)", fontsize=7)
    fig.suptitle("held-out pairs, full-path radar, all seeds pooled", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def evidence_png(rows: list[dict], path, threshold_db: float | None = None) -> None:
    """Per-object radar evidence (peak dB over the z-stack, band slope) against wall thickness, both
    classes, with the slab model's |Γ| at 62 GHz and a one-feature decision line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 2, figsize=(10, 3.8))
    colours = {"glass": "tab:blue", "plastic": "tab:orange"}
    for r in rows:
        t = r["truth"]
        if t is None or not t.get("transparent"):
            continue
        w = (t.get("wall_m") or 6e-3) * 1e3          # solids drawn at 6 mm
        f = r["features"]["depth_fused"]
        axs[0].scatter(w, f["peak_db"], c=colours[t["class"]], s=14, marker="o" if t.get("wall_m") else "s")
        axs[1].scatter(w, f["band_slope_db"], c=colours[t["class"]], s=14, marker="o" if t.get("wall_m") else "s")
    from fusegrasp_sim.sim.materials import get_material

    ws = np.linspace(0.2e-3, 5.5e-3, 200)
    for mat, col, ls in (("soda_lime_glass", "tab:blue", "-"), ("borosilicate_glass", "tab:blue", ":"),
                         ("polypropylene", "tab:orange", "-"), ("pmma", "tab:orange", "--"), ("pet", "tab:orange", ":")):
        g = [20 * np.log10(abs(get_material(mat).reflection(62e9, thickness_m=w)[0])) for w in ws]
        axs[0].plot(ws * 1e3, np.array(g) + 0.0, color=col, ls=ls, lw=0.8, alpha=0.6, label=f"|Γ| {mat} (62 GHz)")
    if threshold_db is not None:
        axs[0].axhline(threshold_db, color="k", lw=1, label=f"decision line {threshold_db:.1f} dB (one feature)")
    axs[0].set_xlabel("wall thickness (mm; squares: solids, at 6)")
    axs[0].set_ylabel("object's peak over the z-stack (dB of full scale) / |Γ| (dB)")
    axs[0].legend(fontsize=6)
    axs[1].set_xlabel("wall thickness (mm)")
    axs[1].set_ylabel("band slope: 63.1 GHz − 60.9 GHz peak (dB)")
    axs[1].axhline(0, color="k", lw=0.5)
    fig.suptitle("per-object radar evidence, glass (blue) and plastic (orange), full-path test scenes", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def best_threshold(x: np.ndarray, y01: np.ndarray) -> tuple[float, float]:
    """The one-feature threshold (glass above) with the best accuracy, and that accuracy."""
    cands = np.unique(x)
    accs = [np.mean((x >= c) == (y01 == 0)) for c in cands]
    i = int(np.argmax(accs))
    return float(cands[i]), float(accs[i])


# ------------------------------------------------------------------------------------------------ main
def run(train_dir, test_dir, out, *, seeds=(0, 1, 2), steps: int = 1500, ship=None) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    tr_rows, _ = load_rows(train_dir)
    te_rows, te_missed = load_rows(test_dir)
    tr = [r for r in tr_rows if r["label"] is not None]
    val = [r for r in tr if r["scene"] % 5 == 0]
    fit = [r for r in tr if r["scene"] % 5 != 0] if len(val) >= 5 else tr
    results, per_seed, models = {}, {}, {}
    for kind in KINDS:
        outs_all = []
        per_seed[kind] = []
        for seed in seeds:
            net = train_model(design(fit, kind), labels_of(fit), seed=seed, steps=steps,
                              X_val=design(val, kind) if val else None, y_val=labels_of(val) if val else None)
            p = predict_torch(net, design(te_rows, kind)) if te_rows else np.zeros((0, 3))
            o = outcomes(te_rows, te_missed, p.argmax(1) if len(p) else np.zeros(0, int))
            per_seed[kind].append(summarise(o)["accuracy"])
            outs_all += o
            conf = [float(p[i].max()) for i in range(len(p))]
            cor = [CLASSES[int(p[i].argmax())] == te_rows[i]["label"] for i in range(len(p)) if te_rows[i]["label"]]
            models[(kind, seed)] = (net, conf, cor)
        results[kind] = evaluate(outs_all)
        results[kind]["seed_accuracy"] = per_seed[kind]
    # the confidence's calibration: expected calibration error of the matched test objects (10 bins)
    ece = {}
    for kind in KINDS:
        conf, cor = [], []
        for seed in seeds:
            net, _, _ = models[(kind, seed)]
            m = [r for r in te_rows if r["label"]]
            if m:
                p = predict_torch(net, design(m, kind))
                conf += list(p.max(1))
                cor += list(p.argmax(1) == labels_of(m))
        conf, cor = np.array(conf), np.array(cor, float)
        bins = np.clip((conf * 10).astype(int), 0, 9)
        ece[kind] = float(sum(abs(cor[bins == b].mean() - conf[bins == b].mean()) * (bins == b).mean()
                              for b in range(10) if (bins == b).any())) if conf.size else float("nan")
        results[kind]["ece"] = ece[kind]
    truths = [r["truth"] for r in te_rows if r["truth"]] + te_missed
    ceiling = physical_ceiling(truths)
    ceiling_centre = physical_ceiling(truths, bands=(1,))
    # one-feature view of the radar evidence: the peak dB threshold fitted on the training rows
    trt = [r for r in tr if r["label"] in ("glass", "plastic")]
    thr, thr_train = best_threshold(np.array([r["features"]["depth_fused"]["peak_db"] for r in trt]),
                                    labels_of(trt)) if trt else (None, None)
    tet = [r for r in te_rows if r["label"] in ("glass", "plastic")]
    thr_test = float(np.mean([(r["features"]["depth_fused"]["peak_db"] >= thr) == (r["label"] == "glass")
                              for r in tet])) if (tet and thr is not None) else None
    confusion_png(results, out / "material_confusion.png")
    evidence_png(te_rows, out / "material_evidence.png", thr)
    summary = {"train_dir": str(train_dir), "test_dir": str(test_dir), "steps": steps, "seeds": list(seeds),
               "train_objects": len(tr), "fit_objects": len(fit), "val_objects": len(val),
               "test_detections": len(te_rows), "test_missed": len(te_missed),
               "test_spurious": sum(r["truth"] is None for r in te_rows),
               "test_pairs": sorted({t["pair"] for t in truths if t.get("pair")}),
               "results": results, "physical_ceiling": ceiling, "physical_ceiling_centre_band": ceiling_centre,
               "peak_db_threshold": {"db": thr, "train_accuracy": thr_train, "test_accuracy": thr_test},
               "seconds": time.time() - t0}
    (out / "results.json").write_text(json.dumps(summary, indent=1))
    if ship:
        for kind in ("radar_rgb", "radar"):
            net = models[(kind, seeds[0])][0]
            a = results[kind]["all"]
            export_model(net, kind, Path(ship) / f"material_{kind}", training={
                "train_dir": str(train_dir), "objects": len(fit), "val_objects": len(val), "steps": steps,
                "seed": seeds[0], "optimiser": "Adam 3e-3, weight decay 1e-3, full batch",
                "raster": raster_fingerprint(default_config())},
                test={"set": str(test_dir), "accuracy_all_seeds": a["accuracy"], "ci95": a["ci95"],
                      "seed_accuracy": results[kind]["seed_accuracy"]})
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="train and evaluate the material classifiers")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--train", required=True)
    r.add_argument("--test", required=True)
    r.add_argument("--out", required=True)
    r.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    r.add_argument("--steps", type=int, default=1500)
    r.add_argument("--ship", help="export seed 0's radar and radar_rgb models into this folder")
    a = ap.parse_args(argv)
    s = run(a.train, a.test, a.out, seeds=a.seeds, steps=a.steps, ship=a.ship)
    print(f"train objects {s['train_objects']} (fit {s['fit_objects']}, temperature {s['val_objects']}), test "
          f"detections {s['test_detections']}, missed {s['test_missed']}, spurious {s['test_spurious']}, "
          f"pairs {len(s['test_pairs'])}")
    for kind, res in s["results"].items():
        a_ = res["all"]
        print(f"{kind:10s} accuracy {100 * a_['accuracy']:.1f} % [{100 * a_['ci95'][0]:.1f}, {100 * a_['ci95'][1]:.1f}] "
              f"(seeds {[round(100 * v, 1) for v in res['seed_accuracy']]}), recall glass "
              f"{100 * a_['recall_glass']:.0f} %, plastic {100 * a_['recall_plastic']:.0f} %, opaque "
              f"{100 * a_['recall_opaque']:.0f} %, ECE {res['ece']:.3f}")
        for key in ("matched", "transparent_matched"):
            m_ = res[key]
            print(f"    {key:18s} n={m_['n']:3d} {100 * m_['accuracy']:.0f} % [{100 * m_['ci95'][0]:.0f}, {100 * m_['ci95'][1]:.0f}]")
        for k, v in res.items():
            if k.startswith(("lighting:", "wall_mm:", "height_cm:")):
                print(f"    {k:18s} n={v['n']:3d} {100 * v['accuracy']:.0f} % [{100 * v['ci95'][0]:.0f}, {100 * v['ci95'][1]:.0f}]")
    c = s["physical_ceiling"]
    print(f"physical ceiling (noise-free band evidence, transparent objects): {100 * c['accuracy']:.1f} % "
          f"[{100 * c['ci95'][0]:.1f}, {100 * c['ci95'][1]:.1f}] of {c['n']}")
    c = s["physical_ceiling_centre_band"]
    print(f"the same from the centre band's level alone: {100 * c['accuracy']:.1f} % [{100 * c['ci95'][0]:.1f}, "
          f"{100 * c['ci95'][1]:.1f}]")
    t = s["peak_db_threshold"]
    print(f"one feature (peak dB >= {t['db']}): train {t['train_accuracy']}, test {t['test_accuracy']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
