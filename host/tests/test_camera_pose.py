"""The camera's pose from the tool pose and the mount; the mount's configuration checks."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fusegrasp.config import ConfigError, default_config, validate
from fusegrasp.config.schema import CameraMountConfig
from fusegrasp.infer import camera_pose

DOWN = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])   # image x = world +x, y = world −y, looking down


def _wxyz(rot: Rotation) -> np.ndarray:
    return rot.as_quat()[[3, 0, 1, 2]]


def test_default_mount_with_the_tool_level_looks_straight_down_like_the_training_views():
    with pytest.warns(UserWarning, match=r"placeholder \(\[camera\] not measured\)"):
        R, p = camera_pose((0.02, -0.01, 0.6), (1, 0, 0, 0), default_config().camera)
    assert np.allclose(R, DOWN) and np.allclose(p, (0.02, -0.01, 0.6))


def test_the_mount_offset_turns_with_the_tool():
    mount = CameraMountConfig(position_m=(0.05, 0.0, 0.01), rpy_deg=(180.0, 0.0, 0.0))
    yaw = Rotation.from_euler("z", 90, degrees=True)
    R, p = camera_pose((0.0, 0.0, 0.6), _wxyz(yaw), mount)
    assert np.allclose(p, (0.0, 0.05, 0.61))                      # tool +x now points along world +y
    assert np.allclose(R, yaw.as_matrix() @ DOWN)
    assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    # a small tilt of the camera on its mount tilts its optical axis (R's third column) by the same angle
    tilted = CameraMountConfig(position_m=(0, 0, 0), rpy_deg=(175.0, 0.0, 0.0))
    R, _ = camera_pose((0, 0, 0.6), (1, 0, 0, 0), tilted)
    assert np.degrees(np.arccos(-R[2, 2])) == pytest.approx(5.0)


@pytest.mark.parametrize("pose, match", [
    (((0, 0), (1, 0, 0, 0)), "3 finite positions"),
    (((0, 0, np.nan), (1, 0, 0, 0)), "3 finite positions"),
    (((0, 0, 0.6), (2, 0, 0, 0)), "not a unit quaternion"),
])
def test_a_bad_tool_pose_is_refused(pose, match):
    with pytest.raises(ValueError, match=match):
        camera_pose(*pose, default_config().camera)


def test_a_mount_in_millimetres_or_not_finite_is_a_config_error():
    cfg = default_config()
    validate(cfg)
    with pytest.raises(ConfigError, match=r"camera.position_m.*0.3\] m .*\(metres, not mm\?\)"):
        validate(cfg.replace(camera={"position_m": (35.0, 0.0, 10.0)}))
    with pytest.raises(ConfigError, match="camera.rpy_deg.*must be finite"):
        validate(cfg.replace(camera={"rpy_deg": (float("inf"), 0.0, 0.0)}))
