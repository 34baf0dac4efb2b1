"""The parallel-jaw gripper the grasp labels and the grasp planner assume (a Franka-Hand-like hand).

The stroke (0–80 mm) is the Franka Hand's (docs/references.md); the pads' size, the finger depth and the
margins are this project's choices [U]. The labels (``fusegrasp_sim.dataset.grasps``) and the host
(:mod:`fusegrasp.grasp.pose`) read the same numbers, so a network's rectangles, the labels' and the
executed grasp agree on the jaw size.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

__all__ = ["GripperGeometry", "GRIPPER"]


@dataclass(frozen=True)
class GripperGeometry:
    #: largest opening between the pads (m)
    max_opening_m: float = 0.080
    #: pad size across the closing direction (m): the grasp rectangle's width
    pad_width_m: float = 0.020
    #: finger thickness along the closing direction (m)
    pad_thickness_m: float = 0.008
    #: how far below the surface under the pads the fingertips reach (m); the pads' centre (the TCP) lies
    #: half of it below the surface
    finger_depth_m: float = 0.010
    #: opening beyond the object's width for a grasp across the body (2R + 10 mm)
    body_margin_m: float = 0.010
    #: least gap between a pad and the wall on each side of a rim pinch (m)
    rim_gap_m: float = 0.005
    #: least height of the fingertips above the table (m)
    table_clearance_m: float = 0.003
    #: least gap between a finger and a neighbouring object (m)
    neighbour_gap_m: float = 0.002
    #: the pre-grasp pose lies this far above the grasp, the lift pose this far above it (m)
    approach_m: float = 0.10
    lift_m: float = 0.10

    @property
    def tcp_depth_m(self) -> float:
        """The TCP (pads' centre) below the surface under the pads."""
        return self.finger_depth_m / 2

    def to_dict(self) -> dict:
        return asdict(self)


GRIPPER = GripperGeometry()
