"""``fusegrasp run``: the whole cycle with the radar, the arm, the gripper and the camera (docs/run.md).

    check ─ observation pose ─ capture ─ scan (raster, radar) ─ z-stack ─ depth ─ material, force
          ─ grasp choice ─ pre-grasp ─ grasp ─ close (the material's force) ─ lift ─ drop pose ─ open
          ─ back to the observation pose ─ again, until no target is left or a limit is reached

Everything is checked before anything moves: the configuration, the rig's files (calibration with
the radar's full scale, the empty table's scan of the same raster), the three models, every pose of
the cycle and every raster waypoint. The devices are opened by URL (:func:`open_devices`), the same on
the robot and on the emulators (``--emulated`` only starts those and fills in their URLs).

Faults (docs/run.md's table) are handled here: a scan whose radar stalled or went away, or lost more
than ``run.max_lost_frames`` of its frames, is redone (``run.scan_retries``); an arm that refuses a
target ends that attempt (``out_of_workspace``) and the arm is stopped; an arm fault, a camera that
sends nothing, or a stop (Ctrl-C, SIGTERM) end the run with the arm halted, the gripper opened only
when the tool is over the drop zone, and the session closed readable. An object that slips is
re-imaged. Nothing recorded is lost: each scan and capture is its own file, copied into the run's
session as soon as it is complete.
"""
from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from ..links.errors import LinkError, LinkIOError, LinkTimeout
from ..memory import peak_rss_mb, rss_mb
from .choice import TriedObjects, choose_grasp, object_geometry

log = logging.getLogger("fusegrasp.run")

__all__ = ["RunPlan", "Devices", "Attempt", "RunSummary", "check_run", "open_devices", "run_cycle", "run_stages",
           "peak_rss_mb", "RunStopped"]

OUTCOMES = ("lifted", "missed", "collided", "slipped", "crushed", "toppled", "out_of_workspace", "aborted")


_WARM_UP_THREAD = "warm-stages"


