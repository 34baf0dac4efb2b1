"""The trial world as the emulated table of ``fusegrasp run --emulated --table physics``: grasps have
consequences (a wrong depth collides or misses, a weak grip slips, objects are knocked and topple).

It is :class:`~fusegrasp_sim.emulated_table.TabletopWorld` — the same radar plans, camera and rig files —
with the table's objects where a MuJoCo world (:class:`.physics.TrialPhysics`, the trials' world) has
them, and the jaws' contact decided by that world instead of the kinematic rule:

* the emulator's simulated arm and gripper stay the devices on the bus: their checks, refusals and
  acknowledgements are the ones the robot's run meets;
* a physics thread steps the world in real time. The hand follows the arm's moves (the flange where the
  tool point puts it); the gripper's commands act on the world's fingers (force-controlled as in the
  trials) when the world's time reaches them, and the gripper's readings — width, force, contact, loss,
  command done — are the world's. A world slower than real time lags and replays the arm's moves and
  the gripper's commands in their order, so a grasp is never closed before the hand is down; the run
  waits for the gripper, which waits for the world, and a scan or capture waits until the world has
  caught up;
* the injected slip (``lose_object`` in :attr:`faults`) opens the jaws once the object is 3 cm up;
* a contact on the hand above :data:`~.rig.PROTECTIVE_STOP_N` stops the arm's move in fault (the
  trials' protective stop: the host's move raises, the run stops the arm);
* a held object let go within the drop zone leaves the table; let go elsewhere it falls or stands as
  the physics has it. An object that falls off the table or topples is taken off it (the generator that
  renders the camera and the radar draws objects upright).

The world is stepped only while the hand is low or something moves (the scan's raster, high above the
objects, costs nothing).
"""
from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import replace

import numpy as np

from ..emulated_table import TabletopWorld, default_scene
from .physics import FELL_Z_M, TrialPhysics
from .rig import FORCE_READING_MAX_N, PROTECTIVE_STOP_N, flange_for_tcp
from .sensors import standing_objects
from .world import HAND

from fusegrasp.links.arm.sim_gripper import HOLDING, IDLE, MOVING, REJECTED

log = logging.getLogger(__name__)

__all__ = ["PhysicsTable", "make"]

#: the hand is stepped with the world below this tool-point height (above it nothing can touch)
ACTIVE_BELOW_M = 0.30
TOPPLED_DEG = 30.0
#: an object moved or turned by more than this makes a new table (a new scan and render)
MOVED_M = 0.002
TURNED_DEG = 2.0
#: world steps (1 ms) between two updates of the hand's target and the gripper's logic
CHUNK = 4
#: the pads free of the object this many gripper updates in a row: it is lost (not a contact's flicker)
LOST_STEPS = 12


def make(cfg, *, seed: int | None = None, **kw) -> "PhysicsTable":
    """The ``fusegrasp.tables`` entry point ``physics``: the generator's scene ``seed`` in the trial world."""
    from ..emulated_table import DEFAULT_SEED

    return PhysicsTable(cfg, scene=default_scene(DEFAULT_SEED if seed is None else int(seed)), **kw)


