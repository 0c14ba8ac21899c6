"""SOFEPNet (paper §3.B): early-heavy dynamic-conv backbone, DED neck (Eqs. 1-2), anchor-free head.

Layout (strides in brackets; ``w`` = width multiplier, ``d`` = depth multiplier):

* Backbone. Stem 3x3/2 [2]; then four stages, each a 3x3/2 downsampling convolution followed by a C3 block:
  P2 [4], P3 [8], P4 [16], P5 [32] (+ SPPF on P5). Base widths (64, 128, 256, 512, 1024) * w. Base depths of the
  stage C3 blocks are ``(9, 6, 3, 3)`` * d — the YOLOv5 / CSP order ``(3, 6, 9, 3)`` reversed, so that the most
  computation goes to the early, high-resolution stages (§3.B: "allocating more computational resources to the
  earlier stages"). A 3x3 convolution costs ``C^2 HW``; a stage has twice the channels and a quarter of the pixels
  of the one before, so per-block cost is the same at every stage and the depth sets the allocation
  (``benchmarks/sofepnet_eval.py`` prints the per-stage GFLOPs). Every 3x3 convolution of the backbone after the
  stem (the downsampling convolutions and the bottleneck 3x3s) is a dynamic convolution (layers.DynamicConv2d).
* DED neck (:class:`DEDNeck`): a decoder of DUSS blocks (:class:`DUSS`), top-down P5 -> 16 -> 8 -> 4.
  DUSS (Eqs. 1-2): ``X = f3x3(X_i)``; ``X' = DySample(X)``; ``X_out = C3(cat(X', X_{i+1}, ...))``. The cross-layer
  connections "richer than U-Net" are, in our reading (Fig. 2 of the paper is missing from the source): each
  decoder node also receives the next *finer* backbone feature brought down by a strided 3x3 convolution
  (low-level detail into the higher level), besides the U-Net same-level skip; and the stride-4 node also receives
  the stride-16 decoder output upsampled by a second DySample (x4, high-level semantics straight into the finest
  level). Outputs: decoder features at strides 4, 8, 16 ("layers 2-4").
* Plain FPN (:class:`FPNNeck`, the ablation's baseline): Lin et al. 2017 — 1x1 laterals, nearest x2 upsampling,
  element-wise sum, 3x3 smoothing — with the same output strides and channels, on the same backbone and head.
* Head (:class:`Head`): anchor-free, decoupled (one 3x3 conv per branch, then a 1x1 prediction), one anchor point per cell at the cell
  centre. Box branch predicts ``(dx, dy, dw, dh)``: centre ``= anchor + (dx, dy) * stride``, size
  ``= exp((dw, dh)) * stride`` (YOLOX-style decoding, so an anchor need not lie inside a 4-px object's box).
  The class branch gives per-class logits (sigmoid scores), bias initialised to the prior 0.01
  (Lin et al. 2017, focal loss), so an untrained model scores every anchor at about 0.01.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from .layers import C3, SPPF, ConvBNAct, DySample, make_conv

SIZES = {"n": (0.33, 0.25), "s": (0.33, 0.50)}  # name -> (depth multiplier, width multiplier), YOLOv5 n / s
NECKS = ("ded", "fpn")
STRIDES = (4, 8, 16)
MAX_STRIDE = 32


def _ch(c: float, w: float) -> int:
    return max(8, int(math.ceil(c * w / 8) * 8))


def _depth(n: int, d: float) -> int:
    return max(1, round(n * d))


@dataclass(frozen=True)
class ModelSpec:
    """Everything needed to rebuild a model (stored in checkpoints)."""

    size: str = "n"
    neck: str = "ded"
    num_classes: int = 3
    dynamic: bool = True
    names: tuple = ()

    def __post_init__(self):
        if self.size not in SIZES:
            raise ValueError(f"size must be one of {sorted(SIZES)}, got {self.size!r}")
        if self.neck not in NECKS:
            raise ValueError(f"neck must be one of {NECKS}, got {self.neck!r}")
        if int(self.num_classes) < 1:
            raise ValueError(f"num_classes must be >= 1, got {self.num_classes}")


class Backbone(nn.Module):
    BASE_WIDTHS = (64, 128, 256, 512, 1024)
    BASE_DEPTHS = (9, 6, 3, 3)  # strides 4, 8, 16, 32 — early-heavy (YOLOv5's (3, 6, 9, 3) reversed)

    def __init__(self, d: float, w: float, dynamic: bool = True):
        super().__init__()
        c = [_ch(x, w) for x in self.BASE_WIDTHS]
        self.channels = tuple(c[1:])  # P2..P5
        self.stem = ConvBNAct(3, c[0], 3, 2)
        stages = []
        for i in range(4):
            n = _depth(self.BASE_DEPTHS[i], d)
            layers = [make_conv(c[i], c[i + 1], 3, 2, dynamic), C3(c[i + 1], c[i + 1], n, True, dynamic=dynamic)]
            if i == 3:
                layers.append(SPPF(c[4], c[4]))
            stages.append(nn.Sequential(*layers))
        self.stages = nn.ModuleList(stages)

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        x = self.stem(x)
        out = []
        for stage in self.stages:
            x = stage(x)
            out.append(x)
        return out  # P2, P3, P4, P5


class DUSS(nn.Module):
    """Dynamic upsampling splicing structure, Eqs. 1-2: f3x3 -> DySample -> concat(skips) -> C3."""

    def __init__(self, c_in: int, c_up: int, c_skips: int, c_out: int, n: int):
        super().__init__()
        self.conv = ConvBNAct(c_in, c_up, 3, 1)  # Eq. 1 line 1
        self.up = DySample(c_up, 2)  # Eq. 1 lines 2-4
        self.c3 = C3(c_up + c_skips, c_out, n, shortcut=False)  # Eq. 2

    def forward(self, x: torch.Tensor, skips: list[torch.Tensor]) -> torch.Tensor:
        return self.c3(torch.cat([self.up(self.conv(x)), *skips], 1))


class DEDNeck(nn.Module):
    """Dynamic encoder-decoder (DED), see the module docstring for the connections."""

    def __init__(self, ch: tuple, d: float):
        super().__init__()
        c2, c3, c4, c5 = ch
        n = _depth(3, d)
        # cross-layer: finer backbone feature brought down by a strided 3x3 conv (half its channels out)
        self.down3 = ConvBNAct(c3, c3 // 2, 3, 2)  # P3 -> stride 16
        self.down2 = ConvBNAct(c2, c2 // 2, 3, 2)  # P2 -> stride 8
        self.duss4 = DUSS(c5, c4, c4 + c3 // 2, c4, n)  # D4 = C3(cat(DyS(f(P5)), P4, down(P3)))
        self.duss3 = DUSS(c4, c3, c3 + c2 // 2, c3, n)  # D3 = C3(cat(DyS(f(D4)), P3, down(P2)))
        # stride 4: DyS(f(D3)), P2 and D4 brought up x4 by its own DySample
        self.long_conv = ConvBNAct(c4, c2, 1)
        self.long_up = DySample(c2, 4)
        self.duss2 = DUSS(c3, c2, c2 + c2, c2, n)
        self.out_channels = (c2, c3, c4)

    def forward(self, feats: list[torch.Tensor]) -> list[torch.Tensor]:
        p2, p3, p4, p5 = feats
        d4 = self.duss4(p5, [p4, self.down3(p3)])
        d3 = self.duss3(d4, [p3, self.down2(p2)])
        d2 = self.duss2(d3, [p2, self.long_up(self.long_conv(d4))])
        return [d2, d3, d4]


class FPNNeck(nn.Module):
    """Plain FPN (Lin et al. 2017): 1x1 laterals, nearest x2 upsampling + sum, 3x3 smoothing; strides 4, 8, 16."""

    def __init__(self, ch: tuple):
        super().__init__()
        c2, c3, c4, c5 = ch
        self.lat5 = ConvBNAct(c5, c4, 1)
        self.lat4 = ConvBNAct(c4, c4, 1)
        self.lat3 = ConvBNAct(c3, c3, 1)
        self.lat2 = ConvBNAct(c2, c2, 1)
        self.red4 = ConvBNAct(c4, c3, 1)  # channel match before adding into the finer level
        self.red3 = ConvBNAct(c3, c2, 1)
        self.smooth4 = ConvBNAct(c4, c4, 3)
        self.smooth3 = ConvBNAct(c3, c3, 3)
        self.smooth2 = ConvBNAct(c2, c2, 3)
        self.up = nn.Upsample(scale_factor=2, mode="nearest")
        self.out_channels = (c2, c3, c4)

    def forward(self, feats: list[torch.Tensor]) -> list[torch.Tensor]:
        p2, p3, p4, p5 = feats
        t4 = self.lat4(p4) + self.up(self.lat5(p5))
        t3 = self.lat3(p3) + self.up(self.red4(t4))
        t2 = self.lat2(p2) + self.up(self.red3(t3))
        return [self.smooth2(t2), self.smooth3(t3), self.smooth4(t4)]


class Head(nn.Module):
    """Anchor-free decoupled head over strides 4, 8, 16 (see module docstring for the box decoding)."""

    def __init__(self, ch: tuple, num_classes: int, prior: float = 0.01):
        super().__init__()
        self.nc = num_classes
        self.reg = nn.ModuleList()
        self.cls = nn.ModuleList()
        for c in ch:
            h = max(c, 32)
            self.reg.append(nn.Sequential(ConvBNAct(c, h, 3), nn.Conv2d(h, 4, 1)))
            self.cls.append(nn.Sequential(ConvBNAct(c, h, 3), nn.Conv2d(h, num_classes, 1)))
        for seq in self.cls:
            nn.init.constant_(seq[-1].bias, -math.log((1 - prior) / prior))
        for seq in self.reg:
            nn.init.zeros_(seq[-1].bias)
            nn.init.normal_(seq[-1].weight, std=0.01)

    def forward(self, feats: list[torch.Tensor]) -> torch.Tensor:
        """Raw outputs (B, A, 4 + nc): per-anchor (dx, dy, dw, dh, class logits), levels concatenated."""
        outs = []
        for x, reg, cls in zip(feats, self.reg, self.cls):
            o = torch.cat((reg(x), cls(x)), 1)
            outs.append(o.flatten(2))
        return torch.cat(outs, 2).transpose(1, 2)


def make_anchors(shapes: list[tuple[int, int]], strides=STRIDES, dtype=torch.float32, device=None):
    """Anchor points (A, 2) at cell centres in input pixels, and their strides (A,)."""
    pts, sts = [], []
    for (h, w), s in zip(shapes, strides):
        ys = (torch.arange(h, dtype=dtype, device=device) + 0.5) * s
        xs = (torch.arange(w, dtype=dtype, device=device) + 0.5) * s
        gy, gx = torch.meshgrid(ys, xs, indexing="ij")
        pts.append(torch.stack((gx, gy), -1).reshape(-1, 2))
        sts.append(torch.full((h * w,), float(s), dtype=dtype, device=device))
    return torch.cat(pts), torch.cat(sts)


def decode_boxes(raw: torch.Tensor, anchors: torch.Tensor, strides: torch.Tensor) -> torch.Tensor:
    """(…, A, 4) raw (dx, dy, dw, dh) -> xyxy pixels: centre = anchor + d*stride, size = exp(dwh)*stride."""
    s = strides.unsqueeze(-1)
    c = anchors + raw[..., :2] * s
    wh = torch.exp(raw[..., 2:4].clamp(-8.0, 8.0)) * s
    return torch.cat((c - wh / 2, c + wh / 2), -1)


class SOFEPNet(nn.Module):
    """Backbone + neck (DED or FPN) + anchor-free head. ``forward`` returns raw head outputs (B, A, 4 + nc)."""

    def __init__(self, spec: ModelSpec = ModelSpec()):
        super().__init__()
        self.spec = spec
        d, w = SIZES[spec.size]
        self.backbone = Backbone(d, w, spec.dynamic)
        self.neck = DEDNeck(self.backbone.channels, d) if spec.neck == "ded" else FPNNeck(self.backbone.channels)
        self.head = Head(self.neck.out_channels, spec.num_classes)
        self.num_classes = spec.num_classes

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.ndim != 4 or x.shape[1] != 3:
            raise ValueError(f"SOFEPNet expects a (B, 3, H, W) tensor, got shape {tuple(x.shape)}")
        if x.shape[-1] % MAX_STRIDE or x.shape[-2] % MAX_STRIDE:
            raise ValueError(f"input H and W must be multiples of {MAX_STRIDE} (pad first), got {tuple(x.shape[-2:])}")
        return self.head(self.neck(self.backbone(x)))

    def feature_shapes(self, h: int, w: int) -> list[tuple[int, int]]:
        return [(h // s, w // s) for s in STRIDES]

    def predict(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Decoded boxes (B, A, 4) xyxy pixels of the (padded) input and sigmoid scores (B, A, nc)."""
        raw = self(x)
        anchors, strides = make_anchors(self.feature_shapes(x.shape[-2], x.shape[-1]), dtype=raw.dtype,
                                        device=raw.device)
        return decode_boxes(raw[..., :4], anchors, strides), raw[..., 4:].sigmoid()

    def set_temperature(self, t: float) -> None:
        """Set the softmax temperature of every dynamic convolution (annealed 30 -> 1 by the trainer)."""
        from .layers import DynamicConv2d

        for m in self.modules():
            if isinstance(m, DynamicConv2d):
                m.temperature = float(t)


def build_model(size: str = "n", neck: str = "ded", num_classes: int = 3, dynamic: bool = True,
                names: tuple = ()) -> SOFEPNet:
    return SOFEPNet(ModelSpec(size, neck, int(num_classes), bool(dynamic), tuple(names)))
