"""A simulated arm controller on a python-can bus: the same protocol as the real one.

Kinematics: straight-line moves with a trapezoidal speed profile under the commanded (and the
workspace's) speed and acceleration limits, the tool turning to the commanded orientation along the
same profile (the shortest rotation, its rate limited to ``max_turn_rate_rad_s``: a long turn on a
short path slows the move down); Gaussian position noise on the reported pose; the 1 kHz
pose stream stamped with the arm's own clock (offset and drift against the host's monotonic clock);
status at 100 Hz and on every command. A target outside the workspace or its orientation limits is
refused (STATE rejected, ERROR outside_workspace / orientation_limit …), as a controller's own safety
check would. A stop (ARM_CMD_TARGET with MODE stop) ends the move at once where the arm is. A command
frame of the wrong length is ignored (counted in ``bad_frames``): it does not end the controller.

Scripted mode (:meth:`SimArm.follow`) plays a given trajectory (a function of time) instead of
executing moves: the emulator uses it so the arm moves exactly along the path a simulated radar scan
was computed for. A move commanded meanwhile (the raster's) is acknowledged and reported moving until
the scripted tool passes within ``SCRIPT_REACH_M`` of its target, so a raster driven over a scripted
scan takes the scan's time; when the script's window ends the arm stays where the script left it,
takes moves again, and any move still waiting is reported done.
"""
from __future__ import annotations

import math
import time

import numpy as np
from scipy.spatial.transform import Rotation

from .codec import CMD_EXEC, CMD_ORIENT, CMD_TARGET, MODE_STOP, STATUS, encode_pose, load_dbc
from .link import tilt_yaw_deg
from .sim_controller import SimController

__all__ = ["SimArm", "TrapezoidMove", "SCRIPT_REACH_M"]

#: a move commanded during a scripted scan is done once the script's tool comes this close to its target
SCRIPT_REACH_M = 3e-3


class TrapezoidMove:
    """Straight line from ``p0`` to ``p1`` and the shortest turn from ``q0`` to ``q1`` (w, x, y, z), speed
    ≤ v, acceleration ≤ a, turn rate ≤ ``max_turn_rate``, starting at ``t0``.

    Both follow one trapezoid over a path of length D = max(L, θ·v/max_turn_rate) (L the distance, θ the
    turn angle): the tool moves L/D and turns θ/D of the way per metre of it."""

    def __init__(self, p0, p1, v: float, a: float, t0: float, q0=(1.0, 0.0, 0.0, 0.0), q1=(1.0, 0.0, 0.0, 0.0),
                 max_turn_rate: float = 1.5):
        self.p0, self.p1 = np.asarray(p0, float), np.asarray(p1, float)
        self.q0, self.q1 = tuple(float(v) for v in q0), tuple(float(v) for v in q1)
        self.r0 = Rotation.from_quat(_xyzw(q0))
        self.turn = (self.r0.inv() * Rotation.from_quat(_xyzw(q1))).as_rotvec()
        self.L = max(float(np.linalg.norm(self.p1 - self.p0)), float(np.linalg.norm(self.turn)) * v / max_turn_rate)
        self.t0 = t0
        ta = v / a
        if a * ta * ta > self.L:          # triangle profile
            ta = math.sqrt(self.L / a)
            v = a * ta
        self.v, self.a, self.ta = v, a, ta
        self.tc = (self.L - a * ta * ta) / v if v > 0 else 0.0
        self.T = 2 * ta + self.tc

    def s(self, t: float) -> float:
        t = min(max(t - self.t0, 0.0), self.T)
        a, v, ta, tc = self.a, self.v, self.ta, self.tc
        if t < ta:
            return 0.5 * a * t * t
        if t < ta + tc:
            return 0.5 * a * ta * ta + v * (t - ta)
        r = self.T - t
        return self.L - 0.5 * a * r * r

    def _fraction(self, t: float) -> float:
        return self.s(t) / self.L if self.L > 0 else 1.0

    def position(self, t: float) -> np.ndarray:
        return self.p0 + (self.p1 - self.p0) * self._fraction(t)

    def orientation(self, t: float) -> tuple:
        """The tool's orientation (w, x, y, z) at ``t``: exactly ``q0`` for a move without a turn and exactly
        ``q1`` once the move is done (as the position ends exactly at ``p1``), so a held orientation does not
        drift by rounding over many moves; in between, along the shortest turn."""
        f = self._fraction(t)
        if not self.turn.any():
            return self.q0
        if f >= 1.0:
            return self.q1
        x, y, z, w = (self.r0 * Rotation.from_rotvec(self.turn * f)).as_quat()
        return (float(w), float(x), float(y), float(z))

    def done(self, t: float) -> bool:
        return t - self.t0 >= self.T


