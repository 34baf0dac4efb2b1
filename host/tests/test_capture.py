"""An RGB-D capture made fit for the networks: colour formats, the 4:3 crop and resize with the
intrinsics, and the arm-pose checks around the frame."""
import cv2
import numpy as np
import pytest

from fusegrasp.config import default_config
from fusegrasp.infer.capture import capture_from_session, fit_to_network, to_rgb
from fusegrasp.session import TOPIC_COLOR, TOPIC_DEPTH, TOPIC_INTRINSICS, SessionWriter, open_session


def _project(K, p):
    u = K @ p
    return u[:2] / u[2]


@pytest.mark.parametrize("w, h", [(640, 480), (848, 480), (1280, 720)])
def test_a_point_lands_on_the_same_pixel_after_crop_and_resize(w, h):
    K = np.array([[600.0, 0, w / 2 - 3], [0, 600.0, h / 2 + 2], [0, 0, 1]])
    p = np.array([0.05, -0.03, 0.5])
    u, v = _project(K, p)
    rgb = np.zeros((h, w, 3), np.uint8)
    depth = np.zeros((h, w), np.float32)
    cv2.circle(rgb, (int(round(u)), int(round(v))), 6, (255, 255, 255), -1)
    depth[int(round(v)) - 6:int(round(v)) + 7, int(round(u)) - 6:int(round(u)) + 7] = 0.5
    rgb2, d2, K2 = fit_to_network(rgb, depth, K)
    assert rgb2.shape == (240, 320, 3) and d2.shape == (240, 320) and d2.dtype == np.float32
    u2, v2 = _project(K2, p)
    yy, xx = np.nonzero(rgb2[..., 0] > 128)
    assert abs(xx.mean() - u2) < 0.6 and abs(yy.mean() - v2) < 0.6
    # depth is resampled by nearest neighbour: only values that were there (no averaged edges)
    assert set(np.unique(d2)) <= {0.0, 0.5}
    # the field of view kept is 4:3 about the centre: 848 × 480 keeps 640 × 480 of it
    assert K2[0, 0] == pytest.approx(600.0 * 320 / min(w, h * 4 // 3))


def test_colour_formats():
    bgr = np.zeros((2, 2, 3), np.uint8)
    bgr[..., 0] = 200                                   # blue
    assert to_rgb(bgr, b"BGR8")[0, 0].tolist() == [0, 0, 200]
    yuyv = cv2.cvtColor(np.full((2, 4, 3), 128, np.uint8), cv2.COLOR_RGB2YUV_YUYV) if hasattr(
        cv2, "COLOR_RGB2YUV_YUYV") else np.full((2, 4, 2), 128, np.uint8)
    assert to_rgb(yuyv, b"YUYV").shape == (2, 4, 3)
    with pytest.raises(ValueError, match="not RGB8, BGR8 or YUYV"):
        to_rgb(bgr, b"Z16 ")


def _capture(path, poses, *, depth_t=50.0):
    cfg = default_config().replace(camera={"position_m": (0.02, 0.0, 0.0)})
    with SessionWriter(path, config=cfg) as w:
        w.write_json(TOPIC_INTRINSICS, {"depth": {"width": 8, "height": 6, "fx": 6.0, "fy": 6.0, "ppx": 4.0,
                                                  "ppy": 3.0}})
        w.write_image(TOPIC_COLOR, np.zeros((6, 8, 3), np.uint8), b"RGB8", 3, 50.0, 50.0)
        w.write_image(TOPIC_DEPTH, np.full((6, 8), 600, np.uint16), b"Z16 ", 3, depth_t, depth_t)
        for i, (t, xyz) in enumerate(poses):
            w.write_pose(i, t, t, xyz)
    return open_session(path)


def test_the_arm_must_be_still_and_recorded_at_the_frame(tmp_path):
    still = [(t, (0.0, 0.0, 0.6)) for t in np.arange(49.8, 50.2, 0.001)]
    c = capture_from_session(_capture(tmp_path / "ok.mcap", still))
    assert np.allclose(c.position_m, (0.02, 0.0, 0.6)) and np.allclose(c.depth_m, 0.6)
    moving = [(t, (0.1 * (t - 50.0), 0.0, 0.6)) for t in np.arange(49.8, 50.2, 0.001)]
    with pytest.raises(ValueError, match=r"the arm moved (19.9|20.0) mm within ±100 ms of colour frame 3"):
        capture_from_session(_capture(tmp_path / "moving.mcap", moving))
    with pytest.raises(ValueError, match=r"depth frame nearest colour frame 3 is 200 ms away"):
        capture_from_session(_capture(tmp_path / "late_depth.mcap", still, depth_t=50.2))
    with pytest.raises(ValueError, match=r"no colour frame 5 \(the session has 1\)"):
        capture_from_session(_capture(tmp_path / "idx.mcap", still), index=5)
