"""What the rig's sensors record of the trial table as the physics left it: a camera capture from the
observation pose and a full simulated radar scan, as session files the host reads like a real rig's.

The table is the generator's scene with each remaining object where the physics has it (its base centre
and yaw; an object tipped over is taken off the table by the trial, see docs/trials.md). The capture is
rendered by the generator for the scene's lighting and written as ``fusegrasp record`` writes a camera;
the scan is the simulator's full serpentine scan of the same table (a minute on two cores), written as a
scan session, which the host images itself. One empty-table scan and one ideal calibration serve every
scene.

Recordings are cached on disk under the table's state (the objects' names, places and yaws at 0.5 mm
and 0.5°): the pipelines compared on a scene share its first recordings, and a pipeline whose attempt
moved nothing gets the same recordings again instead of a new scan ("scans reused only for identical
arm poses and an unchanged scene").
"""
from __future__ import annotations

import hashlib
import json
import math
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

__all__ = ["TrialSensors", "Recording", "OFF_TABLE_Z_M", "standing_objects"]

#: an object whose base is this far below the table top has fallen off
OFF_TABLE_Z_M = -0.05


class Recording:
    """One observation of the table: the capture and scan sessions, the empty table's scan, the calibration
    and, for the ground-truth depth pipeline only, the true depth rendered at the depth model's size."""

    def __init__(self, capture_path: Path, scan_path: Path, empty_path: Path, calibration, truth_depth_path: Path,
                 key: str, reused: bool):
        self.capture_path, self.scan_path, self.empty_path = capture_path, scan_path, empty_path
        self.calibration = calibration
        self.truth_depth_path = truth_depth_path
        self.key, self.reused = key, reused

    def truth_depth(self) -> np.ndarray:
        return np.load(self.truth_depth_path)


def _yaw(quat_wxyz) -> float:
    w, x, y, z = quat_wxyz
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def standing_objects(scene, physics) -> list:
    """(index, placed object) of every object of ``scene`` still on the table, at its base centre and yaw
    in ``physics`` (what the generator can render: objects drawn upright)."""
    out = []
    for i, o in enumerate(scene.objects):
        if i in physics.removed:
            continue
        p, q = physics.object_pose(i)
        if p[2] < OFF_TABLE_Z_M:
            continue
        out.append((i, replace(o, centre_xy_m=(float(p[0]), float(p[1])), yaw_rad=float(_yaw(q)))))
    return out


