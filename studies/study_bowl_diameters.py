"""Study: the two demo bowls over random placements, diameter error with and without calibration.

`make test` runs 20 placements on a 7-pass raster (tools/tests/test_imaging_scan.py); this script runs
any number on any raster (the default 161 x 88 takes roughly 20-60 s per scan on 2 cores) and prints
the medians and writes a CDF plot:

    .venv/bin/python studies/study_bowl_diameters.py --placements 20 --passes 11 --out out/study
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from fusegrasp.figures import save_cdf
from fusegrasp.radar.calibrate_scan import calibrate_session
from fusegrasp.session import open_session
from fusegrasp_sim.scenarios import Rig, calibration_scene, empty_scene
from fusegrasp_sim.studies import bowl_diameter_errors, median_abs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--placements", type=int, default=20)
    ap.add_argument("--nx", type=int, default=161)
    ap.add_argument("--passes", type=int, default=11)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--out", default="out/study")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    base = Rig.make(args.seed)
    rig = Rig(base.cfg.replace(scan={"nx": args.nx, "passes": args.passes}), base.errors)
    cal = calibrate_session(open_session(base.scan(calibration_scene(table=False), out / "cal.mcap", 1, workers=2)))
    print(cal.summary())
    empty = open_session(rig.scan(empty_scene(), out / "empty.mcap", 100, workers=2))
    errs = bowl_diameter_errors(rig, cal.params, empty, args.placements, np.random.default_rng(2026), out,
                                example_png=out / "bowls_placement0.png",
                                progress=lambda r: tqdm(r, desc="placements"))
    for k, v in errs.items():
        v = np.asarray(v)
        ok = np.isfinite(v)
        print(f"{k:24s} median |error| {median_abs(v) * 100:.2f} cm, mean signed "
              f"{np.mean(v[ok]) * 100 if ok.any() else float('nan'):+.2f} cm, not measurable {int((~ok).sum())}/{len(v)}")
    (out / "bowl_diameters.json").write_text(json.dumps(errs))
    save_cdf({k: np.nan_to_num(np.abs(np.asarray(v)), nan=0.1) * 100 for k, v in errs.items()},
             out / "bowl_diameter_cdf.png", "|diameter error| (cm)", f"{args.placements} random placements")
    print(f"wrote {out / 'bowl_diameter_cdf.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
