"""SOFEPNet — the small-object detector of SocialTrack (paper §3.B), a separate plug-in.

Nothing outside this package imports it, and it imports no tracking module. Public API:

* ``SOFEPNetDetector(weights=None, device="cpu").detect(image_bgr) -> (N, 6) [x1, y1, x2, y2, score, cls]``
* ``build_model(size="n"|"s", neck="ded"|"fpn", num_classes=3)`` -> :class:`SOFEPNet`
* layers: ``DynamicConv2d`` (Chen et al. 2020), ``DySample`` (Eq. 1), ``DUSS`` / ``DEDNeck`` (Eqs. 1-2)
* ``export_onnx``, ``evaluate_map``, ``synthetic.make_image`` / ``write_yolo_dataset``
* CLI: ``socialtrack detector train | export --onnx | synth``
"""
from __future__ import annotations

from importlib import import_module
from typing import Any

_LAZY = {
    "SOFEPNetDetector": ("infer", "SOFEPNetDetector"),
    "load_checkpoint": ("infer", "load_checkpoint"),
    "save_checkpoint": ("infer", "save_checkpoint"),
    "SOFEPNet": ("model", "SOFEPNet"),
    "ModelSpec": ("model", "ModelSpec"),
    "build_model": ("model", "build_model"),
    "DEDNeck": ("model", "DEDNeck"),
    "FPNNeck": ("model", "FPNNeck"),
    "DUSS": ("model", "DUSS"),
    "DySample": ("layers", "DySample"),
    "DynamicConv2d": ("layers", "DynamicConv2d"),
    "DetectionLoss": ("loss", "DetectionLoss"),
    "TaskAlignedAssigner": ("loss", "TaskAlignedAssigner"),
    "evaluate_map": ("metrics", "evaluate_map"),
    "export_onnx": ("export", "export_onnx"),
}

__all__ = list(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(import_module(f"{__name__}.{module}"), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
