"""``fusegrasp calibrate-hand-eye``, ``calibrate-radar-mount``, ``calibrate-gripper``: the rig calibrations
a user runs once on a new robot (docs/rig-calibration.md). Each writes its result into a copy of the
configuration (``--write-config``) and a report; nothing moves before every pose or command is checked."""
from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

from ..cliargs import finite_float, input_dir, input_file, output_dir, output_file, positive_float, positive_int

__all__ = ["add_subcommands"]

log = logging.getLogger(__name__)


def _config(path):
    from ..config import default_config, load_config

    return load_config(path) if path else default_config()


def _board(args):
    from .target import Checkerboard

    return Checkerboard(args.cols, args.rows, args.square_mm * 1e-3)


def _write_config(cfg, path) -> None:
    from ..config import dump_config, validate

    validate(cfg)
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    dump_config(cfg, p)
    print(f"wrote {p}")


def _cmd_hand_eye(args) -> int:
    import numpy as np

    from .handeye import (board_pose_on_table, capture_views, check_plan, load_views, mount_matrix, mount_to_config,
                          plan_views, save_views, solve_hand_eye)
    from ..links.camera.intrinsics import Intrinsics

    cfg = _config(args.config)
    board = _board(args)
    # every file given is read before anything moves or is computed
    intr = None
    if args.intrinsics:
        from ..links.camera import load_intrinsics

        try:
            d = load_intrinsics(args.intrinsics)
        except ValueError as exc:
            raise ValueError(f"{args.intrinsics}: {exc}") from None
        intr = d.get("color") or d["depth"]
    truth = None
    if args.truth:
        from ..config.schema import CameraMountConfig

        try:
            t = json.loads(Path(args.truth).read_text())["mount"]
            truth = mount_matrix(CameraMountConfig(tuple(t["position_m"]), tuple(t["rpy_deg"])))
        except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{args.truth}: not a simulated rig's truth.json ({exc})") from None
    if args.views is None and args.capture_to is None:
        raise ValueError("give --views DIR (captured views to solve from) or --capture-to DIR (plan, move, capture)")
    if args.views is None:
        centre = board_pose_on_table(args.board_at)[:3, :3] @ board.centre_m + board_pose_on_table(args.board_at)[:3, 3]
        plans = plan_views(cfg, board_centre_m=centre, distance_m=args.distance, n_views=args.n_views)
        check_plan(plans, cfg, speed_m_s=args.speed)          # before any link is opened
        for i, p in enumerate(plans):
            print(f"view {i:2d}: tool at {np.round(p.xyz_m, 4).tolist()} m, quaternion {np.round(p.quat_wxyz, 4).tolist()}")
        if args.plan_only:
            return 0
        if not (args.arm and args.camera):
            raise ValueError("--capture-to needs --arm INTERFACE:CHANNEL and --camera URL (or --plan-only)")
        from ..links import camera as rs
        from ..links.arm import open_arm

        c = rs.config()
        c.enable_device(args.camera)
        c.enable_stream(rs.stream.color, 640, 480, rs.format.rgb8, 30)
        pipe = rs.pipeline()
        profile = pipe.start(c)
        try:
            dev_intr = profile.intrinsics(rs.stream.color)
            with open_arm(args.arm, config=cfg) as arm:
                views = capture_views(arm, lambda: pipe.wait_for_frames().get_color_frame().get_data(), plans, cfg,
                                      speed_m_s=args.speed, progress=lambda i: print(f"captured view {i}"))
        finally:
            pipe.stop()
        save_views(args.capture_to, views, {"color": dev_intr.to_dict()})
        folder = args.capture_to
    else:
        folder = args.views
    views, intr_d = load_views(folder)
    if intr is None:
        if not isinstance(intr_d, dict) or "color" not in intr_d:
            raise ValueError(f"{folder}/views.json has no colour intrinsics: give --intrinsics FILE")
        intr = Intrinsics.from_dict(intr_d["color"])
    size = (views[0].image.shape[1], views[0].image.shape[0]) if views else (intr.width, intr.height)
    res = solve_hand_eye(views, intr.matrix, np.asarray(intr.coeffs, float), board=board,
                         calibrate_intrinsics=args.calibrate_intrinsics, image_size=size)
    print(res.summary(truth))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report = res.to_dict()
    if truth is not None:
        from .handeye import mount_error

        report["error_vs_truth"] = {m.name: dict(zip(("mm", "deg"), mount_error(m.R_tc, m.t_tc_m, *truth)))
                                    for m in res.methods}
    (out / "handeye.json").write_text(json.dumps(report, indent=1))
    from .figures import save_handeye_residuals

    fig = save_handeye_residuals(res, out / "handeye_residuals.png", truth=truth)
    print(f"wrote {out / 'handeye.json'} and {fig}")
    if args.write_config:
        _write_config(mount_to_config(cfg, res.best.R_tc, res.best.t_tc_m), args.write_config)
    return 0


