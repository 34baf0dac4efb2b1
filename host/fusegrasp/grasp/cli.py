"""``fusegrasp grasp``: grasps for a capture, in the arm's base frame, checked against the limits.

Either from a scan and capture (``fusegrasp grasp SCAN --capture CAP --calibration cal.json --background
EMPTY``: the depth completed as ``fusegrasp depth`` does it, with the shipped fused model by default) or
from the folder ``fusegrasp depth`` wrote (``--from-depth OUT``: ``depth_m.npy`` and ``inputs.npz`` with
the colour, the intrinsics and the camera pose). Prints the top-k grasps; ``--json`` writes them as
docs/design.md §6 says; ``--out`` gets ``grasp.png`` (quality map, rectangles on the colour image and on
the depth). Nothing is sent to the arm.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..cliargs import input_dir, input_file, output_dir, output_file, positive_int

__all__ = ["add_subcommand", "grasps_for"]


def grasps_for(depth_m, rgb, K, R_wc, position_m, model, cfg, *, top_k: int = 5, candidates: int = 20):
    """(checked grasps best first, refused [(rect, quality, reason)], maps) for one image."""
    from ..links.arm import WorkspaceError
    from . import decode_maps, height_map, plan_grasp

    maps = model.predict_one(depth_m, rgb)
    cands = decode_maps(maps["quality"], maps["cos2t"], maps["sin2t"], maps["width"],
                        width_scale_px=model.width_scale_px, depth_m=depth_m, K=K, k=candidates,
                        pad_width_m=model.pad_width_m)
    heights = height_map(depth_m, K, R_wc, position_m)
    ok, refused = [], []
    for i, c in enumerate(cands):
        try:
            ok.append(plan_grasp(c.rect, c.quality, depth_m, K, R_wc, position_m, cfg, heights=heights,
                                 label=f"candidate {i + 1}"))
        except (WorkspaceError, ValueError) as exc:
            refused.append((c.rect, c.quality, str(exc)))
        if len(ok) == top_k:
            break
    return ok, refused, maps


def _from_depth_folder(folder: Path):
    from ..grasp.model import check_depth_m

    dpath, ipath = folder / "depth_m.npy", folder / "inputs.npz"
    for p in (dpath, ipath):
        if not p.is_file():
            raise ValueError(f"{p}: missing (--from-depth takes the folder `fusegrasp depth` writes)")
    try:
        depth = np.load(dpath)
        with np.load(ipath) as z:
            K, R, pos, rgb = z["K"], z["R_wc"], z["position_m"], z["rgb"]
    except (ValueError, KeyError, OSError) as exc:
        raise ValueError(f"{folder}: unreadable depth_m.npy / inputs.npz ({exc})") from None
    depth = check_depth_m(depth, str(dpath))
    rgb = np.asarray(rgb)
    if rgb.shape != (3, 240, 320):
        raise ValueError(f"{ipath}: rgb of shape {rgb.shape}, expected (3, 240, 320)")
    rgb8 = np.clip(np.round(rgb.transpose(1, 2, 0) * 255), 0, 255).astype(np.uint8)
    return depth, rgb8, K, R, pos, str(folder)


def _cmd_grasp(args) -> int:
    from ..config import default_config, load_config
    from ..infer.runtime import load_named
    from ..models import shipped_model
    from . import load_grasp_model
    from .figure import save_grasp_overlay

    # every input given is read (and refused, naming it) before the mode is chosen
    cfg = load_config(args.config) if args.config else default_config()
    gm = load_named(args.grasp_model or shipped_model("grasp"), load_grasp_model, "grasp model")
    folder = _from_depth_folder(Path(args.from_depth)) if args.from_depth else None
    dm = cap = bg = cal = scan = None
    if args.depth_model or args.session:
        from ..infer import load_depth_model

        dm = load_named(args.depth_model or shipped_model("fusegrasp"), load_depth_model, "depth model")
    if args.capture or args.background or args.session:
        from ..session import open_session

        cap = open_session(args.capture) if args.capture else None
        bg = open_session(args.background) if args.background else None
    if args.calibration:
        from ..radar.calibration import load_calibration

        cal = load_calibration(args.calibration)
    if args.session:
        scan = open_session(args.session)
    if (scan is None) == (folder is None):
        raise ValueError("give a scan session (with --capture, --calibration, --background) or --from-depth DIR, "
                         "one of the two")
    if folder is not None:
        depth, rgb, K, R, pos, what = folder
    else:
        from ..infer.complete import complete_session

        c = complete_session(scan, cal, dm, capture_session=cap, index=args.frame, background=bg)
        depth, rgb, K, R, pos = c.depth_m, c.capture.rgb, c.capture.K, c.capture.R_wc, c.capture.position_m
        what = f"{Path(args.capture or args.session).name} frame {c.capture.frame_number}"
    ok, refused, maps = grasps_for(depth, rgb, K, R, pos, gm, cfg, top_k=args.top_k)
    for rect, q, why in refused:
        print(f"refused (q {q:.2f}): {why}")
    if not ok:
        raise ValueError(f"{what}: no grasp within the configuration's limits"
                         + (f" (best refused: {refused[0][2]})" if refused else " (the network proposed none)"))
    for i, g in enumerate(ok):
        x, y, z = g.position_m
        print(f"{i + 1}. quality {g.quality:.2f}: TCP ({x:.4f}, {y:.4f}, {z:.4f}) m, yaw {g.yaw_deg:.1f}°, opening "
              f"{g.opening_m * 1e3:.1f} mm; pads on surfaces at {g.pad_heights_m[0] * 1e3:.0f} / "
              f"{g.pad_heights_m[1] * 1e3:.0f} mm")
    if args.json:
        p = Path(args.json)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps({"grasps": [g.to_json() for g in ok]}, indent=1))
        print(f"wrote {p}")
    if args.out:
        fig = save_grasp_overlay(rgb, depth, maps["quality"], [g.rect for g in ok], Path(args.out) / "grasp.png",
                                 title=f"{what}: {len(ok)} grasp(s), {Path(gm.path).name}")
        print(f"wrote {fig}")
    return 0


def add_subcommand(sub) -> None:
    g = sub.add_parser("grasp", help="grasps for a capture in the arm's base frame (ONNX grasp network), checked "
                                     "against the workspace and gripper limits")
    g.add_argument("session", type=input_file, nargs="?", help="scan session (radar frames and arm poses)")
    g.add_argument("--capture", type=input_file, help="session holding the camera capture (default: the scan session)")
    g.add_argument("--frame", type=int, default=-1, help="colour frame index in the capture (default: the last)")
    g.add_argument("--calibration", type=input_file, help="calibration JSON with the radar full scale")
    g.add_argument("--background", type=input_file, help="session of the empty table, same raster")
    g.add_argument("--from-depth", type=input_dir, metavar="DIR",
                   help="instead of a session: the folder `fusegrasp depth` wrote (depth_m.npy, inputs.npz)")
    g.add_argument("--depth-model", type=input_file, help="ONNX depth model (default: the shipped fusegrasp.onnx)")
    g.add_argument("--grasp-model", type=input_file, help="ONNX grasp model (default: the shipped grasp.onnx)")
    g.add_argument("--config", type=input_file, help="project TOML configuration (workspace and gripper limits)")
    g.add_argument("--top-k", type=positive_int, default=5, help="grasps to print (default 5)")
    g.add_argument("--json", type=output_file, metavar="FILE", help="write the grasps as JSON (docs/design.md §6)")
    g.add_argument("--out", type=output_dir, help="folder for the overlay grasp.png")
    g.set_defaults(func=_cmd_grasp)
