"""Material sets: tabletop scenes whose transparent objects' walls, tints and haze are drawn per object,
imaged by the **full** radar path and the host's own steps (docs/material.md §3).

Every scene is one file ``sceneN.npz`` (+ ``sceneN.json``, its truth) holding what the host's material
step sees: the 320 × 240 colour and raw depth, the depth completed by the shipped networks (RGB-D +
radar and camera-only), and the radar evidence of :func:`fusegrasp.material.radar.radar_evidence`
made from a simulated 161 × 88 scan through :func:`fusegrasp.radar.imaging.session_aperture`; the
instance map is truth, for scoring only. Scene ``k`` of a set is drawn from
``SeedSequence([set_seed, k])``; a run skips the scenes already written, so a stopped run resumes.

What the draws are made to avoid (the issue's "data that does not give the answer away"):

* wall thicknesses per object from class ranges that overlap (:data:`WALLS_M`);
* tint and haze per object from one distribution for both classes (:func:`draw_appearance`);
* held-out look-alike pairs, held-out backgrounds, random placement, yaw, height and camera tilt,
  opaque distractors and the four lighting scenes;
* residual calibration errors of a "rig" (channel gain and phase residuals, the calibration's full
  scale off by up to ±2 dB) and 0.1–0.5 mm of radar position noise per scan.
"""
from __future__ import annotations

import json
import os
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

__all__ = ["SET_SEEDS", "WALLS_M", "RigErrors", "rig_errors", "draw_object", "draw_scene", "generate_material_set"]

SET_SEEDS = {"train": 4004, "test": 5005}
#: hollow walls (m) per class: glass 0.8–5 mm (thin-walled glassware near 1 mm exists beside pressed
#: bowls of 5 mm), thin-wall packaging plastics 0.3–1.5 mm, and rigid PMMA / polycarbonate tumblers and
#: boxes 1.5–4 mm (docs/references.md, "Wall thicknesses of the material sets")
WALLS_M = {"glass": (0.8e-3, 5.0e-3), "plastic_thin": (0.3e-3, 1.5e-3), "plastic_rigid": (1.5e-3, 4.0e-3)}
RIGID_PLASTICS = ("pmma", "polycarbonate")
#: share of plastic hollow objects drawn as rigid PMMA / polycarbonate
RIGID_SHARE = 0.4
#: the catalogue height of every object is stretched by a factor from this range (within 3–15 cm)
HEIGHT_FACTOR = (0.75, 1.3)
N_RIGS = 3
DISTRACTOR_PROB = 0.3


@dataclass(frozen=True)
class RigErrors:
    """What a calibration leaves uncorrected on one rig."""
    channel_gain: tuple            # 8 complex residual gains
    full_scale_error_db: float     # the calibration's full scale reads this many dB off the truth


def rig_errors(set_name: str, rig: int) -> RigErrors:
    """Residual errors of rig ``rig`` of a set: 0.3 dB and 5° rms per channel, full scale uniform ±2 dB."""
    rng = np.random.default_rng(np.random.SeedSequence([SET_SEEDS[set_name], 999, rig]))
    amp = 10 ** (rng.normal(0, 0.3, 8) / 20)
    ph = np.radians(rng.normal(0, 5.0, 8))
    return RigErrors(tuple(complex(a * np.exp(1j * p)) for a, p in zip(amp, ph)), float(rng.uniform(-2, 2)))


def draw_appearance(rng: np.random.Generator) -> tuple[tuple, float]:
    """(absorption per metre R, G, B; haze) of one transparent object, the same law for both classes:
    a random hue at a random strength (0–12 /m, clear to a visible tint over a few cm of path) and,
    for half the objects, a haze up to 0.3 (frosted or scuffed)."""
    hue = rng.dirichlet(np.ones(3))
    strength = rng.uniform(0, 12.0)
    absorption = tuple(float(v) for v in 0.5 + strength * 3 * hue)
    haze = float(rng.uniform(0, 0.3)) if rng.random() < 0.5 else 0.0
    return absorption, haze


def draw_object(spec, rng: np.random.Generator):
    """The catalogue object ``spec`` with its wall, height and appearance drawn; (spec, draws dict)."""
    from .scenes.catalogue import with_height

    material, wall = spec.material, spec.wall_m
    kind = "solid"
    if spec.wall_m is not None:
        if spec.label == "glass":
            kind = "glass"
        elif rng.random() < RIGID_SHARE:
            kind, material = "plastic_rigid", str(rng.choice(RIGID_PLASTICS))
        else:
            kind = "plastic_thin"
        lo, hi = WALLS_M[kind]
        dims = [spec.radius_m, spec.bottom_radius_m] if spec.size_m is None else list(spec.size_m[:2])
        hi = min(hi, 0.25 * min(d for d in dims + [spec.top_m] if d > 0))
        wall = float(np.exp(rng.uniform(np.log(lo), np.log(max(hi, lo * 1.01)))))
    top = float(np.clip(spec.top_m * rng.uniform(*HEIGHT_FACTOR), 0.025, 0.15))
    absorption, haze = draw_appearance(rng)
    out = replace(spec, material=material, wall_m=wall, absorption_per_m=absorption, haze=haze)
    out = with_height(out, max(top, 2.5 * (wall or 0.0)))
    return out, {"wall_kind": kind, "wall_m": wall, "material": material, "top_m": out.top_m,
                 "absorption_per_m": list(absorption), "haze": haze}


