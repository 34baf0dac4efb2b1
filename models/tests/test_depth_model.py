"""Depth network: shapes, stage-2 start equals stage 1, radar changes the output, losses, budgeted
training with resume, and the CI smoke test (a few steps per stage on a tiny set, ONNX
export, onnxruntime parity through the host loader, radar changes the output)."""
from __future__ import annotations

import json
import re
from pathlib import Path
from dataclasses import replace

import numpy as np
import pytest

torch = pytest.importorskip("torch")
F = torch.nn.functional

from fusegrasp_models.data import batch_tensors, synthetic_set  # noqa: E402
from fusegrasp_models.losses import (LossConfig, check_depth_range, kl_loss, kl_warmup_scale, normal_loss,  # noqa: E402
                                     total_loss, valid_pixels)
from fusegrasp_models.nets import CameraCVAE, FuseGraspNet, build_model  # noqa: E402
from fusegrasp_models.train import RunSpec, flip_batch, load_model, recipe_runs, train_run  # noqa: E402

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def tiny():
    return synthetic_set(8, np.random.default_rng(0))


def _inputs(ds, idx=(0, 1)):
    x, gt, m = batch_tensors(ds, list(idx))
    return x, gt, m


def test_shapes_table_one(tiny):
    x, _, _ = _inputs(tiny)
    m = CameraCVAE().eval()
    o = m(**x)
    assert o["depth"].shape == (2, 1, 240, 320)
    assert o["mu"].shape == o["logvar"].shape == (2, 128, 15, 20)       # ÷16, latent 128
    chans = [b[0].out_channels for b in m.encoder]
    assert chans == [8, 16, 32, 64, 128]
    assert [b[0].stride[0] for b in m.encoder] == [1, 2, 2, 2, 2]
    assert [m.decoder[i][0].out_channels for i in range(4)] + [m.decoder[4].out_channels] == [64, 32, 16, 4, 1]
    for kind in ("fused", "direct", "unet"):
        assert build_model(kind).eval()(**x)["depth"].shape == (2, 1, 240, 320)
    d = o["depth"].detach()
    assert float(d.min()) >= 0.25 and float(d.max()) <= 0.70


def test_sampling_in_training_mean_at_inference(tiny):
    x, _, _ = _inputs(tiny)
    m = CameraCVAE()
    m.eval()
    a, b = m(**x)["depth"], m(**x)["depth"]
    assert torch.equal(a, b)
    g = torch.Generator().manual_seed(1)
    s1 = m(**x, generator=g, sample=True)["depth"]
    s2 = m(**x, generator=g, sample=True)["depth"]
    assert not torch.equal(s1, s2)


def test_stage2_starts_equal_to_stage1_and_radar_matters_after_training(tiny):
    torch.manual_seed(0)
    cvae = CameraCVAE().eval()
    fused = FuseGraspNet(cvae=cvae).eval()
    x, gt, _ = _inputs(tiny)
    with torch.no_grad():
        assert torch.equal(fused(**x)["depth"], cvae(**x)["depth"])
        x2 = dict(x, radar=torch.rand_like(x["radar"]))
        assert torch.equal(fused(**x2)["depth"], fused(**x)["depth"])      # zero-initialised fusion
    opt = torch.optim.Adam(fused.radar_parameters(), lr=1e-3)
    fused.train()
    fused.cvae.eval()
    for _ in range(2):
        loss, _ = total_loss(fused(**x), gt, LossConfig())
        opt.zero_grad()
        loss.backward()
        opt.step()
    fused.eval()
    with torch.no_grad():
        diff = (fused(**x2)["depth"] - fused(**x)["depth"]).abs().max()
    assert float(diff) > 1e-7                                          # > float32 rounding at 0.5 m (6e-8)


def _stage2_steps_move(fused, params, x, gt, *, steps: int, lr: float) -> bool:
    """Train ``fused``'s radar parameters (stage 1 frozen in eval mode) for ``steps`` steps; True if every
    one of ``params`` changed."""
    opt = torch.optim.Adam(fused.radar_parameters(), lr=lr)
    fused.train()
    fused.cvae.eval()
    before = [p.detach().clone() for p in params]
    for _ in range(steps):
        loss, _ = total_loss(fused(**x), gt, LossConfig())
        opt.zero_grad()
        loss.backward()
        opt.step()
    fused.eval()
    return all(not torch.equal(a, p) for a, p in zip(before, params))


