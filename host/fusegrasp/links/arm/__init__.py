"""The arm over CAN: python-can ``Bus`` + the project DBC (docs/can-arm.md), and a simulated arm.

    from fusegrasp.links.arm import open_arm
    with open_arm("virtual", channel="fusegrasp-arm", config=cfg) as arm:   # or "socketcan", "can0"
        arm.move_to((0.0, 0.0, 0.4))           # checked against cfg.workspace before anything is sent
        arm.move_to((0.0, 0.0, 0.3), (0.966, 0.0, 0.0, 0.259))     # with the tool yawed 30° (w, x, y, z)
        arm.wait_gripper(arm.grasp(0.02, force_n=20.0))          # checked against cfg.gripper
        poses = arm.read_poses(100)

Interfaces are python-can's (``socketcan``, ``virtual``, ``udp_multicast``, ``pcan``, …) and this package's
``tcp_hub`` (:mod:`.tcphub`: a bus the processes of one host share on loopback); python-can's
own interface table imports the backend lazily, so a missing driver only fails when it is used.
"""
from .codec import DBC_PATH, PoseSample, bus_load, load_dbc, print_bus_load
from .link import (HOME_QUAT, ArmLink, WorkspaceError, check_grip, check_raster, check_target, open_arm, raster_waypoints,
                   tilt_yaw_deg)
from .sim import SimArm
from .sim_gripper import SimGripper

__all__ = ["DBC_PATH", "PoseSample", "bus_load", "load_dbc", "print_bus_load", "HOME_QUAT", "ArmLink", "WorkspaceError",
           "check_grip", "check_raster", "check_target", "open_arm", "raster_waypoints", "tilt_yaw_deg", "SimArm",
           "SimGripper"]
