"""Building blocks of SOFEPNet (paper §3.B): convolutions, dynamic convolution, C3, SPPF and DySample.

* :class:`DynamicConv2d` — dynamic convolution in the formulation of Chen et al., "Dynamic Convolution: Attention
  over Convolution Kernels" (CVPR 2020): ``K`` parallel kernels ``W_k, b_k`` are aggregated per sample as
  ``W(x) = sum_k pi_k(x) W_k`` with ``pi(x) = softmax(FC2(ReLU(FC1(GAP(x)))) / tau)`` (global average pooling,
  a squeeze-excitation style two-layer FC with reduction 4, softmax with temperature ``tau``). The paper's §3.B
  "replace traditional 2D convolutions with dynamic convolutions to suppress background interference and enhance
  the structural edges of small targets" does not give the formulation; this is the one we chose, with Chen et
  al.'s defaults (K = 4, reduction 4, temperature annealed from 30 to 1 during the first epochs by the trainer).
  The aggregated per-sample kernel is applied with one grouped convolution (groups = batch size), so the cost
  is one convolution plus the kernel aggregation, not K convolutions.
* :class:`DySample` — Eq. 1 of the paper (Liu et al., "Learning to Upsample by Learning to Sample", ICCV 2023,
  the "LP" variant with a static scope factor): a linear (1x1) layer predicts, for each of the ``s*s`` output
  sub-pixels of each input pixel and each channel group, a 2-D offset ``O``; the sampling set is ``S = G + O``
  with ``G`` the grid of bilinear upsampling; ``X' = grid_sample(X, S)``. With ``O = 0`` it is exactly bilinear
  upsampling with ``align_corners=False`` (pinned by a test).
* :class:`C3` — the CSP bottleneck with 3 convolutions (YOLOv5-style), used by DUSS (Eq. 2) and the backbone.
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


def autopad(k: int, d: int = 1) -> int:
    return d * (k - 1) // 2


class ConvBNAct(nn.Module):
    """Conv2d (no bias) -> BatchNorm -> SiLU."""

    def __init__(self, c1: int, c2: int, k: int = 1, s: int = 1, g: int = 1, act: bool = True):
        super().__init__()
        self.conv = nn.Conv2d(c1, c2, k, s, autopad(k), groups=g, bias=False)
        self.bn = nn.BatchNorm2d(c2, eps=1e-3, momentum=0.03)
        self.act = nn.SiLU(inplace=True) if act else nn.Identity()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.bn(self.conv(x)))


class DynamicConv2d(nn.Module):
    """Dynamic convolution (Chen et al. 2020), see the module docstring.

    ``pi(x) = softmax(FC2(ReLU(FC1(GAP(x)))) / temperature)``, ``y = conv(x, sum_k pi_k W_k) + sum_k pi_k b_k``.
    """

    def __init__(self, c1: int, c2: int, k: int = 3, s: int = 1, num_kernels: int = 4, reduction: int = 4,
                 temperature: float = 30.0, bias: bool = False):
        super().__init__()
        if num_kernels < 1:
            raise ValueError(f"num_kernels must be >= 1, got {num_kernels}")
        self.c1, self.c2, self.k, self.s, self.p = c1, c2, k, s, autopad(k)
        self.num_kernels = num_kernels
        self.temperature = float(temperature)
        hidden = max(c1 // reduction, 4)
        self.fc1 = nn.Conv2d(c1, hidden, 1, bias=True)  # 1x1 on the pooled vector == Linear
        self.fc2 = nn.Conv2d(hidden, num_kernels, 1, bias=True)
        self.weight = nn.Parameter(torch.empty(num_kernels, c2, c1, k, k))
        self.bias = nn.Parameter(torch.zeros(num_kernels, c2)) if bias else None
        for i in range(num_kernels):  # each kernel initialised like an ordinary conv
            nn.init.kaiming_uniform_(self.weight[i], a=math.sqrt(5))

    def attention(self, x: torch.Tensor) -> torch.Tensor:
        """(B, K) softmax attention over the K kernels."""
        z = F.adaptive_avg_pool2d(x, 1)
        z = self.fc2(F.relu(self.fc1(z), inplace=True)).flatten(1)
        return torch.softmax(z / self.temperature, dim=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c, h, w = x.shape
        pi = self.attention(x)  # (B, K)
        weight = (pi @ self.weight.flatten(1)).reshape(b * self.c2, self.c1, self.k, self.k)
        bias = (pi @ self.bias).reshape(-1) if self.bias is not None else None
        y = F.conv2d(x.reshape(1, b * c, h, w), weight, bias, self.s, self.p, groups=b)
        return y.reshape(b, self.c2, y.shape[-2], y.shape[-1])


class DynConvBNAct(nn.Module):
    """DynamicConv2d -> BatchNorm -> SiLU (drop-in for :class:`ConvBNAct`)."""

    def __init__(self, c1: int, c2: int, k: int = 3, s: int = 1, num_kernels: int = 4, act: bool = True):
        super().__init__()
        self.conv = DynamicConv2d(c1, c2, k, s, num_kernels=num_kernels)
        self.bn = nn.BatchNorm2d(c2, eps=1e-3, momentum=0.03)
        self.act = nn.SiLU(inplace=True) if act else nn.Identity()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.bn(self.conv(x)))


def make_conv(c1: int, c2: int, k: int = 3, s: int = 1, dynamic: bool = False) -> nn.Module:
    return DynConvBNAct(c1, c2, k, s) if dynamic and k > 1 else ConvBNAct(c1, c2, k, s)


class Bottleneck(nn.Module):
    """1x1 -> 3x3 (optionally dynamic) with a residual connection."""

    def __init__(self, c1: int, c2: int, shortcut: bool = True, e: float = 1.0, dynamic: bool = False):
        super().__init__()
        c_ = int(c2 * e)
        self.cv1 = ConvBNAct(c1, c_, 1)
        self.cv2 = make_conv(c_, c2, 3, 1, dynamic)
        self.add = shortcut and c1 == c2

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.cv2(self.cv1(x))
        return x + y if self.add else y


class C3(nn.Module):
    """CSP bottleneck with three convolutions: cv3(cat(m(cv1(x)), cv2(x)))."""

    def __init__(self, c1: int, c2: int, n: int = 1, shortcut: bool = True, e: float = 0.5, dynamic: bool = False):
        super().__init__()
        c_ = int(c2 * e)
        self.cv1 = ConvBNAct(c1, c_, 1)
        self.cv2 = ConvBNAct(c1, c_, 1)
        self.cv3 = ConvBNAct(2 * c_, c2, 1)
        self.m = nn.Sequential(*(Bottleneck(c_, c_, shortcut, 1.0, dynamic) for _ in range(n)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.cv3(torch.cat((self.m(self.cv1(x)), self.cv2(x)), 1))


class SPPF(nn.Module):
    """Spatial pyramid pooling (fast): three chained 5x5 max-pools, concatenated."""

    def __init__(self, c1: int, c2: int, k: int = 5):
        super().__init__()
        c_ = c1 // 2
        self.cv1 = ConvBNAct(c1, c_, 1)
        self.cv2 = ConvBNAct(c_ * 4, c2, 1)
        self.m = nn.MaxPool2d(k, 1, k // 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.cv1(x)
        y1 = self.m(x)
        y2 = self.m(y1)
        return self.cv2(torch.cat((x, y1, y2, self.m(y2)), 1))


class DySample(nn.Module):
    """DySample upsampling, paper Eq. 1 lines 2-4 (Liu et al. 2023, LP variant, static scope factor).

    ``O = 0.25 * linear(X)`` — a 1x1 convolution (a per-pixel linear layer) giving ``2 * groups * scale^2`` offset
    channels, in units of input pixels; ``0.25`` is DySample's static scope factor that keeps neighbouring sample
    points from overlapping. ``S = G + O`` where ``G`` places output sub-pixel ``(a, b)`` of input pixel ``(i, j)``
    at input coordinate ``(j + (b + 0.5)/scale - 0.5, i + (a + 0.5)/scale - 0.5)`` (pixel centres, the grid of
    bilinear upsampling with ``align_corners=False``). ``X' = grid_sample(X, S)`` (bilinear, border padding),
    channels split into ``groups`` groups that each get their own offsets.
    """

    def __init__(self, channels: int, scale: int = 2, groups: int = 4, scope: float = 0.25):
        super().__init__()
        if channels % groups:
            raise ValueError(f"DySample: channels ({channels}) must be divisible by groups ({groups})")
        self.scale, self.groups, self.scope = scale, groups, scope
        self.offset = nn.Conv2d(channels, 2 * groups * scale * scale, 1)
        nn.init.normal_(self.offset.weight, std=1e-3)
        nn.init.zeros_(self.offset.bias)
        sub = (torch.arange(scale, dtype=torch.float32) + 0.5) / scale - 0.5
        self.register_buffer("sub", sub, persistent=False)  # sub-pixel positions of G within a pixel

    def sampling_grid(self, x: torch.Tensor, offset: torch.Tensor) -> torch.Tensor:
        """Normalised sampling set S = G + O for grid_sample, shape (B*groups, s*H, s*W, 2)."""
        b, _, h, w = x.shape
        s, g = self.scale, self.groups
        off = offset.reshape(b, 2, g, s, s, h, w)  # (B, xy, group, sub-row a, sub-col b, H, W)
        ys = torch.arange(h, dtype=x.dtype, device=x.device) + 0.5
        xs = torch.arange(w, dtype=x.dtype, device=x.device) + 0.5
        sub = self.sub.to(x.dtype)
        gx = xs.view(1, 1, w, 1) + sub.view(1, 1, 1, s)  # (1,1,W,s): column j, sub-col b
        gy = ys.view(h, 1, 1, 1) + sub.view(1, s, 1, 1)  # (H,s,1,1): row i, sub-row a
        # offsets to (B, g, H, a, W, b)
        ox = off[:, 0].permute(0, 1, 4, 2, 5, 3)
        oy = off[:, 1].permute(0, 1, 4, 2, 5, 3)
        sx = (gx.view(1, 1, 1, 1, w, s) + ox) * (2.0 / w) - 1.0
        sy = (gy.view(1, 1, h, s, 1, 1) + oy) * (2.0 / h) - 1.0
        grid = torch.stack((sx, sy), dim=-1)  # (B, g, H, s, W, s, 2)
        return grid.reshape(b * g, h * s, w * s, 2)

    def forward(self, x: torch.Tensor, offset: torch.Tensor | None = None) -> torch.Tensor:
        b, c, h, w = x.shape
        if offset is None:
            offset = self.offset(x) * self.scope
        grid = self.sampling_grid(x, offset)
        y = F.grid_sample(x.reshape(b * self.groups, c // self.groups, h, w), grid, mode="bilinear",
                          padding_mode="border", align_corners=False)
        return y.reshape(b, c, h * self.scale, w * self.scale)
