"""Whether a grasp crushes a hollow wall, judged outside the physics (MuJoCo bodies are rigid).

Rigid-body approximation: the simulated peak pad force F of an across-the-body grasp (the pads on opposite
sides of a hollow vessel) is applied to the wall at its *true* thickness t and mean radius R at the grasp
height, modelled as a ring of axial length b:

* ring stiffness (two opposed point loads, change of diameter): k = E·I / (0.149·R³), I = b·t³/12
  (Roark's Formulas for Stress and Strain, thin circular ring, case "diametrically opposed loads");
  the squeeze is δ = F / k;
* crush: the wall collapses plastically once F reaches the ring's collapse load P₀ = 4·M₀/R with the
  fully plastic moment M₀ = σ_y·b·t²/4, i.e. P₀ = σ_y·b·t²/R (DeRuntz & Hodge, a tube crushed between
  rigid plates) — equivalently once δ exceeds δ_c = P₀ / k;
* b: the pad height plus the shell's bending decay length 1/β on each side, 1/β = √(R·t) / (3(1−ν²))^¼
  (Timoshenko & Woinowsky-Krieger, cylindrical shell under a ring load), at most the wall's height.

Glass walls use the same collapse with their bending strength for σ_y (they break instead of denting). A
pinch of one wall (a rim between the pads) loads the wall through its thickness and never crushes here.
Material constants (E, σ_y, ν): docs/references.md "Trial world".
"""
from __future__ import annotations

import math

from .world import HAND

__all__ = ["WALL_MATERIALS", "ring_stiffness", "crush_force", "radius_at"]

#: material → (Young's modulus Pa, yield or bending strength Pa, Poisson's ratio)
WALL_MATERIALS = {
    "polypropylene": (1.5e9, 33e6, 0.42),
    "pet": (2.8e9, 55e6, 0.38),
    "polystyrene": (3.2e9, 45e6, 0.34),
    "polycarbonate": (2.3e9, 62e6, 0.37),
    "pmma": (3.0e9, 70e6, 0.37),
    "soda_lime_glass": (72e9, 45e6, 0.22),
    "borosilicate_glass": (64e9, 45e6, 0.20),
    "metal": (69e9, 150e6, 0.33),
}


def radius_at(spec, z: float) -> float:
    """Outer radius of a revolved object at height z above its base."""
    if spec.shape in ("bowl", "plate"):
        rb, r, h = spec.bottom_radius_m, spec.radius_m, spec.height_m
        c = min(max(1 - z / h, 0.0), 1.0)              # z = h (1 − cos φ)
        return rb + (r - rb) * math.sqrt(1 - c * c)
    rb, r, h = spec.bottom_radius_m or spec.radius_m, spec.radius_m, spec.height_m
    return rb + (r - rb) * min(max(z / h, 0.0), 1.0)


def _ring(spec, z: float, wall_m: float):
    E, sy, nu = WALL_MATERIALS[spec.material]
    t = wall_m
    R = radius_at(spec, z) - t / 2
    decay = math.sqrt(R * t) / (3 * (1 - nu * nu)) ** 0.25
    b = min(HAND.pad_height_m + 2 * decay, spec.top_m)
    return E, sy, t, R, b


def ring_stiffness(spec, z: float, wall_m: float) -> float:
    """k (N/m) of the wall at height z as a ring under two opposed pad loads."""
    E, _sy, t, R, b = _ring(spec, z, wall_m)
    return E * b * t ** 3 / 12 / (0.149 * R ** 3)


def crush_force(spec, z: float, wall_m: float) -> float:
    """The pad force (N) that collapses the wall at height z (P₀ = σ_y·b·t²/R)."""
    _E, sy, t, R, b = _ring(spec, z, wall_m)
    return sy * b * t * t / R
