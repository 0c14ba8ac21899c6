"""Inference: :class:`SOFEPNetDetector` (image in, ``(N, 6) [x1, y1, x2, y2, score, cls]`` out), NMS, checkpoints.

``detect`` pads the image right/bottom to a multiple of 32 (grey 114, no resizing; or letterboxes to ``imgsz`` when
given), runs the model on BGR input scaled to [0, 1], keeps boxes whose class score >= ``conf``, applies
class-aware NMS at IoU ``iou``, caps at ``max_det`` and returns boxes clipped to the image, in its pixels, sorted by
score. The output is the detection array the patched trackers take (``x1, y1, x2, y2, score, cls``).

``load_checkpoint`` reads a file written by ``save_checkpoint`` (``torch.load(weights_only=True)``); anything else
(a junk file, a checkpoint of another program, weights with NaN / inf) is a ``ValueError`` of ours.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import torch

from .model import MAX_STRIDE, ModelSpec, SOFEPNet

PAD_VALUE = 114


def nms(boxes: torch.Tensor, scores: torch.Tensor, iou: float, max_keep: int | None = None) -> torch.Tensor:
    """Greedy NMS (our own): indices kept, by descending score; a box is dropped when its IoU with a kept,
    higher-scored box exceeds ``iou``. Stops after ``max_keep`` (>= 1) boxes. O(N * kept) time, O(N) memory."""
    if max_keep is not None:
        max_keep = _check_count("max_keep", max_keep)
    n = int(boxes.shape[0])
    if n == 0:
        return torch.zeros(0, dtype=torch.long, device=boxes.device)
    order = np.argsort(-scores.detach().cpu().numpy(), kind="stable")
    b = boxes.detach().cpu().numpy().astype(np.float64)[order]
    area = np.clip(b[:, 2] - b[:, 0], 0, None) * np.clip(b[:, 3] - b[:, 1], 0, None)
    suppressed = np.zeros(n, bool)
    keep = []
    limit = n if max_keep is None else int(max_keep)
    for i in range(n):
        if suppressed[i]:
            continue
        keep.append(i)
        if len(keep) >= limit:
            break
        r = slice(i + 1, n)
        w = np.clip(np.minimum(b[i, 2], b[r, 2]) - np.maximum(b[i, 0], b[r, 0]), 0, None)
        h = np.clip(np.minimum(b[i, 3], b[r, 3]) - np.maximum(b[i, 1], b[r, 1]), 0, None)
        inter = w * h
        union = area[i] + area[r] - inter
        ov = np.divide(inter, union, out=np.zeros_like(inter), where=union > 0)
        suppressed[r] |= ov > iou
    return torch.as_tensor(order[keep], dtype=torch.long, device=boxes.device)


def _check_count(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an int >= 1; got {value!r}")
    return int(value)


def postprocess(boxes: torch.Tensor, scores: torch.Tensor, conf: float = 0.25, iou: float = 0.6,
                max_det: int = 300, max_candidates: int = 10000) -> torch.Tensor:
    """One image: boxes (A, 4), scores (A, C) -> (N, 6) after thresholding (per class) and class-aware NMS;
    ``max_det`` (>= 1) caps N."""
    max_det = _check_count("max_det", max_det)
    max_candidates = _check_count("max_candidates", max_candidates)
    idx, cls = torch.nonzero(scores >= conf, as_tuple=True)
    sc = scores[idx, cls]
    if sc.numel() > max_candidates:
        top = sc.topk(max_candidates).indices
        idx, cls, sc = idx[top], cls[top], sc[top]
    bx = boxes[idx]
    offset = cls.to(bx.dtype).unsqueeze(1) * (bx.abs().max() + 1.0 if bx.numel() else 1.0)
    keep = nms(bx + offset, sc, iou, max_det)
    return torch.cat((bx[keep], sc[keep, None], cls[keep, None].to(bx.dtype)), 1)


def save_checkpoint(path: str | Path, model: SOFEPNet, extra: dict | None = None, half: bool = False) -> None:
    state = {k: (v.half() if half and v.is_floating_point() else v) for k, v in model.state_dict().items()}
    torch.save({"spec": dataclasses.asdict(model.spec), "state_dict": state, **(extra or {})}, str(path))


def load_checkpoint(path: str | Path, device: str | torch.device = "cpu") -> SOFEPNet:
    """The SOFEPNet of a ``save_checkpoint`` file, in eval mode on ``device``. ``FileNotFoundError`` for a missing
    file; ``ValueError`` for one that is not such a checkpoint or holds non-finite weights."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"SOFEPNet weights not found: {path}")
    try:
        ckpt = torch.load(str(path), map_location=device, weights_only=True)
    except Exception as exc:  # torch raises several types (and advice to unpickle arbitrary code) for such files
        raise ValueError(f"{path} is not a SOFEPNet checkpoint: torch.load(weights_only=True) cannot read it "
                         f"({type(exc).__name__}); use a file written by 'socialtrack detector train'") from None
    if not isinstance(ckpt, dict) or not isinstance(ckpt.get("spec"), dict) or not isinstance(ckpt.get("state_dict"), dict):
        raise ValueError(f"{path} is not a SOFEPNet checkpoint (needs 'spec' and 'state_dict')")
    state = ckpt["state_dict"]
    if not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ValueError(f"{path} is not a SOFEPNet checkpoint: its state_dict holds non-tensors")
    bad = sorted(k for k, v in state.items() if v.is_floating_point() and not torch.isfinite(v).all())
    if bad:
        raise ValueError(f"{path}: SOFEPNet weights contain NaN or inf in {bad[:5]}{' ...' if len(bad) > 5 else ''}")
    spec = dict(ckpt["spec"])
    spec["names"] = tuple(spec.get("names", ()))
    try:
        model = SOFEPNet(ModelSpec(**spec))
        model.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in state.items()})
    except (TypeError, ValueError, RuntimeError, KeyError) as exc:
        raise ValueError(f"{path} is not a checkpoint of this SOFEPNet (spec {spec}): {exc}") from exc
    model.set_temperature(1.0)
    return model.to(device).eval()


