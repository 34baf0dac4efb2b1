"""The host side of the arm: pose stream in, motion commands out, every target checked first."""
from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque

import numpy as np

from ..errors import DeviceNotFound, LinkIOError, LinkTimeout, OpenFailed
from .codec import (CMD_EXEC, CMD_ORIENT, CMD_TARGET, ERRORS, GRIP_CMD, GRIP_ERRORS, GRIP_GRASP, GRIP_MOVE, GRIP_RELEASE,
                    GRIP_STATES, GRIP_STATUS, GRIP_STOP, MODE_MOVE, MODE_STOP, STATES, STATUS, PoseAssembler, PoseSample,
                    load_dbc, quat_signals)

log = logging.getLogger(__name__)

__all__ = ["ArmLink", "HOME_QUAT", "WorkspaceError", "check_grip", "check_raster", "check_target", "open_arm",
           "raster_waypoints", "tilt_yaw_deg"]

#: the tool's reference orientation (w, x, y, z): the radar looking straight down; the scan holds it
HOME_QUAT = (1.0, 0.0, 0.0, 0.0)
#: beyond this rotation from the reference (w < 0.5) the DBC's implied-w quaternion loses resolution
MAX_ROTATION_DEG = 120.0


class WorkspaceError(ValueError):
    """A motion target outside the configured workspace or limits; nothing was sent."""


