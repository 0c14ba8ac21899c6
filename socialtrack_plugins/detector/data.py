"""Training / validation data for SOFEPNet: YOLO-format and MOT / UAVDT-format datasets.

Every loader returns a list of ``(image_path, labels)`` with labels ``(N, 5) cls, x1, y1, x2, y2`` in the
original image's pixels, plus the class names.

* YOLO: a ``data.yaml`` (keys ``path``, ``train``, ``val``, ``names``; as written by
  :func:`synthetic.write_yolo_dataset` and by ultralytics) or a folder with ``images/{train,val}`` and
  ``labels/{train,val}``. Label files: one ``cls cx cy w h`` line per object, normalised to [0, 1].
* MOT (MOTChallenge layout): ``ROOT/<seq>/img1/<frame:06d>.jpg`` and ``ROOT/<seq>/gt/gt.txt``
  (``frame,id,x,y,w,h,flag,class,vis``); rows with flag 0 are dropped; ``classes`` maps MOT class ids to
  detector classes (default ``{1: 0}``, pedestrians). Train = the first half of each sequence's frames, val = the
  second half — the split rule of ``socialtrack_plugins.data.mot`` (``val_half_offset``).
* UAVDT: ``IMAGES/<seq>/img<frame:06d>.jpg`` and ``GT/<seq>_gt_whole.txt`` (``frame,id,x,y,w,h,out_of_view,
  occlusion,category``), category 1/2/3 = car/truck/bus -> classes 0/1/2; same half split.

Images are BGR (OpenCV), letterboxed to a square ``imgsz`` (longest side scaled to ``imgsz``, padded right/bottom
with grey 114), scaled to [0, 1]; the model is trained and run on BGR input.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import torch
import yaml

from socialtrack_plugins.data.mot import read_gt, val_half_offset

IMG_EXTS = (".jpg", ".jpeg", ".png", ".bmp")
PAD_VALUE = 114


def _yolo_label_path(img: Path) -> Path:
    parts = list(img.parts)
    for i in range(len(parts) - 1, -1, -1):
        if parts[i] == "images":
            parts[i] = "labels"
            break
    else:
        raise ValueError(f"YOLO image path has no 'images' folder: {img}")
    return Path(*parts).with_suffix(".txt")


def _read_yolo_labels(path: Path, w: int, h: int) -> np.ndarray:
    if not path.is_file() or path.stat().st_size == 0:
        return np.zeros((0, 5), np.float32)
    arr = np.loadtxt(path, dtype=np.float64, ndmin=2)
    if arr.shape[1] < 5:
        raise ValueError(f"{path}: YOLO labels need 5 columns 'cls cx cy w h', got {arr.shape[1]}")
    cx, cy, bw, bh = arr[:, 1] * w, arr[:, 2] * h, arr[:, 3] * w, arr[:, 4] * h
    return np.stack([arr[:, 0], cx - bw / 2, cy - bh / 2, cx + bw / 2, cy + bh / 2], 1).astype(np.float32)


def load_yolo(data: str | Path, split: str) -> tuple[list, tuple]:
    data = Path(data)
    if split not in ("train", "val"):
        raise ValueError(f"split must be 'train' or 'val', got {split!r}")
    names: tuple = ()
    if data.is_file():
        cfg = yaml.safe_load(data.read_text())
        root = (data.parent / cfg.get("path", ".")).resolve()
        if split not in cfg:
            raise ValueError(f"{data}: no {split!r} key")
        img_dir = root / cfg[split]
        nm = cfg.get("names", {})
        names = tuple(nm[k] for k in sorted(nm)) if isinstance(nm, dict) else tuple(nm)
    elif data.is_dir():
        img_dir = data / "images" / split
    else:
        raise FileNotFoundError(f"YOLO dataset not found: {data}")
    if not img_dir.is_dir():
        raise FileNotFoundError(f"YOLO image folder not found: {img_dir}")
    items = []
    for p in sorted(img_dir.iterdir()):
        if p.suffix.lower() in IMG_EXTS:
            items.append((p, None))  # labels read lazily (need the image size)
    if not items:
        raise ValueError(f"no images in {img_dir}")
    out = []
    for p, _ in items:
        h, w = _image_size(p)
        out.append((p, _read_yolo_labels(_yolo_label_path(p), w, h)))
    if not names:
        nc = int(max((lab[:, 0].max() + 1 for _, lab in out if len(lab)), default=1))
        names = tuple(str(i) for i in range(nc))
    return out, names


def _image_size(p: Path) -> tuple[int, int]:
    img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ValueError(f"cannot read image {p}")
    return img.shape[:2]


def _half_frames(frames: np.ndarray, n: int, split: str) -> np.ndarray:
    off = val_half_offset(n)  # train: 1..off, val: off+1..n
    return frames[frames <= off] if split == "train" else frames[frames > off]


def load_mot(root: str | Path, split: str, classes: dict | None = None, frame_step: int = 1) -> tuple[list, tuple]:
    root = Path(root)
    classes = {1: 0} if classes is None else dict(classes)
    if not root.is_dir():
        raise FileNotFoundError(f"MOT root not found: {root}")
    if frame_step < 1:
        raise ValueError(f"frame_step must be >= 1, got {frame_step}")
    out = []
    seqs = sorted(p for p in root.iterdir() if (p / "gt" / "gt.txt").is_file() and (p / "img1").is_dir())
    if not seqs:
        raise ValueError(f"no MOT sequences (<seq>/img1 + <seq>/gt/gt.txt) under {root}")
    for seq in seqs:
        gt = read_gt(seq / "gt" / "gt.txt")
        imgs = {int(p.stem): p for p in (seq / "img1").iterdir() if p.suffix.lower() in IMG_EXTS}
        if gt.shape[1] >= 8:
            gt = gt[(gt[:, 6] != 0) & np.isin(gt[:, 7], list(classes))]
            cls = np.array([classes[int(c)] for c in gt[:, 7]], np.float32)
        else:
            cls = np.zeros(len(gt), np.float32)
        out += _frames_to_items(imgs, gt, cls, split, frame_step)
    names = tuple(f"class{v}" for v in sorted(set(classes.values())))
    return out, names


def load_uavdt(images: str | Path, gt_dir: str | Path, split: str, frame_step: int = 1) -> tuple[list, tuple]:
    images, gt_dir = Path(images), Path(gt_dir)
    if not images.is_dir() or not gt_dir.is_dir():
        raise FileNotFoundError(f"UAVDT image root or GT folder not found: {images}, {gt_dir}")
    out = []
    for seq in sorted(p for p in images.iterdir() if p.is_dir()):
        gt_file = gt_dir / f"{seq.name}_gt_whole.txt"
        if not gt_file.is_file():
            continue
        gt = read_gt(gt_file)
        if gt.shape[1] < 9:
            raise ValueError(f"{gt_file}: UAVDT gt_whole needs 9 columns, got {gt.shape[1]}")
        imgs = {}
        for p in seq.iterdir():
            if p.suffix.lower() in IMG_EXTS and p.stem.startswith("img"):
                imgs[int(p.stem[3:])] = p
        out += _frames_to_items(imgs, gt, gt[:, 8].astype(np.float32) - 1, split, frame_step)
    if not out:
        raise ValueError(f"no UAVDT sequences with images under {images} and GT under {gt_dir}")
    return out, ("car", "truck", "bus")


def _frames_to_items(imgs: dict, gt: np.ndarray, cls: np.ndarray, split: str, step: int) -> list:
    if split not in ("train", "val"):
        raise ValueError(f"split must be 'train' or 'val', got {split!r}")
    if not imgs:
        return []
    frames = np.array(sorted(imgs))
    frames = _half_frames(frames, int(frames.max()), split)[::step]
    out = []
    for f in frames:
        sel = gt[:, 0] == f
        g = gt[sel]
        lab = np.stack([cls[sel], g[:, 2], g[:, 3], g[:, 2] + g[:, 4], g[:, 3] + g[:, 5]], 1).astype(np.float32)
        out.append((imgs[int(f)], lab.reshape(-1, 5)))
    return out


def load_dataset(fmt: str, data: str | Path, split: str, gt: str | Path | None = None, frame_step: int = 1,
                 mot_classes: dict | None = None) -> tuple[list, tuple]:
    if fmt == "yolo":
        return load_yolo(data, split)
    if fmt == "mot":
        return load_mot(data, split, mot_classes, frame_step)
    if fmt == "uavdt":
        if gt is None:
            raise ValueError("format 'uavdt' needs the GT folder (--gt)")
        return load_uavdt(data, gt, split, frame_step)
    raise ValueError(f"unknown dataset format {fmt!r}; expected yolo, mot or uavdt")


def letterbox(img: np.ndarray, size: int) -> tuple[np.ndarray, float]:
    """Scale the longest side to ``size``, pad right/bottom to ``size x size``. Returns (image, scale)."""
    h, w = img.shape[:2]
    r = size / max(h, w)
    if r != 1.0:
        img = cv2.resize(img, (max(1, round(w * r)), max(1, round(h * r))),
                         interpolation=cv2.INTER_AREA if r < 1 else cv2.INTER_LINEAR)
    out = np.full((size, size, 3), PAD_VALUE, np.uint8)
    out[: img.shape[0], : img.shape[1]] = img
    return out, r


class DetectionDataset(torch.utils.data.Dataset):
    """Letterboxed images cached in RAM (uint8) with labels in letterboxed pixels; flips as augmentation."""

    def __init__(self, items: list, imgsz: int, augment: bool = False, seed: int = 0):
        if imgsz % 32:
            raise ValueError(f"imgsz must be a multiple of 32, got {imgsz}")
        self.imgsz, self.augment = imgsz, augment
        self.rng = np.random.default_rng(seed)
        self.images, self.labels = [], []
        for p, lab in items:
            img = cv2.imread(str(p), cv2.IMREAD_COLOR) if not isinstance(p, np.ndarray) else p
            if img is None:
                raise ValueError(f"cannot read image {p}")
            img, r = letterbox(img, imgsz)
            lab = np.asarray(lab, np.float32).reshape(-1, 5).copy()
            lab[:, 1:] *= r
            lab[:, 1:] = np.clip(lab[:, 1:], 0, imgsz)
            keep = (lab[:, 3] - lab[:, 1] > 1) & (lab[:, 4] - lab[:, 2] > 1)
            self.images.append(img)
            self.labels.append(lab[keep])

    def __len__(self) -> int:
        return len(self.images)

    def __getitem__(self, i: int):
        img, lab = self.images[i], self.labels[i].copy()
        if self.augment:
            s = self.imgsz
            if self.rng.random() < 0.5:
                img = img[:, ::-1]
                lab[:, [1, 3]] = s - lab[:, [3, 1]]
            if self.rng.random() < 0.5:
                img = img[::-1]
                lab[:, [2, 4]] = s - lab[:, [4, 2]]
        x = torch.from_numpy(np.ascontiguousarray(img.transpose(2, 0, 1))).float().div_(255.0)
        return x, torch.from_numpy(lab)


def collate(batch):
    imgs = torch.stack([b[0] for b in batch])
    m = max(1, max(len(b[1]) for b in batch))
    boxes = torch.zeros(len(batch), m, 4)
    labels = torch.full((len(batch), m), -1, dtype=torch.long)
    mask = torch.zeros(len(batch), m, dtype=torch.bool)
    for i, (_, lab) in enumerate(batch):
        n = len(lab)
        if n:
            boxes[i, :n] = lab[:, 1:]
            labels[i, :n] = lab[:, 0].long()
            mask[i, :n] = True
    return imgs, boxes, labels, mask
