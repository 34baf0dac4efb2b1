"""``fusegrasp record``: radar wire frames, arm poses (and raw CAN), camera frames into one session file.

Every message carries the device's own time (radar ticks / tick rate, the arm's timestamp, the camera's
frame time) and the host receive time (``time.monotonic``, one clock for all devices). Losses are
counted, not hidden: gaps in the radar frame counter and the arm's sequence counter, decoder dropped
bytes and rejected frames, duplicates; the counts go to ``/record/stats`` every second and at the end.
The session is written in 64 KiB chunks, so a crash loses at most the last chunk (docs/session-format.md).
"""
from __future__ import annotations

import logging
import math
import queue
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from fusegrasp.links.errors import LinkError

log = logging.getLogger(__name__)

__all__ = ["RecordStats", "check_options", "record"]


@dataclass
class RecordStats:
    radar_frames: int = 0
    radar_missing: int = 0
    radar_duplicates: int = 0
    radar_dropped_bytes: int = 0
    radar_corrupt_frames: int = 0
    radar_gaps: list = field(default_factory=list)
    arm_samples: int = 0
    arm_missing: int = 0
    arm_incomplete: int = 0
    can_frames: int = 0
    camera_frames: int = 0
    camera_errors: list = field(default_factory=list)
    ended_by: str = ""
    error: str = ""
    duration_s: float = 0.0

    def to_dict(self) -> dict:
        return dict(self.__dict__)

    def summary(self) -> str:
        return (f"radar {self.radar_frames} frames ({self.radar_missing} missing, {self.radar_duplicates} duplicates, "
                f"{self.radar_dropped_bytes} B dropped, {self.radar_corrupt_frames} corrupt); arm {self.arm_samples} "
                f"samples ({self.arm_missing} missing, {self.arm_incomplete} incomplete); camera {self.camera_frames} "
                f"frames; {self.duration_s:.1f} s, ended by {self.ended_by}{': ' + self.error if self.error else ''}")


def _camera_thread(pipe, q: queue.Queue, stop: threading.Event, errors: list) -> None:
    while not stop.is_set():
        try:
            fs = pipe.wait_for_frames(2000)
        except Exception as exc:          # noqa: BLE001 — a link error or a backend's own: kept in the stats
            errors.append(str(exc) if isinstance(exc, LinkError) else f"{type(exc).__name__}: {exc}")
            return
        q.put(fs)


def _raster_thread(arm, cfg, waypoints, cancel: threading.Event, done: threading.Event, errors: list) -> None:
    """Drive the arm through ``waypoints`` (already checked) until done or ``cancel``; any failure is
    kept in ``errors`` for the recorder to report."""
    try:
        arm.run_raster(cfg, waypoints=waypoints, cancel=cancel)
    except BaseException as exc:          # noqa: BLE001 — reported by the recorder, whatever it is
        errors.append(exc)
    finally:
        done.set()


def check_options(*, frames=None, duration_s=None, stall_timeout_s: float = 2.0, scan_tail_s: float = 0.3) -> None:
    """ValueError unless ``frames`` is None or a whole number >= 1, ``duration_s`` None or > 0, the stall
    timeout > 0 and the scan tail >= 0 (all finite): a bad limit would end a recording at once, or never."""
    if frames is not None and (isinstance(frames, bool) or not isinstance(frames, int) or frames < 1):
        raise ValueError(f"record: frames={frames!r}: need a whole number >= 1 (or None: no frame limit)")
    checks = [("stall_timeout_s", stall_timeout_s, "> 0", lambda v: v > 0),
              ("scan_tail_s", scan_tail_s, ">= 0", lambda v: v >= 0)]
    if duration_s is not None:
        checks.append(("duration_s", duration_s, "> 0", lambda v: v > 0))
    for name, v, what, ok in checks:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and ok(v)):
            raise ValueError(f"record: {name}={v!r}: need a finite number {what}")


