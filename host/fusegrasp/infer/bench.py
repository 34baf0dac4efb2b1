"""Inference cost of a depth model on this CPU through onnxruntime (no torch): time per 320 × 240 frame
and the peak memory of a process that loads only the host runtime and the model, against the host's
400 MB budget (docs/design.md §7).

Each model is measured in a fresh Python process (``python -m fusegrasp.infer.bench --child ...``), so
that its peak RSS counts the runtime and that model alone. :func:`bench_model` returns the numbers;
``scripts/bench_depth_model.py`` prints them and ``fusegrasp_models.export`` writes them into the
model card.
"""
from __future__ import annotations

import json
import subprocess
import sys

__all__ = ["bench_model", "format_result", "main"]


def _child(path: str, threads: int, runs: int) -> dict:
    """Measure in this process (the child): load time, median and p90 ms per frame, peak RSS."""
    import time

    import numpy as np

    from ..memory import peak_rss_mb
    from . import load_depth_model, prepare_inputs, stack_inputs

    base = peak_rss_mb()
    t0 = time.perf_counter()
    dm = load_depth_model(path, threads=threads)
    t_load = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    x = stack_inputs([prepare_inputs(rng.integers(0, 255, (240, 320, 3), dtype=np.uint8),
                                     rng.uniform(0.4, 0.6, (240, 320)).astype(np.float32),
                                     rng.uniform(0, 1, (120, 160)).astype(np.float32))])
    dm.predict_inputs(x)                     # the first call allocates; it is not timed
    ts = []
    for _ in range(runs):
        t = time.perf_counter()
        dm.predict_inputs(x)
        ts.append(time.perf_counter() - t)
    return {"model": path, "threads": threads, "load_s": t_load, "median_ms": 1e3 * float(np.median(ts)),
            "p90_ms": 1e3 * float(np.percentile(ts, 90)), "rss_before_model_mb": base,
            "peak_rss_mb": peak_rss_mb(),
            "torch_imported": "torch" in sys.modules}


def bench_model(path, *, threads: int = 1, runs: int = 30) -> dict:
    """Benchmark the ONNX model at ``path`` in a fresh process.

    Returns
    -------
    dict with ``median_ms``, ``p90_ms`` (per frame), ``load_s``, ``peak_rss_mb``, ``rss_before_model_mb``
    (the runtime alone), ``threads`` and ``torch_imported`` (False for the host runtime).

    Raises
    ------
    RuntimeError
        The child process failed (its stderr is in the message).
    """
    r = subprocess.run([sys.executable, "-m", "fusegrasp.infer.bench", "--child", str(path), "--threads", str(threads),
                        "--runs", str(runs)], capture_output=True, text=True)
    if r.returncode:
        raise RuntimeError(f"{path}: benchmark failed\n{r.stderr}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def format_result(name: str, d: dict) -> str:
    """One line: the numbers :func:`bench_model` returned for the model ``name``."""
    return (f"{name}: {d['median_ms']:.1f} ms median ({d['p90_ms']:.1f} p90) per 320x240 frame, "
            f"{d['threads']} thread(s); peak RSS {d['peak_rss_mb']:.0f} MB (host runtime alone "
            f"{d['rss_before_model_mb']:.0f} MB) of the 400 MB budget; load {d['load_s'] * 1e3:.0f} ms; "
            f"torch imported: {d['torch_imported']}")


def main(argv=None, default_models=()) -> int:
    """CLI: benchmark each model given (``default_models`` when none is) and print one line each."""
    import argparse
    from pathlib import Path

    ap = argparse.ArgumentParser(prog="python -m fusegrasp.infer.bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("models", nargs="*", default=list(default_models),
                    help="ONNX files (each with its manifest beside it)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if not a.models:
        ap.error("no model given")
    if a.child:
        print(json.dumps(_child(a.models[0], a.threads, a.runs)))
        return 0
    for m in a.models:
        try:
            d = bench_model(m, threads=a.threads, runs=a.runs)
        except RuntimeError as e:
            print(e, file=sys.stderr)
            return 1
        print(format_result(Path(m).name, d))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
