"""Catalogue of everyday transparent objects (and opaque distractors) for the tabletop scenes.

Each entry is one concrete object (fixed dimensions, like a real object set): a *shape* (cup, glass,
bowl, plate, vase, box, bottle, cylinder, cuboid) and a material. Every transparent shape exists in
glass **and** in plastic with the same outer geometry (look-alike pairs), so a material classifier
cannot use shape as a shortcut; only the wall thickness differs, as it does for real objects.

Wall thicknesses (docs/references.md, manufacturer wall guides): thin-wall PP cups 0.3–0.7 mm, food boxes
0.4–0.8 mm, PP bowls/tableware 0.5–1.5 mm, PS 10–20 % thinner; a blown soda-lime tumbler ≈ 2 mm;
glass bowls 3–6 mm [U]. Heights 5–15 cm (the issue), plates 2.5 cm (a plate is not 5 cm tall).

Optical constants (refractive index at visible wavelengths, public handbook values, e.g.
refractiveindex.info): soda-lime 1.52, borosilicate 1.47, PMMA 1.49, polycarbonate 1.585, PP 1.49,
PS 1.59, PET 1.575. Tint/absorption and haze are [U] appearance choices (soda-lime's green cast from
iron oxide is well known; PP is usually hazy).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

__all__ = ["ObjectSpec", "CATALOGUE", "material_pairs", "get_entry", "with_height", "catalogue_split", "optical_properties", "TRANSPARENT_KINDS"]

TRANSPARENT_KINDS = ("cup", "glass", "bowl", "plate", "vase", "box", "bottle", "cylinder", "cuboid")

#: material → (refractive index, absorption per metre for R, G, B [U], haze 0..1 [U], class label)
_OPTICS = {
    "soda_lime_glass": (1.52, (9.0, 3.0, 6.0), 0.0, "glass"),
    "borosilicate_glass": (1.47, (2.0, 1.5, 1.5), 0.0, "glass"),
    "pmma": (1.49, (1.5, 1.0, 1.0), 0.0, "plastic"),
    "polycarbonate": (1.585, (3.0, 2.0, 1.0), 0.02, "plastic"),
    "polypropylene": (1.49, (2.0, 2.0, 2.0), 0.25, "plastic"),
    "polystyrene": (1.59, (1.5, 1.0, 1.0), 0.03, "plastic"),
    "pet": (1.575, (3.0, 1.5, 0.5), 0.01, "plastic"),
}
#: opaque distractor materials → (albedo RGB [U], class label)
_OPAQUE = {
    "metal": ((0.65, 0.65, 0.68), "metal"),
    "table_wood": ((0.55, 0.38, 0.22), "opaque"),
    "table_chipboard": ((0.72, 0.62, 0.45), "opaque"),
}


def optical_properties(material: str) -> dict:
    """Visible-light properties of a material.

    Returns
    -------
    dict with ``transparent`` (bool), ``ior``, ``absorption_per_m`` (3,), ``haze``, ``albedo`` (3,)
    and ``label`` ('glass', 'plastic', 'metal' or 'opaque').
    """
    if material in _OPTICS:
        n, a, h, lab = _OPTICS[material]
        return dict(transparent=True, ior=n, absorption_per_m=np.array(a), haze=h, albedo=np.ones(3), label=lab)
    if material in _OPAQUE:
        alb, lab = _OPAQUE[material]
        return dict(transparent=False, ior=1.0, absorption_per_m=np.zeros(3), haze=0.0, albedo=np.array(alb),
                    label=lab)
    raise ValueError(f"no optical properties for material {material!r}; known: {sorted(_OPTICS) + sorted(_OPAQUE)}")


@dataclass(frozen=True)
class ObjectSpec:
    """One concrete catalogue object (dimensions in metres, in its own frame: base centre at the origin).

    Parameters
    ----------
    name : str
        Unique key, e.g. ``'cup_a_pp'``.
    shape : str
        One of ``'cup', 'glass', 'bowl', 'plate', 'vase'`` (open vessels), ``'bottle', 'box'``
        (closed hollow), ``'cylinder', 'cuboid'`` (solid); opaque distractors use ``'can'`` and
        ``'block'``.
    material : str
        Key of :data:`fusegrasp_sim.sim.MATERIALS`.
    radius_m : float
        Rim (top) outer radius of revolved shapes; 0 for boxes.
    bottom_radius_m : float
        Base outer radius of revolved shapes (= radius for straight walls).
    height_m : float
    wall_m : float or None
        Wall thickness; None for solids.
    size_m : tuple or None
        (lx, ly, lz) of boxes and cuboids.
    split : str
        ``'train'`` or ``'test'`` (test objects are never in the training sets).
    pair : str
        Look-alike pair key (same shape, other material), '' for distractors.
    absorption_per_m, haze : optional
        This object's own tint (R, G, B absorption per metre) and haze instead of its material's
        (:func:`optical_properties`): appearance drawn per object, not per class.
    """
    name: str
    shape: str
    material: str
    radius_m: float = 0.0
    bottom_radius_m: float = 0.0
    height_m: float = 0.0
    wall_m: float | None = None
    size_m: tuple | None = None
    split: str = "train"
    pair: str = ""
    absorption_per_m: tuple | None = None
    haze: float | None = None

    @property
    def transparent(self) -> bool:
        return optical_properties(self.material)["transparent"]

    @property
    def label(self) -> str:
        return optical_properties(self.material)["label"]

    @property
    def footprint_radius_m(self) -> float:
        """Radius of the circle that holds the object's footprint (for placement)."""
        if self.size_m is not None:
            return 0.5 * float(np.hypot(self.size_m[0], self.size_m[1]))
        return max(self.radius_m, self.bottom_radius_m)

    @property
    def top_m(self) -> float:
        return self.size_m[2] if self.size_m is not None else self.height_m


