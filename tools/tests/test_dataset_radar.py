"""Fast radar path against the full simulation (small scan), and the camera-view resampling."""
from dataclasses import replace

import numpy as np
import pytest

from fusegrasp.config import default_config
from fusegrasp_sim.radar_image import fast_radar_image, image_scan, make_psf_bank, to_camera_view
from fusegrasp_sim.rgbd import D435_COLOR_640, capture_pose, project
from fusegrasp_sim.sim import PointTarget, Scene


MAG_MAX, CPLX_MAX = 0.25, 0.3


@pytest.fixture(scope="module")
def small():
    cfg = default_config()
    cfg = replace(cfg, scan=replace(cfg.scan, nx=61, passes=4))
    bank = make_psf_bank(cfg, [0.0, 0.05], np.random.default_rng(0), half=48, workers=1)
    return cfg, bank


def _errors(full, fast):
    a, b = np.abs(full), np.abs(fast)
    roi = a > 0.1 * a.max()
    return (np.linalg.norm((b - a)[roi]) / np.linalg.norm(a[roi]),
            np.linalg.norm((fast - full)[roi]) / np.linalg.norm(full[roi]))


@pytest.mark.parametrize("h", [0.0, 0.05])
def test_fast_path_matches_full_simulation_for_a_point(small, h):
    cfg, bank = small
    dx = bank.x_m[1] - bank.x_m[0]
    p = np.array([bank.ref_xy_m[0] + 16 * dx, bank.ref_xy_m[1] - 8 * dx, h])   # off centre, on a grid node
    full, _ = image_scan(cfg, Scene(points=(PointTarget(tuple(p), 0.01),), table=None), np.random.default_rng(1),
                         noise=False, workers=1)
    fast = fast_radar_image(p[None], np.array([0.01 + 0j]), bank, None, noise=False)
    a, b = np.abs(full.image), np.abs(fast)
    roi = a > 0.1 * a.max()
    err = np.linalg.norm((b - a)[roi]) / np.linalg.norm(a[roi])
    assert err < 0.25, err
    ec = np.linalg.norm((fast - full.image)[roi]) / np.linalg.norm(full.image[roi])   # phase too (off-centre carrier)
    assert ec < 0.3, ec
    assert abs(20 * np.log10(b.max() / a.max())) < 1.5
    assert np.unravel_index(a.argmax(), a.shape) == pytest.approx(np.unravel_index(b.argmax(), b.shape), abs=2)


@pytest.fixture(scope="module")
def focused(small):
    cfg, _ = small
    return make_psf_bank(cfg, [0.0, 0.05, 0.08], np.random.default_rng(0), half=48, workers=1, focus_m=0.05)


@pytest.mark.parametrize("h", [0.0, 0.05, 0.08])
def test_fast_path_at_a_plane_above_the_table_matches_the_full_z_stack(small, focused, h):
    """One plane (5 cm up) of an RMA z-stack: a point below, on and above that plane."""
    cfg, _ = small
    bank = focused
    assert bank.focus_m == 0.05 and np.allclose(bank.heights_m, [-0.05, 0.0, 0.03])
    p = np.array([bank.ref_xy_m[0] + 12 * (bank.x_m[1] - bank.x_m[0]), bank.ref_xy_m[1] - 0.02, h])
    full, _ = image_scan(cfg, Scene(points=(PointTarget(tuple(p), 0.01),), table=None), np.random.default_rng(1),
                         noise=False, workers=1, heights_m=[0.05])
    fast = fast_radar_image(p[None], np.array([0.01 + 0j]), bank, None, noise=False)
    em, ec = _errors(full.image, fast)
    assert em < MAG_MAX and ec < CPLX_MAX, (em, ec)
    assert abs(20 * np.log10(np.abs(fast).max() / np.abs(full.image).max())) < 1.5
    # and the table-plane bank is not a stand-in for it: the image differs from the focused one
    if h != 0.05:
        table_plane = fast_radar_image(p[None], np.array([0.01 + 0j]), small[1], None, noise=False)
        assert _errors(full.image, table_plane)[0] > 2 * em


