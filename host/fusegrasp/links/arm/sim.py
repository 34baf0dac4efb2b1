"""A simulated arm controller on a python-can bus: the same protocol as the real one.

Kinematics: straight-line moves with a trapezoidal speed profile under the commanded (and the
workspace's) speed and acceleration limits; Gaussian position noise on the reported pose; the 1 kHz
pose stream stamped with the arm's own clock (offset and drift against the host's monotonic clock);
status at 100 Hz and on every command. A target outside the workspace is refused (STATE rejected,
ERROR outside_workspace), as a controller's own safety check would.

Scripted mode (:meth:`SimArm.follow`) plays a given trajectory (a function of time) instead of
executing moves: the emulator uses it so the arm moves exactly along the path a simulated radar scan
was computed for.
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np

from .codec import CMD_EXEC, CMD_TARGET, MODE_STOP, STATUS, encode_pose, load_dbc

__all__ = ["SimArm", "TrapezoidMove"]


class TrapezoidMove:
    """Straight line from ``p0`` to ``p1``, speed ≤ v, acceleration ≤ a, starting at ``t0``."""

    def __init__(self, p0, p1, v: float, a: float, t0: float):
        self.p0, self.p1 = np.asarray(p0, float), np.asarray(p1, float)
        d = self.p1 - self.p0
        self.L = float(np.linalg.norm(d))
        self.u = d / self.L if self.L > 0 else np.zeros(3)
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

    def position(self, t: float) -> np.ndarray:
        return self.p0 + self.u * self.s(t)

    def done(self, t: float) -> bool:
        return t - self.t0 >= self.T


class SimArm:
    """The arm controller: listens for commands and streams poses on its own python-can bus object."""

    def __init__(self, bus, workspace, *, start_xyz=(0.0, 0.0, 0.4), rate_hz: float = 1000.0,
                 position_noise_m: float = 0.0, clock_offset_s: float = 1234.5, clock_drift_ppm: float = -15.0,
                 seed: int = 0, quat_wxyz=(1.0, 0.0, 0.0, 0.0)):
        self.bus, self.ws = bus, workspace
        self.rate_hz = rate_hz
        self.noise = position_noise_m
        self.clock_offset_s, self.drift = clock_offset_s, clock_drift_ppm * 1e-6
        self.rng = np.random.default_rng(seed)
        self.quat = quat_wxyz
        self.pos = np.asarray(start_xyz, float)
        self.move: TrapezoidMove | None = None
        self.state, self.error, self.ack, self.moves_done = 0, 0, 0, 0
        self._staged: dict[int, tuple] = {}
        self._script = None
        self._window: tuple[float, float] | None = None
        self.epoch = time.monotonic()
        self.sent = 0
        self.lost = 0                      # samples skipped after a stall of over a second (see _stream)
        self.lateness_s: list[float] = []  # send time − servo tick of each sample (this host's load)
        self.paused_until = 0.0           # a fault: the stream stops (cable pulled) until then
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._threads = [threading.Thread(target=self._stream, daemon=True, name="simarm-stream"),
                         threading.Thread(target=self._listen, daemon=True, name="simarm-listen")]

    def start(self) -> "SimArm":
        for t in self._threads:
            t.start()
        return self

    def arm_time(self, mono: float) -> float:
        return self.clock_offset_s + (mono - self.epoch) * (1.0 + self.drift)

    def follow(self, position_fn, t_zero_mono: float, window_s: tuple[float, float] | None = None) -> None:
        """Scripted motion: pose at monotonic time m is ``position_fn(m − t_zero_mono)``; poses are
        streamed only while that time lies in ``window_s`` (if given)."""
        with self._lock:
            self._script = (position_fn, t_zero_mono)
            self._window = window_s

    # ------------------------------------------------------------------
    def _position(self, m: float) -> tuple[np.ndarray, bool]:
        with self._lock:
            if self._script is not None:
                fn, t0 = self._script
                return np.asarray(fn(np.array([m - t0]))[0], float), True
            if self.move is not None:
                p = self.move.position(m)
                if self.move.done(m):
                    self.pos, self.move = self.move.p1.copy(), None
                    self.state, self.moves_done = 0, self.moves_done + 1
                    self._status()
                return p, self.move is not None
            return self.pos, False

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
            p, moving = self._position(m)
            if m < self.paused_until:
                continue
            if self._window is not None and self._script is not None:
                tt = m - self._script[1]
                if not (self._window[0] <= tt <= self._window[1]):
                    continue
            if self.noise:
                p = p + self.rng.normal(0.0, self.noise, 3)
            for arb, data in encode_pose(k, self.arm_time(m), p, self.quat, moving=moving):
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

    def _listen(self) -> None:
        db = load_dbc()
        while not self._stop.is_set():
            msg = self.bus.recv(0.05)
            if msg is None or msg.arbitration_id not in (CMD_TARGET, CMD_EXEC):
                continue
            sig = db.decode_message(msg.arbitration_id, bytes(msg.data), decode_choices=False)
            s = int(sig["CMD_SEQ"])
            if msg.arbitration_id == CMD_TARGET and int(sig["MODE"]) == MODE_STOP:
                with self._lock:                   # a stop acts at once: no target, no ARM_CMD_EXEC
                    now = time.monotonic()
                    cur = self.move.position(now) if self.move is not None else self.pos
                    self.pos, self.move, self.state, self.error, self.ack = cur, None, 0, 0, s
                    self._staged.clear()
                    self._status()
                continue
            if msg.arbitration_id == CMD_TARGET:
                self._staged[s] = (float(sig["X"]), float(sig["Y"]))
                continue
            with self._lock:
                self.ack = s
                if s not in self._staged:
                    self.state, self.error = 2, 4
                    self._status()
                    continue
                x, y = self._staged.pop(s)
                target = np.array([x, y, float(sig["Z"])])
                v, a = float(sig["SPEED"]), float(sig["ACCEL"])
                now = time.monotonic()
                cur = self.move.position(now) if self.move is not None else self.pos
                if not all(lo <= c <= hi for c, (lo, hi) in zip(target, (self.ws.x_m, self.ws.y_m, self.ws.z_m))):
                    self.state, self.error = 2, 1
                elif not 0 < v <= self.ws.max_speed_m_s + 1e-5:
                    self.state, self.error = 2, 2
                elif not 0 < a <= self.ws.max_accel_m_s2 + 1e-4:
                    self.state, self.error = 2, 3
                elif self._script is not None:     # scripted: acknowledge, the script moves the arm
                    self.state, self.error = 0, 0
                    self.moves_done += 1
                else:
                    self.move = TrapezoidMove(cur, target, v, a, now)
                    self.state, self.error = (1, 0) if self.move.T > 0 else (0, 0)
                    if self.move.T == 0:
                        self.move, self.moves_done = None, self.moves_done + 1
                self._status()

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            if t.is_alive():
                t.join(1.0)
        self.bus.shutdown()