def _xyzw(q_wxyz) -> list:
    """SciPy's scalar-last order."""
    return [q_wxyz[1], q_wxyz[2], q_wxyz[3], q_wxyz[0]]


class SimArm(SimController):
    commands = (CMD_TARGET, CMD_ORIENT, CMD_EXEC)
    """The arm controller: listens for commands and streams poses on its own python-can bus object."""

    def __init__(self, bus, workspace, *, start_xyz=(0.0, 0.0, 0.4), rate_hz: float = 1000.0,
                 position_noise_m: float = 0.0, clock_offset_s: float = 1234.5, clock_drift_ppm: float = -15.0,
                 seed: int = 0, quat_wxyz=(1.0, 0.0, 0.0, 0.0), max_turn_rate_rad_s: float = 1.5):
        self.bus, self.ws = bus, workspace
        self.rate_hz = rate_hz
        self.noise = position_noise_m
        self.clock_offset_s, self.drift = clock_offset_s, clock_drift_ppm * 1e-6
        self.rng = np.random.default_rng(seed)
        self.quat = tuple(float(v) for v in quat_wxyz)
        self.max_turn_rate = max_turn_rate_rad_s
        self.pos = np.asarray(start_xyz, float)
        self.move: TrapezoidMove | None = None
        self.state, self.error, self.ack, self.moves_done = 0, 0, 0, 0
        self._staged: dict[int, dict] = {}      # CMD_SEQ -> the target and orientation frames' signals
        self._script = None
        self._window: tuple[float, float] | None = None
        self._pending: np.ndarray | None = None   # a move's target while the script moves the arm
        self.epoch = time.monotonic()
        self.sent = 0
        self.lost = 0                      # samples skipped after a stall of over a second (see _stream)
        self.lateness_s: list[float] = []  # send time − servo tick of each sample (this host's load)
        self.paused_until = 0.0           # a fault: the stream stops (cable pulled) until then
        self.fault_next = False           # a fault: the next move ends in STATE fault (a protective stop)
        SimController.__init__(self, bus, "simarm", self._stream)

    def _clock(self) -> float:
        """The time moves are planned on: this host's monotonic clock (a physics-driven arm uses its own)."""
        return time.monotonic()

    def arm_time(self, mono: float) -> float:
        return self.clock_offset_s + (mono - self.epoch) * (1.0 + self.drift)

    def follow(self, position_fn, t_zero_mono: float, window_s: tuple[float, float] | None = None) -> None:
        """Scripted motion: pose at monotonic time m is ``position_fn(m − t_zero_mono)``; poses are
        streamed only while that time lies in ``window_s`` (if given)."""
        with self._lock:
            self._script = (position_fn, t_zero_mono)
            self._window = window_s
            if self.move is not None:          # a move under way is now the script's to finish
                self._pending, self.move, self.state = self.move.p1.copy(), None, 1

    # ------------------------------------------------------------------
    def _position(self, m: float) -> tuple[np.ndarray, tuple, bool]:
        """Position, orientation (w, x, y, z) and whether it is moving, at monotonic time ``m``."""
        with self._lock:
            if self._script is not None:
                fn, t0 = self._script
                end = self._window[1] if self._window is not None else None
                if end is None or m - t0 <= end:
                    p = np.asarray(fn(np.array([m - t0]))[0], float)
                    if self._pending is not None and np.linalg.norm(p - self._pending) <= SCRIPT_REACH_M:
                        self._pending, self.state, self.moves_done = None, 0, self.moves_done + 1
                        self._status()
                    return p, self.quat, True
                # the script's window is over: the arm holds where it ended and takes moves again
                self.pos = np.asarray(fn(np.array([end]))[0], float)
                self._script = self._window = None
                if self._pending is not None:
                    self._pending, self.state, self.moves_done = None, 0, self.moves_done + 1
                    self._status()
            if self.move is not None:
                p, q = self.move.position(m), self.move.orientation(m)
                if self.move.done(m):
                    self.pos, self.quat, self.move = self.move.p1.copy(), q, None
                    self.state, self.moves_done = 0, self.moves_done + 1
                    self._status()
                return p, q, self.move is not None
            return self.pos, self.quat, False

    def _stream(self) -> None:
        import can

        period = 1.0 / self.rate_hz
        k = 0
        next_t = time.monotonic()
        last_status = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now < next_t:
                time.sleep(min(next_t - now, 0.002))
                continue
            m = next_t                       # the sample's own time (the controller's servo tick)
            next_t += period
            if now - next_t > 1.0:
                # stalled for over a second (a suspended process): those samples are lost, and their
                # sequence numbers with them, so the receiver counts them
                lost = int((now - next_t) / period)
                next_t += lost * period
                k += lost
                self.lost += lost
            # otherwise a late thread catches up: each sample keeps the pose of its own servo tick (a gap
            # would leave the receiver interpolating over the arm's turns)
            p, q, moving = self._position(m)
            if m < self.paused_until:
                continue
            if self._window is not None and self._script is not None:
                tt = m - self._script[1]
                if not (self._window[0] <= tt <= self._window[1]):
                    continue
            if self.noise:
                p = p + self.rng.normal(0.0, self.noise, 3)
            for arb, data in encode_pose(k, self.arm_time(m), p, q, moving=moving):
                try:
                    self.bus.send(can.Message(arbitration_id=arb, data=data, is_extended_id=False))
                except can.CanError:
                    pass
            k += 1
            self.sent += 1
            if len(self.lateness_s) < 200_000:
                self.lateness_s.append(time.monotonic() - m)   # how far behind its own servo tick it sent
            if m - last_status >= 0.01:
                last_status = m
                self._status()

    def _status(self) -> None:
        import can

        data = load_dbc().get_message_by_frame_id(STATUS).encode(
            {"CMD_SEQ_ACK": self.ack, "STATE": self.state, "ERROR": self.error, "MOVES_DONE": self.moves_done & 0xFFFF})
        try:
            self.bus.send(can.Message(arbitration_id=STATUS, data=data, is_extended_id=False))
        except can.CanError:
            pass

    def on_command(self, frame_id: int, sig: dict) -> None:
        s = int(sig["CMD_SEQ"])
        if frame_id == CMD_TARGET and int(sig["MODE"]) == MODE_STOP:
            with self._lock:                   # a stop acts at once: no target, no ARM_CMD_EXEC
                now = self._clock()
                if self.move is not None:
                    self.pos, self.quat = self.move.position(now), self.move.orientation(now)
                if self._script is not None:       # a stop halts a scripted scan too, where it is
                    fn, t0 = self._script
                    self.pos = np.asarray(fn(np.array([now - t0]))[0], float)
                    self._script = self._window = None
                self.move, self.state, self.error, self.ack = None, 0, 0, s
                self._pending = None
                self._staged.clear()
                self._status()
            return
        if frame_id != CMD_EXEC:
            self._staged.setdefault(s, {})[frame_id] = sig
            return
        with self._lock:
            self.ack = s
            staged = self._staged.pop(s, {})
            if CMD_TARGET not in staged or CMD_ORIENT not in staged:
                self.state, self.error = 2, 4
                self._status()
                return
            t, o = staged[CMD_TARGET], staged[CMD_ORIENT]
            target = np.array([float(t["X"]), float(t["Y"]), float(sig["Z"])])
            qx, qy, qz = float(o["QX"]), float(o["QY"]), float(o["QZ"])
            quat = (math.sqrt(max(0.0, 1.0 - qx * qx - qy * qy - qz * qz)), qx, qy, qz)
            tilt, yaw = tilt_yaw_deg(quat)
            v, a = float(sig["SPEED"]), float(sig["ACCEL"])
            now = self._clock()
            cur = self.move.position(now) if self.move is not None else self.pos
            cur_q = self.move.orientation(now) if self.move is not None else self.quat
            if self.fault_next:
                self.fault_next = False
                self.state, self.error = 3, 0
            elif not all(lo <= c <= hi for c, (lo, hi) in zip(target, (self.ws.x_m, self.ws.y_m, self.ws.z_m))):
                self.state, self.error = 2, 1
            elif not (tilt <= self.ws.max_tilt_deg + 0.01 and
                      self.ws.yaw_deg[0] - 0.01 <= yaw <= self.ws.yaw_deg[1] + 0.01):
                self.state, self.error = 2, 5
            elif not 0 < v <= self.ws.max_speed_m_s + 1e-5:
                self.state, self.error = 2, 2
            elif not 0 < a <= self.ws.max_accel_m_s2 + 1e-4:
                self.state, self.error = 2, 3
            elif self._script is not None:     # scripted: acknowledge; done once the script gets there
                self._pending, self.state, self.error = target, 1, 0
            else:
                self.move = TrapezoidMove(cur, target, v, a, now, cur_q, quat, self.max_turn_rate)
                self.state, self.error = (1, 0) if self.move.T > 0 else (0, 0)
                if self.move.T == 0:
                    self.pos, self.quat = target, quat
                    self.move, self.moves_done = None, self.moves_done + 1
            self._status()
