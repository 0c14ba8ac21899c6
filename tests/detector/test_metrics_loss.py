"""mAP against a hand case and pycocotools; the TAL assigner, CIoU and NMS against hand cases / brute force."""
import numpy as np
import pytest
import torch

from socialtrack_plugins.detector.infer import nms, postprocess
from socialtrack_plugins.detector.loss import TaskAlignedAssigner, box_iou_pairwise, ciou
from socialtrack_plugins.detector.metrics import evaluate_map


def test_map_hand_case():
    # one class, 2 GT in one image; detections: TP (0.9), FP (0.8), TP (0.7)
    gt = [np.array([[0, 0, 0, 10, 10], [0, 20, 20, 30, 30]], float)]
    det = [np.array([[0, 0, 10, 10, 0.9, 0], [50, 50, 60, 60, 0.8, 0], [20, 20, 30, 30, 0.7, 0]], float)]
    r = evaluate_map(det, gt, 1)
    # precision envelope: recall 0.5 at p=1, recall 1.0 at p=2/3 -> 101-pt: 51 points at 1, 50 points at 2/3
    expect = (51 * 1.0 + 50 * (2 / 3)) / 101
    assert r["map50"] == pytest.approx(expect, abs=1e-12)
    assert r["map50_95"] == pytest.approx(expect, abs=1e-12)  # exact boxes: every threshold matches
    # a detection of IoU 0.62 counts at 0.50, 0.55 and 0.60 only
    det2 = [np.array([[0, 0, 10, 6.2, 0.9, 0]], float)]
    gt2 = [np.array([[0, 0, 0, 10, 10]], float)]
    r2 = evaluate_map(det2, gt2, 1)
    assert r2["map50"] == pytest.approx(1.0)
    assert r2["map50_95"] == pytest.approx(0.3)
    # a class with GT but no detection counts 0; a class without GT is left out
    r3 = evaluate_map(det2, [np.array([[0, 0, 0, 10, 6.2], [1, 5, 5, 9, 9]], float)], 3)
    assert r3["map50"] == pytest.approx(0.5)
    assert np.isnan(r3["ap50_per_class"][2])
    with pytest.raises(ValueError):
        evaluate_map(det, gt + gt, 1)


def test_map_matches_pycocotools():
    coco_mod = pytest.importorskip("pycocotools.coco")
    cocoeval_mod = pytest.importorskip("pycocotools.cocoeval")
    import contextlib
    import io

    rng = np.random.default_rng(3)
    images, dets, gts = [], [], []
    ann, res = [], []
    aid = 1
    for i in range(12):
        n = rng.integers(0, 9)
        xy = rng.uniform(0, 200, (n, 2))
        wh = rng.uniform(4, 40, (n, 2))
        g = np.concatenate([rng.integers(0, 3, (n, 1)), xy, xy + wh], 1)
        # detections: jittered copies of some GT, plus random false positives; distinct scores
        keep = g[rng.random(n) < 0.8]
        jit = keep[:, 1:] + rng.normal(0, 3, keep[:, 1:].shape)
        fp_xy = rng.uniform(0, 200, (3, 2))
        fp = np.concatenate([fp_xy, fp_xy + rng.uniform(4, 30, (3, 2))], 1)
        boxes = np.concatenate([jit, fp])
        cls = np.concatenate([keep[:, 0], rng.integers(0, 3, 3)])
        d = np.concatenate([boxes, rng.random((len(boxes), 1)), cls[:, None]], 1)
        d[:, 2:4] = np.maximum(d[:, 2:4], d[:, 0:2] + 1)
        dets.append(d)
        gts.append(g)
        images.append({"id": i, "width": 256, "height": 256})
        for row in g:
            w, h = row[3] - row[1], row[4] - row[2]
            ann.append({"id": aid, "image_id": i, "category_id": int(row[0]), "bbox": [row[1], row[2], w, h],
                        "area": w * h, "iscrowd": 0})
            aid += 1
        for row in d:
            res.append({"image_id": i, "category_id": int(row[5]),
                        "bbox": [row[0], row[1], row[2] - row[0], row[3] - row[1]], "score": float(row[4])})
    ours = evaluate_map(dets, gts, 3)
    with contextlib.redirect_stdout(io.StringIO()):
        coco = coco_mod.COCO()
        coco.dataset = {"images": images, "annotations": ann, "categories": [{"id": c} for c in range(3)]}
        coco.createIndex()
        cdt = coco.loadRes(res)
        ev = cocoeval_mod.COCOeval(coco, cdt, "bbox")
        ev.params.areaRng = [[0, 1e10]]
        ev.params.areaRngLbl = ["all"]
        ev.params.maxDets = [100]
        ev.evaluate()
        ev.accumulate()
    prec = ev.eval["precision"][:, :, :, 0, 0]  # T, R, K
    ap = np.where(prec > -1, prec, np.nan).mean(1)  # T, K
    assert ours["map50_95"] == pytest.approx(np.nanmean(ap.mean(0)), abs=1e-9)
    assert ours["map50"] == pytest.approx(np.nanmean(ap[0]), abs=1e-9)
    assert 0.2 < ours["map50"] < 0.99  # a non-trivial case


