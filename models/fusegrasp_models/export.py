"""ONNX export of a trained depth network, its manifest, and the onnxruntime parity check.

The exported graph is the inference path (eval mode: batch-norm statistics, the latent mean instead
of a sample) from the host's inputs (``fusegrasp.infer.preprocess``) to ``depth_out`` (N, 1, 240, 320)
in metres, batch axis dynamic. Inputs a network does not use (a camera-only model's radar) are not in
its graph; the manifest lists the graph's inputs. The manifest is what ``fusegrasp.infer.load_depth_model``
checks: format, file name, sha256, I/O names, shapes, dtypes, units and normalisation.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from fusegrasp.infer.preprocess import RADAR_PLANES_M
from fusegrasp.infer.runtime import EXPECTED_INPUTS, EXPECTED_OUTPUT, MANIFEST_FORMAT, sha256_file

__all__ = ["InferenceGraph", "export_onnx", "parity", "INPUT_DOCS"]

INPUT_DOCS = {
    "rgb": {"units": "sRGB / 255", "normalisation": "uint8 RGB divided by 255 → [0, 1]"},
    "depth": {"units": "m", "normalisation": "raw sensor depth in metres, 0 = no return"},
    "radar": {"units": "normalised dB", "normalisation": "20·log10(|r|/full_scale), −60…0 dB → 0…1, 0 where invalid"},
    "radar_mask": {"units": "1", "normalisation": "1 = inside the radar field, 0 = outside"},
    "radar_height": {"units": "m", "normalisation": "radar top height above the table (radar_height_input: "
                     "top_height_map, 7 × 7 smoothed), 0 = no top or invalid; the graph divides by "
                     "radar_height_scale_m and clips to 0…1"},
    "radar_planes": {"units": "normalised dB", "normalisation": "the z-stack's focus planes at RADAR_PLANES_M above "
                     "the table (radar_planes_input), each like radar: −60…0 dB of full_scale → 0…1, 0 where invalid"},
    "radar_top_depth": {"units": "m", "normalisation": "the camera depth of each radar top (radar_top_depth of "
                        "radar_height with the camera's pose and the 160 × 120 intrinsics), 0 = no top or invalid"},
}


class InferenceGraph(torch.nn.Module):
    """(rgb, depth, radar, radar_mask, radar_height, radar_planes, radar_top_depth) → depth (N, 1, 240, 320),
    eval mode, latent mean."""

    def __init__(self, model: torch.nn.Module):
        super().__init__()
        self.model = model.eval()

    def forward(self, rgb, depth, radar, radar_mask, radar_height, radar_planes, radar_top_depth):
        return self.model(rgb, depth, radar, radar_mask, radar_height, radar_planes, radar_top_depth=radar_top_depth,
                          sample=False)["depth"]


def _example(batch=1, seed=0):
    g = torch.Generator().manual_seed(seed)
    top = 0.16 * torch.rand(batch, 1, 120, 160, generator=g)
    return (torch.rand(batch, 3, 240, 320, generator=g), 0.3 + 0.3 * torch.rand(batch, 1, 240, 320, generator=g),
            torch.rand(batch, 1, 120, 160, generator=g), torch.ones(batch, 1, 120, 160), top,
            torch.rand(batch, len(RADAR_PLANES_M), 120, 160, generator=g), 0.6 - top)


def export_onnx(model: torch.nn.Module, path, *, name: str, card: dict | None = None, opset: int = 17) -> dict:
    """Export ``model`` to ``path`` (.onnx) and write its manifest next to it (.json).

    Parameters
    ----------
    model : a network of :mod:`fusegrasp_models.nets`
    path : output ``.onnx`` path
    name : model name stored in the manifest
    card : extra training facts for the manifest (data, schedule, budget, metrics)

    Returns
    -------
    The manifest dict.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    names = list(EXPECTED_INPUTS)
    g = InferenceGraph(model)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(g, _example(), str(path), input_names=names, output_names=[EXPECTED_OUTPUT[0]],
                          dynamic_axes={k: {0: "N"} for k in names + [EXPECTED_OUTPUT[0]]}, opset_version=opset,
                          dynamo=False, do_constant_folding=True)
    import onnx

    graph_inputs = [i.name for i in onnx.load(str(path)).graph.input]
    cfg = model.cfg
    manifest = {
        "format": MANIFEST_FORMAT, "name": name, "onnx": path.name, "sha256": sha256_file(path),
        "bytes": path.stat().st_size, "opset": opset,
        "inputs": [{"name": k, "shape": EXPECTED_INPUTS[k], "dtype": "float32", **INPUT_DOCS[k]} for k in names
                   if k in graph_inputs],
        "outputs": [{"name": EXPECTED_OUTPUT[0], "shape": EXPECTED_OUTPUT[1], "dtype": "float32", "units": "m",
                     "normalisation": f"none (sigmoid head into [{cfg.out_lo_m}, {cfg.out_hi_m}] m)"}],
        "preprocess": "fusegrasp.infer.preprocess.prepare_inputs (+ radar_db_from_complex with the radar full scale)",
        "depth_range_m": [cfg.out_lo_m, cfg.out_hi_m], "net": cfg.to_dict(),
        "parameters": int(sum(p.numel() for p in model.parameters())),
        **({"card": card} if card else {}),
    }
    path.with_suffix(".json").write_text(json.dumps(manifest, indent=1))
    return manifest


def parity(model: torch.nn.Module, onnx_path, *, batch: int = 2, seed: int = 0, inputs=None) -> float:
    """Max |torch − onnxruntime| (m) of the depth on random (or given) inputs, via the host loader."""
    from fusegrasp.infer import load_depth_model

    x = _example(batch, seed) if inputs is None else inputs
    with torch.no_grad():
        ref = InferenceGraph(model)(*x).numpy()[:, 0]
    dm = load_depth_model(onnx_path)
    got = dm.predict(*[t.numpy() for t in x])
    return float(np.abs(ref - got).max())