def test_radar_blend_starts_at_stage1_trains_and_follows_the_radar_top(tiny):
    from fusegrasp_models.nets import NetConfig

    torch.manual_seed(0)
    cvae = CameraCVAE().eval()
    cfg = NetConfig(decoder_fusion=3, radar_height=True, radar_blend=True)
    fused = FuseGraspNet(cvae=CameraCVAE(cfg))
    fused.cvae.load_state_dict(cvae.state_dict())
    fused.eval()
    x, gt, _ = _inputs(tiny)
    assert float(x["radar_height"].max()) > 0                     # the synthetic set has tops
    with torch.no_grad():
        assert torch.equal(fused(**x)["depth"], cvae(**x)["depth"])
    blend = list(fused.blend.parameters())
    assert all(any(p is q for q in fused.radar_parameters()) for p in blend)
    assert _stage2_steps_move(fused, blend, x, gt, steps=3, lr=1e-2)
    with torch.no_grad():
        # the tops' depth 2 cm nearer: the output moves by the blend weight's share of it where there is a
        # top (|a| < 1, not zero everywhere after training) and not at all elsewhere
        ref = fused(**x)["depth"]
        top = x["radar_top_depth"] > 0
        moved = ref - fused(**dict(x, radar_top_depth=torch.where(top, x["radar_top_depth"] - 0.02,
                                                                  x["radar_top_depth"])))["depth"]
        at_top = F.interpolate(top.float(), size=ref.shape[-2:], mode="nearest") > 0
        assert float(moved[~at_top].abs().max()) == 0
        assert 1e-6 < float(moved[at_top].abs().max()) < 0.02
    with pytest.raises(ValueError, match="radar_blend"):
        FuseGraspNet(NetConfig(decoder_fusion=2, radar_height=True, radar_blend=True))
    specs = recipe_runs("fused_unfrozen", seed=0, budget1_s=1, budget2_s=1, decoder_fusion=3, radar_blend=True)
    assert [s.net.get("radar_blend") for s in specs] == [None, True]        # the stage-1 CVAE is unchanged


@pytest.mark.parametrize("k", [2, 3])
def test_decoder_fusion_starts_at_stage1_and_its_corrections_train(tiny, k):
    from fusegrasp_models.nets import NetConfig

    torch.manual_seed(0)
    cvae = CameraCVAE().eval()
    paper = FuseGraspNet(cvae=cvae)
    assert not any("decoder_corrections" in k for k in paper.state_dict())   # old checkpoints still load
    fused = FuseGraspNet(cvae=CameraCVAE(NetConfig(decoder_fusion=k)))
    fused.cvae.load_state_dict(cvae.state_dict())
    fused.eval()
    x, gt, _ = _inputs(tiny)
    with torch.no_grad():
        assert torch.equal(fused(**x)["depth"], cvae(**x)["depth"])
    corr = list(fused.decoder_corrections.parameters())
    assert len(fused.decoder_corrections) == k and all(any(p is q for q in fused.radar_parameters()) for p in corr)
    assert _stage2_steps_move(fused, corr, x, gt, steps=2, lr=1e-3)
    with torch.no_grad():
        x2 = dict(x, radar=torch.rand_like(x["radar"]))
        assert float((fused(**x2)["depth"] - fused(**x)["depth"]).abs().max()) > 1e-7
    with pytest.raises(ValueError, match="decoder_fusion"):
        FuseGraspNet(NetConfig(decoder_fusion=4))
    specs = recipe_runs("fused", seed=0, budget1_s=1, budget2_s=1, decoder_fusion=2)
    assert [s.net.get("decoder_fusion") for s in specs] == [None, 2]        # the stage-1 CVAE is unchanged
    specs = recipe_runs("fused", seed=0, budget1_s=1, budget2_s=1)
    assert [s.loss.get("transparent_weight") for s in specs] == [None, 5.0]  # stage 1 keeps the paper's loss
    specs = recipe_runs("fused", seed=0, budget1_s=1, budget2_s=1, transparent_weight=1.0)
    assert [s.loss.get("transparent_weight") for s in specs] == [None, None]   # the paper's loss throughout


