"""Grip force from the material class (docs/material.md §4; the figures in ``[grip]`` of the
configuration, docs/configuration.md).

* **Mass.** The wall cannot be measured (a 4 cm range bin; the camera sees only surfaces), so the mass
  is an upper bound from the completed depth's geometry: a cylinder of the object's footprint
  diameter D and height h with a closed bottom, shell area π·D·h + π·D²/4, times the class's
  upper-bound wall and density (a solid object of that size is heavier: see docs/material.md §4).
* **Slip.** Two pads of friction μ hold the weight and the lift's acceleration with a safety factor:
  F ≥ S_f·m·(g + a)/(2μ) (Coulomb friction at two contacts). A grasp off the centre of mass must also
  hold the moment of the weight. An offset d⊥ across the closing axis turns the object about that
  axis; the pads resist with torsional friction, (2/3)·μ·F·r each for a uniformly loaded circular
  patch of radius r (Shigley's uniform-pressure clutch formula with r_i = 0). An offset d∥ along the
  closing axis (a rim pinch of a cup or bowl: d∥ ≈ D/2, the pads across the wall) tips the object in
  the pads' plane; two rigid pads of height b whose pressure stays positive over the pad (a linear
  distribution down to zero at one edge, resultant b/6 off centre) resist F·b/3. Together
  F ≥ S_f·m·(g + a)·[1/(2μ) + d⊥/((4/3)·μ·r) + 3·d∥/b].
* **Crush cap (plastic).** A thin ring of radius R = D/2 squeezed by two opposite loads shortens its
  diameter by δ = 0.1488·F·R³/(E·I) (Roark, thin ring under diametral point loads) with I = b·t³/12 for
  the pad's height b and the wall t: F_max = δ_max·E·I/(0.1488·R³).
* **Low confidence.** Below ``min_confidence`` the class is not trusted: grasp with the plastic force,
  lift a little, and if the gripper's width closes by more than ``slip_width_m`` regrasp with the glass
  force (:func:`after_test_lift`).

Every force returned is inside ``gripper.force_n``; a force the gripper cannot give is an error, never
a value sent.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["G", "ForceError", "GripForce", "mass_upper_bound_kg", "slip_force_n", "crush_cap_n", "grip_force",
           "after_test_lift"]

G = 9.80665
RING_COEFF = 0.1488


class ForceError(ValueError):
    """A grip force outside the gripper's limits, or inputs the policy cannot use."""


@dataclass(frozen=True)
class GripForce:
    material: str
    force_n: float | None           # None for opaque objects (no material force)
    mass_kg: float | None
    slip_n: float | None
    crush_cap_n: float | None
    test_lift: bool                 # grasp with the plastic force, lift, regrasp with regrasp_force_n on slip
    regrasp_force_n: float | None
    note: str = ""
    #: why no force is given (a force over the gripper's limits): then ``force_n`` is None
    refused: str | None = None

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _check(name: str, value: float, lo: float = 0.0) -> float:
    v = float(value)
    if not np.isfinite(v) or v <= lo:
        raise ForceError(f"{name} must be a finite number > {lo:g}, got {value!r}")
    return v


def mass_upper_bound_kg(diameter_m: float, height_m: float, material: str, grip) -> float:
    """Upper-bound mass of a hollow object of footprint ``diameter_m`` and ``height_m``."""
    D, h = _check("object diameter (m)", diameter_m), _check("object height (m)", height_m)
    if material == "glass":
        t, rho = grip.glass_wall_max_m, grip.glass_density_kg_m3
    elif material == "plastic":
        t, rho = grip.plastic_wall_max_m, grip.plastic_density_kg_m3
    else:
        raise ForceError(f"no wall bound for material {material!r} (glass or plastic)")
    t = min(t, D / 2, h)
    return float((np.pi * D * h + np.pi * D ** 2 / 4) * t * rho)


def slip_force_n(mass_kg: float, friction: float, grip, offset_along_m: float = 0.0,
                 offset_across_m: float = 0.0) -> float:
    """S_f·m·(g + a)·[1/(2μ) + d⊥/((4/3)·μ·r) + 3·d∥/b]: the least pinch that neither slides, turns nor
    tips the object (``offset_along_m`` d∥ along the closing axis, ``offset_across_m`` d⊥ across it)."""
    m, mu = _check("mass (kg)", mass_kg), _check("pad friction", friction)
    for name, d in (("along", offset_along_m), ("across", offset_across_m)):
        if not np.isfinite(float(d)) or float(d) < 0:
            raise ForceError(f"grasp offset {name} the closing axis must be finite and >= 0 m, got {d!r}")
    per_weight = (1 / (2 * mu) + float(offset_across_m) / (4 / 3 * mu * grip.pad_radius_m)
                  + 3 * float(offset_along_m) / grip.pad_height_m)
    return float(grip.safety_factor * m * (G + grip.accel_m_s2) * per_weight)


