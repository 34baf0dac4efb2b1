"""Random tabletop scenes: 1–4 catalogue objects standing on the 50 × 50 cm table without
interpenetration, a background texture and a lighting scene.

World frame (docs/design.md §3): origin at the table centre, table top z = 0, z up.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .backgrounds import BACKGROUNDS, TEST_BACKGROUNDS, TRAIN_BACKGROUNDS
from .catalogue import ObjectSpec, catalogue_split, get_entry, with_height
from .lighting import LIGHTING

__all__ = ["PlacedObject", "TabletopScene", "random_scene", "objects_overlap", "stretch_heights", "HEIGHT_RANGE_M"]

#: Heights a stretched object may take: the catalogue's own span (plates 2.5 cm … 15 cm), which is also
#: the span the radar's focus planes (3–15 cm) and the fast path's PSF bank (0–16 cm) cover.
HEIGHT_RANGE_M = (0.02, 0.15)


@dataclass(frozen=True)
class PlacedObject:
    """A catalogue object standing upright on the table at ``centre_xy_m``, turned by ``yaw_rad``."""
    spec: ObjectSpec
    centre_xy_m: tuple[float, float]
    yaw_rad: float = 0.0

    def to_sim(self):
        """The same object as a :mod:`fusegrasp_sim.sim` scene object (geometry and material).

        Cups, glasses and vases are :class:`~fusegrasp_sim.sim.Cup` (straight, possibly tapered
        wall), bowls and plates :class:`~fusegrasp_sim.sim.Bowl`, bottles and cans closed
        :class:`~fusegrasp_sim.sim.Cylinder` (a bottle's neck is not modelled), boxes, cuboids and
        blocks :class:`~fusegrasp_sim.sim.Cuboid`.
        """
        from ..sim import Bowl, Cuboid, Cup, Cylinder

        s, c = self.spec, tuple(map(float, self.centre_xy_m))
        if s.shape in ("cup", "glass", "vase"):
            return Cup(c, s.radius_m, s.height_m, s.wall_m, s.material, bottom_radius_m=s.bottom_radius_m)
        if s.shape in ("bowl", "plate"):
            return Bowl(c, s.radius_m, s.height_m, s.wall_m, s.material, bottom_radius_m=s.bottom_radius_m)
        if s.shape in ("bottle", "cylinder", "can"):
            return Cylinder(c, s.radius_m, s.height_m, s.material, wall_thickness_m=s.wall_m)
        if s.shape in ("box", "cuboid", "block"):
            return Cuboid(c, tuple(s.size_m), s.material, wall_thickness_m=s.wall_m, yaw_rad=float(self.yaw_rad))
        raise ValueError(f"no simulator shape for {s.shape!r}")

    def to_dict(self) -> dict:
        d = {"name": self.spec.name, "centre_xy_m": list(map(float, self.centre_xy_m)), "yaw_rad": float(self.yaw_rad)}
        if self.spec != get_entry(self.spec.name):      # stretched to another height (with_height)
            d["top_m"] = float(self.spec.top_m)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "PlacedObject":
        spec = get_entry(d["name"])
        if "top_m" in d:
            spec = with_height(spec, d["top_m"])
        return cls(spec, tuple(d["centre_xy_m"]), d.get("yaw_rad", 0.0))


def objects_overlap(a: PlacedObject, b: PlacedObject, gap_m: float = 0.0) -> bool:
    """True when the footprint circles of ``a`` and ``b`` come closer than ``gap_m`` (conservative:
    objects standing upright interpenetrate only if their footprints do)."""
    d = np.hypot(a.centre_xy_m[0] - b.centre_xy_m[0], a.centre_xy_m[1] - b.centre_xy_m[1])
    return bool(d < a.spec.footprint_radius_m + b.spec.footprint_radius_m + gap_m)


@dataclass(frozen=True)
class TabletopScene:
    """Objects, background and lighting of one scene.

    Parameters
    ----------
    objects : tuple of PlacedObject
    background : str
        Texture family (:data:`~.backgrounds.BACKGROUNDS`).
    texture_seed : int
        Seed of the texture's own generator (a board is the same in every view of a scene).
    lighting : str
        Key of :data:`~.lighting.LIGHTING`.
    light_azimuth_rad : float
        Direction of the key light (window side).
    table_size_m : tuple
    """
    objects: tuple
    background: str = "none"
    texture_seed: int = 0
    lighting: str = "indoor"
    light_azimuth_rad: float = 0.0
    table_size_m: tuple = (0.5, 0.5)
    extra: dict = field(default_factory=dict)

    def to_radar_scene(self, *, table: bool = True):
        """The scan simulator's :class:`~fusegrasp_sim.sim.Scene` of the same objects."""
        from ..sim import Scene, Table

        return Scene(objects=tuple(o.to_sim() for o in self.objects),
                     table=Table(size_m=tuple(self.table_size_m)) if table else None)

    def to_dict(self) -> dict:
        return {"objects": [o.to_dict() for o in self.objects], "background": self.background,
                "texture_seed": int(self.texture_seed), "lighting": self.lighting,
                "light_azimuth_rad": float(self.light_azimuth_rad), "table_size_m": list(self.table_size_m)}

    @classmethod
    def from_dict(cls, d: dict) -> "TabletopScene":
        objs = tuple(PlacedObject.from_dict(o) for o in d["objects"])
        return cls(objs, d["background"], d["texture_seed"], d["lighting"], d.get("light_azimuth_rad", 0.0),
                   tuple(d.get("table_size_m", (0.5, 0.5))))


def random_scene(rng: np.random.Generator, *, split: str = "train", n_objects: int | None = None,
                 background: str | None = None, lighting: str | None = None, distractor_prob: float = 0.3,
                 region_m: tuple[float, float] = (0.16, 0.12), gap_m: float = 0.01,
                 max_tries: int = 200) -> TabletopScene:
    """Draw a scene: 1–4 objects (at least one transparent) without interpenetration.

    Parameters
    ----------
    rng : numpy.random.Generator
        The only source of randomness.
    split : str
        ``'train'`` or ``'test'``: which catalogue objects and backgrounds may appear.
    n_objects : int, optional
        1–4; drawn uniformly when None.
    region_m : (hx, hy)
        Object centres lie in [−hx, hx] × [−hy, hy] around the table centre: inside the camera's view
        from the capture pose and the radar image's sharp region around the aperture.
    gap_m : float
        Least clearance between footprints.
    """
    n = int(rng.integers(1, 5)) if n_objects is None else int(n_objects)
    if not 1 <= n <= 4:
        raise ValueError(f"n_objects must be 1..4, not {n}")
    transparent = catalogue_split(split, transparent=True)
    opaque = catalogue_split(split, transparent=False)
    bgs = TRAIN_BACKGROUNDS if split == "train" else TEST_BACKGROUNDS
    bg = background or str(rng.choice(bgs))
    if bg not in BACKGROUNDS:
        raise ValueError(f"unknown background {bg!r}")
    light = lighting or str(rng.choice(list(LIGHTING)))
    if light not in LIGHTING:
        raise ValueError(f"unknown lighting {light!r}; known: {list(LIGHTING)}")
    specs = [transparent[int(rng.integers(len(transparent)))]]
    for _ in range(n - 1):
        pool = opaque if (opaque and rng.random() < distractor_prob) else transparent
        specs.append(pool[int(rng.integers(len(pool)))])
    specs.sort(key=lambda s: -s.footprint_radius_m)      # big ones first: easier packing
    placed: list[PlacedObject] = []
    for spec in specs:
        for _ in range(max_tries):
            r = spec.footprint_radius_m
            hx, hy = max(region_m[0] - r / 2, 0.0), max(region_m[1] - r / 2, 0.0)
            cand = PlacedObject(spec, (float(rng.uniform(-hx, hx)), float(rng.uniform(-hy, hy))),
                                float(rng.uniform(0, np.pi)))
            if not any(objects_overlap(cand, p, gap_m) for p in placed):
                placed.append(cand)
                break
        # an object that does not fit is left out (the scene keeps ≥ 1 transparent object)
    return TabletopScene(tuple(placed), bg, int(rng.integers(2**31)), light, float(rng.uniform(0, 2 * np.pi)))


def stretch_heights(scene: TabletopScene, rng: np.random.Generator, scale: tuple[float, float]) -> TabletopScene:
    """The same scene with every object's height times a factor drawn uniformly from ``scale``
    (clipped to :data:`HEIGHT_RANGE_M`); footprints, places, materials and lighting stay.

    It makes a set whose objects come at many more heights than the catalogue's (``fusegrasp dataset
    generate --height-scale``); training on one did not change the depth models (docs/depth-model.md,
    "Tried and not shipped")."""
    lo, hi = map(float, scale)
    if not 0 < lo <= hi:
        raise ValueError(f"height scale must be 0 < lo <= hi, not {lo}:{hi}")
    objs = tuple(replace(o, spec=with_height(o.spec, float(np.clip(o.spec.top_m * rng.uniform(lo, hi), *HEIGHT_RANGE_M))))
                 for o in scene.objects)
    return replace(scene, objects=objs)
