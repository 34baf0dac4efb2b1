"""Parallel-jaw grasp labels from the scene's exact geometry, per view (``grasps1.json``, docs/design.md §6).

For the hand of :data:`fusegrasp.grasp.GRIPPER` (0–80 mm stroke, pads 20 mm across, fingertips 10 mm
below the surface they close onto). Every object stands upright, so a grasp's contact surface is the
object's top; per object:

* **across the body** where it fits the stroke with margin: revolved shapes (cups, glasses, vases,
  bottles, solid cylinders, cans) when 2R + 10 mm ≤ 80 mm, R the largest radius over the fingers'
  depth, at :data:`BODY_ANGLES` angles about the axis (any angle holds a round body); boxes, cuboids and
  blocks across each pair of faces whose distance + 10 mm fits, at the centre and a quarter of the
  other side either way;
* **rim pinches** for open vessels too wide for that (bowls, plates, wide cups): one pad inside, one
  outside the wall, closing radially, at :data:`RIM_AZIMUTHS` places around the rim. Each pad keeps
  ``rim_gap_m`` from the wall at the rim; where the wall leans (a bowl flares, a vase narrows) the gap on
  the side it leans into grows so that the wall, down to the fingertips, stays clear of the pad;
* a grasp is dropped where a finger (its pad's footprint, ``neighbour_gap_m`` grown) would meet a
  neighbour whose top is above the fingertips, or the fingertips would come nearer the table than
  ``table_clearance_m``.

Objects no grasp fits (closed boxes wider than the stroke, for one) are listed under ``ungraspable``
with the reason; they count as failures in every metric. Rectangles are in the view's own image
(``image_size``): centre = the grasp centre at the object's top projected, angle and length from the
projected pad faces, width from the projected pad size.
"""
from __future__ import annotations

import math

import numpy as np

from fusegrasp.grasp import GRIPPER, wrap_angle

from ..rgbd.camera import project

__all__ = ["grasp_labels", "BODY_ANGLES", "RIM_AZIMUTHS", "OPEN_VESSELS", "GRASPS_FILE", "scale_labels"]

GRASPS_FILE = "grasps1.json"
BODY_ANGLES = 6
RIM_AZIMUTHS = 8
OPEN_VESSELS = ("cup", "glass", "bowl", "plate", "vase")
_REVOLVED = ("cup", "glass", "bowl", "plate", "vase", "bottle", "cylinder", "can")


def _radius_at(spec, z: float) -> float:
    """Outer radius of a revolved object at height z (linear from the base to the rim)."""
    return spec.bottom_radius_m + (spec.radius_m - spec.bottom_radius_m) * z / spec.height_m


def _pad_boxes(centre, axis, inner_half: float, g=GRIPPER):
    """The two pads' footprints as (centre xy, along unit vector, half-length along, half-width across)."""
    a = np.asarray(axis, float)
    out = []
    for sgn in (-1, 1):
        c = np.asarray(centre, float) + sgn * a * (inner_half + g.pad_thickness_m / 2)
        out.append((c, a, g.pad_thickness_m / 2, g.pad_width_m / 2))
    return out


def _box_circle_distance(box, centre_xy, radius) -> float:
    c, a, hl, hw = box
    d = np.asarray(centre_xy, float) - c
    s, t = float(d @ a), float(d @ np.array([-a[1], a[0]]))
    ds, dt = max(abs(s) - hl, 0.0), max(abs(t) - hw, 0.0)
    return math.hypot(ds, dt) - radius


def _collides(obj, others, boxes, tip_z, g=GRIPPER) -> str | None:
    if tip_z < g.table_clearance_m:
        return f"fingertips {tip_z * 1e3:.0f} mm above the table (< {g.table_clearance_m * 1e3:.0f} mm)"
    for o in others:
        if o.spec.top_m <= tip_z:
            continue
        for b in boxes:
            if _box_circle_distance(b, o.centre_xy_m, o.spec.footprint_radius_m) < g.neighbour_gap_m:
                return f"a finger meets {o.spec.name}"
    return None


