"""The grasp network: its targets, the stride-1 last layer as a convolution (the same map as GR-ConvNet's
transposed convolution), a few training steps, the ONNX export through the host loader (parity, manifest)
and a model of the wrong kind refused."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from fusegrasp.grasp import decode_maps, load_grasp_model
from fusegrasp.infer import ModelError
from fusegrasp_models.grasp import (WIDTH_SCALE_PX, GRConvNet, GraspNetConfig, export_grasp_onnx, grasp_parity,
                                    load_grasp_checkpoint, synthetic_grasp_set, targets, train)

torch.set_num_threads(1)


def test_targets_fill_the_central_third_with_the_angle_and_opening():
    t = targets(np.array([[160.0, 120.0, math.radians(90), 30.0, 12.0]]), (240, 320))
    q = t[0] > 0
    rows, cols = np.nonzero(q)
    assert 9 <= rows.max() - rows.min() + 1 <= 12          # 30 / 3 along v (the closing direction)
    assert 11 <= cols.max() - cols.min() + 1 <= 14         # the jaw's 12 px across
    assert np.allclose(t[1][q], -1) and np.allclose(t[2][q], 0, atol=1e-6)      # cos 2θ, sin 2θ of 90°
    assert np.allclose(t[3][q], 30 / WIDTH_SCALE_PX)
    assert not t[:, ~q].any()


def test_the_stride1_layer_is_a_convolution_equal_to_the_transposed_one():
    net = GRConvNet()
    assert not any(isinstance(m, torch.nn.ConvTranspose2d) and m.stride == (1, 1) for m in net.modules())
    g = torch.Generator().manual_seed(0)
    ct = torch.nn.ConvTranspose2d(4, 3, 9, 1, 4)
    conv = torch.nn.Conv2d(4, 3, 9, 1, 9 - 1 - 4)
    with torch.no_grad():
        conv.weight.copy_(ct.weight.flip(2, 3).transpose(0, 1))
        conv.bias.copy_(ct.bias)
        x = torch.rand(1, 4, 24, 32, generator=g)
        assert torch.allclose(ct(x), conv(x), atol=1e-5)


def test_training_steps_export_and_parity(tmp_path):
    ds = synthetic_grasp_set(6, np.random.default_rng(0))
    ck = train(ds, tmp_path / "run", steps=6, batch=2, cfg=GraspNetConfig(channels=4, residual_blocks=1),
               crop=(96, 64), progress=False)
    assert np.isfinite(ck["loss_last"]) and ck["steps"] == 6
    net, ck2 = load_grasp_checkpoint(tmp_path / "run" / "grasp.pt")
    assert ck2["seed"] == 0
    man = export_grasp_onnx(net, tmp_path / "g.onnx", card={"steps": 6})
    assert man["width_scale_px"] == WIDTH_SCALE_PX and man["gripper"]["pad_width_m"] > 0
    assert grasp_parity(net, tmp_path / "g.onnx") < 1e-4
    import onnx

    ops = {n.op_type for n in onnx.load(str(tmp_path / "g.onnx")).graph.node}
    assert "Conv" in ops and "ConvTranspose" in ops      # the two stride-2 up-samplings stay transposed
    gm = load_grasp_model(tmp_path / "g.onnx")
    d = ds.depth_gt_mm[0].astype(np.float32) / 1000
    maps = gm.predict_one(d, ds.rgb[0])
    assert set(maps) == {"quality", "cos2t", "sin2t", "width"} and maps["quality"].shape == (240, 320)
    K = np.array([[306.0, 0, 159.5], [0, 306.0, 119.5], [0, 0, 1]])
    for c in decode_maps(maps["quality"], maps["cos2t"], maps["sin2t"], maps["width"], width_scale_px=gm.width_scale_px,
                         depth_m=d, K=K, threshold=-np.inf):
        assert -math.pi / 2 < c.rect[2] <= math.pi / 2 and c.rect[3] >= 1 and c.rect[4] > 0
    with pytest.raises(ValueError, match="shape"):
        gm.predict(np.zeros((1, 1, 120, 160), np.float32), np.zeros((1, 3, 120, 160), np.float32))
    # a checksum that does not match, a manifest of another format
    m = json.loads((tmp_path / "g.json").read_text())
    (tmp_path / "g.json").write_text(json.dumps(dict(m, sha256="0" * 64)))
    with pytest.raises(ModelError, match="sha256"):
        load_grasp_model(tmp_path / "g.onnx")
    (tmp_path / "g.json").write_text(json.dumps(dict(m, format="fusegrasp-depth-model/1")))
    with pytest.raises(ModelError, match="depth model"):
        load_grasp_model(tmp_path / "g.onnx")
