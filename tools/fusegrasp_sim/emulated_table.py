"""The emulated table of ``fusegrasp run --emulated``: one generated tabletop scene that the emulated
radar scans, the simulated camera sees and the simulated gripper closes on.

It is announced to the host as the ``fusegrasp.tables`` entry point ``tabletop`` (``make(cfg, seed=N)``)
and its camera as the ``fusegrasp.camera_backends`` entry point ``simtable`` (device URLs
``simtable://HOST:PORT``: the world serves its camera on loopback from the emulators' process), so the
host finds both by name and never imports this package.

What it does, and what it does not:

* the scene is :func:`fusegrasp_sim.scenes.random_scene` of the generator's seed N (the test split's
  objects), or a given :class:`~fusegrasp_sim.scenes.TabletopScene`;
* radar: each scan is a plan the host's emulator plays through fgdevice
  (:meth:`fusegrasp.emulate.Emulator.play_next_on_stop`): the scan simulator's ADC frames of the
  table *as it is then* (an object taken off is gone from the next scan). Plans are simulated on a
  facet grid ``facet_scale`` times the simulator's λ/2 (default 2: a quarter of the facets, for
  speed; the image keeps the objects' places and levels, its speckle is coarser) and kept in a cache
  folder keyed by the configuration, the objects and the seed;
* camera: the generator's ray tracer renders the scene from the camera's pose at the arm's pose
  (the configuration's mount), colour and D435-like raw depth, 640 × 480 at the D435's colour
  intrinsics; a render is reused while the arm and the scene stay as they are;
* gripper: kinematics only, no physics. When the jaws close with the tool point within an
  object's footprint and the pads (reaching :data:`PAD_REACH_M` below it) below its top, the gripper
  meets the object: across its body (the width
  of the body along the closing direction) when the tool point is within half its radius of the
  axis, else on its wall (the wall's thickness, a rim pinch). The held object goes with the tool;
  released over the drop zone it leaves the table, released elsewhere it stands where it was let go;
  an object lost from the jaws falls back where the tool is. Nothing topples, slides or breaks;
* faults to inject (:attr:`faults`): ``camera_timeout`` (the camera's next read sends nothing),
  ``lose_object`` (the next held object slips out of the jaws once lifted 3 cm).

The rig's files an emulated run needs, the ideal calibration (unit channels, the simulator's own
full scale) and the empty table's scan, come from :meth:`TabletopWorld.rig_files`.
"""
from __future__ import annotations

import hashlib
import json
import logging
import math
import threading
import time
import uuid
from dataclasses import replace
from pathlib import Path

import numpy as np

from fusegrasp.links.camera.backend import Backend
from fusegrasp.links.camera.intrinsics import IDENTITY_EXTRINSICS
from fusegrasp.links.camera.streams import format as fmt
from fusegrasp.links.camera.streams import stream
from fusegrasp.links.errors import LinkTimeout

log = logging.getLogger(__name__)

__all__ = ["TabletopWorld", "SimTableCamera", "make", "default_scene", "DEFAULT_SEED"]

#: the pads reach this far below the tool point (half a 2 cm pad, [grip] pad_height_m's default)
PAD_REACH_M = 0.01
#: the default scene's generator seed: a chipboard block (opaque: avoided unless a target) and a
#: polycarbonate cylinder, 13 cm apart, under dark lighting
DEFAULT_SEED = 1


def default_scene(seed: int = DEFAULT_SEED):
    from .scenes import random_scene

    return random_scene(np.random.default_rng(seed), split="test")


def make(cfg, *, seed: int | None = None, **kw) -> "TabletopWorld":
    """The ``fusegrasp.tables`` entry point: the world of the generator's scene ``seed``."""
    return TabletopWorld(cfg, scene=default_scene(DEFAULT_SEED if seed is None else int(seed)), **kw)


