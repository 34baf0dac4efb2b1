"""A simulated parallel gripper on a python-can bus: GRIP_CMD in, GRIP_STATUS out (fusegrasp_arm.dbc).

Dynamics, integrated every millisecond:

* the jaw opening moves towards the commanded width at the commanded speed (a rate limit), so closing
  from 85 mm onto a 50 mm cup at 0.1 m/s takes 0.35 s;
* an object (``object_width_m``, stiffness ``stiffness_n_per_m``) stops the closing jaws: contact sets
  OBJECT_DETECTED and the grip force follows the commanded force as a first-order loop (time constant
  ``force_tau_s``), squeezing the object by force / stiffness;
* if the held object goes (:meth:`SimGripper.lose_object`: it slipped out), the force falls and the jaws
  close on; once the width has collapsed ``lost_margin_m`` below the contact width, OBJECT_LOST is set;
* release opens to the commanded width (force 0, no object); stop ends any motion and holds what it
  holds (the force loop keeps the force it was given);
* a miscalibrated gripper (``width_offset_m``, ``force_scale``: the jaws open to the commanded width plus
  the offset and squeeze with the commanded force times the scale, and report what they do), for the
  gripper calibration's tests;
* a command outside the configured limits (``cfg.gripper``), or of an unknown MODE, is refused: STATE
  rejected with the reason; a frame of the wrong length is ignored (counted in ``bad_frames``).

Status at 100 Hz and on every command.
"""
from __future__ import annotations

import time

from .codec import GRIP_CMD, GRIP_GRASP, GRIP_MOVE, GRIP_RELEASE, GRIP_STATUS, GRIP_STOP, load_dbc
from .sim_controller import SimController

__all__ = ["SimGripper"]

IDLE, MOVING, HOLDING, REJECTED, FAULT = range(5)


class SimGripper(SimController):
    commands = (GRIP_CMD,)
    """The gripper controller: listens for GRIP_CMD and sends GRIP_STATUS on its own python-can bus object."""

    def __init__(self, bus, gripper, *, start_width_m: float | None = None, object_width_m: float | None = None,
                 stiffness_n_per_m: float = 20_000.0, force_tau_s: float = 0.02, lost_margin_m: float = 0.002,
                 status_rate_hz: float = 100.0, width_offset_m: float = 0.0, force_scale: float = 1.0):
        self.bus, self.limits = bus, gripper
        self.width = float(gripper.opening_m[1] if start_width_m is None else start_width_m)
        self.force = 0.0
        self.object_width = object_width_m
        self.k, self.tau, self.lost_margin = stiffness_n_per_m, force_tau_s, lost_margin_m
        self.period = 1.0 / status_rate_hz
        self.width_offset, self.force_scale = float(width_offset_m), float(force_scale)
        self.state, self.error, self.ack = IDLE, 0, 0
        self.target, self.speed, self.force_cmd = self.width, 0.0, 0.0
        self.contact_width: float | None = None     # where the jaws met the object
        self.detected = self.lost = False
        SimController.__init__(self, bus, "simgripper", self._run)

    def lose_object(self) -> None:
        """The held object slips out of the jaws."""
        with self._lock:
            self.object_width = None

    # ------------------------------------------------------------------
    def step(self, dt: float) -> None:
        """Advance the dynamics by ``dt`` seconds."""
        with self._lock:
            if self.contact_width is not None:                  # holding (or stopped while holding)
                if self.object_width is None:                   # it slipped out: the jaws close on
                    self.force = 0.0
                    self.width = max(self.target, self.width - self.speed * dt)
                    if self.width < self.contact_width - self.lost_margin:
                        self.contact_width, self.detected, self.lost = None, False, True
                        self.state = MOVING if self.width > self.target else IDLE
                    return
                self.force += (self.force_cmd - self.force) * min(1.0, dt / self.tau)
                self.width = self.contact_width - self.force / self.k
                return
            if self.state != MOVING:
                return
            step = self.speed * dt
            w = self.width + max(-step, min(step, self.target - self.width))
            if w < self.width and self.object_width is not None and w <= self.object_width <= self.width:
                self.width, self.contact_width, self.detected, self.state = self.object_width, self.object_width, True, HOLDING
                return
            self.width = w
            if w == self.target:
                self.state = IDLE

    def _run(self) -> None:
        last = next_status = time.monotonic()
        while not self._stop.is_set():
            time.sleep(0.001)
            now = time.monotonic()
            self.step(now - last)
            last = now
            if now >= next_status:
                next_status += self.period
                self._status()

    def _status(self) -> None:
        import can

        with self._lock:
            sig = {"CMD_SEQ_ACK": self.ack, "STATE": self.state, "WIDTH": max(0.0, self.width),
                   "FORCE": max(0.0, self.force), "OBJECT_DETECTED": int(self.detected), "OBJECT_LOST": int(self.lost),
                   "FAULT": int(self.state == FAULT), "ERROR": self.error}
        try:
            self.bus.send(can.Message(arbitration_id=GRIP_STATUS, data=load_dbc().get_message_by_frame_id(GRIP_STATUS)
                                      .encode(sig), is_extended_id=False))
        except can.CanError:
            pass

    def _refusal(self, mode: int, width: float, speed: float, force: float) -> int:
        """The controller's own check of a command (GRIP_STATUS.ERROR), 0 when it is accepted."""
        g = self.limits
        if mode == GRIP_STOP:
            return 0
        if mode not in (GRIP_MOVE, GRIP_GRASP, GRIP_RELEASE):
            return 4                               # bad_mode
        if not g.opening_m[0] - 1e-5 <= width <= g.opening_m[1] + 1e-5:
            return 1
        if mode != GRIP_RELEASE and not g.force_n[0] - 0.01 <= force <= g.force_n[1] + 0.01:
            return 2
        if not g.speed_m_s[0] - 1e-5 <= speed <= g.speed_m_s[1] + 1e-5:
            return 3
        return 0

    def on_command(self, frame_id: int, sig: dict) -> None:
        mode, width, speed, force = int(sig["MODE"]), float(sig["WIDTH"]), float(sig["SPEED"]), float(sig["FORCE"])
        with self._lock:
            self.ack = int(sig["CMD_SEQ"])
            self.error = self._refusal(mode, width, speed, force)
            if self.error:
                self.state = REJECTED
            elif mode == GRIP_STOP:               # hold what it holds: the force loop goes on
                self.target = self.width
                self.state = HOLDING if self.contact_width is not None else IDLE
            else:
                self.target = max(0.0, width + self.width_offset)
                self.speed, self.force_cmd = speed, force * self.force_scale
                self.lost = False
                opening = self.target > self.width
                if self.contact_width is not None and (opening or mode == GRIP_RELEASE):
                    self.contact_width, self.detected, self.force = None, False, 0.0
                if self.contact_width is None:
                    self.state = MOVING if self.target != self.width else IDLE
                else:
                    self.state = HOLDING                # a new force on the object it holds
        self._status()
