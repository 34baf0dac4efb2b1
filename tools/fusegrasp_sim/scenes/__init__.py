"""Transparent tabletop scenes: object catalogue, random placement, lighting scenes, backgrounds.

One :class:`~.placement.TabletopScene` drives both sensors: :mod:`fusegrasp_sim.rgbd` ray-casts it
for the camera and :meth:`~.placement.TabletopScene.to_radar_scene` turns it into the scan simulator's
:class:`fusegrasp_sim.sim.Scene` (the same geometry and materials). See docs/datasets.md.
"""
from .backgrounds import BACKGROUNDS, TEST_BACKGROUNDS, TRAIN_BACKGROUNDS, background_texture
from .catalogue import CATALOGUE, ObjectSpec, catalogue_split, get_entry, optical_properties, with_height
from .lighting import LIGHTING, Lighting
from .placement import HEIGHT_RANGE_M, PlacedObject, TabletopScene, random_scene, stretch_heights

__all__ = ["BACKGROUNDS", "TEST_BACKGROUNDS", "TRAIN_BACKGROUNDS", "background_texture", "CATALOGUE",
           "ObjectSpec", "catalogue_split", "get_entry", "optical_properties", "LIGHTING", "Lighting",
           "PlacedObject", "TabletopScene", "random_scene", "with_height", "stretch_heights", "HEIGHT_RANGE_M"]
