"""Hook-based multiply-accumulate (MAC) counter; GFLOPs reported as 2 * MACs / 1e9 (the YOLO/thop convention).

Counted: ``nn.Conv2d`` (``out_numel * Cin/groups * k*k``), ``nn.Linear``, :class:`DynamicConv2d` (the aggregated
convolution as one ordinary convolution per sample, plus the per-sample kernel aggregation ``K * numel(W)`` and
the attention FCs), :class:`DySample` (its 1x1 offset layer via the Conv2d hook, plus bilinear ``grid_sample`` at
4 MACs per output element). BatchNorm, activations, pooling, concatenation and the box decoding are not counted
(as thop does for activations; BN is foldable into the preceding convolution at inference).
The Conv2d part is cross-checked against ``thop`` in the tests on a model built with ``dynamic=False``.
"""
from __future__ import annotations

from collections import defaultdict

import torch
from torch import nn

from .layers import DynamicConv2d, DySample


def count_macs(model: nn.Module, x: torch.Tensor, by_module: bool = False):
    """MACs of one forward pass of ``model(x)``; with ``by_module`` also a dict top-level-path -> MACs."""
    totals: dict[str, float] = defaultdict(float)
    handles = []
    names = {m: n for n, m in model.named_modules()}
    inside_dyn: set = set()
    for m in model.modules():
        if isinstance(m, DynamicConv2d):
            inside_dyn.update(id(c) for c in m.modules() if c is not m)

    def add(m, v):
        totals[names[m]] += float(v)

    def conv_hook(m: nn.Conv2d, inp, out):
        add(m, out.numel() * (m.in_channels // m.groups) * m.kernel_size[0] * m.kernel_size[1])

    def linear_hook(m: nn.Linear, inp, out):
        add(m, out.numel() * m.in_features)

    def dyn_hook(m: DynamicConv2d, inp, out):
        b = inp[0].shape[0]
        conv = out.numel() * m.c1 * m.k * m.k
        aggregate = b * m.num_kernels * m.weight[0].numel()
        att = b * (m.fc1.in_channels * m.fc1.out_channels + m.fc2.in_channels * m.fc2.out_channels)
        add(m, conv + aggregate + att)

    def dys_hook(m: DySample, inp, out):
        add(m, 4 * out.numel())

    for m in model.modules():
        if isinstance(m, nn.Conv2d) and id(m) not in inside_dyn:
            handles.append(m.register_forward_hook(conv_hook))
        elif isinstance(m, nn.Linear) and id(m) not in inside_dyn:
            handles.append(m.register_forward_hook(linear_hook))
        elif isinstance(m, DynamicConv2d):
            handles.append(m.register_forward_hook(dyn_hook))
        elif isinstance(m, DySample):
            handles.append(m.register_forward_hook(dys_hook))
    try:
        with torch.no_grad():
            model(x)
    finally:
        for h in handles:
            h.remove()
    total = sum(totals.values())
    return (total, dict(totals)) if by_module else total


def gflops(model: nn.Module, h: int, w: int) -> float:
    was_training = model.training
    model.eval()
    try:
        return 2.0 * count_macs(model, torch.zeros(1, 3, h, w)) / 1e9
    finally:
        model.train(was_training)
