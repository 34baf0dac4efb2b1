"""The trial world driven over CAN: a MuJoCo-backed arm and gripper controller that listen on a python-can
bus exactly as :class:`~fusegrasp.links.arm.SimArm` and :class:`~fusegrasp.links.arm.SimGripper` do (the
same DBC frames, the same checks and refusals — they are subclasses), and report pose and gripper status
read off the physics. The host drives them with :class:`~fusegrasp.links.arm.ArmLink`; nothing reaches the
physics except through the bus.

* **Arm** (:class:`PhysicsArm`): an accepted move is the SimArm's trapezoid (speed, acceleration, turn rate),
  planned on the physics clock; each physics step sets the mocap flange to the trapezoid's pose at that
  time. The reported pose is the hand's, from the physics.
* **Gripper** (:class:`PhysicsGripper`): MOVE goes to the width (force at most the commanded one on
  contact), GRASP closes until the fingers are blocked and then presses with the commanded force (the
  commanded width is the expected object width, as on a Franka Hand: the jaws close fully when nothing
  blocks them), RELEASE opens. WIDTH and FORCE in GRIP_STATUS are the physics' opening and mean pad force;
  OBJECT_DETECTED when both pads press on one object, OBJECT_LOST when a held object left the jaws.

**Determinism.** The physics runs on its own thread as fast as it can, but only while something moves: a
command is reported done (arm idle, gripper idle or holding) only once the arm has arrived *and* the
fingers and every object are still (:meth:`TrialPhysics.settled_step`), and then the physics waits for
the next command. The host sends its next command only after that report, so every command takes effect
at the same physics time in every run: a seed gives the same trial whatever the machine's load.
"""
from __future__ import annotations

import itertools
import os
import threading
import time

import numpy as np

from fusegrasp.links.arm import SimArm, SimGripper
from fusegrasp.links.arm.codec import GRIP_GRASP, GRIP_MOVE, GRIP_RELEASE, GRIP_STOP
from fusegrasp.links.arm.sim_gripper import HOLDING, IDLE, MOVING, REJECTED

from .physics import TrialPhysics
from .world import HAND

__all__ = ["PhysicsArm", "PhysicsGripper", "TrialRig", "SETTLE_TIMEOUT_S", "flange_for_tcp"]

#: after a command's motion ends, the longest the physics waits for the world to come to rest before it
#: reports the command done anyway (a rolling cylinder)
SETTLE_TIMEOUT_S = 3.0
#: the arm's protective stop: a contact on the hand (palm, fingers, pads) pressing harder than this ends
#: the move where it is and reports a fault, as a collision reflex would (twice the gripper's continuous
#: force, so a grasp never trips it) [U]
PROTECTIVE_STOP_N = 2 * HAND.max_force_n
#: GRIP_STATUS.FORCE's largest value (the DBC's 16-bit field at 0.01 N): a reading saturates there
FORCE_READING_MAX_N = 655.35
_channels = itertools.count()


def flange_for_tcp(tcp_xyz, quat_wxyz) -> np.ndarray:
    """The flange position that puts the hand's TCP at ``tcp_xyz`` with the tool at ``quat_wxyz`` (w x y z)."""
    from scipy.spatial.transform import Rotation

    w, x, y, z = quat_wxyz
    return np.asarray(tcp_xyz, float) + Rotation.from_quat([x, y, z, w]).apply([0.0, 0.0, HAND.tcp_m])


class PhysicsArm(SimArm):
    """SimArm whose moves drive the trial physics' flange (see the module docstring)."""

    def __init__(self, bus, workspace, rig: "TrialRig", *, rate_hz: float = 100.0):
        self.rig = rig
        SimArm.__init__(self, bus, workspace, start_xyz=tuple(rig.physics.data.mocap_pos[rig.physics.mocap]),
                        rate_hz=rate_hz, clock_drift_ppm=0.0)

    def _clock(self) -> float:
        return self.rig.physics.time

    def on_command(self, frame_id: int, sig: dict) -> None:
        SimArm.on_command(self, frame_id, sig)
        self.rig.wake.set()

    def _position(self, m: float):
        """The hand's pose from the physics (m, the stream's own time, is not used)."""
        with self.rig.lock:
            d = self.rig.physics.data
            b = self.rig.physics.model.body("hand").id
            return d.xpos[b].copy(), tuple(float(v) for v in d.xquat[b]), self.move is not None


class PhysicsGripper(SimGripper):
    """SimGripper whose jaws are the trial physics' fingers (see the module docstring)."""

    def __init__(self, bus, gripper, rig: "TrialRig"):
        self.rig = rig
        SimGripper.__init__(self, bus, gripper, start_width_m=rig.physics.opening())
        self.mode = GRIP_STOP
        self.pending = False

    def step(self, dt: float) -> None:          # the physics thread does the dynamics
        return

    def on_command(self, frame_id: int, sig: dict) -> None:
        mode, width, speed, force = int(sig["MODE"]), float(sig["WIDTH"]), float(sig["SPEED"]), float(sig["FORCE"])
        ph = self.rig.physics
        with self.rig.lock, self._lock:
            self.ack = int(sig["CMD_SEQ"])
            self.error = self._refusal(mode, width, speed, force)
            if self.error:
                self.state = REJECTED
            elif mode == GRIP_STOP:
                q = ph.opening()
                ph.command_fingers(q, max(speed, 0.01), ph.force_cap)
                self.state, self.pending = MOVING, True
            else:
                self.mode, self.target, self.speed, self.force_cmd = mode, width, speed, force
                self.lost = False
                if mode == GRIP_GRASP:
                    ph.command_fingers(None, speed, force)
                elif mode == GRIP_MOVE:
                    ph.command_fingers(width, speed, force)
                else:
                    ph.command_fingers(width, speed, HAND.max_force_n)
                self.state, self.pending = MOVING, True
            self.rig.wake.set()
        self._status()

    def update(self, done: bool) -> None:
        """Called by the physics thread each step (rig lock held): status from the physics."""
        ph = self.rig.physics
        with self._lock:
            self.width = ph.opening()
            f = ph.pad_forces()
            held = ph.held()
            self.force = min(float(f.mean()), FORCE_READING_MAX_N) if held else 0.0
            was = self.detected
            self.detected = bool(held)
            if was and not held and self.mode == GRIP_GRASP:
                self.lost = True
            if self.pending and done:
                self.pending = False
                self.state = HOLDING if (held and self.mode in (GRIP_GRASP, GRIP_MOVE)) else IDLE


