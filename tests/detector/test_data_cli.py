"""Synthetic generator, dataset loaders (YOLO / MOT / UAVDT layouts) and the `socialtrack detector` CLI."""
import csv

import cv2
import numpy as np
import pytest

from socialtrack_plugins.cli import main
from socialtrack_plugins.detector.data import DetectionDataset, collate, letterbox, load_dataset, load_yolo
from socialtrack_plugins.detector.synthetic import make_image, write_yolo_dataset


def test_synthetic_is_seeded_and_small_objects():
    a, la = make_image(7, 3)
    b, lb = make_image(7, 3)
    c, _ = make_image(7, 4)
    assert np.array_equal(a, b) and np.array_equal(la, lb) and not np.array_equal(a, c)
    labs = np.concatenate([make_image(7, i)[1] for i in range(10)])
    long_side = np.maximum(labs[:, 3] - labs[:, 1], labs[:, 4] - labs[:, 2])
    assert long_side.min() >= 4 - 1e-6 and long_side.max() <= 32 + 1e-6
    assert set(np.unique(labs[:, 0]).astype(int)) == {0, 1, 2}
    assert (labs[:, 1:] >= 0).all() and (labs[:, 1:] <= 256).all()
    assert len(labs) >= 10 * 12


def test_yolo_roundtrip_and_dataset(tmp_path):
    root = write_yolo_dataset(tmp_path / "syn", num_train=3, num_val=2, size=64, seed=1)
    items, names = load_yolo(root / "data.yaml", "val")
    assert names == ("car", "truck", "person") and len(items) == 2
    _, lab = make_image(1, 3, (64, 64))  # val image 0 is index num_train
    np.testing.assert_allclose(items[0][1], lab, atol=1e-3)
    ds = DetectionDataset(items, 96)  # letterbox 64 -> 96 scales labels by 1.5
    np.testing.assert_allclose(ds.labels[0][:, 1:], np.clip(lab[:, 1:] * 1.5, 0, 96)[
        ((lab[:, 3] - lab[:, 1]) * 1.5 > 1) & ((lab[:, 4] - lab[:, 2]) * 1.5 > 1)], atol=2e-3)
    imgs, boxes, labels, mask = collate([ds[0], ds[1]])
    assert imgs.shape == (2, 3, 96, 96) and mask.sum() == len(ds.labels[0]) + len(ds.labels[1])
    with pytest.raises(ValueError):
        DetectionDataset(items, 100)
    with pytest.raises(ValueError):
        load_yolo(root, "test")


def test_letterbox():
    img = np.zeros((50, 100, 3), np.uint8)
    out, r = letterbox(img, 64)
    assert out.shape == (64, 64, 3) and r == pytest.approx(0.64)
    assert (out[33:] == 114).all()


def _write_frames(folder, names):
    folder.mkdir(parents=True, exist_ok=True)
    for n in names:
        cv2.imwrite(str(folder / n), np.zeros((40, 60, 3), np.uint8))


def test_mot_and_uavdt_layouts(tmp_path):
    # MOT: seq/img1/000001.jpg, seq/gt/gt.txt (frame,id,x,y,w,h,flag,class,vis); 4 frames -> train 1..3, val 4
    seq = tmp_path / "mot" / "SEQ-01"
    _write_frames(seq / "img1", [f"{i:06d}.jpg" for i in range(1, 5)])
    (seq / "gt").mkdir()
    (seq / "gt" / "gt.txt").write_text("1,1,10,5,8,12,1,1,1\n1,2,0,0,5,5,0,1,1\n4,1,12,6,8,12,1,1,1\n4,3,1,1,4,4,1,7,1\n")
    tr, _ = load_dataset("mot", tmp_path / "mot", "train")
    va, _ = load_dataset("mot", tmp_path / "mot", "val")
    assert len(tr) == 3 and len(va) == 1
    np.testing.assert_allclose(tr[0][1], [[0, 10, 5, 18, 17]])  # flag-0 row dropped
    np.testing.assert_allclose(va[0][1], [[0, 12, 6, 20, 18]])  # class 7 not in the map
    # UAVDT: IMAGES/M0001/img000001.jpg, GT/M0001_gt_whole.txt with category 1..3
    _write_frames(tmp_path / "uav" / "M0001", [f"img{i:06d}.jpg" for i in range(1, 5)])
    (tmp_path / "gt").mkdir()
    (tmp_path / "gt" / "M0001_gt_whole.txt").write_text("2,1,3,4,10,6,1,1,3\n4,1,3,4,10,6,1,1,2\n")
    tr, names = load_dataset("uavdt", tmp_path / "uav", "train", gt=tmp_path / "gt")
    assert names == ("car", "truck", "bus") and len(tr) == 3
    np.testing.assert_allclose(tr[1][1], [[2, 3, 4, 13, 10]])
    with pytest.raises(ValueError, match="--gt"):
        load_dataset("uavdt", tmp_path / "uav", "train")
    with pytest.raises(ValueError, match="unknown dataset format"):
        load_dataset("coco", tmp_path, "train")


def test_cli_train_and_export(tmp_path, capsys):
    root = write_yolo_dataset(tmp_path / "syn", num_train=4, num_val=2, size=64, seed=2)
    out = tmp_path / "run"
    rc = main(["detector", "train", "--data", str(root / "data.yaml"), "--epochs", "1", "--batch", "2",
               "--imgsz", "64", "--warmup-iters", "1", "--out", str(out)])
    assert rc == 0
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert len(rows) == 1 and {"map50", "map50_95", "loss", "lr"} <= set(rows[0])
    assert float(rows[0]["lr"]) < 0.01 and 0.0 <= float(rows[0]["map50"]) <= 1.0
    assert (out / "best.pt").is_file() and (out / "last.pt").is_file()
    pytest.importorskip("onnx")
    onnx_path = tmp_path / "m.onnx"
    rc = main(["detector", "export", "--onnx", "--weights", str(out / "last.pt"), "--height", "64", "--width",
               "64", "--out", str(onnx_path)])
    assert rc == 0 and onnx_path.stat().st_size > 1000
    assert "wrote" in capsys.readouterr().out


def test_detector_imports_no_tracking_module_and_nothing_imports_it():
    import ast
    from pathlib import Path

    pkg = Path(__file__).resolve().parents[2] / "socialtrack_plugins"
    banned = ("socialtrack_plugins.motion", "socialtrack_plugins.social", "socialtrack_plugins.adapters",
              "socialtrack_plugins.evaluation", "boxmot", "ultralytics")
    for f in (pkg / "detector").glob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                assert not any(n.startswith(banned) for n in names), (f.name, names)
    # outside the detector package only the CLI dispatcher names it (as a string, imported on demand)
    for f in pkg.rglob("*.py"):
        if "detector" in f.relative_to(pkg).parts:
            continue
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                assert not any("detector" in n for n in names), (str(f), names)
