"""The run's stages alone, on a scan and capture that `scripts/bench_run.py` recorded: `fusegrasp run`'s own
stage call (`fusegrasp.run.cycle.run_stages`), in a quiet process (no link threads, no emulators beside it), the
first pass and the warm ones apart. Prints numbers, asserts nothing.

    python scripts/bench_run.py                          # records out/bench-run (scan-1, capture-1)
    python scripts/bench_run_stages.py [--run out/bench-run] [--cache out/emulated-cache] [--repeat 5]
"""
from __future__ import annotations

import argparse
import statistics
import warnings
from pathlib import Path
from types import SimpleNamespace


def main(argv=None) -> int:
    from fusegrasp.grasp.model import load_grasp_model
    from fusegrasp.infer.capture import capture_from_session
    from fusegrasp.infer.runtime import load_depth_model
    from fusegrasp.models import MODELS_DIR
    from fusegrasp.radar.calibration import load_calibration
    from fusegrasp.run.cycle import run_stages
    from fusegrasp.session import open_session

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default="out/bench-run", help="a run's output folder (scan-1.mcap, capture-1.mcap)")
    ap.add_argument("--cache", default="out/emulated-cache", help="the emulated rig's files (calibration, empty table)")
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args(argv)
    run, cache = Path(a.run), Path(a.cache)
    cal_p, bg_p = next(cache.glob("calibration-*.json"), None), next(cache.glob("empty-*.mcap"), None)
    if not (run / "scan-1.mcap").is_file() or cal_p is None or bg_p is None:
        print(f"no recorded run in {run} or no rig files in {cache}: run scripts/bench_run.py first")
        return 1
    cal, bg = load_calibration(cal_p), open_session(bg_p)
    scan = open_session(run / "scan-1.mcap")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")           # the emulated rig's placeholder camera mount
        cap = capture_from_session(open_session(run / "capture-1.mcap"))
    # the models as the run opens them (without onnxruntime's arena), no material model (the emulated raster)
    plan = SimpleNamespace(calibration=cal, background=bg, material_model=None,
                           depth_model=load_depth_model(MODELS_DIR / "fusegrasp.onnx", arena=False),
                           grasp_model=load_grasp_model(MODELS_DIR / "grasp.onnx", arena=False))
    rows = []
    for _ in range(a.repeat + 1):
        compute = run_stages(plan, scan, cap, scan.config)[3]
        rows.append({**compute, "all": sum(compute.values())})
    print(f"the run's stages on {run / 'scan-1.mcap'} (no material model, as the emulated raster), one process")
    for k in rows[0]:
        warm = [r[k] * 1e3 for r in rows[1:]]
        print(f"  {k:9s} first {rows[0][k] * 1e3:6.0f} ms; warm min {min(warm):6.0f}, median "
              f"{statistics.median(warm):6.0f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
