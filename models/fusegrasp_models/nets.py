"""Depth networks (PyTorch): the FuseGrasp CVAE with radar fusion (paper §III-B, Table I) and the
baselines it is compared with (direct fusion, a DFNet-style U-Net).

Every network takes the host's inputs (``fusegrasp.infer.preprocess``), all float32:
``rgb`` (B, 3, 240, 320) in [0, 1], ``depth`` (B, 1, 240, 320) metres (0 = none), ``radar``
(B, 1, 120, 160) in [0, 1], ``radar_mask`` (B, 1, 120, 160) in {0, 1}, ``radar_height`` (B, 1, 120, 160)
metres above the table of the radar's top echo (0 = none; used where ``NetConfig.radar_height``),
``radar_planes`` (B, P, 120, 160) the z-stack's focus planes in [0, 1] (used where
``NetConfig.radar_planes`` = P), ``radar_top_depth`` (B, 1, 120, 160) the camera depth of each radar top
(m, 0 = none; used where ``NetConfig.radar_blend``); and returns a dict with
``depth`` (B, 1, 240, 320) in metres and, for the CVAE, ``mu`` / ``logvar`` (B, 128, 15, 20).

Depth normalisation inside the graph: the raw depth enters as ``(d − centre) / scale`` where it is
> 0, else 0, plus a validity channel; the output is ``lo + (hi − lo) · sigmoid(x)``, so predictions
stay inside the configured output range (default 0.25…0.70 m, wider than the loss's valid range).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn
import torch.nn.functional as F

__all__ = ["NetConfig", "conv_block", "deconv_block", "CameraCVAE", "RadarEncoder", "DecoderCorrection", "RadarBlend",
           "FuseGraspNet", "DirectFusionNet", "UNetDFNet", "build_model", "MODEL_KINDS"]


@dataclass
class NetConfig:
    """Normalisation and channel choices shared by the networks.

    Attributes
    ----------
    depth_centre_m, depth_scale_m : input depth normalisation ``(d − centre) / scale``
    out_lo_m, out_hi_m : output range of the sigmoid head (metres)
    use_rgb, use_depth : camera inputs the encoder sees (ablations w/o RGB, w/o depth)
    latent : latent channels (Table I: 128)
    radar_height : the radar encoders also see the radar's top-height channel (÷ ``radar_height_scale_m``,
        clipped to 0…1): the magnitude says where objects stand, this channel how tall they are
    decoder_fusion : FuseGrasp only. 0 = the paper (the radar corrects the latent alone); k = 1…3: the
        radar also corrects the decoder's activations after its first k blocks (30 × 40, 60 × 80,
        120 × 160), each through a zero-initialised residual, so stage 2 still starts equal to stage 1.
        A deviation from the paper: a 15 × 20 latent cannot carry a per-pixel height.
    radar_planes : the radar encoders also see this many focus planes of the radar's z-stack (the
        ``radar_planes`` input: each plane's magnitude, normalised like ``radar``), so they can learn
        the height themselves instead of reading the hand-made top map; 0 = none
    radar_blend : FuseGrasp only, needs ``decoder_fusion`` = 3 and ``radar_height`` (not the paper).
        Where the radar has a top, the output moves towards the depth that top implies (the
        ``radar_top_depth`` input: ``fusegrasp.infer.radar_top_depth``, from the camera's pose) by a
        per-pixel weight in (−1, 1) learnt from the decoder's last features, the radar's 120 × 160
        features and both depths (zero-initialised: stage 2 still starts at the stage-1 model). The
        radar's height reaches the output without passing through a learnt mapping, so a top of a
        height the training set never had still lands where it is. ``radar_blend_gain``: see
        :class:`RadarBlend`.
    """
    depth_centre_m: float = 0.5
    depth_scale_m: float = 0.1
    out_lo_m: float = 0.25
    out_hi_m: float = 0.70
    use_rgb: bool = True
    use_depth: bool = True
    latent: int = 128
    radar_height: bool = False
    radar_height_scale_m: float = 0.16
    decoder_fusion: int = 0
    radar_planes: int = 0
    radar_blend: bool = False
    radar_blend_gain: float = 10.0

    def to_dict(self) -> dict:
        return asdict(self)


def conv_block(cin: int, cout: int, stride: int) -> nn.Sequential:
    """3 × 3 convolution (padding 1) – batch norm – ReLU (Table I's [3, stride, 1])."""
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


def deconv_block(cin: int, cout: int) -> nn.Sequential:
    """3 × 3 transposed convolution at stride 2 (padding 1, output padding 1: doubles H and W) – BN – ReLU."""
    return nn.Sequential(nn.ConvTranspose2d(cin, cout, 3, 2, 1, output_padding=1, bias=False), nn.BatchNorm2d(cout),
                         nn.ReLU(inplace=True))


def camera_channels(cfg: NetConfig, rgb, depth) -> torch.Tensor:
    """Encoder input: RGB (3, if used), normalised depth and its validity (2, if used)."""
    parts = []
    if cfg.use_rgb:
        parts.append(rgb)
    if cfg.use_depth:
        valid = (depth > 0).to(depth.dtype)
        parts += [(depth - cfg.depth_centre_m) / cfg.depth_scale_m * valid, valid]
    if not parts:
        raise ValueError("the camera encoder needs RGB or depth")
    return torch.cat(parts, 1)


def n_camera_channels(cfg: NetConfig) -> int:
    return 3 * cfg.use_rgb + 2 * cfg.use_depth


def radar_channels(cfg: NetConfig, radar, radar_mask, radar_height=None, radar_planes=None) -> torch.Tensor:
    """Radar encoder input: magnitude, (if ``cfg.radar_height``) normalised top height, (if
    ``cfg.radar_planes``) the focus planes' magnitudes, validity."""
    parts = [radar * radar_mask]
    if cfg.radar_height:
        if radar_height is None:
            raise ValueError("this network takes a radar_height input (NetConfig.radar_height)")
        parts.append((radar_height / cfg.radar_height_scale_m).clamp(0, 1) * radar_mask)
    if cfg.radar_planes:
        if radar_planes is None or radar_planes.shape[1] != cfg.radar_planes:
            got = None if radar_planes is None else tuple(radar_planes.shape)
            raise ValueError(f"this network takes a radar_planes input of {cfg.radar_planes} planes, got {got}")
        parts.append(radar_planes * radar_mask)
    return torch.cat(parts + [radar_mask], 1)


def n_radar_channels(cfg: NetConfig) -> int:
    return 2 + cfg.radar_height + cfg.radar_planes


def depth_head(x, cfg: NetConfig):
    return cfg.out_lo_m + (cfg.out_hi_m - cfg.out_lo_m) * torch.sigmoid(x)


class CameraCVAE(nn.Module):
    """Camera encoder E_c, CVAE latent and decoder D_c after Table I.

    Encoder 8-16-32-64 (strides 1, 2, 2, 2), latent layer 128 at stride 2 (÷16: 240 × 320 → 15 × 20)
    with 1 × 1 heads for the mean and the log-variance; decoder 64-32-16-4 (transposed, stride 2) and
    a final 1-channel 3 × 3 convolution at stride 1 (no BN/ReLU: it is the depth head's logit).
    """

    def __init__(self, cfg: NetConfig | None = None):
        super().__init__()
        self.cfg = cfg or NetConfig()
        c = self.cfg
        self.encoder = nn.Sequential(conv_block(n_camera_channels(c), 8, 1), conv_block(8, 16, 2),
                                     conv_block(16, 32, 2), conv_block(32, 64, 2), conv_block(64, c.latent, 2))
        self.mu_head = nn.Conv2d(c.latent, c.latent, 1)
        self.logvar_head = nn.Conv2d(c.latent, c.latent, 1)
        self.decoder = nn.Sequential(deconv_block(c.latent, 64), deconv_block(64, 32), deconv_block(32, 16),
                                     deconv_block(16, 4), nn.Conv2d(4, 1, 3, 1, 1))

    def encode(self, rgb, depth):
        """(mu, logvar), each (B, latent, H/16, W/16)."""
        h = self.encoder(camera_channels(self.cfg, rgb, depth))
        return self.mu_head(h), self.logvar_head(h)

    def decode(self, z):
        """Depth in metres (B, 1, H, W) from a latent sample."""
        return depth_head(self.decoder(z), self.cfg)

    @staticmethod
    def sample(mu, logvar, generator: torch.Generator | None, training: bool):
        """Reparameterised sample ``mu + exp(logvar / 2) · ε`` in training, the mean otherwise."""
        if not training:
            return mu
        eps = torch.randn(mu.shape, generator=generator, dtype=mu.dtype, device=mu.device)
        return mu + torch.exp(0.5 * logvar.clamp(-20, 10)) * eps

    def forward(self, rgb, depth, radar=None, radar_mask=None, radar_height=None, radar_planes=None, generator=None,
                sample: bool | None = None, radar_top_depth=None):
        mu, logvar = self.encode(rgb, depth)
        z = self.sample(mu, logvar, generator, self.training if sample is None else sample)
        return {"depth": self.decode(z), "mu": mu, "logvar": logvar}


class RadarEncoder(nn.Module):
    """Radar encoder E_r: fewer blocks than E_c; the radar channels (:func:`radar_channels`, 120 × 160)
    down-sampled ÷8 to the latent's 15 × 20 (16-32-64 at stride 2), then a 1 × 1 projection to
    ``latent`` channels. With ``cfg.decoder_fusion`` = 3 a stride-1 block (8 channels) keeps the
    120 × 160 scale for the decoder's finest correction and the radar blend."""

    def __init__(self, cfg: NetConfig):
        super().__init__()
        self.cfg = cfg
        self.net = nn.Sequential(conv_block(n_radar_channels(cfg), 16, 2), conv_block(16, 32, 2),
                                 conv_block(32, 64, 2), nn.Conv2d(64, cfg.latent, 1))
        if cfg.decoder_fusion >= 3:
            self.full = conv_block(n_radar_channels(cfg), 8, 1)

    def features(self, radar, radar_mask, radar_height=None, radar_planes=None):
        """(latent-scale features, [30 × 40 (32 ch), 60 × 80 (16 ch), and where built 120 × 160 (8 ch)]):
        the skips in the order of the decoder blocks whose outputs they match (a list, not keyed by
        size: under ONNX tracing a shape is a tensor)."""
        x = radar_channels(self.cfg, radar, radar_mask, radar_height, radar_planes)
        f60 = self.net[0](x)
        f30 = self.net[1](f60)
        skips = [f30, f60]
        if hasattr(self, "full"):
            skips.append(self.full(x))
        return self.net[3](self.net[2](f30)), skips

    def forward(self, radar, radar_mask, radar_height=None, radar_planes=None):
        return self.features(radar, radar_mask, radar_height, radar_planes)[0]


class DecoderCorrection(nn.Module):
    """``h + conv1×1(ReLU(conv3×3([h, r])))`` with the last convolution at zero: a decoder activation
    ``h`` corrected from radar features ``r`` of the same scale, the identity before training. The
    hidden layer has at least 8 channels."""

    def __init__(self, ch: int, radar_ch: int):
        super().__init__()
        hidden = max(ch, 8)
        self.net = nn.Sequential(nn.Conv2d(ch + radar_ch, hidden, 3, 1, 1), nn.ReLU(inplace=True),
                                 nn.Conv2d(hidden, ch, 1))
        nn.init.zeros_(self.net[2].weight)
        nn.init.zeros_(self.net[2].bias)

    def forward(self, h, r):
        return h + self.net(torch.cat([h, r], 1))


class RadarBlend(nn.Module):
    """Per-pixel weight ``a = tanh(gain · conv1×1(ReLU(conv1×1(features))))`` with the last convolution
    at zero (``a`` = 0: the identity before training), and the blended depth
    ``d + a · valid · (d_radar − d)``. The weight is computed at the radar's 120 × 160 (the decoder's
    features and depth averaged 2 × 2) and doubled, with 1 × 1 layers: the features already carry
    their neighbourhood, and the blend stays a small part of a training step's compute.
    ``NetConfig.radar_blend_gain`` scales the last layer's output: Adam moves each weight by about its
    learning rate a step, so without a gain a weight that starts at zero stays too small to matter
    over a stage 2 of a few hundred steps."""

    def __init__(self, cfg: NetConfig, ch: int = 4, radar_ch: int = 8, hidden: int = 8):
        super().__init__()
        self.cfg = cfg
        self.net = nn.Sequential(nn.Conv2d(ch + radar_ch + 3, hidden, 1), nn.ReLU(inplace=True),
                                 nn.Conv2d(hidden, 1, 1))
        nn.init.zeros_(self.net[2].weight)
        nn.init.zeros_(self.net[2].bias)

    def weight(self, depth, h, r, radar_height, radar_mask, radar_top_depth):
        """(``a``, the tops' depth; 0 where the radar has no top), both at the output's size."""
        c = self.cfg
        if radar_top_depth is None:
            raise ValueError("this network takes a radar_top_depth input (NetConfig.radar_blend)")
        valid = (radar_height > 0).to(depth.dtype) * radar_mask
        d_r = radar_top_depth * valid
        x = torch.cat([F.avg_pool2d(h, 2), r, (F.avg_pool2d(depth, 2) - c.depth_centre_m) / c.depth_scale_m,
                       (d_r - c.depth_centre_m) / c.depth_scale_m * valid, valid], 1)
        a = torch.tanh(c.radar_blend_gain * self.net(x)) * valid
        return F.interpolate(a, scale_factor=2.0, mode="nearest"), F.interpolate(d_r, scale_factor=2.0, mode="nearest")

    def forward(self, depth, h, r, radar_height, radar_mask, radar_top_depth):
        a, d_r = self.weight(depth, h, r, radar_height, radar_mask, radar_top_depth)
        return depth + a * (d_r - depth)


class FuseGraspNet(nn.Module):
    """CVAE + radar fusion: ``[mu, logvar, E_r(radar)]`` → 3 × 3 conv – ReLU – 1 × 1 conv → (Δmu, Δlogvar).

    With ``cfg.decoder_fusion`` = k the radar's 30 × 40 / 60 × 80 / 120 × 160 features also correct the
    output of the decoder's first k blocks (:class:`DecoderCorrection`); with ``cfg.radar_blend`` the
    radar's tops are then pulled into the output (:class:`RadarBlend`).

    The last fusion convolution (and every correction's) starts at zero, so before stage 2 updates
    anything the model equals the stage-1 CVAE exactly; its gradient is not zero (its inputs are not),
    so training moves it and, through it, the radar encoder.
    """

    def __init__(self, cfg: NetConfig | None = None, cvae: CameraCVAE | None = None):
        super().__init__()
        self.cvae = cvae or CameraCVAE(cfg)
        self.cfg = self.cvae.cfg
        L = self.cfg.latent
        self.radar_encoder = RadarEncoder(self.cfg)
        self.fusion = nn.Sequential(nn.Conv2d(3 * L, L, 3, 1, 1), nn.ReLU(inplace=True), nn.Conv2d(L, 2 * L, 1))
        nn.init.zeros_(self.fusion[2].weight)
        nn.init.zeros_(self.fusion[2].bias)
        k = self.cfg.decoder_fusion
        if not 0 <= k <= 3:
            raise ValueError(f"decoder_fusion {k}: 0 (latent only) … 3")
        # decoder block i's output channels (64, 32, 16) and the radar features of that scale (32, 16, 8)
        self.decoder_corrections = nn.ModuleList(
            DecoderCorrection(c, r) for c, r in list(zip((64, 32, 16), (32, 16, 8)))[:k])
        if self.cfg.radar_blend:
            if k < 3 or not self.cfg.radar_height:
                raise ValueError("radar_blend needs decoder_fusion 3 (the 120 × 160 radar features) and radar_height")
            self.blend = RadarBlend(self.cfg)

    def camera_parameters(self):
        """The stage-1 parameters (frozen in stage 2)."""
        return self.cvae.parameters()

    def radar_parameters(self):
        """The stage-2 parameters: radar encoder, fusion layer, decoder corrections and (where built) the blend."""
        return [*self.radar_encoder.parameters(), *self.fusion.parameters(), *self.decoder_corrections.parameters(),
                *(self.blend.parameters() if self.cfg.radar_blend else ())]

    def forward(self, rgb, depth, radar, radar_mask, radar_height=None, radar_planes=None, generator=None,
                sample: bool | None = None, radar_top_depth=None):
        mu0, lv0 = self.cvae.encode(rgb, depth)
        r, skips = self.radar_encoder.features(radar, radar_mask, radar_height, radar_planes)
        d_mu, d_lv = self.fusion(torch.cat([mu0, lv0, r], 1)).chunk(2, 1)
        mu, logvar = mu0 + d_mu, lv0 + d_lv
        z = self.cvae.sample(mu, logvar, generator, self.training if sample is None else sample)
        h = z
        for i, block in enumerate(self.cvae.decoder[:-1]):
            h = block(h)
            if i < len(self.decoder_corrections):
                h = self.decoder_corrections[i](h, skips[i])
        out = depth_head(self.cvae.decoder[-1](h), self.cfg)
        if self.cfg.radar_blend:
            out = self.blend(out, h, skips[2], radar_height, radar_mask, radar_top_depth)
        return {"depth": out, "mu": mu, "logvar": logvar}


class DirectFusionNet(nn.Module):
    """Direct fusion baseline (DLoc spirit): one encoder–decoder on RGB-D and the radar (nearest-
    up-sampled to 240 × 320) stacked as input channels; same block sizes as Table I, no latent
    sampling (a plain autoencoder). In stage 1 the radar channels are zero (no radar in the RGB-D set)."""

    def __init__(self, cfg: NetConfig | None = None):
        super().__init__()
        self.cfg = cfg or NetConfig()
        c = self.cfg
        self.encoder = nn.Sequential(conv_block(n_camera_channels(c) + n_radar_channels(c), 8, 1), conv_block(8, 16, 2),
                                     conv_block(16, 32, 2), conv_block(32, 64, 2), conv_block(64, c.latent, 2))
        self.decoder = nn.Sequential(deconv_block(c.latent, 64), deconv_block(64, 32), deconv_block(32, 16),
                                     deconv_block(16, 4), nn.Conv2d(4, 1, 3, 1, 1))

    def forward(self, rgb, depth, radar, radar_mask, radar_height=None, radar_planes=None, generator=None, sample=None,
                radar_top_depth=None):
        H, W = rgb.shape[-2:]
        rad = F.interpolate(radar_channels(self.cfg, radar, radar_mask, radar_height, radar_planes), size=(H, W), mode="nearest")
        x = torch.cat([camera_channels(self.cfg, rgb, depth), rad], 1)
        return {"depth": depth_head(self.decoder(self.encoder(x)), self.cfg)}


class UNetDFNet(nn.Module):
    """Camera-only U-Net in the spirit of TransCG's DFNet: an encoder at 240×320, 120×160, 60×80,
    30×40 with skip connections into the decoder, predicting depth (camera inputs only)."""

    def __init__(self, cfg: NetConfig | None = None, width: int = 8):
        super().__init__()
        self.cfg = cfg or NetConfig()
        w = width
        cin = n_camera_channels(self.cfg)
        self.e0 = nn.Sequential(conv_block(cin, w, 1), conv_block(w, w, 1))
        self.e1 = nn.Sequential(conv_block(w, 2 * w, 2), conv_block(2 * w, 2 * w, 1))
        self.e2 = nn.Sequential(conv_block(2 * w, 4 * w, 2), conv_block(4 * w, 4 * w, 1))
        self.e3 = nn.Sequential(conv_block(4 * w, 8 * w, 2), conv_block(8 * w, 8 * w, 1))
        self.u2, self.d2 = deconv_block(8 * w, 4 * w), conv_block(8 * w, 4 * w, 1)
        self.u1, self.d1 = deconv_block(4 * w, 2 * w), conv_block(4 * w, 2 * w, 1)
        self.u0, self.d0 = deconv_block(2 * w, w), conv_block(2 * w, w, 1)
        self.head = nn.Conv2d(w, 1, 3, 1, 1)

    def forward(self, rgb, depth, radar=None, radar_mask=None, radar_height=None, radar_planes=None, generator=None,
                sample=None, radar_top_depth=None):
        x0 = self.e0(camera_channels(self.cfg, rgb, depth))
        x1 = self.e1(x0)
        x2 = self.e2(x1)
        x3 = self.e3(x2)
        y = self.d2(torch.cat([self.u2(x3), x2], 1))
        y = self.d1(torch.cat([self.u1(y), x1], 1))
        y = self.d0(torch.cat([self.u0(y), x0], 1))
        return {"depth": depth_head(self.head(y), self.cfg)}


#: model kind → (class, uses radar)
MODEL_KINDS = {"cvae": (CameraCVAE, False), "fused": (FuseGraspNet, True), "direct": (DirectFusionNet, True),
               "unet": (UNetDFNet, False)}


def build_model(kind: str, cfg: NetConfig | None = None) -> nn.Module:
    """A fresh network of ``kind`` (one of :data:`MODEL_KINDS`)."""
    if kind not in MODEL_KINDS:
        raise ValueError(f"unknown model kind {kind!r}; known: {sorted(MODEL_KINDS)}")
    return MODEL_KINDS[kind][0](cfg)
