"""Evaluate trained depth models on the held-out test set: tables like the paper's II/III (overall,
normal/dim lighting, material), error against object height, seed statistics, and figures.

``python -m fusegrasp_models.evaluate --test datasets/test --runs out/models/seed0 out/models/seed1 ...
--out out/eval`` reads every final model of :data:`fusegrasp_models.train.FINAL` found in each seed
folder, predicts the test set (eval mode: latent mean) and writes ``results.json``, ``tables.md`` and
``depth_examples.png``. Metrics are :func:`fusegrasp.eval.depth_metrics` (transparent region, valid
GT, per image then averaged). "sensor" is the raw depth itself (0 where the sensor gave none).
A run given as ``LABEL@folder`` (a variant study beside the one it varies) names its models
``LABEL:model``; each is compared with the camera-only baselines of the unlabelled runs, with the
variant's own camera-only models (``LABEL:camera`` …: baselines trained on the variant's data), and with the
unlabelled model of the same name (a checkpoint byte-identical to the unlabelled run's of the same
seed folder name, such as a copied stage-1 run, is not listed twice).
``--with RESULTS.json`` adds the seeds of an earlier evaluation on the same test set (checkpoints
trained in another session, whose results are kept in ``models/results/``), so a study can grow
seed by seed across machines; a file computed on other test data, or a seed given twice, is refused.
Per-material: the transparent pixels of that material's objects only. Error vs height: per
transparent object, the MAE over its pixels, averaged per height bin.
"""
from __future__ import annotations

import argparse
import filecmp
import glob
import hashlib
import json
from pathlib import Path

import numpy as np
import torch

from fusegrasp.eval import DEPTH_METRIC_KEYS, depth_metrics

from .data import DepthSet, batch_tensors, load_set
from .train import CAMERA_ONLY, FINAL, load_model

__all__ = ["predict", "evaluate_predictions", "seed_table", "latent_use_m", "main"]

HEIGHT_BINS_M = ((0.0, 0.05), (0.05, 0.10), (0.10, 0.16))


def predict(model: torch.nn.Module, ds: DepthSet, batch: int = 8) -> np.ndarray:
    """Depth predictions (N, 240, 320) m of ``model`` (eval mode, latent mean)."""
    cfg = getattr(model, "cfg", None)
    for field in ("radar_height", "radar_planes"):
        if getattr(cfg, field, False) and getattr(ds, field) is None:
            raise ValueError(f"the model takes {field} and the set has none (`fusegrasp dataset add-height <set>`)")
    model.eval()
    out = []
    with torch.no_grad():
        for i in range(0, len(ds), batch):
            x, _, _ = batch_tensors(ds, range(i, min(i + batch, len(ds))))
            out.append(model(**x, sample=False)["depth"][:, 0].numpy())
    return np.concatenate(out)


def latent_use_m(model: torch.nn.Module, ds: DepthSet, n: int = 8) -> float | None:
    """Mean |D(mu) − D(0)| (m) over the first ``n`` samples: how far the decoded depth moves when the
    latent mean is replaced by the prior's mean. About zero means posterior collapse (the decoder
    ignores its input); None for networks without a latent."""
    cvae = getattr(model, "cvae", model)
    if not hasattr(cvae, "decode"):
        return None
    model.eval()
    with torch.no_grad():
        x, _, _ = batch_tensors(ds, range(min(n, len(ds))))
        mu = model(**x, sample=False)["mu"]
        return float((cvae.decode(mu) - cvae.decode(torch.zeros_like(mu))).abs().mean())


def _material_masks(ds: DepthSet):
    mats: dict = {}
    for i, meta in enumerate(ds.meta):
        for o in meta["objects"]:
            if not o.get("transparent"):
                continue
            key = o.get("class") or o.get("material")
            m = mats.setdefault(key, np.zeros(ds.mask.shape, bool))
            m[i] |= (ds.instance[i] == o["mask_id"] - 1) & ds.mask[i]
    return mats


