"""Grasp inference beside the depth model, in one run (onnxruntime, 1 thread, fresh processes):
the depth model alone, the grasp model alone (its peak RSS against the 150 MB budget of the grasp model),
and the host's perception step (the fused depth model, then the grasp model, in one process).

    .venv/bin/python scripts/bench_grasp_model.py
"""
from __future__ import annotations

import sys

from fusegrasp.grasp.bench import bench_grasp_model
from fusegrasp.infer.bench import bench_model, format_result
from fusegrasp.models import shipped_model


def main() -> int:
    depth, grasp = shipped_model("fusegrasp"), shipped_model("grasp")
    d = bench_model(depth, threads=1, runs=20)
    print(format_result(depth.name, d))
    g = bench_grasp_model(grasp, runs=20)
    print(f"{grasp.name}: {g['median_ms']:.1f} ms median ({g['p90_ms']:.1f} p90) per 320x240 frame + decoding "
          f"{g['decode_median_ms']:.1f} ms; peak RSS {g['peak_rss_mb']:.0f} MB (runtime alone "
          f"{g['rss_before_model_mb']:.0f} MB; budget 150 MB); torch imported: {g['torch_imported']}")
    b = bench_grasp_model(grasp, runs=20, depth_model=depth)
    print(f"both in one process: depth {b['depth_median_ms']:.1f} ms + grasp {b['median_ms']:.1f} ms + decoding "
          f"{b['decode_median_ms']:.1f} ms per frame; peak RSS {b['peak_rss_mb']:.0f} MB of the host's 400 MB")
    return 0 if g["peak_rss_mb"] <= 150 else 1


if __name__ == "__main__":
    sys.exit(main())
