"""The grasp network: a GR-ConvNet-style generative residual network (Kumra et al. 2020), its training
targets from the grasp labels, training on CPU, and the ONNX export with its manifest.

Network (:class:`GRConvNet`): depth then RGB in (4 channels, the host's ``fusegrasp.grasp.grasp_inputs``),
a 9 × 9 conv, two 4 × 4 stride-2 convs, five residual blocks at ÷4, two 4 × 4 stride-2 transposed convs
back to full size, a last 9 × 9 layer, and four 1 × 1 heads: quality, cos 2θ, sin 2θ, opening. Unlike
GR-ConvNet, (a) the last 9 × 9 layer is a stride-1 *convolution*: a stride-1 transposed convolution is
the same map (its kernel flipped, padding k − 1 − p) and onnxruntime runs the convolution in a fraction
of the memory; (b) ``channels`` (default 8, GR-ConvNet 32) is sized for CPU training in minutes;
(c) the heads are 1 × 1 (GR-ConvNet's 2 × 2 heads shift the output by half a pixel).

Targets (GR-ConvNet's / GG-CNN's): inside each label rectangle's central third along the closing
direction (full jaw width), quality 1, cos 2θ, sin 2θ and the opening ÷ :data:`WIDTH_SCALE_PX`; the
same constant is written into the manifest and the host multiplies by it (GR-ConvNet's published
post-processing multiplies by another constant than it divided by). Loss: smooth L1 on the quality
over the image, and on the angle and opening maps over the labelled pixels only (GR-ConvNet: all four
over the image; the small regions of rim pinches then count for almost nothing).
Training sees the ground-truth depth with 1 mm noise, random flips and random 160 × 128 crops (the net
is fully convolutional; inference runs at 320 × 240).

    python -m fusegrasp_models.grasp train --data datasets/grasptrain --out out/grasp/seed0 --seed 0 --steps 600
    python -m fusegrasp_models.grasp export --ckpt out/grasp/seed0/grasp.pt --out host/fusegrasp/models/grasp.onnx
"""
from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
import torch.nn.functional as F

from fusegrasp.grasp import GRIPPER, grasp_inputs, rect_corners
from fusegrasp.grasp.model import DEPTH_SCALE_M, GRASP_INPUTS, GRASP_MANIFEST_FORMAT, GRASP_OUTPUTS
from fusegrasp.infer.preprocess import IMAGE_SIZE
from fusegrasp.infer.runtime import sha256_file

__all__ = ["GraspNetConfig", "GRConvNet", "GraspSet", "load_grasp_set", "synthetic_grasp_set", "targets", "train",
           "load_grasp_checkpoint", "export_grasp_onnx", "grasp_parity", "WIDTH_SCALE_PX", "main"]

#: the opening target's unit (px at 320 × 240): openings of up to 80 mm at 0.6 m are about 40 px, a rim
#: pinch's about 10 px
WIDTH_SCALE_PX = 25.0


@dataclass
class GraspNetConfig:
    channels: int = 8
    residual_blocks: int = 5

    def to_dict(self) -> dict:
        return asdict(self)


def _cbr(i, o, k, s, p):
    return nn.Sequential(nn.Conv2d(i, o, k, s, p, bias=False), nn.BatchNorm2d(o), nn.ReLU(inplace=True))


