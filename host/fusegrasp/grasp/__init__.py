"""Grasp detection on the host: the grasp network's maps → rectangles (GR-ConvNet's semantics,
docs/design.md §6), the rectangle and 3-D metrics, and rectangles → checked gripper poses in the arm's
base frame (docs/grasp.md)."""
from .decode import GraspCandidate, decode_maps, pad_width_px
from .gripper import GRIPPER, GripperGeometry
from .metrics import grasp_3d_correct, object_grasps
from .model import (DEPTH_SCALE_M, GRASP_MANIFEST_FORMAT, GraspModel, check_depth_m, grasp_inputs, load_grasp_model,
                    read_grasp_manifest)
from .pose import Grasp, height_map, pad_heights, pad_strips, plan_grasp
from .rect import angle_diff, as_rect, rect_corners, rect_correct, rect_iou, rect_match, wrap_angle

__all__ = ["GraspCandidate", "decode_maps", "pad_width_px", "GRIPPER", "GripperGeometry", "grasp_3d_correct",
           "object_grasps", "DEPTH_SCALE_M", "GRASP_MANIFEST_FORMAT", "GraspModel", "check_depth_m", "grasp_inputs",
           "load_grasp_model", "read_grasp_manifest", "Grasp", "height_map", "pad_heights", "pad_strips", "plan_grasp",
           "angle_diff", "as_rect", "rect_corners", "rect_correct", "rect_iou", "rect_match", "wrap_angle"]
