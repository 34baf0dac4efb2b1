"""RGB-D views of the tabletop scenes: camera model, analytic ray caster, renderer (refraction,
Fresnel, tint, lighting, sensor noise) and the D435-like raw depth model. See docs/datasets.md."""
from .camera import (D435_BASELINE_M, D435_COLOR_640, CameraPose, Intrinsics, capture_pose, pixel_rays, project,
                     table_homography)
from .depth_sensor import TRANSPARENT_MODEL, artifact_statistics, raw_depth
from .render import SensorModel, ViewRender, expose, render_view

__all__ = ["D435_BASELINE_M", "D435_COLOR_640", "CameraPose", "Intrinsics", "capture_pose", "pixel_rays", "project",
           "table_homography", "TRANSPARENT_MODEL", "artifact_statistics", "raw_depth", "SensorModel", "ViewRender",
           "expose", "render_view"]