class PhysicsTable(TabletopWorld):
    """The emulated table in the trials' MuJoCo world (see the module docstring)."""

    def __init__(self, cfg, *, scene, **kw):
        super().__init__(cfg, scene=scene, **kw)
        self.physics = TrialPhysics(scene, hand_xyz=(0.0, 0.0, 0.70))
        self.plock = threading.RLock()
        self._key = self._state()
        self._grip_cmds: list = []              # (world time, mode, width, speed, force), oldest first
        self._mode, self._pending, self._since = None, False, 0.0
        self._held: set = set()                 # what the jaws have held since the grasp command
        self._free = 0                          # gripper updates the pads have been free of what they held
        self._contact_z = 0.0
        self._thread: threading.Thread | None = None
        self.steps = 0
        self._t_world, self._idle = time.monotonic(), True

    # ------------------------------------------------------------------ the table as the physics has it
    def _standing(self) -> list:
        with self.plock:
            return standing_objects(self.scene, self.physics)

    def current_scene(self):
        return replace(self.scene, objects=tuple(o for _, o in self._standing()))

    def objects(self) -> list[dict]:
        return [{"name": o.spec.name, "material": o.spec.material, "transparent": bool(o.spec.transparent),
                 "centre_xy_m": [float(v) for v in o.centre_xy_m]} for _, o in self._standing()]

    def _state(self) -> dict:
        return {i: (o.centre_xy_m[0], o.centre_xy_m[1], o.yaw_rad) for i, o in self._standing()}

    @staticmethod
    def _moved(a: dict, b: dict) -> bool:
        """Whether the table changed between two states: an object gone, or one moved by more than
        :data:`MOVED_M` or turned by more than :data:`TURNED_DEG` (settling by a fraction of a millimetre
        is not a new table: a new one costs a scan simulation in the emulators' process)."""
        if set(a) != set(b):
            return True
        for i, (x, y, yaw) in a.items():
            x0, y0, yaw0 = b[i]
            turned = abs((math.degrees(yaw - yaw0) + 180.0) % 360.0 - 180.0)
            if math.hypot(x - x0, y - y0) > MOVED_M or turned > TURNED_DEG:
                return True
        return False

    def world_time(self) -> float:
        """The world's clock on the monotonic scale: real time while it is idle, behind it while it lags."""
        return time.monotonic() if self._idle else self._t_world

    def caught_up(self, timeout_s: float = 120.0) -> bool:
        """Wait until the arm's move and the gripper's commands are done in the world (which runs behind
        real time when the machine is too busy to step it faster) and its objects are at rest; whether
        it got there."""
        deadline = time.monotonic() + timeout_s
        time.sleep(0.01)
        while time.monotonic() < deadline:
            with self.plock:
                if (self.arm.move is None and not self._pending and not self._grip_cmds
                        and self.physics.objects_settled()):
                    return True
            time.sleep(0.01)
        log.warning("physics table: the world has not come to rest after %.0f s", timeout_s)
        return False

    def _sync(self) -> None:
        """A new version of the table when its objects moved (the next scan and render are of it, once the
        world has caught up with the arm)."""
        if self._thread is not None:
            self.caught_up()
        key = self._state()
        if self._moved(key, self._key):
            self._key = key
            self._changed("objects moved: " + ", ".join(f"{o['name']} at {np.round(o['centre_xy_m'], 3).tolist()}"
                                                        for o in self.objects()))

    def scan_plan(self):
        self._sync()
        return super().scan_plan()

    def render(self, R_wc, position_m, intr):
        self._sync()
        return super().render(R_wc, position_m, intr)

    # ------------------------------------------------------------------ arm and gripper
    def attach(self, emulator) -> None:
        """Drive the emulator's gripper from the physics: its commands (checked and acknowledged by
        :class:`~fusegrasp.links.arm.SimGripper` as they arrive) act on the world when the world's time
        reaches them, and its readings (width, force, contact, loss, done) come from the world."""
        self.arm, g = emulator.arm, emulator.gripper
        self.gripper = g
        arm = self.arm
        # the arm's moves are planned and played on the world's clock (a world that lags slows the arm
        # down with it, so a move is done when the world has made it); its scripted scan stays on the
        # radar's real-time clock (the world is idle then, high above the table)
        arm._clock = self.world_time
        played = arm._position

        def position(m):
            with arm._lock:
                scripted = arm._script is not None
            return played(m if scripted else self.world_time())

        arm._position = position
        g.step = lambda dt: None                # the jaws are the world's (its own kinematics stay out)
        received = g.on_command

        def on_command(frame_id, sig):
            with g._lock:
                was = (g.state, g.width, g.contact_width, g.detected, g.force)
            received(frame_id, sig)
            with g._lock:
                if g.state != REJECTED:                                 # refused ones change nothing
                    self._grip_cmds.append((self.world_time(), int(sig["MODE"]), g.target, g.speed, g.force_cmd))
                    # the reading stays the world's until the world takes the command
                    _, g.width, g.contact_width, g.detected, g.force = was
                    g.state = MOVING
            g._status()

        g.on_command = on_command
        self._thread = threading.Thread(target=self._run, daemon=True, name="physics-table")
        self._thread.start()

    def _arm_pose_at(self, m: float):
        """The arm's tool pose at world time ``m`` (its moves are planned on the world's clock, so the move
        under way is the one the world is in)."""
        arm = self.arm
        with arm._lock:
            mv = arm.move if arm._script is None else None
        if mv is not None:
            return np.asarray(mv.position(m), float), tuple(mv.orientation(m))
        return self.tool_pose()

    def _run(self) -> None:
        ph, dt = self.physics, self.physics.model.opt.timestep
        t_world = time.monotonic()          # the monotonic time the world has been stepped to
        idle = False
        while not self._stop.is_set():
            now = time.monotonic()
            try:
                p, q = self.tool_pose()
            except Exception:               # noqa: BLE001 — the arm is closing
                time.sleep(0.005)
                continue
            with self.plock:
                # the world is stepped unless its hand and the arm's are both high above the table and
                # nothing moves, touches, is held or is waiting: then it is put where the arm is now (a
                # world that lagged behind catches up there)
                quiet = (ph.tcp()[2] >= ACTIVE_BELOW_M and p[2] >= ACTIVE_BELOW_M and ph.fingers_settled()
                         and ph.objects_settled() and not self._pending and not self._grip_cmds
                         and ph.hand_contact_force() == 0.0
                         and not any(ph.object_pose(i)[0][2] > 0.02 for i in range(len(ph.objects))
                                     if i not in ph.removed))
                active = not quiet
                if not active:
                    # a free hand high above the objects: nothing to step (and nothing taken from the
                    # emulator's real-time threads during a scan); it is put where the arm is on waking
                    t_world, idle = now, True
                    self._t_world, self._idle = t_world, True
                else:
                    if idle:
                        self._t_world, self._idle = t_world, False
                        self._put_hand(flange_for_tcp(p, q), q)
                        idle = False
                    # a world slower than real time lags, replaying the arm's moves and the gripper's
                    # commands in order; in chunks of CHUNK steps (the arm's pose and the gripper's logic
                    # every few ms)
                    for _ in range(8):
                        if t_world + CHUNK * dt > now:
                            break
                        pw, qw = self._arm_pose_at(t_world + CHUNK * dt)
                        ph.set_flange(flange_for_tcp(pw, qw), qw)
                        self._gripper_step(t_world)
                        for _ in range(CHUNK):
                            ph.step()
                        t_world += CHUNK * dt
                        self._t_world = t_world
                        self.steps += CHUNK
                        self._protective_stop()
                self._tidy()
            time.sleep(0.001 if active else 0.02)

    def _protective_stop(self) -> None:
        """A hard contact on the hand stops the arm's move where it is, in fault (the trials' protective
        stop); a move upwards, away from the contact, goes on."""
        arm, ph = self.arm, self.physics
        f = ph.hand_contact_force()
        if f <= PROTECTIVE_STOP_N:
            return
        with arm._lock:
            mv = arm.move
            if mv is None or mv.p1[2] > mv.p0[2] + 1e-3:        # backing out upwards is not stopped
                return
            t = self._t_world
            arm.pos, arm.quat, arm.move = np.asarray(mv.position(t), float), mv.orientation(t), None
            arm.state, arm.error = 3, 0
            arm._status()
        self._event(f"protective stop: {f:.0f} N on the hand, the tool point at {np.round(ph.tcp(), 3).tolist()} m")

    def _put_hand(self, flange_xyz, quat_wxyz) -> None:
        import mujoco

        ph = self.physics
        j = ph.model.joint("hand_free")
        a, v = ph.model.jnt_qposadr[j.id], ph.model.jnt_dofadr[j.id]
        ph.data.qpos[a:a + 3], ph.data.qpos[a + 3:a + 7] = flange_xyz, quat_wxyz
        ph.data.qvel[v:v + 6] = 0
        mujoco.mj_forward(ph.model, ph.data)

    def _gripper_step(self, t: float) -> None:
        """At world time ``t``: take the gripper's commands that are due, then its reading from the world."""
        from fusegrasp.links.arm.codec import GRIP_GRASP, GRIP_MOVE, GRIP_STOP

        g, ph = self.gripper, self.physics
        while self._grip_cmds and self._grip_cmds[0][0] <= t:
            _, mode, target, speed, force = self._grip_cmds.pop(0)
            if mode == GRIP_STOP:
                ph.command_fingers(ph.opening(), 0.01, ph.force_cap)
            elif mode == GRIP_GRASP:
                ph.command_fingers(None, speed, force)
            elif mode == GRIP_MOVE:
                ph.command_fingers(target, speed, force)
            else:                                                   # release
                ph.command_fingers(target, speed, HAND.max_force_n)
            if self._mode == GRIP_GRASP and mode != GRIP_GRASP and self._held:
                self._let_go()                                      # what the jaws held is let go
            self._mode, self._pending, self._since = mode, True, 0.0
            if mode == GRIP_GRASP:
                self._held, self._contact_z = set(), float(ph.tcp()[2])
        if self._mode == GRIP_GRASP and "lose_object" in self.faults and self._held \
                and ph.tcp()[2] > self._contact_z + 0.03:
            self.faults.discard("lose_object")                      # the injected slip: the jaws give way
            ph.command_fingers(min(ph.opening() + 0.03, 2 * HAND.travel_m), 0.5, HAND.max_force_n)
            self._event("the injected slip: the jaws give way")
        held = ph.held()
        if self._mode == GRIP_GRASP and held:
            self._held |= held
        f = ph.pad_forces()
        closed = ph.opening() < 1e-3 and all(abs(ph.data.qvel[a]) < 1e-3 for a in ph.dadr)
        settled = (ph.fingers_settled() or (self._mode == GRIP_GRASP and (closed or (held and f.min() >= 0.8 * ph.force_cap))))
        self._since = 0.0 if not settled else self._since + CHUNK * ph.model.opt.timestep
        with g._lock:
            g.width = float(ph.opening())
            g.force = min(float(f.mean()), FORCE_READING_MAX_N) if held else 0.0
            was = g.detected
            g.detected = bool(held)
            g.contact_width = g.width if held else None
            if was and not held and self._mode == GRIP_GRASP:
                self._free += 1
                g.detected = self._free < LOST_STEPS               # not a contact's flicker: it is gone
                if not g.detected:
                    g.lost = True
                    self._event("the object slipped out of the jaws")
            elif held:
                self._free = 0
            if self._pending and self._since >= 0.02:               # still for 20 ms: the command is done
                self._pending = False
                g.state = HOLDING if (held and self._mode in (GRIP_GRASP, GRIP_MOVE)) else IDLE

    def _let_go(self) -> None:
        ph = self.physics
        p = ph.tcp()
        d = self.drop_xy_m
        held, self._held = self._held, set()
        # what the jaws still carry: held since the grasp and off the table top now
        held = {i for i in held if i not in ph.removed and ph.object_pose(i)[0][2] > 0.02}
        if d is not None and math.hypot(p[0] - d[0], p[1] - d[1]) <= self.drop_radius_m:
            for i in sorted(held):
                if i not in ph.removed:
                    ph.remove(i)
                    self.removed.append(self.scene.objects[i])
                    self._event(f"{self.scene.objects[i].spec.name} dropped in the drop zone")

    def _event(self, what: str) -> None:
        # the table's next version comes with the next scan or capture (_sync), not with every change
        self.events.append((time.monotonic(), what))
        log.info("physics table: %s", what)

    def _tidy(self) -> None:
        """Objects that fell off the table or toppled are taken off it (see the module docstring)."""
        ph = self.physics
        if self._held or not ph.objects_settled():
            return
        for i in range(len(ph.objects)):
            if i in ph.removed:
                continue
            z = ph.object_pose(i)[0][2]
            if z < FELL_Z_M or ph.object_tilt_deg(i) > TOPPLED_DEG:
                what = "fell off the table" if z < FELL_Z_M else "toppled"
                ph.remove(i)
                self.removed.append(self.scene.objects[i])
                self._event(f"{self.scene.objects[i].spec.name} {what}: taken off the table")

    def close(self) -> None:
        super().close()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
