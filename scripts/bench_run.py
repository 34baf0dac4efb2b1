"""The whole cycle on the emulators: the host process's peak RSS and where it goes, the compute from
the end of the scan to the first grasp command with its split per stage, the scan time and the cycle.

    python scripts/bench_run.py [--scene-seed 1] [--full] [--cache out/emulated-cache] [--set KEY=VALUE ...]

One `fusegrasp run --emulated` (the emulators run in their own process, so the peak RSS is the run's
alone, what the robot's laptop would hold). Default the reduced raster of
fusegrasp/config/run_emulated.toml; --full the project's 161 × 11 raster (its first scan is simulated
for minutes, then cached). Prints numbers, asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SMALL_GRASP = ROOT / "hil_tests" / "fixtures" / "grasp_small" / "grasp.onnx"


def main(argv=None) -> int:
    from fusegrasp.models import MODELS_DIR

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene-seed", type=int, default=1)
    ap.add_argument("--full", action="store_true", help="the full 161 x 11 raster")
    ap.add_argument("--cache", default="out/emulated-cache")
    ap.add_argument("--out", default="out/bench-run")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a [run] setting for this run, in TOML (e.g. warm_up=false, rma_phase_cache_mb=128)")
    a = ap.parse_args(argv)
    text = (ROOT / "host" / "fusegrasp" / "config" / "run_emulated.toml").read_text()
    if a.full:
        text = text.split("[run]")[1]
        text = "[run]" + text
    # every class a target (on the reduced raster a class may come out opaque), so the cycle grasps
    text = "\n".join(ln for ln in text.splitlines() if not ln.startswith(("max_attempts", "max_scans", "targets"))) + "\n"
    text = text.replace("[run]\n", '[run]\ntargets = ["glass", "plastic", "opaque", "unknown"]\nmax_attempts = 2\nmax_scans = 3\n')
    for kv in a.set:
        key = kv.split("=", 1)[0].strip()
        text = "\n".join(ln for ln in text.splitlines() if ln.split("=", 1)[0].strip() != key) + "\n"
        text = text.replace("[run]\n", f"[run]\n{kv}\n")
    if not (MODELS_DIR / "grasp.onnx").is_file():
        text = text.replace("[run]\n", f'[run]\ngrasp_model = "{SMALL_GRASP}"\n')
    cfg = Path(tempfile.mkdtemp(prefix="bench-run-")) / "run.toml"
    cfg.write_text(text)
    out = Path(a.out)
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "fusegrasp.cli", "run", "--emulated", "--config", str(cfg),
                        "--scene-seed", str(a.scene_seed), "--cache", a.cache, "--out", str(out), "--json",
                        str(out / "summary.json")], text=True)
    wall = time.monotonic() - t0
    if p.returncode not in (0, 1) or not (out / "summary.json").is_file():
        print(f"the run failed (exit {p.returncode})", file=sys.stderr)
        return 1
    s = json.loads((out / "summary.json").read_text())
    raster = "161 x 11 (full)" if a.full else "41 x 2 (reduced)"
    print(f"\nfusegrasp run --emulated, scene seed {a.scene_seed}, raster {raster}"
          + (f", with {', '.join(a.set)}" if a.set else ""))
    print(f"peak RSS of the run's process: {s['peak_rss_mb']:.0f} MB (budget 400, goal 250)")
    print("resident memory at the milestones: " + ", ".join(f"{k} {v:.0f} MB" for k, v in s["memory_mb"].items()))
    c = s["compute_s"]
    if s["first_grasp_compute_s"] is not None:
        print(f"end of scan to the first grasp command: {s['first_grasp_compute_s'] * 1e3:.0f} ms (goal 300); "
              + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in c.items()))
    else:
        print("no grasp command was sent; stages of the first scan: "
              + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in s["scans"][0]["compute_s"].items()))
    print(f"scan: {s['scan_s']:.1f} s ({s['scans'][0]['frames']} frames); cycle: {s['cycle_s']:.1f} s for "
          f"{len(s['attempts'])} attempt(s), {len(s['scans'])} scan(s); with the emulators' start {wall:.1f} s")
    print(json.dumps({k: s[k] for k in ("objects_found", "peak_rss_mb", "scan_s", "compute_s", "first_grasp_compute_s",
                                        "cycle_s", "memory_mb")}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
