"""How the frame shift follows a camera pan: on the MOT17 train half seen by a camera that pans
(``evaluation.camera_pan``, seed 0), boxmot ByteTrack patched with each config, the share of the pan's moving frames
(speed at least a quarter of the sequence's peak) in which the frame shift was applied, the share of the still
frames, and the median applied shift against the pan's median speed in the moving frames. Training data only.

    python benchmarks/frame_shift_pan.py --out benchmarks/results/tune_plus15/frame_shift_pan.md
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from socialtrack_plugins.cmdline import check_out_dir
from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.data.mot import iter_frames, to_tracker_input
from socialtrack_plugins.evaluation.camera_pan import PanParams, pan_offsets, pan_sequence
from socialtrack_plugins.evaluation.datasets import load_mot17
from socialtrack_plugins.evaluation.hosts import RowSpec, TrackerRunner
from socialtrack_plugins.evaluation.protocols import PROTOCOLS
from socialtrack_plugins.evaluation.ablation import provenance

#: label -> the fields changed from ``SocialTrackConfig.preset("plus")``
CONFIGS = {
    "plus without the frame-shift prior": {"frame_shift_prior": False},
    "plus with the frame-shift prior": {"frame_shift_prior": True},
}


def follow(seq, config: SocialTrackConfig, speed: np.ndarray) -> dict:
    """Run ``config`` over ``seq``; the frame-shift shares and sizes of the module docstring."""
    row = RowSpec("plus", "plus", patched=True, preset="plus")
    runner = TrackerRunner("boxmot", PROTOCOLS["bytetrack"], seq, row, config=config)
    state = runner.tracker.socialtrack
    fired = np.zeros(seq.length, dtype=bool)
    shift = np.zeros(seq.length)
    for frame, rows in iter_frames(seq.detections, seq.length):
        if not len(rows):
            continue
        before = state.shifted_frames
        runner.step(frame, to_tracker_input(rows))
        if state.shifted_frames > before:
            fired[frame - 1] = True
            shift[frame - 1] = float(np.hypot(*state.last_shift))
    moving = np.abs(speed) >= 0.25 * np.abs(speed).max()
    hit = moving & fired
    return {"moving": int(moving.sum()), "fired_moving": float(fired[moving].mean()),
            "fired_still": float(fired[~moving].mean()),
            "median_shift": float(np.median(shift[hit])) if hit.any() else float("nan"),
            "median_speed": float(np.median(np.abs(speed[moving])))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--exist-ok", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    check_out_dir(out.parent, [out.name], exist_ok=args.exist_ok, task="frame-shift-pan")
    t0 = time.perf_counter()
    params = PanParams(seed=args.seed)
    work = Path(tempfile.mkdtemp(prefix="fs-pan-"))
    lines = []
    for seq in load_mot17(split="train-half"):
        panned = pan_sequence(seq, params, work)
        U = pan_offsets(seq.length, seq.width, seq.frame_rate, params, seq.name)
        speed = np.concatenate([[0.0], np.diff(U)])
        for label, changes in CONFIGS.items():
            r = follow(panned, SocialTrackConfig.preset("plus").replace(**changes), speed)
            lines.append(f"| {seq.name[:8]} | {label} | {r['moving']} | {r['fired_moving']:.2f} | "
                         f"{r['fired_still']:.2f} | {r['median_shift']:.1f} | {r['median_speed']:.1f} |")
            print(lines[-1], flush=True)
    meta = provenance(None)
    head = ["# The frame shift under a camera pan (training data only)", "",
            f"- command: python benchmarks/frame_shift_pan.py {' '.join(argv if argv is not None else sys.argv[1:])}",
            f"- commit: {meta['commit']}{' (+ uncommitted changes)' if meta.get('dirty') else ''}",
            f"- machine: {meta['machine']}",
            f"- data: the MOT17 train half with a synthetic pan (`PanParams(seed={args.seed})`, docs/simulator.md); "
            f"boxmot ByteTrack, official MOT17 settings; runtime {time.perf_counter() - t0:.0f} s",
            "- moving frames: pan speed at least a quarter of the sequence's peak; shares: frames in which the "
            "frame shift was applied; sizes: pixels (per frame for the speed)", "",
            "| sequence | config | moving frames | applied in moving | applied in still | median shift "
            "(moving, applied) | median pan speed (moving) |", "|---|---|---|---|---|---|---|"]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(head + lines) + "\n", encoding="utf-8")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