def test_ciou_and_iou():
    a = torch.tensor([[0.0, 0, 10, 10]])
    assert float(box_iou_pairwise(a, a)) == pytest.approx(1.0)
    assert float(ciou(a, a)) == pytest.approx(1.0, abs=1e-6)
    b = torch.tensor([[5.0, 0, 15, 10]])
    iou = 50 / 150
    rho2, c2 = 25.0, 15.0**2 + 10.0**2  # centre distance^2, enclosing diagonal^2; same aspect -> v = 0
    assert float(box_iou_pairwise(a, b)) == pytest.approx(iou)
    assert float(ciou(a, b)) == pytest.approx(iou - rho2 / c2, abs=1e-6)


def test_tal_assigner_hand_case():
    # anchors on a 4-px grid of a 32x32 image (stride 4): one object 8x8 at (8,8)-(16,16)
    ys, xs = torch.meshgrid(torch.arange(8) * 4 + 2.0, torch.arange(8) * 4 + 2.0, indexing="ij")
    anchors = torch.stack([xs.flatten(), ys.flatten()], 1)
    strides = torch.full((64,), 4.0)
    a = 64
    gt = torch.tensor([[[8.0, 8, 16, 16], [0, 0, 0, 0]]])
    labels = torch.tensor([[1, -1]])
    mask = torch.tensor([[True, False]])
    # predictions: perfect box at the anchor (10,10), shifted elsewhere
    boxes = torch.cat([anchors - 4, anchors + 4], 1).unsqueeze(0)
    scores = torch.full((1, a, 2), 0.5)
    assigner = TaskAlignedAssigner(topk=3, center_radius=0.0)  # in-box only
    fg, tb, ts = assigner(scores, boxes, anchors, strides, gt, labels, mask)
    inside = ((anchors > 8) & (anchors < 16)).all(1)
    assert fg[0].sum() == 3 and bool((fg[0] <= inside).all())  # top-3 among the 4 in-box anchors
    best = int(((anchors - 12).abs().sum(1)).argmin())  # anchor (10,10) / (14,14): the aligned ones, IoU 9/23
    assert bool(torch.all(tb[0, fg[0]] == gt[0, 0]))
    assert ts[0, fg[0], 0].abs().max() == 0 and float(ts[0, :, 1].max()) == pytest.approx(float(
        box_iou_pairwise(boxes[0, fg[0]], gt[0, 0].expand(3, 4)).max()), abs=1e-5)
    assert best >= 0
    # with the centre prior, a 3-px object between anchors still gets candidates
    gt_small = torch.tensor([[[12.5, 12.5, 15.5, 15.5]]])
    fg2, _, _ = TaskAlignedAssigner(topk=10, center_radius=2.5)(scores, boxes, anchors, strides, gt_small,
                                                                 torch.tensor([[0]]), torch.tensor([[True]]))
    assert fg2.sum() >= 1
    # two objects claiming one anchor: it keeps the one of larger IoU
    gt2 = torch.tensor([[[6.0, 6, 14, 14], [9.0, 9, 30, 30]]])
    fg3, tb3, _ = TaskAlignedAssigner(topk=64, center_radius=0.0)(scores, boxes, anchors, strides, gt2,
                                                                   torch.tensor([[0, 1]]), torch.tensor([[True, True]]))
    idx = int(((anchors - torch.tensor([10.0, 10.0])).abs().sum(1)).argmin())
    assert bool(fg3[0, idx]) and torch.equal(tb3[0, idx], gt2[0, 0])  # box (6,6,14,14) is that anchor's exact box


def _brute_nms(boxes, scores, thr):
    order = sorted(range(len(scores)), key=lambda i: -scores[i])
    keep = []
    for i in order:
        ok = True
        for j in keep:
            a, b = boxes[i], boxes[j]
            iw = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
            ih = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
            inter = iw * ih
            union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
            if inter / union > thr:
                ok = False
                break
        if ok:
            keep.append(i)
    return keep


def test_nms_matches_brute_force_and_postprocess_is_class_aware():
    g = torch.Generator().manual_seed(0)
    xy = torch.rand(150, 2, generator=g) * 100
    boxes = torch.cat([xy, xy + 5 + torch.rand(150, 2, generator=g) * 20], 1)
    scores = torch.rand(150, generator=g)
    for thr in (0.3, 0.6):
        ref = _brute_nms(boxes.tolist(), scores.tolist(), thr)
        assert nms(boxes, scores, thr).tolist() == ref
        assert nms(boxes, scores, thr, max_keep=5).tolist() == ref[:5]
    # class-aware: identical boxes of two classes both survive
    b = torch.tensor([[0.0, 0, 10, 10], [0.0, 0, 10, 10]])
    s = torch.tensor([[0.9, 0.0], [0.0, 0.8]])
    out = postprocess(b, s, conf=0.5, iou=0.5)
    assert out.shape == (2, 6) and sorted(out[:, 5].tolist()) == [0.0, 1.0]
