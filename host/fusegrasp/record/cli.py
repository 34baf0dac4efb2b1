"""``fusegrasp record``: a session from the radar, arm and camera links."""
from __future__ import annotations

import signal
import sys
import threading
from pathlib import Path

from ..cliargs import input_file, output_file, positive_float, positive_int

__all__ = ["add_subcommand"]


def _cmd_record(args) -> int:
    from ..cliargs import error_message
    from ..config import default_config, load_config, read_cfg
    from ..links.errors import LinkError
    from ..links.radar import open_radar

    from . import record

    cfg = load_config(args.config) if args.config else default_config()
    lines = None
    if args.cfg:
        cfg = read_cfg(args.cfg, base=cfg).config            # refuses a file that is not a TI .cfg
        lines = Path(args.cfg).read_text().splitlines()
    if args.scan and not args.arm:
        raise SystemExit("record --scan drives the arm through the raster: give --arm INTERFACE:CHANNEL")
    if args.scan:
        from ..links.arm import check_raster

        check_raster(cfg)                                    # before any link is opened
    radar = arm = cam = intr = None
    try:
        radar = open_radar(args.radar) if args.radar else None
        if args.arm:
            from ..links.arm import open_arm

            arm = open_arm(args.arm, config=cfg, raw_log=args.can_log)
        if args.camera:
            from ..links import camera as rs

            c = rs.config()
            c.enable_device(args.camera)
            cam = rs.pipeline()
            cam.start(c)
            intr = {k: (v.to_dict() if hasattr(v, "to_dict") else v) for k, v in cam.b.intr.items()}
        stop = threading.Event()
        signal.signal(signal.SIGTERM, lambda *a: stop.set())
        try:
            st = record(args.out, cfg, radar=radar, cfg_lines=lines, arm=arm, camera=cam, camera_intrinsics=intr,
                        frames=args.frames, duration_s=args.seconds, stop=stop, stall_timeout_s=args.stall_timeout,
                        scan=args.scan)
        except LinkError as exc:      # raised by record() after it closed the file: what came before is kept
            n = radar.stats.frames if radar is not None else 0
            print(f"error: recording ended: {error_message(exc)}; the {n} radar frames before it are kept in "
                  f"{args.out}", file=sys.stderr)
            return 1
    except KeyboardInterrupt:
        return 130
    finally:
        for x in (radar, arm):
            if x is not None:
                x.close()
        if cam is not None:
            cam.stop()
    print(st.summary())
    print(f"wrote {args.out}")
    return 0 if st.ended_by != "error" else 1


def add_subcommand(sub) -> None:
    r = sub.add_parser("record", help="record a session from the radar, arm and camera links")
    r.add_argument("--radar", help="CLI_URL,DATA_URL (pyserial URLs or device paths) or 'auto'")
    r.add_argument("--cfg", type=input_file, help="TI .cfg to send (default: the configuration's lines)")
    r.add_argument("--config", type=input_file, help="project TOML configuration")
    r.add_argument("--arm", help="INTERFACE:CHANNEL of the arm's CAN bus (socketcan:can0, udp_multicast:239.74.163.2)")
    r.add_argument("--can-log", action="store_true", help="also store every raw CAN frame (/arm/can)")
    r.add_argument("--camera", help="camera URL: v4l2:///dev/videoN?color=...&intrinsics=..., replay://..., sim://")
    r.add_argument("--frames", type=positive_int, help="stop after this many radar frames")
    r.add_argument("--seconds", type=positive_float, help="stop after this long")
    r.add_argument("--stall-timeout", type=positive_float, default=2.0, help="end when the radar sends nothing this long (s)")
    r.add_argument("--scan", action="store_true",
                   help="drive the arm through the configured raster (every waypoint checked against the workspace "
                        "before anything moves) and end when it is done")
    r.add_argument("--out", type=output_file, default="out/record/session.mcap")
    r.set_defaults(func=_cmd_record)