def record(path, cfg, *, radar=None, cfg_lines=None, arm=None, camera=None, camera_intrinsics: dict | None = None,
           frames: int | None = None, duration_s: float | None = None, calibration: dict | None = None,
           metadata: dict | None = None, stop: threading.Event | None = None, configure: bool = True,
           stall_timeout_s: float = 2.0, stop_on_stall: bool = True, scan: bool = False,
           scan_tail_s: float = 0.3) -> RecordStats:
    """Record until ``frames`` radar frames, ``duration_s`` seconds, ``stop`` is set, or the radar stalls
    (with ``scan``: also until the raster is done).

    ``radar`` a :class:`fusegrasp.links.radar.RadarLink`, ``arm`` an :class:`~fusegrasp.links.arm.ArmLink`,
    ``camera`` a started :class:`fusegrasp.links.camera.pipeline` (or pyrealsense2's). ``cfg_lines`` are
    sent to the radar first (default ``to_cfg_lines(cfg)``) when ``configure``. ``scan``: once the radar
    streams, drive the arm through the configuration's serpentine raster
    (:func:`fusegrasp.links.arm.raster_waypoints`) and end ``scan_tail_s`` after its last move
    (``ended_by='scan'``); every waypoint is checked against the workspace before the file is opened or
    anything moves, and a recording that ends early for any reason stops the arm. A stall ends the
    recording (``ended_by='stall'``) with everything before it kept; other link errors are re-raised after
    the file is closed (and readable)."""
    from fusegrasp.config import to_cfg_lines
    from fusegrasp.session import TOPIC_COLOR, TOPIC_DEPTH, TOPIC_INTRINSICS, TOPIC_RECORD_STATS, SessionWriter

    check_options(frames=frames, duration_s=duration_s, stall_timeout_s=stall_timeout_s, scan_tail_s=scan_tail_s)
    waypoints = None
    if scan:
        from fusegrasp.links.arm import check_raster

        if arm is None:
            raise ValueError("record(scan=True) needs the arm: it drives the raster")
        waypoints = check_raster(cfg, workspace=arm.workspace)   # the link's limits; before anything is written or moves
    stats = RecordStats()
    stop = stop or threading.Event()
    lines = list(cfg_lines) if cfg_lines is not None else to_cfg_lines(cfg)
    meta = {"source": "fusegrasp record"} | (metadata or {})
    t_start = time.monotonic()
    cam_q: queue.Queue = queue.Queue(maxsize=64)
    cam_stop = threading.Event()
    err: BaseException | None = None
    with SessionWriter(path, cfg, metadata=meta) as w:
        w.write_ti_cfg(lines)
        if calibration:
            w.write_calibration(calibration)
        if camera is not None and camera_intrinsics is not None:
            w.write_json(TOPIC_INTRINSICS, camera_intrinsics)
        cam_thread = None
        if camera is not None:
            cam_thread = threading.Thread(target=_camera_thread, args=(camera, cam_q, cam_stop, stats.camera_errors),
                                          daemon=True, name="camera")
            cam_thread.start()
        last_stats = time.monotonic()

        def flush_stats():
            if radar is not None:
                s = radar.stats
                stats.radar_frames, stats.radar_missing = s.frames, s.missing_frames
                stats.radar_duplicates, stats.radar_dropped_bytes = s.duplicate_frames, s.dropped_bytes
                stats.radar_corrupt_frames, stats.radar_gaps = s.corrupt_frames, list(s.gaps)
            if arm is not None:
                a = arm.stats
                stats.arm_samples, stats.arm_missing, stats.arm_incomplete = a["samples"], a["missing"], a["incomplete"]
            stats.duration_s = time.monotonic() - t_start
            w.write_json(TOPIC_RECORD_STATS, stats.to_dict(), time.monotonic())

        def drain_side():
            if arm is not None:
                for p in arm.drain():
                    w.write_pose(p.seq, p.arm_time_s, p.host_time_s, p.xyz_m, p.quat_wxyz)
                for t, bus_t, arb, data in arm.drain_raw():
                    w.write_can(arb, data, t, bus_t)
                    stats.can_frames += 1
            while not cam_q.empty():
                fs = cam_q.get_nowait()
                for f in fs:
                    a = f.get_data()
                    if f.kind == "depth" or getattr(f, "fmt", "") == "z16":
                        w.write_image(TOPIC_DEPTH, a, b"Z16 ", f.get_frame_number(), f.host_time_s, f.get_timestamp() / 1e3)
                    else:
                        fmt = {"rgb8": b"RGB8", "bgr8": b"BGR8", "yuyv": b"YUYV"}.get(f.fmt, b"RGB8")
                        w.write_image(TOPIC_COLOR, a, fmt, f.get_frame_number(), f.host_time_s, f.get_timestamp() / 1e3)
                stats.camera_frames += 1

        last_rx = t_start
        cancel, scan_done, scan_errors = threading.Event(), threading.Event(), []
        raster = None
        try:
            if radar is not None and configure:
                radar.reset_stream()
                radar.configure(lines)
            last_rx = time.monotonic()
            if waypoints is not None:
                raster = threading.Thread(target=_raster_thread, daemon=True, name="raster",
                                          args=(arm, cfg, waypoints, cancel, scan_done, scan_errors))
                raster.start()
            done_at = None
            while not stop.is_set():
                now = time.monotonic()
                if duration_s is not None and now - t_start >= duration_s:
                    stats.ended_by = "duration"
                    break
                if scan_done.is_set():
                    if scan_errors:
                        err = scan_errors[0]
                        stats.ended_by, stats.error = "error", f"arm raster: {type(err).__name__}: {err}"
                        break
                    done_at = done_at or now
                    if now - done_at >= scan_tail_s:
                        stats.ended_by = "scan"
                        break
                if radar is not None:
                    got = radar.read(0.1)
                    for rx in got:
                        w.write_radar_frame(rx.wire, rx.host_time_s, rx.device_time_s or 0.0)
                    if got:
                        last_rx = now
                    elif now - last_rx > stall_timeout_s:
                        if stop_on_stall:
                            stats.ended_by = "stall"
                            stats.error = (f"radar data port {radar.data_name}: no frame for {stall_timeout_s:.1f} s "
                                           f"after {radar.stats.frames} frames")
                            break
                    if frames is not None and radar.stats.frames >= frames:
                        stats.ended_by = "frames"
                        break
                else:
                    time.sleep(0.05)
                drain_side()
                if now - last_stats >= 1.0:
                    flush_stats()
                    last_stats = now
            else:
                stats.ended_by = stats.ended_by or "stopped"
        except LinkError as exc:
            stats.ended_by, stats.error = "error", str(exc)
            err = exc
        finally:
            cam_stop.set()
            if raster is not None and stats.ended_by != "scan":   # ended early: the arm must not go on alone
                cancel.set()                                      # before stop(): no move is sent after it
                try:
                    arm.stop()                                    # needs no pose: it goes out whatever the arm's
                except Exception as exc:                          # noqa: BLE001 — go on closing the file
                    why = f"could not stop the arm after the recording ended ({type(exc).__name__}: {exc})"
                    log.error("%s: STOP IT BY HAND", why)
                    stats.error = f"{stats.error}; {why}" if stats.error else why     # kept in the session too
                raster.join(timeout=2.0)
                if raster.is_alive():
                    log.error("the raster thread did not end within 2 s of the stop")
            if cam_thread is not None:
                cam_thread.join(timeout=3.0)      # its last wait ends within 2 s; the caller then stops the camera
            try:
                drain_side()
            except Exception:
                pass
            if radar is not None:
                try:
                    radar.command("sensorStop", check=False)
                except LinkError:
                    pass
            flush_stats()
    if err is not None:
        raise err
    log.info("recorded %s: %s", Path(path), stats.summary())
    return stats
