"""``fusegrasp emulate``: the emulated radar, arm and camera, from a recording or a simulated scene."""
from __future__ import annotations

import json
import signal
import sys
import threading
import time
from pathlib import Path

from ..cliargs import input_file, nonnegative_int, scan_config

__all__ = ["add_subcommand", "parse_faults"]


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
    from ..plugins import load_scene_source
    from .emulator import Emulator, arm_bus, plan_from_session

    arm_bus(args.arm_interface, args.arm_channel, args.arm_allow_network)    # refused before the long simulation
    if args.session:
        plan = plan_from_session(args.session, mode="replay" if args.replay else "adc")
    else:
        make_plan = load_scene_source(args.scene)        # the simulator's scenes: fusegrasp.plugins
        plan = make_plan(scan_config(args), seed=args.seed)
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


def add_subcommand(sub) -> None:
    from ..plugins import scene_source_names

    scenes = scene_source_names()
    e = sub.add_parser("emulate", help="live radar (firmware device program), arm (CAN) and camera on loopback")
    e.add_argument("--scene", default="bowls",
                   help="simulated scene (from the simulator package: " + (", ".join(scenes) or "none installed") + ")")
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


def argparse_suppress():
    import argparse

    return argparse.SUPPRESS