def draw_scene(set_name: str, sid: int):
    """(TabletopScene, per-object draws, rng) of scene ``sid`` of a material set."""
    from .scenes import LIGHTING, TEST_BACKGROUNDS, TRAIN_BACKGROUNDS, catalogue_split
    from .scenes.catalogue import material_pairs
    from .scenes.placement import PlacedObject, TabletopScene, objects_overlap

    split = "train" if set_name == "train" else "test"
    rng = np.random.default_rng(np.random.SeedSequence([SET_SEEDS[set_name], sid]))
    pairs = material_pairs(split)
    opaque = catalogue_split(split, transparent=False)
    n = int(rng.integers(2, 5))
    picks = []
    for k in range(n):
        if k > 0 and rng.random() < DISTRACTOR_PROB:
            picks.append(opaque[int(rng.integers(len(opaque)))])
        else:
            picks.append(pairs[int(rng.integers(len(pairs)))][int(rng.integers(2))])
    placed, draws = [], []
    for spec in sorted(picks, key=lambda s: -s.footprint_radius_m):
        d = {"wall_kind": "opaque", "wall_m": spec.wall_m, "material": spec.material, "top_m": spec.top_m}
        if spec.transparent:
            spec, d = draw_object(spec, rng)
        for _ in range(200):
            r = spec.footprint_radius_m
            hx, hy = max(0.16 - r / 2, 0.0), max(0.12 - r / 2, 0.0)
            cand = PlacedObject(spec, (float(rng.uniform(-hx, hx)), float(rng.uniform(-hy, hy))),
                                float(rng.uniform(0, np.pi)))
            if not any(objects_overlap(cand, p, 0.01) for p in placed):
                placed.append(cand)
                draws.append(d)
                break
    bgs = TRAIN_BACKGROUNDS if split == "train" else TEST_BACKGROUNDS
    light = list(LIGHTING)[sid % len(LIGHTING)]
    scene = TabletopScene(tuple(placed), bgs[(sid // len(LIGHTING)) % len(bgs)], int(rng.integers(2**31)), light,
                          float(rng.uniform(0, 2 * np.pi)))
    return scene, draws, rng


class _Rig:
    """The radar side of one set: full scale, and per rig its errors and empty-table background scan."""

    def __init__(self, set_name: str, cache: Path, workers: int):
        from fusegrasp.config import default_config

        from .radar_image.fast import PSFBank, make_psf_bank, radar_full_scale

        self.cfg, self.set_name, self.cache, self.workers = default_config(), set_name, cache, workers
        cache.mkdir(parents=True, exist_ok=True)
        bf = cache / "psf_bank_centre.npz"
        if not bf.is_file():
            bank = make_psf_bank(self.cfg, (0.0,), np.random.default_rng(7), workers=workers, node_step_m=None)
            tmp = cache / f"psf_bank_centre.{os.getpid()}.tmp.npz"
            bank.save(tmp)
            tmp.replace(bf)
        self.full_scale = radar_full_scale(PSFBank.load(bf))

    def errors(self, rig: int, position_noise_m: float):
        from .sim import HardwareErrors

        return HardwareErrors(channel_gain=rig_errors(self.set_name, rig).channel_gain,
                              position_noise_std_m=position_noise_m)

    def background(self, rig: int) -> Path:
        from .sim import Scene, simulate_scan, write_session

        p = self.cache / f"background_{self.set_name}_rig{rig}.mcap"
        if not p.is_file():
            rng = np.random.default_rng(np.random.SeedSequence([SET_SEEDS[self.set_name], 998, rig]))
            res = simulate_scan(self.cfg, Scene(), errors=self.errors(rig, 0.3e-3), rng=rng, workers=self.workers)
            tmp = p.with_suffix(f".{os.getpid()}.tmp.mcap")
            write_session(res, tmp)
            tmp.replace(p)
        return p


def _one_scene(set_name: str, sid: int, out: Path, rig: _Rig, models) -> dict:
    from fusegrasp.infer import prepare_inputs, stack_inputs
    from fusegrasp.material.radar import radar_evidence
    from fusegrasp.radar.imaging import session_aperture
    from fusegrasp.session import open_session

    from .rgbd.camera import D435_COLOR_640, capture_pose
    from .rgbd.depth_sensor import raw_depth
    from .rgbd.render import expose, render_view
    from .scenes import LIGHTING, background_texture
    from .sim import simulate_scan, write_session

    scene, draws, rng = draw_scene(set_name, sid)
    intr = D435_COLOR_640.scaled(320, 240)
    pose = capture_pose(0.6, rng=rng, xy_jitter_m=0.02, tilt_jitter_rad=0.03)
    tex = background_texture(scene.background, np.random.default_rng(scene.texture_seed), size_m=scene.table_size_m[0])
    view = render_view(scene, intr, pose, texture=tex)
    L = LIGHTING[scene.lighting]
    rgb, _ = expose(view.radiance, L, rng, fx_px=intr.fx)
    raw = raw_depth(view, L, rng, rgb=rgb)
    r = sid % N_RIGS
    noise = float(rng.uniform(0.1e-3, 0.5e-3))
    errs = rig.errors(r, noise)
    res = simulate_scan(rig.cfg, scene.to_radar_scene(table=True), errors=errs, rng=rng, workers=rig.workers)
    with tempfile.TemporaryDirectory(prefix="fg_mat_") as tmp:
        path = Path(tmp) / "scan.mcap"
        write_session(res, path)
        ap = session_aperture(open_session(path), background=open_session(rig.background(r)),
                              latency_s=errs.clocks.radar_arm_latency_s)
    fs_err = rig_errors(set_name, r).full_scale_error_db
    ev = radar_evidence(ap, K=intr.matrix, image_size=(320, 240), R_wc=pose.R_wc, position_m=pose.position_m,
                        full_scale=rig.full_scale * 10 ** (fs_err / 20), cfg=rig.cfg)
    x = prepare_inputs(rgb, raw, **ev.net_inputs)
    depths = {name: m.predict_inputs(stack_inputs([x]))[0]
              for name, m in models.items()}
    objs = []
    for k, (po, d) in enumerate(zip(scene.objects, draws)):
        objs.append({"index": k, "name": po.spec.name, "pair": po.spec.pair, "shape": po.spec.shape,
                     "class": po.spec.label if po.spec.transparent else "opaque", "transparent": po.spec.transparent,
                     "centre_xy_m": list(po.centre_xy_m), "yaw_rad": po.yaw_rad,
                     "pixels": int((view.instance == k).sum()), **d})
    labels = {"set": set_name, "scene": sid, "background": scene.background, "lighting": scene.lighting,
              "rig": r, "full_scale_error_db": fs_err, "position_noise_m": noise, "objects": objs}
    arrays = dict(rgb=rgb, depth_raw=raw.astype(np.float32), instance=view.instance.astype(np.int16),
                  K=intr.matrix, R_wc=np.asarray(pose.R_wc), position_m=np.asarray(pose.position_m),
                  **{f"depth_{n}": v.astype(np.float32) for n, v in depths.items()}, **ev.arrays())
    tmp = out / f"scene{sid}.{os.getpid()}.tmp.npz"
    np.savez_compressed(tmp, **arrays)
    (out / f"scene{sid}.json").write_text(json.dumps(labels, indent=1))
    tmp.replace(out / f"scene{sid}.npz")
    return labels


def generate_material_set(set_name: str, out, count: int, *, workers: int = 2, progress: bool = True) -> list[dict]:
    """Write scenes 1 … ``count`` of set ``'train'`` or ``'test'`` under ``out`` (those already there are
    kept); returns every scene's labels."""
    from tqdm import tqdm

    from fusegrasp.infer import load_depth_model
    from fusegrasp.models import shipped_model

    if set_name not in SET_SEEDS:
        raise ValueError(f"unknown material set {set_name!r}; known: {sorted(SET_SEEDS)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rig = _Rig(set_name, out / "_cache", workers)
    models = {"fused": load_depth_model(shipped_model("fusegrasp")),
              "camera": load_depth_model(shipped_model("camera_cvae"))}
    todo = [k for k in range(1, count + 1) if not (out / f"scene{k}.npz").is_file()]
    t0 = time.time()
    for sid in tqdm(todo, desc=f"material {set_name}", unit="scene", disable=not progress):
        _one_scene(set_name, sid, out, rig, models)
    labels = [json.loads((out / f"scene{k}.json").read_text()) for k in range(1, count + 1)]
    (out / "metadata.json").write_text(json.dumps({"set": set_name, "count": count, "full_scale": rig.full_scale,
                                                   "seconds_this_run": time.time() - t0}, indent=1))
    return labels


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description="generate a material set (full radar path; resumable)")
    ap.add_argument("set", choices=sorted(SET_SEEDS))
    ap.add_argument("--out", required=True)
    ap.add_argument("--count", type=int, required=True)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args(argv)
    labels = generate_material_set(a.set, a.out, a.count, workers=a.workers)
    n = sum(len(lb["objects"]) for lb in labels)
    print(f"{a.set}: {len(labels)} scenes, {n} objects under {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
