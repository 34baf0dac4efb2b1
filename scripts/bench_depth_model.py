"""Depth-model inference budget on this CPU through onnxruntime (no torch): ms per 320 × 240 frame and
peak RSS against the host's 400 MB budget, for each shipped model unless models are given
(``fusegrasp.infer.bench``). Prints numbers, asserts nothing.

    .venv/bin/python scripts/bench_depth_model.py [models/onnx/fusegrasp.onnx ...] [--threads 1] [--runs 30]
"""
from pathlib import Path

from fusegrasp.infer.bench import main

if __name__ == "__main__":
    shipped = sorted(str(p) for p in (Path(__file__).resolve().parents[1] / "models" / "onnx").glob("*.onnx"))
    raise SystemExit(main(default_models=shipped))