def _object_grasps(obj, others, g=GRIPPER):
    """World grasps of one object: (centre xyz, closing axis xy, opening m, kind), and the reasons none fit."""
    s = obj.spec
    top = s.top_m
    c = np.array(obj.centre_xy_m, float)
    tip_z = top - g.finger_depth_m
    grasps, why = [], []

    def add(centre, axis, opening, kind):
        axis = np.asarray(axis, float) / np.linalg.norm(axis)
        reason = _collides(obj, others, _pad_boxes(centre, axis, opening / 2, g), tip_z, g)
        if reason:
            why.append(f"{kind}: {reason}")
        else:
            grasps.append((np.array([centre[0], centre[1], top]), axis, float(opening), kind))

    if s.shape in _REVOLVED:
        r_max = max(_radius_at(s, top), _radius_at(s, max(tip_z, 0.0)))
        opening = 2 * r_max + g.body_margin_m
        if opening <= g.max_opening_m:
            for k in range(BODY_ANGLES):
                a = math.pi * k / BODY_ANGLES
                add(c, (math.cos(a), math.sin(a)), opening, "body")
        else:
            why.append(f"body: {opening * 1e3:.0f} mm > stroke {g.max_opening_m * 1e3:.0f} mm")
            if s.shape in OPEN_VESSELS and s.wall_m:
                lean = (s.radius_m - s.bottom_radius_m) / s.height_m * g.finger_depth_m   # wall moves inward going down (> 0: flares)
                gap_in = g.rim_gap_m + max(lean, 0.0)
                gap_out = g.rim_gap_m + max(-lean, 0.0)
                r_mid = s.radius_m - s.wall_m / 2
                opening = s.wall_m + gap_in + gap_out
                r_centre = r_mid + (gap_out - gap_in) / 2
                inner_face = s.radius_m - s.wall_m - gap_in - g.pad_thickness_m
                if inner_face <= g.pad_width_m / 2:
                    why.append("rim: no room for the inner pad")
                else:
                    for k in range(RIM_AZIMUTHS):
                        a = 2 * math.pi * k / RIM_AZIMUTHS
                        u = np.array([math.cos(a), math.sin(a)])
                        add(c + r_centre * u, u, opening, "rim")
    elif s.size_m is not None:
        lx, ly = s.size_m[0], s.size_m[1]
        ex = np.array([math.cos(obj.yaw_rad), math.sin(obj.yaw_rad)])
        ey = np.array([-ex[1], ex[0]])
        for across, along, axis, other_axis in ((lx, ly, ex, ey), (ly, lx, ey, ex)):
            opening = across + g.body_margin_m
            if opening > g.max_opening_m:
                why.append(f"body: faces {across * 1e3:.0f} mm apart + margin > stroke {g.max_opening_m * 1e3:.0f} mm")
                continue
            for off in (-along / 4, 0.0, along / 4):
                if abs(off) + g.pad_width_m / 2 > along / 2:
                    continue
                add(c + off * other_axis, axis, opening, "body")
    else:
        why.append(f"no grasp model for shape {s.shape!r}")
    return grasps, why


def grasp_labels(scene, intr, pose, g=GRIPPER) -> dict:
    """The view's labels: ``rects`` (cx, cy, angle, length, width in the view's image), ``object_ids`` (the
    object's index in the scene, = its instance id − 1), ``kinds`` (``body``/``rim``), ``contact_z_m``
    (the true surface under both pads, base z), ``opening_m``, ``ungraspable`` ({object_id, name,
    why}), ``image_size`` [W, H] and ``gripper``."""
    rects, ids, kinds, zs, openings, ungraspable = [], [], [], [], [], []
    for k, obj in enumerate(scene.objects):
        others = [o for j, o in enumerate(scene.objects) if j != k]
        grasps, why = _object_grasps(obj, others, g)
        if not grasps:
            ungraspable.append({"object_id": k, "name": obj.spec.name, "why": "; ".join(dict.fromkeys(why))})
        for centre, axis, opening, kind in grasps:
            a3 = np.array([axis[0], axis[1], 0.0])
            ac = np.array([-axis[1], axis[0], 0.0])
            pts = np.array([centre, centre - a3 * opening / 2, centre + a3 * opening / 2,
                            centre - ac * g.pad_width_m / 2, centre + ac * g.pad_width_m / 2])
            px, _ = project(pts, intr, pose)
            e = px[2] - px[1]
            rects.append([float(px[0, 0]), float(px[0, 1]), float(wrap_angle(math.atan2(e[1], e[0]))),
                          float(np.hypot(*e)), float(np.hypot(*(px[4] - px[3])))])
            ids.append(k)
            kinds.append(kind)
            zs.append(float(centre[2]))
            openings.append(opening)
    return {"rects": rects, "object_ids": ids, "kinds": kinds, "contact_z_m": zs, "opening_m": openings,
            "ungraspable": ungraspable, "image_size": [int(intr.width), int(intr.height)], "gripper": g.to_dict()}


def scale_labels(labels: dict, size) -> np.ndarray:
    """The labels' rectangles (N, 5) in an image of ``size`` (W, H) of the same view (the pixel-centre
    convention of the dataset reader: c′ = (c + 0.5)·s − 0.5)."""
    W0, H0 = labels["image_size"]
    sx, sy = size[0] / W0, size[1] / H0
    if abs(sx - sy) > 1e-6:
        raise ValueError(f"labels of a {W0} × {H0} image cannot be scaled to {size[0]} × {size[1]} (another aspect)")
    r = np.asarray(labels["rects"], float).reshape(-1, 5).copy()
    r[:, 0] = (r[:, 0] + 0.5) * sx - 0.5
    r[:, 1] = (r[:, 1] + 0.5) * sy - 0.5
    r[:, 3:] *= sx
    return r


def write_grasp_labels(view_dir, scene, intr, pose) -> dict:
    """Write the view's ``grasps1.json``; returns the labels."""
    import json
    from pathlib import Path

    lab = grasp_labels(scene, intr, pose)
    (Path(view_dir) / GRASPS_FILE).write_text(json.dumps(lab))
    return lab