def test_losses():
    cfg = LossConfig()
    gt = torch.full((1, 1, 20, 20), 0.5)
    gt[..., :2, :] = 0.65                                     # outside [0.3, 0.6]: excluded
    v = valid_pixels(gt, cfg)
    assert int(v.sum()) == 360
    out = {"depth": gt + 0.01, "mu": torch.zeros(1, 4, 2, 2), "logvar": torch.zeros(1, 4, 2, 2)}
    loss, parts = total_loss(out, gt, cfg)
    assert parts["depth"] == pytest.approx(360 * (0.01 / cfg.depth_sigma_m) ** 2, rel=1e-4)   # summed, in σ units
    _, p1 = total_loss(out, gt, LossConfig(depth_sigma_m=1.0))
    assert p1["depth"] == pytest.approx(360 * 1e-4, rel=1e-4)      # σ = 1 m: m²
    assert parts["kl"] == pytest.approx(0.0, abs=1e-7)
    assert parts["normal"] == pytest.approx(0.0, abs=1e-5)          # a shifted plane: same normals
    tilted = gt + torch.linspace(0, 0.05, 20).view(1, 1, 1, 20)
    assert float(normal_loss(tilted, gt, v, cfg)) > 1.0
    assert float(kl_loss(torch.ones(1, 4, 2, 2), torch.zeros(1, 4, 2, 2))) == pytest.approx(8.0)
    transparent = torch.zeros_like(gt, dtype=torch.bool)
    transparent[..., 10:, :] = True                                   # 200 valid pixels of the 360
    _, pw = total_loss(out, gt, LossConfig(transparent_weight=3.0), transparent=transparent)
    assert pw["depth"] == pytest.approx((160 + 3 * 200) * (0.01 / cfg.depth_sigma_m) ** 2, rel=1e-4)
    with pytest.raises(ValueError, match="transparent mask"):
        total_loss(out, gt, LossConfig(transparent_weight=3.0))
    assert check_depth_range(cfg, 0.6)                                # table on the edge: a note
    with pytest.raises(ValueError, match="excludes object"):
        check_depth_range(LossConfig(depth_lo_m=0.5), 0.6)


def test_kl_warmup_scale():
    assert [kl_warmup_scale(s, 4) for s in (0, 2, 4, 9)] == [0.0, 0.5, 1.0, 1.0]
    assert kl_warmup_scale(0, 0) == 1.0
    out = {"depth": torch.full((1, 1, 4, 4), 0.5), "mu": torch.ones(1, 2, 1, 1), "logvar": torch.zeros(1, 2, 1, 1)}
    gt = torch.full((1, 1, 4, 4), 0.5)
    full, _ = total_loss(out, gt, LossConfig())
    half, _ = total_loss(out, gt, LossConfig(), kl_scale=0.5)
    assert float(full) == pytest.approx(0.1 * 1.0) and float(half) == pytest.approx(0.05)


def test_flip_batch_keeps_pairs_aligned(tiny):
    x, gt, _ = _inputs(tiny, (0, 1, 2))
    fx, fgt = flip_batch(x, gt, np.array([[True, False], [False, True], [False, False]]))
    assert torch.equal(fgt[0], torch.flip(gt[0], [-1])) and torch.equal(fgt[1], torch.flip(gt[1], [-2]))
    assert torch.equal(fgt[2], gt[2])
    for k in x:
        assert torch.equal(fx[k][0], torch.flip(x[k][0], [-1])), k
        assert torch.equal(fx[k][1], torch.flip(x[k][1], [-2])), k
    # the synthetic radar blob sits over its cylinder: after a flip it still does
    r, m = fx["radar"][0, 0].numpy(), fgt[0, 0].numpy() < 0.59
    assert r[m[::2, ::2]].mean() > r[~m[::2, ::2]].mean() + 0.1
    assert torch.equal(x["rgb"], _inputs(tiny, (0, 1, 2))[0]["rgb"])      # inputs not changed in place


def test_budgeted_training_checkpoint_resume(tmp_path, tiny):
    spec = RunSpec(name="r", kind="cvae", budget_s=None, epochs=100, batch=4, seed=3, ckpt_every_s=0.0)
    ck = train_run(spec, tiny, tmp_path, max_steps=2, log=lambda s: None)
    assert ck["step"] == 2 and ck["done"]
    # an interrupted run: the periodic checkpoint is not "done", and resuming continues its step count
    c = torch.load(tmp_path / "r.pt", weights_only=False)
    c["done"] = False
    torch.save(c, tmp_path / "r.pt")
    ck2 = train_run(spec, tiny, tmp_path, max_steps=4, log=lambda s: None)
    assert ck2["step"] == 4
    straight = train_run(RunSpec(**{**spec.__dict__, "name": "s"}), tiny, tmp_path, max_steps=4, log=lambda s: None)
    for k, v in straight["model"].items():
        assert torch.equal(v, ck2["model"][k]), k                       # resume = uninterrupted run
    with pytest.raises(ValueError, match="different run spec"):
        train_run(RunSpec(**{**spec.__dict__, "lr": 1e-2}), tiny, tmp_path, max_steps=1)
    with pytest.raises(ValueError, match="trained on 8 samples, this set has 6"):
        train_run(spec, tiny.subset(range(6)), tmp_path, max_steps=4)
    b = train_run(RunSpec(name="b", kind="cvae", budget_s=1.0, epochs=10 ** 6, batch=2), tiny, tmp_path,
                  log=lambda s: None)
    assert 1.0 <= b["cpu_s"] < 30 and b["step"] >= 1


