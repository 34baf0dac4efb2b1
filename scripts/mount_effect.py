#!/usr/bin/env python3
"""Depth and grasps with the rig's calibrated mounts against the true ones, on the simulated rig.

The rig has a camera on a hand-drilled bracket (``fusegrasp_sim.rig.TRUE_MOUNT``) and a radar board a few
millimetres off its drawing (``RADAR_OFFSET_M``). The two calibrations are run as a user runs them:

1. ``fusegrasp calibrate-hand-eye`` on the rendered target views (with the device's intrinsics, and with
   the intrinsics calibrated from the same views);
2. ``fusegrasp calibrate-radar-mount`` on a full simulated reflector scan recorded with the default
   ``[antenna]``.

Then each held-out scene (dark lighting, a full simulated scan with the true radar position, a capture
rendered from the true camera pose with the camera's true intrinsics) is recorded once per rig
description and run through the host's depth completion and grasp model:

* ``true``: the configuration holds the true mounts and the capture the true intrinsics;
* ``calibrated``: the mounts and intrinsics the calibrations measured;
* ``calibrated, device intrinsics``: the hand-eye solved with the device's intrinsics, which the capture
  also carries;
* ``uncalibrated``: the configuration's placeholders (no hand-eye, the drawing's antenna positions).

Printed per description: the transparent pixels' depth RMSE (against the truth rendered from the true
pose) and the per-object grasp metrics (rectangle, 3-D: docs/grasp.md), mean ± std over the scenes,
and each description's paired difference from ``true``.

    python scripts/mount_effect.py --out out/mount_effect [--seeds 0 1 2] [--objects 3]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

FG = [sys.executable, "-m", "fusegrasp.cli"]
RADAR_OFFSET_M = (0.004, -0.003, 0.006)      # the board's true place against the drawing, in the tool frame
REFLECTOR_M = (0.0, 0.0, 0.05)               # the calibration reflector, measured on the table
TOOL_YAW = Rotation.from_euler("z", 10, degrees=True)
CAMERA_AT_M = np.array([0.01, 0.0, 0.6])     # the observation pose: the camera 0.6 m over the table
VARIANTS = ("true", "calibrated", "calibrated, device intrinsics", "uncalibrated")


def _fg(*args) -> str:
    p = subprocess.run(FG + [str(a) for a in args], capture_output=True, text=True)
    if p.returncode:
        raise SystemExit(f"error: fusegrasp {' '.join(map(str, args[:2]))}: {p.stderr.strip()}")
    return p.stdout


def _shift_antenna(cfg, d):
    shift = lambda pts: tuple(tuple(float(a + b) for a, b in zip(p, d)) for p in pts)   # noqa: E731
    return cfg.replace(antenna={"tx_m": shift(cfg.antenna.tx_m), "rx_m": shift(cfg.antenna.rx_m)})


def calibrate_rig(out: Path, cfg0, cfg_true) -> dict:
    """Run both calibrations; the rig descriptions (config, capture intrinsics) they give."""
    from fusegrasp.config.schema import CameraMountConfig
    from fusegrasp_sim.sim import HardwareErrors, PointTarget, Scene, Table, simulate_scan, write_session

    views = out / "rig_views"
    _fg_rig = subprocess.run([sys.executable, "-m", "fusegrasp_sim.rig", "--out", str(views)],
                             capture_output=True, text=True)
    if _fg_rig.returncode:
        raise SystemExit(f"error: fusegrasp_sim.rig: {_fg_rig.stderr.strip()}")
    truth = json.loads((views / "truth.json").read_text())
    he = {}
    for tag, extra in (("calibrated", ["--calibrate-intrinsics"]), ("calibrated, device intrinsics", [])):
        d = out / ("hand_eye_intrinsics" if extra else "hand_eye_device")
        _fg("calibrate-hand-eye", "--views", views, "--truth", views / "truth.json", "--out", d, *extra)
        he[tag] = json.loads((d / "handeye.json").read_text())
    # the reflector scan: the radar where it truly is, the session written with the drawing's [antenna]
    refl = out / "reflector.mcap"
    if not refl.exists():
        t0 = time.time()
        sc = Scene(points=(PointTarget.from_rcs(REFLECTOR_M, 0.05),), table=Table())
        res = simulate_scan(cfg_true, sc, errors=HardwareErrors(), rng=np.random.default_rng(7), workers=2)
        write_session(replace(res, cfg=cfg0), refl)
        # the same raster over the empty table: without it the table's echo pulls the height fit ≈ 2 cm down
        res = simulate_scan(cfg_true, Scene(table=Table()), errors=HardwareErrors(), rng=np.random.default_rng(8),
                            workers=2)
        write_session(replace(res, cfg=cfg0), out / "reflector_empty.mcap")
        print(f"reflector scans simulated in {time.time() - t0:.0f} s")
    _fg("calibrate-radar-mount", refl, "--reflector-at", *REFLECTOR_M, "--background", out / "reflector_empty.mcap",
        "--out", out / "radar_mount.json")
    delta = np.asarray(json.loads((out / "radar_mount.json").read_text())["correction_m"], float)
    cfg_radar = _shift_antenna(cfg0, delta)
    dev = truth["device_intrinsics"]
    rigs = {"true": (cfg_true, truth["intrinsics"]), "uncalibrated": (cfg0, dev)}
    for tag, r in he.items():
        mount = CameraMountConfig(position_m=tuple(r["mount"]["position_m"]), rpy_deg=tuple(r["mount"]["rpy_deg"]))
        K = np.asarray(r["K"], float)
        intr = dict(dev, fx=K[0, 0], fy=K[1, 1], ppx=K[0, 2], ppy=K[1, 2]) if tag == "calibrated" else dev
        rigs[tag] = (cfg_radar.replace(camera=mount), intr)
    errs = {tag: r["error_vs_truth"] for tag, r in he.items()}
    return {"rigs": {k: rigs[k] for k in VARIANTS}, "truth": truth, "hand_eye_error": errs,
            "radar_correction_m": delta.tolist(), "radar_error_mm": ((delta - RADAR_OFFSET_M) * 1e3).tolist()}


def scene_results(out: Path, seed: int, n_objects: int, rigs: dict, truth_intr, models: dict, cal: Path,
                  empty_res) -> list[dict]:
    """Every rig description's depth error and per-object grasp outcomes on one held-out scene."""
    from fusegrasp.eval import depth_metrics
    from fusegrasp.grasp import decode_maps, grasp_3d_correct, height_map, object_grasps, pad_heights
    from fusegrasp.infer import camera_pose
    from fusegrasp.infer.complete import complete_session
    from fusegrasp.radar.calibration import load_calibration
    from fusegrasp.infer.preprocess import IMAGE_SIZE
    from fusegrasp.session import open_session
    from fusegrasp_sim.dataset.grasps import grasp_labels, scale_labels
    from fusegrasp_sim.rgbd.camera import CameraPose
    from fusegrasp_sim.rgbd.depth_sensor import raw_depth
    from fusegrasp_sim.rgbd.render import expose, render_view
    from fusegrasp_sim.rig_files import write_capture
    from fusegrasp_sim.scenes import LIGHTING, background_texture, random_scene
    from fusegrasp_sim.sim import HardwareErrors, simulate_scan, write_session

    rng = np.random.default_rng(1000 + seed)
    scene = random_scene(rng, split="test", n_objects=n_objects, lighting="dark")
    cfg_true, _ = rigs["true"]
    d = out / f"scene{seed}"
    d.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    res = simulate_scan(cfg_true, scene.to_radar_scene(table=True), errors=HardwareErrors(),
                        rng=np.random.default_rng(3 + seed), workers=2)
    print(f"scene {seed}: scan simulated in {time.time() - t0:.0f} s ({', '.join(o.spec.name for o in scene.objects)})")
    # the true camera pose at the observation pose; the tool put where the true mount makes it so
    q = TOOL_YAW.as_quat()[[3, 0, 1, 2]]
    mount = cfg_true.camera
    tool_pos = CAMERA_AT_M - TOOL_YAW.apply(mount.position_m)
    R_wc, cam_pos = camera_pose(tool_pos, q, mount)
    pose = CameraPose(R_wc, cam_pos)
    tex = background_texture(scene.background, np.random.default_rng(scene.texture_seed), size_m=scene.table_size_m[0])
    view = render_view(scene, truth_intr, pose, texture=tex)
    rgb, _ = expose(view.radiance, LIGHTING["dark"], rng, fx_px=truth_intr.fx)
    raw = raw_depth(view, LIGHTING["dark"], rng, rgb=rgb)
    gt = render_view(scene, truth_intr.scaled(*IMAGE_SIZE), pose, texture=tex)
    gt_d = np.nan_to_num(gt.depth_gt_m).astype(np.float32)
    labels = grasp_labels(scene, truth_intr, pose)
    rects = scale_labels(labels, IMAGE_SIZE)
    ids, zs = np.asarray(labels["object_ids"], int), np.asarray(labels["contact_z_m"], float)
    rows = []
    for tag, (cfg, intr_rec) in rigs.items():
        name = tag.replace(", ", "_").replace(" ", "_")
        scan_p, empty_p, cap_p = d / f"scan_{name}.mcap", d / f"empty_{name}.mcap", d / f"capture_{name}.mcap"
        write_session(replace(res, cfg=cfg), scan_p)
        write_session(replace(empty_res, cfg=cfg), empty_p)
        write_capture(cap_p, cfg, intr_rec, rgb, raw, tool_pos, q)
        scan, empty, cap = open_session(scan_p), open_session(empty_p), open_session(cap_p)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")       # the placeholder mount's warning: that rig is meant so
            comp = complete_session(scan, load_calibration(cal), models["depth"], capture_session=cap,
                                    background=empty)
        depth = comp.depth_m
        m = depth_metrics(depth, gt_d, gt.transparent)
        c = comp.capture
        heights = height_map(depth, c.K, c.R_wc, c.position_m)
        gm = models["grasp"]
        maps = gm.predict_one(depth, c.rgb)
        cands = decode_maps(maps["quality"], maps["cos2t"], maps["sin2t"], maps["width"],
                            width_scale_px=gm.width_scale_px, depth_m=depth, K=c.K, k=30,
                            pad_width_m=gm.pad_width_m)
        # the height half of the 3-D metric on its own, for every label: the surface the host reads under
        # both pads from this depth and this camera pose, within 1 cm of the true contact height
        lab_ok = np.array([max(abs(h - z) for h in pad_heights(r, heights)) <= 0.01 for r, z in zip(rects, zs)])
        objs = []
        for k, o in enumerate(scene.objects):
            if int((gt.instance == k).sum()) < 20:
                continue
            mine = ids == k
            on = object_grasps(cands, gt.instance, k)
            ok_r = ok_3 = False
            if mine.any() and on:
                ok_r, ok_3 = grasp_3d_correct(on[0].rect, list(rects[mine]), list(zs[mine]), heights)
            objs.append({"object": o.spec.name, "transparent": bool(o.spec.transparent), "rect": bool(ok_r),
                         "3d": bool(ok_3), "label_heights_ok": lab_ok[mine].tolist()})
        pose_err_mm = float(np.linalg.norm(c.position_m - cam_pos) * 1e3)
        rows.append({"seed": seed, "rig": tag, "rmse_cm": float(m["rmse"] * 100), "camera_pose_error_mm": pose_err_mm,
                     "objects": objs})
        for f in (scan_p, empty_p, cap_p):
            f.unlink()
    return rows


