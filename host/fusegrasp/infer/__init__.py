"""Depth-model inference on the host: pure-NumPy preprocessing shared with training, the radar inputs
in the camera's view from a z-stack scan (the camera's pose from the arm's and the mount's), and an onnxruntime loader that checks the model's manifest
first (no torch here)."""
from .camera_pose import camera_pose, mount_rotation
from .preprocess import (IMAGE_SIZE, RADAR_DB_RANGE, RADAR_PLANES_M, RADAR_SIZE, prepare_inputs, radar_db_from_complex,
                         radar_db_from_png, radar_height_input, radar_planes_input, radar_top_depth, stack_inputs,
                         view_camera, view_inputs)
from .radar_view import TOP_FLOOR_DB, radar_inputs
from .runtime import MANIFEST_FORMAT, DepthModel, ModelError, load_depth_model, read_manifest, sha256_file

__all__ = ["IMAGE_SIZE", "RADAR_SIZE", "RADAR_DB_RANGE", "RADAR_PLANES_M", "prepare_inputs", "radar_db_from_complex",
           "radar_db_from_png", "radar_height_input", "radar_planes_input", "radar_top_depth", "stack_inputs",
           "view_camera", "view_inputs", "MANIFEST_FORMAT", "DepthModel", "ModelError", "load_depth_model",
           "read_manifest", "sha256_file", "TOP_FLOOR_DB", "radar_inputs",
           "camera_pose", "mount_rotation"]
