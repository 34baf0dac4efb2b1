"""The trial world as the emulated table of ``fusegrasp run --emulated --table physics``: grasps have
consequences (a wrong depth collides or misses, a weak grip slips, objects are knocked and topple).

It is :class:`~fusegrasp_sim.emulated_table.TabletopWorld` — the same radar plans, camera and rig files —
with the table's objects where a MuJoCo world (:class:`.physics.TrialPhysics`, the trials' world) has
them, and the jaws' contact decided by that world instead of the kinematic rule:

* the emulator's simulated arm and gripper stay the devices on the bus (their checks, rate limits and
  replies are the ones the robot's run meets); a physics thread steps the world in real time and makes
  the hand follow them: the flange where the arm's tool point puts it, the fingers at the gripper's
  opening while they move freely;
* when the physics' fingers are blocked by an object, the simulated gripper is told the width it met
  (it then reports contact and holds), and the fingers press with the commanded force; if the pads
  lose the object (it slid out), the gripper is told it lost it;
* the injected slip (``lose_object`` in :attr:`faults`) opens the jaws once the object is 3 cm up;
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
from .sensors import _yaw
from .world import HAND

log = logging.getLogger(__name__)

__all__ = ["PhysicsTable", "make"]

#: the hand is stepped with the world below this tool-point height (above it nothing can touch)
ACTIVE_BELOW_M = 0.30
#: the physics' fingers count as blocked when they stay this much wider than the gripper's opening
BLOCKED_M = 0.001
TOPPLED_DEG = 30.0
#: the pads free of the object this many steps in a row: it is lost (not a contact's flicker)
LOST_STEPS = 50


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
        self._grip_contact = False
        self._held: set = set()
        self._free = 0
        self._contact_z = 0.0
        self._giving_way = False
        self._pressing = False
        self._speed = 0.0
        self._moves: list = []                  # the arm's recent moves (TrapezoidMove), oldest first
        self._thread: threading.Thread | None = None
        self.steps = 0

    # ------------------------------------------------------------------ the table as the physics has it
    def _standing(self) -> list:
        ph = self.physics
        out = []
        with self.plock:
            for i, o in enumerate(self.scene.objects):
                if i in ph.removed:
                    continue
                p, q = ph.object_pose(i)
                out.append((i, replace(o, centre_xy_m=(float(p[0]), float(p[1])), yaw_rad=float(_yaw(q)))))
        return out

    def current_scene(self):
        return replace(self.scene, objects=tuple(o for _, o in self._standing()))

    def objects(self) -> list[dict]:
        return [{"name": o.spec.name, "material": o.spec.material, "transparent": bool(o.spec.transparent),
                 "centre_xy_m": [float(v) for v in o.centre_xy_m]} for _, o in self._standing()]

    def _state(self) -> tuple:
        return tuple((i, round(o.centre_xy_m[0] / 5e-4), round(o.centre_xy_m[1] / 5e-4), round(math.degrees(o.yaw_rad)))
                     for i, o in self._standing())

    def _sync(self) -> None:
        """A new version of the table when its objects moved (the next scan and render are of it)."""
        key = self._state()
        if key != self._key:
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
        self.arm, self.gripper = emulator.arm, emulator.gripper
        self._thread = threading.Thread(target=self._run, daemon=True, name="physics-table")
        self._thread.start()

    def _flange(self, p, q) -> np.ndarray:
        from scipy.spatial.transform import Rotation

        w, x, y, z = q
        return np.asarray(p, float) + Rotation.from_quat([x, y, z, w]).apply([0.0, 0.0, HAND.tcp_m])

    def _arm_pose_at(self, m: float):
        """The arm's tool pose at monotonic time ``m``, from its recent moves: a world that lags replays the
        arm's trajectory instead of jumping to where the arm is now."""
        arm = self.arm
        with arm._lock:
            mv, scripted = arm.move, arm._script is not None
        if scripted:
            return self.tool_pose()
        if mv is not None and (not self._moves or self._moves[-1] is not mv):
            self._moves.append(mv)
            del self._moves[:-8]
        for mv in reversed(self._moves):
            if mv.t0 <= m:
                if mv.done(m) and mv is self._moves[-1] and arm.move is None:
                    break                       # past the last move: where the arm is now
                return np.asarray(mv.position(m), float), tuple(mv.orientation(m))
        return self.tool_pose()

    def _run(self) -> None:
        ph, dt = self.physics, self.physics.model.opt.timestep
        t_world = time.monotonic()          # the monotonic time the world has been stepped to
        while not self._stop.is_set():
            now = time.monotonic()
            try:
                p, q = self.tool_pose()
            except Exception:               # noqa: BLE001 — the arm is closing
                time.sleep(0.005)
                continue
            with self.plock:
                # stepped while the hand is low, anything moves or touches, or an object is off the table
                # top (held, or stuck on a finger): only a free hand high above is put where the arm is
                active = (p[2] < ACTIVE_BELOW_M or not ph.fingers_settled() or not ph.objects_settled()
                          or self._grip_contact or self._pressing or ph.hand_contact_force() > 0.0
                          or any(ph.object_pose(i)[0][2] > 0.02 for i in range(len(ph.objects)) if i not in ph.removed))
                if not active:
                    t_world = now
                    self._mirror_gripper()
                    self._put_hand(self._flange(p, q), q)   # high above the objects: the hand is put there
                else:
                    # a world slower than real time lags (at most a second), following the arm's motion
                    t_world = max(t_world, now - 1.0)
                    for _ in range(40):
                        if t_world + dt > now:
                            break
                        t_world += dt
                        pw, qw = self._arm_pose_at(t_world)
                        ph.set_flange(self._flange(pw, qw), qw)
                        self._mirror_gripper()
                        ph.step()
                        self.steps += 1
                self._tidy()
            time.sleep(0.001 if active else 0.005)

    def _put_hand(self, flange_xyz, quat_wxyz) -> None:
        import mujoco

        ph = self.physics
        j = ph.model.joint("hand_free")
        a, v = ph.model.jnt_qposadr[j.id], ph.model.jnt_dofadr[j.id]
        ph.data.qpos[a:a + 3], ph.data.qpos[a + 3:a + 7] = flange_xyz, quat_wxyz
        ph.data.qvel[v:v + 6] = 0
        mujoco.mj_forward(ph.model, ph.data)

    def _mirror_gripper(self) -> None:
        """The physics' fingers follow the simulated gripper; its contact and loss follow the physics."""
        from fusegrasp.links.arm.sim_gripper import HOLDING, MOVING

        g, ph = self.gripper, self.physics
        with g._lock:
            width, target, state, force_cmd = g.width, g.target, g.state, g.force_cmd
            contact, obj_w = g.contact_width, g.object_width
        held = ph.held()
        if contact is not None:
            if "lose_object" in self.faults and ph.tcp()[2] > self._contact_z + 0.03:
                self.faults.discard("lose_object")      # the injected slip: the jaws give way
                self._giving_way = True
            if self._giving_way:
                ph.command_fingers(min(ph.opening() + 0.03, 2 * HAND.travel_m), 0.5, HAND.max_force_n)
            else:
                # holding: press with the commanded force; the object left the pads → the gripper lost it
                ph.command_fingers(None, 0.1, max(force_cmd, 1.0))
            self._free = 0 if held else self._free + 1
            if self._free >= LOST_STEPS and obj_w is not None:
                g.lose_object()
                self._event("the object slipped out of the jaws")
            self._grip_contact = True
            return
        if self._grip_contact:                   # just opened: what was held is let go
            self._grip_contact = self._giving_way = False
            self._let_go()
        if self._pressing:
            # blocked: the jaws press with the commanded force; the gripper (its own closing frozen) reports
            # the contact once the pads carry most of it, so nothing is lifted on a grip still building up
            ph.command_fingers(None, 0.5, max(force_cmd, 1.0))
            self._free = 0 if held else self._free + 1
            if self._free >= LOST_STEPS:                    # it got away: the jaws close on
                self._pressing = False
                with g._lock:
                    g.speed = self._speed
            elif held and ph.pad_forces().min() >= 0.8 * force_cmd:
                w = float(ph.opening())
                with g._lock:
                    g.object_width = g.width = g.contact_width = w
                    g.detected, g.state, g.speed = True, HOLDING, self._speed
                self._pressing = False
                self._held = set(held)
                self._grip_contact, self._contact_z, self._free = True, float(ph.tcp()[2]), 0
                self._event(f"the jaws meet object(s) {sorted(held)} at {w * 1e3:.1f} mm")
            return
        closing = state == MOVING and target < width
        ph.command_fingers(width, 0.5, HAND.max_force_n)
        if closing and held and ph.opening() > width + BLOCKED_M:
            # the fingers are blocked where the gripper's own rule has not met anything: it meets the
            # object here (what its step does when the jaws reach an object's width)
            with g._lock:
                self._speed, g.speed = g.speed, 0.0
            self._pressing, self._free = True, 0

    def _let_go(self) -> None:
        ph = self.physics
        p = ph.tcp()
        d = self.drop_xy_m
        held, self._held = self._held, set()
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
        if self._grip_contact or not ph.objects_settled():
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
