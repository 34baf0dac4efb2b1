"""Radar images of the tabletop scenes for the dataset: the full path (scan simulator + host
imaging pipeline, the reference), the fast path (height-dependent point-spread functions applied to
a reflectivity map, plus noise) and the resampling into the camera's view (homography from the known
poses, validity mask, 160 × 120). See docs/datasets.md."""
from .fast import PSFBank, fast_radar_image, make_psf_bank, reflectivity_points
from .full import full_radar_image, image_scan
from .view import RADAR_VIEW_SIZE, radar_png, to_camera_view

__all__ = ["PSFBank", "fast_radar_image", "make_psf_bank", "reflectivity_points", "full_radar_image", "image_scan",
           "RADAR_VIEW_SIZE", "radar_png", "to_camera_view"]
