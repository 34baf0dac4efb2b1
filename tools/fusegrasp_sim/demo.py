"""``make demo``: simulate a scan of a 12 cm plastic bowl and a 10 cm glass bowl on the table and write
its raw, calibrated and background-cancelled radar images; then complete the depth of a simulated
test scene with the shipped depth models (:mod:`fusegrasp_sim.depth_demo`).

Three sessions are simulated with one rig (same channel errors, arm noise and clocks): the calibration
reflector, the empty table and the bowls. The host pipeline then calibrates from the first (with the
second as background), and images the bowls raw, calibrated, and calibrated with the empty table
subtracted — the same commands a user runs on recorded sessions (`fusegrasp calibrate`, `fusegrasp
image`).
"""
from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import numpy as np

from fusegrasp.config import derive, write_cfg
from fusegrasp.figures import save_image_grid, save_radar_image
from fusegrasp.radar.calibrate_scan import calibrate_session
from fusegrasp.radar.imaging import image_session
from fusegrasp.radar.metrics import image_entropy
from fusegrasp.session import open_session

from .dataset.generate import SETS
from .scenarios import GLASS_BOWL, PLASTIC_BOWL, Rig, bowls_scene, calibration_scene, empty_scene
from .measure import ring_diameter_m

log = logging.getLogger("fusegrasp.demo")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/demo")
    ap.add_argument("--seed", type=int, default=7, help="rig seed (channel errors)")
    ap.add_argument("--depth-scene", type=int, default=1, help="test scene whose depth the shipped models complete")
    ap.add_argument("--no-depth", action="store_true", help="radar imaging only (no depth completion)")
    args = ap.parse_args(argv)
    n_test = SETS["test"].count
    if not 1 <= args.depth_scene <= n_test:
        ap.error(f"--depth-scene {args.depth_scene}: the test set's scenes are 1 … {n_test}")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", datefmt="%H:%M:%S")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rig = Rig.make(args.seed)
    d = derive(rig.cfg)
    write_cfg(rig.cfg, out / "radar.cfg")
    plastic_xy, glass_xy = (-0.075, -0.01), (0.065, 0.01)
    sessions = {}
    for name, scene, seed in (("calibration", calibration_scene(), 1), ("empty", empty_scene(), 2),
                              ("bowls", bowls_scene(plastic_xy, glass_xy), 3)):
        t = time.time()
        log.info("simulating %s scan: %d x %d positions, %d frames ...", name, rig.cfg.scan.nx, d.ny,
                 rig.cfg.scan.nx * rig.cfg.scan.passes)
        sessions[name] = rig.scan(scene, out / f"{name}.mcap", seed, workers=2)
        log.info("  wrote %s (%.1f s)", sessions[name], time.time() - t)

    t = time.time()
    cal = calibrate_session(open_session(sessions["calibration"]), background=open_session(sessions["empty"]))
    (out / "calibration.json").write_text(json.dumps(cal.params.to_dict(), indent=1))
    log.info("calibration (%.1f s):\n%s", time.time() - t, cal.summary())
    (out / "comp.cfg").write_text(cal.params.comp_line(rig.cfg.chirp.tx_order) + "\n")

    t = time.time()
    imgs = image_session(open_session(sessions["bowls"]), calibration=cal.params,
                         background=open_session(sessions["empty"]))
    log.info("imaging: raw, calibrated, background-cancelled (%.1f s)", time.time() - t)
    extent = (-0.25, 0.25, -0.25, 0.25)
    results = {"latency_ms": cal.latency.latency_s * 1e3 if cal.latency else None,
               "true_latency_ms": rig.errors.clocks.radar_arm_latency_s * 1e3}
    for name in ("raw", "calibrated", "cancelled"):
        img = getattr(imgs, name)
        np.save(out / f"bowls_{name}.npy", img.image)
        save_radar_image(img, out / f"bowls_{name}.png", title=f"bowls: {name}", extent_m=extent)
        row = {"entropy": image_entropy(img.image)}
        for label, xy, spec in (("plastic", plastic_xy, PLASTIC_BOWL), ("glass", glass_xy, GLASS_BOWL)):
            try:
                dia = ring_diameter_m(img, xy, search_radius_m=spec["radius_m"] + 0.025)
                row[f"{label}_diameter_cm"] = dia * 100
                row[f"{label}_error_cm"] = (dia - 2 * spec["radius_m"]) * 100
            except ValueError as exc:
                row[f"{label}_diameter_cm"] = None
                log.info("  %s: %s bowl diameter not measurable: %s", name, label, exc)
        results[name] = row
        log.info("  %-10s entropy %.2f  plastic %s cm  glass %s cm", name, row["entropy"],
                 _fmt(row.get("plastic_diameter_cm")), _fmt(row.get("glass_diameter_cm")))
    save_image_grid([imgs.raw, imgs.calibrated, imgs.cancelled], ["raw", "calibrated", "calibrated − empty table"],
                    out / "bowls_pipeline.png", extent_m=extent,
                    suptitle="12 cm PP bowl (left) and 10 cm glass bowl (right), z0 = 0.40 m")
    log.info("wrote %s", out / "bowls_pipeline.png")
    if not args.no_depth:
        from .depth_demo import run as depth_demo

        results["depth"] = depth_demo(out, scene=args.depth_scene)
    (out / "results.json").write_text(json.dumps(results, indent=1))
    return 0


def _fmt(v):
    return "-" if v is None else f"{v:.1f}"


if __name__ == "__main__":
    raise SystemExit(main())