def _budget(spec: dict) -> str:
    """A run's budget as the card states it: optimiser steps, CPU seconds, or epochs only."""
    if spec.get("budget_steps") is not None:
        return f"{spec['budget_steps']} steps"
    return "epochs only" if spec["budget_s"] is None else f"{spec['budget_s']} CPU-s"


def model_card(name: str, ck: dict, manifest: dict, *, metrics: dict | None, parity_m: float, bench: dict | None,
               chain: list[dict]) -> str:
    """Markdown model card: data, schedule, budget, metrics, size, inference time."""
    lines = [f"# Model card: {name}", "", f"ONNX `{manifest['onnx']}` ({manifest['bytes'] / 1e6:.2f} MB, "
             f"{manifest['parameters']:,} parameters, sha256 `{manifest['sha256'][:16]}…`), inputs "
             + ", ".join(f"`{i['name']}` {i['shape']}" for i in manifest["inputs"]) + ", output `depth_out` "
             "[N, 1, 240, 320] m. Preprocessing: `fusegrasp.infer.prepare_inputs`.", "",
             "## Training (each run of the chain, in order)", "",
             "| run | network | mode | data (views) | schedule | budget | used | steps | epochs | samples |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for c in chain:
        s = c["spec"]
        lines.append(f"| {s['name']} | {s['kind']} {s['net'] or ''} | {s['mode']} | {s['data']} ({c['train_samples']}) | "
                     f"Adam {s['lr']:g}, ×{s['gamma']} every {s['step_epochs']} ep, batch {s['batch']}, ≤ {s['epochs']} ep | "
                     f"{_budget(s)} | {c['cpu_s']:.0f} CPU-s ({c.get('threads', 1)} thread, "
                     f"{c.get('world_size', 1)} process) | {c['step']} | {c['epoch']} | {c['samples']} |")
    last = chain[-1]["spec"]
    sigma = last["loss"].get("depth_sigma_m", 1.0)
    lines += ["", f"Loss: Eq. 12–13, α = {last['loss'].get('alpha', 0.1)}, β = {last['loss'].get('beta', 0.01)}, "
              f"depth error in units of σ = {sigma * 100:g} cm, valid depth [0.3, 0.6] m; "
              + "".join(f"{c['spec']['name']}: transparent pixels ×{c['spec']['loss']['transparent_weight']:g} in L_d; "
                        for c in chain if c["spec"]["loss"].get("transparent_weight", 1.0) != 1.0)
              + f"KL warm-up "
              f"{chain[0]['spec'].get('kl_warmup_steps', 0)} steps from scratch; random flips "
              f"{'on' if last.get('augment') else 'off'}; seed {last['seed']}.", ""]
    if metrics:
        lines += ["## Test metrics (held-out test set, transparent pixels; `fusegrasp.eval.depth_metrics`)", "",
                  "| split | RMSE (m) | MAE (m) | REL | δ1.05 (%) | δ1.10 (%) | δ1.25 (%) |", "|---|---|---|---|---|---|---|"]
        for split, m in metrics.items():
            if split == "height_mae" or not isinstance(m, dict):
                continue
            lines.append(f"| {split} | {m['rmse']:.4f} | {m['mae']:.4f} | {m['rel']:.4f} | {m['d105']:.2f} | "
                         f"{m['d110']:.2f} | {m['d125']:.2f} |")
        lines.append("")
    lines += [f"ONNX vs torch: max |Δdepth| = {parity_m:.2e} m on random inputs (onnxruntime via the host loader)."]
    if bench:
        lines.append(f"Inference (onnxruntime, 1 thread, this 2-core VM): {bench['median_ms']:.1f} ms median per frame, "
                     f"peak RSS {bench['peak_rss_mb']:.0f} MB of the 400 MB host budget.")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    import argparse

    from .train import load_model

    ap = argparse.ArgumentParser(prog="python -m fusegrasp_models.export", description=__doc__.split("\n")[0])
    ap.add_argument("--ckpt", required=True, help="final checkpoint (.pt)")
    ap.add_argument("--out", required=True, help="output .onnx")
    ap.add_argument("--name", required=True)
    ap.add_argument("--results", help="evaluate.py results.json (metrics for the card)")
    ap.add_argument("--model", help="model key in results.json (default: --name)")
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    model, ck = load_model(a.ckpt)
    chain, c = [ck], ck
    while c["spec"]["init"]:
        c = torch.load(Path(a.ckpt).parent / f"{c['spec']['init']}.pt", map_location="cpu", weights_only=False)
        chain.insert(0, c)
    summary = [{k: c[k] for k in ("step", "epoch", "cpu_s", "samples")} | {"run": c["spec"]["name"],
               "budget_s": c["spec"]["budget_s"], "budget_steps": c["spec"].get("budget_steps")} for c in chain]
    man = export_onnx(model, a.out, name=a.name, card={"runs": summary, "seed": ck["spec"]["seed"]})
    err = parity(model, a.out)
    metrics = None
    if a.results:
        res = json.loads(Path(a.results).read_text()).get(a.model or a.name, {})
        metrics = res.get(Path(a.ckpt).parent.name)
    from fusegrasp.infer.bench import bench_model

    bench = bench_model(a.out, threads=1, runs=20)
    Path(a.out).with_suffix(".md").write_text(model_card(a.name, ck, man, metrics=metrics, parity_m=err, bench=bench,
                                                         chain=chain))
    print(f"wrote {a.out} (+ .json manifest, .md card); parity max |Δ| = {err:.2e} m; bench {bench}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