def with_height(spec: ObjectSpec, top_m: float) -> ObjectSpec:
    """The same object (name, footprint, walls, material) stretched or squeezed to ``top_m`` tall.

    For training sets whose objects should not all come at the catalogue's few heights; the name is
    kept, so a scene records the height beside it (:meth:`PlacedObject.to_dict`)."""
    top_m = float(top_m)
    wall = spec.wall_m or 0.0
    if not 2 * wall < top_m:
        raise ValueError(f"{spec.name}: {top_m * 100:.1f} cm is not taller than two walls ({wall * 1000:.1f} mm)")
    if spec.size_m is not None:
        return replace(spec, size_m=(spec.size_m[0], spec.size_m[1], top_m))
    return replace(spec, height_m=top_m)


def _pair(key, shape, split, geom_glass, geom_plastic, glass="soda_lime_glass", plastic="polypropylene"):
    """A look-alike pair: same outer geometry, glass and plastic walls."""
    return [ObjectSpec(f"{key}_glass", shape, glass, split=split, pair=key, **geom_glass),
            ObjectSpec(f"{key}_plastic", shape, plastic, split=split, pair=key, **geom_plastic)]


def _vessel(r, rb, h, w):
    return dict(radius_m=r, bottom_radius_m=rb, height_m=h, wall_m=w)


def _box(lx, ly, lz, w):
    return dict(size_m=(lx, ly, lz), wall_m=w)


_ENTRIES: list[ObjectSpec] = []
# open vessels: glass walls ≈ 2 mm (tumbler) / 3–5 mm (bowls, plates); plastic 0.4–1.5 mm
_ENTRIES += _pair("cup_a", "cup", "train", _vessel(0.040, 0.030, 0.095, 2.0e-3), _vessel(0.040, 0.030, 0.095, 0.5e-3))
_ENTRIES += _pair("cup_b", "cup", "train", _vessel(0.045, 0.035, 0.120, 2.0e-3), _vessel(0.045, 0.035, 0.120, 0.6e-3),
                  plastic="pet")
_ENTRIES += _pair("glass_a", "glass", "train", _vessel(0.032, 0.032, 0.145, 2.0e-3), _vessel(0.032, 0.032, 0.145, 1.2e-3),
                  plastic="polycarbonate")
_ENTRIES += _pair("bowl_a", "bowl", "train", _vessel(0.060, 0.027, 0.055, 4.0e-3), _vessel(0.060, 0.027, 0.055, 1.0e-3))
_ENTRIES += _pair("bowl_b", "bowl", "train", _vessel(0.075, 0.035, 0.065, 5.0e-3), _vessel(0.075, 0.035, 0.065, 1.5e-3),
                  glass="borosilicate_glass", plastic="pmma")
_ENTRIES += _pair("plate_a", "plate", "train", _vessel(0.090, 0.060, 0.025, 4.0e-3), _vessel(0.090, 0.060, 0.025, 1.2e-3),
                  plastic="polystyrene")
_ENTRIES += _pair("vase_a", "vase", "train", _vessel(0.030, 0.045, 0.150, 3.0e-3), _vessel(0.030, 0.045, 0.150, 1.0e-3),
                  plastic="pet")
# closed hollow: bottles (cylindrical body) and food boxes (plastic 0.4–0.8 mm)
_ENTRIES += _pair("bottle_a", "bottle", "train", _vessel(0.035, 0.035, 0.140, 2.5e-3), _vessel(0.035, 0.035, 0.140, 0.4e-3),
                  plastic="pet")
_ENTRIES += _pair("box_a", "box", "train", _box(0.12, 0.08, 0.06, 3.0e-3), _box(0.12, 0.08, 0.06, 0.6e-3))
# solids (acrylic blocks and glass paperweight-like solids)
_ENTRIES += _pair("cylinder_a", "cylinder", "train", dict(radius_m=0.030, bottom_radius_m=0.030, height_m=0.080),
                  dict(radius_m=0.030, bottom_radius_m=0.030, height_m=0.080), plastic="pmma")