def test_camera_view_puts_a_table_point_on_its_pixel_and_marks_validity(small):
    _, bank = small
    iy, ix = 200, 300
    yy, xx = np.mgrid[0:len(bank.y_m), 0:len(bank.x_m)]
    img = np.exp(-((yy - iy) ** 2 + (xx - ix) ** 2) / (2 * 6.0 ** 2)).astype(complex)     # a 7 mm blob
    intr = D435_COLOR_640.scaled(160, 120)
    pose = capture_pose(rng=np.random.default_rng(3), xy_jitter_m=0.02, tilt_jitter_rad=0.03)
    view, valid = to_camera_view(img, bank.x_m, bank.y_m, intr, pose)
    assert view.shape == (120, 160) and valid.shape == (120, 160)
    (u, v), _ = project(np.array([bank.x_m[ix], bank.y_m[iy], 0.0]), intr, pose)
    r, c = np.unravel_index(np.abs(view).argmax(), view.shape)
    assert abs(r - v) <= 1 and abs(c - u) <= 1
    assert valid.mean() > 0.8 and not valid.all()    # the view's edge lies outside the 62 cm radar field


def test_camera_view_of_a_raised_plane_puts_its_point_where_the_camera_sees_it(small):
    _, bank = small
    iy, ix, f = 260, 330, 0.10
    yy, xx = np.mgrid[0:len(bank.y_m), 0:len(bank.x_m)]
    img = np.exp(-((yy - iy) ** 2 + (xx - ix) ** 2) / (2 * 6.0 ** 2)).astype(complex)
    intr = D435_COLOR_640.scaled(160, 120)
    pose = capture_pose(rng=np.random.default_rng(3), xy_jitter_m=0.02, tilt_jitter_rad=0.03)
    p = np.array([bank.x_m[ix], bank.y_m[iy], f])
    (u, v), _ = project(p, intr, pose)
    (u0, v0), _ = project(p * [1, 1, 0], intr, pose)
    assert np.hypot(u - u0, v - v0) > 3                  # the parallax the plane's homography must apply
    view, _ = to_camera_view(img, bank.x_m, bank.y_m, intr, pose, z_plane_m=f)
    r, c = np.unravel_index(np.abs(view).argmax(), view.shape)
    assert abs(r - v) <= 1 and abs(c - u) <= 1


def test_lateral_bank_fits_a_raised_point_far_off_centre(small):
    """A point 5 cm up, 10, 7 cm off centre (between lateral nodes): the lateral bank fits it, the
    centre-only bank (one PSF per height) does not."""
    cfg, bank = small
    p = np.array([0.10, 0.07, 0.05])
    full, _ = image_scan(cfg, Scene(points=(PointTarget(tuple(p), 0.01),), table=None), np.random.default_rng(1),
                         noise=False, workers=1)
    em, ec = _errors(full.image, fast_radar_image(p[None], np.array([0.01 + 0j]), bank, None, noise=False))
    centre = make_psf_bank(cfg, [0.0, 0.05], np.random.default_rng(0), half=48, workers=1, node_step_m=None)
    em0, ec0 = _errors(full.image, fast_radar_image(p[None], np.array([0.01 + 0j]), centre, None, noise=False))
    assert em < MAG_MAX and ec < CPLX_MAX, (em, ec)
    assert ec0 > 2 * ec, (ec0, ec)


