"""The host's own pipeline as a trial policy: the rig's recordings of the table → the host's radar
imaging, depth, material and grip force, grasp network and grasp choice → one :class:`GraspPlan`.

What differs between the pipelines compared is only the depth the material and grasp steps get:

* ``fused``: the shipped radar + RGB-D model (``fusegrasp.onnx``), as ``fusegrasp run`` uses it;
* ``camera_cvae``: the shipped camera-only CVAE (``camera_cvae.onnx``) on the same capture;
* ``raw``: the camera's raw depth as it is (holes and all);
* ``truth_depth``: the true depth rendered for the same view — an upper bound of the depth, the rest of the
  pipeline (objects, material, grasp network) unchanged.

Every pipeline images the same scan for the material step, and its force is the material module's
(``fusegrasp.material.force`` through the configuration's ``[grip]``), or one fixed force (the ablation).
A policy of this module sees nothing of the physics: only the recordings (:mod:`.sensors`), as the robot
does; the trial itself decides which object an attempt was on and how it ended.
"""
from __future__ import annotations

import math
import time
import warnings

import numpy as np

from .policies import GraspPlan

__all__ = ["PipelinePolicy", "DEPTH_PIPELINES"]

#: depth pipeline → the shipped depth model it runs (None: the depth is given, not completed)
DEPTH_PIPELINES = {"fused": "fusegrasp", "camera_cvae": "camera_cvae", "raw": None, "truth_depth": None}


class _GivenDepth:
    """Stands in for a depth model where the depth is given (raw sensor or truth)."""

    def __init__(self, depth_m):
        self.depth_m = np.nan_to_num(np.asarray(depth_m, np.float32))

    def predict_inputs(self, batch) -> np.ndarray:
        return self.depth_m[None]


class PipelinePolicy:
    """``policy(view) -> GraspPlan | None`` through the host pipeline on ``view.sensors``' recordings.

    ``depth``: one of :data:`DEPTH_PIPELINES`; ``material_model``: ``"shipped"`` (the radar + RGB model, for
    the full raster it was trained on), ``"none"`` (objects found, not classified: the low-confidence grip
    rule — for a reduced raster) or a path; ``fixed_force_n``: one force for every object (the ablation)."""

    needs_sensors = True

    def __init__(self, cfg, depth: str = "fused", *, material_model: str = "shipped",
                 fixed_force_n: float | None = None, max_tries: int = 3):
        from fusegrasp.grasp.model import load_grasp_model
        from fusegrasp.infer.runtime import load_depth_model, load_named
        from fusegrasp.material.model import load_material_model
        from fusegrasp.models import shipped_model

        if depth not in DEPTH_PIPELINES:
            raise ValueError(f"unknown depth pipeline {depth!r} (known: {', '.join(DEPTH_PIPELINES)})")
        self.cfg, self.depth, self.fixed, self.max_tries = cfg, depth, fixed_force_n, int(max_tries)
        name = DEPTH_PIPELINES[depth]
        self.depth_model = None if name is None else load_named(shipped_model(name), load_depth_model, "depth model")
        self.grasp_model = load_named(shipped_model("grasp"), load_grasp_model, "grasp model")
        if material_model == "none":
            self.material_model = None
        else:
            path = shipped_model("material_radar_rgb") if material_model == "shipped" else material_model
            self.material_model = load_named(path, load_material_model, "material model")
        self.name = depth if fixed_force_n is None else f"{depth}_fixed_{fixed_force_n:g}N"
        self.log: list[dict] = []          # per call this scene: what the pipeline saw and decided
        self.start_scene()

    def start_scene(self) -> None:
        """Forget the last scene's tries (a new table)."""
        from fusegrasp.run.choice import TriedObjects

        self.tried = TriedObjects()
        self.log = []
        self._last = None

    def attempt_ended(self, outcome: str) -> None:
        """What the robot learns of its last grasp (the gripper's reading: held or not), as the run does."""
        if self._last is not None:
            self.tried.record(self._last[0], self._last[1], outcome == "lifted")
            self._last = None

    def __call__(self, view) -> GraspPlan | None:
        from fusegrasp.grasp.cli import grasps_for
        from fusegrasp.infer.capture import capture_from_session
        from fusegrasp.material.pipeline import identify_capture
        from fusegrasp.run.choice import choose_grasp, object_geometry
        from fusegrasp.run.config import RunSettings
        from fusegrasp.session import open_session

        rec = view.record()
        t0 = time.perf_counter()
        with warnings.catch_warnings():     # the trial rig renders from the configuration's mount: it is exact
            warnings.filterwarnings("ignore", message="the camera mount is the configuration's placeholder")
            cap = capture_from_session(open_session(rec.capture_path))
        dm = self.depth_model
        if dm is None:
            dm = _GivenDepth(cap.depth_m if self.depth == "raw" else rec.truth_depth())
        res = identify_capture(open_session(rec.scan_path), cap, rec.calibration, self.material_model, dm,
                               background=open_session(rec.empty_path), cfg=self.cfg)
        ok, _refused, _maps = grasps_for(res.depth_m, cap.rgb, cap.K, cap.R_wc, cap.position_m, self.grasp_model,
                                         self.cfg, top_k=20, candidates=40)
        geoms = [object_geometry(o, res.depth_m, cap.K, cap.R_wc, cap.position_m) for o in res.objects]
        rs = RunSettings()
        targets = ("glass", "plastic", "unknown") if self.material_model is None else ("glass", "plastic")
        chosen, cands = choose_grasp(res, ok, geoms, self.tried, targets=targets,
                                     clearance_m=rs.clearance_m, least_force_n=float(self.cfg.gripper.force_n[0]),
                                     max_tries=self.max_tries, fixed_force_n=self.fixed)
        entry = {"recording": rec.key, "reused_recording": rec.reused, "objects_found": len(res.objects),
                 "materials": [o.material for o in res.objects], "grasps_checked": len(ok),
                 "compute_s": round(time.perf_counter() - t0, 2)}
        self.log.append(entry)
        if chosen is None:
            whys = sorted({c["why"] for c in cands if c["why"]})
            entry["why"] = "; ".join(whys) or ("no object found" if not res.objects else "no grasp proposed")
            return None
        idx, g, force = chosen
        o = res.objects[idx]
        force = float(self.fixed) if self.fixed is not None else float(force)
        regrasp = o.force.regrasp_force_n if (self.fixed is None and o.force.test_lift) else None
        opening = float(min(self.cfg.gripper.opening_m[1], g.opening_m + 0.02))     # as the run opens
        self._last = (geoms[idx]["centre_m"], g)
        return GraspPlan(tuple(float(v) for v in g.position_m), math.radians(g.yaw_deg), opening,
                         float(self.cfg.gripper.opening_m[0]), force, None, o.material, "",
                         f"{self.depth}: {o.material} ({o.confidence:.2f}) at {np.round(geoms[idx]['centre_m'][:2], 3).tolist()}"
                         f" m, quality {g.quality:.2f}, {force:.1f} N"
                         + (f", test lift, {regrasp:.1f} N on slip" if regrasp is not None else ""),
                         regrasp_force_n=None if regrasp is None else float(regrasp))
