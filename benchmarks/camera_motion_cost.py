"""Cost of image-based camera motion for ByteTrack (the ``camera_motion`` host option), measured side by side.

The benchmark tables feed ByteTrack BoT-SORT's precomputed GMC files, which cost nothing at run time. A live
pipeline computes the warp from each frame instead, e.g. with boxmot's sparse optical flow (``SOF``) or ``ECC``.
This script measures, in one process and one thread:

* each source's time per frame on a synthetic textured scene that the camera pans across by a known step
  (``--step`` px per frame), at 1280x720 and 1920x1080, and the largest error of the recovered translation;
* boxmot ByteTrack + ``plus`` with the file warps, per frame, over the bundled MOT17 val-half sequence
  ``--sequence``, for scale.

    python benchmarks/camera_motion_cost.py --out benchmarks/results/camera_motion_cost.md

Output: a Markdown table with the command, commit and machine in its stamp. Nothing is written without ``--out``
(the table is printed); an existing ``--out`` is replaced only with ``--exist-ok``.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from _report import add_out_options, check_out, emit, stamp_lines


def _scene(width: int, height: int, frames: int, step: tuple[float, float], seed: int = 0):
    import cv2

    rng = np.random.default_rng(seed)
    margin = int(abs(step[0]) * frames + abs(step[1]) * frames) + 8
    texture = cv2.GaussianBlur((rng.random((height + margin, width + margin)) * 255).astype(np.uint8), (0, 0), 8)
    texture = cv2.cvtColor(cv2.normalize(texture, None, 0, 255, cv2.NORM_MINMAX), cv2.COLOR_GRAY2BGR)
    out = []
    for k in range(frames):
        x, y = int(round(step[0] * k)), int(round(step[1] * k))
        out.append(np.ascontiguousarray(texture[y:y + height, x:x + width]))
    return out


def _time_source(make, images, step) -> tuple[float, float]:
    """Median ms per frame (after the first frame) and the largest translation error in px."""
    src = make()
    times, errs = [], []
    for k, img in enumerate(images):
        t0 = time.perf_counter()
        warp = np.asarray(src.apply(img, np.zeros((0, 4))), dtype=np.float64)
        dt = time.perf_counter() - t0
        if k:
            times.append(dt)
            errs.append(np.abs(warp[:2, 2] + np.asarray(step)).max())  # content moves by -step
    return 1e3 * float(np.median(times)), float(np.max(errs))


def _tracker_ms(sequence: str) -> tuple[float, int]:
    from boxmot import ByteTrack

    from socialtrack_plugins.adapters import boxmot as ad
    from socialtrack_plugins.data import iter_frames, to_tracker_input
    from socialtrack_plugins.evaluation.datasets import load_mot17

    (seq,) = load_mot17(None, [sequence])
    frames = [to_tracker_input(rows).astype(np.float32) for _, rows in iter_frames(seq.detections, seq.length)]
    t = ad.patch(ByteTrack(track_thresh=0.6, match_thresh=0.9, track_buffer=30, min_conf=0.1), config="plus",
                 camera_motion=np.asarray(seq.warps))
    t.update(frames[0])  # warm-up (kernel cache)
    t.reset()
    t0 = time.perf_counter()
    for f in frames:
        t.update(f)
    return 1e3 * (time.perf_counter() - t0) / len(frames), len(frames)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--frames", type=int, default=30, help="synthetic frames per size (default 30)")
    p.add_argument("--step", type=float, nargs=2, default=(6.0, 2.0), help="camera step, px per frame (x y)")
    p.add_argument("--sequence", default="MOT17-04-FRCNN", help="bundled MOT17 val-half sequence for the tracker")
    add_out_options(p)
    args = p.parse_args(argv)
    check_out(p, args)

    import cv2
    from boxmot.motion.cmc.ecc import ECC
    from boxmot.motion.cmc.sof import SOF
    from threadpoolctl import threadpool_limits

    cv2.setNumThreads(1)
    sources = {"boxmot SOF (scale 0.15, its default)": lambda: SOF(),
               "boxmot SOF (scale 0.5)": lambda: SOF(scale=0.5),
               "boxmot ECC (its defaults)": lambda: ECC()}
    rows = []
    with threadpool_limits(1):
        for width, height in ((1280, 720), (1920, 1080)):
            images = _scene(width, height, args.frames, tuple(args.step))
            for name, make in sources.items():
                ms, err = _time_source(make, images, args.step)
                rows.append((f"{width}x{height}", name, ms, err))
        track_ms, n = _tracker_ms(args.sequence)

    from socialtrack_plugins.evaluation.ablation import provenance

    prov = provenance()
    command, commit = stamp_lines("camera_motion_cost.py", argv, prov)
    lines = [
        "# Image-based camera motion for ByteTrack: cost per frame",
        "",
        command,
        f"{commit}, boxmot {prov['versions']['boxmot']}, OpenCV {cv2.__version__}, {prov['kernels']}, one thread",
        f"- synthetic textured scene, camera step {args.step[0]:g}, {args.step[1]:g} px per frame, {args.frames} "
        "frames per size; error = largest |recovered - true| translation over the frames",
        "",
        "| frame | source | ms per frame | max translation error (px) |",
        "|---|---|---|---|",
    ]
    lines += [f"| {size} | {name} | {ms:.1f} | {err:.2f} |" for size, name, ms, err in rows]
    lines += ["", f"For scale, in the same run: boxmot ByteTrack + `plus` with the file warps, {args.sequence} "
                  f"(val half, {n} frames): **{track_ms:.2f} ms per frame** (tracker `update` only).", ""]
    text = "\n".join(lines)
    emit(text, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
