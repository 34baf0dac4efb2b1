"""Dataset sets: stage-1 RGB-D, stage-2 RGB-D-radar (paper Table V), held-out test; sharding,
deterministic seeds, progress bars, manifest.

* ``stage1``: training objects and backgrounds, 4 views per scene (one per lighting scene, jittered
  wrist poses), 320 × 240 (the network's input size; intrinsics scaled), RGB-D only.
* ``stage2``: 600 pairs = 600 scenes with one view each at 640 × 480 and a radar image: 459 normal
  (153 each strong sun / weak sun / indoor), 141 dim (no light), over the four training backgrounds
  (round robin), as the paper's Table V.
* ``test``: held-out objects and backgrounds, the same lighting mix, with radar.

Scene ``k`` of a set is drawn from ``SeedSequence([set_seed, k])`` whatever the shard, so shards
``i/n`` (scenes with ``k % n == i``) of one set written by different machines fit together; each
shard writes ``manifest-shard{i}of{n}.json`` and merges all shard manifests found into the top-level
``metadata.json``.
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fusegrasp.infer.preprocess import RADAR_PLANES_M

from ..radar_image.view import RADAR_VIEW_SIZE, radar_png, to_camera_view
from ..rgbd.camera import D435_COLOR_640, capture_pose, project
from ..rgbd.depth_sensor import artifact_statistics, raw_depth
from ..rgbd.render import expose, render_view
from ..scenes import LIGHTING, TRAIN_BACKGROUNDS, TEST_BACKGROUNDS, background_texture, random_scene, stretch_heights
from .grasps import write_grasp_labels
from .io import write_scene_metadata, write_top_metadata, write_view

__all__ = ["SetSpec", "SETS", "scene_plan", "generate", "add_height_channel", "grasp_rectangles", "parse_shard"]

SET_SEEDS = {"stage1": 1001, "stage2": 2002, "test": 3003}


@dataclass(frozen=True)
class SetSpec:
    name: str
    split: str
    count: int                 # views (stage1) or pairs (stage2/test)
    size: tuple
    views_per_scene: int
    radar: bool


SETS = {
    "stage1": SetSpec("stage1", "train", 20000, (320, 240), 4, False),
    "stage2": SetSpec("stage2", "train", 600, (640, 480), 1, True),
    "test": SetSpec("test", "test", 100, (640, 480), 1, True),
}


def parse_shard(text: str | None) -> tuple[int, int]:
    """``'i/n'`` → (i, n) with 0 ≤ i < n."""
    if not text:
        return 0, 1
    try:
        i, n = (int(v) for v in text.split("/"))
    except ValueError:
        raise ValueError(f"--shard must look like i/n, not {text!r}") from None
    if not (n >= 1 and 0 <= i < n):
        raise ValueError(f"--shard {text}: need 0 <= i < n")
    return i, n


def _lighting_plan(n_pairs: int) -> list[str]:
    """Lighting per pair with the paper's normal/dim ratio (459/141 of 600), the dim pairs spread evenly
    through the plan so that any prefix (a run stopped early, a shard) keeps the ratio."""
    n_dim = int(round(n_pairs * 141 / 600))
    normal = ["strong_sun", "weak_sun", "indoor"]
    out, j = [], 0
    for k in range(n_pairs):
        if (k + 1) * n_dim // n_pairs > k * n_dim // n_pairs:
            out.append("dark")
        else:
            out.append(normal[j % 3])
            j += 1
    return out


def scene_plan(spec: SetSpec, count: int | None = None, lighting: str | None = None):
    """(scene id, lighting list per view, background) for every scene of the set; ``lighting``: every
    view under that light instead of the set's mix (one-view sets only: the same scenes, another light)."""
    count = spec.count if count is None else int(count)
    if lighting is not None and lighting not in LIGHTING:
        raise ValueError(f"unknown lighting {lighting!r}; known: {list(LIGHTING)}")
    if spec.views_per_scene > 1:
        if lighting is not None:
            raise ValueError(f"set {spec.name} takes every scene under each light; a single lighting is for "
                             "one-view sets (stage2, test)")
        n_sc = -(-count // spec.views_per_scene)
        return [(k + 1, list(LIGHTING)[: spec.views_per_scene], None) for k in range(n_sc)]
    lights = _lighting_plan(count) if lighting is None else [lighting] * count
    bgs = TRAIN_BACKGROUNDS if spec.split == "train" else TEST_BACKGROUNDS
    return [(k + 1, [lights[k]], bgs[k % len(bgs)]) for k in range(count)]


def grasp_rectangles(placed, intr, pose, n_angles: int = 4, jaw_m: float = 0.02, clearance_m: float = 0.01):
    """Antipodal grasps from the geometry, as Cornell-style rectangles in the image.

    Revolved objects: closing across the widest diameter at ``n_angles`` angles; boxes: across each
    pair of parallel faces. The rectangle is centred on the object's top centre; ``width`` is the
    opening (object width + clearance), ``height`` the jaw size.

    Returns
    -------
    list of dicts with ``centre_px``, ``angle_rad`` (image), ``width_px``, ``height_px``,
    ``opening_m``, ``corners_px`` (4 × 2).
    """
    s = placed.spec
    top = np.array([placed.centre_xy_m[0], placed.centre_xy_m[1], s.top_m])
    if s.size_m is not None:
        cands = [(placed.yaw_rad, s.size_m[0]), (placed.yaw_rad + np.pi / 2, s.size_m[1])]
    else:
        cands = [(np.pi * k / n_angles, 2 * s.footprint_radius_m) for k in range(n_angles)]
    out = []
    for ang, w in cands:
        opening = w + clearance_m
        u = np.array([np.cos(ang), np.sin(ang), 0.0])
        v = np.array([-np.sin(ang), np.cos(ang), 0.0])
        corners_w = np.array([top + a * u * opening / 2 + b * v * jaw_m / 2 for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
        cpx, _ = project(corners_w, intr, pose)
        c, _ = project(top, intr, pose)
        e = cpx[1] - cpx[0]
        out.append({"centre_px": c.tolist(), "angle_rad": float(np.arctan2(e[1], e[0])),
                    "width_px": float(np.hypot(*e)), "height_px": float(np.hypot(*(cpx[2] - cpx[1]))),
                    "opening_m": float(opening), "corners_px": cpx.tolist()})
    return out


# what the cached radar sources are made with besides the configuration (part of the cache's stamp)
BANK_HEIGHT_STEP_M = 0.005     # the table-plane PSF bank's heights: 0 to 16 cm in these steps
BANK_NODE_STEP_M = 0.08        # its lateral nodes
BANK_SEED, BACKGROUND_SEED = 7, 8


def radar_cache(cfg, cache) -> Path:
    """The folder of the radar sources' PSF banks and background scan. They depend only on the radar
    configuration (and fixed seeds), so sets made with one configuration can share one folder (``--cache``):
    the first run stamps it with the configuration's fingerprint, and a run with another configuration
    is refused there rather than given banks of the wrong radar."""
    import hashlib

    import tomli_w

    from fusegrasp.config.schema import config_to_dict

    from ..radar_image.zstack import BANK_HEIGHTS_M

    cache = Path(cache)
    cache.mkdir(parents=True, exist_ok=True)
    # the configuration and the constants the banks are made with (heights, planes, seeds)
    # (the node step is left out so that caches stamped before it was named stay valid: it never changed)
    plain = config_to_dict(cfg)
    plain.pop("grip", None)            # the grip policy does not touch the radar
    made_with = tomli_w.dumps(plain) + repr((tuple(BANK_HEIGHTS_M), tuple(RADAR_PLANES_M), BANK_HEIGHT_STEP_M,
                                          BANK_SEED, BACKGROUND_SEED))
    fp = hashlib.sha256(made_with.encode()).hexdigest()[:16]
    stamp = cache / "radar-config.sha256"
    if stamp.is_file() and stamp.read_text().strip() != fp:
        raise ValueError(f"{cache}: its PSF banks were made with another radar configuration (fingerprint "
                         f"{stamp.read_text().strip()}, this run's {fp}); give another --cache folder or delete it")
    if not stamp.is_file():
        if any(cache.glob("psf_bank*.npz")) or (cache / "background.mcap").is_file():
            print(f"warning: {cache} holds PSF banks made before caches were stamped: they are taken as made "
                  "with this configuration (delete them if the radar configuration changed since)")
        stamp.write_text(fp + "\n")
    return cache


class _Radar:
    """Radar image source of one generation run: the fast path (PSF banks cached under the output) or
    the full path (empty-table background scanned once per run); with ``height`` also the z-stack
    planes of the height channel (``radar_image.zstack``)."""

    def __init__(self, mode, out: Path, workers: int, height: bool = True, cache=None):
        from fusegrasp.config import default_config

        self.mode, self.cfg, self.workers = mode, default_config(), workers
        cache = radar_cache(self.cfg, out / "_cache" if cache is None else cache)
        from ..radar_image.fast import PSFBank, make_psf_bank

        bf = cache / "psf_bank.npz"
        centre_only = mode == "full" and not bf.is_file()
        if centre_only:
            # the full path needs the bank only for the full scale: one unit point at the centre (two
            # scans, seconds) instead of the 33-height 7 × 7-node bank (minutes); its peak reads 0.06 dB
            # above the big bank's centre node, which picks up its neighbours' sidelobes
            bf = cache / "psf_bank_centre.npz"
        if bf.is_file():
            self.bank = PSFBank.load(bf)
        else:
            heights, nodes = (((0.0,), None) if centre_only else
                              (np.arange(0, 0.1601, BANK_HEIGHT_STEP_M), BANK_NODE_STEP_M))
            self.bank = make_psf_bank(self.cfg, heights, np.random.default_rng(BANK_SEED), workers=workers,
                                      node_step_m=nodes)
            tmp = cache / f"{bf.stem}.{os.getpid()}.tmp.npz"       # one per process: shards may share the cache
            self.bank.save(tmp)
            tmp.replace(bf)
        from ..radar_image.fast import radar_full_scale

        self.full_scale = radar_full_scale(self.bank)
        self.banks = None
        if height and mode == "fast":
            from ..radar_image.zstack import focus_banks

            self.banks = focus_banks(self.cfg, cache, workers=workers, progress=print)
        self.height = height
        self.bg = None
        if mode == "full":
            from ..radar_image.full import image_scan
            from ..sim import Scene

            self.bg = cache / "background.mcap"
            if not self.bg.is_file():
                _, p = image_scan(self.cfg, Scene(), np.random.default_rng(BACKGROUND_SEED), workdir=cache, name="background",
                                  workers=workers)

    def image(self, scene, rng, height_rng):
        """(table-plane image, x_m, y_m, height-channel planes or None): the planes are a list of
        (image, x_m, y_m, height m) above the table, drawn with their own ``height_rng`` so that adding
        the channel to an existing set (``add_height_channel``) reproduces what ``generate`` writes."""
        if self.mode == "fast":
            from ..radar_image.fast import fast_radar_image, reflectivity_points
            from ..radar_image.zstack import fast_stack

            pos, amp, lobes = reflectivity_points(scene.to_radar_scene(table=True), self.cfg)
            img = fast_radar_image(pos, amp, self.bank, rng, lobes=lobes)
            planes = fast_stack(scene, self.cfg, self.banks, height_rng, (pos, amp, lobes)) if self.height else None
            return img, self.bank.x_m, self.bank.y_m, planes
        from ..radar_image.full import image_scan
        hs = (0.0,) + RADAR_PLANES_M if self.height else None
        img, _ = image_scan(self.cfg, scene.to_radar_scene(table=True), rng, background_path=self.bg,
                            workers=self.workers, heights_m=hs)
        if not self.height:
            return img.image, img.x_m, img.y_m, None
        return img.stack[0], img.x_m, img.y_m, [(p, img.x_m, img.y_m, h) for p, h in zip(img.stack[1:], hs[1:])]

    def height_view(self, planes, table_view, pose) -> tuple[np.ndarray, tuple]:
        """The height channel (m above the table, NaN = no top) and the planes (magnitudes, heights)
        in the radar's camera view."""
        from ..radar_image.zstack import camera_plane_stack, camera_top_map

        intr = D435_COLOR_640.scaled(*RADAR_VIEW_SIZE)
        stack = camera_plane_stack(planes, intr, pose)
        return camera_top_map(table_view, planes, intr, pose, full_scale=self.full_scale, stack=stack), stack


def height_rng(set_seed: int, sid: int) -> np.random.Generator:
    """The height channel's own noise stream of scene ``sid`` (independent of the scene's draws)."""
    return np.random.default_rng(np.random.SeedSequence([set_seed, sid, 1]))


def heights_rng(set_seed: int, sid: int) -> np.random.Generator:
    """The stream of scene ``sid``'s height factors (``--height-scale``), apart from the scene's own
    draws, so a stretched set holds the same layouts, lights and noise as the plain one."""
    return np.random.default_rng(np.random.SeedSequence([set_seed, sid, 2]))


def _one_scene(spec, sid, lights, bg, out: Path, radar, set_seed, height_scale=None):
    ss = np.random.SeedSequence([set_seed, sid])
    rng = np.random.default_rng(ss)
    base = random_scene(rng, split=spec.split, background=bg, lighting=lights[0])
    if height_scale is not None:
        base = stretch_heights(base, heights_rng(set_seed, sid), height_scale)
    tex = background_texture(base.background, np.random.default_rng(base.texture_seed), size_m=base.table_size_m[0])
    intr = D435_COLOR_640.scaled(*spec.size)
    sdir = out / f"scene{sid}"
    stats = {}
    for v, light in enumerate(lights):
        scene = replace(base, lighting=light)
        pose = capture_pose(0.6, rng=rng, xy_jitter_m=0.02 if spec.views_per_scene > 1 else 0.0,
                            tilt_jitter_rad=0.03 if spec.views_per_scene > 1 else 0.0)
        view = render_view(scene, intr, pose, texture=tex)
        L = LIGHTING[light]
        rgb, exp_info = expose(view.radiance, L, rng, fx_px=intr.fx)
        raw = raw_depth(view, L, rng, rgb=rgb)
        st = artifact_statistics(raw, view.depth_gt_m, view.transparent)
        stats[light] = st
        objs = []
        for k, po in enumerate(scene.objects):
            objs.append({"index": k, "name": po.spec.name, "shape": po.spec.shape, "material": po.spec.material,
                         "class": po.spec.label, "transparent": po.spec.transparent, "height_m": po.spec.top_m,
                         "mask_id": k + 1, "pixels": int((view.instance == k).sum()),
                         "centre_xy_m": list(po.centre_xy_m), "yaw_rad": po.yaw_rad,
                         "grasps": grasp_rectangles(po, intr, pose)})
        labels = {"scene": scene.to_dict(), "lighting": light, "group": L.group, "camera_pose": pose.to_dict(),
                  "intrinsics": intr.matrix.tolist(), "exposure": exp_info, "objects": objs, "artifacts": st}
        kw = {}
        if radar is not None:
            if v == 0:
                img, xm, ym, planes = radar.image(scene, rng, height_rng(set_seed, sid))
            rintr = D435_COLOR_640.scaled(*RADAR_VIEW_SIZE)
            rv, valid = to_camera_view(img, xm, ym, rintr, pose)
            kw = dict(radar=rv, radar_png=radar_png(rv, radar.full_scale), radar_valid=valid)
            if planes is not None:
                kw["radar_height"], kw["radar_planes"] = radar.height_view(planes, rv, pose)
            labels["radar"] = {"path": radar.mode, "full_scale": radar.full_scale, "intrinsics": rintr.matrix.tolist(),
                               "valid_share": float(valid.mean())}
        write_view(sdir / str(v), rgb=rgb, depth_m=raw, depth_gt_m=view.depth_gt_m, transparent_mask=view.transparent,
                   instance=view.instance, labels=labels, **kw)
        write_grasp_labels(sdir / str(v), scene, intr, pose)
    # TransCG's scene types: one object on the table is "isolated", several are "cluttered"
    write_scene_metadata(sdir, split=spec.split, views=range(len(lights)),
                         scene_type="isolated" if len(base.objects) == 1 else "cluttered",
                         extra={"set": spec.name, "scene": base.to_dict(), "group": LIGHTING[lights[0]].group})
    return sid, len(lights), stats, [o.spec.name for o in base.objects], base.background


def generate(set_name: str, out, *, shard: tuple[int, int] = (0, 1), count: int | None = None,
             radar: str = "fast", workers: int = 1, progress: bool = True, first: int | None = None,
             lighting: str | None = None, skip: int = 0, cache=None,
             height_scale: tuple[float, float] | None = None) -> dict:
    """Generate (this shard of) a set under ``out``; returns the merged manifest.

    ``first``: only the plan's first N scenes (pairs of a one-view set) — the same views as the first N
    of the ``count``-sized set (the lighting mix depends on ``count``, so ``count=N`` would differ);
    ``skip``: leave out the plan's first K scenes (with ``first``: scenes K+1 … N), e.g. the scenes of a
    set that ``train --limit2 K`` never read; ``lighting``: every view under that light (:func:`scene_plan`);
    ``cache``: the radar's PSF banks and background scan (default ``out/_cache``; :func:`radar_cache`);
    ``height_scale``: (lo, hi), every object's height times a factor drawn from it
    (:func:`~fusegrasp_sim.scenes.stretch_heights`), the rest of each scene unchanged."""
    from tqdm import tqdm

    if set_name not in SETS:
        raise ValueError(f"unknown set {set_name!r}; known: {sorted(SETS)}")
    if radar not in ("fast", "full"):
        raise ValueError("radar must be 'fast' or 'full'")
    spec = SETS[set_name]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plan = scene_plan(spec, count, lighting)
    if first is not None:
        if first < 1:
            raise ValueError(f"first must be >= 1, not {first}")
        plan = plan[:first]
    if skip < 0 or skip >= len(plan):
        raise ValueError(f"skip must be in 0 … {len(plan) - 1} (the plan has {len(plan)} scenes), not {skip}")
    plan = plan[skip:]
    hs = None if height_scale is None else list(map(float, height_scale))
    for f in sorted(out.glob("manifest-shard*.json")):     # shards of one set must share its heights
        other = json.loads(f.read_text()).get("plan", {}).get("height_scale")
        if other != hs:
            raise ValueError(f"{f}: a shard made with height scale {other}, this run's is {hs}; "
                             "one folder holds one set (use another --out)")
    i, n = shard
    mine = [p for p in plan if (p[0] - 1) % n == i]
    rad = _Radar(radar, out, workers, cache=cache) if spec.radar else None
    t0 = time.time()
    results = []
    for sid, lights, bg in tqdm(mine, desc=f"{set_name} shard {i}/{n}", unit="scene", disable=not progress):
        results.append(_one_scene(spec, sid, lights, bg, out, rad, SET_SEEDS[set_name], height_scale))
    dt = time.time() - t0
    per_light: dict = {}
    for _, _, st, _, _ in results:
        for light, s in st.items():
            a = per_light.setdefault(light, {"views": 0, "transparent_px": 0, "returned_px": 0, "wrong_px": 0})
            a["views"] += 1
            for k in ("transparent_px", "returned_px", "wrong_px"):
                a[k] += s[k]
    shard_manifest = {"set": set_name, "shard": [i, n], "scenes": {str(r[0]): r[1] for r in results},
                      "objects": {str(r[0]): r[3] for r in results}, "backgrounds": {str(r[0]): r[4] for r in results},
                      "artifacts": per_light, "seconds": dt, "radar": radar if spec.radar else None,
                      "plan": {"count": spec.count if count is None else int(count), "first": first, "skip": skip,
                               "lighting": lighting,
                               "height_scale": hs}}
    (out / f"manifest-shard{i}of{n}.json").write_text(json.dumps(shard_manifest, indent=1))
    return merge_manifests(out, spec)


def merge_manifests(out: Path, spec: SetSpec) -> dict:
    """Merge every ``manifest-shard*.json`` under ``out`` into ``metadata.json`` (TransCG keys plus
    counts and statistics under ``"fusegrasp"``)."""
    scenes, objects, bgs, arts, secs, shards = {}, {}, {}, {}, 0.0, []
    height_scale = None
    for f in sorted(out.glob("manifest-shard*.json")):
        m = json.loads(f.read_text())
        height_scale = m.get("plan", {}).get("height_scale")
        scenes.update({int(k): v for k, v in m["scenes"].items()})
        objects.update(m["objects"])
        bgs.update(m["backgrounds"])
        secs += m["seconds"]
        shards.append(m["shard"])
        for light, a in m["artifacts"].items():
            b = arts.setdefault(light, {"views": 0, "transparent_px": 0, "returned_px": 0, "wrong_px": 0})
            for k in b:
                b[k] += a[k]
    for a in arts.values():
        a["missing_share"] = 1 - a["returned_px"] / a["transparent_px"] if a["transparent_px"] else None
        a["wrong_share"] = a["wrong_px"] / a["returned_px"] if a["returned_px"] else None
    lights = {}
    for a_light, a in arts.items():
        lights[a_light] = a["views"]
    groups = {"normal": sum(v for k, v in lights.items() if LIGHTING[k].group == "normal"),
              "dim": sum(v for k, v in lights.items() if LIGHTING[k].group == "dim")}
    obj_counts: dict = {}
    for names in objects.values():
        for nm in names:
            obj_counts[nm] = obj_counts.get(nm, 0) + 1
    bg_counts: dict = {}
    for b in bgs.values():
        bg_counts[b] = bg_counts.get(b, 0) + 1
    extra = {"set": spec.name, "views": int(sum(scenes.values())), "scenes": len(scenes), "lighting_views": lights,
             "groups": groups, "backgrounds": bg_counts, "objects": obj_counts, "artifacts": arts,
             "generation_seconds_summed": secs, "shards_present": shards, "radar": spec.radar,
             "height_scale": height_scale}
    return write_top_metadata(out, scenes_by_split={spec.split: list(scenes)}, views_per_scene=scenes,
                              intrinsics=D435_COLOR_640.scaled(*spec.size), extra=extra)


def _planes_current(path: Path) -> bool:
    """Does the ``radar_planes1.npz`` at ``path`` hold the planes of ``RADAR_PLANES_M``?"""
    try:
        with np.load(path) as z:
            hs = z["heights_m"]
    except Exception as exc:           # not an npz, or no heights in it
        raise ValueError(f"{path}: unreadable focus planes ({type(exc).__name__}: {exc}); "
                         "delete the file and run add-height again to remake it") from exc
    return hs.shape == (len(RADAR_PLANES_M),) and bool(np.allclose(hs, RADAR_PLANES_M, atol=1e-4))


def add_height_channel(root, *, shard: tuple[int, int] = (0, 1), workers: int = 2, force: bool = False,
                       views_limit: int | None = None, progress: bool = True, cache=None) -> dict:
    """Write the radar height channel (``radar_height1.npy``) and the focus planes it is made from
    (``radar_planes1.npz``) into the views of an existing fast-path set, as ``generate`` now writes
    them for new sets (same focus banks, same per-scene noise stream, so the result is the same).
    Views that have both files already are skipped (resume) unless ``force``; a view with one of them
    gets the other; a view whose planes lie at other heights than ``RADAR_PLANES_M`` (a set made before
    they changed) gets both anew. ``views_limit``: only the first N views (as ``train --limit2 N``
    reads them). Returns counts (``written``, ``skipped``)."""
    from tqdm import tqdm

    from ..radar_image.zstack import fast_stack
    from ..rgbd.camera import CameraPose
    from ..scenes import TabletopScene
    from .io import scan_dataset, write_radar_height, write_radar_planes

    root = Path(root)
    meta = json.loads((root / "metadata.json").read_text())
    fg = meta.get("fusegrasp", {})
    set_name = fg.get("set")
    if set_name not in SET_SEEDS or not fg.get("radar"):
        raise ValueError(f"{root}: not a generated set with radar (metadata set {set_name!r}, radar {fg.get('radar')!r})")
    split = SETS[set_name].split
    views, _, problems = scan_dataset(root, split)
    if problems:
        raise ValueError(f"{root}: {problems[0]}")
    if views_limit is not None:
        views = views[:views_limit]
    i, n = shard
    rad = None
    counts = {"written": 0, "skipped": 0}
    planes_of: dict = {}
    for v in tqdm(views, desc=f"height channel {root.name} {i}/{n}", unit="view", disable=not progress):
        v = Path(v)
        sid = int(v.parent.name.removeprefix("scene"))
        if (sid - 1) % n != i:
            continue
        need = [f for f in ("radar_height1.npy", "radar_planes1.npz") if force or not (v / f).is_file()]
        if not need and not _planes_current(v / "radar_planes1.npz"):
            need = ["radar_height1.npy", "radar_planes1.npz"]     # planes at other heights: both are stale
        if not need:
            counts["skipped"] += 1
            continue
        lab = json.loads((v / "labels1.json").read_text())
        if lab.get("radar", {}).get("path") != "fast":
            raise ValueError(f"{v}: radar from the {lab.get('radar', {}).get('path')!r} path; only fast-path sets "
                             "can take the channel afterwards (regenerate a full-path set)")
        if rad is None:
            rad = _Radar("fast", root, workers, cache=cache)
        if sid not in planes_of:       # the views of one scene share its scan
            scene = TabletopScene.from_dict(lab["scene"])
            planes_of = {sid: fast_stack(scene, rad.cfg, rad.banks, height_rng(SET_SEEDS[set_name], sid))}
        pose = CameraPose(np.array(lab["camera_pose"]["R_wc"]), np.array(lab["camera_pose"]["position_m"]))
        height, stack = rad.height_view(planes_of[sid], np.load(v / "radar1.npy"), pose)
        if "radar_height1.npy" in need:
            write_radar_height(v, height)
        if "radar_planes1.npz" in need:
            write_radar_planes(v, *stack)
        counts["written"] += 1
        if counts["written"] == 1:       # the training loader's in-memory caches of this set are stale now
            for c in (root / "_cache").glob("depthset-*.npz"):
                c.unlink()
    return counts
