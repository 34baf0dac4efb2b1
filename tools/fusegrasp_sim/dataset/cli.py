"""``fusegrasp dataset generate|check`` (registered by :func:`add_subcommands`)."""
from __future__ import annotations

import json

import numpy as np
from fusegrasp.cliargs import input_dir, output_dir

from ..scenes.lighting import LIGHTING_NAMES

__all__ = ["add_subcommands"]


def _height_scale(text: str | None):
    if text is None:
        return None
    try:
        lo, hi = (float(t) for t in text.split(":"))
    except ValueError:
        raise SystemExit(f"--height-scale: expected LO:HI (e.g. 0.6:1.6), not {text!r}") from None
    if not 0 < lo <= hi:
        raise SystemExit(f"--height-scale: need 0 < LO <= HI, not {text!r}")
    return lo, hi


def _generate(args) -> int:
    from .generate import generate, parse_shard

    meta = generate(args.set, args.out, shard=parse_shard(args.shard), count=args.count, radar=args.radar,
                    workers=args.workers, progress=not args.no_progress, first=args.first, lighting=args.lighting,
                    skip=args.skip, cache=args.cache, height_scale=_height_scale(args.height_scale))
    fg = meta["fusegrasp"]
    print(f"{args.out}: {fg['scenes']} scenes, {fg['views']} views, groups {fg['groups']}, "
          f"backgrounds {fg['backgrounds']} (shards present: {len(fg['shards_present'])})")
    return 0


def _add_height(args) -> int:
    from .generate import add_height_channel, parse_shard

    c = add_height_channel(args.root, shard=parse_shard(args.shard), workers=args.workers, force=args.force,
                           views_limit=args.views, progress=not args.no_progress, cache=args.cache)
    print(f"{args.root}: height channel and/or focus planes written where missing for {c['written']} views, "
          f"{c['skipped']} had both already")
    return 0


def _add_grasps(args) -> int:
    from .grasps import add_grasp_labels

    c = add_grasp_labels(args.root, progress=not args.no_progress)
    print(f"{args.root}: grasps1.json written for {c['views']} views: {c['rects']} rectangles, "
          f"{c['ungraspable']} of {c['objects']} objects ungraspable")
    return 0


def _check(args) -> int:
    from .grasps import check_grasp_labels
    from .io import DatasetError, read_view, scan_dataset

    views, intr, problems = scan_dataset(args.root, args.split)
    heights = []
    grasps = {"views": 0, "rects": 0, "objects": 0, "ungraspable": 0}
    for v in views[: args.limit] if args.limit else views:
        try:
            view = read_view(v, intr)
            heights += [o["height_m"] for o in view.get("labels", {}).get("objects", [])
                        if o.get("height_m") is not None]
            g = check_grasp_labels(v, view)
            if g is not None:
                for k in grasps:
                    grasps[k] += g[k]
        except DatasetError as exc:
            problems.append(str(exc))
    for p in problems:
        print(f"broken: {p}")
    summary = {"views": len(views), "problems": len(problems)}
    if heights:       # our sets' labels; a real TransCG folder has none
        h = np.asarray(heights)
        summary["object_heights_m"] = {"objects": int(h.size), "distinct": int(np.unique(np.round(h, 4)).size),
                                       "mean": round(float(h.mean()), 4), "min": round(float(h.min()), 4),
                                       "max": round(float(h.max()), 4)}
    if grasps["views"]:
        summary["grasps"] = grasps
    print(json.dumps(summary))
    return 1 if problems else 0


def add_subcommands(sub) -> None:
    """Add ``dataset`` to the ``fusegrasp`` subparsers."""
    d = sub.add_parser("dataset", help="generate and check TransCG-layout datasets")
    ds = d.add_subparsers(dest="dataset_command", required=True)
    g = ds.add_parser("generate", help="generate a set (stage1: RGB-D; stage2: 600 RGB-D-radar pairs; test)")
    g.add_argument("--set", required=True, choices=("stage1", "stage2", "test"))
    g.add_argument("--out", type=output_dir, required=True, help="output folder")
    g.add_argument("--shard", help="i/n: this machine's share of the scenes (default 0/1)")
    g.add_argument("--count", type=int, help="views (stage1) or pairs (stage2, test); default the set's size")
    g.add_argument("--first", type=int, help="only the plan's first N scenes: the first N views of a --count set")
    g.add_argument("--skip", type=int, default=0,
                   help="leave out the plan's first K scenes (with --first N: scenes K+1 … N)")
    g.add_argument("--lighting", choices=LIGHTING_NAMES,
                   help="every view under this light (stage2, test): the same scenes, another light")
    g.add_argument("--height-scale", metavar="LO:HI",
                   help="every object's height times a factor drawn uniformly from LO…HI (clipped to 2–15 cm); "
                        "the scenes are otherwise the plain set's")
    g.add_argument("--radar", choices=("fast", "full"), default="fast", help="radar path (full: ~1 min a pair)")
    g.add_argument("--workers", type=int, default=2, help="processes for the radar simulator")
    g.add_argument("--cache", type=output_dir, help="the radar's PSF banks and background scan (default OUT/_cache): one folder can serve every set made with the same radar configuration (the banks take ≈ 14 min to make)")
    g.add_argument("--no-progress", action="store_true")
    g.set_defaults(func=_generate)
    h = ds.add_parser("add-height", help="write the radar height channel and its focus planes into an existing fast-path set")
    h.add_argument("root", type=input_dir)
    h.add_argument("--shard", help="i/n: this process's share of the scenes (default 0/1)")
    h.add_argument("--workers", type=int, default=2, help="processes for the focus-plane PSF banks")
    h.add_argument("--force", action="store_true", help="rewrite views that have the channel and planes already")
    h.add_argument("--views", type=int, help="only the first N views (what train --limit2 N reads)")
    h.add_argument("--cache", type=output_dir, help="the radar's PSF banks and background scan (default ROOT/_cache): one folder can serve every set made with the same radar configuration (the banks take ≈ 14 min to make)")
    h.add_argument("--no-progress", action="store_true")
    h.set_defaults(func=_add_height)
    a = ds.add_parser("add-grasps", help="write the grasp labels (grasps1.json) into an existing generated set")
    a.add_argument("root", type=input_dir)
    a.add_argument("--no-progress", action="store_true")
    a.set_defaults(func=_add_grasps)
    c = ds.add_parser("check", help="read every view of a dataset (ours or real TransCG); list broken folders")
    c.add_argument("root", type=input_dir)
    c.add_argument("--split", default="train", choices=("train", "test"))
    c.add_argument("--limit", type=int, default=0)
    c.set_defaults(func=_check)
