"""Depth-model inference budget on this CPU through onnxruntime (no torch): time per 320 × 240
frame and the peak memory of a process that only loads the host runtime and the model, against the
host's 400 MB budget (DESIGN.md §7). Prints numbers, asserts nothing.

    .venv/bin/python scripts/bench_depth_model.py [models/onnx/fusegrasp.onnx ...] [--threads 1] [--runs 30]
"""
from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
from pathlib import Path

CHILD = r"""
import json, resource, sys, time
import numpy as np
from fusegrasp.infer import load_depth_model, prepare_inputs, stack_inputs
path, threads, runs = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
t0 = time.perf_counter(); dm = load_depth_model(path, threads=threads); t_load = time.perf_counter() - t0
rng = np.random.default_rng(0)
x = stack_inputs([prepare_inputs(rng.integers(0, 255, (240, 320, 3), dtype=np.uint8),
                                 rng.uniform(0.4, 0.6, (240, 320)).astype(np.float32),
                                 rng.uniform(0, 1, (120, 160)).astype(np.float32))])
dm.predict_inputs(x)
ts = []
for _ in range(runs):
    t = time.perf_counter(); dm.predict_inputs(x); ts.append(time.perf_counter() - t)
print(json.dumps({"model": path, "threads": threads, "load_s": t_load, "median_ms": 1e3 * float(np.median(ts)),
                  "p90_ms": 1e3 * float(np.percentile(ts, 90)), "rss_before_model_mb": base,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "torch_imported": "torch" in sys.modules}))
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    root = Path(__file__).resolve().parents[1]
    ap.add_argument("models", nargs="*", default=sorted(str(p) for p in (root / "models" / "onnx").glob("*.onnx")))
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--runs", type=int, default=30)
    a = ap.parse_args()
    for m in a.models:
        r = subprocess.run([sys.executable, "-c", CHILD, m, str(a.threads), str(a.runs)], capture_output=True, text=True)
        if r.returncode:
            print(f"{m}: failed\n{r.stderr}", file=sys.stderr)
            return 1
        d = json.loads(r.stdout)
        print(f"{Path(m).name}: {d['median_ms']:.1f} ms median ({d['p90_ms']:.1f} p90) per 320x240 frame, "
              f"{d['threads']} thread(s); peak RSS {d['peak_rss_mb']:.0f} MB (host runtime alone "
              f"{d['rss_before_model_mb']:.0f} MB) of the 400 MB budget; load {d['load_s'] * 1e3:.0f} ms; "
              f"torch imported: {d['torch_imported']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