def crush_cap_n(diameter_m: float, grip) -> float:
    """δ_max·E·I/(0.1488·R³), I = b·t³/12: the pinch that squeezes a thin plastic ring by δ_max."""
    R = _check("object diameter (m)", diameter_m) / 2
    inertia = grip.pad_height_m * grip.crush_wall_m ** 3 / 12
    return float(grip.crush_deflection_m * grip.crush_modulus_pa * inertia / (RING_COEFF * R ** 3))


def _limit(force: float, cfg, what: str) -> float:
    lo, hi = cfg.gripper.force_n
    if not np.isfinite(force) or force > hi:
        raise ForceError(f"{what}: {force:.1f} N is over the gripper's limit gripper.force_n = [{lo:g}, {hi:g}] N; "
                         "nothing is sent (a lighter grasp, a larger safety margin in friction, or another gripper)")
    return float(max(force, lo))


def grip_force(material: str, confidence: float, diameter_m: float, height_m: float, cfg, *,
               rim_pinch: bool | None = None) -> GripForce:
    """The force for one object (``cfg``: the configuration; ``rim_pinch``: the grasp is on the rim, off
    the centre of mass by half the diameter along the closing axis; None: a rim pinch when the object is
    wider than the gripper opens, else a grasp across its body through the centre of mass)."""
    if rim_pinch is None:
        rim_pinch = diameter_m > cfg.gripper.opening_m[1]
    grip = cfg.grip
    if material == "opaque":
        return GripForce("opaque", None, None, None, None, False, None, "no material force for opaque objects")
    if material not in ("glass", "plastic"):
        raise ForceError(f"unknown material {material!r} (glass, plastic or opaque)")
    c = float(confidence)
    if not (np.isfinite(c) and 0 <= c <= 1):
        raise ForceError(f"confidence must be in [0, 1], got {confidence!r}")
    d = diameter_m / 2 if rim_pinch else 0.0
    m_g = mass_upper_bound_kg(diameter_m, height_m, "glass", grip)
    m_p = mass_upper_bound_kg(diameter_m, height_m, "plastic", grip)
    f_glass = slip_force_n(m_g, grip.friction_glass, grip, offset_along_m=d)
    f_plastic = slip_force_n(m_p, grip.friction_plastic, grip, offset_along_m=d)
    cap = crush_cap_n(diameter_m, grip)
    notes = []
    if f_plastic > cap:
        notes.append(f"the plastic slip limit {f_plastic:.1f} N is above the crush cap {cap:.2f} N of a "
                     f"{grip.crush_wall_m * 1e3:g} mm wall: the cap is used (the grip may slip)")
    plastic_n = min(f_plastic, cap)
    lo = cfg.gripper.force_n[0]
    if plastic_n < lo:
        notes.append(f"{plastic_n:.2f} N is below the gripper's least force {lo:g} N: {lo:g} N is used")
    if material == "glass" and c >= grip.min_confidence:
        return GripForce("glass", _limit(f_glass, cfg, "glass slip limit"), m_g, f_glass, None, False, None, "")
    if material == "plastic" and c >= grip.min_confidence:
        return GripForce("plastic", _limit(plastic_n, cfg, "plastic slip limit"), m_p, f_plastic, cap, False, None,
                         "; ".join(notes))
    notes.append(f"confidence {c:.2f} below {grip.min_confidence:g}: plastic force, test lift, glass force on slip")
    return GripForce(material, _limit(plastic_n, cfg, "plastic slip limit"), m_g, f_glass, cap, True,
                     _limit(f_glass, cfg, "glass slip limit (the regrasp)"), "; ".join(notes))


def after_test_lift(force: GripForce, width_before_m: float, width_after_m: float, cfg) -> float | None:
    """After a test lift with ``force.force_n``: the regrasp force if the gripper's width shows slip
    (closed by more than ``grip.slip_width_m``), else None (keep the grasp)."""
    for name, w in (("width before the lift", width_before_m), ("width after the lift", width_after_m)):
        if not np.isfinite(float(w)) or not (cfg.gripper.opening_m[0] <= float(w) <= cfg.gripper.opening_m[1]):
            raise ForceError(f"gripper {name} {w!r} m is outside gripper.opening_m {list(cfg.gripper.opening_m)}")
    if not force.test_lift:
        return None
    if float(width_before_m) - float(width_after_m) > cfg.grip.slip_width_m:
        return force.regrasp_force_n
    return None