class _Residual(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.a = _cbr(c, c, 3, 1, 1)
        self.b = nn.Sequential(nn.Conv2d(c, c, 3, 1, 1, bias=False), nn.BatchNorm2d(c))

    def forward(self, x):
        return F.relu(x + self.b(self.a(x)))


class GRConvNet(nn.Module):
    """(depth (B, 1, H, W), rgb (B, 3, H, W)) → dict of quality, cos2t, sin2t, width, each (B, 1, H, W);
    H and W multiples of 4."""

    def __init__(self, cfg: GraspNetConfig | None = None):
        super().__init__()
        self.cfg = cfg or GraspNetConfig()
        c = self.cfg.channels
        self.enc = nn.Sequential(_cbr(4, c, 9, 1, 4), _cbr(c, 2 * c, 4, 2, 1), _cbr(2 * c, 4 * c, 4, 2, 1))
        self.res = nn.Sequential(*[_Residual(4 * c) for _ in range(self.cfg.residual_blocks)])
        self.dec = nn.Sequential(nn.ConvTranspose2d(4 * c, 2 * c, 4, 2, 1, bias=False), nn.BatchNorm2d(2 * c),
                                 nn.ReLU(inplace=True), nn.ConvTranspose2d(2 * c, c, 4, 2, 1, bias=False),
                                 nn.BatchNorm2d(c), nn.ReLU(inplace=True),
                                 nn.Conv2d(c, c, 9, 1, 4), nn.ReLU(inplace=True))      # stride 1: a conv, not a transposed conv
        self.heads = nn.Conv2d(c, 4, 1)

    def forward(self, depth, rgb):
        y = self.heads(self.dec(self.res(self.enc(torch.cat([depth, rgb], 1)))))
        return {k: y[:, i:i + 1] for i, k in enumerate(GRASP_OUTPUTS)}


class _Graph(nn.Module):
    def __init__(self, net):
        super().__init__()
        self.net = net.eval()

    def forward(self, depth, rgb):
        o = self.net(depth, rgb)
        return tuple(o[k] for k in GRASP_OUTPUTS)


# ---------------------------------------------------------------- data


@dataclass
class GraspSet:
    """N views in memory at 320 × 240: ``rgb`` (N, 240, 320, 3) uint8, ``depth_gt_mm`` / ``depth_mm``
    (N, 240, 320) uint16, ``rects`` (list of (k, 5) arrays at 320 × 240), ``meta`` (path, lighting,
    labels)."""
    rgb: np.ndarray
    depth_gt_mm: np.ndarray
    depth_mm: np.ndarray
    rects: list
    meta: list

    def __len__(self):
        return len(self.rgb)


def load_grasp_set(root, split: str = "train", limit: int | None = None) -> GraspSet:
    """A generated set's views with their ``grasps1.json`` (``fusegrasp dataset add-grasps`` for older sets)."""
    from fusegrasp_sim.dataset import read_view, scan_dataset
    from fusegrasp_sim.dataset.grasps import GRASPS_FILE, scale_labels

    views, intr, problems = scan_dataset(root, split)
    if problems:
        raise ValueError(f"{root}: {problems[0]}")
    views = views[:limit] if limit else views
    W, H = IMAGE_SIZE
    n = len(views)
    if not n:
        raise ValueError(f"{root}: no {split} views")
    rgb = np.zeros((n, H, W, 3), np.uint8)
    gt = np.zeros((n, H, W), np.uint16)
    raw = np.zeros((n, H, W), np.uint16)
    rects, meta = [], []
    for i, v in enumerate(views):
        f = Path(v) / GRASPS_FILE
        if not f.is_file():
            raise ValueError(f"{f}: missing (run `fusegrasp dataset add-grasps {root}`)")
        g = json.loads(f.read_text())
        s = read_view(v, intr, size=IMAGE_SIZE)
        rgb[i] = s["rgb"]
        gt[i] = np.clip(np.round(s["depth_gt"] * 1000), 0, 65535)
        raw[i] = np.clip(np.round(s["depth"] * 1000), 0, 65535)
        rects.append(scale_labels(g, IMAGE_SIZE))
        meta.append({"path": str(v), "lighting": s.get("labels", {}).get("lighting")})
    return GraspSet(rgb, gt, raw, rects, meta)


def synthetic_grasp_set(n: int, rng: np.random.Generator) -> GraspSet:
    """A tiny set for tests: cylinders (discs in depth) on a table at 0.6 m, each labelled across its body."""
    W, H = IMAGE_SIZE
    v, u = np.mgrid[0:H, 0:W]
    rgb = np.zeros((n, H, W, 3), np.uint8)
    gt = np.full((n, H, W), 600, np.uint16)
    rects = []
    for i in range(n):
        rr = []
        rgb[i] = rng.integers(90, 110, 3)
        for _ in range(int(rng.integers(1, 3))):
            cx, cy, r = rng.uniform(60, W - 60), rng.uniform(50, H - 50), rng.uniform(8, 16)
            m = (u - cx) ** 2 + (v - cy) ** 2 < r * r
            gt[i][m] = int(600 - rng.uniform(50, 120))
            rgb[i][m] = (160, 170, 180)
            rr += [[cx, cy, a, 2 * r + 6, 10.0] for a in np.linspace(-np.pi / 3, np.pi / 2, 6)]
        rects.append(np.asarray(rr, float))
    return GraspSet(rgb, gt, gt.copy(), rects, [{"path": f"synthetic{i}", "lighting": None} for i in range(n)])


def targets(rects: np.ndarray, shape) -> np.ndarray:
    """(4, H, W) float32 maps: quality, cos 2θ, sin 2θ, opening ÷ WIDTH_SCALE_PX inside each rectangle's
    central third (GG-CNN's drawing order: a later rectangle overwrites an earlier one)."""
    import cv2

    H, W = shape
    t = np.zeros((4, H, W), np.float32)
    for r in np.asarray(rects, float).reshape(-1, 5):
        mask = np.zeros((H, W), np.uint8)
        cv2.fillPoly(mask, [np.round(rect_corners((r[0], r[1], r[2], r[3] / 3, r[4]))).astype(np.int32)], 1)
        m = mask.astype(bool)
        t[0][m] = 1.0
        t[1][m] = np.cos(2 * r[2])
        t[2][m] = np.sin(2 * r[2])
        t[3][m] = r[3] / WIDTH_SCALE_PX
    return t


def _flip_rects(r: np.ndarray, W: int, H: int, lr: bool, ud: bool) -> np.ndarray:
    r = r.copy()
    if lr:
        r[:, 0] = W - 1 - r[:, 0]
        r[:, 2] = -r[:, 2]
    if ud:
        r[:, 1] = H - 1 - r[:, 1]
        r[:, 2] = -r[:, 2]
    return r


def make_batch(ds: GraspSet, idx, rng: np.random.Generator, *, crop=(160, 128), augment: bool = True,
               noise_m: float = 0.001):
    """Inputs and targets of views ``idx``: (depth, rgb, target) tensors, GT depth + noise, flips, crops."""
    W, H = IMAGE_SIZE
    cw, ch = crop if crop else (W, H)
    ds_, rs_, ts_ = [], [], []
    for i in idx:
        d = ds.depth_gt_mm[i].astype(np.float32) / 1000
        d = np.where(d > 0, d + rng.normal(0, noise_m, d.shape).astype(np.float32), 0)
        x = grasp_inputs(d, ds.rgb[i])
        r = ds.rects[i]
        lr, ud = (bool(rng.random() < 0.5), bool(rng.random() < 0.5)) if augment else (False, False)
        t = targets(_flip_rects(r, W, H, lr, ud) if len(r) else r, (H, W))
        dep, col = x["depth"], x["rgb"]
        if lr:
            dep, col = dep[..., ::-1], col[..., ::-1]
        if ud:
            dep, col = dep[:, ::-1], col[:, ::-1]
        u0 = int(rng.integers(0, W - cw + 1)) if cw < W else 0
        v0 = int(rng.integers(0, H - ch + 1)) if ch < H else 0
        sl = (slice(None), slice(v0, v0 + ch), slice(u0, u0 + cw))
        ds_.append(np.ascontiguousarray(dep[sl]))
        rs_.append(np.ascontiguousarray(col[sl]))
        ts_.append(t[sl])
    return (torch.from_numpy(np.stack(ds_)), torch.from_numpy(np.stack(rs_)), torch.from_numpy(np.stack(ts_)))


def grasp_loss(out: dict, t: torch.Tensor) -> torch.Tensor:
    """Smooth L1 on the quality everywhere, and on cos 2θ, sin 2θ and the opening where a label is drawn
    (their mean over those pixels): elsewhere they carry no meaning, and an average over the whole image
    lets the small regions of rim pinches count for almost nothing."""
    m = t[:, :1] > 0
    loss = F.smooth_l1_loss(out["quality"], t[:, :1])
    if m.any():
        for i, k in enumerate(list(GRASP_OUTPUTS)[1:], start=1):
            loss = loss + F.smooth_l1_loss(out[k][m], t[:, i:i + 1][m])
    return loss


# ---------------------------------------------------------------- training


def train(ds: GraspSet, out_dir, *, seed: int = 0, steps: int = 600, batch: int = 8, lr: float = 1e-3,
          cfg: GraspNetConfig | None = None, crop=(160, 128), progress: bool = True, data: str = "") -> dict:
    """Train from scratch for ``steps`` Adam steps (lr halved at 60 % and 85 %); writes ``grasp.pt``."""
    from tqdm import tqdm

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    net = GRConvNet(cfg)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.MultiStepLR(opt, [int(0.6 * steps), int(0.85 * steps)], 0.5)
    t0 = time.process_time()
    losses = []
    order = rng.permutation(len(ds))
    pos = 0
    net.train()
    for _ in tqdm(range(steps), desc=f"grasp seed {seed}", unit="step", disable=not progress):
        if pos + batch > len(order):
            order, pos = rng.permutation(len(ds)), 0
        idx = order[pos:pos + batch]
        pos += batch
        d, c, t = make_batch(ds, idx, rng, crop=crop)
        loss = grasp_loss(net(d, c), t)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        losses.append(float(loss.detach()))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ck = {"state": net.state_dict(), "cfg": net.cfg.to_dict(), "seed": seed, "steps": steps, "batch": batch, "lr": lr,
          "crop": list(crop) if crop else None, "cpu_s": time.process_time() - t0, "train_views": len(ds), "data": data,
          "loss_first": float(np.mean(losses[:20])), "loss_last": float(np.mean(losses[-20:])),
          "width_scale_px": WIDTH_SCALE_PX}
    torch.save(ck, out / "grasp.pt")
    return ck


def load_grasp_checkpoint(path) -> tuple[GRConvNet, dict]:
    ck = torch.load(path, map_location="cpu", weights_only=False)
    net = GRConvNet(GraspNetConfig(**ck["cfg"]))
    net.load_state_dict(ck["state"])
    return net.eval(), ck


# ---------------------------------------------------------------- export


_IO_DOCS = {"depth": ("normalised depth", f"metres, holes filled from the nearest valid pixel, minus the image median, "
                                          f"÷ {DEPTH_SCALE_M} m, clipped to ±1 (fusegrasp.grasp.grasp_inputs)"),
            "rgb": ("sRGB / 255", "uint8 RGB divided by 255 → [0, 1]"),
            "quality": ("1", "grasp quality, ≈ 0…1"), "cos2t": ("1", "cos 2θ"), "sin2t": ("1", "sin 2θ"),
            "width": ("width_scale_px", "opening in pixels ÷ width_scale_px")}


def export_grasp_onnx(net: GRConvNet, path, *, name: str = "grasp", card: dict | None = None, opset: int = 17) -> dict:
    """Export the eval graph (dynamic batch) to ``path`` and write its manifest (``.json``) beside it."""
    import warnings

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    W, H = IMAGE_SIZE
    ex = (torch.zeros(1, 1, H, W), torch.zeros(1, 3, H, W))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(_Graph(net), ex, str(path), input_names=list(GRASP_INPUTS), output_names=list(GRASP_OUTPUTS),
                          dynamic_axes={k: {0: "N"} for k in list(GRASP_INPUTS) + list(GRASP_OUTPUTS)},
                          opset_version=opset, dynamo=False, do_constant_folding=True)
    doc = lambda k, shape: {"name": k, "shape": shape, "dtype": "float32", "units": _IO_DOCS[k][0],   # noqa: E731
                            "normalisation": _IO_DOCS[k][1]}
    man = {"format": GRASP_MANIFEST_FORMAT, "name": name, "onnx": path.name, "sha256": sha256_file(path),
           "bytes": path.stat().st_size, "opset": opset,
           "inputs": [doc(k, s) for k, s in GRASP_INPUTS.items()], "outputs": [doc(k, s) for k, s in GRASP_OUTPUTS.items()],
           "width_scale_px": WIDTH_SCALE_PX, "depth_scale_m": DEPTH_SCALE_M, "gripper": GRIPPER.to_dict(),
           "net": net.cfg.to_dict(), "parameters": int(sum(p.numel() for p in net.parameters())),
           "preprocess": "fusegrasp.grasp.grasp_inputs", **({"card": card} if card else {})}
    path.with_suffix(".json").write_text(json.dumps(man, indent=1))
    return man


def grasp_parity(net: GRConvNet, onnx_path, *, seed: int = 0) -> float:
    """Max |torch − onnxruntime| over the four maps on a random image, through the host loader."""
    from fusegrasp.grasp import load_grasp_model

    rng = np.random.default_rng(seed)
    W, H = IMAGE_SIZE
    x = grasp_inputs(rng.uniform(0.45, 0.6, (H, W)).astype(np.float32), rng.integers(0, 255, (H, W, 3), dtype=np.uint8))
    d, c = torch.from_numpy(x["depth"][None]), torch.from_numpy(x["rgb"][None])
    with torch.no_grad():
        ref = net.eval()(d, c)
    got = load_grasp_model(onnx_path).predict(d.numpy(), c.numpy())
    return max(float(np.abs(ref[k].numpy()[:, 0] - got[k]).max()) for k in GRASP_OUTPUTS)


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m fusegrasp_models.grasp", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train")
    t.add_argument("--data", required=True, help="generated set with grasps1.json (training objects)")
    t.add_argument("--out", required=True)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--steps", type=int, default=600)
    t.add_argument("--batch", type=int, default=8)
    t.add_argument("--channels", type=int, default=8)
    t.add_argument("--limit", type=int)
    e = sub.add_parser("export")
    e.add_argument("--ckpt", required=True)
    e.add_argument("--out", required=True)
    e.add_argument("--name", default="grasp")
    e.add_argument("--results", help="grasp_eval results.json (metrics for the card)")
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    if a.cmd == "train":
        ds = load_grasp_set(a.data, limit=a.limit)
        ck = train(ds, a.out, seed=a.seed, steps=a.steps, batch=a.batch, cfg=GraspNetConfig(channels=a.channels),
                   data=str(a.data))
        print(f"{a.out}/grasp.pt: {ck['steps']} steps on {ck['train_views']} views, {ck['cpu_s']:.0f} CPU-s, "
              f"loss {ck['loss_first']:.4f} → {ck['loss_last']:.4f}")
        return 0
    net, ck = load_grasp_checkpoint(a.ckpt)
    card = {k: ck[k] for k in ("seed", "steps", "batch", "lr", "crop", "cpu_s", "train_views", "data", "loss_first",
                               "loss_last")}
    man = export_grasp_onnx(net, a.out, name=a.name, card=card)
    err = grasp_parity(net, a.out)
    from fusegrasp.grasp.bench import bench_grasp_model

    b = bench_grasp_model(a.out)
    metrics = json.loads(Path(a.results).read_text()) if a.results else None
    Path(a.out).with_suffix(".md").write_text(_card(a.name, man, ck, err, b, metrics))
    print(f"wrote {a.out} (+ .json, .md); parity max |Δ| = {err:.2e}; {b['median_ms']:.1f} ms, {b['peak_rss_mb']:.0f} MB")
    return 0