def test_step_budget_trains_exactly_its_steps_resumes_and_old_checkpoints_resume(tmp_path, tiny):
    from fusegrasp_models.export import _budget

    spec = RunSpec(name="n", kind="cvae", budget_s=None, budget_steps=3, epochs=100, batch=4, seed=1)
    ck = train_run(spec, tiny, tmp_path, log=lambda s: None)
    assert ck["step"] == 3 and ck["done"] and ck["cpu_s"] > 0
    # cut off at step 1, the step budget carries the resumed run to its 3 steps
    cut = RunSpec(**{**spec.__dict__, "name": "c"})
    train_run(cut, tiny, tmp_path, max_steps=1, log=lambda s: None)
    c = torch.load(tmp_path / "c.pt", weights_only=False)
    c["done"] = False
    torch.save(c, tmp_path / "c.pt")
    resumed = train_run(cut, tiny, tmp_path, log=lambda s: None)
    assert resumed["step"] == 3
    for k, v in ck["model"].items():
        assert torch.equal(v, resumed["model"][k]), k
    # a checkpoint written before the field existed (its spec has no budget_steps) still resumes
    old = RunSpec(name="o", kind="cvae", budget_s=None, epochs=100, batch=4, seed=1)
    train_run(old, tiny, tmp_path, max_steps=1, log=lambda s: None)
    c = torch.load(tmp_path / "o.pt", weights_only=False)
    del c["spec"]["budget_steps"]
    c["done"] = False
    torch.save(c, tmp_path / "o.pt")
    assert train_run(old, tiny, tmp_path, max_steps=2, log=lambda s: None)["step"] == 2
    # the epoch cap ends a step budget early, and says so
    lines = []
    capped = train_run(RunSpec(name="e", kind="cvae", budget_s=None, budget_steps=50, epochs=1, batch=4),
                       tiny, tmp_path, log=lines.append)
    assert capped["step"] == 2 and "epoch cap (1) ended the run at step 2 of its 50-step budget" in lines[-1]
    with pytest.raises(ValueError, match="replaces the CPU budget"):
        RunSpec(name="x", kind="cvae", budget_s=10.0, budget_steps=5)
    with pytest.raises(ValueError, match="must be ≥ 1"):
        RunSpec(name="x", kind="cvae", budget_s=None, budget_steps=0)
    assert [_budget(s) for s in ({"budget_s": 240.0}, {"budget_s": None, "budget_steps": 174},
                                 {"budget_s": None, "budget_steps": None})] == ["240.0 CPU-s", "174 steps", "epochs only"]


def test_recipe_step_budgets_replace_the_cpu_budgets(tmp_path, capsys):
    from fusegrasp_models.train import main

    runs = recipe_runs("camera", seed=0, budget1_s=720, budget2_s=240, steps={"s1_cvae": 691, "camera": 230})
    assert [(r.name, r.budget_s, r.budget_steps) for r in runs] == [("s1_cvae", None, 691), ("camera", None, 230)]
    with pytest.raises(ValueError, match="no step budget for run.*camera"):
        recipe_runs("camera", seed=0, budget1_s=720, budget2_s=240, steps={"s1_cvae": 691})
    # every bad --steps is refused with its reason before any data is read (the folders are empty)
    base = ["--stage1", str(tmp_path), "--stage2", str(tmp_path), "--out", str(tmp_path / "o"), "--models", "camera"]
    for args, why in ((["--steps", "s1_cvae=691,camera"], "expected RUN=N"),
                      (["--steps", "s1_cvae=0,camera=3"], "expected RUN=N"),
                      (["--steps", "=5,camera=3"], "expected RUN=N"),
                      (["--steps", "camera=3,camera=4"], "given twice"),
                      (["--steps", "s1_cvae=691,camera=230,unet=9"], "no run named unet"),
                      (["--steps", "s1_cvae=691"], "no step budget for run.s. camera"),
                      (["--steps", "s1_cvae=691,camera=230", "--budget1", "720"], "replaces --budget1"),
                      (["--steps", "s1_cvae=691,camera=230", "--paper-schedule"], "choose one")):
        with pytest.raises(SystemExit) as e:
            main(base + args)
        assert e.value.code == 2 and re.search(why, capsys.readouterr().err), (args, why)