class TrialRig:
    """The physics of one scene with its arm and gripper controllers on a python-can bus.

    ``with TrialRig(scene, cfg) as rig:`` gives ``rig.link``, an :class:`~fusegrasp.links.arm.ArmLink` on the
    bus (the host side: everything a trial commands goes through it)."""

    def __init__(self, scene, cfg, *, hand_xyz=(0.0, 0.0, 0.40), channel: str | None = None):
        import can

        from fusegrasp.links.arm import ArmLink

        self.physics = TrialPhysics(scene, hand_xyz=hand_xyz, opening_m=cfg.gripper.opening_m[1])
        self.lock = threading.RLock()
        self.wake = threading.Event()
        self._stop = threading.Event()
        self.channel = channel or f"fusegrasp-trial-{os.getpid()}-{next(_channels)}"
        self.cfg = cfg
        self.arm = PhysicsArm(can.Bus(interface="virtual", channel=self.channel), cfg.workspace, self)
        self.gripper = PhysicsGripper(can.Bus(interface="virtual", channel=self.channel), cfg.gripper, self)
        self.link = ArmLink(can.Bus(interface="virtual", channel=self.channel), workspace=cfg.workspace,
                            gripper=cfg.gripper, name="trial-arm", rate_hz=self.arm.rate_hz)
        self.on_step = None                       # called after every physics step (rig lock held)
        self.frames: list | None = None           # the trial's frame strip, when one is drawn
        self._since_motion = 0.0
        self._thread = threading.Thread(target=self._run, daemon=True, name="trial-physics")
        self.steps = 0
        self.protective_stops = 0
        self.reflex = True                        # the protective stop is armed (off while backing out)

    def start(self) -> "TrialRig":
        self.arm.start()
        self.gripper.start()
        self._thread.start()
        self.link.read_poses(2, 5.0)
        return self

    def __enter__(self) -> "TrialRig":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._stop.set()
        self.wake.set()
        if self._thread.is_alive():
            self._thread.join(5.0)
        self.link.close()
        self.gripper.close()
        self.arm.close()

    # ------------------------------------------------------------------ physics thread
    def _active(self) -> bool:
        return self.arm.move is not None or self.gripper.pending

    def _run(self) -> None:
        ph = self.physics
        while not self._stop.is_set():
            with self.lock:
                active = self._active()
                if active:
                    self._step_once()
            if not active:
                self.wake.wait(0.002)
                self.wake.clear()

    def _step_once(self) -> None:
        ph, arm = self.physics, self.arm
        t = ph.time
        with arm._lock:
            mv = arm.move
            if mv is not None:
                ph.set_flange(mv.position(t), mv.orientation(t))
        ph.step()
        self.steps += 1
        if self.reflex and arm.move is not None and ph.hand_contact_force() > PROTECTIVE_STOP_N:
            with arm._lock:
                mv = arm.move
                if mv is not None:
                    arm.pos, arm.quat, arm.move = mv.position(ph.time), mv.orientation(ph.time), None
                    arm.state, arm.error = 3, 0                 # fault: the host's wait raises
                    self.protective_stops += 1
                    arm._status()
            ph.set_flange(ph.data.xpos[ph.model.body("hand").id].copy(), ph.data.xquat[ph.model.body("hand").id].copy())
        moving = False
        with arm._lock:
            mv = arm.move
            if mv is not None and not mv.done(ph.time):
                moving = True
        fingers_moving = self.gripper.pending and not ph.fingers_settled()
        settled = ph.settled_step()
        if moving or fingers_moving:
            self._since_motion = 0.0
        else:
            self._since_motion += ph.model.opt.timestep
        done = not moving and not fingers_moving and (settled or self._since_motion >= SETTLE_TIMEOUT_S)
        if done:
            with arm._lock:
                mv = arm.move
                if mv is not None:
                    arm.pos, arm.quat, arm.move = mv.p1.copy(), mv.q1, None
                    arm.state, arm.moves_done = 0, arm.moves_done + 1
                    arm._status()
        self.gripper.update(done)
        if self.on_step is not None:
            self.on_step(self)

    def wait_idle(self, timeout_s: float = 60.0) -> None:
        """Until the physics has nothing left to do (used between the trial's own bookkeeping steps)."""
        deadline = time.monotonic() + timeout_s
        while self._active():
            if time.monotonic() > deadline:
                raise TimeoutError("trial physics did not come to rest")
            time.sleep(0.002)

    def flange_for_tcp(self, tcp_xyz, quat_wxyz) -> np.ndarray:
        """The flange position that puts the TCP at ``tcp_xyz`` with the tool at ``quat_wxyz``."""
        return flange_for_tcp(tcp_xyz, quat_wxyz)
