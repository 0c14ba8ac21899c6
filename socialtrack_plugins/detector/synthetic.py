"""Seeded synthetic small-object dataset (evidence only: no real UAV images are reachable on this machine).

Each image is a pure function of ``(seed, index)`` (``numpy.random.default_rng([seed, index])``), so a split is
reproducible image by image, and the train and validation splits use disjoint index ranges.

Scene: a textured background (multi-scale value noise in colour, road-like bands, fine sensor noise) with
low-saturation *distractor* blobs of object-like sizes; then 12-40 objects of 4-32 px (longest side, log-uniform)
of three classes that differ in shape and colour family, as in aerial traffic images:

* 0 ``car``: axis-aligned rectangle, aspect 1.5-2.4, warm colours (red/orange), a darker windscreen band;
* 1 ``truck``: long rectangle, aspect 2.5-4, cool colours (blue/cyan), a cab separated by a dark line;
* 2 ``person``: ellipse, aspect 0.8-1.25, green/yellow colours.

Occlusion: objects may overlap earlier ones (intersection at most 30 % of the smaller box; larger overlaps are
re-drawn elsewhere), and "canopy" occluders in background colours cover up to about 40 % of some objects; ground
truth keeps the full (amodal) box, as UAVDT does. Degradation: Gaussian blur (p = 0.5), motion blur (p = 0.25),
brightness/contrast jitter, Gaussian noise. Labels: ``(cls, x1, y1, x2, y2)`` in pixels.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

CLASS_NAMES = ("car", "truck", "person")
_HUES = {0: (0, 20), 1: (95, 125), 2: (35, 70)}  # OpenCV hue (0-180) ranges per class


def _value_noise(rng: np.random.Generator, h: int, w: int, cells: int) -> np.ndarray:
    g = rng.random((cells + 1, cells + 1, 3)).astype(np.float32)
    return cv2.resize(g, (w, h), interpolation=cv2.INTER_CUBIC)


def _hsv_color(rng: np.random.Generator, hue_range, sat, val) -> tuple[int, int, int]:
    hsv = np.uint8([[[rng.integers(*hue_range), rng.integers(*sat), rng.integers(*val)]]])
    b, g, r = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)[0, 0]
    return int(b), int(g), int(r)


def _background(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    img = np.zeros((h, w, 3), np.float32)
    for cells, amp in ((2, 0.6), (6, 0.3), (20, 0.15), (max(w // 4, 8), 0.08)):
        img += amp * _value_noise(rng, h, w, cells)
    base = rng.uniform(40, 150, size=3)
    img = base + (img - img.mean()) * rng.uniform(60, 130)
    img = np.clip(img, 0, 255).astype(np.uint8)
    for _ in range(rng.integers(0, 4)):  # road-like bands
        col = tuple(int(c) for c in rng.integers(50, 140, size=1).repeat(3) + rng.integers(-8, 8, size=3))
        thick = int(rng.integers(8, 40))
        if rng.random() < 0.5:
            y = int(rng.integers(0, h))
            cv2.line(img, (0, y), (w, y + int(rng.integers(-h // 4, h // 4))), col, thick)
        else:
            x = int(rng.integers(0, w))
            cv2.line(img, (x, 0), (x + int(rng.integers(-w // 4, w // 4)), h), col, thick)
    n_distract = int(rng.integers(10, 30))
    for _ in range(n_distract):  # grey / low-saturation clutter of object-like sizes
        s = float(np.exp(rng.uniform(np.log(3), np.log(28))))
        cx, cy = rng.uniform(0, w), rng.uniform(0, h)
        col = _hsv_color(rng, (0, 180), (0, 50), (30, 230))
        if rng.random() < 0.5:
            a = rng.uniform(0.5, 2.0)
            cv2.rectangle(img, (int(cx - s / 2), int(cy - s * a / 2)), (int(cx + s / 2), int(cy + s * a / 2)), col, -1)
        else:
            cv2.ellipse(img, (int(cx), int(cy)), (max(1, int(s / 2)), max(1, int(s * rng.uniform(0.3, 1) / 2))),
                        float(rng.uniform(0, 180)), 0, 360, col, -1)
    return img


def _draw_object(img: np.ndarray, rng: np.random.Generator, cls: int, box) -> None:
    x1, y1, x2, y2 = box
    col = _hsv_color(rng, _HUES[cls], (150, 256), (120, 256))
    dark = tuple(int(c * 0.35) for c in col)
    p1, p2 = (int(round(x1)), int(round(y1))), (int(round(x2)) - 1, int(round(y2)) - 1)
    if cls == 2:
        cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
        axes = (max(1, int(round((x2 - x1) / 2))), max(1, int(round((y2 - y1) / 2))))
        cv2.ellipse(img, (int(round(cx)), int(round(cy))), axes, 0, 0, 360, col, -1, lineType=cv2.LINE_AA)
        return
    cv2.rectangle(img, p1, p2, col, -1)
    horizontal = (x2 - x1) >= (y2 - y1)
    L = (x2 - x1) if horizontal else (y2 - y1)
    if cls == 0:  # windscreen band at ~70 % of the length
        t0, t1 = 0.62 * L, 0.78 * L
    else:  # cab separator at ~25 %
        t0, t1 = 0.22 * L, 0.22 * L + max(1.0, 0.06 * L)
    if horizontal:
        cv2.rectangle(img, (int(x1 + t0), int(y1)), (int(x1 + t1), int(y2) - 1), dark, -1)
    else:
        cv2.rectangle(img, (int(x1), int(y1 + t0)), (int(x2) - 1, int(y1 + t1)), dark, -1)


def make_image(seed: int, index: int, size: tuple[int, int] = (256, 256), min_obj: float = 4.0,
               max_obj: float = 32.0, num_objects: tuple[int, int] = (12, 40)) -> tuple[np.ndarray, np.ndarray]:
    """One synthetic BGR uint8 image (H, W, 3) and its labels (N, 5) ``cls, x1, y1, x2, y2`` (pixels)."""
    h, w = size
    rng = np.random.default_rng([int(seed), int(index)])
    img = _background(rng, h, w)
    boxes: list[tuple[float, float, float, float]] = []
    labels: list[int] = []
    target = int(rng.integers(num_objects[0], num_objects[1] + 1))
    tries = 0
    while len(boxes) < target and tries < target * 10:
        tries += 1
        cls = int(rng.integers(0, 3))
        long_side = float(np.exp(rng.uniform(np.log(min_obj), np.log(max_obj))))
        aspect = {0: rng.uniform(1.5, 2.4), 1: rng.uniform(2.5, 4.0), 2: rng.uniform(0.8, 1.25)}[cls]
        if cls == 2:
            bw, bh = long_side, long_side / max(aspect, 1.0 / aspect)
        else:
            bw, bh = long_side, max(2.0, long_side / aspect)
        if cls != 2 and rng.random() < 0.5:
            bw, bh = bh, bw
        if bw >= w or bh >= h:
            continue
        x1, y1 = rng.uniform(0, w - bw), rng.uniform(0, h - bh)
        box = (x1, y1, x1 + bw, y1 + bh)
        if boxes:
            b = np.asarray(boxes)
            iw = np.clip(np.minimum(b[:, 2], box[2]) - np.maximum(b[:, 0], box[0]), 0, None)
            ih = np.clip(np.minimum(b[:, 3], box[3]) - np.maximum(b[:, 1], box[1]), 0, None)
            smaller = np.minimum((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]), bw * bh)
            if np.any(iw * ih > 0.3 * smaller):
                continue
        _draw_object(img, rng, cls, box)
        boxes.append(box)
        labels.append(cls)
    # canopy occluders over some objects (background colours), at most ~40 % of the box
    for i in np.flatnonzero(rng.random(len(boxes)) < 0.15):
        x1, y1, x2, y2 = boxes[i]
        bw, bh = x2 - x1, y2 - y1
        r = 0.3 * np.sqrt(bw * bh)
        cx = x1 + bw * rng.choice([0.0, 1.0]) if rng.random() < 0.5 else x1 + bw * rng.random()
        cy = y1 + bh * rng.choice([0.0, 1.0])
        col = tuple(int(c) for c in img[int(np.clip(cy, 0, h - 1)), int(np.clip(cx, 0, w - 1))])
        cv2.circle(img, (int(cx), int(cy)), max(1, int(r)), col, -1)
    # degradation
    if rng.random() < 0.5:
        img = cv2.GaussianBlur(img, (0, 0), float(rng.uniform(0.4, 1.1)))
    if rng.random() < 0.25:
        k = int(rng.integers(3, 6))
        kern = np.zeros((k, k), np.float32)
        if rng.random() < 0.5:
            kern[k // 2, :] = 1.0 / k
        else:
            kern[:, k // 2] = 1.0 / k
        img = cv2.filter2D(img, -1, kern)
    img = img.astype(np.float32) * rng.uniform(0.75, 1.2) + rng.uniform(-20, 20)
    img += rng.normal(0, rng.uniform(1.0, 6.0), img.shape).astype(np.float32)
    img = np.clip(img, 0, 255).astype(np.uint8)
    lab = np.zeros((len(boxes), 5), np.float32)
    if boxes:
        lab[:, 0] = labels
        lab[:, 1:] = np.asarray(boxes, np.float32)
    return img, lab


def write_yolo_dataset(out: str | Path, num_train: int = 800, num_val: int = 200, size: int = 256,
                       seed: int = 0, ext: str = ".png") -> Path:
    """Write ``images/{train,val}``, ``labels/{train,val}`` (YOLO txt: ``cls cx cy w h`` normalised) and
    ``data.yaml``. Train uses indices ``0..num_train-1``, val ``num_train..num_train+num_val-1``."""
    if num_train < 1 or num_val < 1:
        raise ValueError(f"num_train and num_val must be >= 1, got {num_train}, {num_val}")
    if ext not in (".png", ".jpg"):
        raise ValueError(f"ext must be .png or .jpg, got {ext!r}")
    out = Path(out)
    for split, idx in (("train", range(num_train)), ("val", range(num_train, num_train + num_val))):
        (out / "images" / split).mkdir(parents=True, exist_ok=True)
        (out / "labels" / split).mkdir(parents=True, exist_ok=True)
        for i in idx:
            img, lab = make_image(seed, i, (size, size))
            stem = f"{i:06d}"
            cv2.imwrite(str(out / "images" / split / f"{stem}{ext}"), img)
            with open(out / "labels" / split / f"{stem}.txt", "w") as f:
                for c, x1, y1, x2, y2 in lab:
                    f.write(f"{int(c)} {(x1 + x2) / 2 / size:.6f} {(y1 + y2) / 2 / size:.6f} "
                            f"{(x2 - x1) / size:.6f} {(y2 - y1) / size:.6f}\n")
    names = "\n".join(f"  {i}: {n}" for i, n in enumerate(CLASS_NAMES))
    (out / "data.yaml").write_text(
        f"# synthetic small-object set: seed {seed}, {num_train} train / {num_val} val, {size}x{size}\n"
        f"path: .\ntrain: images/train\nval: images/val\nnames:\n{names}\n")
    return out
