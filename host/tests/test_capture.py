"""An RGB-D capture made fit for the networks: the 4:3 crop and resize with the intrinsics, depth
projected from a separate depth camera into the network's grid, colour formats, and the checks on
the intrinsics, frame pairing and the arm around the frame."""
import cv2
import numpy as np
import pytest

from fusegrasp.config import default_config
from fusegrasp.infer.capture import capture_from_session, fit_colour, to_rgb
from fusegrasp.session import TOPIC_COLOR, TOPIC_DEPTH, TOPIC_INTRINSICS, SessionWriter, open_session


def _project(K, p):
    u = K @ p
    return u[:2] / u[2]


@pytest.mark.parametrize("w, h", [(640, 480), (848, 480), (1280, 720)])
def test_a_point_lands_on_its_projected_pixel_after_crop_and_resize(w, h):
    K = np.array([[600.0, 0, w / 2 - 3.3], [0, 600.0, h / 2 + 2.7], [0, 0, 1]])
    p = np.array([0.05, -0.03, 0.5])
    u, v = _project(K, p)
    # a disc of 6 px radius about the sub-pixel point, drawn 16× supersampled
    yy, xx = np.mgrid[0:h, 0:w]
    inside = np.zeros((h, w))
    for dy in (np.arange(4) + 0.5) / 4 - 0.5:
        for dx in (np.arange(4) + 0.5) / 4 - 0.5:
            inside += ((xx + dx - u) ** 2 + (yy + dy - v) ** 2 <= 36) / 16
    rgb = np.repeat((inside * 255).round().astype(np.uint8)[..., None], 3, axis=2)
    rgb2, K2 = fit_colour(rgb, K)
    assert rgb2.shape == (240, 320, 3)
    u2, v2 = _project(K2, p)
    wgt = rgb2[..., 0].astype(float)
    cy, cx = (np.mgrid[0:240, 0:320] * wgt).reshape(2, -1).sum(1) / wgt.sum()
    assert abs(cx - u2) < 0.1 and abs(cy - v2) < 0.1
    # the field of view kept is 4:3 about the centre: 848 × 480 keeps 640 × 480 of it
    assert K2[0, 0] == pytest.approx(600.0 * 320 / min(w, h * 4 // 3))


# a D435-like pair: depth 848 × 480 (fx 425), colour 848 × 480 (fx 613), 15 mm apart
DEPTH_K = np.array([[425.0, 0, 423.5], [0, 425.0, 239.5], [0, 0, 1]])
COLOUR_K = np.array([[613.0, 0, 421.0], [0, 613.0, 241.0], [0, 0, 1]])
T_DC = np.array([-0.015, 0.0, 0.0])          # depth → colour: p_c = p_d + T
BOX = (-0.03, 0.01, -0.02, 0.02, 0.5)        # x0, x1, y0, y1 (m, colour camera frame) and its top's depth


def _depth_image():
    """The depth camera's Z16 image of a plane at 0.6 m with a box top at 0.5 m (in the colour frame)."""
    v, u = np.mgrid[0:480, 0:848].astype(float)
    ray = np.stack([(u - DEPTH_K[0, 2]) / DEPTH_K[0, 0], (v - DEPTH_K[1, 2]) / DEPTH_K[1, 1], np.ones_like(u)], -1)
    z = np.full(u.shape, 0.6)
    p_c = ray * 0.5 + T_DC                      # where each ray meets z_c = 0.5 (T has no z)
    x0, x1, y0, y1, ztop = BOX
    on_box = (p_c[..., 0] >= x0) & (p_c[..., 0] <= x1) & (p_c[..., 1] >= y0) & (p_c[..., 1] <= y1)
    z[on_box] = ztop
    return np.round(z * 1000).astype(np.uint16)


def _intr(K, w, h):
    return {"width": w, "height": h, "fx": K[0, 0], "fy": K[1, 1], "ppx": K[0, 2], "ppy": K[1, 2]}


def _capture(path, poses=None, *, intr=None, depth=None, colour=None, depth_t=50.0, fmt=b"RGB8"):
    cfg = default_config().replace(camera={"position_m": (0.02, 0.0, 0.0)})
    poses = poses if poses is not None else [(t, (0.0, 0.0, 0.6), (1, 0, 0, 0)) for t in np.arange(49.8, 50.2, 0.001)]
    intr = intr if intr is not None else {"depth": _intr(DEPTH_K, 848, 480), "color": _intr(COLOUR_K, 848, 480),
                                          "depth_scale": 0.001, "depth_to_color": {
                                              "rotation": [1, 0, 0, 0, 1, 0, 0, 0, 1], "translation": list(T_DC)}}
    with SessionWriter(path, config=cfg) as w:
        w.write_json(TOPIC_INTRINSICS, intr)
        w.write_image(TOPIC_COLOR, colour if colour is not None else np.zeros((480, 848, 3), np.uint8), fmt, 3, 50.0, 50.0)
        w.write_image(TOPIC_DEPTH, depth if depth is not None else _depth_image(), b"Z16 ", 3, depth_t, depth_t)
        for i, (t, xyz, q) in enumerate(poses):
            w.write_pose(i, t, t, xyz, q)
    return open_session(path)


def test_depth_from_a_separate_camera_lands_in_the_colour_grid_without_holes(tmp_path):
    c = capture_from_session(_capture(tmp_path / "ok.mcap"))
    assert np.allclose(c.position_m, (0.02, 0.0, 0.6))
    d = c.depth_m
    assert d.shape == (240, 320) and d.dtype == np.float32
    # projected into the 320 × 240 grid directly: no holes inside the colour view the depth camera covers
    assert np.mean(d[20:-20, 20:-20] == 0) < 0.005
    assert np.all(np.isclose(d[d > 0], 0.5) | np.isclose(d[d > 0], 0.6))
    # the box top sits where the colour camera sees it (its corners projected with the capture's K)
    x0, x1, y0, y1, z = BOX
    (u0, v0), (u1, v1) = _project(c.K, np.array([x0, y0, z])), _project(c.K, np.array([x1, y1, z]))
    vv, uu = np.nonzero(np.isclose(d, 0.5))
    assert abs(uu.mean() - (u0 + u1) / 2) < 0.5 and abs(vv.mean() - (v0 + v1) / 2) < 0.5
    # without the 15 mm baseline the box would land ≈ 9 px off at 0.5 m: the extrinsics are applied
    assert abs(c.K[0, 0] * 0.015 / 0.5) > 8


def test_colour_formats():
    bgr = np.zeros((2, 2, 3), np.uint8)
    bgr[..., 0] = 200                                   # blue
    assert to_rgb(bgr, b"BGR8")[0, 0].tolist() == [0, 0, 200]
    red = np.zeros((2, 4, 3), np.uint8)
    red[..., 0] = 255
    yuv = cv2.cvtColor(cv2.cvtColor(red, cv2.COLOR_RGB2BGR), cv2.COLOR_BGR2YUV)
    yuyv = np.stack([yuv[..., 0], np.where(np.arange(4) % 2 == 0, yuv[..., 1], yuv[..., 2])], axis=-1)
    back = to_rgb(yuyv, b"YUYV")
    assert back.shape == (2, 4, 3) and back[..., 0].min() > 200 and back[..., 1:].max() < 60
    with pytest.raises(ValueError, match="not RGB8, BGR8 or YUYV"):
        to_rgb(bgr, b"Z16 ")


def test_the_arm_must_be_still_and_recorded_at_the_frame(tmp_path):
    moving = [(t, (0.1 * (t - 50.0), 0.0, 0.6), (1, 0, 0, 0)) for t in np.arange(49.8, 50.2, 0.001)]
    with pytest.raises(ValueError, match=r"the arm moved (19.9|20.0) mm and turned 0.00° within ±100 ms of colour frame 3"):
        capture_from_session(_capture(tmp_path / "moving.mcap", moving))
    a = np.radians(5.0 * (np.arange(49.8, 50.2, 0.001) - 50.0))        # the wrist turning 5°/s in place
    turning = [(t, (0.0, 0.0, 0.6), (np.cos(x / 2), 0, 0, np.sin(x / 2))) for t, x in zip(np.arange(49.8, 50.2, 0.001), a)]
    with pytest.raises(ValueError, match=r"moved 0.0 mm and turned 0.50° within ±100 ms"):
        capture_from_session(_capture(tmp_path / "turning.mcap", turning))
    with pytest.raises(ValueError, match=r"depth frame nearest colour frame 3 is 200 ms away"):
        capture_from_session(_capture(tmp_path / "late_depth.mcap", depth_t=50.2))
    with pytest.raises(ValueError, match=r"no colour frame 5 \(the session has 1\)"):
        capture_from_session(_capture(tmp_path / "idx.mcap"), index=5)
    with pytest.raises(ValueError, match=r"needs the arm's poses around the frame"):
        capture_from_session(_capture(tmp_path / "few.mcap", [(50.0, (0, 0, 0.6), (1, 0, 0, 0))]))


def test_intrinsics_that_cannot_register_the_frames_are_refused(tmp_path):
    full = {"depth": _intr(DEPTH_K, 848, 480), "color": _intr(COLOUR_K, 848, 480), "depth_scale": 0.001}
    with pytest.raises(ValueError, match="colour camera but no 'depth_to_color' extrinsics"):
        capture_from_session(_capture(tmp_path / "a.mcap", intr=full))
    with pytest.raises(ValueError, match=r"has no 'depth' camera \(keys: \['color'\]\)"):
        capture_from_session(_capture(tmp_path / "b.mcap", intr={"color": full["color"]}))
    with pytest.raises(ValueError, match="depth frames are 848 × 480, the intrinsics' depth camera 640 × 480"):
        capture_from_session(_capture(tmp_path / "c.mcap", intr={**full, "depth": _intr(DEPTH_K, 640, 480),
                                                                 "depth_to_color": {"rotation": [1, 0, 0, 0, 1, 0, 0, 0, 1],
                                                                                    "translation": [0, 0, 0]}}))
    with pytest.raises(ValueError, match="is malformed"):
        capture_from_session(_capture(tmp_path / "d.mcap", intr={"depth": {"width": 848}}))
    with pytest.raises(ValueError, match=r"colour frame 3 \(b'YUYV'"):
        capture_from_session(_capture(tmp_path / "e.mcap", colour=np.zeros((480, 848, 2), np.uint8)[:, :3],
                                      fmt=b"YUYV"))


def test_aligning_into_the_full_colour_frame_leaves_no_holes():
    """rs.align-shaped alignment at the colour camera's own 848 × 480 (fx 613 over the depth's 425): each
    depth pixel fills its footprint, so the colour pixels between landings are not left empty."""
    from fusegrasp.links.camera import align_depth, intrinsics_from_dict

    intr = intrinsics_from_dict({"depth": _intr(DEPTH_K, 848, 480), "color": _intr(COLOUR_K, 848, 480),
                                 "depth_scale": 0.001, "depth_to_color": {"rotation": [1, 0, 0, 0, 1, 0, 0, 0, 1],
                                                                          "translation": list(T_DC)}})
    d = align_depth(_depth_image(), intr, (480, 848))
    # the depth camera's narrower view covers the colour frame's centre 560 × 330 or so
    inner = d[80:-80, 150:-150]
    assert np.mean(inner == 0) < 0.002
    vv, uu = np.nonzero(d == 500)
    x0, x1, y0, y1, z = BOX
    (u0, v0), (u1, v1) = _project(COLOUR_K, np.array([x0, y0, z])), _project(COLOUR_K, np.array([x1, y1, z]))
    # (to within half a depth pixel, 0.7 colour pixels here: which depth pixels the box covers)
    assert abs(uu.mean() - (u0 + u1) / 2) < 1.0 and abs(vv.mean() - (v0 + v1) / 2) < 1.0


def test_a_long_recording_is_read_a_frame_at_a_time(tmp_path):
    """Camera frames stay on disk until asked for: a 60-frame recording of noise (which does not
    compress) opens, and is read through, holding a frame or two in memory, not the recording; a capture
    picks its pair by the frames' headers. A crashed recording's frames read the same way, up to its tail."""
    import shutil
    import tracemalloc

    rng = np.random.default_rng(0)
    path, n = tmp_path / "long.mcap", 60
    cfg = default_config().replace(camera={"position_m": (0.02, 0.0, 0.0)})
    intr = {"depth": _intr(DEPTH_K, 848, 480), "color": _intr(COLOUR_K, 848, 480), "depth_scale": 0.001,
            "depth_to_color": {"rotation": [1, 0, 0, 0, 1, 0, 0, 0, 1], "translation": list(T_DC)}}
    frame_bytes = 480 * 848 * 3
    with SessionWriter(path, config=cfg) as w:
        w.write_json(TOPIC_INTRINSICS, intr)
        for i in range(n):
            t = 49.0 + i / 30
            w.write_image(TOPIC_COLOR, rng.integers(0, 256, (480, 848, 3), np.uint8), b"RGB8", i, t, t)
            w.write_image(TOPIC_DEPTH, _depth_image() + i, b"Z16 ", i, t + 0.002, t)   # frame i: plane 0.6 m + i mm
        for i, t in enumerate(np.arange(48.9, 51.1, 0.001)):
            w.write_pose(i, t, t, (0.0, 0.0, 0.6))
    assert path.stat().st_size > n * frame_bytes
    tracemalloc.start()
    try:
        s = open_session(path)
        peak_open = tracemalloc.get_traced_memory()[1]
        tracemalloc.reset_peak()
        seen = [f[0] for f in s.images(TOPIC_COLOR)]         # every frame, one at a time
        peak_all = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert seen == list(range(n))
    for what, peak in (("opening", peak_open), ("reading every frame", peak_all)):
        assert peak < 8 * frame_bytes, f"{what} held {peak / 1e6:.0f} MB of a {path.stat().st_size / 1e6:.0f} MB recording"
    c = capture_from_session(s, index=30)
    assert c.frame_number == 30
    assert np.median(c.depth_m[c.depth_m > 0]) == pytest.approx(0.630, abs=0.002)   # depth frame 30, not another
    assert [h[0] for h in s.image_headers(TOPIC_DEPTH)] == list(range(n))
    assert s.image(TOPIC_DEPTH, -1)[0] == n - 1 and int(s.image(TOPIC_DEPTH, 7)[4][0, 0]) == 607
    crashed = tmp_path / "crashed.mcap"
    shutil.copy(path, crashed)
    with open(crashed, "r+b") as fh:
        fh.truncate(path.stat().st_size // 2)
    sc = open_session(crashed)
    kept = len(sc.image_headers(TOPIC_DEPTH))
    assert sc.truncated and 10 < kept < n
    assert [f[0] for f in sc.images(TOPIC_DEPTH)] == list(range(kept))
    assert int(sc.image(TOPIC_DEPTH, kept - 1)[4][0, 0]) == 600 + kept - 1


def test_a_capture_far_from_the_training_views_pose_is_flagged():
    from scipy.spatial.transform import Rotation

    from fusegrasp.infer.capture import Capture
    from fusegrasp.infer.complete import pose_warning

    down = np.diag([1.0, -1.0, -1.0])

    def cap(R, z):
        return Capture(np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320), np.float32), np.eye(3), R,
                       np.array([0.01, -0.02, z]), 0.0, 0)

    assert pose_warning(cap(down, 0.6)) is None
    assert pose_warning(cap(down @ Rotation.from_euler("x", 4, degrees=True).as_matrix(), 0.63)) is None
    low = pose_warning(cap(down, 0.45))
    assert low and "0.45 m over the table, tilted 0°" in low
    tilted = pose_warning(cap(down @ Rotation.from_euler("y", 10, degrees=True).as_matrix(), 0.6))
    assert tilted and "tilted 10°" in tilted