def _card(name, man, ck, parity_err, bench, metrics) -> str:
    lines = [f"# Model card: {name}", "",
             f"ONNX `{man['onnx']}` ({man['bytes'] / 1e6:.2f} MB, {man['parameters']:,} parameters, sha256 "
             f"`{man['sha256'][:16]}…`): GR-ConvNet-style grasp network (docs/grasp.md), inputs `depth` "
             "[N, 1, 240, 320] (normalised: `fusegrasp.grasp.grasp_inputs`) and `rgb` [N, 3, 240, 320]; outputs "
             f"`quality`, `cos2t`, `sin2t`, `width` (× {man['width_scale_px']:g} px = the opening).", "",
             "## Training", "",
             f"{ck['steps']} Adam steps (lr {ck['lr']:g}, halved at 60 % and 85 %), batch {ck['batch']}, random "
             f"{ck['crop']} crops and flips, ground-truth depth + 1 mm noise, on {ck['train_views']} views of "
             f"`{ck['data']}` (training objects only); {ck['cpu_s']:.0f} CPU-s, one thread; seed {ck['seed']}; "
             f"loss {ck['loss_first']:.4f} → {ck['loss_last']:.4f}.", "",
             f"ONNX vs torch: max |Δ| = {parity_err:.2e} over the four maps (onnxruntime via the host loader).",
             f"Inference (onnxruntime, 1 thread): {bench['median_ms']:.1f} ms median per 320 × 240 frame, peak RSS "
             f"{bench['peak_rss_mb']:.0f} MB."]
    if metrics:
        lines += ["", "## Held-out test objects", "", metrics.get("table_md", "")]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())
