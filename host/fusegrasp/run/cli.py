"""``fusegrasp run``: the host app end to end, on the robot or on the emulators (docs/run.md)."""
from __future__ import annotations

import json
import logging
import signal
import sys
from pathlib import Path

from ..cliargs import input_file, nonnegative_int, output_dir, output_file

__all__ = ["add_subcommand"]

log = logging.getLogger("fusegrasp.run")


def _sigterm(*_a):
    raise KeyboardInterrupt


def _dry_run(plan, rc) -> int:
    from ..links.arm import raster_waypoints

    r = rc.run
    print(f"dry run: configuration {rc.source} checked, nothing opened or moved")
    print(f"  devices: radar {r.radar or '-'}, arm {r.arm or '-'}, camera {r.camera or '-'}")
    print(f"  rig: calibration {rc.path(r.calibration)}, empty table {rc.path(r.background)}, gripper "
          f"{rc.path(r.gripper_calibration) if r.gripper_calibration else 'commands as they are (no calibration)'}")
    print(f"  models: depth {plan.depth_model.path}, material {plan.material_model.path if plan.material_model is not None else 'none (objects unclassified)'}, grasp {plan.grasp_model.path}")
    print(f"  poses: observation {list(r.observation_m)} m, drop {list(r.drop_m)} m (zone {r.drop_radius_m} m), "
          f"approach {r.approach_m} m, lift {r.lift_m} m, {r.speed_m_s} m/s")
    print(f"  raster: {len(raster_waypoints(rc.config))} waypoints, every one inside the workspace")
    print(f"  targets: {', '.join(r.targets)}; at most {r.max_attempts} attempts ({r.max_tries} an object) and "
          f"{r.max_scans} scans; an arm fault during an attempt: {r.arm_fault}")
    return 0


def _cmd_run(args) -> int:
    from .config import load_run_config
    from .cycle import check_run, limit_arenas, open_devices, run_cycle

    limit_arenas()

    from .config import with_devices

    rc = load_run_config(args.config) if args.config else load_run_config(None)
    models = {k: str(Path(v).resolve()) for k, v in (("depth_model", args.depth_model),
                                                    ("material_model", args.material_model),
                                                    ("grasp_model", args.grasp_model)) if v}
    rc = with_devices(rc, **models)
    out = Path(args.out)
    signal.signal(signal.SIGTERM, _sigterm)
    # Ctrl-C is the operator's stop, also when the shell that started us ignores SIGINT (a background job
    # without job control inherits SIG_IGN, and Python then installs no handler of its own)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    rig = None
    if args.emulated:
        from .emulated import EmulatedRig

        rig = EmulatedRig(rc, args.config, table=args.table, seed=args.scene_seed, cache=args.cache, faults=args.inject or ())
    elif args.inject:
        raise ValueError("--inject acts on the emulated devices: give --emulated")
    elif args.scene_seed is not None:
        raise ValueError("--scene-seed builds the emulated table's scene: give --emulated")
    if args.dry_run and rig is None:
        return _dry_run(check_run(rc), rc)
    summary = None
    try:
        if rig is not None:
            rig.__enter__()
            rc = rig.rc
        plan = check_run(rc)                    # before any link is opened or anything moves
        if args.dry_run:
            return _dry_run(plan, rc)
        dev = open_devices(rc)
        try:
            summary = run_cycle(plan, dev, out, progress=not args.no_progress, hooks=rig.hooks() if rig is not None else None,
                                figures=not args.no_figures, live_port=args.live)
        except KeyboardInterrupt:
            print(f"stopped: the arm was halted; the session {out / 'run.mcap'} is closed and readable", file=sys.stderr)
            return 130
        finally:
            dev.close()
    finally:
        if rig is not None:
            rig.__exit__(None, None, None)
    print(summary.text())
    print(f"wrote {out / 'run.mcap'}")
    if args.json:
        p = Path(args.json)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(summary.to_json(), indent=1))
        print(f"wrote {p}")
    return 0 if summary.ended_by in ("done", "max_attempts", "max_scans", "no_grasp") else 1


def add_subcommand(sub) -> None:
    from ..plugins import table_names

    r = sub.add_parser("run", help="the whole cycle: image the table, pick the transparent objects, place them at "
                                   "the drop pose (on the robot, or --emulated)")
    r.add_argument("--config", type=input_file, help="run TOML: the project's sections and [run] (devices by URL, "
                                                     "rig files, models, poses, limits); default the built-in defaults")
    r.add_argument("--out", type=output_dir, default="out/run", help="folder for run.mcap, the scans and figures")
    r.add_argument("--dry-run", action="store_true", help="check everything and print the plan; open and move nothing")
    r.add_argument("--emulated", action="store_true",
                   help="start the emulators (fgdevice radar, simulated arm and gripper, the emulated table's "
                        "camera) and run on them")
    names = table_names()
    r.add_argument("--table", default="physics" if "physics" in names else "tabletop",
                   help="emulated table (from the simulator package: " + (", ".join(names) or "none installed") + ")")
    r.add_argument("--scene-seed", type=nonnegative_int, help="--emulated: the generator's scene of this seed "
                                                               "(default the table's own default scene)")
    r.add_argument("--cache", type=output_dir, default="out/emulated-cache",
                   help="--emulated: folder for the simulated scans and the emulated rig's files")
    r.add_argument("--inject", action="append", metavar="FAULT",
                   help="--emulated: inject a fault (radar_dropout, lost_frames, arm_reject, arm_fault, slip, "
                        "camera_timeout); repeatable")
    r.add_argument("--depth-model", type=input_file, help="ONNX depth model instead of [run] depth_model")
    r.add_argument("--material-model", type=input_file, help="ONNX material model instead of [run] material_model")
    r.add_argument("--grasp-model", type=input_file, help="ONNX grasp model instead of [run] grasp_model")
    r.add_argument("--json", type=output_file, metavar="FILE", help="write the summary as JSON (docs/design.md §6)")
    r.add_argument("--no-progress", action="store_true", help="no progress bars")
    r.add_argument("--no-figures", action="store_true", help="no scan-N.png figures")
    r.add_argument("--live", type=nonnegative_int, metavar="PORT",
                   help="also serve the session's channels live to Foxglove on ws://127.0.0.1:PORT (0: any free port)")
    r.set_defaults(func=_cmd_run)
