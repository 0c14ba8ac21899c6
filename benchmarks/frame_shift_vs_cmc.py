"""How close the image-free frame shift comes to the camera motion, on the MOT17 train half (training data only).

boxmot ByteTrack with ``plus`` (whose frame shift estimates, from the detections alone, the translation every
predicted track shares with them) runs over the MOT17 train half with the bundled YOLOX-X detections. Every frame
shift estimate is set beside the camera's displacement at the voting tracks' mean centre, from BoT-SORT's GMC warp
of that frame (``W c - c``). Per sequence, the table gives:

* the frames where the camera moved more than ``--moving`` px, and the share of them where the shift was applied;
* the median distance between the applied shift and the camera's displacement there (the shift also carries any
  prediction error the tracks share, so it is not expected to be 0);
* the share of the other frames (camera still) where a shift was applied.

    python benchmarks/frame_shift_vs_cmc.py --out benchmarks/results/tune_plus7/frame_shift_vs_cmc.md

An existing ``--out`` is replaced only with ``--exist-ok``; without ``--out`` the table is printed only.
"""
from __future__ import annotations

import argparse

import numpy as np

from _report import add_out_options, check_out, emit, stamp_lines


def _records(moving: float):
    import socialtrack_plugins.social.frame_shift as fs_module
    from socialtrack_plugins.config import SocialTrackConfig
    from socialtrack_plugins.data import iter_frames, to_tracker_input
    from socialtrack_plugins.evaluation.datasets import load_mot17
    from socialtrack_plugins.evaluation.hosts import RowSpec, TrackerRunner
    from socialtrack_plugins.evaluation.protocols import PROTOCOLS

    original = fs_module.frame_shift
    seen: list = []
    where: dict = {}

    def spy(boxes, dets, **kw):
        res = original(boxes, dets, **kw)
        if len(boxes):
            centre = (0.5 * (boxes[:, :2] + boxes[:, 2:])).mean(axis=0)
            seen.append((where["seq"], where["frame"], bool(res.applied),
                         np.asarray(res.shift, float) if res.applied else None, centre))
        return res

    fs_module.frame_shift = spy  # the adapters import it at call time (SocialTrackState.shift_pool)
    try:
        row = RowSpec("plus", "plus", patched=True, preset="plus")
        seqs = load_mot17(None, None, split="train-half")
        for seq in seqs:
            runner = TrackerRunner("boxmot", PROTOCOLS["bytetrack"], seq, row, config=SocialTrackConfig.preset("plus"))
            where["seq"] = seq.name
            for frame, dets in iter_frames(seq.detections, seq.length):
                where["frame"] = frame
                runner.step(frame, to_tracker_input(dets))
    finally:
        fs_module.frame_shift = original
    warps = {s.name: np.asarray(s.warps) for s in seqs}
    out = []
    for name, frame, applied, shift, centre in seen:
        w = warps[name][frame - 1]
        camera = w[:, :2] @ centre + w[:, 2] - centre
        out.append((name, float(np.hypot(*camera)), applied,
                    None if shift is None else float(np.hypot(*(shift - camera)))))
    return [s.name for s in seqs], out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--moving", type=float, default=2.0, help="camera displacement (px) above which it moved")
    add_out_options(p)
    args = p.parse_args(argv)
    check_out(p, args)
    names, recs = _records(args.moving)
    lines = ["| sequence | frames with a frame-shift estimate | camera moved > {m:g} px | shift applied there | "
             "median shift - camera (px) | median camera move (px) | shift applied, camera still |".format(
                 m=args.moving),
             "|---|---|---|---|---|---|---|"]
    for name in names + ["all"]:
        rr = [r for r in recs if name == "all" or r[0] == name]
        moved = [r for r in rr if r[1] > args.moving]
        applied = [r for r in moved if r[2]]
        still = [r for r in rr if r[1] <= args.moving]
        med = f"{np.median([r[3] for r in applied]):.2f}" if applied else "–"
        cam = f"{np.median([r[1] for r in moved]):.1f}" if moved else "–"
        share = f"{100 * len(applied) / len(moved):.0f} %" if moved else "–"
        label = "**all**" if name == "all" else name
        lines.append(f"| {label} | {len(rr)} | {len(moved)} | {share} | {med} | {cam} | "
                     f"{100 * sum(r[2] for r in still) / max(1, len(still)):.0f} % |")
    from socialtrack_plugins.evaluation.ablation import provenance

    prov = provenance()
    command, commit = stamp_lines("frame_shift_vs_cmc.py", argv, prov)
    head = [
        "# The frame shift against the camera motion (MOT17 train half, boxmot ByteTrack + plus)",
        "",
        command,
        f"{commit}, boxmot {prov['versions']['boxmot']}",
        "- camera move: BoT-SORT's GMC warp of the frame at the voting tracks' mean centre (`W c - c`); the frame "
        "shift: `plus`'s estimate from the detections (social/frame_shift.py), where its gates passed",
        "",
    ]
    text = "\n".join(head + lines) + "\n"
    emit(text, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