def summarise(rows: list[dict]) -> dict:
    out = {}
    seeds = sorted({r["seed"] for r in rows})
    by = {(r["seed"], r["rig"]): r for r in rows}
    for tag in VARIANTS:
        rm = np.array([by[s, tag]["rmse_cm"] for s in seeds])
        base = np.array([by[s, "true"]["rmse_cm"] for s in seeds])
        tr = lambda s, key: [o[key] for o in by[s, tag]["objects"] if o["transparent"]]   # noqa: E731
        rect = np.array([np.mean(tr(s, "rect")) * 100 for s in seeds])
        g3 = np.array([np.mean(tr(s, "3d")) * 100 for s in seeds])
        g3b = np.array([np.mean([o["3d"] for o in by[s, "true"]["objects"] if o["transparent"]]) * 100 for s in seeds])
        lh = lambda s, t: [v for o in by[s, t]["objects"] if o["transparent"] for v in o["label_heights_ok"]]   # noqa: E731
        hh = np.array([np.mean(lh(s, tag)) * 100 for s in seeds])
        hb = np.array([np.mean(lh(s, "true")) * 100 for s in seeds])
        out[tag] = {"label_heights_pct": [float(hh.mean()), float(hh.std())],
                    "label_heights_diff_pct": [float((hh - hb).mean()), float((hh - hb).std())],
                    "labels": int(sum(len(lh(s, tag)) for s in seeds)),
                    "rmse_cm": [float(rm.mean()), float(rm.std())], "rmse_diff_cm": [float((rm - base).mean()),
                                                                                        float((rm - base).std())],
                    "rect_pct": [float(rect.mean()), float(rect.std())], "grasp3d_pct": [float(g3.mean()), float(g3.std())],
                    "grasp3d_diff_pct": [float((g3 - g3b).mean()), float((g3 - g3b).std())],
                    "camera_pose_error_mm": float(np.mean([by[s, tag]["camera_pose_error_mm"] for s in seeds])),
                    "objects": int(sum(len(tr(s, "rect")) for s in seeds))}
    return out