def evaluate_predictions(pred: np.ndarray, ds: DepthSet) -> dict:
    """Metrics overall, per lighting group, per material class, and MAE per object-height bin."""
    gt = ds.gt_mm.astype(np.float32) / 1000
    res = {"all": depth_metrics(pred, gt, ds.mask)}
    groups = np.array([m.get("group") for m in ds.meta])
    for g in ("normal", "dim"):
        sel = groups == g
        if sel.any():
            res[g] = depth_metrics(pred[sel], gt[sel], ds.mask[sel])
    if ds.instance is not None:
        for mat, mm in _material_masks(ds).items():
            res[f"material:{mat}"] = depth_metrics(pred, gt, mm)
        bins = {f"{lo * 100:.0f}-{hi * 100:.0f} cm": [] for lo, hi in HEIGHT_BINS_M}
        for i, meta in enumerate(ds.meta):
            for o in meta["objects"]:
                if not o.get("transparent") or o.get("height_m") is None:
                    continue
                px = (ds.instance[i] == o["mask_id"] - 1) & ds.mask[i] & (gt[i] > 0)
                if px.sum() < 5:
                    continue
                e = float(np.abs(pred[i][px] - gt[i][px]).mean())
                for (lo, hi), key in zip(HEIGHT_BINS_M, bins):
                    if lo <= o["height_m"] < hi:
                        bins[key].append(e)
        res["height_mae"] = {k: {"mae": float(np.mean(v)) if v else None, "objects": len(v)} for k, v in bins.items()}
    return res


def seed_table(results: dict, split: str = "all") -> dict:
    """{model: {metric: (mean, std over seeds, n seeds)}} for ``split``."""
    tab = {}
    for model, per_seed in results.items():
        vals = {k: [r[split][k] for r in per_seed.values() if split in r] for k in DEPTH_METRIC_KEYS}
        tab[model] = {k: (float(np.mean(v)), float(np.std(v, ddof=1)) if len(v) > 1 else 0.0, len(v))
                      for k, v in vals.items() if v}
    return tab


