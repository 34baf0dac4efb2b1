"""Study: the two demo bowls over random placements, diameter error with and without calibration.

Prints the median |diameter error| per bowl and case and writes a CDF plot. It simulates one two-bowl
scan per placement (the raster is a parameter: the default 161 x 88 takes about a minute per scan on
2 cores), so it is a study to run by hand, not a test:

    .venv/bin/python scripts/study_bowl_diameters.py --placements 20 --passes 11 --out out/study
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from fusegrasp.figures import save_cdf, save_image_grid
from fusegrasp.radar.calibrate_scan import calibrate_session
from fusegrasp.radar.imaging import image_session
from fusegrasp.session import open_session
from fusegrasp_tools.measure import ring_diameter_m
from fusegrasp_tools.scenarios import (GLASS_BOWL, PLASTIC_BOWL, Rig, bowls_scene, calibration_scene, empty_scene,
                                       random_bowl_placement)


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
    rng = np.random.default_rng(2026)
    errs = {f"{b}, {c}": [] for c in ("calibrated", "uncalibrated") for b in ("plastic", "glass")}
    for i in tqdm(range(args.placements), desc="placements"):
        p_xy, g_xy = random_bowl_placement(rng, rig.cfg)
        s = open_session(rig.scan(bowls_scene(p_xy, g_xy), out / "bowls.mcap", 200 + i, workers=2))
        imgs = {"calibrated": image_session(s, calibration=cal.params, background=empty).cancelled,
                "uncalibrated": image_session(s, background=empty, latency_s=0.0).cancelled}
        for tag, img in imgs.items():
            for name, xy, spec in (("plastic", p_xy, PLASTIC_BOWL), ("glass", g_xy, GLASS_BOWL)):
                try:
                    dia = ring_diameter_m(img, xy, search_radius_m=spec["radius_m"] + 0.025)
                    errs[f"{name}, {tag}"].append(dia - 2 * spec["radius_m"])
                except ValueError:
                    errs[f"{name}, {tag}"].append(float("nan"))   # not measurable
        if i == 0:
            save_image_grid([imgs["uncalibrated"], imgs["calibrated"]], ["uncalibrated", "calibrated"],
                            out / "bowls_placement0.png", extent_m=(-0.2, 0.2, -0.2, 0.2))
    for k, v in errs.items():
        v = np.asarray(v)
        ok = np.isfinite(v)
        med = np.median(np.abs(v[ok])) * 100 if ok.any() else float("nan")
        print(f"{k:24s} median |error| {med:.2f} cm, mean signed {np.mean(v[ok]) * 100 if ok.any() else float('nan'):+.2f} cm, "
              f"not measurable {int((~ok).sum())}/{len(v)}")
    (out / "bowl_diameters.json").write_text(json.dumps(errs))
    save_cdf({k: np.abs(np.nan_to_num(np.asarray(v), nan=0.1)) * 100 for k, v in errs.items()},
             out / "bowl_diameter_cdf.png", "|diameter error| (cm)", f"{args.placements} random placements")
    print(f"wrote {out / 'bowl_diameter_cdf.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
