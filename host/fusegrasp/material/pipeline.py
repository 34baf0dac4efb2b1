"""``fusegrasp material``: a recorded scan and camera capture → each object's material, confidence and
grip force (docs/material.md §5).

scan + background + calibration ─ session_aperture ─ radar_evidence ─┬─ depth network → completed depth
capture (colour, depth, pose) ───────────────────────────────────────┘   find_objects → features
                                                                          → classifier → grip_force
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from .force import ForceError, GripForce, grip_force
from .model import CLASSES
from .objects import find_objects, feature_vector, object_features
from .radar import STACK_HEIGHTS_M, radar_evidence

log = logging.getLogger(__name__)

__all__ = ["MaterialObject", "MaterialResult", "identify_capture", "identify_session", "check_model_raster"]


@dataclass
class MaterialObject:
    bbox: tuple                  # (u0, v0, u1, v1) in the 320 × 240 colour frame the networks see
    material: str
    confidence: float
    probs: dict
    force: GripForce
    evidence: dict               # the features the classifier read

    def to_dict(self) -> dict:
        return {"bbox": [int(v) for v in self.bbox], "material": self.material, "confidence": float(self.confidence),
                "force_n": self.force.force_n, "force_refused": self.force.refused, "probs": self.probs, "grip": self.force.to_dict(),
                "evidence": {k: float(v) for k, v in self.evidence.items()}}


@dataclass
class MaterialResult:
    objects: list
    capture: object
    evidence: object             # RadarEvidence
    depth_m: np.ndarray
    timings_s: dict = field(default_factory=dict)


def check_model_raster(model, cfg) -> None:
    """A model trained on scans of another raster, profile or gate is refused (its manifest's
    ``training.raster``, :func:`fusegrasp.radar.full_scale.raster_fingerprint`)."""
    from ..radar.full_scale import raster_fingerprint

    want = (model.manifest.get("training") or {}).get("raster")
    now = raster_fingerprint(cfg)
    if want is not None:
        diff = {k: (want.get(k), v) for k, v in now.items() if want.get(k) != v}
        if diff:
            raise ValueError(f"{model.path}: trained on scans of another configuration ("
                             + ", ".join(f"{k}: {a} then, {b} now" for k, (a, b) in diff.items()) + ")")


def identify_capture(scan, capture, calibration, model, depth_model, *, background, cfg) -> MaterialResult:
    """Objects, classes and forces of ``capture`` with the radar of ``scan`` (``cfg``: the configuration
    whose gripper limits and grip policy the forces obey)."""
    import time

    from ..infer import prepare_inputs, stack_inputs
    from ..infer.preprocess import IMAGE_SIZE
    from ..radar.full_scale import full_scale_for
    from ..radar.imaging import session_aperture

    if model is not None:           # None: objects found but not classified (see below)
        if model.kind not in ("radar", "radar_rgb"):
            raise ValueError(f"{model.path}: a {model.kind!r} model; `fusegrasp material` runs the radar models "
                             "(radar or radar_rgb)")
        check_model_raster(model, scan.config)
    full_scale = full_scale_for(calibration, scan.config)
    if background is None:
        raise ValueError("the material models were trained on table-cancelled radar images: give the empty table's "
                         "scan (--background, the same raster)")
    t = {}
    t0 = time.perf_counter()
    ap = session_aperture(scan, calibration=calibration, background=background)
    ev = radar_evidence(ap, K=capture.K, image_size=IMAGE_SIZE, R_wc=capture.R_wc, position_m=capture.position_m,
                        full_scale=full_scale, cfg=scan.config, bands=model is not None)
    t["image"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    x = prepare_inputs(capture.rgb, capture.depth_m, **ev.net_inputs)
    depth = depth_model.predict_inputs(stack_inputs([x]))[0]
    t["depth"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    dets = find_objects(depth, capture.depth_m, capture.K, capture.R_wc, capture.position_m, ev.stack_db,
                        table_size_m=cfg.workspace.table_size_m)
    objs = []
    if dets and model is None:
        # no classifier for this raster: every object is "unknown" and gets the low-confidence rule (the
        # plastic force, a test lift, the glass force if the width shows slip)
        for d in dets:
            f = object_features(d, rgb=capture.rgb, depth_raw=capture.depth_m, depth=depth, K=capture.K,
                                R_wc=capture.R_wc, position_m=capture.position_m, stack_db=ev.stack_db,
                                bands_db=ev.bands_db, radar_top_m=ev.net_inputs["radar_height_m"],
                                heights_m=STACK_HEIGHTS_M)
            where = f"object at {list(map(int, d.bbox))}"
            try:
                force = grip_force("plastic", 0.0, f["diameter_cm"] / 100, max(f["height_m"], 0.01), cfg)
            except ForceError as exc:
                log.warning("%s: %s", where, exc)
                force = GripForce("unknown", None, None, None, None, False, None, "", refused=f"{where}: {exc}")
            objs.append(MaterialObject(d.bbox, "unknown", 0.0, {}, force, {}))
    elif dets:
        feats = [object_features(d, rgb=capture.rgb, depth_raw=capture.depth_m, depth=depth, K=capture.K,
                                 R_wc=capture.R_wc, position_m=capture.position_m, stack_db=ev.stack_db,
                                 bands_db=ev.bands_db, radar_top_m=ev.net_inputs["radar_height_m"],
                                 heights_m=STACK_HEIGHTS_M) for d in dets]
        probs = model.predict(np.stack([feature_vector(f, model.kind) for f in feats]))
        for d, f, p in zip(dets, feats, probs):
            k = int(np.argmax(p))
            mat = CLASSES[k]
            where = f"object at {list(map(int, d.bbox))}"
            try:
                force = grip_force(mat, float(p[k]), f["diameter_cm"] / 100, max(f["height_m"], 0.01), cfg)
            except ForceError as exc:
                # no force the gripper can give holds it: the object gets none (the grasp step skips it)
                log.warning("%s: %s", where, exc)
                force = GripForce(mat, None, None, None, None, False, None, "", refused=f"{where}: {exc}")
            objs.append(MaterialObject(d.bbox, mat, float(p[k]), {c: float(v) for c, v in zip(CLASSES, p)}, force,
                                       {n: f[n] for n in model.features}))
    t["material"] = time.perf_counter() - t0
    return MaterialResult(objs, capture, ev, depth, t)


def identify_session(scan, calibration, model, depth_model, *, capture_session=None, index: int = -1,
                     background=None, cfg=None, mount=None) -> MaterialResult:
    """:func:`identify_capture` of the ``index``-th colour frame of ``capture_session`` (default: the scan)."""
    from ..infer.capture import capture_from_session

    cap = capture_from_session(capture_session if capture_session is not None else scan, index=index, mount=mount)
    return identify_capture(scan, cap, calibration, model, depth_model, background=background,
                            cfg=cfg if cfg is not None else scan.config)


def overlay_png(result: MaterialResult, path, title: str = "") -> None:
    """The radar evidence (peak over the z-stack, dB of full scale) and the colour frame, each object boxed
    and labelled with its class, confidence and force."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    colour = {"glass": "deepskyblue", "plastic": "orange", "opaque": "lightgrey"}
    ev = result.evidence
    fig, axs = plt.subplots(1, 2, figsize=(10, 3.9))
    im = axs[0].imshow(np.where(ev.valid, ev.stack_db.max(0), np.nan), vmin=-60, vmax=0, cmap="inferno",
                       extent=(0, 320, 240, 0))
    fig.colorbar(im, ax=axs[0], fraction=0.035, label="dB of full scale (peak over 0–15 cm)")
    axs[1].imshow(result.capture.rgb)
    for ax in axs:
        for o in result.objects:
            u0, v0, u1, v1 = o.bbox
            c = colour[o.material]
            ax.add_patch(Rectangle((u0, v0), u1 - u0, v1 - v0, fill=False, ec=c, lw=1.5))
            f = "—" if o.force.force_n is None else f"{o.force.force_n:.0f} N" + (" test lift" if o.force.test_lift else "")
            ax.text(u0, max(v0 - 3, 8), f"{o.material} {o.confidence:.2f} {f}", color=c, fontsize=7,
                    bbox=dict(fc="black", alpha=0.5, lw=0, pad=1))
        ax.set_xlim(0, 320)
        ax.set_ylim(240, 0)
        ax.axis("off")
    axs[0].set_title("radar (camera view)", fontsize=8)
    axs[1].set_title("colour", fontsize=8)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
