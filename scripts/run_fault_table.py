"""Every fault of the run's fault list injected into `fusegrasp run --emulated`, and what the run did
(docs/run.md, "Faults").

    python scripts/run_fault_table.py [--scene-seed 1] [--cache out/emulated-cache] [--out out/run-faults]

Each row is one run on the emulators (the reduced raster of fusegrasp/config/run_emulated.toml; the
scans are cached, so only the first run simulates them) or, for the files, one run refused before
anything moved. Columns: the fault, the exit code, how the run ended, the attempts' outcomes, the
faults it reported, and whether everything recorded is in its session (every scan's and capture's
radar frames and arm poses, read back with the project's reader).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
SMALL_GRASP = ROOT / "hil_tests" / "fixtures" / "grasp_small" / "grasp.onnx"


#: every class a target (on the reduced raster a class may come out opaque) and two attempts, so each
#: fault meets a grasp; quick moves
BASE = ['targets = ["glass", "plastic", "opaque", "unknown"]', "max_attempts = 2", "max_scans = 3", "speed_m_s = 0.25",
        "camera_timeout_s = 2.0"]


def _config(out: Path, extra: str = "") -> Path:
    from fusegrasp.models import MODELS_DIR

    text = (ROOT / "host" / "fusegrasp" / "config" / "run_emulated.toml").read_text()
    text = "\n".join(ln for ln in text.splitlines() if not ln.startswith(("max_attempts", "max_scans", "targets"))) + "\n"
    lines = BASE + ([extra] if extra else [])
    if not (MODELS_DIR / "grasp.onnx").is_file() and "grasp_model" not in extra:
        lines.append(f'grasp_model = "{SMALL_GRASP}"')
    text = text.replace("[run]\n", "[run]\n" + "".join(l + "\n" for l in lines))
    p = out / f"run-{abs(hash(extra)) % 10**8}.toml"
    p.write_text(text)
    return p


def _kept(folder: Path) -> str:
    """Whether run.mcap holds every frame and pose of the scans and captures written beside it."""
    from fusegrasp.session import open_session

    if not (folder / "run.mcap").is_file():
        return "no session (refused before it was opened)"
    run = open_session(folder / "run.mcap").topics
    frames = poses = 0
    for f in sorted(folder.glob("scan-*.mcap")) + sorted(folder.glob("capture-*.mcap")):
        t = open_session(f).topics
        frames += t.get("/radar/frames", 0)
        poses += t.get("/arm/pose", 0)
    # the run's session also holds the arm's poses between the recordings (its whole path)
    ok = run.get("/radar/frames", 0) == frames and run.get("/arm/pose", 0) >= poses
    return f"{'yes' if ok else 'NO'}: {frames} frames, {poses} poses (of {run.get('/arm/pose', 0)} in the session)"


def main(argv=None) -> int:
    from fusegrasp.run.emulated import FAULTS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene-seed", type=int, default=1)
    ap.add_argument("--cache", default="out/emulated-cache")
    ap.add_argument("--out", default="out/run-faults")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    cases = [("none", "nothing injected", [], "")]
    cases += [(k, v, ["--inject", k], "") for k, v in FAULTS.items()]
    cases += [("missing model", "run.grasp_model names a file that is not there", [], 'grasp_model = "missing.onnx"'),
              ("model of the wrong kind", "run.grasp_model is the depth model",
               [], f'grasp_model = "{ROOT / "host" / "fusegrasp" / "models" / "fusegrasp.onnx"}"'),
              ("calibration of the wrong kind", "run.calibration is a model manifest",
               [], f'calibration = "{ROOT / "host" / "fusegrasp" / "models" / "fusegrasp.json"}"')]
    rows = []
    for name, what, args, extra in tqdm(cases, desc="faults", unit="run"):
        folder = out / name.replace(" ", "_")
        cmd = [sys.executable, "-m", "fusegrasp.cli", "run", "--emulated", "--config", str(_config(out, extra)),
               "--scene-seed", str(a.scene_seed), "--cache", a.cache, "--out", str(folder), "--json",
               str(folder / "summary.json"), "--no-progress", "--no-figures", *args]
        t0 = time.monotonic()
        p = subprocess.run(cmd, capture_output=True, text=True, env=os.environ.copy(), timeout=1800)
        dt = time.monotonic() - t0
        if (folder / "summary.json").is_file() and p.returncode in (0, 1):
            s = json.loads((folder / "summary.json").read_text())
            did = s["ended_by"]
            outcomes = ", ".join(f"{x['outcome']}" for x in s["attempts"]) or "none"
            faults = "; ".join(s["faults"]) or "none"
        else:
            did, outcomes = "refused before anything moved", "none"
            faults = (p.stderr.strip().splitlines() or ["?"])[-1]
        rows.append((name, what, p.returncode, did, outcomes, faults, _kept(folder), dt))
    print("| fault | injected | exit | run ended by | attempts | what the run said | everything recorded kept |")
    print("|---|---|---|---|---|---|---|")
    for name, what, rc, did, outcomes, faults, kept, dt in rows:
        faults = faults.replace("|", "/")
        said = faults if len(faults) <= 300 else faults[:299] + "…"
        print(f"| {name} | {what} | {rc} | {did} | {outcomes} | {said} | {kept} |")
    (out / "faults.json").write_text(json.dumps(rows, indent=1, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