def _in_frame(obj, xy) -> np.ndarray:
    """``xy`` in the object's own frame (its centre, turned by its yaw)."""
    c, s = math.cos(obj.yaw_rad), math.sin(obj.yaw_rad)
    d = np.asarray(xy, float) - np.asarray(obj.centre_xy_m, float)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


class TabletopWorld:
    """The scene and what happens to its objects (module docstring)."""

    def __init__(self, cfg, *, scene, radar_seed: int = 0, facet_scale: float = 2.0, cache: str | Path | None = None,
                 drop_xy_m=None, drop_radius_m: float = 0.06, workers: int = 1):
        self.cfg = cfg
        self.scene = scene
        self.on_table = list(scene.objects)
        self.removed: list = []
        self.radar_seed, self.facet_scale, self.workers = int(radar_seed), float(facet_scale), int(workers)
        self.cache = Path(cache) if cache else None
        self.drop_xy_m = None if drop_xy_m is None else tuple(map(float, drop_xy_m))
        self.drop_radius_m = float(drop_radius_m)
        self.faults: set[str] = set()
        self.events: list[tuple[float, str]] = []
        self.version = 0
        self.token = uuid.uuid4().hex[:12]
        self.arm = self.gripper = None
        self.held = None
        self._held_lift_z = None
        self._lock = threading.RLock()
        self._plans: dict[int, threading.Thread] = {}
        self._plan_results: dict[int, object] = {}
        self._render_cache: tuple | None = None
        self._stop = threading.Event()
        self._watcher: threading.Thread | None = None

    # ------------------------------------------------------------------ the scene now
    def current_scene(self):
        with self._lock:
            objs = tuple(self.on_table)
        return replace(self.scene, objects=objs)

    def objects(self) -> list[dict]:
        """What is on the table now: name, material, centre."""
        return [{"name": o.spec.name, "material": o.spec.material, "transparent": bool(o.spec.transparent),
                 "centre_xy_m": [float(v) for v in o.centre_xy_m]} for o in self.on_table]

    def _changed(self, what: str) -> None:
        self.version += 1
        self.events.append((time.monotonic(), what))
        log.info("emulated table: %s", what)
        self.prepare_plan()             # the next scan's frames, while the arm moves on

    # ------------------------------------------------------------------ radar
    def _plan_key(self, scene) -> str:
        from fusegrasp.config import dumps_config

        text = json.dumps({"cfg": dumps_config(self.cfg), "objects": [o.to_dict() for o in scene.objects],
                           "table": list(scene.table_size_m), "seed": self.radar_seed,
                           "facet_scale": self.facet_scale}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:20]

    def _simulate(self, version: int, scene) -> None:
        from fusegrasp.config import derive
        from fusegrasp.emulate.emulator import ScanPlan

        from .emulation import simulate_for_emulation
        from .sim.scene import default_facet_spacing_m
        from .sim.timing import serpentine_trajectory

        key = self._plan_key(scene)
        path = self.cache / f"plan-{key}.npz" if self.cache else None
        if path is not None and path.is_file():
            with np.load(path) as z:
                adc, start, window = z["adc"], float(z["radar_start_s"]), tuple(z["arm_window_s"])
            traj = serpentine_trajectory(self.cfg)
            plan = ScanPlan(self.cfg, adc, traj.position, start, window, meta={"source": f"cache {path.name}",
                                                                               "frames": int(adc.shape[0])})
        else:
            t0 = time.monotonic()
            spacing = default_facet_spacing_m(float(derive(self.cfg).freqs_hz.max())) * self.facet_scale
            plan = simulate_for_emulation(self.cfg, scene.to_radar_scene(table=True), seed=self.radar_seed,
                                          workers=self.workers, spacing_m=spacing)
            log.info("emulated table: simulated the scan of %d object(s) in %.1f s", len(scene.objects),
                     time.monotonic() - t0)
            if path is not None:
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_suffix(".tmp.npz")
                np.savez(tmp, adc=plan.adc, radar_start_s=plan.radar_start_s, arm_window_s=np.array(plan.arm_window_s))
                tmp.replace(path)
            plan.result = None          # the simulator's full result is not needed to play it
        self._plan_results[version] = plan

    def prepare_plan(self) -> None:
        """Start simulating the scan of the table as it is now (in the background)."""
        with self._lock:
            v, scene = self.version, self.current_scene()
            if v in self._plans:
                return
            th = threading.Thread(target=self._simulate, args=(v, scene), daemon=True, name=f"table-plan-{v}")
            self._plans[v] = th
            th.start()

    def scan_plan(self):
        """The plan of the table as it is now (waits for its simulation)."""
        self.prepare_plan()
        with self._lock:
            v = self.version
            th = self._plans[v]
        th.join()
        if v not in self._plan_results:
            raise RuntimeError("emulated table: the scan simulation failed (see the log)")
        return self._plan_results[v]

    def rig_files(self, folder) -> tuple[Path, Path]:
        """(calibration JSON, empty-table session) of this emulated rig, made once per configuration:
        the channels ideal (the emulator's device program applies no channel errors), the full scale the
        simulator's own (as the depth tests' rig), the empty table scanned by the simulator directly."""
        from .rig_files import ideal_calibration
        from .sim import HardwareErrors, Scene, simulate_scan, write_session
        from .sim.timing import SimClocks

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        key = self._plan_key(replace(self.scene, objects=()))
        cal, bg = folder / f"calibration-{key}.json", folder / f"empty-{key}.mcap"
        if not cal.is_file():
            params = ideal_calibration(self.cfg, source="emulated table (ideal channels)")
            tmp = cal.with_suffix(".tmp")
            tmp.write_text(json.dumps(params.to_dict()))
            tmp.replace(cal)
        if not bg.is_file():
            clocks = SimClocks(radar_drift_ppm=0.0, tick_jitter_s=0.0, radar_arm_latency_s=0.0, arm_latency_s=0.0,
                               host_jitter_s=0.0)
            res = simulate_scan(self.cfg, Scene(), errors=HardwareErrors(clocks=clocks),
                                rng=np.random.default_rng(self.radar_seed), workers=self.workers)
            tmp = bg.with_suffix(".tmp.mcap")
            write_session(res, tmp, metadata={"source": "emulated table: the empty table"})
            tmp.replace(bg)
        return cal, bg

    # ------------------------------------------------------------------ arm and gripper
    def attach(self, emulator) -> None:
        """Watch the emulator's simulated arm and gripper (the jaws meet objects, held ones move)."""
        self.arm, self.gripper = emulator.arm, emulator.gripper
        self._watcher = threading.Thread(target=self._watch, daemon=True, name="table-watch")
        self._watcher.start()

    def tool_pose(self) -> tuple[np.ndarray, tuple]:
        p, q, _ = self.arm._position(time.monotonic())
        return np.asarray(p, float), tuple(q)

    def _object_between_jaws(self, p, q):
        """(object, width across the jaws) the closing jaws meet at tool point ``p``, or None."""
        from fusegrasp.links.arm import tilt_yaw_deg

        yaw = math.radians(tilt_yaw_deg(q)[1])
        closing = np.array([math.cos(yaw), math.sin(yaw)])      # the jaws close along the tool's x
        for o in self.on_table:
            s = o.spec
            if not 0.0 <= p[2] - PAD_REACH_M <= s.top_m:
                continue
            local = _in_frame(o, p[:2])
            if s.shape in ("box", "cuboid", "block"):
                hx, hy = np.asarray(s.size_m[:2], float) / 2
                if abs(local[0]) > hx or abs(local[1]) > hy:
                    continue
                c = _in_frame(o, np.asarray(o.centre_xy_m) + closing) - _in_frame(o, o.centre_xy_m)
                # the body's extent along the closing direction (a slab through the tool point)
                across = 2 * min(hx / max(abs(c[0]), 1e-9), hy / max(abs(c[1]), 1e-9))
                body = max(abs(local[0]) / hx, abs(local[1]) / hy) < 0.5
            else:
                r = float(np.hypot(*local))
                if r > s.radius_m:
                    continue
                across = 2 * s.radius_m
                body = r < 0.5 * s.radius_m
            width = across if body or not s.wall_m else max(float(s.wall_m), 0.002)
            return o, float(width)
        return None

    def _watch(self) -> None:
        from fusegrasp.links.arm.sim_gripper import MOVING

        g = self.gripper
        while not self._stop.wait(0.005):
            try:
                p, q = self.tool_pose()
            except Exception:            # noqa: BLE001 — the arm is closing
                continue
            with g._lock:
                closing, width, contact, lost = (g.state == MOVING and g.target < g.width), g.width, g.contact_width, g.lost
            with self._lock:
                if self.held is None and closing and g.object_width is None:
                    hit = self._object_between_jaws(p, q)
                    if hit is not None and hit[1] < width:
                        o, w = hit
                        with g._lock:
                            g.object_width = w
                        self.held, self._held_lift_z = o, float(p[2])
                        self.on_table.remove(o)
                        self.events.append((time.monotonic(), f"jaws meet {o.spec.name} ({w * 1e3:.1f} mm)"))
                    continue
                if self.held is None:
                    continue
                o = self.held
                if lost:
                    self.held = None
                    self.on_table.append(replace(o, centre_xy_m=(float(p[0]), float(p[1]))))
                    self._changed(f"{o.spec.name} slipped out of the jaws at ({p[0]:.3f}, {p[1]:.3f})")
                    continue
                if "lose_object" in self.faults and contact is not None and p[2] > self._held_lift_z + 0.03:
                    self.faults.discard("lose_object")
                    g.lose_object()
                    continue
                if contact is None and g.object_width is not None and not closing:
                    # opened: the object is let go where the tool is
                    with g._lock:
                        g.object_width = None
                    self.held = None
                    d = self.drop_xy_m
                    if d is not None and math.hypot(p[0] - d[0], p[1] - d[1]) <= self.drop_radius_m:
                        self.removed.append(o)
                        self._changed(f"{o.spec.name} dropped in the drop zone")
                    else:
                        self.on_table.append(replace(o, centre_xy_m=(float(p[0]), float(p[1]))))
                        self._changed(f"{o.spec.name} let go at ({p[0]:.3f}, {p[1]:.3f})")

    # ------------------------------------------------------------------ camera
    def render(self, R_wc, position_m, intr):
        """(rgb uint8 (H, W, 3), depth uint16 mm (H, W)) from the camera pose; reused while nothing moved."""
        from .rgbd.camera import CameraPose
        from .rgbd.depth_sensor import raw_depth
        from .rgbd.render import expose, render_view
        from .scenes import LIGHTING

        key = (self.version, tuple(np.round(np.asarray(position_m), 4)), tuple(np.round(np.asarray(R_wc), 4).ravel()))
        if self._render_cache is not None and self._render_cache[0] == key:
            return self._render_cache[1]
        scene = self.current_scene()
        rng = np.random.default_rng(self.version)
        view = render_view(scene, intr, CameraPose(np.asarray(R_wc), np.asarray(position_m)))
        rgb, _ = expose(view.radiance, LIGHTING[scene.lighting], rng, fx_px=intr.fx)
        raw = raw_depth(view, LIGHTING[scene.lighting], rng, rgb=rgb)
        out = (rgb, np.round(np.nan_to_num(raw) * 1000).astype(np.uint16))
        self._render_cache = (key, out)
        return out

    def frame(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The camera's frame now (rgb, depth mm) from the arm's pose and the mount; None for an injected
        timeout (once)."""
        from fusegrasp.infer import camera_pose

        from .rgbd.camera import D435_COLOR_640

        if "camera_timeout" in self.faults:
            self.faults.discard("camera_timeout")
            return None
        p, q = self.tool_pose()
        R_wc, pos = camera_pose(p, q, self.cfg.camera)
        return self.render(R_wc, pos, D435_COLOR_640)

    def serve_camera(self, host: str = "127.0.0.1") -> str:
        """Serve :meth:`frame` on a loopback TCP port (one request byte, then a header and the pixels);
        the camera's URL ``simtable://HOST:PORT``."""
        import socket

        srv = socket.create_server((host, 0))
        srv.settimeout(0.5)
        self._camera_server = srv

        def serve():
            while not self._stop.is_set():
                try:
                    c, _ = srv.accept()
                except OSError:
                    continue
                threading.Thread(target=self._camera_client, args=(c,), daemon=True).start()

        threading.Thread(target=serve, daemon=True, name="table-camera").start()
        return f"simtable://{host}:{srv.getsockname()[1]}"

    def _camera_client(self, c) -> None:
        with c:
            while not self._stop.is_set():
                try:
                    if not c.recv(1):
                        return
                    f = self.frame()
                    if f is None:
                        c.sendall(_FRAME.pack(1, 0, 0))
                        continue
                    rgb, depth = f
                    c.sendall(_FRAME.pack(0, rgb.shape[0], rgb.shape[1]) + rgb.tobytes() + depth.astype("<u2").tobytes())
                except OSError:
                    return

    def close(self) -> None:
        self._stop.set()
        srv = getattr(self, "_camera_server", None)
        if srv is not None:
            srv.close()


#: a camera reply: status (0 a frame, 1 none: an injected timeout), height, width; then RGB8 and Z16 pixels
_FRAME = __import__("struct").Struct("<BHH")


class SimTableCamera(Backend):
    """``simtable://HOST:PORT``: the emulated table's camera (:meth:`TabletopWorld.serve_camera`, in the
    emulators' process) on the wrist at the configuration's mount, the D435's colour intrinsics,
    640 × 480, depth registered to colour; 5 frames/s (a frame is rendered when the arm or the scene moved)."""
    name = "simtable"

    def __init__(self, url, params, streams):
        import socket

        from fusegrasp.links.errors import OpenFailed

        from .rgbd.camera import D435_COLOR_640

        super().__init__(url, params, streams)
        try:
            self.sock = socket.create_connection((url.hostname, url.port), timeout=5)
        except (OSError, TypeError, ValueError) as exc:
            raise OpenFailed(f"camera {url.geturl()}: cannot reach the emulated table's camera ({exc})") from None
        self.K = D435_COLOR_640
        self.intr = {"depth": self.K, "color": self.K, "depth_scale": 0.001, "depth_to_color": IDENTITY_EXTRINSICS}
        self.period = 0.2
        self.next_t = time.monotonic()

    def _recv(self, n: int) -> bytes:
        buf = bytearray()
        while len(buf) < n:
            got = self.sock.recv(n - len(buf))
            if not got:
                raise OSError("the emulated table's camera closed the connection")
            buf += got
        return bytes(buf)

    def read(self, timeout_s):
        time.sleep(max(0.0, self.next_t - time.monotonic()))
        self.next_t = max(self.next_t + self.period, time.monotonic())
        self.sock.settimeout(max(timeout_s, 30.0))     # a first render of a scene takes seconds
        self.sock.sendall(b"F")
        status, h, w = _FRAME.unpack(self._recv(_FRAME.size))
        if status:
            time.sleep(timeout_s)
            raise LinkTimeout(f"camera {self.url.geturl()}: no frame within {timeout_s:.1f} s; check the USB cable "
                              "and that no other program holds the camera")
        rgb = np.frombuffer(self._recv(h * w * 3), np.uint8).reshape(h, w, 3)
        depth = np.frombuffer(self._recv(h * w * 2), "<u2").reshape(h, w)
        t_ms = time.monotonic() * 1e3
        return {s: ((depth, fmt.z16, t_ms) if s == stream.depth else (rgb, fmt.rgb8, t_ms)) for s in self.streams}

    def close(self) -> None:
        self.sock.close()