class _NotFromWarmUp(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return record.threadName != _WARM_UP_THREAD


_NOT_WARM_UP = _NotFromWarmUp()


def quiet_warm_up_logs() -> None:
    """Drop the warm-up thread's records from every fusegrasp logger (the stages' modules are imported
    by then): what the stages say about the empty table is not about the table."""
    for name in [n for n in logging.root.manager.loggerDict if n.startswith("fusegrasp.")]:
        lg = logging.getLogger(name)
        if _NOT_WARM_UP not in lg.filters:
            lg.addFilter(_NOT_WARM_UP)


class RunStopped(Exception):
    """The run was stopped (Ctrl-C, SIGTERM) or met a fault it does not go on after."""


def _libc():
    import ctypes
    import ctypes.util

    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    except OSError:
        return None


def limit_arenas(n: int = 2) -> None:
    """Cap glibc's malloc arenas (one per thread by default: the link threads' arenas each keep freed
    memory); a no-op elsewhere."""
    libc = _libc()
    if libc is not None and hasattr(libc, "mallopt"):
        libc.mallopt(-8, int(n))          # M_ARENA_MAX


def release_memory() -> None:
    """Hand the heap's freed pages back to the system (glibc's malloc_trim): a stage's large
    temporaries (the z-stack's images) would otherwise stay in the resident set."""
    import gc

    gc.collect()
    libc = _libc()
    if libc is not None and hasattr(libc, "malloc_trim"):
        libc.malloc_trim(0)


#: where the memory goes: the resident set at the cycle's milestones (filled as the run passes them)
MEMORY: dict[str, float] = {}


def note_memory(where: str) -> None:
    MEMORY.setdefault(where, round(rss_mb(), 1))


@dataclass
class RunPlan:
    """What :func:`check_run` checked and loaded: the models, the rig's files, the moves."""
    rc: object
    depth_model: object
    material_model: object
    grasp_model: object
    calibration: object
    background: object
    waypoints: list
    poses: dict
    gripper_calibration: object = None        # fusegrasp.calib.GripperCalibration, or None


@dataclass
class Devices:
    radar: object
    arm: object
    camera: object                # a started camera pipeline
    camera_intrinsics: dict

    def close(self) -> None:
        for x in (self.radar, self.arm):
            if x is not None:
                try:
                    x.close()
                except Exception:      # noqa: BLE001 — closing everything else still
                    pass
        if self.camera is not None:
            try:
                self.camera.stop()
            except Exception:          # noqa: BLE001
                pass


@dataclass
class Attempt:
    material: str
    force_n: float | None
    outcome: str
    why: str = ""
    object_index: int = -1
    grasp: dict = field(default_factory=dict)
    scan: int = 0

    def to_dict(self) -> dict:
        return {"material": self.material, "force_n": self.force_n, "outcome": self.outcome, "why": self.why,
                "object": self.object_index, "scan": self.scan, "grasp": self.grasp}


@dataclass
class RunSummary:
    objects_found: int = 0
    attempts: list = field(default_factory=list)
    scans: list = field(default_factory=list)          # per scan: duration, frames, lost, objects, compute
    compute_s: dict = field(default_factory=dict)      # the first grasp's: image, depth, material, grasp
    first_grasp_compute_s: float | None = None         # end of scan to the first grasp command
    cycle_s: float = 0.0
    ended_by: str = ""
    faults: list = field(default_factory=list)
    session: str = ""
    dry_run: bool = False

    @property
    def scan_s(self) -> float | None:
        return self.scans[0]["scan_s"] if self.scans else None

    def to_json(self) -> dict:
        """docs/design.md §6 (``fusegrasp run``), with the per-scan and timing details after it."""
        return {"objects_found": self.objects_found,
                "attempts": [{"material": a.material, "force_n": a.force_n, "outcome": a.outcome, "why": a.why}
                             for a in self.attempts],
                "peak_rss_mb": round(peak_rss_mb(), 1), "scan_s": self.scan_s, "compute_s": self.compute_s,
                "first_grasp_compute_s": self.first_grasp_compute_s, "cycle_s": round(self.cycle_s, 3),
                "ended_by": self.ended_by, "memory_mb": dict(MEMORY), "scans": self.scans, "faults": self.faults, "session": self.session,
                "dry_run": self.dry_run, "attempt_details": [a.to_dict() for a in self.attempts]}

    def text(self) -> str:
        lines = [f"objects found: {self.objects_found}; grasps tried: {len(self.attempts)}; ended by {self.ended_by}"]
        for i, a in enumerate(self.attempts):
            f = "no force" if a.force_n is None else f"{a.force_n:.1f} N"
            lines.append(f"  attempt {i + 1} (scan {a.scan}, object {a.object_index}): {a.material}, {f} -> {a.outcome}"
                         + (f" ({a.why})" if a.why else ""))
        for s in self.scans:
            c = s.get("compute_s") or {}
            lines.append(f"  scan {s['scan']}: {s['scan_s']:.1f} s, {s['frames']} frames ({s['lost']} lost), "
                         f"{s.get('objects', 0)} object(s); compute " + ", ".join(f"{k} {v:.2f} s" for k, v in c.items()))
        if self.first_grasp_compute_s is not None:
            lines.append(f"end of scan to first grasp command: {self.first_grasp_compute_s * 1e3:.0f} ms")
        lines.append(f"cycle {self.cycle_s:.1f} s, peak RSS {peak_rss_mb():.0f} MB")
        for f in self.faults:
            lines.append(f"  fault: {f}")
        return "\n".join(lines)


def run_stages(plan, scan, cap, cfg):
    """The stages after a scan: imaging, depth, objects and materials (:func:`identify_capture`), then the
    grasp candidates. (result, grasps taken, grasps refused, compute seconds per stage)."""
    from ..grasp.cli import grasps_for
    from ..material.pipeline import identify_capture

    res = identify_capture(scan, cap, plan.calibration, plan.material_model, plan.depth_model,
                           background=plan.background, cfg=cfg)
    t1 = time.perf_counter()
    ok, refused, _maps = grasps_for(res.depth_m, cap.rgb, cap.K, cap.R_wc, cap.position_m, plan.grasp_model, cfg,
                                    top_k=20, candidates=40)
    compute = {"image": res.timings_s["image"], "depth": res.timings_s["depth"],
               "material": res.timings_s["material"], "grasp": time.perf_counter() - t1}
    return res, ok, refused, compute


# ---------------------------------------------------------------------------------------------- checks
def _model(path, shipped: str, loader, what: str):
    from ..infer.runtime import load_named
    from ..models import shipped_model

    return load_named(Path(path) if path else shipped_model(shipped), loader, what)


def check_run(rc) -> RunPlan:
    """Check and load everything before any link is opened: ValueError / ConfigError / ModelError name
    the file or key at fault."""
    from ..config import ConfigError

    note_memory("start")
    from ..grasp import load_grasp_model
    from ..infer import load_depth_model
    from ..links.arm import HOME_QUAT, check_grip, check_raster, check_target
    from ..material import load_material_model
    from ..material.pipeline import check_model_raster
    from ..radar.calibration import load_calibration
    from ..radar.full_scale import full_scale_for, raster_fingerprint
    from ..session import open_session

    note_memory("stage_modules_imported")
    cfg, r = rc.config, rc.run
    ws = cfg.workspace
    # poses first (cheap), then the files
    poses = {"observation": tuple(r.observation_m), "drop": tuple(r.drop_m)}
    for name, p in poses.items():
        check_target(p, ws, quat_wxyz=HOME_QUAT, speed_m_s=r.speed_m_s, label=f"run.{name}_m")
    if not r.drop_radius_m < math.hypot(ws.x_m[1] - ws.x_m[0], ws.y_m[1] - ws.y_m[0]):
        raise ConfigError("run.drop_radius_m", f"{r.drop_radius_m} m is larger than the workspace")
    d = np.hypot(*r.drop_m[:2])
    if d - r.drop_radius_m < min(ws.table_size_m) / 2 * 0.5:
        raise ConfigError("run.drop_m", f"the drop zone ({r.drop_radius_m} m about {list(r.drop_m)}) reaches into "
                                        f"the table's middle, where the objects are scanned")
    check_grip(cfg.gripper, width_m=cfg.gripper.opening_m[1], label="gripper full opening")
    waypoints = check_raster(cfg)
    # every file given is read (and refused, naming it) before what is missing is asked for
    # the models without onnxruntime's arena: the run holds three, and an arena keeps each one's largest
    # intermediates between the scans (≈ 30–40 MB of the peak, for a few ms more per inference)
    dm = _model(rc.path(r.depth_model), "fusegrasp", partial(load_depth_model, arena=False), "depth model")
    # "none": no classifier (a raster no shipped material model was trained on): objects are "unknown"
    mm = None if r.material_model == "none" else _model(rc.path(r.material_model), "material_radar_rgb",
                                                          load_material_model, "material model")
    gm = _model(rc.path(r.grasp_model), "grasp", partial(load_grasp_model, arena=False), "grasp model")
    if not r.calibration:
        raise ConfigError("run.calibration", "no calibration file given (`fusegrasp calibrate --reflector-edge`: "
                                             "the channels and the radar full scale)")
    if not r.background:
        raise ConfigError("run.background", "no scan of the empty table given (the same raster)")
    cal_path, bg_path = rc.path(r.calibration), rc.path(r.background)
    cal = load_calibration(cal_path)
    try:
        full_scale_for(cal, cfg)
    except ValueError as exc:
        raise ValueError(f"{cal_path}: {exc}") from None
    bg = open_session(bg_path)
    if raster_fingerprint(bg.config) != raster_fingerprint(cfg):
        diff = {k: (v, raster_fingerprint(cfg)[k]) for k, v in raster_fingerprint(bg.config).items()
                if raster_fingerprint(cfg)[k] != v}
        raise ValueError(f"{bg_path}: the empty table's scan is of another raster than the run's ("
                         + ", ".join(f"{k}: {a} there, {b} here" for k, (a, b) in diff.items()) + ")")
    if "/radar/frames" not in bg.topics:
        raise ValueError(f"{bg_path}: holds no radar frames: not a scan of the empty table")
    if mm is not None:
        check_model_raster(mm, cfg)
    gcal = None
    if r.gripper_calibration:
        from ..calib.gripper import load_gripper_calibration

        gp = rc.path(r.gripper_calibration)
        gcal = load_gripper_calibration(gp)
    note_memory("models_loaded")
    return RunPlan(rc, dm, mm, gm, cal, bg, waypoints, poses, gcal)


def open_devices(rc) -> Devices:
    """The radar, the arm (and gripper) and the camera, by the URLs of ``[run]``."""
    from ..config import ConfigError
    from ..links import camera as rs
    from ..links.arm import open_arm
    from ..links.radar import open_radar

    r = rc.run
    for key in ("arm", "camera"):
        if not getattr(r, key):
            raise ConfigError(f"run.{key}", "no device URL given")
    radar = arm = cam = None
    try:
        radar = open_radar(r.radar, stall_timeout_s=2.0)
        arm = open_arm(r.arm, config=rc.config)
        from collections import deque

        with arm._cv:          # the link keeps 200 s of poses for a recorder by default; the run writes them as
            arm.poses = deque(arm.poses, maxlen=10_000)       # they come (10 s kept for its waits)
        c = rs.config()
        c.enable_device(r.camera)
        cam = rs.pipeline()
        cam.start(c)
        intr = {k: (v.to_dict() if hasattr(v, "to_dict") else v) for k, v in cam.b.intr.items()}
    except BaseException:
        Devices(radar, arm, cam, {}).close()
        raise
    return Devices(radar, arm, cam, intr)


# ---------------------------------------------------------------------------------------------- the cycle
class _Cycle:
    def __init__(self, plan: RunPlan, dev: Devices, session, out: Path, *, progress: bool = True,
                 hooks: dict | None = None):
        self.plan, self.dev, self.s, self.out = plan, dev, session, out
        self.rc, self.cfg, self.r = plan.rc, plan.rc.config, plan.rc.run
        self.summary = RunSummary(session=str(session.path))
        self.progress = progress
        self.hooks = hooks or {}
        self.t0 = time.monotonic()
        self.n_scan = 0
        self._first_cmd_t: float | None = None
        self._scan_end_t: float | None = None
        self.holding = False
        self.figures = True
        self.current: Attempt | None = None

    # -------------------------------------------------------------- logging
    def say(self, text: str, level: str = "info") -> None:
        getattr(log, level)(text)
        self.s.log_line(time.monotonic(), level, text)

    def event(self, kind: str, **kw) -> None:
        self.s.event("/run/events", {"t": time.monotonic() - self.t0, "event": kind, **kw})

    def fault(self, text: str) -> None:
        self.summary.faults.append(text)
        self.say(text, "warning")
        self.event("fault", what=text)

    def _hook(self, name: str, **kw) -> None:
        fn = self.hooks.get(name)
        if fn is not None:
            fn(**kw)

    # -------------------------------------------------------------- arm and gripper
    def _command(self, what: str, target, reply: dict | str) -> None:
        self.s.event("/run/arm/commands", {"t": time.monotonic() - self.t0, "command": what,
                                           "target": target, "reply": reply})

    def drain_poses(self) -> None:
        """The arm's poses since the last drain into the session's /arm/pose (outside the scans and
        captures, which record their own): the whole path of the arm is in the session."""
        for p in self.dev.arm.drain():
            self.s.write_pose(p.seq, p.arm_time_s, p.host_time_s, p.xyz_m, p.quat_wxyz)

    def move(self, xyz, quat=None, label: str = "move") -> None:
        from ..links.arm import HOME_QUAT, check_target

        quat = HOME_QUAT if quat is None else quat
        xyz = tuple(float(v) for v in xyz)
        check_target(xyz, self.cfg.workspace, quat_wxyz=quat, speed_m_s=self.r.speed_m_s, label=label)
        try:
            st = self.dev.arm.move_to(xyz, quat, speed_m_s=self.r.speed_m_s)
        except LinkError as exc:
            self._command(label, list(xyz), f"{type(exc).__name__}: {exc}")
            raise
        self._command(label, list(xyz), st)
        self.drain_poses()
        p = self.dev.arm.latest()
        self.s.transforms(time.monotonic(), p.xyz_m, p.quat_wxyz)

    def grip(self, what: str, seq_fn, timeout_s: float = 5.0) -> dict:
        seq = seq_fn()
        try:
            st = self.dev.arm.wait_gripper(seq, timeout_s)
        except LinkError as exc:
            self._command(f"gripper {what}", None, f"{type(exc).__name__}: {exc}")
            raise
        self._command(f"gripper {what}", None, st)
        self.drain_poses()
        return st

    def open_gripper(self, width=None) -> dict:
        return self.grip("release", lambda: self.dev.arm.release(self.width_command(width)))

    def width_command(self, width_m):
        """The command that opens the jaws to ``width_m`` (the gripper's calibration applied; None: fully)."""
        gc = self.plan.gripper_calibration
        if width_m is None or gc is None:
            return width_m
        lo, hi = (gc.width_scale * w + gc.width_offset_m for w in self.cfg.gripper.opening_m)
        return gc.width_command(min(max(width_m, lo), hi), self.cfg.gripper)   # what the jaws can reach

    def force_command(self, force_n: float) -> float:
        """The command that gives ``force_n`` (the gripper's force scale applied, when it was measured)."""
        gc = self.plan.gripper_calibration
        return force_n if gc is None else gc.force_command(force_n, self.cfg.gripper)

    def over_drop_zone(self) -> bool:
        try:
            p = self.dev.arm.latest(0.5).xyz_m
        except LinkError:
            return False
        return math.hypot(p[0] - self.r.drop_m[0], p[1] - self.r.drop_m[1]) <= self.r.drop_radius_m

    # -------------------------------------------------------------- capture and scan
    def capture(self, n_scan: int):
        from ..infer.capture import capture_from_session
        from ..session import TOPIC_COLOR, TOPIC_DEPTH, TOPIC_INTRINSICS, SessionWriter, open_session

        path = self.out / f"capture-{n_scan}.mcap"
        cam, arm = self.dev.camera, self.dev.arm
        self.drain_poses()
        tries = 2
        for k in range(tries):
            try:
                with SessionWriter(path, self.cfg, metadata={"source": "fusegrasp run: capture"}) as w:
                    w.write_json(TOPIC_INTRINSICS, self.dev.camera_intrinsics)
                    got = 0
                    for _ in range(self.r.capture_frames):
                        fs = cam.wait_for_frames(int(self.r.camera_timeout_s * 1000))
                        for f in fs:
                            a = f.get_data()
                            if f.kind == "depth" or getattr(f, "fmt", "") == "z16":
                                w.write_image(TOPIC_DEPTH, a, b"Z16 ", f.get_frame_number(), f.host_time_s,
                                              f.get_timestamp() / 1e3)
                            else:
                                code = {"rgb8": b"RGB8", "bgr8": b"BGR8", "yuyv": b"YUYV"}.get(f.fmt, b"RGB8")
                                w.write_image(TOPIC_COLOR, a, code, f.get_frame_number(), f.host_time_s,
                                              f.get_timestamp() / 1e3)
                        got += 1
                    time.sleep(0.15)                 # the arm's poses past the last frame
                    for p in arm.drain():
                        w.write_pose(p.seq, p.arm_time_s, p.host_time_s, p.xyz_m, p.quat_wxyz)
                break
            except LinkTimeout as exc:
                self.fault(f"camera: {exc} (capture {n_scan}, try {k + 1} of {tries})")
                if k == tries - 1:
                    raise RunStopped(f"the camera sent nothing twice: {exc}") from None
        self.s.copy_session(path)
        return capture_from_session(open_session(path))

    def scan(self, n_scan: int):
        """One scan (the raster with the radar streaming), redone on a radar fault; its session."""
        from ..record import record
        from ..session import open_session

        for k in range(self.r.scan_retries + 1):
            path = self.out / f"scan-{n_scan}{'' if k == 0 else f'-retry{k}'}.mcap"
            self._hook("before_scan", n_scan=n_scan, attempt=k)
            self.move(self.plan.waypoints[0][0], label="raster start")
            bar = self._scan_progress()
            before = (self.dev.radar.stats.frames, self.dev.radar.stats.missing_frames)
            try:
                st = record(path, self.cfg, radar=self.dev.radar, arm=self.dev.arm, scan=True,
                            calibration=None, metadata={"source": "fusegrasp run: scan", "scan": str(n_scan)},
                            stall_timeout_s=2.0)
                why = None
                if st.ended_by != "scan":
                    why = f"the scan ended by {st.ended_by}: {st.error}"
            except (LinkError, OSError) as exc:      # OSError: a port that vanished (pyserial's SerialException)
                st, why = None, f"the radar link failed mid-scan: {exc}"
            finally:
                if bar is not None:
                    bar()
            # the link's counts run over the scans it streamed: this scan's are the difference
            lost = st.radar_missing - before[1] if st is not None else 0
            frames = st.radar_frames - before[0] if st is not None else 0
            if st is None:
                self._stop_arm()                     # the recorder stopped it; once more, whatever it had sent
            if why is None and frames and lost / (frames + lost) > self.r.max_lost_frames:
                why = f"{lost} of {frames + lost} frames lost (more than run.max_lost_frames {self.r.max_lost_frames})"
            if path.exists():
                self.s.copy_session(path)
            if why is None:
                self._scan_end_t = time.monotonic()
                info = {"scan": n_scan, "scan_s": round(st.duration_s, 3), "frames": frames, "lost": lost,
                        "file": path.name}
                self.summary.scans.append(info)
                self.event("scan", **info)
                self.say(f"scan {n_scan}: {frames} frames ({lost} lost) in {st.duration_s:.1f} s")
                return open_session(path)
            self.fault(f"scan {n_scan}: {why}; the arm was stopped" + ("; scanning again" if k < self.r.scan_retries else ""))
            if k < self.r.scan_retries:
                self._reopen_radar()
        raise RunStopped(f"scan {n_scan} failed {self.r.scan_retries + 1} times (radar): see the faults")

    def _reopen_radar(self) -> None:
        from ..links.radar import open_radar

        try:
            self.dev.radar.close()
        except Exception:        # noqa: BLE001
            pass
        deadline = time.monotonic() + 10.0
        while True:
            time.sleep(0.5)
            radar = None
            try:
                radar = open_radar(self.r.radar, stall_timeout_s=2.0)
                radar.sync_prompt(2.0)               # its CLI answers: the board is back
                self.dev.radar = radar
                return
            except (LinkError, OSError) as exc:
                if radar is not None:
                    try:
                        radar.close()
                    except Exception:                # noqa: BLE001
                        pass
                if time.monotonic() > deadline:
                    raise RunStopped(f"the radar did not come back within 10 s: {exc}") from None

    def _scan_progress(self):
        """A progress bar of the scan's radar frames while it runs; returns the function that ends it."""
        if not self.progress:
            return None
        from tqdm import tqdm

        total = int(self.cfg.scan.nx * self.cfg.scan.passes)      # the aperture's frames (turns come on top)
        stop = threading.Event()
        start = self.dev.radar.stats.frames

        def show():
            with tqdm(total=total, desc=f"scan {self.n_scan}", unit="frame", leave=False) as bar:
                while not stop.wait(0.25):
                    bar.n = min(total, max(0, self.dev.radar.stats.frames - start))
                    bar.refresh()

        th = threading.Thread(target=show, daemon=True)
        th.start()

        def end():
            stop.set()
            th.join(1.0)
        return end

    # -------------------------------------------------------------- stages
    def stages(self, scan, cap):
        res, ok, refused, compute = run_stages(self.plan, scan, cap, self.cfg)
        self.say("compute: " + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in compute.items())
                 + f" ({sum(compute.values()) * 1e3:.0f} ms in all)")
        return res, ok, refused, compute

    def warm_stages(self, cap) -> threading.Thread:
        """The stages once on the empty table's scan, in a thread while the scan runs: the FFT plans, the
        imaging's thread pool and the models' first inference are then made before the scan ends, not
        after it (the first pass of each is about twice its steady time). The result is dropped; an
        error here is left to the real stages to report."""
        quiet_warm_up_logs()

        def work():
            try:
                run_stages(self.plan, self.plan.background, cap, self.cfg)
            except Exception as exc:          # noqa: BLE001 — the real stages meet it again and say so
                log.debug("warming the stages up: %s", exc)

        th = threading.Thread(target=work, name=_WARM_UP_THREAD, daemon=True)
        th.start()
        return th

    def record_products(self, res, cap, geoms, cands) -> None:
        t = time.monotonic()
        ev = res.evidence
        self.s.image("/run/camera/color", cap.rgb, t)
        peak = np.where(ev.valid, ev.stack_db.max(0), -60.0)
        self.s.image("/run/radar/image", np.clip((peak + 60.0) / 60.0 * 255, 0, 255).astype(np.uint8), t)
        self.s.image("/run/depth/completed", res.depth_m, t)
        self.s.image("/run/depth/raw", cap.depth_m, t)
        from scipy.spatial.transform import Rotation

        from ..infer.camera_pose import camera_pose  # noqa: F401 — the mount's transform, as the stages use it
        m = self.cfg.camera
        q = Rotation.from_euler("xyz", m.rpy_deg, degrees=True).as_quat()
        p = self.dev.arm.latest().xyz_m if self.dev.arm is not None else (0, 0, 0)
        self.s.transforms(t, p, self.dev.arm.latest().quat_wxyz, m.position_m, (q[3], q[0], q[1], q[2]))
        self.s.materials(t, [{**g, "material": o.material, "confidence": o.confidence, "force_n": o.force.force_n}
                             for o, g in zip(res.objects, geoms)])
        self.s.grasps(t, cands, next((c for c in cands if c.get("state") == "chosen"), None))
        self.s.flush()

    def choose(self, res, ok, geoms, tried):
        """(object index, grasp, force) of the best grasp that may be taken (:func:`.choice.choose_grasp`)."""
        return choose_grasp(res, ok, geoms, tried, targets=self.r.targets, clearance_m=self.r.clearance_m,
                            least_force_n=float(self.cfg.gripper.force_n[0]), max_tries=self.r.max_tries)

    def lost_hold(self, a: Attempt, when: str) -> bool:
        """Whether the gripper lost the object (then the attempt is ``slipped`` and the jaws open)."""
        gs = self.dev.arm.grip_status
        if not (gs.get("OBJECT_LOST") or not gs.get("OBJECT_DETECTED")):
            return False
        self.holding = False
        a.outcome, a.why = "slipped", f"the object left the jaws {when}"
        self.open_gripper()
        return True

    def attempt(self, idx: int, g, force: float, mat) -> Attempt:
        """Pre-grasp → grasp → close → lift → drop pose → open → observation pose."""
        from ..links.arm import check_grip

        a = Attempt(mat.material, force, "aborted", object_index=idx, grasp=g.to_json(), scan=self.n_scan)
        self.current = a
        cfg = self.cfg
        opening = min(cfg.gripper.opening_m[1], g.opening_m + 0.02)
        check_grip(cfg.gripper, width_m=opening, force_n=force, label="grasp")
        cmd_n = self.force_command(force)         # the calibrated command, checked before anything moves
        self.width_command(opening)
        # the low-confidence rule: grasp with the plastic force, lift a little, and regrasp with the glass
        # force if the object slipped (its regrasp force is checked now too)
        regrasp = mat.force.regrasp_force_n if getattr(mat.force, "test_lift", False) else None
        if regrasp is not None:
            check_grip(cfg.gripper, width_m=opening, force_n=regrasp, label="regrasp")
            regrasp_cmd = self.force_command(regrasp)
        pre = (g.position_m[0], g.position_m[1], g.position_m[2] + self.r.approach_m)
        lift = (g.position_m[0], g.position_m[1], g.position_m[2] + self.r.lift_m)
        if self._first_cmd_t is None:        # the grasp's first command: the jaws to its opening
            self._first_cmd_t = time.monotonic()
        try:
            self.open_gripper(opening)
            self.move(pre, g.quat_wxyz, label=f"pre-grasp object {idx}")
            self.move(g.position_m, g.quat_wxyz, label=f"grasp object {idx}")
            st = self.grip(f"close at {force:.1f} N", lambda: self.dev.arm.grasp(cfg.gripper.opening_m[0], force_n=cmd_n))
            if not st.get("OBJECT_DETECTED"):
                a.outcome, a.why = "missed", f"the jaws closed to {st.get('WIDTH', float('nan')) * 1e3:.1f} mm on nothing"
                self.open_gripper(opening)
                self.move(pre, g.quat_wxyz, label="retreat")
                return a
            self.holding = True
            if regrasp is not None and self.test_lift(g, st, mat.force, regrasp_cmd, opening):
                a.force_n = regrasp
                self.say(f"object {idx} slipped on the test lift: regrasped at {regrasp:.1f} N")
                st = self.dev.arm.grip_status
                if not st.get("OBJECT_DETECTED"):
                    self.holding = False
                    a.outcome, a.why = "missed", "the regrasp after the test lift closed on nothing"
                    self.open_gripper(opening)
                    self.move(pre, g.quat_wxyz, label="retreat")
                    return a
            self.move(lift, g.quat_wxyz, label="lift")
            time.sleep(0.1)
            if self.lost_hold(a, "during the lift"):
                return a
            drop = tuple(self.r.drop_m)
            self.move((lift[0], lift[1], max(lift[2], drop[2])), label="carry up")
            self.move(drop, label="drop pose")
            if self.lost_hold(a, "on the way to the drop pose"):
                return a
            if not self.over_drop_zone():
                raise RunStopped("the tool is not over the drop zone where it should be: not opening the gripper")
            self.open_gripper()
            self.holding = False
            a.outcome, a.why = "lifted", "placed at the drop pose"
            return a
        except LinkIOError as exc:
            text = str(exc)
            if "rejected" in text:
                self._stop_arm()
                a.outcome, a.why = "out_of_workspace", f"the arm refused a target: {text}"
                self.fault(f"attempt on object {idx}: {a.why}")
                return a
            if " fault " in text and self.r.arm_fault == "retreat":
                # a protective stop on the attempt's way (a collision): halted; the jaws open only if they
                # hold nothing, then straight up to the pre-grasp height and on with a new image
                self._stop_arm()
                a.outcome, a.why = "collided", f"the arm stopped in fault (protective stop): {text}"
                self.fault(f"attempt on object {idx}: {a.why}; retreating (run.arm_fault = \"retreat\")")
                if not self.holding:
                    self.open_gripper(opening)
                p = self.dev.arm.latest().xyz_m
                self.move((p[0], p[1], max(pre[2], p[2])), g.quat_wxyz, label="retreat after the protective stop")
                return a
            raise

    def test_lift(self, g, st: dict, force, regrasp_cmd: float, opening: float) -> bool:
        """Lift ``run.test_lift_m``; if the object slipped (lost, or the jaws closed by more than
        ``grip.slip_width_m``), put the jaws back down, open and close again with the regrasp force.
        Whether it regrasped."""
        from ..material.force import after_test_lift

        p = g.position_m
        self.move((p[0], p[1], p[2] + self.r.test_lift_m), g.quat_wxyz, label="test lift")
        time.sleep(0.2)
        gs = self.dev.arm.grip_status
        w0, w1 = float(st.get("WIDTH", 0.0)), float(gs.get("WIDTH", 0.0))
        lost = bool(gs.get("OBJECT_LOST")) or not gs.get("OBJECT_DETECTED")
        lo, hi = self.cfg.gripper.opening_m
        slipped = lost or after_test_lift(force, min(max(w0, lo), hi), min(max(w1, lo), hi), self.cfg) is not None
        if not slipped:
            return False
        self.move(p, g.quat_wxyz, label="back down for the regrasp")
        self.open_gripper(opening)
        self.grip(f"regrasp at {force.regrasp_force_n:.1f} N",
                  lambda: self.dev.arm.grasp(self.cfg.gripper.opening_m[0], force_n=regrasp_cmd))
        return True

    def _figure(self, res, cap, cands) -> None:
        from .figures import save_scan_figure

        if not self.figures:
            return
        p = save_scan_figure(self.out / f"scan-{self.n_scan}.png", res=res, cap=cap, cands=cands,
                             attempts=[a for a in self.summary.attempts if a.scan == self.n_scan],
                             title=f"fusegrasp run: scan {self.n_scan}")
        self.say(f"wrote {p}")

    def _stop_arm(self) -> None:
        try:
            self.dev.arm.stop()
        except LinkError as exc:
            log.error("could not stop the arm (%s): STOP IT BY HAND", exc)

    # -------------------------------------------------------------- the loop
    def run(self) -> RunSummary:
        tried = TriedObjects()
        obs = tuple(self.r.observation_m)
        self.open_gripper()
        while self.n_scan < self.r.max_scans and len(self.summary.attempts) < self.r.max_attempts:
            self.n_scan += 1
            self.move(obs, label="observation pose")
            self.say(f"capture {self.n_scan} at the observation pose {list(obs)} m")
            cap = self.capture(self.n_scan)
            release_memory()
            note_memory("first_capture")
            warm = self.warm_stages(cap) if self.n_scan == 1 and self.r.warm_up else None
            scan = self.scan(self.n_scan)
            if warm is not None:
                warm.join()
            note_memory("first_scan")
            res, ok, refused, compute = self.stages(scan, cap)
            del scan
            release_memory()
            note_memory("first_stages")
            geoms = [object_geometry(o, res.depth_m, cap.K, cap.R_wc, cap.position_m) for o in res.objects]
            if self.n_scan == 1:
                self.summary.objects_found = len(res.objects)
            chosen, cands = self.choose(res, ok, geoms, tried)
            self.summary.scans[-1].update(objects=len(res.objects), compute_s={k: round(v, 4) for k, v in compute.items()},
                                          materials=[o.material for o in res.objects])
            self.record_products(res, cap, geoms, cands)
            for i, (o, gm) in enumerate(zip(res.objects, geoms)):
                f = "no force" if o.force.force_n is None else f"{o.force.force_n:.1f} N"
                self.say(f"object {i} at {np.round(gm['centre_m'][:2], 3).tolist()} m: {o.material} "
                         f"({o.confidence:.2f}), {f}")
            self.event("stages", objects=[o.to_dict() | {"geometry": g} for o, g in zip(res.objects, geoms)],
                       candidates=cands, refused=[r[2] for r in refused], compute_s=compute)
            if chosen is None:
                left = sum(o.material in self.r.targets for o in res.objects)
                whys = sorted({c["why"] for c in cands if c["object"] is not None and c["why"]})
                self.say("no target left on the table" if left == 0 else
                         f"{left} target(s) left, but no grasp on them is taken: " + ("; ".join(whys) or
                                                                                    "the network proposed none on them"))
                self.summary.ended_by = "done" if left == 0 else "no_grasp"
                self._figure(res, cap, cands)
                break
            idx, g, force = chosen
            self._first_cmd_t = None
            self.say(f"grasp object {idx} ({res.objects[idx].material}) at {np.round(g.position_m, 3).tolist()} m, "
                     f"yaw {g.yaw_deg:.0f}°, opening {g.opening_m * 1e3:.0f} mm, {force:.1f} N")
            self._hook("before_attempt", n_scan=self.n_scan)
            a = self.attempt(idx, g, force, res.objects[idx])
            if self._first_cmd_t is not None and self._scan_end_t is not None and self.summary.first_grasp_compute_s is None:
                self.summary.first_grasp_compute_s = round(self._first_cmd_t - self._scan_end_t, 4)
                self.summary.compute_s = {k: round(v, 4) for k, v in compute.items()}
            tried.record(geoms[idx]["centre_m"], g, a.outcome == "lifted")
            self.summary.attempts.append(a)
            self.event("attempt", **a.to_dict())
            self.say(f"attempt {len(self.summary.attempts)}: {a.outcome}" + (f" ({a.why})" if a.why else ""))
            self._figure(res, cap, cands)
        else:
            self.summary.ended_by = ("max_attempts" if len(self.summary.attempts) >= self.r.max_attempts
                                     else "max_scans")
        self.move(obs, label="back to the observation pose")
        return self.summary


