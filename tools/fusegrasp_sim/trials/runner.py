"""Grasp trials: multi-object retrieval in the MuJoCo trial world, commanded through the host's arm link.

One scene (:func:`trial_scene`, from the generator's catalogue and placement, lighting by seed): three
transparent objects near the centre. The policy is asked for a grasp until every object is retrieved or
has used its tries (at most 3 each). One attempt, all through :class:`~fusegrasp.links.arm.ArmLink`
(:func:`attempt`): open to the plan's opening, move above the grasp, descend, grasp with the plan's
force, lift 15 cm, hold 2 s with a shake (four ±2 cm horizontal moves at 0.1 m/s), then judge; release.

Outcomes (docs/design.md §6's list), decided from the physics, in this order:
``out_of_workspace`` (a pose or gripper value outside the configuration: nothing moved), ``aborted`` (no
grasp found), ``crushed`` (peak pad force of an across-the-body grasp above the wall's collapse load,
:mod:`.wall`), ``lifted`` (still between both pads and rose ≥ 90 % of the lift), ``toppled`` (the object
ends tipped over > 30°: it gets no more tries), ``collided`` (the fingers landed on something or hit the
table on the way down), ``slipped`` (the pads had it after closing, but it did not stay), ``missed``.
A lifted object is taken out of the scene (put in a bin) before the gripper opens.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from .policies import GroundTruthPolicy, TrialView
from .rig import TrialRig
from .wall import crush_force, ring_stiffness
from .world import HAND

__all__ = ["trial_config", "trial_scene", "run_scene", "attempt", "summarize", "wilson", "LIFT_M",
           "MAX_TRIES", "OUTCOMES", "POLICIES", "PIPELINE_POLICIES", "make_policy", "failure_examples"]

LIFT_M = 0.15
TCP_FLOOR_M = 0.005
#: the low-confidence rule's test lift (the run's ``run.test_lift_m`` default)
TEST_LIFT_M = 0.01
MAX_TRIES = 3
SAFE_TCP_Z_M = 0.26
APPROACH_M = 0.10
SHAKE_M = 0.02
TOPPLE_DEG = 30.0
OUTCOMES = ("lifted", "missed", "collided", "slipped", "crushed", "toppled", "out_of_workspace", "aborted")
#: closed boxes wider than the 80 mm opening on every side: no parallel grasp of this gripper fits them
UNGRASPABLE = ("box_a_glass", "box_a_plastic", "box_t_glass", "box_t_plastic")
#: the host pipeline on each depth (:mod:`.pipelines`), the material force, and the fused one with a fixed force
PIPELINE_POLICIES = ("fused", "camera_cvae", "raw", "truth_depth", "fused_fixed_force")
POLICIES = ("ground_truth", "fixed_force") + PIPELINE_POLICIES


def trial_config(cfg=None):
    """The configuration the trials run under: the given (default) one with the Franka-Hand-like gripper's
    limits (0–80 mm, force up to its 70 N continuous), and the tool point allowed down to
    :data:`TCP_FLOOR_M` above the table (the host checks a grasp's TCP against the workspace; the default
    5 cm floor would refuse every grasp of an object lower than about 7 cm)."""
    from dataclasses import replace

    from fusegrasp.config import default_config

    cfg = cfg or default_config()
    g, ws = cfg.gripper, cfg.workspace
    return replace(cfg, gripper=replace(g, opening_m=(g.opening_m[0], min(g.opening_m[1], 2 * HAND.travel_m)),
                                        force_n=(g.force_n[0], min(g.force_n[1], HAND.max_force_n))),
                   workspace=replace(ws, z_m=(min(ws.z_m[0], TCP_FLOOR_M), ws.z_m[1])))


def trial_scene(seed: int, n_objects: int | None = None):
    """Scene ``seed``: three transparent objects (held-out ones in every fourth scene), lighting
    strong_sun, weak_sun, indoor, dark in turn. ``n_objects``: keep only the first ones (quick checks)."""
    from dataclasses import replace

    from fusegrasp_sim.scenes import random_scene
    from fusegrasp_sim.scenes.lighting import LIGHTING_NAMES

    rng = np.random.default_rng([seed, 34])
    split = "test" if seed % 4 == 3 else "train"
    for _ in range(200):
        sc = random_scene(rng, split=split, n_objects=3, distractor_prob=0.0,
                          lighting=LIGHTING_NAMES[seed % len(LIGHTING_NAMES)])
        if len(sc.objects) == 3 and not any(o.spec.name in UNGRASPABLE for o in sc.objects):
            return sc if n_objects is None else replace(sc, objects=sc.objects[:n_objects])
    raise ValueError(f"trial scene {seed}: no placement of three graspable objects")


def _quat_yaw(yaw: float) -> tuple:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


class _Monitor:
    """Collisions on the way down: a gripper geom pressing on the table, or on an object from above or
    with its back (not the pad face)."""

    def __init__(self, ph):
        self.ph = ph
        self.hits: list[str] = []
        self.on = False
        self.gripper = set(ph.pad) | ph.hand_geoms

    def __call__(self, rig):
        if not self.on:
            return
        ph = self.ph
        for g1, g2, f, n in ph.contacts():
            if f < 1.0 or not ({g1, g2} & self.gripper):
                continue
            g, other = (g1, g2) if g1 in self.gripper else (g2, g1)
            what = ph.model.geom(other).name
            if other == ph.table or g in ph.hand_geoms or abs(n[2]) > 0.7:
                self.hits.append(f"{ph.model.geom(g).name} on {what} ({f:.1f} N)")


def attempt(rig: TrialRig, plan, cfg) -> dict:
    """One grasp attempt through the arm link; its record."""
    from fusegrasp.links.arm import WorkspaceError, check_grip, check_target
    from fusegrasp.links.errors import LinkIOError, LinkTimeout

    ph, link = rig.physics, rig.link
    rec = {"plan": plan.to_dict(), "object": plan.object_index}
    i = plan.object_index
    q = _quat_yaw(plan.yaw_rad)
    tcp = np.asarray(plan.tcp_xyz, float)
    poses = {"above": tcp + [0, 0, APPROACH_M], "grasp": tcp, "lift": tcp + [0, 0, LIFT_M]}
    shake = [poses["lift"] + [0, s, 0] for s in (SHAKE_M, -SHAKE_M, SHAKE_M, 0.0)]
    try:
        for name, p in list(poses.items()) + [(f"shake {k}", p) for k, p in enumerate(shake)]:
            check_target(rig.flange_for_tcp(p, q), cfg.workspace, quat_wxyz=q, label=f"{name} flange target")
        check_grip(cfg.gripper, width_m=plan.opening_m, force_n=plan.force_n, label="grasp")
        check_grip(cfg.gripper, width_m=plan.width_m, label="grasp width")
        if plan.regrasp_force_n is not None:
            check_grip(cfg.gripper, width_m=plan.opening_m, force_n=plan.regrasp_force_n, label="regrasp")
    except WorkspaceError as exc:
        rec.update(outcome="out_of_workspace", why=str(exc))
        return rec
    spec = rig.physics.scene.objects[i].spec if i is not None else None
    z0 = {j: ph.object_pose(j)[0] for j in range(len(ph.objects)) if j not in ph.removed}
    mon = _Monitor(ph)
    rig.on_step = mon
    stops = rig.protective_stops
    try:
        return _execute(rig, plan, cfg, rec, q, poses, shake, spec, z0, mon)
    except (LinkIOError, LinkTimeout) as exc:
        # a protective stop (the arm faulted on a collision) or a command that did not finish: recover
        # (open, back up) and record it
        stuck = _back_out(rig, q)
        if rig.protective_stops > stops:
            rec.update(outcome="collided", why=f"protective stop: {mon.hits[0] if mon.hits else exc}")
        else:
            rec.update(outcome="aborted", why=str(exc))
        if stuck is not None:
            rec.update(why=f"{rec['why']}; the arm did not back out ({stuck})", stuck=True)
        tilt = ph.object_tilt_deg(i) if (i is not None and i not in ph.removed) else 0.0
        rec["tilt_deg"] = round(tilt, 1)
        if tilt > TOPPLE_DEG:
            rec.update(outcome="toppled", why=f"the object ends tipped {tilt:.0f}° over ({rec['why']})")
        return rec


def _back_out(rig, q, tries: int = 3) -> str | None:
    """Open and back up to the safe height after a protective stop or a command that did not finish,
    the protective stop off meanwhile (backing out of the contact that stopped it); if the arm faults or
    stalls on the way out, it is stopped and the whole is tried again. None once out, else why not."""
    from fusegrasp.links.errors import LinkError

    link, ph = rig.link, rig.physics
    rig.on_step = None
    rig.reflex = False
    why = None
    try:
        for _ in range(tries):
            try:
                link.wait_gripper(link.release(speed_m_s=0.1), timeout_s=60.0)
                link.move_to(rig.flange_for_tcp([*ph.tcp()[:2], SAFE_TCP_Z_M], q), q, timeout_s=60.0)
                return None
            except LinkError as exc:
                why = str(exc)
                try:
                    link.stop()                 # clears the fault; the next try starts from rest
                except LinkError:
                    pass
    finally:
        rig.reflex = True
    return why


def _execute(rig, plan, cfg, rec, q, poses, shake, spec, z0, mon) -> dict:
    ph, link = rig.physics, rig.link
    i = plan.object_index
    T = 60.0

    def frame(label):
        if rig.frames is not None:
            rig.frames.append((label, _snapshot(ph)))

    link.wait_gripper(link.grip_move(plan.opening_m, speed_m_s=0.1), timeout_s=T)
    link.move_to(rig.flange_for_tcp([*poses["above"][:2], max(poses["above"][2], SAFE_TCP_Z_M)], q), q, timeout_s=T)
    link.move_to(rig.flange_for_tcp(poses["above"], q), q, timeout_s=T)
    mon.on = True
    link.move_to(rig.flange_for_tcp(poses["grasp"], q), q, speed_m_s=0.05, timeout_s=T)
    mon.on = False
    frame("at the grasp pose")
    pushed = {j: float(np.linalg.norm(ph.object_pose(j)[0][:2] - z0[j][:2])) for j in z0}
    ph.peak_pad_n[:] = 0
    st = link.wait_gripper(link.grasp(plan.width_m, force_n=plan.force_n, speed_m_s=0.05), timeout_s=T)
    zb = ph.object_pose(i)[0][2] if i is not None else 0.0        # where it stood, for the rise
    if plan.regrasp_force_n is not None and st["OBJECT_DETECTED"]:
        st = _test_lift(rig, plan, cfg, q, poses, st, rec)
    closed_on = sorted(ph.held())
    frame(f"closed, {st['FORCE']:.1f} N")
    rec["closed"] = {"width_m": round(st["WIDTH"], 5), "force_n": round(st["FORCE"], 2),
                     "detected": bool(st["OBJECT_DETECTED"]), "objects": closed_on}
    t_hold = None
    link.move_to(rig.flange_for_tcp(poses["lift"], q), q, speed_m_s=0.1, timeout_s=T)
    t_hold = ph.time
    frame("lifted 15 cm")
    for p in shake:
        link.move_to(rig.flange_for_tcp(p, q), q, speed_m_s=0.1, accel_m_s2=1.0, timeout_s=T)
    rec["hold_s"] = round(ph.time - t_hold, 3)
    frame("after the shake")
    held = sorted(ph.held())
    rise = float(ph.object_pose(i)[0][2] - zb) if i is not None else 0.0
    peak = float(ph.peak_pad_n.max())
    rec.update(peak_pad_n=round(peak, 2), rise_m=round(rise, 4), held_at_end=held)
    lifted = i in held and rise >= 0.9 * LIFT_M
    crushed = False
    if spec is not None and spec.wall_m and plan.kind == "across" and i in closed_on:
        zg = float(plan.tcp_xyz[2] - z0[i][2])
        fc = crush_force(spec, zg, spec.wall_m)
        k = ring_stiffness(spec, zg, spec.wall_m)
        rec.update(crush_force_n=round(fc, 2), squeeze_mm=round(1e3 * peak / k, 2),
                   collapse_squeeze_mm=round(1e3 * fc / k, 2))
        crushed = peak > fc
    if lifted:
        with rig.lock:
            ph.remove(i)
    link.wait_gripper(link.release(speed_m_s=0.1), timeout_s=T)
    link.move_to(rig.flange_for_tcp([*ph.tcp()[:2], SAFE_TCP_Z_M], q), q, timeout_s=T)
    rig.on_step = None
    tilt = ph.object_tilt_deg(i) if (i is not None and i not in ph.removed) else 0.0
    if crushed:
        rec.update(outcome="crushed", why=f"peak pad force {peak:.1f} N above the wall's collapse load "
                                          f"{rec['crush_force_n']:.1f} N")
    elif lifted:
        rec.update(outcome="lifted", why=f"held after the shake, rose {rise * 100:.1f} cm")
    elif tilt > TOPPLE_DEG:
        rec.update(outcome="toppled", why=f"the object ends tipped {tilt:.0f}° over")
    elif mon.hits or (i is not None and pushed.get(i, 0) > 0.005):
        why = mon.hits[0] if mon.hits else f"pushed {pushed[i] * 1000:.0f} mm on the way down"
        rec.update(outcome="collided", why=why)
    elif i in closed_on:
        rec.update(outcome="slipped", why=f"between the pads after closing, rose only {rise * 100:.1f} cm"
                                          + ("" if i in held else ", out of the jaws at the end"))
    else:
        rec.update(outcome="missed", why=f"the jaws closed to {st['WIDTH'] * 1000:.1f} mm on "
                                         f"{'nothing' if not closed_on else closed_on}")
    rec["tilt_deg"] = round(tilt, 1)
    return rec


def _test_lift(rig, plan, cfg, q, poses, st, rec) -> dict:
    """The low-confidence rule, as the run does it: lift ``TEST_LIFT_M``; if the gripper lost the object or
    its jaws closed by more than ``grip.slip_width_m``, back down, open and grasp with the regrasp force."""
    link, T = rig.link, 60.0
    w0 = float(st["WIDTH"])
    link.move_to(rig.flange_for_tcp(poses["grasp"] + [0, 0, TEST_LIFT_M], q), q, speed_m_s=0.05, timeout_s=T)
    gs = link.grip_status
    slipped = gs.get("OBJECT_LOST") or not gs.get("OBJECT_DETECTED") or w0 - float(gs["WIDTH"]) > cfg.grip.slip_width_m
    rec["test_lift"] = {"slipped": bool(slipped), "width_before_m": round(w0, 5), "width_after_m": round(float(gs["WIDTH"]), 5)}
    if not slipped:
        return st
    link.move_to(rig.flange_for_tcp(poses["grasp"], q), q, speed_m_s=0.05, timeout_s=T)
    link.wait_gripper(link.grip_move(plan.opening_m, speed_m_s=0.1), timeout_s=T)
    rec["test_lift"]["regrasp_force_n"] = plan.regrasp_force_n
    return link.wait_gripper(link.grasp(plan.width_m, force_n=plan.regrasp_force_n, speed_m_s=0.05), timeout_s=T)


def make_policy(name: str, cfg, *, fixed_force_n: float = 20.0, material_model: str = "shipped"):
    """The policy ``name`` of :data:`POLICIES` (the pipelines' need the shipped models)."""
    if name == "ground_truth":
        return GroundTruthPolicy(cfg.gripper)
    if name == "fixed_force":
        return GroundTruthPolicy(cfg.gripper, fixed_force_n=fixed_force_n)
    if name in PIPELINE_POLICIES:
        from .pipelines import PipelinePolicy

        depth, _, fixed = name.partition("_fixed_force")
        return PipelinePolicy(cfg, depth, material_model=material_model, max_tries=MAX_TRIES,
                              fixed_force_n=fixed_force_n if name.endswith("_fixed_force") else None)
    raise ValueError(f"unknown trial policy {name!r} (known: {', '.join(POLICIES)})")


def _aimed_at(ph, plan, remaining: list) -> tuple[int, float]:
    """The object still in play nearest the grasp's TCP (x, y): the one a pipeline's attempt is counted
    on (the pipeline itself names no true object), and its distance."""
    p = np.asarray(plan.tcp_xyz[:2], float)
    d = {j: float(np.linalg.norm(ph.object_pose(j)[0][:2] - p)) for j in remaining}
    j = min(d, key=d.get)
    return j, d[j]


def _grasp_kind(spec, distance_m: float) -> str:
    """Across the body when the TCP is within half the object's radius of its axis, else a pinch of its
    wall (for the crush judgement, which applies to across-the-body grasps)."""
    return "across" if distance_m < 0.5 * spec.radius_m else "pinch"


def run_scene(seed: int, policy, cfg=None, *, frames: list | None = None, n_objects: int | None = None,
              recordings=None) -> dict:
    """Retrieve the three objects of scene ``seed`` with ``policy``; the scene's record. ``recordings``:
    the folder of the rig's recordings shared between the pipelines (:mod:`.sensors`; pipeline policies
    only; default a temporary one)."""
    import tempfile
    from dataclasses import replace as dc_replace

    cfg = trial_config(cfg)
    scene = trial_scene(seed, n_objects)
    t0 = time.monotonic()
    out = {"seed": int(seed), "policy": getattr(policy, "name", type(policy).__name__), "lighting": scene.lighting,
           "objects": [{"name": o.spec.name, "material": o.spec.label, "split": o.spec.split} for o in scene.objects],
           "attempts": []}
    sensing = getattr(policy, "needs_sensors", False)
    tmp = tempfile.TemporaryDirectory(prefix="fg_trial_rec_") if sensing and recordings is None else None
    if sensing:
        from .sensors import TrialSensors

        sensors = TrialSensors(scene, cfg, recordings or tmp.name, seed=seed)
        policy.start_scene()
    try:
        with TrialRig(scene, cfg) as rig:
            ph = rig.physics
            rig.frames = frames
            tries: dict[int, int] = {}
            done: set[int] = set()
            if frames is not None:
                frames.append(("start", _snapshot(ph)))
            while True:
                remaining = [j for j in range(len(scene.objects)) if j not in done and tries.get(j, 0) < MAX_TRIES]
                if not remaining:
                    break
                view = TrialView(scene, remaining, len(out["attempts"]), dict(tries),
                                 {} if sensing else {j: ph.object_pose(j) for j in remaining},
                                 (lambda: sensors.record(ph)) if sensing else None)
                plan = policy(view)
                if plan is None:
                    log = getattr(policy, "log", None)
                    why = (log[-1].get("why") if log else None) or "the policy found no grasp"
                    for j in remaining:
                        out["attempts"].append({"object": j, "outcome": "aborted", "why": why})
                    break
                if plan.object_index is None:
                    j, dist = _aimed_at(ph, plan, remaining)
                    plan = dc_replace(plan, object_index=j, kind=plan.kind or _grasp_kind(scene.objects[j].spec, dist))
                j = plan.object_index
                tries[j] = tries.get(j, 0) + 1
                rec = attempt(rig, plan, cfg)
                rec["try"] = tries[j]
                out["attempts"].append(rec)
                if sensing:
                    policy.attempt_ended(rec["outcome"])
                if frames is not None:
                    frames.append((f"{scene.objects[j].spec.name} try {tries[j]}: {rec['outcome']}", _snapshot(ph)))
                if rec.pop("stuck", False):
                    # the hand could not be got out of the contact: the scene ends, as a robot's would
                    for k in remaining:
                        if k != j:
                            out["attempts"].append({"object": k, "outcome": "aborted",
                                                    "why": "the arm did not back out of a protective stop"})
                    break
                if rec["outcome"] in ("lifted", "toppled", "crushed", "out_of_workspace"):
                    done.add(j)          # retrieved, or no use trying again
                if rec["outcome"] == "toppled" and j not in ph.removed:
                    with rig.lock:       # the generator draws objects upright: a fallen one is cleared away
                        ph.remove(j)
    finally:
        if tmp is not None:
            tmp.cleanup()
    out["lifted"] = sorted({a["object"] for a in out["attempts"] if a["outcome"] == "lifted"})
    if sensing:
        out["pipeline"] = list(policy.log)
        out["scans_simulated"] = sensors.scans
    out["wall_s"] = round(time.monotonic() - t0, 1)
    return out


def _snapshot(ph) -> list:
    """Every geom's (type, size, centre, rotation) at this moment, for the frame strip."""
    m, d = ph.model, ph.data
    return [(int(m.geom_type[g]), m.geom_size[g].copy(), d.geom_xpos[g].copy(), d.geom_xmat[g].reshape(3, 3).copy(),
             m.geom_rgba[g].copy()) for g in range(m.ngeom) if m.geom(g).name not in ("floor",)]


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score 95 % interval of k successes in n."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    den = 1 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (c - h, c + h)


def summarize(records: list[dict]) -> dict:
    """Per policy, per lighting and overall: completion (objects lifted / objects placed) and action
    efficiency (objects lifted / grasps commanded) with Wilson intervals, and the outcome counts.

    A record's ``attempts`` also list the objects the policy found no grasp for (``aborted`` without a
    plan): they count against completion and among the outcomes, but no grasp was tried on them, so they
    are not attempts of the efficiency (``attempts``); ``not_tried`` counts them."""
    out: dict = {}
    for r in records:
        for key in (r["lighting"], "overall"):
            s = out.setdefault(r["policy"], {}).setdefault(key, {"placed": 0, "lifted": 0, "attempts": 0,
                                                                 "not_tried": 0,
                                                                 "outcomes": {k: 0 for k in OUTCOMES}})
            s["placed"] += len(r["objects"])
            s["lifted"] += len(r["lifted"])
            tried = sum(1 for a in r["attempts"] if "plan" in a)
            s["attempts"] += tried
            s["not_tried"] += len(r["attempts"]) - tried
            for a in r["attempts"]:
                s["outcomes"][a["outcome"]] += 1
    for pol in out.values():
        for s in pol.values():
            s["completion"] = s["lifted"] / s["placed"] if s["placed"] else math.nan
            s["completion_ci"] = wilson(s["lifted"], s["placed"])
            s["efficiency"] = s["lifted"] / s["attempts"] if s["attempts"] else math.nan
            s["efficiency_ci"] = wilson(s["lifted"], s["attempts"])
    return out


def format_summary(summary: dict) -> str:
    lines = ["(simulated) policy | lighting | placed | completion % [95 % CI] | attempts (not tried) | "
             "efficiency % [95 % CI] | failures"]
    for pol, per in summary.items():
        for light, s in per.items():
            fails = ", ".join(f"{k} {v}" for k, v in s["outcomes"].items() if v and k != "lifted") or "none"
            lo, hi = s["completion_ci"]
            elo, ehi = s["efficiency_ci"]
            lines.append(f"{pol} | {light} | {s['placed']} | {100 * s['completion']:.1f} [{100 * lo:.1f}, {100 * hi:.1f}]"
                         f" | {s['attempts']} ({s['not_tried']}) | {100 * s['efficiency']:.1f} [{100 * elo:.1f}, {100 * ehi:.1f}] | {fails}")
    return "\n".join(lines)


def failure_examples(records: list[dict]) -> list[str]:
    """One example per policy and failure kind: scene, object, what the plan was and why it failed."""
    seen, out = set(), []
    for r in sorted(records, key=lambda r: (r["policy"], r["seed"])):
        for a in r["attempts"]:
            k = (r["policy"], a["outcome"])
            if a["outcome"] == "lifted" or k in seen:
                continue
            seen.add(k)
            obj = r["objects"][a["object"]]["name"] if a.get("object") is not None else "?"
            plan = a.get("plan", {}).get("why", "")
            out.append(f"{r['policy']} | {a['outcome']} | scene {r['seed']}, {obj} | {plan} | {a.get('why', '')}")
    return out


def load_records(folder) -> list[dict]:
    out = []
    for p in sorted(Path(folder).glob("*/seed_*.json")):
        try:
            out.append(json.loads(p.read_text()))
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"trial record {p}: cannot be read ({exc})") from None
    return out
