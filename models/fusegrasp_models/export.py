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

from fusegrasp.infer.runtime import EXPECTED_INPUTS, EXPECTED_OUTPUT, MANIFEST_FORMAT, sha256_file

__all__ = ["InferenceGraph", "export_onnx", "parity", "INPUT_DOCS"]

INPUT_DOCS = {
    "rgb": {"units": "sRGB / 255", "normalisation": "uint8 RGB divided by 255 → [0, 1]"},
    "depth": {"units": "m", "normalisation": "raw sensor depth in metres, 0 = no return"},
    "radar": {"units": "normalised dB", "normalisation": "20·log10(|r|/full_scale), −60…0 dB → 0…1, 0 where invalid"},
    "radar_mask": {"units": "1", "normalisation": "1 = inside the radar field, 0 = outside"},
}


class InferenceGraph(torch.nn.Module):
    """(rgb, depth, radar, radar_mask) → depth (N, 1, 240, 320), eval mode, latent mean."""

    def __init__(self, model: torch.nn.Module):
        super().__init__()
        self.model = model.eval()

    def forward(self, rgb, depth, radar, radar_mask):
        return self.model(rgb, depth, radar, radar_mask, sample=False)["depth"]


def _example(batch=1, seed=0):
    g = torch.Generator().manual_seed(seed)
    return (torch.rand(batch, 3, 240, 320, generator=g), 0.3 + 0.3 * torch.rand(batch, 1, 240, 320, generator=g),
            torch.rand(batch, 1, 120, 160, generator=g), torch.ones(batch, 1, 120, 160))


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