def _cmd_radar_mount(args) -> int:
    import numpy as np

    from ..radar.calibrate_scan import calibrate_session
    from ..session import open_session
    from ..sync.streams import pose_track_from_session
    from .radar_mount import radar_mount, reflector_from_board

    session = open_session(args.session)
    cfg = _config(args.config) if args.config else session.config
    bg = open_session(args.background) if args.background else None
    if bg is None:
        # measured on the simulated rig: a reflector 5 cm over the table triangulates 1.5-2 cm low without it
        log.warning("no --background: the table's echo under the reflector biases the triangulated height by "
                    "centimetres; record the same raster over the empty table and give it")
    T_wb = None
    if args.hand_eye:
        try:
            T_wb = np.asarray(json.loads(Path(args.hand_eye).read_text())["board_pose_world"], float)
            if T_wb.shape != (4, 4) or not np.all(np.isfinite(T_wb)):
                raise ValueError("the board pose is not a finite 4 x 4 matrix")
        except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{args.hand_eye}: not a hand-eye report with the board's pose ({exc})") from None
    if args.reflector_at is not None:
        p_true = np.asarray(args.reflector_at, float)
    elif T_wb is not None and args.reflector_board_m:
        p_true = reflector_from_board(T_wb, args.reflector_board_m)
    else:
        raise ValueError("give the reflector's position: --reflector-at X Y Z (world, m), or --hand-eye "
                         "handeye.json with --reflector-board-m BX BY BZ (on the printed target)")
    try:
        cal = calibrate_session(session, estimate_delay=not args.no_latency, background=bg)
    except ValueError as exc:
        raise ValueError(f"calibrating {args.session}: {exc}") from None
    arm = pose_track_from_session(session)
    q = arm.quat_wxyz[len(arm.quat_wxyz) // 2]
    m = radar_mount(cfg, cal.params.target_m, p_true, q)
    print(m.summary())
    if args.out:
        p = Path(args.out)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps({"format": "fusegrasp.radar-mount/1", **m.to_dict()}, indent=1))
        print(f"wrote {p}")
    if args.write_config:
        _write_config(m.apply(cfg), args.write_config)
    return 0


def _cmd_gripper(args) -> int:
    from ..links.arm import open_arm
    from .gripper import measure_gripper

    cfg = _config(args.config)
    measured = None
    if args.measured_mm:
        measured = [v * 1e-3 for v in args.measured_mm]
    with open_arm(args.arm, config=cfg) as arm:
        cal = measure_gripper(arm, cfg, n_widths=args.n_widths, gauge_width_m=args.gauge_mm * 1e-3 if args.gauge_mm else None,
                              measured_widths_m=measured, place_gauge=lambda: input(
                                  f"put the {args.gauge_mm} mm gauge block between the open jaws and press Enter: "))
    print(cal.summary())
    p = Path(args.out)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(cal.to_dict(), indent=1))
    print(f"wrote {p}")
    return 0