class TrialSensors:
    """Camera and radar of the trial rig for one scene (see the module docstring).

    ``cache``: the folder shared by every pipeline of a trial run (``OUT/_recordings``)."""

    def __init__(self, scene, cfg, cache, *, seed: int, workers: int = 2, observation_m=None):
        from fusegrasp.run.config import RunSettings

        self.scene, self.cfg, self.seed, self.workers = scene, cfg, int(seed), int(workers)
        self.cache = Path(cache)
        self.observation_m = tuple(observation_m or RunSettings().observation_m)
        self.quat = (1.0, 0.0, 0.0, 0.0)               # the reference orientation: radar and camera look down
        self.scans = 0                                  # scans this scene's trials simulated (not reused)
        self._calibration = None

    # ------------------------------------------------------------------ the table as it is
    def table(self, physics) -> "object":
        """The generator's scene with the objects still on the table where the physics has them."""
        return replace(self.scene, objects=tuple(o for _, o in standing_objects(self.scene, physics)))

    def _key(self, table) -> str:
        from fusegrasp.config import dumps_config

        objs = [(o.spec.name, round(o.centre_xy_m[0] / 5e-4), round(o.centre_xy_m[1] / 5e-4),
                 round(math.degrees(o.yaw_rad) / 0.5)) for o in table.objects]
        text = json.dumps({"cfg": dumps_config(self.cfg), "seed": self.seed, "objects": objs,
                           "obs": self.observation_m}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    # ------------------------------------------------------------------ the rig's files
    def calibration(self):
        from ..rig_files import ideal_calibration
        from ..sim import HardwareErrors

        if self._calibration is None:       # the radar–arm latency known, as a calibration measures it
            self._calibration = ideal_calibration(self.cfg, latency_s=HardwareErrors().clocks.radar_arm_latency_s,
                                                  source="trial rig (ideal channels)")
        return self._calibration

    def empty_table(self) -> Path:
        """The empty table's scan with this rig (made once for the whole trial folder)."""
        from fusegrasp.config import dumps_config

        from ..sim import HardwareErrors, Scene, Table, simulate_scan, write_session

        key = hashlib.sha256(dumps_config(self.cfg).encode()).hexdigest()[:12]
        path = self.cache / f"empty-{key}.mcap"
        if not path.is_file():
            path.parent.mkdir(parents=True, exist_ok=True)
            res = simulate_scan(self.cfg, Scene(table=Table()), errors=HardwareErrors(),
                                rng=np.random.default_rng(8), workers=self.workers)
            tmp = path.with_suffix(".part.mcap")
            write_session(res, tmp, metadata={"source": "trial rig: the empty table"})
            tmp.replace(path)
        return path

    def record(self, physics) -> Recording:
        """The capture and scan of the table as the physics has it now (from the cache when the same)."""
        table = self.table(physics)
        key = self._key(table)
        d = self.cache / f"seed_{self.seed:04d}" / key
        cap, scan, truth = d / "capture.mcap", d / "scan.mcap", d / "truth_depth.npy"
        reused = cap.is_file() and scan.is_file() and truth.is_file()
        if not reused:
            d.mkdir(parents=True, exist_ok=True)
            self._render(table, cap, truth, key)
            self._scan(table, scan, key)
            self.scans += 1
        return Recording(cap, scan, self.empty_table(), self.calibration(), truth, key, reused)

    def _rng(self, key: str, what: str) -> np.random.Generator:
        return np.random.default_rng([self.seed, int(key[:8], 16), len(what)])

    def _render(self, table, cap_path: Path, truth_path: Path, key: str) -> None:
        from fusegrasp.infer import camera_pose
        from fusegrasp.infer.preprocess import IMAGE_SIZE

        from ..rgbd.camera import D435_COLOR_640, CameraPose
        from ..rgbd.depth_sensor import raw_depth
        from ..rgbd.render import expose, render_view
        from ..rig_files import write_capture
        from ..scenes import LIGHTING, background_texture

        rng = self._rng(key, "camera")
        with warnings.catch_warnings():     # the trial rig's mount is exact: the configuration's own
            warnings.filterwarnings("ignore", message="the camera mount is the configuration's placeholder")
            R_wc, pos = camera_pose(self.observation_m, self.quat, self.cfg.camera)
        pose = CameraPose(np.asarray(R_wc), np.asarray(pos))
        tex = background_texture(table.background, np.random.default_rng(table.texture_seed),
                                 size_m=table.table_size_m[0])
        light = LIGHTING[table.lighting]
        intr = D435_COLOR_640
        view = render_view(table, intr, pose, texture=tex)
        rgb, _ = expose(view.radiance, light, rng, fx_px=intr.fx)
        raw = raw_depth(view, light, rng, rgb=rgb)
        gt = render_view(table, intr.scaled(*IMAGE_SIZE), pose, texture=tex)
        tmp = truth_path.with_suffix(".part.npy")
        np.save(tmp, np.nan_to_num(gt.depth_gt_m).astype(np.float32))
        tmp.replace(truth_path)
        intr_d = {"width": intr.width, "height": intr.height, "fx": intr.fx, "fy": intr.fy, "ppx": intr.ppx,
                  "ppy": intr.ppy}
        tmp = cap_path.with_suffix(".part.mcap")
        write_capture(tmp, self.cfg, intr_d, rgb, raw, self.observation_m, self.quat)
        tmp.replace(cap_path)

    def _scan(self, table, scan_path: Path, key: str) -> None:
        from ..sim import HardwareErrors, simulate_scan, write_session

        t0 = time.monotonic()
        res = simulate_scan(self.cfg, table.to_radar_scene(table=True), errors=HardwareErrors(),
                            rng=self._rng(key, "radar"), workers=self.workers)
        tmp = scan_path.with_suffix(".part.mcap")
        write_session(res, tmp, metadata={"source": f"trial rig: scene {self.seed}, {len(table.objects)} object(s)",
                                          "simulated_s": f"{time.monotonic() - t0:.1f}"})
        tmp.replace(scan_path)
