"""ONNX export of SOFEPNet (the TorchScript-based exporter, opset 17; ``grid_sample`` needs opset >= 16).

The exported graph takes a fixed ``(1, 3, H, W)`` BGR float input in [0, 1] (H, W multiples of 32) and returns
``boxes (1, A, 4)`` xyxy pixels and ``scores (1, A, C)`` sigmoid class scores, before thresholding and NMS (do
those outside, e.g. with ``infer.postprocess``). Batch and size are fixed: the dynamic convolution applies each
sample's aggregated kernel with a grouped convolution whose group count is the batch size, and the anchor grid
is a constant of the input size.
"""
from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from .model import MAX_STRIDE, SOFEPNet


class ExportWrapper(nn.Module):
    def __init__(self, model: SOFEPNet):
        super().__init__()
        self.model = model

    def forward(self, x: torch.Tensor):
        return self.model.predict(x)


def export_onnx(model: SOFEPNet, path: str | Path, height: int = 544, width: int = 1024, opset: int = 17,
                check: bool = True) -> Path:
    if height <= 0 or width <= 0 or height % MAX_STRIDE or width % MAX_STRIDE:
        raise ValueError(f"export size must be positive multiples of {MAX_STRIDE}, got {height}x{width}")
    import warnings

    import onnx

    model.set_temperature(1.0)
    # the wrapper must be in eval mode itself: the exporter restores the *wrapper's* mode afterwards, and a
    # fresh wrapper in train mode would switch the wrapped model to train mode (BatchNorm on batch statistics)
    wrapper = ExportWrapper(model).eval()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    x = torch.zeros(1, 3, height, width)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(wrapper, (x,), str(path), dynamo=False, opset_version=opset,
                          input_names=["images"], output_names=["boxes", "scores"], do_constant_folding=True)
    if check:
        onnx.checker.check_model(onnx.load(str(path)), full_check=True)
    return path