_ENTRIES += _pair("cuboid_a", "cuboid", "train", dict(size_m=(0.06, 0.05, 0.07)), dict(size_m=(0.06, 0.05, 0.07)),
                  glass="borosilicate_glass", plastic="pmma")
# held-out test objects: other dimensions and materials, never in a training set
_ENTRIES += _pair("cup_t", "cup", "test", _vessel(0.038, 0.026, 0.105, 2.2e-3), _vessel(0.038, 0.026, 0.105, 0.45e-3),
                  plastic="polystyrene")
_ENTRIES += _pair("bowl_t", "bowl", "test", _vessel(0.068, 0.030, 0.070, 3.5e-3), _vessel(0.068, 0.030, 0.070, 0.8e-3),
                  plastic="pet")
_ENTRIES += _pair("box_t", "box", "test", _box(0.10, 0.10, 0.09, 3.0e-3), _box(0.10, 0.10, 0.09, 0.7e-3),
                  plastic="pmma")
_ENTRIES += _pair("cylinder_t", "cylinder", "test", dict(radius_m=0.022, bottom_radius_m=0.022, height_m=0.120),
                  dict(radius_m=0.022, bottom_radius_m=0.022, height_m=0.120), plastic="polycarbonate")
# opaque distractors
_ENTRIES += [ObjectSpec("can_metal", "can", "metal", radius_m=0.033, bottom_radius_m=0.033, height_m=0.115),
             ObjectSpec("block_wood", "block", "table_wood", size_m=(0.07, 0.045, 0.05)),
             ObjectSpec("can_metal_t", "can", "metal", split="test", radius_m=0.026, bottom_radius_m=0.026,
                        height_m=0.095),
             ObjectSpec("block_chip_t", "block", "table_chipboard", split="test", size_m=(0.09, 0.04, 0.06))]

# more held-out look-alike pairs for the material sets (docs/material.md): kept out of ``_ENTRIES`` so
# that the depth sets' draws (``catalogue_split``) stay what they were
_MATERIAL_EXTRA: list[ObjectSpec] = []
_MATERIAL_EXTRA += _pair("glass_t", "glass", "test", _vessel(0.036, 0.030, 0.130, 1.8e-3),
                         _vessel(0.036, 0.030, 0.130, 2.5e-3), plastic="polycarbonate")
_MATERIAL_EXTRA += _pair("vase_t", "vase", "test", _vessel(0.034, 0.050, 0.140, 3.0e-3),
                         _vessel(0.034, 0.050, 0.140, 1.0e-3), glass="borosilicate_glass", plastic="pet")
_MATERIAL_EXTRA += _pair("plate_t", "plate", "test", _vessel(0.080, 0.055, 0.030, 3.5e-3),
                         _vessel(0.080, 0.055, 0.030, 1.0e-3), plastic="polypropylene")
_MATERIAL_EXTRA += _pair("bottle_t", "bottle", "test", _vessel(0.030, 0.030, 0.125, 2.0e-3),
                         _vessel(0.030, 0.030, 0.125, 0.35e-3), plastic="pet")
_MATERIAL_EXTRA += _pair("cuboid_t", "cuboid", "test", dict(size_m=(0.05, 0.05, 0.06)), dict(size_m=(0.05, 0.05, 0.06)),
                         plastic="polystyrene")

#: name → entry
CATALOGUE: dict[str, ObjectSpec] = {e.name: e for e in _ENTRIES + _MATERIAL_EXTRA}


def material_pairs(split: str) -> list[tuple[ObjectSpec, ObjectSpec]]:
    """The look-alike (glass, plastic) pairs of a split for the material sets: the catalogue's pairs and,
    for ``'test'``, the extra held-out pairs (9 pairs, 18 objects never in a training set)."""
    if split not in ("train", "test"):
        raise ValueError(f"split must be 'train' or 'test', not {split!r}")
    pool = [e for e in _ENTRIES + _MATERIAL_EXTRA if e.split == split and e.pair]
    keys = list(dict.fromkeys(e.pair for e in pool))
    return [tuple(sorted((e for e in pool if e.pair == k), key=lambda e: e.label != "glass")) for k in keys]


def get_entry(name: str) -> ObjectSpec:
    try:
        return CATALOGUE[name]
    except KeyError:
        raise ValueError(f"unknown catalogue object {name!r}; known: {sorted(CATALOGUE)}") from None


def catalogue_split(split: str, *, transparent: bool | None = None) -> list[ObjectSpec]:
    """Entries of one split (``'train'`` or ``'test'``), optionally only (non-)transparent ones."""
    if split not in ("train", "test"):
        raise ValueError(f"split must be 'train' or 'test', not {split!r}")
    return [e for e in _ENTRIES if e.split == split and (transparent is None or e.transparent == transparent)]
