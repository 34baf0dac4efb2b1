"""``fusegrasp trials``: grasp trials in the MuJoCo trial world (docs/trials.md).

    fusegrasp trials --out out/trials --scenes 64 --policy ground_truth fixed_force
    fusegrasp trials --out out/trials --scenes 64 --policy fused camera_cvae raw truth_depth fused_fixed_force
    fusegrasp trials --out out/trials --scenes 64 --shard 1/2          # the other half in another process
    fusegrasp trials --out out/trials --summary-only                    # table and figure of what is there
    fusegrasp trials --out out/trials --scenes 1 --strip out/strip.png  # one trial, frame by frame

Each scene's record is one JSON file, ``OUT/<policy>/seed_NNNN.json``, written when the scene is done: a
run that stops is resumed by running it again (done scenes are skipped), and shards ``K/N`` (scenes whose
index is K mod N) run in separate processes or sessions into the same folder.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fusegrasp.cliargs import nonnegative_int, output_dir, output_file, positive_float, positive_int

__all__ = ["add_subcommand", "run", "main"]


def _shard(text: str) -> tuple[int, int]:
    try:
        k, n = (int(v) for v in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"shard {text!r} is not K/N (two integers)") from None
    if not (n >= 1 and 0 <= k < n):
        raise argparse.ArgumentTypeError(f"shard {text!r}: need N ≥ 1 and 0 ≤ K < N")
    return k, n


def add_arguments(p: argparse.ArgumentParser) -> None:
    from .runner import POLICIES

    p.add_argument("--out", type=output_dir, required=True, help="folder of the records, summary and figure")
    p.add_argument("--scenes", type=positive_int, default=64, help="scene seeds start … start + scenes − 1")
    p.add_argument("--start", type=nonnegative_int, default=0, help="first scene seed")
    p.add_argument("--policy", nargs="+", choices=POLICIES, default=list(POLICIES))
    p.add_argument("--fixed-force", type=positive_float, default=20.0, help="the ablation's force (N)")
    p.add_argument("--objects", type=positive_int, default=None, help="only the first N objects of each scene")
    p.add_argument("--shard", type=_shard, default=(0, 1), help="K/N: run the scenes whose index is K mod N")
    p.add_argument("--summary-only", action="store_true", help="run nothing; summarize the records there")
    p.add_argument("--strip", type=output_file, help="also render the first scene's trial frame by frame to this PNG")
    p.add_argument("--raster", type=positive_int, nargs=2, metavar=("NX", "PASSES"),
                   help="the radar scan's raster (default the configuration's 161 × 11); a reduced one for quick "
                        "checks needs --material-model none")
    p.add_argument("--material-model", choices=("shipped", "none"), default="shipped",
                   help="pipelines: the shipped radar + RGB material model, or none (objects unclassified, the "
                        "low-confidence grip rule)")


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from .runner import failure_examples, format_summary, load_records, make_policy, run_scene, summarize, trial_config
    from .figures import plot_strip, plot_summary

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = trial_config()
    if args.raster:
        from dataclasses import replace

        cfg = cfg.replace(scan=replace(cfg.scan, nx=args.raster[0], passes=args.raster[1]))
    if not args.summary_only:
        k, n = args.shard
        seeds = [s for j, s in enumerate(range(args.start, args.start + args.scenes)) if j % n == k]
        # scene by scene: the pipelines compared on a scene share its first recordings
        jobs = [(pol, s) for s in seeds for pol in args.policy]
        todo = [(pol, s) for pol, s in jobs if not (out / pol / f"seed_{s:04d}.json").exists()]
        policies: dict = {}
        for pol, s in tqdm(todo, desc="trials", unit="scene"):
            frames = [] if (args.strip and s == args.start and pol == args.policy[0]) else None
            if pol not in policies:
                policies[pol] = make_policy(pol, cfg, fixed_force_n=args.fixed_force,
                                            material_model=args.material_model)
            rec = run_scene(s, policies[pol], cfg, frames=frames, n_objects=args.objects,
                            recordings=out / "_recordings")
            rec["policy"] = pol
            (out / pol).mkdir(exist_ok=True)
            tmp = out / pol / f"seed_{s:04d}.json.part"
            tmp.write_text(json.dumps(rec, indent=1))
            tmp.replace(out / pol / f"seed_{s:04d}.json")
            if frames is not None:
                plot_strip(frames, args.strip, title=f"scene {s}, {pol}")
                print(f"wrote {args.strip}")
        print(f"{len(jobs) - len(todo)} of {len(jobs)} scenes were already done; ran {len(todo)}")
    records = load_records(out)
    if not records:
        raise ValueError(f"{out}: no trial records (OUT/<policy>/seed_NNNN.json) to summarize")
    summary = summarize(records)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    plot_summary(summary, out / "summary.png")
    print(format_summary(summary))
    print("\nfailure examples (policy | outcome | scene, object | plan | why):")
    for line in failure_examples(records):
        print("  " + line)
    print(f"wrote {out / 'summary.json'} and {out / 'summary.png'}")
    return 0


def add_subcommand(sub) -> None:
    p = sub.add_parser("trials", help="grasp trials in the MuJoCo trial world (simulated)",
                       description=__doc__.split("\n\n")[0])
    add_arguments(p)
    p.set_defaults(func=run)


def main(argv=None) -> int:
    from fusegrasp.cliargs import error_message

    p = argparse.ArgumentParser(prog="python -m fusegrasp_sim.trials", description=__doc__.split("\n\n")[0])
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        return run(args)
    except (ValueError, OSError) as exc:
        print(f"error: {error_message(exc)}", file=sys.stderr)
        return 2
