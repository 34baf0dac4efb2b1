"""``fusegrasp simulate`` (and ``python -m fusegrasp_sim.sim``): write a simulated scan session.

Scenes (``--scene``): ``three`` (a glass bowl, a PP bowl and a glass tumbler — the default),
``bowls`` (the paper's §V-A-1 pair: plastic Ø12 cm, glass Ø10 cm), ``point`` (a corner-reflector-like
point target for calibration), ``empty`` (the bare table, for background cancellation).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from fusegrasp.cliargs import (finite_float, input_file, nonnegative_float, nonnegative_int, output_file, positive_int,
                               scan_config)

__all__ = ["PRESETS", "add_arguments", "add_subcommand", "preset_scene", "run", "main"]

PRESETS = ("three", "bowls", "point", "empty")


def preset_scene(name: str, *, table: bool = True):
    """A named demo scene (see the module docstring)."""
    from .scene import Bowl, Cup, PointTarget, Scene, Table

    tbl = Table() if table else None
    if name == "three":
        return Scene(objects=(Bowl((-0.045, 0.025), 0.05, 0.05, 0.004, "soda_lime_glass"),
                              Bowl((0.055, 0.015), 0.06, 0.055, 0.001, "polypropylene"),
                              Cup((0.0, -0.06), 0.033, 0.10, 0.002, "soda_lime_glass")), table=tbl)
    if name == "bowls":
        return Scene(objects=(Bowl((-0.055, 0.0), 0.06, 0.055, 0.0012, "polypropylene"),
                              Bowl((0.055, 0.0), 0.05, 0.05, 0.004, "soda_lime_glass")), table=tbl)
    if name == "point":
        return Scene(points=(PointTarget.from_rcs((0.0, 0.0, 0.03), 0.05),), table=tbl)
    if name == "empty":
        return Scene(table=tbl)
    raise ValueError(f"unknown scene {name!r} (known: {', '.join(PRESETS)})")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the simulator's options to ``p``."""
    p.add_argument("--out", type=output_file, default="out/sim/scan.mcap", help="session file to write")
    p.add_argument("--config", type=input_file, help="project TOML configuration (default: built-in defaults)")
    p.add_argument("--scene", choices=PRESETS, default="three", help="demo scene")
    p.add_argument("--no-table", action="store_true", help="no table (free space below the objects)")
    p.add_argument("--path", choices=("gated", "adc"), default="gated",
                   help="gated: wire frames as the firmware sends them; adc: raw ADC frames")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="random seed (noise, jitter, errors)")
    p.add_argument("--errors", choices=("none", "random"), default="random",
                   help="per-channel gain/delay errors (random: 1 dB, any phase, 0.1 bin)")
    p.add_argument("--latency-ms", type=finite_float, default=8.0, help="radar-arm latency δt (ms)")
    p.add_argument("--position-noise-um", type=nonnegative_float, default=0.0, help="true radar position noise std (µm)")
    p.add_argument("--no-noise", action="store_true", help="no thermal noise")
    p.add_argument("--nx", type=int, help="frames per pass (default: the configuration's)")
    p.add_argument("--passes", type=int, help="passes (default: the configuration's)")
    p.add_argument("--workers", type=positive_int, default=2, help="threads for the forward model")


def run(args: argparse.Namespace) -> int:
    """Simulate and write the session described by ``args``; print a summary."""
    from fusegrasp.config import derive

    from .frontend import HardwareErrors
    from .scan import simulate_scan, write_session
    from .timing import SimClocks

    cfg = scan_config(args)
    rng = np.random.default_rng(args.seed)
    clocks = SimClocks(radar_arm_latency_s=args.latency_ms * 1e-3)
    kw = dict(position_noise_std_m=args.position_noise_um * 1e-6, clocks=clocks)
    errors = HardwareErrors.random(rng, n_channels=derive(cfg).num_channels, range_bin_m=derive(cfg).range_resolution_m,
                                   **kw) if args.errors == "random" else HardwareErrors(**kw)
    scene = preset_scene(args.scene, table=not args.no_table)
    t0 = time.perf_counter()
    res = simulate_scan(cfg, scene, path=args.path, errors=errors, rng=rng, noise=not args.no_noise,
                        workers=args.workers)
    t1 = time.perf_counter()
    out = write_session(res, Path(args.out), metadata={"seed": args.seed, "scene": args.scene},
                        wire_from_adc=args.path == "adc")
    print(f"simulated {res.n_frames} frames ({res.truth['num_facets']} facets, {args.path} path) in {t1 - t0:.1f} s; "
          f"{len(res.poses)} arm poses; wrote {out}")
    return 0


def add_subcommand(sub) -> None:
    """``fusegrasp simulate`` (announced as a ``fusegrasp.commands`` entry point)."""
    p = sub.add_parser("simulate", help="simulate a scan session (scene simulator)")
    add_arguments(p)
    p.set_defaults(func=run)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fusegrasp_sim.sim", description=__doc__.split("\n")[0])
    add_arguments(ap)
    return run(ap.parse_args(argv))