class SOFEPNetDetector:
    """``SOFEPNetDetector(weights, device="cpu").detect(image_bgr) -> (N, 6) [x1, y1, x2, y2, score, cls]``.

    ``weights=None`` builds an untrained model (``size``, ``neck``, ``num_classes`` pick it): its class scores sit
    at the initial prior of about 0.01, below the default ``conf`` of 0.25, so it detects nothing.
    """

    def __init__(self, weights: str | Path | None = None, device: str = "cpu", conf: float = 0.25,
                 iou: float = 0.6, max_det: int = 300, imgsz: int | None = None, size: str = "n",
                 neck: str = "ded", num_classes: int = 3):
        if not 0.0 <= conf <= 1.0 or not 0.0 <= iou <= 1.0:
            raise ValueError(f"conf and iou must be in [0, 1], got conf={conf}, iou={iou}")
        if imgsz is not None and (imgsz <= 0 or imgsz % MAX_STRIDE):
            raise ValueError(f"imgsz must be a positive multiple of {MAX_STRIDE}, got {imgsz}")
        max_det = _check_count("max_det", max_det)
        self.device = torch.device(device)
        if weights is None:
            self.model = SOFEPNet(ModelSpec(size, neck, num_classes)).to(self.device).eval()
            self.model.set_temperature(1.0)
        else:
            self.model = load_checkpoint(weights, self.device)
        self.conf, self.iou, self.max_det, self.imgsz = conf, iou, max_det, imgsz
        self.names = self.model.spec.names or tuple(str(i) for i in range(self.model.num_classes))

    @staticmethod
    def _check(image: np.ndarray) -> np.ndarray:
        if not isinstance(image, np.ndarray):
            raise ValueError(f"image must be a numpy array (H, W, 3) BGR, got {type(image).__name__}")
        if image.ndim != 3 or image.shape[2] != 3:
            raise ValueError(f"image must have shape (H, W, 3) BGR, got {image.shape}")
        if image.shape[0] == 0 or image.shape[1] == 0:
            raise ValueError(f"image is empty: shape {image.shape}")
        if image.dtype != np.uint8:
            raise ValueError(f"image must be uint8 (0-255), got dtype {image.dtype}")
        return image

    def preprocess(self, image: np.ndarray) -> tuple[torch.Tensor, float]:
        """BGR uint8 (H, W, 3) -> (1, 3, H', W') float tensor padded to multiples of 32, and the scale applied."""
        image = self._check(image)
        r = 1.0
        if self.imgsz is not None:
            import cv2

            h, w = image.shape[:2]
            r = self.imgsz / max(h, w)
            image = cv2.resize(image, (max(1, round(w * r)), max(1, round(h * r))), interpolation=cv2.INTER_LINEAR)
        h, w = image.shape[:2]
        ph, pw = -h % MAX_STRIDE, -w % MAX_STRIDE
        if ph or pw:
            image = np.pad(image, ((0, ph), (0, pw), (0, 0)), constant_values=PAD_VALUE)
        x = torch.from_numpy(np.ascontiguousarray(image.transpose(2, 0, 1))).to(self.device).float().div_(255.0)
        return x.unsqueeze(0), r

    @torch.no_grad()
    def raw_scores(self, image: np.ndarray) -> torch.Tensor:
        """Sigmoid class scores (A, C) of every anchor (before thresholding / NMS)."""
        x, _ = self.preprocess(image)
        return self.model.predict(x)[1][0]

    @torch.no_grad()
    def detect(self, image: np.ndarray) -> np.ndarray:
        h, w = self._check(image).shape[:2]
        x, r = self.preprocess(image)
        boxes, scores = self.model.predict(x)
        det = postprocess(boxes[0], scores[0], self.conf, self.iou, self.max_det).cpu().numpy().astype(np.float64)
        det[:, :4] /= r
        det[:, [0, 2]] = det[:, [0, 2]].clip(0, w)
        det[:, [1, 3]] = det[:, [1, 3]].clip(0, h)
        return det.reshape(-1, 6)

    __call__ = detect
