"""Inference cost of the grasp network through onnxruntime (no torch), in a fresh process so its peak RSS
counts the runtime and that model alone; ``--with-depth`` also loads and runs a depth model in the same
process first (the host's perception step: depth, then grasp).

    python -m fusegrasp.grasp.bench host/fusegrasp/models/grasp.onnx [--with-depth host/fusegrasp/models/fusegrasp.onnx]
"""
from __future__ import annotations

import json
import subprocess
import sys

__all__ = ["bench_grasp_model"]


def _child(path: str, threads: int, runs: int, depth_model: str | None) -> dict:
    import time

    import numpy as np

    from ..memory import peak_rss_mb
    from . import decode_maps, load_grasp_model

    base = peak_rss_mb()
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.45, 0.6, (240, 320)).astype(np.float32)
    rgb = rng.integers(0, 255, (240, 320, 3), dtype=np.uint8)
    out = {}
    if depth_model:
        from ..infer import load_depth_model, prepare_inputs, stack_inputs

        dm = load_depth_model(depth_model, threads=threads)
        x = stack_inputs([prepare_inputs(rgb, depth, rng.uniform(0, 1, (120, 160)).astype(np.float32))])
        dm.predict_inputs(x)
        ts = []
        for _ in range(runs):
            t = time.perf_counter()
            dm.predict_inputs(x)
            ts.append(time.perf_counter() - t)
        out["depth_median_ms"] = 1e3 * float(np.median(ts))
        out["rss_after_depth_mb"] = peak_rss_mb()
    gm = load_grasp_model(path, threads=threads)
    K = np.array([[306.0, 0, 157.0], [0, 305.5, 119.0], [0, 0, 1]])
    gm.predict_one(depth, rgb)
    ts, td = [], []
    for _ in range(runs):
        t = time.perf_counter()
        maps = gm.predict_one(depth, rgb)
        t1 = time.perf_counter()
        decode_maps(maps["quality"], maps["cos2t"], maps["sin2t"], maps["width"], width_scale_px=gm.width_scale_px,
                    depth_m=depth, K=K, k=10)
        ts.append(t1 - t)
        td.append(time.perf_counter() - t1)
    out.update({"model": path, "threads": threads, "median_ms": 1e3 * float(np.median(ts)),
                "p90_ms": 1e3 * float(np.percentile(ts, 90)), "decode_median_ms": 1e3 * float(np.median(td)),
                "rss_before_model_mb": base, "peak_rss_mb": peak_rss_mb(),
                "torch_imported": "torch" in sys.modules})
    return out


def bench_grasp_model(path, *, threads: int = 1, runs: int = 20, depth_model=None) -> dict:
    """Benchmark the grasp model at ``path`` (and ``depth_model`` before it, same process) in a fresh process."""
    cmd = [sys.executable, "-m", "fusegrasp.grasp.bench", "--child", str(path), "--threads", str(threads),
           "--runs", str(runs)] + (["--with-depth", str(depth_model)] if depth_model else [])
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode:
        raise RuntimeError(f"{path}: benchmark failed\n{r.stderr}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m fusegrasp.grasp.bench", description=__doc__.split("\n")[0])
    ap.add_argument("model")
    ap.add_argument("--with-depth")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        print(json.dumps(_child(a.model, a.threads, a.runs, a.with_depth)))
        return 0
    print(json.dumps(bench_grasp_model(a.model, threads=a.threads, runs=a.runs, depth_model=a.with_depth)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