def run_cycle(plan: RunPlan, dev: Devices, out, *, progress: bool = True, hooks: dict | None = None,
              figures: bool = True, live_port: int | None = None) -> RunSummary:
    """The cycle (module docstring) into ``out/run.mcap``; the summary, also on ``/run/summary``. On a
    stop or a fault the arm is halted, the gripper opened only over the drop zone, the session closed."""
    from .session import RunSession

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    from ..radar.sar import set_phase_cache_limit

    set_phase_cache_limit(plan.rc.run.rma_phase_cache_mb << 20)
    t0 = time.monotonic()
    with RunSession(out / "run.mcap", plan.rc.config, metadata={"source": "fusegrasp run"}, live_port=live_port) as s:
        if s.live_url:
            log.info("live view: open %s in Foxglove (loopback only)", s.live_url)
        s.write_calibration(plan.calibration.to_dict() if hasattr(plan.calibration, "to_dict") else {})
        c = _Cycle(plan, dev, s, out, progress=progress, hooks=hooks)
        c.figures = figures
        try:
            c.run()
        except (KeyboardInterrupt, RunStopped, LinkError) as exc:
            why = "stopped (Ctrl-C)" if isinstance(exc, KeyboardInterrupt) else f"{type(exc).__name__}: {exc}"
            c.summary.ended_by = "stopped" if isinstance(exc, KeyboardInterrupt) else "fault"
            if not isinstance(exc, KeyboardInterrupt):
                c.summary.faults.append(why)
            if c.current is not None and c.current not in c.summary.attempts:
                c.current.why = c.current.why or why          # the attempt under way when it ended
                c.summary.attempts.append(c.current)
            log.warning("run ended: %s; halting the arm", why)
            c._stop_arm()
            if c.holding:
                if c.over_drop_zone():
                    try:
                        c.dev.arm.release()
                        log.warning("the tool is over the drop zone: the gripper was opened")
                    except LinkError as e2:
                        log.error("could not open the gripper over the drop zone: %s", e2)
                else:
                    log.warning("the gripper holds an object away from the drop zone: it stays closed (take the "
                                "object by hand, then open it)")
            for f in sorted(out.glob("capture-*.mcap")) + sorted(out.glob("scan-*.mcap")):
                if str(f) not in s.copied:          # a recording the stop cut short: kept in the session too
                    try:
                        s.copy_session(f)
                    except Exception as e2:          # noqa: BLE001 — it stays in its own file
                        log.warning("%s: not copied into the session (%s)", f, e2)
            c.event("ended", why=why)
            if isinstance(exc, KeyboardInterrupt):
                c.summary.cycle_s = time.monotonic() - t0
                s.write_json("/run/summary", c.summary.to_json(), time.monotonic())
                raise
        c.summary.cycle_s = time.monotonic() - t0
        s.write_json("/run/summary", c.summary.to_json(), time.monotonic())
    return c.summary
