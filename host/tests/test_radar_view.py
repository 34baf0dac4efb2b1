"""The depth network's radar inputs from a z-stack scan, in the camera's view (fusegrasp.infer.radar_view)."""
from __future__ import annotations

import numpy as np
import pytest

from fusegrasp.config import default_config, derive
from fusegrasp.infer import RADAR_PLANES_M, prepare_inputs, radar_inputs, radar_top_depth
from fusegrasp.infer.radar_view import plane_homography, to_camera_view
from fusegrasp.links.camera.intrinsics import scale_intrinsics
from fusegrasp.radar.aperture import Aperture
from fusegrasp.radar.imaging import image_from_aperture
from fusegrasp.radar.sar import point_target_data

DV = derive(default_config())
FREQS = DV.freqs_hz[::8]
DX = DV.dx_m
NX, NY = 41, 32
X = (np.arange(NX) - 20) * DX
Y = (np.arange(NY) - 16) * DX
Z0 = 0.30                                     # aperture 30 cm over the table: every plane (≤ 15 cm) lies below it
#: a camera 45 cm over the table looking straight down (x right, y down in the image = −y in the world)
R_WC = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])
CAM_POS = np.array([0.0, 0.0, 0.45])
K640 = np.array([[640.0, 0, 319.5], [0, 640.0, 239.5], [0, 0, 1]])       # a 640 × 480 frame's intrinsics


def _project(p, K):
    pc = R_WC.T @ (np.asarray(p, float) - CAM_POS)
    return K[0, 0] * pc[0] / pc[2] + K[0, 2], K[1, 1] * pc[1] / pc[2] + K[1, 2]


def test_homography_maps_pixels_back_onto_their_plane():
    K = scale_intrinsics(K640, (640, 480), (160, 120))
    assert np.allclose(K, [[160, 0, 79.5], [0, 160, 59.5], [0, 0, 1]])     # pixel centres: (c + 0.5)·s − 0.5
    for z in (0.0, 0.09):
        p = np.array([0.031, -0.017, z])
        u, v = _project(p, K)
        w = plane_homography(K, R_WC, CAM_POS, z) @ [u, v, 1.0]
        assert np.allclose(w[:2] / w[2], p[:2], atol=1e-9)


def test_to_camera_view_samples_the_grid_and_marks_what_it_does_not_cover():
    K = scale_intrinsics(K640, (640, 480), (160, 120))
    p = (0.008, -0.005, 0.0)                              # a blob on the table, 5 mm wide
    img = np.exp(-((X[None] - p[0]) ** 2 + (Y[:, None] - p[1]) ** 2) / (2 * 0.005 ** 2)).astype(np.complex64)
    view, valid = to_camera_view(img, X, Y, K, (160, 120), R_WC, CAM_POS)
    assert view.shape == (120, 160) and view.dtype == np.complex64
    r, c = np.unravel_index(np.argmax(np.abs(view)), view.shape)
    u, v = _project(p, K)
    assert abs(r - v) <= 0.5 and abs(c - u) <= 0.5          # the brightest pixel is where the camera sees it
    assert valid[60, 80] and not valid[0, 0]              # the 5 × 4 cm grid covers the centre, not the corner
    assert not np.abs(view[~valid]).any()
    with pytest.raises(ValueError, match="does not match its grid"):
        to_camera_view(img[:, :-1], X, Y, K, (160, 120), R_WC, CAM_POS)


def _stack_image(points, heights, pad=(128, 128)):
    d = point_target_data(X, Y, FREQS, [(x, y, Z0 - h) for x, y, h in points])
    ap = Aperture(d, X, Y, FREQS, Z0, np.ones((NY, NX), bool), np.zeros(3))
    return image_from_aperture(ap, pad_to=pad, heights_m=heights)