def test_fast_path_models_the_table_under_and_beside_an_object(small, tmp_path):
    """A metal can 5 cm tall standing on the table near the centre, imaged with the table and its
    empty-table background subtracted (the full path the dataset uses): the fast path with the table
    terms (wall-table corner, shadow residue) fits it; without them it misses most of the image."""
    from fusegrasp_sim.radar_image import reflectivity_points
    from fusegrasp_sim.sim import Cylinder

    cfg, bank = small
    bg = tmp_path / "background.mcap"
    image_scan(cfg, Scene(), np.random.default_rng(8), workdir=tmp_path, name="background", noise=False, workers=1)
    sc = Scene(objects=(Cylinder((0.02, 0.01), 0.03, 0.05, "metal"),))
    full, _ = image_scan(cfg, sc, np.random.default_rng(1), background_path=bg, noise=False, workers=1,
                         workdir=tmp_path, name="can")
    pos, amp, lobes = reflectivity_points(sc, cfg)
    with_table = fast_radar_image(pos, amp, bank, None, noise=False, lobes=lobes)
    pos, amp, lobes = reflectivity_points(Scene(objects=sc.objects, table=None), cfg)
    bare = fast_radar_image(pos, amp, bank, None, noise=False, lobes=lobes)
    em, ec = _errors(full.image, with_table)
    em0, _ = _errors(full.image, bare)
    print(f"\ncan on the table: fast path magnitude error {100 * em:.0f} % (complex {100 * ec:.0f} %), "
          f"without the table terms {100 * em0:.0f} %")
    assert em < 0.45 and em0 > em + 0.1, (em, em0)   # measured: 35 % against 54 %


def test_height_channel_reads_a_top_where_the_camera_sees_it(small):
    """zstack.camera_top_map: planes resampled through their own homographies, then the strongest
    return above the table per camera pixel (here a top at 9 cm, weaker than the table's return)."""
    from fusegrasp_sim.radar_image.zstack import camera_top_map

    _, bank = small
    iy, ix, h_top = 250, 310, 0.09
    yy, xx = np.mgrid[0:len(bank.y_m), 0:len(bank.x_m)]
    blob = np.exp(-((yy - iy) ** 2 + (xx - ix) ** 2) / (2 * 10.0 ** 2))
    intr = D435_COLOR_640.scaled(160, 120)
    pose = capture_pose(rng=np.random.default_rng(3), xy_jitter_m=0.02, tilt_jitter_rad=0.03)
    hs = [0.03, 0.06, 0.09, 0.12, 0.15]
    # the table's return falls with height; the top's peaks at 9 cm, 12 dB below the table plane
    planes = [((np.exp(-(z / 0.03) ** 2) + 0.25 * np.exp(-((z - h_top) / 0.025) ** 2)) * blob + 1e-3,
               bank.x_m, bank.y_m, z) for z in hs]
    table, _ = to_camera_view((1.0 + 0.25 * np.exp(-(h_top / 0.025) ** 2)) * blob + 1e-3 + 0j, bank.x_m, bank.y_m,
                              intr, pose)
    top = camera_top_map(table, planes, intr, pose, full_scale=1.0)
    (u, v), _ = project(np.array([bank.x_m[ix], bank.y_m[iy], h_top]), intr, pose)
    r, c = int(round(v)), int(round(u))
    assert abs(top[r, c] - h_top) < 0.01
    assert np.isnan(top[5, 5])                       # far from the blob: nothing over the floor (−60 dB)
    assert np.isnan(camera_top_map(table, planes, intr, pose, full_scale=1.0, floor_db=-3)[r, c])
    with pytest.raises(ValueError, match="ascend"):
        camera_top_map(table, planes[::-1], intr, pose, full_scale=1.0)
    # the focus planes themselves in the camera view: the 9 cm plane is brightest at the top's pixel
    from fusegrasp_sim.radar_image.zstack import camera_plane_stack

    mags, heights = camera_plane_stack(planes, intr, pose)
    assert mags.shape == (5, 120, 160) and mags.dtype == np.float32 and np.allclose(heights, hs)
    assert int(np.argmax(mags[1:, r, c])) + 1 == hs.index(h_top)       # above the table's own fall-off
