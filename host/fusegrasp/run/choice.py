"""Which grasp to take from one scan's products: the objects found, their materials and forces, and the
grasp network's checked candidates (``fusegrasp run`` and the simulated grasp trials decide the same way).

A candidate is taken when it lies on a found object that is a target, the object has a grip force, the
object has not used its tries, the open jaws keep clear of the neighbours, and it is not a grasp that
already failed on this object. Objects are followed between scans by where they stand (their box
indices change when another object leaves the table), so a retry limit counts tries on the object, not
on an index.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["object_geometry", "neighbour_in_the_way", "choose_grasp", "TriedObjects", "SAME_OBJECT_M",
           "SAME_GRASP_M", "SAME_GRASP_DEG"]

#: two detections in different scans whose centres are this close are the same object
SAME_OBJECT_M = 0.03
#: a candidate this close (position and jaw angle) to a grasp that failed is that grasp again
SAME_GRASP_M = 0.01
SAME_GRASP_DEG = 20.0


def _world_points(depth_m, K, R_wc, position_m, box):
    """World points of the pixels of ``box`` (u0, v0, u1, v1) with depth."""
    u0, v0, u1, v1 = (int(v) for v in box)
    d = np.asarray(depth_m, float)[v0:v1, u0:u1]
    v, u = np.mgrid[v0:v1, u0:u1].astype(float)
    ok = d > 0
    K = np.asarray(K, float)
    x = (u[ok] - K[0, 2]) / K[0, 0] * d[ok]
    y = (v[ok] - K[1, 2]) / K[1, 1] * d[ok]
    pc = np.stack([x, y, d[ok]], -1)
    return pc @ np.asarray(R_wc, float).T + np.asarray(position_m, float)


def object_geometry(obj, depth_m, K, R_wc, position_m) -> dict:
    """Centre, size and footprint radius (world, m) of a found object from the completed depth in its box."""
    pts = _world_points(depth_m, K, R_wc, position_m, obj.bbox)
    pts = pts[pts[:, 2] > 0.01] if (pts[:, 2] > 0.01).sum() >= 10 else pts
    if len(pts) == 0:
        return {"centre_m": [0.0, 0.0, 0.0], "size_m": [0.0, 0.0, 0.0], "radius_m": 0.0, "top_m": 0.0}
    lo, hi = np.percentile(pts[:, :2], 3, axis=0), np.percentile(pts[:, :2], 97, axis=0)
    top = float(np.percentile(pts[:, 2], 97))
    c = (lo + hi) / 2
    return {"centre_m": [float(c[0]), float(c[1]), top / 2], "size_m": [float(hi[0] - lo[0]), float(hi[1] - lo[1]), top],
            "radius_m": float(np.max(hi - lo) / 2), "top_m": top}


def _segment_distance(p, a, b) -> float:
    ab, ap = b - a, p - a
    t = float(np.clip(np.dot(ap, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(a + t * ab - p))


def neighbour_in_the_way(grasp, geoms: list[dict], own: int, clearance_m: float, pad_m: float = 0.01):
    """The index of another object the open jaws of ``grasp`` would come within ``clearance_m`` of (the
    line through both pads, ``pad_m`` past each), or None."""
    yaw = math.radians(grasp.yaw_deg)
    d = np.array([math.cos(yaw), math.sin(yaw)])
    p = np.asarray(grasp.position_m[:2], float)
    half = grasp.opening_m / 2 + pad_m
    a, b = p - half * d, p + half * d
    for j, g in enumerate(geoms):
        if j == own or g["radius_m"] <= 0:
            continue
        if _segment_distance(np.asarray(g["centre_m"][:2]), a, b) < g["radius_m"] + clearance_m:
            return j
    return None


class TriedObjects:
    """The tries made so far, per object as it stood (its centre on the table), and the grasps that failed."""

    def __init__(self):
        self.objects: list[dict] = []          # {"centre_m": [x, y], "tries": n, "failed": [(x, y, yaw_deg)]}

    def _find(self, centre_xy):
        c = np.asarray(centre_xy[:2], float)
        best = None
        for o in self.objects:
            d = float(np.linalg.norm(np.asarray(o["centre_m"]) - c))
            if d < SAME_OBJECT_M and (best is None or d < best[0]):
                best = (d, o)
        return None if best is None else best[1]

    def tries(self, centre_xy) -> int:
        o = self._find(centre_xy)
        return 0 if o is None else o["tries"]

    def failed_before(self, centre_xy, grasp) -> bool:
        o = self._find(centre_xy)
        if o is None:
            return False
        for x, y, yaw in o["failed"]:
            dyaw = abs((grasp.yaw_deg - yaw + 90.0) % 180.0 - 90.0)     # a jaw's angle repeats every 180°
            if math.hypot(grasp.position_m[0] - x, grasp.position_m[1] - y) < SAME_GRASP_M and dyaw < SAME_GRASP_DEG:
                return True
        return False

    def record(self, centre_xy, grasp, succeeded: bool) -> int:
        """Count a try on the object at ``centre_xy``; its tries so far."""
        o = self._find(centre_xy)
        if o is None:
            o = {"centre_m": [float(v) for v in centre_xy[:2]], "tries": 0, "failed": []}
            self.objects.append(o)
        o["tries"] += 1
        if not succeeded:
            o["failed"].append((float(grasp.position_m[0]), float(grasp.position_m[1]), float(grasp.yaw_deg)))
        return o["tries"]


def choose_grasp(res, ok, geoms: list[dict], tried: TriedObjects, *, targets, clearance_m: float,
                 least_force_n: float, max_tries: int, fixed_force_n: float | None = None):
    """(object index, grasp, force) of the best candidate that may be taken (module docstring), or None;
    and every candidate with what was decided about it (``state``: chosen, candidate or refused; ``why``).

    ``res``: the material step's result (``objects`` with ``bbox``, ``material``, ``force``); ``ok``: the
    checked grasps, best first; ``geoms``: :func:`object_geometry` of each object; ``least_force_n``: the
    force for an opaque object configured as a target (it has no material force); ``fixed_force_n``: one
    force for every object instead of the material's (the grasp trials' ablation)."""
    targets = set(targets)
    cands, chosen = [], None
    for g in ok:
        cx, cy = g.rect[0], g.rect[1]
        idx = next((i for i, o in enumerate(res.objects)
                    if o.bbox[0] <= cx < o.bbox[2] and o.bbox[1] <= cy < o.bbox[3]), None)
        c = {"position_m": list(g.position_m), "yaw_rad": math.radians(g.yaw_deg), "opening_m": g.opening_m,
             "quality": g.quality, "object": idx, "state": "refused", "why": "", "rect": list(g.rect)}
        cands.append(c)
        if idx is None:
            c["why"] = "on no object found"
            continue
        o = res.objects[idx]
        if o.material not in targets:
            c["why"] = f"{o.material}: not a target"
            continue
        force = o.force.force_n if fixed_force_n is None else float(fixed_force_n)
        if force is None and o.force.refused:
            c["why"] = "no force holds it"
            continue
        if force is None:
            force = float(least_force_n)
        centre = geoms[idx]["centre_m"]
        if tried.tries(centre) >= max_tries:
            c["why"] = f"tried {max_tries} times"
            continue
        if tried.failed_before(centre, g):
            c["why"] = "this grasp failed before"
            continue
        j = neighbour_in_the_way(g, geoms, idx, clearance_m)
        if j is not None:
            c["why"] = f"the jaws would touch object {j}"
            continue
        if chosen is None:
            c["state"], chosen = "chosen", (idx, g, float(force))
        else:
            c["state"] = "candidate"
    return chosen, cands
