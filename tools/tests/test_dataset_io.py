"""Dataset writer/loader: TransCG fixture (crop + intrinsics), round trip, broken folders, shards."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from fusegrasp_sim.dataset import DatasetError, crop_to_aspect, generate, parse_shard, read_view, scan_dataset
from fusegrasp_sim.dataset.generate import SETS, scene_plan

FIX = Path(__file__).parent / "fixtures" / "transcg_tiny"


def test_real_transcg_fixture_crops_to_4_3_and_scales_intrinsics():
    views, intr, problems = scan_dataset(FIX, "train")
    assert problems == [] and len(views) == 4
    assert (intr["D435"].width, intr["D435"].height) == (1280, 720)
    s = read_view(views[0], intr, size=(320, 240))
    assert s["rgb"].shape == (240, 320, 3) and s["depth"].shape == (240, 320)
    k = s["intrinsics"]
    # 1280x720 -> centre crop 960x720 (x0 = 160) -> 320x240 (scale 1/3)
    assert k.fx == pytest.approx(910 / 3) and k.cx == pytest.approx((640 - 160 + 0.5) / 3 - 0.5)
    # the disc (centre pixel 640, 360 in the full frame) lands on the image centre, gt 0.5 m, raw missing
    assert s["mask"][120, 160] and s["depth_gt"][120, 160] == pytest.approx(0.5) and s["depth"][120, 160] == 0
    assert s["depth_gt"][5, 5] == pytest.approx(0.6)


def _as_transcg_loads(root: Path, split: str) -> list[dict]:
    """What TransCG's loader (its datasets/transcg.py and utils/data_preparation.py at 135f9e0) does with
    a folder, restated: the top-level keys it reads and their types, the metadata of every scene from 1 to
    ``total_scenes``, both intrinsics files, per listed scene its split and D435 then L515 views, each
    view's four files named by the camera index, depth ÷ 1000 (D435) or ÷ 4000 (L515), the sample count
    against ``{split}_samples``, the scene type compared with the string 'cluttered'."""
    meta = json.loads((root / "metadata.json").read_text())
    assert all(type(meta[k]) is int for k in ("total_scenes", "perspective_num", "train_samples", "test_samples"))
    assert all(type(s) is int for k in ("train", "test") for s in meta[k])
    scenes = {k: json.loads((root / f"scene{k}" / "metadata.json").read_text()) for k in range(1, meta["total_scenes"] + 1)}
    for sm in scenes.values():
        assert sm["type"] in ("cluttered", "isolated") and sm["split"] in ("train", "test")
        assert all(type(p) is int for c in ("D435", "L515") for p in sm[f"{c}_valid_perspective_list"])
    ks = {c: np.load(root / "camera_intrinsics" / f"{c}-camIntrinsics-{n}.npy") for c, n in ((1, "D435"), (2, "L515"))}
    assert all(k.shape == (3, 3) for k in ks.values())
    samples = []
    for sid in meta[split]:
        sm = scenes[sid]
        assert sm["split"] == split
        for c, name, units in ((1, "D435", 1000), (2, "L515", 4000)):
            for p in sm[f"{name}_valid_perspective_list"]:
                d = root / f"scene{sid}" / str(p)
                rgb, raw, gt, mask = (np.array(Image.open(d / f)) for f in
                                      (f"rgb{c}.png", f"depth{c}.png", f"depth{c}-gt.png", f"depth{c}-gt-mask.png"))
                assert rgb.shape[:2] == raw.shape == gt.shape == mask.shape
                samples.append({"dir": d, "camera": name, "cluttered": sm["type"] == "cluttered", "K": ks[c],
                                "gt_m": gt / units, "raw_m": raw / units, "mask": mask != 0, "size": rgb.shape[1::-1]})
    assert len(samples) == meta[f"{split}_samples"]
    return samples


def _transcg_k_at(k, size):
    """TransCG's intrinsics for an image of ``size`` (its stored matrix is for 1280 × 720)."""
    sx, sy = size[0] / 1280, size[1] / 720
    return np.array([[k[0, 0] * sx, 0, k[0, 2] * sx], [0, k[1, 1] * sy, k[1, 2] * sy], [0, 0, 1]])