def test_ci_smoke_two_stages_export_parity_radar(tmp_path, tiny):
    """The CI smoke test: both stages on a tiny set, ONNX export, parity, the radar changes the output."""
    from fusegrasp.infer import load_depth_model
    from fusegrasp_models.export import export_onnx, parity

    runs = recipe_runs("fused", seed=0, budget1_s=None, budget2_s=None, batch1=4, batch2=4)
    assert [r.mode for r in runs] == ["all", "radar"]
    s1 = train_run(runs[0], tiny, tmp_path, max_steps=3, log=lambda s: None)
    # stage 2 at lr 1e-2 (not 1e-3) so that three steps move the zero-initialised fusion layer well
    # clear of float32 rounding
    s2 = train_run(replace(runs[1], lr=1e-2), tiny, tmp_path, max_steps=3, log=lambda s: None)
    assert s1["step"] == 3 and s2["step"] == 3
    for k, v in s1["model"].items():                                  # stage 2 left the CVAE untouched
        assert torch.equal(v, s2["model"]["cvae." + k]), k
    model, _ = load_model(tmp_path / "fused.pt")
    man = export_onnx(model, tmp_path / "fused.onnx", name="smoke")
    assert [i["name"] for i in man["inputs"]] == ["rgb", "depth", "radar", "radar_mask", "radar_height"]
    err = parity(model, tmp_path / "fused.onnx")
    print(f"onnxruntime parity: max |torch - ort| = {err:.2e} m")
    assert err < 1e-4
    dm = load_depth_model(tmp_path / "fused.onnx")
    x, _, _ = _inputs(tiny)
    xn = {k: v.numpy() for k, v in x.items()}
    a = dm.predict_inputs(xn)
    b = dm.predict_inputs(dict(xn, radar=np.ascontiguousarray(xn["radar"][::-1])))
    assert a.shape == (2, 240, 320)
    change = float(np.abs(a - b).max())
    print(f"radar reversed: max depth change {change:.2e} m")
    assert change > max(1e-6, 20 * err)                              # radar changes the depth
    c = dm.predict_inputs(dict(xn, radar_height=np.zeros_like(xn["radar_height"])))
    assert float(np.abs(a - c).max()) > max(1e-6, 20 * err)          # and so does its height channel
    with pytest.raises(ValueError, match="radar_height"):
        dm.predict(xn["rgb"], xn["depth"], xn["radar"], xn["radar_mask"])
    assert json.loads((tmp_path / "fused.json").read_text())["sha256"] == man["sha256"]


def test_focus_plane_input_trains_exports_and_changes_the_output(tmp_path, tiny):
    """``--radar-planes --decoder-fusion 3`` (the shipped model's recipe): the radar encoder also sees
    the z-stack's planes and corrects the decoder at three scales, end to end through ONNX."""
    from fusegrasp.infer import RADAR_PLANES_M
    from fusegrasp_models.export import export_onnx, parity

    runs = recipe_runs("fused_unfrozen", seed=0, budget1_s=None, budget2_s=None, batch1=4, batch2=4, radar_planes=True,
                       decoder_fusion=3)
    assert runs[1].net["radar_planes"] == len(RADAR_PLANES_M) and "radar_planes" not in runs[0].net
    assert runs[1].net["decoder_fusion"] == 3 and "decoder_fusion" not in runs[0].net
    with pytest.raises(ValueError, match="radar_planes and the training set has none"):
        train_run(runs[1], replace(tiny, radar_planes=None), tmp_path / "x", max_steps=1, log=lambda s: None)
    train_run(runs[0], tiny, tmp_path, max_steps=2, log=lambda s: None)
    train_run(replace(runs[1], lr=1e-2), tiny, tmp_path, max_steps=3, log=lambda s: None)
    model, _ = load_model(tmp_path / "fused_unfrozen.pt")
    assert model.radar_encoder.net[0][0].in_channels == 3 + len(RADAR_PLANES_M)
    assert len(model.decoder_corrections) == 3
    assert all(float(c.net[2].weight.detach().abs().max()) > 0 for c in model.decoder_corrections)   # trained off their zero start
    man = export_onnx(model, tmp_path / "p.onnx", name="planes")
    assert [i["name"] for i in man["inputs"]][-1] == "radar_planes"
    err = parity(model, tmp_path / "p.onnx")
    assert err < 1e-4
    from fusegrasp.infer import load_depth_model

    dm = load_depth_model(tmp_path / "p.onnx")
    xn = {k: v.numpy() for k, v in _inputs(tiny)[0].items()}
    a = dm.predict_inputs(xn)
    b = dm.predict_inputs(dict(xn, radar_planes=np.ascontiguousarray(xn["radar_planes"][:, ::-1])))
    assert float(np.abs(a - b).max()) > max(1e-6, 20 * err)          # the planes' order (height) matters
    with pytest.raises(ValueError, match="radar_planes"):
        dm.predict(xn["rgb"], xn["depth"], xn["radar"], xn["radar_mask"], xn["radar_height"])