def add_grasp_labels(root, *, progress: bool = True) -> dict:
    """Write ``grasps1.json`` into every view of a generated set from its ``labels1.json`` (the scene, the
    camera pose and the intrinsics at the stored image size), as ``generate`` now writes it. Returns
    counts: views, rectangles, objects, ungraspable objects."""
    import json
    from pathlib import Path

    from tqdm import tqdm

    from ..rgbd.camera import CameraPose, Intrinsics
    from ..scenes import TabletopScene

    root = Path(root)
    views = sorted(p.parent for p in root.glob("scene*/*/labels1.json"))
    if not views:
        raise ValueError(f"{root}: no view with labels1.json (not a generated set)")
    counts = {"views": 0, "rects": 0, "objects": 0, "ungraspable": 0}
    for v in tqdm(views, desc=f"grasp labels {root.name}", unit="view", disable=not progress):
        lab = json.loads((v / "labels1.json").read_text())
        K = np.asarray(lab["intrinsics"], float)
        from PIL import Image

        with Image.open(v / "rgb1.png") as im:
            w, h = im.size
        intr = Intrinsics(K[0, 0], K[1, 1], K[0, 2], K[1, 2], w, h)
        pose = CameraPose(np.array(lab["camera_pose"]["R_wc"]), np.array(lab["camera_pose"]["position_m"]))
        g = write_grasp_labels(v, TabletopScene.from_dict(lab["scene"]), intr, pose)
        counts["views"] += 1
        counts["rects"] += len(g["rects"])
        counts["objects"] += len(lab["scene"]["objects"])
        counts["ungraspable"] += len(g["ungraspable"])
    return counts


def check_grasp_labels(view_path, view: dict) -> dict | None:
    """Check a view's ``grasps1.json`` against the view (``read_view``'s dict); None where the view has
    none and is not one of ours (a real TransCG folder). Raises :class:`~.io.DatasetError` naming the file
    for a missing file in a generated view, bad JSON, lists of different lengths, a non-finite or
    non-positive rectangle, an angle outside (−π/2, π/2], an object id that is not one of the view's
    objects, an ungraspable object that also has rectangles, or a centre outside the image."""
    import json
    from pathlib import Path

    from .io import DatasetError

    f = Path(view_path) / GRASPS_FILE
    objects = view.get("labels", {}).get("objects")
    if not f.is_file():
        if objects is not None:
            raise DatasetError(f"{f}: missing (run `fusegrasp dataset add-grasps` on the set)")
        return None
    try:
        g = json.loads(f.read_text())
    except ValueError as exc:
        raise DatasetError(f"{f}: not JSON ({exc})") from None
    keys = ("rects", "object_ids", "kinds", "contact_z_m", "opening_m")
    if not isinstance(g, dict) or any(not isinstance(g.get(k), list) for k in keys + ("ungraspable",)):
        raise DatasetError(f"{f}: needs the lists {', '.join(keys + ('ungraspable',))}")
    n = len(g["rects"])
    if any(len(g[k]) != n for k in keys):
        raise DatasetError(f"{f}: lists of different lengths {[len(g[k]) for k in keys]}")
    try:
        W, H = (int(v) for v in g["image_size"])
        r = np.asarray(g["rects"], float).reshape(n, 5)
    except (KeyError, TypeError, ValueError):
        raise DatasetError(f"{f}: image_size [W, H] and rects of five numbers each required") from None
    if n and not (np.all(np.isfinite(r)) and np.all(r[:, 3:] > 0)):
        raise DatasetError(f"{f}: a rectangle that is not finite or has no positive length and width")
    if n and not np.all((r[:, 2] > -np.pi / 2 - 1e-9) & (r[:, 2] <= np.pi / 2 + 1e-9)):
        raise DatasetError(f"{f}: an angle outside (−π/2, π/2]")
    if n and not np.all((r[:, 0] >= -0.5) & (r[:, 0] <= W - 0.5) & (r[:, 1] >= -0.5) & (r[:, 1] <= H - 0.5)):
        raise DatasetError(f"{f}: a rectangle centre outside the {W} × {H} image")
    n_obj = len(objects) if objects is not None else None
    ids = set(int(i) for i in g["object_ids"])
    bad = [i for i in ids if n_obj is not None and not 0 <= i < n_obj]
    if bad:
        raise DatasetError(f"{f}: object ids {bad} are not objects of the view ({n_obj})")
    un = {int(u.get("object_id", -1)) for u in g["ungraspable"] if isinstance(u, dict)}
    if un & ids:
        raise DatasetError(f"{f}: objects {sorted(un & ids)} are listed ungraspable but have rectangles")
    if n_obj is not None and ids | un != set(range(n_obj)):
        raise DatasetError(f"{f}: objects {sorted(set(range(n_obj)) - ids - un)} have neither grasps nor a reason")
    return {"views": 1, "rects": n, "objects": n_obj or 0, "ungraspable": len(un)}