def _number(value, what: str, desc: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise WorkspaceError(f"{desc}: {what} {value!r} is not a number") from None
    if not math.isfinite(v):
        raise WorkspaceError(f"{desc}: {what} {v} is not finite")
    return v


def _timeout(value, what: str) -> float:
    """A wait's timeout: a finite number of seconds > 0 (a NaN deadline would never pass)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise WorkspaceError(f"{what}: timeout {value!r} is not a number of seconds") from None
    if not (math.isfinite(v) and v > 0):
        raise WorkspaceError(f"{what}: timeout {v} s must be a finite number of seconds > 0")
    return v


def tilt_yaw_deg(quat_wxyz) -> tuple[float, float]:
    """Tilt of the tool's axis from the vertical and yaw about the vertical, degrees, of a unit quaternion
    with w ≥ 0: its swing-twist split about z (the twist is the yaw, in [−180, 180]; the swing tilts the axis)."""
    w, x, y, z = quat_wxyz
    tilt = math.degrees(math.acos(min(1.0, max(-1.0, 1.0 - 2.0 * (x * x + y * y)))))
    return tilt, math.degrees(2.0 * math.atan2(z, w))


def _unit_quat(quat_wxyz, desc: str) -> tuple[float, float, float, float]:
    try:
        q = tuple(float(v) for v in quat_wxyz)
    except (TypeError, ValueError):
        raise WorkspaceError(f"{desc}: orientation {quat_wxyz!r} is not a (w, x, y, z) quaternion") from None
    if len(q) != 4 or not all(math.isfinite(v) for v in q):
        raise WorkspaceError(f"{desc}: orientation {q} is not a finite (w, x, y, z) quaternion")
    n = math.sqrt(sum(v * v for v in q))
    if abs(n - 1.0) > 1e-3:
        raise WorkspaceError(f"{desc}: orientation {q} is not a unit quaternion (norm {n:.4g})")
    sign = 1.0 if q[0] >= 0 else -1.0
    return tuple(sign * v / n for v in q)


def check_target(xyz, workspace, *, quat_wxyz=None, speed_m_s: float | None = None, accel_m_s2: float | None = None,
                 label: str = "target") -> None:
    """Raise :class:`WorkspaceError` naming the pose and the limit it breaks (``cfg.workspace``).

    Every value must be a finite number; a speed or acceleration must lie in (0, limit] (0 is refused:
    a move at speed 0 never ends). The orientation (``quat_wxyz``, a unit quaternion) must keep the tool's
    axis within ``workspace.max_tilt_deg`` of the vertical, its yaw within ``workspace.yaw_deg``, and be
    within 120° of the reference (what the DBC encodes at full resolution). Comparisons are written so that
    a NaN limit refuses the target too."""
    try:
        xyz = tuple(float(v) for v in xyz)
    except (TypeError, ValueError):
        raise WorkspaceError(f"{label} {xyz!r} is not an (x, y, z) position in metres") from None
    if len(xyz) != 3 or not all(math.isfinite(v) for v in xyz):
        raise WorkspaceError(f"{label} {xyz} is not a finite (x, y, z) position in metres")
    desc = f"{label} (x={xyz[0]:.4f}, y={xyz[1]:.4f}, z={xyz[2]:.4f}) m"
    for v, (lo, hi), name in zip(xyz, (workspace.x_m, workspace.y_m, workspace.z_m), "xyz"):
        if not v >= lo:
            raise WorkspaceError(f"{desc}: {name} = {v:.4f} m is below workspace.{name}_m minimum {lo} m")
        if not v <= hi:
            raise WorkspaceError(f"{desc}: {name} = {v:.4f} m is above workspace.{name}_m maximum {hi} m")
    if quat_wxyz is not None:
        q = _unit_quat(quat_wxyz, desc)
        tilt, yaw = tilt_yaw_deg(q)
        turn = math.degrees(2.0 * math.acos(min(1.0, q[0])))
        if not turn <= MAX_ROTATION_DEG:
            raise WorkspaceError(f"{desc}: orientation {turn:.1f}° from the reference is beyond the "
                                 f"{MAX_ROTATION_DEG:g}° the DBC's quaternion encodes at full resolution")
        if not tilt <= workspace.max_tilt_deg:
            raise WorkspaceError(f"{desc}: tilt {tilt:.2f}° from the vertical is above workspace.max_tilt_deg "
                                 f"{workspace.max_tilt_deg}°")
        lo, hi = workspace.yaw_deg
        if not lo <= yaw <= hi:
            raise WorkspaceError(f"{desc}: yaw {yaw:.2f}° is outside workspace.yaw_deg [{lo}, {hi}]°")
    _check_rates(desc, ((speed_m_s, workspace.max_speed_m_s, "speed", "m/s", "workspace.max_speed_m_s"),
                        (accel_m_s2, workspace.max_accel_m_s2, "acceleration", "m/s²", "workspace.max_accel_m_s2")))


def _check_rates(desc: str, items) -> None:
    """Each (value, limit, what, unit, key) with a value given: a finite number in (0, limit]."""
    for value, limit, what, unit, key in items:
        if value is None:
            continue
        v = _number(value, what, desc)
        if not 0 < v <= limit:
            raise WorkspaceError(f"{desc}: {what} {v} {unit} is outside (0, {key} = {limit}] {unit}")


def check_grip(gripper, *, width_m: float | None = None, speed_m_s: float | None = None,
               force_n: float | None = None, label: str = "gripper command") -> None:
    """Raise :class:`WorkspaceError` unless each given value is a finite number within ``cfg.gripper``'s
    range (``opening_m``, ``speed_m_s``, ``force_n``)."""
    for value, (lo, hi), what, unit, key in ((width_m, gripper.opening_m, "width", "m", "opening_m"),
                                             (speed_m_s, gripper.speed_m_s, "speed", "m/s", "speed_m_s"),
                                             (force_n, gripper.force_n, "force", "N", "force_n")):
        if value is None:
            continue
        v = _number(value, what, label)
        if not lo <= v <= hi:
            raise WorkspaceError(f"{label}: {what} {v} {unit} is outside gripper.{key} [{lo}, {hi}] {unit}")


def raster_waypoints(cfg) -> list[tuple[tuple[float, float, float], float]]:
    """The serpentine scan as (target, speed) moves: to each pass's start, then along it at scan speed.

    Pass lines are those of docs/design.md §3 (``derive(cfg).aperture_x_m`` / ``pass_y_m``), extended by one
    frame pitch at each end; the moves between passes go at the workspace's speed limit."""
    from ...config import derive

    d = derive(cfg)
    x = d.aperture_x_m
    x0, x1 = float(x[0] - d.dx_m), float(x[-1] + d.dx_m)
    z = float(cfg.scan.z0_m)
    fast = float(cfg.workspace.max_speed_m_s)
    out = []
    for i, y in enumerate(d.pass_y_m):
        a, b = (x0, x1) if i % 2 == 0 else (x1, x0)
        out.append(((a, float(y), z), fast))
        out.append(((b, float(y), z), float(d.scan_speed_m_s)))
    return out


def check_raster(cfg, waypoints=None, accel_m_s2: float | None = None, workspace=None) -> list:
    """The raster's (target, speed) moves (default :func:`raster_waypoints`, at the reference orientation
    :data:`HOME_QUAT`, which the scan holds), every one checked against
    ``workspace`` (default ``cfg.workspace``) before any is sent: :class:`WorkspaceError` names the first
    that breaks a limit."""
    ws = workspace if workspace is not None else cfg.workspace
    wps = list(waypoints) if waypoints is not None else raster_waypoints(cfg)
    accel = ws.max_accel_m_s2 if accel_m_s2 is None else accel_m_s2
    for i, (xyz, v) in enumerate(wps):
        check_target(xyz, ws, quat_wxyz=HOME_QUAT, speed_m_s=v, accel_m_s2=accel, label=f"raster waypoint {i}")
    return wps


def _open_bus(interface: str, channel, bitrate: int | None, **kw):
    import can

    try:
        args = dict(interface=interface, channel=channel, **kw)
        if bitrate and interface not in ("virtual", "udp_multicast"):
            args["bitrate"] = bitrate
        if interface == "udp_multicast":
            args.setdefault("fd", False)
        if interface == "tcp_hub":        # this package's own: built here, so it works without an installed entry point
            from .tcphub import TcpHubBus

            return TcpHubBus(channel, **kw)
        return can.Bus(**args)
    except can.CanInterfaceNotImplementedError as exc:
        raise DeviceNotFound(f"CAN interface {interface!r} is not available ({exc}); python-can interfaces: "
                             f"socketcan, virtual, udp_multicast, tcp_hub, pcan, kvaser, … (check the driver is installed)") from exc
    except (can.CanInitializationError, OSError) as exc:
        hint = (f"check `ip link show {channel}` and bring it up: sudo ip link set {channel} up type can bitrate "
                f"{bitrate or 1000000}" if interface == "socketcan" else "check the adapter is plugged in and free")
        raise OpenFailed(f"could not open CAN {interface}:{channel}: {exc}; {hint}") from exc


class ArmLink:
    """Pose stream, motion commands and the gripper over one python-can bus.

    ``gripper``: the gripper's limits (``cfg.gripper``; default :class:`~fusegrasp.config.GripperConfig`).
    With ``raw_log`` every frame received and every frame sent is kept (:meth:`drain_raw`): the bus log."""

    def __init__(self, bus, *, workspace, gripper=None, name: str = "arm", rate_hz: float = 1000.0,
                 stall_timeout_s: float = 1.0, keep: int = 200_000, raw_log: bool = False):
        import can

        from ...config.schema import GripperConfig

        self.bus, self.workspace, self.name = bus, workspace, name
        self.gripper = gripper if gripper is not None else GripperConfig()
        self.stall_timeout_s = stall_timeout_s
        self.assembler = PoseAssembler(rate_hz)
        self.poses: deque[PoseSample] = deque(maxlen=keep)
        self._new: deque[PoseSample] = deque()
        self.raw: deque | None = deque(maxlen=keep * 3) if raw_log else None
        self._cv = threading.Condition()
        self._cmd_lock = threading.Lock()      # a stop and a raster's next move never interleave
        self._cmd_seq = 0
        self._grip_seq = 0
        self.status = {"CMD_SEQ_ACK": -1, "STATE": 0, "ERROR": 0, "MOVES_DONE": 0}
        self.grip_status: dict = {"CMD_SEQ_ACK": -1, "STATE": 0, "ERROR": 0, "WIDTH": math.nan, "FORCE": math.nan,
                                  "OBJECT_DETECTED": 0, "OBJECT_LOST": 0, "FAULT": 0}
        self._status_n = 0
        self.last_rx = 0.0
        self._notifier = can.Notifier(bus, [self._on_message], timeout=0.05)

    # ------------------------------------------------------------------ receive
    def _on_message(self, msg) -> None:
        t = time.monotonic()
        self.last_rx = t
        if msg.is_error_frame or msg.is_remote_frame:
            return
        if self.raw is not None:
            self.raw.append((t, msg.timestamp, msg.arbitration_id, bytes(msg.data)))
        if msg.arbitration_id in (STATUS, GRIP_STATUS):
            try:
                sig = load_dbc().decode_message(msg.arbitration_id, bytes(msg.data), decode_choices=False)
            except Exception as exc:      # a frame the DBC cannot decode: count, go on
                log.debug("undecodable CAN frame %x: %s", msg.arbitration_id, exc)
                return
            with self._cv:
                if msg.arbitration_id == STATUS:
                    self.status = {k: int(v) for k, v in sig.items()}
                    self._status_n += 1
                else:
                    self.grip_status = {k: (float(v) if k in ("WIDTH", "FORCE") else int(v)) for k, v in sig.items()}
                self._cv.notify_all()
            return
        try:
            s = self.assembler.feed(msg.arbitration_id, msg.data, t)
        except Exception as exc:          # a frame the DBC cannot decode: count, go on
            log.debug("undecodable CAN frame %x: %s", msg.arbitration_id, exc)
            return
        if s is not None:
            with self._cv:
                self.poses.append(s)
                self._new.append(s)
                self._cv.notify_all()

    def read_poses(self, n: int, timeout_s: float | None = None) -> list[PoseSample]:
        """Wait for ``n`` new samples; ``LinkTimeout`` if the stream stalls."""
        timeout_s = self.stall_timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + timeout_s
        with self._cv:
            target = self.assembler.samples + n
            while self.assembler.samples < target:
                left = deadline - time.monotonic()
                if left <= 0:
                    got = n - (target - self.assembler.samples)
                    raise LinkTimeout(f"arm {self.name}: {got} of {n} pose samples in {timeout_s:.1f} s; check the "
                                      f"CAN cable and termination, the bitrate (1 Mbit/s) and that the arm controller "
                                      f"streams poses")
                self._cv.wait(min(left, 0.05))
            return list(self.poses)[-n:]

    def drain(self) -> list[PoseSample]:
        """The samples received since the last call (for a recorder)."""
        out = []
        while self._new:
            out.append(self._new.popleft())
        return out

    def drain_raw(self) -> list:
        out = []
        while self.raw:
            out.append(self.raw.popleft())
        return out

    def latest(self, timeout_s: float | None = None) -> PoseSample:
        return self.read_poses(1, timeout_s)[-1]

    # ------------------------------------------------------------------ commands
    def _send(self, arb_id: int, data: bytes) -> None:
        import can

        try:
            self.bus.send(can.Message(arbitration_id=arb_id, data=data, is_extended_id=False), timeout=0.1)
            if self.raw is not None:
                t = time.monotonic()
                self.raw.append((t, t, arb_id, bytes(data)))
        except can.CanError as exc:
            raise LinkIOError(f"arm {self.name}: CAN send failed ({exc}); check the cable, termination and that "
                              f"another node acknowledges (bus-off?)") from exc

    def _encode(self, frame_id: int, signals: dict, desc: str) -> bytes:
        """One command frame from the DBC; a value the DBC cannot carry is refused (nothing sent)."""
        import cantools

        msg = load_dbc().get_message_by_frame_id(frame_id)
        try:
            return msg.encode(signals)
        except (cantools.database.EncodeError, ValueError, TypeError, OverflowError, KeyError) as exc:
            raise WorkspaceError(f"arm {self.name}: {desc} does not fit {msg.name} as the DBC declares it "
                                 f"({exc or type(exc).__name__}); nothing was sent") from None

    def send_move(self, xyz, quat_wxyz=HOME_QUAT, *, speed_m_s: float, accel_m_s2: float) -> int:
        """Check the target (position and orientation), encode ARM_CMD_TARGET, ARM_CMD_ORIENT and
        ARM_CMD_EXEC, then send all three; the command's sequence number. A check or encoding failure
        raises :class:`WorkspaceError` with nothing sent."""
        check_target(xyz, self.workspace, quat_wxyz=quat_wxyz, speed_m_s=speed_m_s, accel_m_s2=accel_m_s2)
        s = (self._cmd_seq + 1) & 0xFF
        desc = f"move {tuple(float(v) for v in xyz)} m at {speed_m_s} m/s, {accel_m_s2} m/s²"
        frames = [(CMD_TARGET, self._encode(CMD_TARGET, {"CMD_SEQ": s, "X": xyz[0], "Y": xyz[1], "MODE": MODE_MOVE}, desc)),
                  (CMD_ORIENT, self._encode(CMD_ORIENT, {"CMD_SEQ": s} | quat_signals(quat_wxyz), desc)),
                  (CMD_EXEC, self._encode(CMD_EXEC, {"CMD_SEQ": s, "Z": xyz[2], "SPEED": speed_m_s,
                                                     "ACCEL": accel_m_s2}, desc))]
        self._cmd_seq = s
        for arb_id, data in frames:       # encoded whole above: a command goes out whole or not at all
            self._send(arb_id, data)
        return s

    def wait_done(self, cmd_seq: int, timeout_s: float, cancel: threading.Event | None = None) -> dict:
        """Wait until the arm acknowledged ``cmd_seq`` and is idle again; raise if it refused it. Returns
        early (the last status) once ``cancel`` is set."""
        deadline = time.monotonic() + _timeout(timeout_s, f"arm {self.name}: wait for command {cmd_seq}")
        with self._cv:
            while True:
                st = self.status
                if cancel is not None and cancel.is_set():
                    return dict(st)
                if st["CMD_SEQ_ACK"] == cmd_seq:
                    if STATES.get(st["STATE"]) in ("rejected", "fault"):
                        raise LinkIOError(f"arm {self.name} {STATES[st['STATE']]} command {cmd_seq}: "
                                          f"{ERRORS.get(st['ERROR'], st['ERROR'])}")
                    if STATES.get(st["STATE"]) == "idle":
                        return dict(st)
                left = deadline - time.monotonic()
                if left <= 0:
                    raise LinkTimeout(f"arm {self.name}: command {cmd_seq} not finished within {timeout_s:.1f} s "
                                      f"(last status {STATES.get(st['STATE'])}, ack {st['CMD_SEQ_ACK']}); is the arm "
                                      f"enabled and out of protective stop?")
                self._cv.wait(min(left, 0.05))

    def move_to(self, xyz, quat_wxyz=HOME_QUAT, *, speed_m_s: float | None = None, accel_m_s2: float | None = None,
                timeout_s: float | None = None, cancel: threading.Event | None = None) -> dict:
        """Move to the position and tool orientation (default the reference: the radar looking down) and
        wait until done. With ``cancel``: nothing is sent once it is set (checked under the command lock
        that :meth:`stop` takes, so no move follows a stop), and the wait ends when it is set."""
        speed = self.workspace.max_speed_m_s if speed_m_s is None else speed_m_s
        accel = self.workspace.max_accel_m_s2 if accel_m_s2 is None else accel_m_s2
        check_target(xyz, self.workspace, quat_wxyz=quat_wxyz, speed_m_s=speed, accel_m_s2=accel)
        if timeout_s is not None:
            timeout_s = _timeout(timeout_s, f"arm {self.name}: move to {tuple(float(v) for v in xyz)} m")
        cur = self.latest().xyz_m
        dist = float(np.linalg.norm(np.subtract(xyz, cur)))
        if not math.isfinite(dist):       # a reported pose that is not a number: the longest move there is
            ws = self.workspace
            dist = math.dist((ws.x_m[0], ws.y_m[0], ws.z_m[0]), (ws.x_m[1], ws.y_m[1], ws.z_m[1]))
        t_est = dist / speed + speed / accel
        with self._cmd_lock:
            if cancel is not None and cancel.is_set():
                return dict(self.status)
            s = self.send_move(xyz, quat_wxyz, speed_m_s=speed, accel_m_s2=accel)
        return self.wait_done(s, timeout_s if timeout_s is not None else 2.0 + 2.0 * t_est, cancel=cancel)

    def run_raster(self, cfg, *, waypoints=None, accel_m_s2: float | None = None,
                   cancel: threading.Event | None = None) -> int:
        """Execute the serpentine raster (:func:`check_raster` first: every waypoint is checked before the
        first is sent) until done or ``cancel`` is set; returns the number of moves sent."""
        accel = self.workspace.max_accel_m_s2 if accel_m_s2 is None else accel_m_s2
        wps = check_raster(cfg, waypoints, accel, workspace=self.workspace)   # the limits every move is sent under
        for i, (xyz, v) in enumerate(wps):
            if cancel is not None and cancel.is_set():
                return i
            self.move_to(xyz, speed_m_s=v, accel_m_s2=accel, cancel=cancel)
        return len(wps)

    def stop(self) -> None:
        """Stop the arm and the gripper: one ARM_CMD_TARGET frame with MODE stop, which the controller acts
        on at once (the arm stays where it is), then one GRIP_CMD frame with MODE stop (the gripper ends
        any motion and holds what it holds). Neither carries a target, so neither is checked nor depends on
        the pose: they go out whatever the arm's pose or the gripper's state, known or not. The gripper's
        stop is sent even if the arm's fails; the first failure is raised after both were tried. Sent under
        the command lock, after any command being sent has gone out whole."""
        with self._cmd_lock:
            errors = []
            for send in (self._send_arm_stop, self._send_grip_stop):
                try:
                    send()
                except LinkIOError as exc:
                    errors.append(exc)
            if errors:
                raise errors[0]

    def _send_arm_stop(self) -> None:
        s = (self._cmd_seq + 1) & 0xFF
        frame = self._encode(CMD_TARGET, {"CMD_SEQ": s, "X": 0, "Y": 0, "MODE": MODE_STOP}, "stop")
        self._cmd_seq = s
        self._send(CMD_TARGET, frame)

    def _send_grip_stop(self) -> int:
        return self._send_grip(GRIP_STOP, 0.0, 0.0, 0.0, "gripper stop")

    def _send_grip(self, mode: int, width_m: float, speed_m_s: float, force_n: float, desc: str) -> int:
        s = (self._grip_seq + 1) & 0xFF
        frame = self._encode(GRIP_CMD, {"CMD_SEQ": s, "MODE": mode, "WIDTH": width_m, "SPEED": speed_m_s,
                                        "FORCE": force_n}, desc)
        self._grip_seq = s
        self._send(GRIP_CMD, frame)
        return s

    # ------------------------------------------------------------------ gripper
    def _grip_command(self, mode: int, width_m, speed_m_s, force_n, what: str) -> int:
        g = self.gripper
        speed = g.speed_m_s[1] if speed_m_s is None else speed_m_s
        force = g.force_n[0] if force_n is None else force_n
        label = f"gripper {what} (width {width_m} m, speed {speed} m/s, force {force} N)"
        check_grip(g, width_m=width_m, speed_m_s=speed, force_n=force, label=label)
        with self._cmd_lock:
            return self._send_grip(mode, width_m, speed, force, label)

    def grip_move(self, width_m: float, *, speed_m_s: float | None = None, force_n: float | None = None) -> int:
        """Move the jaws to ``width_m`` (on contact: stop there and hold at most ``force_n``, default the
        configured minimum); speed default the configured maximum. Checked against ``cfg.gripper`` first."""
        return self._grip_command(GRIP_MOVE, width_m, speed_m_s, force_n, "move")

    def grasp(self, width_m: float, *, force_n: float, speed_m_s: float | None = None) -> int:
        """Close towards ``width_m`` at ``speed_m_s`` and hold ``force_n`` on contact."""
        return self._grip_command(GRIP_GRASP, width_m, speed_m_s, force_n, "grasp")

    def release(self, width_m: float | None = None, *, speed_m_s: float | None = None) -> int:
        """Open to ``width_m`` (default the configured full opening)."""
        width = self.gripper.opening_m[1] if width_m is None else width_m
        return self._grip_command(GRIP_RELEASE, width, speed_m_s, None, "release")

    def grip_stop(self) -> int:
        """Stop the gripper alone (GRIP_CMD MODE stop: it holds what it holds); never checked, always sent."""
        with self._cmd_lock:
            return self._send_grip_stop()

    def wait_gripper(self, cmd_seq: int, timeout_s: float = 3.0) -> dict:
        """Wait until the gripper acknowledged ``cmd_seq`` and is idle or holding; the status then. Raises
        :class:`LinkIOError` if it refused the command or faulted, :class:`LinkTimeout` if it is not done."""
        deadline = time.monotonic() + _timeout(timeout_s, f"gripper on {self.name}: wait for command {cmd_seq}")
        with self._cv:
            while True:
                st = self.grip_status
                state = GRIP_STATES.get(st["STATE"])
                if st["CMD_SEQ_ACK"] == cmd_seq:
                    if state in ("rejected", "fault") or st["FAULT"]:
                        raise LinkIOError(f"gripper on {self.name} {state} command {cmd_seq}: "
                                          f"{GRIP_ERRORS.get(st['ERROR'], st['ERROR'])}")
                    if state in ("idle", "holding"):
                        return dict(st)
                left = deadline - time.monotonic()
                if left <= 0:
                    raise LinkTimeout(f"gripper on {self.name}: command {cmd_seq} not finished within {timeout_s:.1f} s "
                                      f"(last state {state}, ack {st['CMD_SEQ_ACK']}); is the gripper powered and on "
                                      f"the bus?")
                self._cv.wait(min(left, 0.05))

    # ------------------------------------------------------------------
    @property
    def stats(self) -> dict:
        a = self.assembler
        return {"samples": a.samples, "missing": a.missing, "incomplete": a.incomplete, "gaps": list(a.gaps)}

    def close(self) -> None:
        self._notifier.stop()
        self.bus.shutdown()

    def __enter__(self) -> "ArmLink":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_arm(interface: str = "virtual", channel="fusegrasp-arm", *, config=None, bitrate: int = 1_000_000,
             stall_timeout_s: float = 1.0, raw_log: bool = False, **kw) -> ArmLink:
    """Open the arm on a python-can interface (``socketcan``/``can0``, ``virtual``, ``udp_multicast``,
    ``tcp_hub``/``127.0.0.1:PORT`` (:mod:`.tcphub`, the emulator's loopback bus), …).

    ``interface`` may be ``"INTERFACE:CHANNEL"`` in one string (what ``FUSEGRASP_ARM`` holds)."""
    from ...config import default_config

    if ":" in interface and channel == "fusegrasp-arm":
        interface, channel = interface.split(":", 1)
    cfg = config or default_config()
    bus = _open_bus(interface, channel, bitrate, **kw)
    return ArmLink(bus, workspace=cfg.workspace, gripper=cfg.gripper, name=f"{interface}:{channel}",
                   stall_timeout_s=stall_timeout_s, raw_log=raw_log)