def add_subcommands(sub) -> None:
    h = sub.add_parser("calibrate-hand-eye", help="find the camera's mount on the flange from views of the printed "
                       "checkerboard (plans and checks the poses, captures, solves, writes [camera])")
    src = h.add_mutually_exclusive_group()    # one of them is required: checked after the files are read
    src.add_argument("--views", type=input_dir, help="folder of captured views (views.json + frames) to solve from")
    src.add_argument("--capture-to", type=output_dir, metavar="DIR",
                     help="plan the poses, check them, move the arm and capture into DIR, then solve")
    h.add_argument("--arm", help="arm bus for --capture-to, INTERFACE:CHANNEL (e.g. socketcan:can0)")
    h.add_argument("--camera", help="camera URL for --capture-to (fusegrasp.links.camera: v4l2://..., sim://)")
    h.add_argument("--plan-only", action="store_true", help="with --capture-to: print the checked plan, move nothing")
    h.add_argument("--config", type=input_file, help="project configuration (limits, the mount to aim with)")
    h.add_argument("--board-at", type=finite_float, nargs=2, default=(0.0, 0.0), metavar=("X", "Y"),
                   help="the board's centre on the table (m, world)")
    h.add_argument("--distance", type=positive_float, default=0.40, help="camera-to-board distance of the plan (m)")
    h.add_argument("--n-views", type=positive_int, default=15, help="views to plan")
    h.add_argument("--speed", type=positive_float, default=0.1, help="arm speed between views (m/s)")
    h.add_argument("--cols", type=positive_int, default=9, help="inner corners along the board")
    h.add_argument("--rows", type=positive_int, default=6, help="inner corners across it")
    h.add_argument("--square-mm", type=positive_float, default=25.0, help="the printed square, measured (mm)")
    h.add_argument("--intrinsics", type=input_file, help="intrinsics file (default: the views' device intrinsics)")
    h.add_argument("--calibrate-intrinsics", action="store_true",
                   help="also calibrate the camera's intrinsics from the same views (cv2.calibrateCamera)")
    h.add_argument("--truth", type=input_file, help="simulated rig: truth.json, to print each method's error")
    h.add_argument("--out", type=output_dir, default="out/hand_eye", help="report folder (handeye.json, residual plot)")
    h.add_argument("--write-config", type=output_file, metavar="OUT.toml", help="write the configuration with [camera] set")
    h.set_defaults(func=_cmd_hand_eye)

    r = sub.add_parser("calibrate-radar-mount", help="find the radar's mount on the flange from the reflector scan "
                       "(with the reflector's measured position); writes [antenna]")
    r.add_argument("session", type=input_file, help="the reflector scan (as for `fusegrasp calibrate`)")
    r.add_argument("--config", type=input_file, help="configuration to correct (default: the session's)")
    r.add_argument("--reflector-at", type=finite_float, nargs=3, metavar=("X", "Y", "Z"),
                   help="the reflector's phase centre in the world (m)")
    r.add_argument("--hand-eye", type=input_file, help="handeye.json: the printed target's pose on the table")
    r.add_argument("--reflector-board-m", type=finite_float, nargs=3, metavar=("BX", "BY", "BZ"),
                   help="the reflector's phase centre on the target (m; board z into the table, so 5 cm up is -0.05)")
    r.add_argument("--background", type=input_file, help="the same raster without the reflector")
    r.add_argument("--no-latency", action="store_true", help="do not estimate the radar-arm offset")
    r.add_argument("--out", type=output_file, help="report JSON")
    r.add_argument("--write-config", type=output_file, metavar="OUT.toml", help="write the configuration with [antenna] moved")
    r.set_defaults(func=_cmd_radar_mount)

    g = sub.add_parser("calibrate-gripper", help="the gripper's width offset (commanded against measured) and force scale")
    g.add_argument("--arm", required=True, help="arm bus, INTERFACE:CHANNEL (the gripper is on it)")
    g.add_argument("--config", type=input_file, help="project configuration (the gripper's limits)")
    g.add_argument("--n-widths", type=positive_int, default=5, help="openings in the width ladder")
    g.add_argument("--measured-mm", type=finite_float, nargs="+", help="calliper readings at the ladder's openings (mm)")
    g.add_argument("--gauge-mm", type=positive_float, help="a gauge block in the jaws: also measure the force scale")
    g.add_argument("--out", type=output_file, default="gripper_calibration.json")
    g.set_defaults(func=_cmd_gripper)