def test_radar_inputs_from_a_z_stack_put_a_top_where_the_camera_sees_it():
    """A point 9 cm above the table: the height input reads ≈ 9 cm at the pixel the camera sees it
    on, the 9 cm plane is the brightest there, and the inputs go through ``prepare_inputs``."""
    p = (0.040, -0.030, 0.09)                              # off-centre: the table plane's homography would put it 3–4 px off
    img = _stack_image([p], (0.0,) + RADAR_PLANES_M)
    fs = float(np.abs(img.stack).max())
    x = radar_inputs(img, K=K640, image_size=(640, 480), R_wc=R_WC, position_m=CAM_POS, full_scale=fs)
    assert set(x) == {"radar01", "radar_valid", "radar_height_m", "radar_planes01", "radar_top_depth_m"}
    u, v = _project(p, scale_intrinsics(K640, (640, 480), (160, 120)))
    r, c = int(round(v)), int(round(u))
    assert x["radar_valid"][r, c] and not x["radar_valid"][0, 0]
    assert abs(x["radar_height_m"][r, c] - 0.09) < 0.015
    assert int(np.argmax(x["radar_planes01"][:, r, c])) == RADAR_PLANES_M.index(0.09)
    # the 9 cm plane, resampled through its own plane, is brightest at that pixel
    rr, cc = np.unravel_index(np.argmax(x["radar_planes01"][RADAR_PLANES_M.index(0.09)]), (120, 160))
    assert abs(rr - v) <= 1 and abs(cc - u) <= 1
    assert x["radar_planes01"][:, ~x["radar_valid"]].max() == 0 and x["radar01"][~x["radar_valid"]].max() == 0
    # the table plane sees the point out of focus but there: brighter at its pixel than at the grid's edge
    assert x["radar01"][r, c] > x["radar01"][x["radar_valid"]].min()
    # its top's depth is the camera's 45 cm less the height read there
    assert abs(x["radar_top_depth_m"][r, c] - (0.45 - x["radar_height_m"][r, c])) < 1e-6
    assert not x["radar_top_depth_m"][x["radar_height_m"] == 0].any()
    net = prepare_inputs(np.zeros((240, 320, 3), np.uint8), np.full((240, 320), 0.45), **x)
    assert net["radar_planes"].shape == (len(RADAR_PLANES_M), 120, 160) and net["radar_height"][0, r, c] > 0.07
    assert net["radar_top_depth"][0, r, c] == pytest.approx(x["radar_top_depth_m"][r, c])


def test_radar_top_depth_is_the_camera_depth_of_the_top_for_a_tilted_camera():
    """A camera tilted 15° about x and 5° about y, 0.55 m up: for points at 4 and 12 cm above the
    table, the pixel they project to gets their camera-frame depth (to the pixel's quantisation)."""
    K = scale_intrinsics(K640, (640, 480), (160, 120))
    from scipy.spatial.transform import Rotation
    R = R_WC @ Rotation.from_euler("xy", [15.0, 5.0], degrees=True).as_matrix()
    C = np.array([0.02, -0.01, 0.55])
    for h in (0.04, 0.12):
        for p in ((0.03, 0.02, h), (-0.05, 0.04, h)):
            pc = R.T @ (np.asarray(p) - C)
            u, v = K[0, 0] * pc[0] / pc[2] + K[0, 2], K[1, 1] * pc[1] / pc[2] + K[1, 2]
            r, c = int(round(v)), int(round(u))
            top = np.zeros((120, 160), np.float32)
            top[r, c] = h
            d = radar_top_depth(top, K, R, C)
            # the ray through the pixel centre meets the plane z = h within a fraction of a pixel of p
            assert abs(d[r, c] - pc[2]) < 0.002
            assert np.count_nonzero(d) == 1
    with pytest.raises(ValueError, match="do not point down"):
        radar_top_depth(np.zeros((120, 160)), K, np.eye(3), C)


def test_radar_inputs_refuse_an_image_without_the_planes_the_networks_take():
    kw = dict(K=K640, image_size=(640, 480), R_wc=R_WC, position_m=CAM_POS, full_scale=1.0)
    with pytest.raises(ValueError, match="no z-stack"):
        radar_inputs(_stack_image([(0, 0, 0.05)], None), **kw)
    with pytest.raises(ValueError, match=r"z-stack is at \[0.0, 0.05, 0.1\] m"):
        radar_inputs(_stack_image([(0, 0, 0.05)], (0.0, 0.05, 0.1), pad=None), **kw)
    with pytest.raises(ValueError, match="3 × 3"):
        radar_inputs(_stack_image([(0, 0, 0.05)], (0.0,) + RADAR_PLANES_M, pad=None), **{**kw, "K": np.eye(2)})
    with pytest.raises(ValueError, match="no radar full scale: measure it with `fusegrasp calibrate --reflector-rcs"):
        radar_inputs(_stack_image([(0, 0, 0.05)], (0.0,) + RADAR_PLANES_M, pad=None), **{**kw, "full_scale": None})
