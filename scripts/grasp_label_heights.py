"""The 3-D metric's height test on the grasp labels themselves: the share of labels whose pads' surfaces,
read from a view's true and raw depth, lie within 1 cm of the label's contact height, by kind and
transparency (the true depth should pass every label; the raw depth shows what the sensor misses).

    .venv/bin/python scripts/grasp_label_heights.py datasets/grasptrain [--split train] [--every 10]
"""
from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path

import numpy as np

from fusegrasp.grasp import height_map, pad_heights
from fusegrasp_sim.dataset import read_view, scan_dataset
from fusegrasp_sim.dataset.grasps import GRASPS_FILE, scale_labels


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("root")
    ap.add_argument("--split", default="train")
    ap.add_argument("--every", type=int, default=10)
    a = ap.parse_args(argv)
    views, intr, _ = scan_dataset(a.root, a.split)
    res = collections.defaultdict(list)
    for v in views[:: a.every]:
        s = read_view(v, intr)
        g = json.loads((Path(v) / GRASPS_FILE).read_text())
        lab, K = s["labels"], s["intrinsics"].matrix
        for key in ("depth_gt", "depth"):
            hm = height_map(s[key], K, lab["camera_pose"]["R_wc"], lab["camera_pose"]["position_m"])
            for r, z, kind, oid in zip(scale_labels(g, (320, 240)), g["contact_z_m"], g["kinds"], g["object_ids"]):
                h = pad_heights(r, hm)
                res[(key, kind, bool(lab["objects"][oid]["transparent"]))].append(max(abs(h[0] - z), abs(h[1] - z)) <= 0.01)
    for (key, kind, tr), ok in sorted(res.items()):
        print(f"{key:9s} {kind:4s} {'transparent' if tr else 'opaque':11s} {100 * np.mean(ok):5.1f} % of {len(ok)} labels")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
