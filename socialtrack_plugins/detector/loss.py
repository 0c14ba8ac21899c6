"""Label assignment and loss of the SOFEPNet head (the paper gives neither; these are our documented choices).

Assignment — task-aligned assignment (TAL, Feng et al., "TOOD", ICCV 2021), batched over images and objects:

1. Candidates of a ground-truth box: anchor points whose centre lies inside the box, or inside the square of
   half-size ``center_radius * stride`` around the box centre (the centre prior of YOLOX, Ge et al. 2021; it
   gives a 4-px object candidates at every level, which "inside the box" alone may not).
2. Alignment metric of candidate ``a`` for object ``m``: ``t = s^alpha * u^beta`` with ``s`` the predicted
   score of the object's class and ``u`` the IoU of the predicted box with the object (both detached),
   ``alpha = 0.5``, ``beta = 6`` (YOLOv8's values).
3. The ``topk = 10`` candidates of largest ``t`` per object are positives; an anchor that is positive for several
   objects keeps the one with the largest IoU.
4. Soft class target of a positive: ``t / max_t(m) * max_u(m)`` (per object normalisation, TOOD), on its class.

Loss (per batch, normalised by the sum of soft targets ``S``):
``L = box_gain * sum_pos w * (1 - CIoU) / S + cls_gain * sum_all BCE(logit, soft target) / S`` with ``w`` the
positive's soft target. CIoU: Zheng et al. 2020 (IoU - rho^2/c^2 - alpha v).
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from .model import decode_boxes, make_anchors

EPS = 1e-9


def box_iou_pairwise(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """IoU of xyxy boxes broadcast elementwise: a (..., 4), b (..., 4) -> (...)."""
    lt = torch.maximum(a[..., :2], b[..., :2])
    rb = torch.minimum(a[..., 2:], b[..., 2:])
    inter = (rb - lt).clamp(min=0).prod(-1)
    area_a = (a[..., 2:] - a[..., :2]).clamp(min=0).prod(-1)
    area_b = (b[..., 2:] - b[..., :2]).clamp(min=0).prod(-1)
    return inter / (area_a + area_b - inter + EPS)


def ciou(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Complete IoU (Zheng et al. 2020) of xyxy boxes, elementwise."""
    iou = box_iou_pairwise(a, b)
    cw = torch.maximum(a[..., 2], b[..., 2]) - torch.minimum(a[..., 0], b[..., 0])
    ch = torch.maximum(a[..., 3], b[..., 3]) - torch.minimum(a[..., 1], b[..., 1])
    c2 = cw**2 + ch**2 + EPS
    rho2 = ((a[..., 0] + a[..., 2] - b[..., 0] - b[..., 2]) ** 2 + (a[..., 1] + a[..., 3] - b[..., 1] - b[..., 3]) ** 2) / 4
    wa, ha = a[..., 2] - a[..., 0], (a[..., 3] - a[..., 1]).clamp(min=EPS)
    wb, hb = b[..., 2] - b[..., 0], (b[..., 3] - b[..., 1]).clamp(min=EPS)
    v = (4 / math.pi**2) * (torch.atan(wb / hb) - torch.atan(wa / ha)) ** 2
    with torch.no_grad():
        alpha = v / (v - iou + 1).clamp(min=1e-7)  # 0/0 when boxes coincide in float32
    return iou - (rho2 / c2 + v * alpha)


