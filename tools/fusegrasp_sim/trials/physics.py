"""The trial world's physics: one MuJoCo model and its state, stepped with the gripper's force control and
the arm's flange pose, and what the trial needs to read off it (pad forces, contacts, object poses).

Nothing here listens to a bus: :mod:`.rig` puts the simulated arm and gripper controllers around it.

Gripper control (one law per finger, the Franka Hand's behaviour on ``move`` / ``grasp``): the finger's set
point travels towards the commanded half-opening at half the commanded jaw speed; the motor force is a
stiff PD on the set point, **saturated at the force limit** — the commanded grasp force while grasping, the
gripper's continuous force otherwise. A finger blocked by an object therefore presses with exactly the
commanded force once the set point has run past the contact: force control on contact, position control
in free motion.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np

from .world import HAND, build_world

__all__ = ["TrialPhysics"]

KP_N_PER_M = 3000.0
KD_N_S_PER_M = 15.0
#: how far past closed a grasp's set point runs: KP × this is above the largest force
GRASP_OVERRUN_M = 0.05
SETTLE_LIN_M_S = 3e-3
SETTLE_ANG_RAD_S = 0.05
SETTLE_STEPS = 30
#: an object this far below the table top has fallen off it
FELL_Z_M = -0.05


class TrialPhysics:
    """MuJoCo model and data of one scene (:class:`~fusegrasp_sim.scenes.TabletopScene`)."""

    def __init__(self, scene, *, hand_xyz=(0.0, 0.0, 0.40), opening_m: float = 0.08):
        self.scene = scene
        xml, self.objects, q0 = build_world(scene, hand_xyz=hand_xyz, opening_m=opening_m)
        self.xml = xml
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.jid = [m.joint("jl").id, m.joint("jr").id]
        self.qadr = [m.jnt_qposadr[j] for j in self.jid]
        self.dadr = [m.jnt_dofadr[j] for j in self.jid]
        self.act = [m.actuator("al").id, m.actuator("ar").id]
        self.pad = [m.geom("pad_l").id, m.geom("pad_r").id]
        self.table = m.geom("table").id
        self.hand_geoms = {m.geom(n).id for n in ("palm", "finger_l_body", "finger_r_body")}
        self.obj_body = [m.body(f"obj{i}").id for i in range(len(self.objects))]
        self.geom_obj = {g: i for i, b in enumerate(self.obj_body) for g in range(m.ngeom) if m.geom_bodyid[g] == b}
        self._is_hand = np.zeros(m.ngeom, bool)
        self._is_hand[list(self.hand_geoms | set(self.pad))] = True
        self._geom_to_obj = np.full(m.ngeom, -1)
        for g, i in self.geom_obj.items():
            self._geom_to_obj[g] = i
        self.obj_qadr = [m.jnt_qposadr[m.joint(f"obj{i}_free").id] for i in range(len(self.objects))]
        self.obj_dadr = [m.jnt_dofadr[m.joint(f"obj{i}_free").id] for i in range(len(self.objects))]
        self.mocap = m.body("flange").mocapid[0]
        for a in self.qadr:
            self.data.qpos[a] = q0
        self.setpoint = [q0, q0]
        self.target = [q0, q0]
        self.finger_speed = 0.05
        self.force_cap = HAND.max_force_n
        self.removed: set[int] = set()
        mujoco.mj_forward(m, self.data)
        self._still = 0
        self._pad_n, self._pad_obj = np.zeros(2), [set(), set()]
        # running monitors, reset by the trial between phases
        self.peak_pad_n = np.zeros(2)
        self.hits: list[tuple[float, str, float]] = []     # (time, what, force N)

    # ------------------------------------------------------------------ commands
    @property
    def time(self) -> float:
        return float(self.data.time)

    def set_flange(self, xyz, quat_wxyz) -> None:
        self.data.mocap_pos[self.mocap] = xyz
        self.data.mocap_quat[self.mocap] = quat_wxyz

    def command_fingers(self, opening_m: float, speed_m_s: float, force_cap_n: float) -> None:
        """Jaws towards ``opening_m`` at ``speed_m_s`` (jaw rate), each finger's force at most ``force_cap_n``.
        ``opening_m`` None: a grasp — the set points run on past closed (to −GRASP_OVERRUN_M), so a finger
        blocked anywhere presses with the full ``force_cap_n``."""
        half = -GRASP_OVERRUN_M if opening_m is None else float(np.clip(opening_m / 2, 0.0, HAND.travel_m))
        self.target = [half, half]
        self.finger_speed = max(float(speed_m_s) / 2, 1e-4)
        self.force_cap = float(min(force_cap_n, HAND.max_force_n))

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        m, d = self.model, self.data
        dt = m.opt.timestep
        for k in range(2):
            e = self.target[k] - self.setpoint[k]
            self.setpoint[k] += math.copysign(min(abs(e), self.finger_speed * dt), e)
            q, v = d.qpos[self.qadr[k]], d.qvel[self.dadr[k]]
            f = KP_N_PER_M * (self.setpoint[k] - q) - KD_N_S_PER_M * v
            d.ctrl[self.act[k]] = float(np.clip(f, -self.force_cap, HAND.max_force_n))
        mujoco.mj_step(m, d)
        self._monitor()

    def _monitor(self) -> None:
        """Per step: each pad's normal force and the objects it presses on (cached for the readers below)."""
        d = self.data
        n = d.ncon
        g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
        addr = d.contact.efc_address[:n]
        fn = np.where(addr >= 0, d.efc_force[np.maximum(addr, 0)], 0.0)   # elliptic cones: the normal comes first
        self._pad_n = np.zeros(2)
        self._pad_obj = [set(), set()]
        for k in range(2):
            hit = (g1 == self.pad[k]) | (g2 == self.pad[k])
            if not hit.any():
                continue
            self._pad_n[k] = float(fn[hit].sum())
            other = np.where(g1[hit] == self.pad[k], g2[hit], g1[hit])
            obj = self._geom_to_obj[other]
            self._pad_obj[k] = {int(o) for o in obj[(obj >= 0) & (fn[hit] > 0.05)]}
        self.peak_pad_n = np.maximum(self.peak_pad_n, self._pad_n)

    def hand_contact_force(self) -> float:
        """The largest normal force of a contact on the hand (palm, finger bodies, pads) at the last step."""
        d = self.data
        n = d.ncon
        if n == 0:
            return 0.0
        g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
        addr = d.contact.efc_address[:n]
        fn = np.where(addr >= 0, d.efc_force[np.maximum(addr, 0)], 0.0)
        on = self._is_hand[g1] ^ self._is_hand[g2]          # the hand against something else
        return float(fn[on].max()) if on.any() else 0.0

    def pad_forces(self) -> np.ndarray:
        """Total normal force on each pad (left, right), N, at the last step."""
        return self._pad_n.copy()

    def contacts(self):
        """(geom1, geom2, normal force N, normal (3,)) of every active contact."""
        d = self.data
        out = []
        for i in range(d.ncon):
            c = d.contact[i]
            f = float(d.efc_force[c.efc_address]) if c.efc_address >= 0 else 0.0
            out.append((int(c.geom1), int(c.geom2), f, np.array(c.frame[:3])))
        return out

    def pad_objects(self) -> list[set]:
        """Objects each pad presses on (left, right), at the last step."""
        return [set(self._pad_obj[0]), set(self._pad_obj[1])]

    def held(self) -> set:
        """Objects both pads press on."""
        left, right = self.pad_objects()
        return left & right

    def opening(self) -> float:
        return float(self.data.qpos[self.qadr[0]] + self.data.qpos[self.qadr[1]])

    def object_pose(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        a = self.obj_qadr[i]
        return self.data.qpos[a:a + 3].copy(), self.data.qpos[a + 3:a + 7].copy()

    def object_tilt_deg(self, i: int) -> float:
        """Angle of the object's axis from the vertical."""
        _p, q = self.object_pose(i)
        w, x, y, z = q
        cz = 1 - 2 * (x * x + y * y)          # z component of the body's z axis in the world
        return float(math.degrees(math.acos(max(-1.0, min(1.0, cz)))))

    def tcp(self) -> np.ndarray:
        return self.data.site("tcp").xpos.copy()

    def remove(self, i: int) -> None:
        """Take object ``i`` out of the scene (it was retrieved: put in a bin off the table), at rest."""
        a, v = self.obj_qadr[i], self.obj_dadr[i]
        self.data.qpos[a:a + 7] = (1.0 + 0.3 * i, 1.0, -0.35, 1, 0, 0, 0)
        self.data.qvel[v:v + 6] = 0
        self.removed.add(i)
        mujoco.mj_forward(self.model, self.data)

    def fingers_settled(self) -> bool:
        d = self.data
        return (all(abs(self.target[k] - self.setpoint[k]) < 1e-9 for k in range(2))
                and all(abs(d.qvel[a]) < SETTLE_LIN_M_S for a in self.dadr))

    def objects_settled(self) -> bool:
        d = self.data
        for i, a in enumerate(self.obj_dadr):
            if i in self.removed:
                continue
            if d.qpos[self.obj_qadr[i] + 2] < FELL_Z_M:       # fell off the table: out of play, not waited for
                continue
            v = d.qvel[a:a + 6]
            if np.linalg.norm(v[:3]) > SETTLE_LIN_M_S or np.linalg.norm(v[3:]) > SETTLE_ANG_RAD_S:
                return False
        return True

    def settled_step(self) -> bool:
        """Whether fingers and objects have been still for SETTLE_STEPS steps in a row (call once per step)."""
        self._still = self._still + 1 if (self.fingers_settled() and self.objects_settled()) else 0
        return self._still >= SETTLE_STEPS