def _fmt_table(tab: dict, title: str) -> str:
    lines = [f"### {title}", "", "| model | seeds | RMSE (m) | MAE (m) | REL | δ1.05 (%) | δ1.10 (%) | δ1.25 (%) |",
             "|---|---|---|---|---|---|---|---|"]
    for model, t in tab.items():
        if not t:
            continue
        n = next(iter(t.values()))[2]
        cells = [f"{t[k][0]:.4f} ± {t[k][1]:.4f}" if k in ("rmse", "mae", "rel") else f"{t[k][0]:.2f} ± {t[k][1]:.2f}"
                 for k in DEPTH_METRIC_KEYS]
        lines.append(f"| {model} | {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def compare(tab: dict, a: str, b: str) -> dict:
    """Does ``a`` beat ``b`` on every metric by more than twice the seed spread (the larger std)?

    A δ threshold that both models meet on every pixel of every seed (100 %) cannot be beaten: it is
    marked ``ceiling`` (``pass`` None) instead of failed."""
    out = {}
    for k in ("rmse", "mae", "d105", "d110", "d125"):
        if k not in tab.get(a, {}) or k not in tab.get(b, {}):
            continue
        (ma, sa, na), (mb, sb, nb) = tab[a][k], tab[b][k]
        gain = (mb - ma) if k in ("rmse", "mae") else (ma - mb)
        if k.startswith("d") and min(ma, mb) >= 100.0 - 1e-9:
            out[k] = {"gain": 0.0, "two_spread": 2 * max(sa, sb), "pass": None, "ceiling": True}
            continue
        out[k] = {"gain": gain, "two_spread": 2 * max(sa, sb), "pass": bool(gain > 2 * max(sa, sb) and min(na, nb) >= 3)}
    return out


def seed_by_seed(results: dict, a: str, b: str, split: str = "all") -> dict:
    """Seed by seed (the seeds both models have): ``a``'s gain over ``b`` on each metric, as
    {metric: {"ahead": seeds where the gain is > 0, "seeds": n, "gain": mean, "std": std,
    "pass": mean > 2 × std with ≥ 3 seeds (None where both are 100 % on every seed)}}.

    The paired reading of "more than twice the seed-to-seed spread": the spread of the gain itself.
    Not the reading the results of record use (:func:`compare`: each model's own spread, the larger).
    Where the two models share a seed's stage-1 run (the camera CVAE and the stage-1 CVAE share the fused
    model's), a seed good for one is good for both and the gain's spread is the smaller; for runs that
    shared nothing it would be √(σa² + σb²), no smaller than the larger own spread."""
    seeds = [s for s in results.get(a, {}) if s in results.get(b, {}) and split in results[a][s] and split in results[b][s]]
    out = {}
    for k in ("rmse", "mae", "d105", "d110", "d125"):
        va = np.array([results[a][s][split][k] for s in seeds])
        vb = np.array([results[b][s][split][k] for s in seeds])
        g = (vb - va) * (1 if k in ("rmse", "mae") else -1)
        if len(g):
            std = float(g.std(ddof=1)) if len(g) > 1 else 0.0
            ceiling = k.startswith("d") and min(va.min(), vb.min()) >= 100.0 - 1e-9
            out[k] = {"ahead": int((g > 0).sum()), "seeds": len(g), "gain": float(g.mean()), "std": std,
                      "pass": None if ceiling else bool(g.mean() > 2 * std and len(g) >= 3)}
    return out


def _camera_only_for(model: str) -> list[str]:
    """The camera-only baselines a model is judged against: the study's, and for a variant
    (``LABEL:model``) also the variant's own camera-only runs (trained on the variant's data)."""
    label = model.split(":")[0] if ":" in model else None
    return list(CAMERA_ONLY) + ([f"{label}:{b}" for b in CAMERA_ONLY] if label else [])


def _verdict(v: dict) -> str:
    if v.get("ceiling"):
        return "both 100 %"
    return "PASS" if v["pass"] else "fail"


def figure(ds: DepthSet, preds: dict, path, idx=None):
    """RGB, raw, GT, then each model's depth and |error| (transparent region) for a few samples."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = [m.get("group") for m in ds.meta]
    if idx is None:
        idx = [groups.index("normal")] if "normal" in groups else [0]
        idx += [groups.index("dim")] if "dim" in groups else []
    names = list(preds)
    cols = 3 + 2 * len(names)
    fig, axs = plt.subplots(len(idx), cols, figsize=(2.0 * cols, 1.7 * len(idx)), squeeze=False)
    for r, i in enumerate(idx):
        gt = ds.gt_mm[i] / 1000
        lo, hi = 0.40, 0.62
        panels = [("RGB", ds.rgb[i].transpose(1, 2, 0), None), ("raw depth", ds.depth_mm[i] / 1000, (lo, hi)),
                  ("GT", gt, (lo, hi))]
        for n in names:
            panels.append((n, preds[n][i], (lo, hi)))
            panels.append((f"|err| {n}", np.where(ds.mask[i], np.abs(preds[n][i] - gt), 0), (0, 0.05)))
        for c, (t, im, rng) in enumerate(panels):
            ax = axs[r, c]
            ax.imshow(im, cmap=None if rng is None else ("magma" if t.startswith("|err|") else "viridis"),
                      vmin=None if rng is None else rng[0], vmax=None if rng is None else rng[1])
            ax.set_title(f"{t} ({groups[i]})" if c == 0 else t, fontsize=6)
            ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _labelled_runs(arg: str) -> list[tuple[str | None, str]]:
    """``LABEL@folder`` → [(LABEL, folder)]; a plain folder → [(None, folder)]. A glob pattern is
    expanded here (the shell cannot expand ``LABEL@out/x/seed*``); a folder or pattern that names no
    folder is an error, not a run silently left out."""
    label, sep, run = arg.partition("@")
    if not sep:
        label, run = None, arg
    elif not label or ":" in label:
        raise SystemExit(f"--runs {arg!r}: LABEL@folder needs a label without ':'")
    folders = sorted(p for p in glob.glob(run) if Path(p).is_dir()) if glob.has_magic(run) else [run]
    if not folders or not all(Path(f).is_dir() for f in folders):
        raise SystemExit(f"--runs {arg!r}: no such run folder")
    return [(label, f) for f in folders]


def _seed_key(seed: str):
    """Seed folder names in numeric order (seed2 before seed10)."""
    digits = "".join(ch for ch in seed if ch.isdigit())
    return (seed.rstrip("0123456789"), int(digits) if digits else -1, seed)


def data_fingerprint(ds: DepthSet) -> str:
    """sha256 (16 hex digits) of every network input and label array of the set: the test data itself,
    radar inputs included, so results computed on other data are told apart."""
    h = hashlib.sha256()
    for name in DepthSet.ARRAYS:
        a = getattr(ds, name)
        if a is not None:
            h.update(name.encode() + str(a.shape).encode() + str(a.dtype).encode())
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def merge_stored(results: dict, path, models: set[str]) -> dict:
    """Add to ``results`` the per-seed results of the models in ``models`` (FINAL keys; a variant's
    ``LABEL:model`` by its model) stored in the results.json at ``path``. The raw sensor's metrics
    (the first entry of every results.json) and the fingerprint of every input array
    (:func:`data_fingerprint`, radar included) must agree with the ones just computed. A model
    and seed already in ``results`` is an error (a seed counts once)."""
    try:
        stored = json.loads(Path(path).read_text())
        old = stored["sensor"]["-"]
        new = results["sensor"]["-"]
        same = all(split in old and all(np.isclose(old[split][k], m[k], rtol=1e-6, atol=1e-9) for k in DEPTH_METRIC_KEYS)
                   for split, m in new.items() if isinstance(m, dict) and "rmse" in m)
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise SystemExit(f"--with {path}: not an evaluation's results.json ({type(e).__name__}: {e})")
    if "data_sha256" not in old:
        raise SystemExit(f"--with {path}: has no input fingerprint (sensor/-/data_sha256), so its radar inputs "
                         f"cannot be checked against this test set's; evaluate its checkpoints again")
    if not same or old["data_sha256"] != new["data_sha256"]:
        raise SystemExit(f"--with {path}: computed on other test data (its raw-sensor metrics or input "
                         f"fingerprint differ from this test set's)")
    for model, per_seed in stored.items():
        if model == "sensor" or model.split(":")[-1] not in models:
            continue
        for seed, r in per_seed.items():
            if seed in results.get(model, {}):
                raise SystemExit(f"--with {path}: {model}/{seed} is already among the runs evaluated "
                                 f"or an earlier --with; a seed counts once")
            results.setdefault(model, {})[seed] = r
    return results


def drop_copied_variants(results: dict) -> dict:
    """Drop a variant's seed (``LABEL:model``) whose metrics equal the plain model's of the same seed on
    every split: a checkpoint the variant copied from its study (e.g. the stage-1 CVAE), stored by an
    evaluation from before such copies were skipped. Kept, it would be judged as a model of its own."""
    for name in [m for m in results if ":" in m]:
        plain = results.get(name.split(":")[-1], {})
        per = results[name]
        for seed in [s for s, r in per.items() if s in plain and _same_metrics(r, plain[s])]:
            del per[seed]
        if not per:
            del results[name]
    return results


def _same_metrics(a: dict, b: dict) -> bool:
    splits = [k for k, v in a.items() if isinstance(v, dict) and "rmse" in v]
    return bool(splits) and all(k in b and all(a[k][m] == b[k][m] for m in DEPTH_METRIC_KEYS) for k in splits)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fusegrasp_models.evaluate", description=__doc__.split("\n\n")[0])
    ap.add_argument("--test", required=True, help="test dataset folder")
    ap.add_argument("--split", default="test", choices=("test", "train"),
                    help="the folder's split to read (train: e.g. stage-2 scenes held out as a validation set)")
    ap.add_argument("--runs", nargs="*", default=[],
                    help="seed folders of checkpoints (glob patterns expanded); LABEL@folder: a variant's, its models named LABEL:model")
    ap.add_argument("--with", dest="stored", nargs="+", default=[], metavar="RESULTS",
                    help="results.json of earlier evaluations on this test set: their seeds join the tables")
    ap.add_argument("--out", default="out/eval")
    ap.add_argument("--models", default=",".join(FINAL), help="comma list of final models")
    a = ap.parse_args(argv)
    if not a.runs and not a.stored:
        ap.error("give --runs, --with or both")
    torch.set_num_threads(1)
    ds = load_set(a.test, a.split)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {"sensor": {"-": evaluate_predictions(ds.depth_mm.astype(np.float32) / 1000, ds)}}
    results["sensor"]["-"]["data_sha256"] = data_fingerprint(ds)
    fig_preds = {}
    runs = [run for r in a.runs for run in _labelled_runs(r)]
    seen: dict = {}
    for lab, r in runs:                                  # results are keyed by (label, seed folder name)
        if seen.setdefault((lab, Path(r).name), r) != r:
            raise SystemExit(f"--runs: {seen[(lab, Path(r).name)]} and {r} would both be "
                             f"{(lab + ':') if lab else ''}<model>/{Path(r).name}; give one of them a LABEL@")
    plain = {Path(r).name: Path(r) for lab, r in runs if lab is None}
    for model in a.models.split(","):
        for label, run in runs:
            ck = Path(run) / f"{FINAL[model]}.pt"
            if not ck.is_file():
                continue
            twin = plain.get(Path(run).name, Path("/nonexistent")) / ck.name
            if label and twin.is_file() and filecmp.cmp(ck, twin, shallow=False):
                continue            # a run the variant copied from its study (e.g. the stage-1 CVAE): not a model of its own
            m, c = load_model(ck)
            if not c.get("done"):
                print(f"skip {ck}: unfinished run")
                continue
            p = predict(m, ds)
            name = f"{label}:{model}" if label else model
            results.setdefault(name, {})[Path(run).name] = r = evaluate_predictions(p, ds)
            r["latent_use_m"] = latent_use_m(m, ds)
            if name not in fig_preds:
                fig_preds[name] = p
    for path in a.stored:
        merge_stored(results, path, set(a.models.split(",")))
    drop_copied_variants(results)
    results = {m: dict(sorted(per.items(), key=lambda kv: _seed_key(kv[0]))) for m, per in results.items()}
    (out / "results.json").write_text(json.dumps(results, indent=1))
    md = [f"Test set: {a.test}, {len(ds)} views ({sum(m.get('group') == 'dim' for m in ds.meta)} dim).", ""]
    splits = ["all", "normal", "dim"] + sorted({k for r in results.values() for s in r.values() for k in s
                                                 if k.startswith("material:")})
    for split in splits:
        md.append(_fmt_table(seed_table(results, split), f"{split} (mean ± std over seeds)"))
    md.append("### MAE (m) against object height (per transparent object, first seed)\n")
    md.append("| model | " + " | ".join(k for k, _ in next(iter(results["sensor"].values()))["height_mae"].items()) + " |")
    md.append("|---|" + "---|" * len(HEIGHT_BINS_M))
    for model, per_seed in results.items():
        h = next(iter(per_seed.values()))["height_mae"]
        md.append(f"| {model} | " + " | ".join(f"{v['mae']:.4f} (n={v['objects']})" if v["mae"] is not None else "–"
                                               for v in h.values()) + " |")
    md.append("")
    md.append("### Latent use: mean |D(mu) − D(0)| (m), per seed (≈ 0: posterior collapse)\n")
    for model, per_seed in results.items():
        use = [v.get("latent_use_m") for v in per_seed.values()]
        if any(u is not None for u in use):
            md.append(f"- {model}: " + ", ".join(f"{u:.4f}" for u in use if u is not None))
    md.append("")
    md.append("### Fused vs camera-only and w/o fine-tune (gain > 2 × seed std, ≥ 3 seeds)\n")
    tabs = {split: seed_table(results, split) for split in ("all", "dim")}
    # the FuseGrasp network against the camera-only baselines and against itself trained on the small
    # set only (items 1, 2); the direct-fusion baseline against the camera-only ones
    radar_models = [m for m in results if m.split(":")[-1] in ("fused", "fused_unfrozen", "direct")]
    order = ("fused", "fused_unfrozen", "direct")
    radar_models.sort(key=lambda m: (":" in m, order.index(m.split(":")[-1]), m))
    for a in radar_models:
        base = a.split(":")[-1]
        # a variant's FuseGrasp model also against its own "w/o fine-tune" (the same network trained on
        # the small set only) and against the study's model it varies
        own_wo = [f"{a.split(':')[0]}:wo_finetune"] if a != base and base != "direct" else []
        for split, tab in tabs.items():
            for b in (_camera_only_for(a) + (["wo_finetune"] if base != "direct" else []) + own_wo
                      + ([base] if a != base else [])):
                if a in tab and b in tab:
                    c = compare(tab, a, b)
                    md.append(f"- {split}: {a} vs {b}: " + ", ".join(
                        f"{k} {_verdict(v)} (gain {v['gain']:.4f} vs 2σ {v['two_spread']:.4f})"
                        for k, v in c.items()))
    md.append("")
    md.append("### The same pairs seed by seed (seeds ahead / shared seeds; mean ± std of the per-seed gain; "
              "paired PASS: mean > 2 × that std)\n")
    for a in radar_models:
        for split in ("all", "dim"):
            for b in _camera_only_for(a):
                ps = seed_by_seed(results, a, b, split)
                if ps:
                    md.append(f"- {split}: {a} vs {b}: " + ", ".join(
                        f"{k} {v['ahead']}/{v['seeds']} ({v['gain']:.4f} ± {v['std']:.4f}, "
                        f"{'both 100 %' if v['pass'] is None else 'PASS' if v['pass'] else 'fail'})"
                        for k, v in ps.items()))
    (out / "tables.md").write_text("\n".join(md) + "\n")
    if fig_preds:
        figure(ds, fig_preds, out / "depth_examples.png")
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