class TaskAlignedAssigner:
    """TAL (see module docstring). All tensors batched: B images, M (padded) objects, A anchors, C classes."""

    def __init__(self, topk: int = 10, alpha: float = 0.5, beta: float = 6.0, center_radius: float = 2.5):
        self.topk, self.alpha, self.beta, self.center_radius = topk, alpha, beta, center_radius

    @torch.no_grad()
    def __call__(self, scores, boxes, anchors, strides, gt_boxes, gt_labels, gt_mask):
        """scores (B,A,C) in [0,1], boxes (B,A,4) xyxy, anchors (A,2), strides (A,), gt_boxes (B,M,4),
        gt_labels (B,M) long, gt_mask (B,M) bool. Returns fg (B,A) bool, target boxes (B,A,4), target scores (B,A,C).
        """
        b, a, c = scores.shape
        m = gt_boxes.shape[1]
        if m == 0:
            return (torch.zeros(b, a, dtype=torch.bool, device=scores.device), torch.zeros_like(boxes),
                    torch.zeros_like(scores))
        ax, ay = anchors[:, 0].view(1, 1, a), anchors[:, 1].view(1, 1, a)
        x1, y1, x2, y2 = (gt_boxes[..., i].unsqueeze(-1) for i in range(4))  # (B,M,1)
        in_box = (ax > x1) & (ax < x2) & (ay > y1) & (ay < y2)
        cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
        r = self.center_radius * strides.view(1, 1, a)
        in_ctr = ((ax - cx).abs() < r) & ((ay - cy).abs() < r)
        cand = (in_box | in_ctr) & gt_mask.unsqueeze(-1)  # (B,M,A)

        iou = box_iou_pairwise(gt_boxes.unsqueeze(2), boxes.unsqueeze(1)).clamp(min=0)  # (B,M,A)
        lab = gt_labels.clamp(min=0).unsqueeze(-1).expand(b, m, a)
        s = torch.gather(scores.transpose(1, 2), 1, lab)  # (B,M,A): score of the object's class
        align = s.pow(self.alpha) * iou.pow(self.beta) * cand

        k = min(self.topk, a)
        top_idx = align.topk(k, dim=-1).indices  # (B,M,k)
        topk_mask = torch.zeros_like(cand).scatter_(-1, top_idx, True)
        pos = topk_mask & cand  # (B,M,A)

        # an anchor positive for several objects keeps the one of largest IoU
        multi = pos.sum(1, keepdim=True) > 1
        if multi.any():
            best = iou.masked_fill(~pos, -1).argmax(1, keepdim=True)  # (B,1,A)
            keep = torch.zeros_like(pos).scatter_(1, best, True)
            pos = torch.where(multi, keep & pos, pos)
        fg = pos.any(1)  # (B,A)
        gt_idx = pos.float().argmax(1)  # (B,A)

        t_boxes = torch.gather(gt_boxes, 1, gt_idx.unsqueeze(-1).expand(b, a, 4))
        t_labels = torch.gather(gt_labels.clamp(min=0), 1, gt_idx)

        align = align * pos
        max_align = align.amax(-1, keepdim=True)
        max_iou = (iou * pos).amax(-1, keepdim=True)
        norm = (align * max_iou / (max_align + EPS)).amax(1)  # (B,A)
        t_scores = F.one_hot(t_labels, c).to(scores.dtype) * (norm * fg).unsqueeze(-1)
        return fg, t_boxes, t_scores


class DetectionLoss:
    """TAL + CIoU + BCE (module docstring). Call with raw head outputs and padded targets."""

    def __init__(self, num_classes: int, box_gain: float = 7.5, cls_gain: float = 1.0, **assigner_kw):
        self.nc = num_classes
        self.box_gain, self.cls_gain = box_gain, cls_gain
        self.assigner = TaskAlignedAssigner(**assigner_kw)

    def __call__(self, raw: torch.Tensor, shapes, gt_boxes, gt_labels, gt_mask):
        """raw (B,A,4+C); shapes: the (h, w) of each output level; gt_* padded per image.

        Returns (total loss, dict of detached components).
        """
        anchors, strides = make_anchors(shapes, dtype=raw.dtype, device=raw.device)
        boxes = decode_boxes(raw[..., :4], anchors, strides)
        logits = raw[..., 4:]
        fg, t_boxes, t_scores = self.assigner(logits.detach().sigmoid(), boxes.detach(), anchors, strides,
                                              gt_boxes, gt_labels, gt_mask)
        s_sum = t_scores.sum().clamp(min=1.0)
        loss_cls = F.binary_cross_entropy_with_logits(logits, t_scores, reduction="sum") / s_sum
        if fg.any():
            w = t_scores.sum(-1)[fg]
            loss_box = ((1.0 - ciou(boxes[fg], t_boxes[fg])) * w).sum() / s_sum
        else:
            loss_box = raw.sum() * 0.0
        total = self.box_gain * loss_box + self.cls_gain * loss_cls
        return total, {"box": float(loss_box.detach()), "cls": float(loss_cls.detach()), "num_fg": int(fg.sum())}
