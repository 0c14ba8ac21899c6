"""SOFEPNet model, detector API, overfit, ONNX export."""
import numpy as np
import pytest
import torch

from socialtrack_plugins.detector.infer import SOFEPNetDetector
from socialtrack_plugins.detector.loss import DetectionLoss
from socialtrack_plugins.detector.model import STRIDES, ModelSpec, build_model
from socialtrack_plugins.detector.train import SGD, cosine_lr

torch.set_num_threads(1)


@pytest.mark.parametrize("neck", ["ded", "fpn"])
def test_output_shapes(neck):
    m = build_model("n", neck, num_classes=2).eval()
    for h, w in ((64, 64), (96, 160)):
        with torch.no_grad():
            raw = m(torch.zeros(1, 3, h, w))
        a = sum((h // s) * (w // s) for s in STRIDES)
        assert raw.shape == (1, a, 4 + 2)
    with pytest.raises(ValueError, match="multiples of 32"):
        m(torch.zeros(1, 3, 70, 64))
    with pytest.raises(ValueError, match=r"\(B, 3, H, W\)"):
        m(torch.zeros(1, 1, 64, 64))


def test_neck_strides_and_sizes():
    m = build_model("n", "ded")
    feats = m.backbone(torch.zeros(1, 3, 64, 96))
    assert [f.shape[-1] for f in feats] == [24, 12, 6, 3]  # strides 4, 8, 16, 32
    outs = m.neck(feats)
    assert [tuple(o.shape[-2:]) for o in outs] == [(16, 24), (8, 12), (4, 6)]  # strides 4, 8, 16
    n_params = lambda mod: sum(p.numel() for p in mod.parameters())  # noqa: E731
    assert n_params(build_model("s")) > 3 * n_params(build_model("n"))  # width 0.5 vs 0.25
    with pytest.raises(ValueError):
        ModelSpec(size="x")
    with pytest.raises(ValueError):
        ModelSpec(neck="bifpn")


@pytest.mark.parametrize("hw", [(50, 70), (64, 64), (33, 100)])
def test_detector_pads_non_multiples_and_returns_image_pixels(hw):
    det = SOFEPNetDetector(None, conf=0.0, max_det=50)
    img = np.random.default_rng(0).integers(0, 255, (*hw, 3), dtype=np.uint8)
    x, r = det.preprocess(img)
    assert x.shape[-2] % 32 == 0 and x.shape[-1] % 32 == 0 and x.shape[-2] >= hw[0] and x.shape[-1] >= hw[1]
    assert r == 1.0
    out = det.detect(img)
    assert out.shape == (50, 6) and out.dtype == np.float64
    assert (out[:, [0, 2]] >= 0).all() and (out[:, [0, 2]] <= hw[1]).all()
    assert (out[:, [1, 3]] >= 0).all() and (out[:, [1, 3]] <= hw[0]).all()
    assert np.all(np.diff(out[:, 4]) <= 0)  # sorted by score


def test_blank_image_untrained_gives_empty_array():
    det = SOFEPNetDetector(None)  # conf 0.25
    blank = np.full((100, 130, 3), 114, np.uint8)
    # honest reason it is empty: an untrained head scores every anchor near its prior of 0.01, far below conf
    scores = det.raw_scores(blank)
    assert float(scores.max()) < 0.05
    out = det.detect(blank)
    assert out.shape == (0, 6)


def test_bad_input_raises_value_error():
    det = SOFEPNetDetector(None)
    for bad in (np.zeros((10, 10), np.uint8), np.zeros((10, 10, 4), np.uint8), np.zeros((0, 10, 3), np.uint8),
                np.zeros((10, 10, 3), np.float32), [[0, 0, 0]]):
        with pytest.raises(ValueError):
            det.detect(bad)
    with pytest.raises(ValueError):
        SOFEPNetDetector(None, conf=1.5)
    with pytest.raises(ValueError):
        SOFEPNetDetector(None, imgsz=100)
    with pytest.raises(FileNotFoundError):
        SOFEPNetDetector("no/such/weights.pt")


def test_overfit_one_tiny_batch():
    torch.manual_seed(0)
    m = build_model("n", "ded", num_classes=2)
    m.set_temperature(1.0)
    crit = DetectionLoss(2)
    x = torch.rand(2, 3, 64, 64) * 0.2
    boxes = torch.tensor([[[8.0, 8, 20, 16], [30, 40, 38, 48]], [[40.0, 10, 56, 30], [0, 0, 0, 0]]])
    labels = torch.tensor([[0, 1], [1, -1]])
    mask = torch.tensor([[True, True], [True, False]])
    for b in range(2):  # paint the objects so there is something to see
        for (x1, y1, x2, y2), lab, ok in zip(boxes[b], labels[b], mask[b]):
            if ok:
                x[b, int(lab), int(y1) : int(y2), int(x1) : int(x2)] = 1.0
    opt = SGD([{"params": m.parameters()}], lr=0.01, momentum=0.9)
    losses = []
    # A schedule long enough that the drop is not marginal: with BN on a batch of two, single steps are noisy and
    # the path depends on the floating-point order (threads, CPU); over 100 steps the last ten losses average 0.12 to
    # 0.21 of the first across four seeds and 1 or 2 threads here, so the bound of one half does not ride on that path.
    for _ in range(100):
        loss, _ = crit(m(x), m.feature_shapes(64, 64), boxes, labels, mask)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert all(np.isfinite(losses))
    assert np.mean(losses[-10:]) < 0.5 * losses[0], losses


def test_sgd_update_and_cosine_schedule():
    p = torch.nn.Parameter(torch.tensor([1.0, -2.0]))
    opt = SGD([{"params": [p], "weight_decay": 0.1}], lr=0.5, momentum=0.9, nesterov=True)
    g1, g2 = torch.tensor([0.2, 0.4]), torch.tensor([-0.1, 0.3])
    p0 = p.detach().clone()
    p.grad = g1.clone()
    opt.step()
    d1 = g1 + 0.1 * p0  # buf1 = d1; nesterov step d1 + 0.9 buf1
    p1 = p0 - 0.5 * (d1 + 0.9 * d1)
    torch.testing.assert_close(p.detach(), p1)
    p.grad = g2.clone()
    opt.step()
    d2 = g2 + 0.1 * p1
    buf2 = 0.9 * d1 + d2
    torch.testing.assert_close(p.detach(), p1 - 0.5 * (d2 + 0.9 * buf2))
    # cosine 0.01 -> 0.0001 (paper), after warm-up
    assert cosine_lr(0, 100, 0.01, 1e-4, 0) == pytest.approx(0.01)
    assert cosine_lr(50, 100, 0.01, 1e-4, 0) == pytest.approx((0.01 + 1e-4) / 2)
    assert cosine_lr(100, 100, 0.01, 1e-4, 0) == pytest.approx(1e-4)
    assert cosine_lr(0, 100, 0.01, 1e-4, 10) == pytest.approx(0.001)


def test_onnx_export_checker_and_torch_match(tmp_path):
    onnx = pytest.importorskip("onnx")
    from socialtrack_plugins.detector.export import export_onnx

    torch.manual_seed(0)
    m = build_model("n", "ded", num_classes=3)
    # make BN statistics non-trivial so a train/eval mix-up would show
    m.train()
    with torch.no_grad():
        for _ in range(2):
            m(torch.rand(2, 3, 64, 96))
    m.eval()
    path = export_onnx(m, tmp_path / "m.onnx", 64, 96)
    model = onnx.load(str(path))
    onnx.checker.check_model(model, full_check=True)
    assert [o.name for o in model.graph.output] == ["boxes", "scores"]
    assert not m.training  # export left the model in eval mode
    x = torch.rand(1, 3, 64, 96)
    with torch.no_grad():
        boxes, scores = m.predict(x)
    ort = pytest.importorskip("onnxruntime", reason="onnxruntime not installed: only the onnx.checker test ran")
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    ob, osc = sess.run(None, {"images": x.numpy()})
    np.testing.assert_allclose(ob, boxes.numpy(), atol=1e-3, rtol=1e-4)
    np.testing.assert_allclose(osc, scores.numpy(), atol=1e-5, rtol=1e-4)
    with pytest.raises(ValueError):
        export_onnx(m, tmp_path / "bad.onnx", 60, 96)