def test_evaluation_tables_and_figure(tmp_path, tiny):
    from fusegrasp_models.evaluate import compare, evaluate_predictions, figure, seed_by_seed, seed_table

    gt = tiny.gt_mm.astype(np.float32) / 1000
    good = evaluate_predictions(gt + 0.002, tiny)
    bad = evaluate_predictions(tiny.depth_mm.astype(np.float32) / 1000, tiny)
    assert good["all"]["mae"] == pytest.approx(0.002, abs=2e-4) and good["all"]["d105"] == 100
    assert bad["all"]["mae"] > good["all"]["mae"]
    assert {"all", "normal", "dim"} <= set(good) and any(k.startswith("material:") for k in good)
    assert sum(v["objects"] for v in good["height_mae"].values()) >= len(tiny)
    res = {"a": {f"s{i}": evaluate_predictions(gt + 0.002 * (1 + 0.01 * i), tiny) for i in range(3)},
           "b": {f"s{i}": bad for i in range(3)}}
    tab = seed_table(res)
    assert tab["a"]["mae"][2] == 3 and tab["a"]["mae"][1] > 0
    c = compare(tab, "a", "b")
    assert c["mae"]["pass"] and c["rmse"]["gain"] > 0
    assert not compare(tab, "b", "a")["mae"]["pass"]
    mixed = {"a": res["a"], "b": {"s0": bad, "s1": bad, "s2": evaluate_predictions(gt, tiny)}}
    ps = seed_by_seed(mixed, "a", "b")                                     # seed 2 of b is exact: a is behind there
    assert ps["mae"]["ahead"] == 2 and ps["mae"]["seeds"] == 3 and ps["mae"]["std"] > 0
    assert seed_by_seed({"a": res["a"], "b": {"x": bad}}, "a", "b") == {}   # no shared seed
    assert ps["mae"]["pass"] is False and seed_by_seed(res, "a", "b")["mae"]["pass"] is True
    # seeds that move both models together (a shared stage 1): 1 mm ahead on each seed, while each model's
    # own spread is 4 mm, fails the larger-own-spread reading and passes the paired one
    tied = {m: {f"s{k}": evaluate_predictions(gt + 0.004 * k + off, tiny) for k in range(3)}
            for m, off in (("a", 0.002), ("b", 0.003))}
    assert not compare(seed_table(tied), "a", "b")["mae"]["pass"]
    assert seed_by_seed(tied, "a", "b")["mae"]["pass"] is True
    from fusegrasp_models.evaluate import drop_copied_variants
    copied = drop_copied_variants({"a": dict(res["a"]), "v:a": dict(res["a"]), "v:b": dict(res["b"]),
                                   "w:a": {"s0": res["a"]["s0"], "s1": res["a"]["s0"]}})
    assert set(copied) == {"a", "v:b", "w:a"} and list(copied["w:a"]) == ["s1"]   # only exact copies of a seed go
    same = {"a": res["a"], "c": res["a"]}                             # δ1.05 = 100 % for both: a ceiling, not a win
    assert compare(seed_table(same), "a", "c")["d105"] == {"gain": 0.0, "two_spread": 0.0, "pass": None, "ceiling": True}
    from fusegrasp_models.evaluate import latent_use_m

    cvae = CameraCVAE().eval()
    assert latent_use_m(cvae, tiny) > 0
    with torch.no_grad():                                             # an encoder that outputs the prior's mean
        cvae.mu_head.weight.zero_()
        cvae.mu_head.bias.zero_()
    assert latent_use_m(cvae, tiny) == 0.0
    assert latent_use_m(build_model("unet"), tiny) is None
    figure(tiny, {"x": gt}, tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 1000


def test_evaluate_command_sets_a_labelled_variant_beside_its_study(tmp_path):
    import shutil

    from fusegrasp_models.data import load_set
    from fusegrasp_models.evaluate import main

    root = tmp_path / "tcg"
    shutil.copytree(Path(__file__).resolve().parents[2] / "tools" / "tests" / "fixtures" / "transcg_tiny", root)
    ds = load_set(root, "train", cache=False)
    for k, folder in enumerate((tmp_path / "study" / "seed0", tmp_path / "variant" / "seed0")):
        train_run(RunSpec(name="camera", kind="cvae", budget_s=None, epochs=1, batch=2, seed=k), ds, folder, max_steps=1)
    train_run(RunSpec(name="s1_cvae", kind="cvae", budget_s=None, epochs=1, batch=2), ds, tmp_path / "study" / "seed0",
              max_steps=1)
    shutil.copy(tmp_path / "study" / "seed0" / "s1_cvae.pt", tmp_path / "variant" / "seed0")   # the variant reuses it
    train_run(RunSpec(name="direct", kind="direct", budget_s=None, epochs=1, batch=2), ds, tmp_path / "study" / "seed0",
              max_steps=1)                                            # a radar model: the comparison sections run
    for name, init in (("fused_unfrozen", "s1_cvae"), ("wo_finetune", None)):   # the variant's FuseGrasp pair
        train_run(RunSpec(name=name, kind="fused", data="stage2", init=init, budget_s=None, epochs=1, batch=2),
                  ds, tmp_path / "variant" / "seed0", max_steps=1)
    out = tmp_path / "eval"
    assert main(["--test", str(root), "--split", "train", "--models", "camera,wo_radar,direct,fused_unfrozen,wo_finetune", "--out", str(out),
                 "--runs", str(tmp_path / "study" / "seed0"), f"v2@{tmp_path / 'variant' / 'seed[0-9]'}"]) == 0
    res = json.loads((out / "results.json").read_text())
    assert set(res) == {"sensor", "camera", "v2:camera", "wo_radar", "direct", "v2:fused_unfrozen",
                        "v2:wo_finetune"}                             # the copied stage-1 run once
    assert res["camera"]["seed0"]["all"]["rmse"] != res["v2:camera"]["seed0"]["all"]["rmse"]   # two models, not one twice
    tables = (out / "tables.md").read_text()
    assert "| v2:camera | 1 |" in tables
    assert "- all: direct vs camera: rmse " in tables                   # the criterion's verdicts
    assert re.search(r"- all: direct vs wo_radar: rmse [01]/1 \(", tables)   # and seed by seed
    assert "- all: v2:fused_unfrozen vs v2:wo_finetune: rmse " in tables   # two stages against w/o fine-tune within the variant
    assert "- all: v2:fused_unfrozen vs v2:camera: rmse " in tables        # and against its own-data baselines
    assert "- all: v2:fused_unfrozen vs camera: rmse " in tables           # beside the study's
    with pytest.raises(SystemExit, match="label"):
        main(["--test", str(root), "--split", "train", "--out", str(out), "--runs", f"a:b@{tmp_path}"])
    with pytest.raises(SystemExit, match="LABEL@"):                    # two studies' seed0 would overwrite each other
        main(["--test", str(root), "--split", "train", "--out", str(out), "--runs", str(tmp_path / "study" / "seed0"),
              str(tmp_path / "variant" / "seed0")])
    for missing in (f"v2@{tmp_path / 'variant' / 'seed9*'}", str(tmp_path / "study" / "seed1")):   # a typo is an error
        with pytest.raises(SystemExit, match="no such run folder"):
            main(["--test", str(root), "--split", "train", "--out", str(out), "--runs", missing])

    # stored results (seeds trained elsewhere) join the tables; the study's seed0 stored as seed10
    stored = json.loads((out / "results.json").read_text())
    moved = {m: {"seed10": per["seed0"]} for m, per in stored.items() if m != "sensor"}
    (tmp_path / "kept.json").write_text(json.dumps({"sensor": stored["sensor"], **moved}))
    out2 = tmp_path / "eval2"
    assert main(["--test", str(root), "--split", "train", "--models", "camera,direct", "--out", str(out2),
                 "--runs", str(tmp_path / "study" / "seed0"), "--with", str(tmp_path / "kept.json")]) == 0
    res2 = json.loads((out2 / "results.json").read_text())
    assert list(res2["camera"]) == ["seed0", "seed10"] and "wo_radar" not in res2    # --models filters stored ones too
    assert list(res2["v2:camera"]) == ["seed10"]
    assert "| camera | 2 |" in (out2 / "tables.md").read_text()
    assert main(["--test", str(root), "--split", "train", "--out", str(tmp_path / "eval3"),
                 "--with", str(out / "results.json")]) == 0                  # tables from stored results alone
    assert json.loads((tmp_path / "eval3" / "results.json").read_text())["camera"] == stored["camera"]
    with pytest.raises(SystemExit, match="counts once"):
        main(["--test", str(root), "--split", "train", "--out", str(out2), "--runs", str(tmp_path / "study" / "seed0"),
              "--with", str(out / "results.json")])
    radar_only = json.loads(json.dumps(stored))
    radar_only["sensor"]["-"]["data_sha256"] = "0" * 16                  # same depth, other radar inputs
    stored["sensor"]["-"]["all"]["rmse"] *= 1.01                             # another test set's results
    for name, bad in (("other.json", stored), ("radar.json", radar_only)):
        (tmp_path / name).write_text(json.dumps(bad))
        with pytest.raises(SystemExit, match="other test data"):
            main(["--test", str(root), "--split", "train", "--out", str(out2), "--with", str(tmp_path / name)])
    unstamped = json.loads(json.dumps(radar_only))
    del unstamped["sensor"]["-"]["data_sha256"]                           # written without a fingerprint
    (tmp_path / "unstamped.json").write_text(json.dumps(unstamped))
    with pytest.raises(SystemExit, match="no input fingerprint"):
        main(["--test", str(root), "--split", "train", "--out", str(out2), "--with", str(tmp_path / "unstamped.json")])
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(SystemExit, match="bad.json: not an evaluation"):
        main(["--test", str(root), "--split", "train", "--out", str(out2), "--with", str(tmp_path / "bad.json")])


def test_load_set_reads_the_height_channel_and_refuses_a_partial_one(tmp_path):
    import shutil

    from fusegrasp_models.data import load_set
    from fusegrasp_sim.dataset.io import write_radar_height

    root = tmp_path / "tcg"
    shutil.copytree(Path(__file__).resolve().parents[2] / "tools" / "tests" / "fixtures" / "transcg_tiny", root)
    assert load_set(root, "train", cache=False).radar_height is None
    with pytest.raises(ValueError, match="no test views"):       # e.g. evaluate --split test on a training set
        load_set(root, "test", cache=False)
    write_radar_height(root / "scene1" / "0", np.full((120, 160), 0.05, np.float32))
    with pytest.raises(ValueError, match="scene1/1: no radar_height1.npy"):
        load_set(root, "train", cache=False)
    from fusegrasp_sim.dataset.io import write_radar_planes

    (root / "scene1" / "0" / "radar_height1.npy").unlink()
    write_radar_planes(root / "scene1" / "0", np.ones((5, 120, 160)), [0.03, 0.06, 0.09, 0.12, 0.15])
    with pytest.raises(ValueError, match="scene1/1: no radar_planes1.npz"):
        load_set(root, "train", cache=False)


def test_set_cache_is_written_whole_or_not_at_all(tmp_path, monkeypatch):
    import shutil

    from fusegrasp_models.data import load_set

    root = tmp_path / "tcg"
    shutil.copytree(Path(__file__).resolve().parents[2] / "tools" / "tests" / "fixtures" / "transcg_tiny", root)

    def crash(path, **arrays):                     # dies part-way through writing
        Path(path).write_bytes(b"PK\x03\x04 half an npz")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez", crash)
    with pytest.raises(KeyboardInterrupt):
        load_set(root, "train")
    assert list((root / "_cache").iterdir()) == []            # nothing under any name the loader reads
    monkeypatch.undo()
    ds = load_set(root, "train")
    cached = sorted((root / "_cache").iterdir())
    assert [p.name for p in cached] == [f"depthset-train-{len(ds)}.npz"]
    again = load_set(root, "train")                          # read back from the cache
    assert np.array_equal(again.gt_mm, ds.gt_mm) and again.meta == ds.meta
