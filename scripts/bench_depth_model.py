"""Depth-model inference budget on this CPU through onnxruntime (no torch): ms per 320 × 240 frame and
peak RSS against the host's 400 MB budget, for each shipped model unless models are given
(``fusegrasp.infer.bench``). Prints numbers, asserts nothing.

    .venv/bin/python scripts/bench_depth_model.py [host/fusegrasp/models/fusegrasp.onnx ...] [--threads 1] [--runs 30]
"""

from fusegrasp.infer.bench import main
from fusegrasp.models import MODELS_DIR

if __name__ == "__main__":
    shipped = sorted(str(p) for p in MODELS_DIR.glob("*.onnx"))
    raise SystemExit(main(default_models=shipped))
