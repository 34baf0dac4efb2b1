#!/usr/bin/env python3
"""Benchmark of the material step on the host's runtime: per scene (object finding, features, the ONNX
classifier) and per object (features + classifier), beside the depth model's inference in the same run,
and the process's peak RSS. Reads stored material-set scenes (``fusegrasp_sim.material_set``); prints
numbers, asserts nothing.

    python scripts/bench_material.py --set DIR [--scenes 5] [--repeats 3]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    from tqdm import tqdm

    from fusegrasp.infer import load_depth_model, prepare_inputs, stack_inputs
    from fusegrasp.memory import peak_rss_mb
    from fusegrasp.material import load_material_model
    from fusegrasp.material.objects import feature_vector, find_objects, object_features
    from fusegrasp.material.radar import STACK_HEIGHTS_M, RadarEvidence
    from fusegrasp.models import shipped_model

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", required=True, help="a material set folder (scene*.npz)")
    ap.add_argument("--scenes", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    files = sorted(Path(a.set).glob("scene*.npz"), key=lambda f: int(f.stem[5:]))[: a.scenes]
    if not files:
        raise SystemExit(f"error: {a.set}: no scene*.npz")
    depth_model = load_depth_model(shipped_model("fusegrasp"))
    model = load_material_model(shipped_model("material_radar_rgb"))
    t_depth, t_scene, t_obj, t_onnx, n_obj = [], [], [], [], 0
    for f in tqdm(files, desc="scenes", unit="scene"):
        d = dict(np.load(f))
        ev = RadarEvidence.from_arrays(d)
        x = stack_inputs([prepare_inputs(d["rgb"], d["depth_raw"], **ev.net_inputs)])
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            depth = depth_model.predict_inputs(x)[0]
            t_depth.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            dets = find_objects(depth, d["depth_raw"], d["K"], d["R_wc"], d["position_m"], ev.stack_db)
            rows = []
            for det in dets:
                t1 = time.perf_counter()
                feats = object_features(det, rgb=d["rgb"], depth_raw=d["depth_raw"], depth=depth, K=d["K"],
                                        R_wc=d["R_wc"], position_m=d["position_m"], stack_db=ev.stack_db,
                                        bands_db=ev.bands_db, radar_top_m=ev.net_inputs["radar_height_m"],
                                        heights_m=STACK_HEIGHTS_M)
                rows.append(feature_vector(feats, model.kind))
                t2 = time.perf_counter()
                model.predict(rows[-1][None])
                t_onnx.append(time.perf_counter() - t2)
                t_obj.append(time.perf_counter() - t1)
            if rows:
                model.predict(np.stack(rows))
            t_scene.append(time.perf_counter() - t0)
        n_obj += len(dets)
    ms = lambda v: f"{1e3 * np.median(v):.1f} ms (p90 {1e3 * np.percentile(v, 90):.1f})"
    print(f"{len(files)} scenes, {n_obj} detections, {a.repeats} repeats, one onnxruntime thread")
    print(f"depth model (fusegrasp.onnx) per scene: {ms(t_depth)}")
    print(f"material step per scene (find objects + features + classifier): {ms(t_scene)}")
    print(f"per object: features + classifier {ms(t_obj)}; classifier alone {1e3 * np.median(t_onnx):.3f} ms")
    print(f"peak RSS {peak_rss_mb():.0f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