def test_fixture_is_what_transcg_loads_and_the_reader_reads_both_cameras(capsys):
    from fusegrasp.cli import main as cli

    samples = _as_transcg_loads(FIX, "train")
    assert [s["camera"] for s in samples] == ["D435", "D435", "L515", "L515"]
    views, intr, problems = scan_dataset(FIX, "train")
    assert problems == [] and set(intr) == {"D435", "L515"}
    assert [(Path(v), v.camera) for v in views] == [(s["dir"], s["camera"]) for s in samples]
    for v, s in zip(views, samples):
        got = read_view(v, intr, size=None)                    # the 4:3 centre crop, not resized
        x0 = (1280 - 960) // 2
        for key, ref in (("depth_gt", s["gt_m"]), ("depth", s["raw_m"]), ("mask", s["mask"])):
            np.testing.assert_allclose(got[key], ref[:, x0:x0 + 960], rtol=1e-6)
        k = got["intrinsics"]
        assert got["camera"] == s["camera"]
        assert (k.fx, k.fy, k.cx + x0, k.cy) == pytest.approx((s["K"][0, 0], s["K"][1, 1], s["K"][0, 2], s["K"][1, 2]))
    # the L515's depth is in 1/4000 m: its disc is 0.45 m, the table 0.6 m (the D435's disc 0.5 m)
    l515 = read_view(views[2], intr, size=(320, 240))
    assert l515["depth_gt"][5, 5] == pytest.approx(0.6) and l515["depth_gt"][(410 * 240) // 720, 160] == pytest.approx(0.45)
    assert read_view(views[0], intr)["depth_gt"][120, 160] == pytest.approx(0.5)
    assert cli(["dataset", "check", str(FIX)]) == 0          # what TransCG loads, `dataset check` accepts
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == {"views": 4, "problems": 0}


def test_generated_shard_is_what_transcg_loads(tmp_path):
    """A shard holding only scene 2 of a stage-1 set: TransCG opens scene1 … scene{total_scenes}, so
    scene 1 has metadata without views until its own shard writes it."""
    out = tmp_path / "s1"
    generate("stage1", out, count=8, shard=(1, 2), progress=False)
    samples = _as_transcg_loads(out, "train")
    assert len(samples) == 4 and {s["dir"].parent.name for s in samples} == {"scene2"}
    assert json.loads((out / "scene1" / "metadata.json").read_text())["D435_valid_perspective_list"] == []
    views, intr, problems = scan_dataset(out, "train")
    assert problems == [] and len(views) == 4
    for v, s in zip(views, samples):
        lab = json.loads((s["dir"] / "labels1.json").read_text())
        # the stored matrix is for 1280 x 720: TransCG's rescaling to the image size gives the true camera
        np.testing.assert_allclose(_transcg_k_at(s["K"], s["size"]), lab["intrinsics"], rtol=1e-12)
        assert s["cluttered"] == (len(lab["objects"]) > 1)
        got = read_view(v, intr, size=None)
        np.testing.assert_allclose(got["intrinsics"].matrix, lab["intrinsics"], rtol=1e-12)
        np.testing.assert_array_equal(got["depth_gt"], s["gt_m"].astype(np.float32))
        assert 0.4 < np.median(s["gt_m"]) < 0.7                      # metres after TransCG's ÷ 1000
    assert np.isnan(np.load(out / "camera_intrinsics" / "2-camIntrinsics-L515.npy")).all()   # no L515 in our sets
    generate("stage1", out, count=8, shard=(0, 2), progress=False)
    samples = _as_transcg_loads(out, "train")
    assert [s["dir"].parent.name for s in samples] == ["scene1"] * 4 + ["scene2"] * 4
    assert "absent" not in json.loads((out / "scene1" / "metadata.json").read_text()).get("fusegrasp", {})


def test_broken_metadata_and_intrinsics_are_named(tmp_path):
    root = _copy_fixture(tmp_path)
    kf = root / "camera_intrinsics" / "2-camIntrinsics-L515.npy"
    np.save(kf, np.full((3, 3), np.nan))
    views, intr, problems = scan_dataset(root, "train")
    assert set(intr) == {"D435"} and len(problems) == 1 and "2-camIntrinsics-L515.npy: expected a finite 3 x 3" in problems[0]
    kf.write_bytes(b"junk")
    assert "2-camIntrinsics-L515.npy: unreadable" in scan_dataset(root, "train")[2][0]
    kf.unlink()
    assert "2-camIntrinsics-L515.npy: missing (L515 intrinsics" in scan_dataset(root, "train")[2][0]
    (root / "scene1" / "metadata.json").write_text("{not json")
    assert scan_dataset(root, "train")[2][0].startswith(f"{root / 'scene1' / 'metadata.json'}: not JSON")
    (root / "metadata.json").write_text("[1, 2]")
    with pytest.raises(DatasetError, match=r"metadata.json: top-level metadata must be a JSON object"):
        scan_dataset(root, "train")
    with pytest.raises(DatasetError, match="unknown camera 'D415'"):
        read_view(root / "scene1" / "0", camera="D415")


def test_crop_to_aspect():
    assert crop_to_aspect(1280, 720) == (160, 0, 960, 720)
    assert crop_to_aspect(640, 480) == (0, 0, 640, 480)


def _copy_fixture(tmp_path):
    dst = tmp_path / "tcg"
    shutil.copytree(FIX, dst)
    return dst


def test_broken_folders_are_reported_with_their_path(tmp_path):
    root = _copy_fixture(tmp_path)
    (root / "scene1" / "0" / "depth1-gt.png").unlink()
    views, intr, problems = scan_dataset(root, "train")
    assert len(views) == 3 and any("scene1/0" in p and "depth1-gt.png" in p for p in problems)   # its L515 view stays
    with pytest.raises(DatasetError, match=r"scene1/0/depth1-gt.png: missing"):
        read_view(root / "scene1" / "0", intr)
    # wrong type: 8-bit depth
    d1 = root / "scene1" / "1" / "depth1.png"
    Image.fromarray(np.zeros((720, 1280), np.uint8)).save(d1)
    with pytest.raises(DatasetError, match=r"scene1/1/depth1.png: .*16-bit"):
        read_view(root / "scene1" / "1", intr)
    # wrong size
    Image.fromarray(np.zeros((100, 100), np.uint16)).save(d1)
    with pytest.raises(DatasetError, match=r"scene1/1/depth1.png: size 100x100 differs"):
        read_view(root / "scene1" / "1", intr)
    # garbage PNG
    d1.write_bytes(b"not a png")
    with pytest.raises(DatasetError, match="not a readable PNG"):
        read_view(root / "scene1" / "1", intr)


def test_radar_height_channel_round_trip_and_bad_files(tmp_path):
    from fusegrasp_sim.dataset.io import write_radar_height

    root = _copy_fixture(tmp_path)
    v = root / "scene1" / "0"
    h = np.full((120, 160), np.nan, np.float32)
    h[10:20, 30:40] = 0.07
    write_radar_height(v, h)
    assert not list(v.glob("*.tmp.npy"))
    _, intr, _ = scan_dataset(root, "train")
    got = read_view(v, intr)["radar_height"]
    assert got.dtype == np.float32 and np.array_equal(np.isnan(got), np.isnan(h)) and np.nanmax(got) == np.float32(0.07)
    np.save(v / "radar_height1.npy", np.zeros((120, 160), complex))
    with pytest.raises(DatasetError, match="radar_height1.npy: expected a float 2-D"):
        read_view(v, intr)
    (v / "radar_height1.npy").write_bytes(b"junk")
    with pytest.raises(DatasetError, match="radar_height1.npy: unreadable"):
        read_view(v, intr)
    with pytest.raises(ValueError, match="2-D"):
        write_radar_height(v, np.zeros(5))
    from fusegrasp_sim.dataset.io import write_radar_planes

    (v / "radar_height1.npy").unlink()
    planes = np.random.default_rng(0).random((5, 120, 160)).astype(np.float32)
    write_radar_planes(v, planes, [0.03, 0.06, 0.09, 0.12, 0.15])
    assert not list(v.glob("*.tmp.npz"))
    got = read_view(v, intr)
    assert np.array_equal(got["radar_planes"], planes) and np.allclose(got["radar_plane_heights_m"][2], 0.09)
    np.savez(v / "radar_planes1.npz", magnitude=planes, heights_m=np.zeros(3))
    with pytest.raises(DatasetError, match="radar_planes1.npz: expected float planes"):
        read_view(v, intr)
    (v / "radar_planes1.npz").write_bytes(b"junk")
    with pytest.raises(DatasetError, match="radar_planes1.npz: unreadable"):
        read_view(v, intr)
    with pytest.raises(ValueError, match="P heights"):
        write_radar_planes(v, planes, [0.03])
    from fusegrasp_sim.dataset.generate import add_height_channel

    with pytest.raises(ValueError, match="not a generated set with radar"):
        add_height_channel(root, progress=False)


def test_plans_match_the_paper_and_shards_tile_the_set(tmp_path):
    plan = scene_plan(SETS["stage2"])
    lights = [p[1][0] for p in plan]
    assert len(plan) == 600 and lights.count("dark") == 141 and len(lights) - lights.count("dark") == 459
    assert {p[2] for p in plan} == {"none", "simple", "complex", "more"}
    # the dim pairs are spread through the plan: a run stopped early keeps the ratio, every background has some
    assert abs(lights[:100].count("dark") - 100 * 141 / 600) <= 1
    assert {p[2] for p in plan if p[1][0] == "dark"} == {"none", "simple", "complex", "more"}
    assert parse_shard("1/3") == (1, 3)
    with pytest.raises(ValueError):
        parse_shard("3/3")
    # two shards of a tiny stage-2 set == the whole set, deterministic
    a, b = tmp_path / "a", tmp_path / "b"
    generate("stage1", a, count=8, progress=False)
    generate("stage1", b, count=8, shard=(0, 2), progress=False)
    meta = generate("stage1", b, count=8, shard=(1, 2), progress=False)
    assert meta["total_scenes"] == 2 and meta["train_samples"] == 8 and meta["fusegrasp"]["views"] == 8
    for v in range(4):
        ra, rb = (np.array(Image.open(r / "scene2" / str(v) / "rgb1.png")) for r in (a, b))
        assert np.array_equal(ra, rb)
    views, intr, problems = scan_dataset(b, "train")
    assert problems == [] and len(views) == 8 and (intr["D435"].width, intr["D435"].height) == (1280, 720)
    s = read_view(views[0], intr, size=(320, 240))
    lab = s["labels"]
    assert lab["objects"] and all(o["class"] in ("glass", "plastic", "metal", "opaque") for o in lab["objects"])
    assert all(len(o["grasps"]) >= 2 for o in lab["objects"])
    # the depth PNGs are millimetres
    gt = np.array(Image.open(Path(views[0]) / "depth1-gt.png"))
    assert gt.dtype == np.uint16 and 400 < np.median(gt) < 700
    # --first N: the first N scenes of the larger set's plan, the same views
    c = tmp_path / "c"
    meta = generate("stage1", c, count=8, first=1, progress=False)
    assert meta["fusegrasp"]["scenes"] == 1 and not (c / "scene2").exists()
    ra, rc = (np.array(Image.open(r / "scene1" / "3" / "rgb1.png")) for r in (a, c))
    assert np.array_equal(ra, rc)
    with pytest.raises(ValueError, match="first"):
        generate("stage1", tmp_path / "d", count=8, first=0, progress=False)
    # --skip K: the plan's scenes after the first K, the same views as the full set's
    e = tmp_path / "e"
    meta = generate("stage1", e, count=8, skip=1, progress=False)
    assert meta["fusegrasp"]["scenes"] == 1 and meta["total_scenes"] == 2 and not (e / "scene1" / "0").exists()
    assert _as_transcg_loads(e, "train")[0]["dir"] == e / "scene2" / "0"     # scene1: metadata without views
    ra, re_ = (np.array(Image.open(r / "scene2" / "1" / "rgb1.png")) for r in (a, e))
    assert np.array_equal(ra, re_)
    with pytest.raises(ValueError, match="skip"):
        generate("stage1", tmp_path / "f", count=8, first=1, skip=1, progress=False)


def test_single_lighting_keeps_the_scenes_and_changes_only_the_light():
    mix = scene_plan(SETS["test"], 300)
    dark = scene_plan(SETS["test"], 300, lighting="dark")
    assert [p[1] for p in dark] == [["dark"]] * 300
    assert [(p[0], p[2]) for p in dark] == [(p[0], p[2]) for p in mix]
    # a prefix of the 300-pair plan is not the 100-pair plan (the lighting mix depends on the count)
    assert [p[1] for p in mix[:100]] != [p[1] for p in scene_plan(SETS["test"], 100)]
    with pytest.raises(ValueError, match="one-view sets"):
        scene_plan(SETS["stage1"], 8, lighting="dark")
    with pytest.raises(ValueError, match="unknown lighting 'dusk'"):
        scene_plan(SETS["test"], 8, lighting="dusk")


def test_stage2_view_gets_the_height_channel_and_add_height_reproduces_it(tmp_path, monkeypatch):
    """A tiny stage-2 set with small PSF banks (61 × 4 scan, 3 heights, centre node only):
    ``generate`` writes ``radar_height1.npy`` and ``radar_planes1.npz``; ``add_height_channel``
    rewrites the same values."""
    from dataclasses import replace as dc_replace

    import fusegrasp.config
    from fusegrasp_sim.dataset.generate import add_height_channel, generate
    from fusegrasp.infer import RADAR_PLANES_M
    from fusegrasp_sim.radar_image import fast, zstack

    small_cfg = fusegrasp.config.default_config()
    small_cfg = dc_replace(small_cfg, scan=dc_replace(small_cfg.scan, nx=61, passes=4))
    real_bank = fast.make_psf_bank

    made = []

    def small_bank(cfg, heights_m, rng, **kw):
        kw.update(half=24, workers=1, node_step_m=None)
        made.append(kw.get("focus_m", 0.0))
        return real_bank(small_cfg, [0.0, 0.08, 0.16], rng, **kw)

    monkeypatch.setattr(fusegrasp.config, "default_config", lambda: small_cfg)
    monkeypatch.setattr(fast, "make_psf_bank", small_bank)
    monkeypatch.setattr(zstack, "make_psf_bank", small_bank)
    out = tmp_path / "s2"
    generate("stage2", out, count=1, progress=False, workers=1)
    v = out / "scene1" / "0"
    first = np.load(v / "radar_height1.npy")
    assert 0.01 < np.isfinite(first).mean() < 0.9      # tops found, not everywhere: the equality below is not vacuous
    assert first.shape == (120, 160) and first.dtype == np.float32
    assert sorted(p.name for p in (out / "_cache").glob("psf_bank_f*.npz")) == [
        f"psf_bank_f{f:.3f}.npz" for f in RADAR_PLANES_M]
    planes = np.load(v / "radar_planes1.npz")["magnitude"]
    assert planes.shape == (len(RADAR_PLANES_M), 120, 160) and planes.max() > 0
    assert add_height_channel(out, progress=False) == {"written": 0, "skipped": 1}
    (v / "radar_planes1.npz").unlink()          # a set made before the planes: they are added, the height kept
    np.save(v / "radar_height1.npy", np.zeros_like(first))          # a marker: the height file is not rewritten
    assert add_height_channel(out, progress=False) == {"written": 1, "skipped": 0}
    np.testing.assert_array_equal(np.load(v / "radar_planes1.npz")["magnitude"], planes)
    assert not np.load(v / "radar_height1.npy").any()
    (v / "radar_height1.npy").unlink()
    (out / "_cache" / "depthset-train-1-h.npz").write_bytes(b"stale")
    assert add_height_channel(out, progress=False) == {"written": 1, "skipped": 0}
    assert not list((out / "_cache").glob("depthset-*.npz"))        # the loader's stale cache is gone
    np.testing.assert_array_equal(np.load(v / "radar_height1.npy"), first)
    # planes at other heights (a set made before the planes changed): both files are made anew
    np.savez(v / "radar_planes1.npz", magnitude=planes[:2], heights_m=np.array([0.03, 0.06], np.float32))
    np.save(v / "radar_height1.npy", np.zeros_like(first))
    assert add_height_channel(out, progress=False, views_limit=0) == {"written": 0, "skipped": 0}
    assert add_height_channel(out, progress=False) == {"written": 1, "skipped": 0}
    np.testing.assert_array_equal(np.load(v / "radar_planes1.npz")["magnitude"], planes)
    np.testing.assert_array_equal(np.load(v / "radar_height1.npy"), first)
    (v / "radar_planes1.npz").write_bytes(b"not an npz")
    with pytest.raises(ValueError, match=r"scene1/0/radar_planes1.npz: unreadable focus planes"):
        add_height_channel(out, progress=False)
    # another set shares the first one's banks (--cache): none is made again; another radar is refused there
    n_made = len(made)
    generate("test", tmp_path / "t", count=1, progress=False, workers=1, cache=out / "_cache")
    assert len(made) == n_made and not (tmp_path / "t" / "_cache").exists()
    assert (json.loads((tmp_path / "t" / "scene1" / "0" / "labels1.json").read_text())["radar"]["full_scale"]
            == json.loads((v / "labels1.json").read_text())["radar"]["full_scale"])
    other_cfg = dc_replace(small_cfg, scan=dc_replace(small_cfg.scan, nx=81))
    monkeypatch.setattr(fusegrasp.config, "default_config", lambda: other_cfg)
    with pytest.raises(ValueError, match="_cache: its PSF banks were made with another radar configuration"):
        generate("test", tmp_path / "t2", count=1, progress=False, workers=1, cache=out / "_cache")


def test_height_scale_stretches_only_the_heights_and_a_folder_holds_one_scale(tmp_path, capsys):
    import json as _json

    from fusegrasp_sim.scenes import HEIGHT_RANGE_M, TabletopScene, with_height, get_entry

    plain, tall = tmp_path / "plain", tmp_path / "tall"
    generate("stage1", plain, count=8, first=2, progress=False)
    meta = generate("stage1", tall, count=8, first=2, progress=False, height_scale=(0.6, 1.6))
    assert meta["fusegrasp"]["height_scale"] == [0.6, 1.6]
    moved, tall_heights = 0, []
    for sid in (1, 2):
        a, b = (_json.loads((r / f"scene{sid}" / "0" / "labels1.json").read_text()) for r in (plain, tall))
        assert a["camera_pose"] == b["camera_pose"] and a["lighting"] == b["lighting"]
        for oa, ob in zip(a["objects"], b["objects"]):
            assert (oa["name"], oa["centre_xy_m"]) == (ob["name"], ob["centre_xy_m"])
            r = ob["height_m"] / oa["height_m"]
            assert HEIGHT_RANGE_M[0] - 1e-9 <= ob["height_m"] <= HEIGHT_RANGE_M[1] + 1e-9
            assert 0.6 - 1e-9 <= r <= 1.6 + 1e-9 or ob["height_m"] in HEIGHT_RANGE_M
            moved += abs(r - 1) > 0.02
            tall_heights.append(ob["height_m"])
        # the scene written beside the view reads back with its stretched heights (add-height rebuilds it)
        scene = TabletopScene.from_dict(b["scene"])
        assert [o.spec.top_m for o in scene.objects] == pytest.approx([o["height_m"] for o in b["objects"]])
        # the ground truth follows the stretched object: its top is nearer the camera by the change
        gta, gtb = (np.array(Image.open(r / f"scene{sid}" / "0" / "depth1-gt.png")).astype(float) for r in (plain, tall))
        top = [o for o in b["objects"] if o["shape"] in ("cylinder", "box", "cuboid", "block", "bottle", "can")]
        if top:
            inst = np.array(Image.open(tall / f"scene{sid}" / "0" / "instance1.png"))
            m = inst == top[0]["mask_id"]
            ia = np.array(Image.open(plain / f"scene{sid}" / "0" / "instance1.png")) == top[0]["mask_id"]
            both = m & ia
            dh = (top[0]["height_m"] - a["objects"][top[0]["index"]]["height_m"]) * 1000
            assert np.median(gta[both] - gtb[both]) == pytest.approx(dh, abs=2.0)
    assert moved >= 3
    # `fusegrasp dataset check` counts the heights a set holds (the stretched set has more)
    from fusegrasp.cli import main as cli

    counts = []
    for r in (plain, tall):
        assert cli(["dataset", "check", str(r)]) == 0
        counts.append(_json.loads(capsys.readouterr().out.strip().splitlines()[-1])["object_heights_m"])
    assert counts[0]["objects"] == counts[1]["objects"] == 4 * len(tall_heights)     # 4 views a scene
    assert counts[1]["distinct"] == len(set(np.round(tall_heights, 4)))
    assert (counts[1]["min"], counts[1]["max"]) == pytest.approx((min(tall_heights), max(tall_heights)), abs=1e-4)
    assert counts[1]["mean"] != counts[0]["mean"]
    # one folder, one height scale: a shard with another one is refused before anything is written
    with pytest.raises(ValueError, match="height scale"):
        generate("stage1", tall, count=8, first=2, progress=False)
    # stretching keeps the footprint and refuses a height below two walls
    cup = get_entry("cup_b_glass")
    tall_cup = with_height(cup, 0.15)
    assert tall_cup.top_m == 0.15 and tall_cup.footprint_radius_m == cup.footprint_radius_m
    with pytest.raises(ValueError, match="two walls"):
        with_height(cup, 0.003)