def table_md(summary: dict, n: int) -> str:
    lines = [f"| rig description | camera position error (mm) | transparent RMSE (cm) | Δ RMSE vs true (cm) | "
             f"labels' pad heights within 1 cm (%) | Δ vs true (points) | grasp net: rect / 3-D (%) |",
             "|---|---|---|---|---|---|---|"]
    for tag, s in summary.items():
        f = lambda v, p=2: f"{v[0]:.{p}f} ± {v[1]:.{p}f}"   # noqa: E731
        lines.append(f"| {tag} | {s['camera_pose_error_mm']:.2f} | {f(s['rmse_cm'])} | {f(s['rmse_diff_cm'])} | "
                     f"{f(s['label_heights_pct'], 1)} | {f(s['label_heights_diff_pct'], 1)} | "
                     f"{s['rect_pct'][0]:.0f} / {s['grasp3d_pct'][0]:.0f} |")
    lines.append(f"\nmean ± std over {n} held-out scenes (dark lighting); "
                 f"{summary['true']['objects']} transparent objects and their {summary['true']['labels']} grasp labels in all")
    return "\n".join(lines)


def main(argv=None) -> int:
    from tqdm import tqdm

    from fusegrasp.config import default_config
    from fusegrasp.grasp import load_grasp_model
    from fusegrasp.infer import load_depth_model
    from fusegrasp.models import shipped_model
    from fusegrasp_sim.rgbd.camera import Intrinsics
    from fusegrasp_sim.rig import TRUE_MOUNT
    from fusegrasp_sim.rig_files import ideal_calibration
    from fusegrasp_sim.sim import HardwareErrors, Scene, simulate_scan

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("out/mount_effect"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--objects", type=int, default=3, help="objects per scene")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    cfg0 = default_config()
    cfg_true = _shift_antenna(cfg0, RADAR_OFFSET_M).replace(camera=TRUE_MOUNT)
    rig = calibrate_rig(a.out, cfg0, cfg_true)
    for tag, e in rig["hand_eye_error"].items():
        print(f"hand-eye ({tag}): " + ", ".join(f"{m} {v['mm']:.2f} mm {v['deg']:.3f}°" for m, v in e.items()))
    print(f"radar mount correction {np.round(np.asarray(rig['radar_correction_m']) * 1e3, 3).tolist()} mm "
          f"(truth {[v * 1e3 for v in RADAR_OFFSET_M]}; error {np.round(rig['radar_error_mm'], 3).tolist()} mm)")
    ti = rig["truth"]["intrinsics"]
    truth_intr = Intrinsics(ti["fx"], ti["fy"], ti["ppx"], ti["ppy"], ti["width"], ti["height"])
    cal = a.out / "cal.json"
    cal.write_text(json.dumps(ideal_calibration(cfg0, latency_s=HardwareErrors().clocks.radar_arm_latency_s).to_dict()))
    models = {"depth": load_depth_model(shipped_model("fusegrasp")), "grasp": load_grasp_model(shipped_model("grasp"))}
    t0 = time.time()
    empty = simulate_scan(cfg_true, Scene(), errors=HardwareErrors(), rng=np.random.default_rng(2), workers=2)
    print(f"empty table scan simulated in {time.time() - t0:.0f} s")
    rows = []
    for s in tqdm(a.seeds, desc="scenes", unit="scene"):
        rows += scene_results(a.out, s, a.objects, rig["rigs"], truth_intr, models, cal, empty)
        (a.out / "rows.json").write_text(json.dumps(rows, indent=1))
    summary = summarise(rows)
    md = table_md(summary, len(a.seeds))
    (a.out / "summary.json").write_text(json.dumps({"summary": summary, "hand_eye_error": rig["hand_eye_error"],
                                                     "radar_error_mm": rig["radar_error_mm"]}, indent=1))
    (a.out / "table.md").write_text(md + "\n")
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
