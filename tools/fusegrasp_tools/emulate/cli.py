"""``fusegrasp emulate`` and ``fusegrasp record`` (hooked into fusegrasp.cli by add_subcommands)."""
from __future__ import annotations

import json
import signal
import sys
import threading
import time
from pathlib import Path

from fusegrasp.cliargs import input_file, nonnegative_int, output_file, positive_float, positive_int

__all__ = ["add_subcommands", "parse_faults"]


def parse_faults(spec: str | None):
    """``latency=0.005,jitter=0.001,drop_bytes=100:37,corrupt_header=50:2,duplicate=80,stall=120:1.5,
    clock_jump=200:1000000,disappear=300:2,garbage=60:100,drop_frames=70`` (frame:value pairs)."""
    from .tap import Faults

    f = Faults()
    if not spec:
        return f
    for item in spec.split(","):
        k, _, v = item.partition("=")
        k = k.strip()
        if k in ("latency", "jitter"):
            setattr(f, f"{k}_s", float(v))
        elif k == "seed":
            f.seed = int(v)
        elif k in ("duplicate", "drop_frames"):
            getattr(f, k).add(int(v))
        elif k in ("drop_bytes", "corrupt_header", "corrupt_payload", "garbage", "clock_jump"):
            a, b = v.split(":")
            getattr(f, k)[int(a)] = int(b)
        elif k in ("stall", "disappear"):
            a, b = v.split(":")
            getattr(f, k)[int(a)] = float(b)
        else:
            raise ValueError(f"unknown fault {k!r} in {spec!r}")
    return f


def _cmd_emulate(args) -> int:
    from ..sim.cli import scan_config
    from .emulator import Emulator, arm_bus, plan_from_session, simulate_for_emulation

    arm_bus(args.arm_interface, args.arm_channel, args.arm_allow_network)    # refused before the long simulation
    if args.session:
        plan = plan_from_session(args.session, mode="replay" if args.replay else "adc")
    else:
        from fusegrasp_tools import scenarios

        scene = {"bowls": scenarios.bowls_scene, "point": scenarios.calibration_scene,
                 "empty": scenarios.empty_scene}[args.scene]()
        plan = simulate_for_emulation(scan_config(args), scene, seed=args.seed)
    emu = Emulator(plan, faults=parse_faults(args.faults), replay=args.replay, arm_interface=args.arm_interface,
                   arm_channel=args.arm_channel, arm_allow_network=args.arm_allow_network, realtime=not args.fast,
                   loop=args.loop)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *a: stop.set())
    with emu:
        print(json.dumps({"radar": emu.radar_url, "cli": emu.radar_urls[0], "data": emu.radar_urls[1],
                          "arm": emu.arm_url, "frames": plan.meta.get("frames")}), flush=True)
        try:
            while not stop.wait(0.5):
                if args.seconds and time.monotonic() - emu.data_tap._uart_end > args.seconds:
                    pass
        except KeyboardInterrupt:
            pass
    return 0


def _cmd_record(args) -> int:
    from fusegrasp.cli import error_message
    from fusegrasp.config import default_config, load_config, read_cfg
    from fusegrasp.links.errors import LinkError
    from fusegrasp.links.radar import open_radar

    from ..record import record

    cfg = load_config(args.config) if args.config else default_config()
    lines = None
    if args.cfg:
        cfg = read_cfg(args.cfg, base=cfg).config            # refuses a file that is not a TI .cfg
        lines = Path(args.cfg).read_text().splitlines()
    if args.scan and not args.arm:
        raise SystemExit("record --scan drives the arm through the raster: give --arm INTERFACE:CHANNEL")
    if args.scan:
        from fusegrasp.links.arm import check_raster

        check_raster(cfg)                                    # before any link is opened
    radar = arm = cam = intr = None
    try:
        radar = open_radar(args.radar) if args.radar else None
        if args.arm:
            from fusegrasp.links.arm import open_arm

            arm = open_arm(args.arm, config=cfg, raw_log=args.can_log)
        if args.camera:
            from fusegrasp.links import camera as rs

            c = rs.config()
            c.enable_device(args.camera)
            cam = rs.pipeline()
            cam.start(c)
            intr = {k: (v.__dict__ if hasattr(v, "__dict__") else v) for k, v in cam.b.intr.items()}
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


def add_subcommands(sub) -> None:
    e = sub.add_parser("emulate", help="live radar (firmware device program), arm (CAN) and camera on loopback")
    e.add_argument("--scene", choices=("bowls", "point", "empty"), default="bowls", help="simulated scene")
    e.add_argument("--session", type=input_file, help="emulate from a recording instead (its /radar/adc, or --replay its wire bytes)")
    e.add_argument("--replay", action="store_true", help="byte-exact replay of the recording's wire frames")
    e.add_argument("--config", type=input_file, help="project TOML configuration")
    e.add_argument("--nx", type=int)
    e.add_argument("--passes", type=int)
    e.add_argument("--seed", type=nonnegative_int, default=0)
    e.add_argument("--faults", help="fault injection, e.g. latency=0.005,jitter=0.001,stall=100:1.5 (see docs/hil.md)")
    e.add_argument("--arm-interface", default="tcp_hub",
                   help="python-can interface for the simulated arm: tcp_hub (default: a bus other processes of this "
                        "host join, bound to 127.0.0.1), virtual (this process only); any other (udp_multicast, "
                        "reachable from the LAN; socketcan, a real or shared bus; …) needs --arm-allow-network")
    e.add_argument("--arm-channel", help="its channel (tcp_hub: HOST:PORT to bind, default 127.0.0.1 and a free port; "
                                         "udp_multicast: the group, default 239.74.163.2)")
    e.add_argument("--arm-allow-network", action="store_true",
                   help="allow an arm bus that reaches beyond this host's processes (udp_multicast, socketcan, a "
                        "tcp_hub on a non-loopback address): anything there could command the simulated arm; "
                        "a warning says so")
    e.add_argument("--fast", action="store_true", help="replay as fast as the line allows")
    e.add_argument("--loop", action="store_true", help="loop the ADC frames")
    e.add_argument("--seconds", type=float, help=argparse_suppress())
    e.set_defaults(func=_cmd_emulate)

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


def argparse_suppress():
    import argparse

    return argparse.SUPPRESS
