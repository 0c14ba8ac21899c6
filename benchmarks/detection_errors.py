"""How the bundled MOT17 detections differ from the ground truth, per object over time, on the train half (whose
frames the YOLOX-X ablation detector was trained on), the train half made worse by ``--degrade-dets iid`` and by
``--degrade-dets correlated``, and the val half (unseen frames): the evidence behind
``evaluation.simulator.DegradeParams.preset("correlated")``.

The statistics (``evaluation/detection_stats.py``): recall and precision, how persistent misses are
(P(miss | missed the frame before) and the mean run of missed frames of one object), and per localisation error
component (centre x / width, centre y / height, log width ratio, log height ratio) its robust spread and its lag-1
autocorrelation along an object; the same two for the matched detections' score logit. Each is given for the
detections a ByteTrack first association takes (score >= 0.6) and for all of them (>= 0.1). The degraded rows are
the mean over ``--seeds``.

The last two rows put the simulator beside them: the bundled UAVDT and DanceTrack train subsets with the
detections ``evaluation.simulator`` draws for them (the training sets the SocialTrack+ screens choose on), also the
mean over ``--seeds`` (the simulator seeds).

This reads the val half's ground truth and detections, not any tracker's output on them: the degradation is
fitted to what a detector does on unseen frames, as ``DegradeParams``' drop rate was from the val half's recall.

Usage::

    python benchmarks/detection_errors.py [--seeds 0 1 2] [--out benchmarks/results/detection_errors.md [--exist-ok]]
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from _report import add_out_options, check_out, emit, stamp_lines

COLUMNS = (("recall", "recall"), ("precision", "precision"), ("miss_persistence", "P(miss after miss)"),
           ("miss_run", "miss run (frames)"), ("cx_sd", "cx sd"), ("cx_ac1", "cx ac1"), ("cy_sd", "cy sd"),
           ("cy_ac1", "cy ac1"), ("logw_sd", "log w sd"), ("logw_ac1", "log w ac1"), ("logh_sd", "log h sd"),
           ("logh_ac1", "log h ac1"), ("score_sd", "score logit sd"), ("score_ac1", "score logit ac1"))
MIN_SCORES = (0.6, 0.1)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    add_out_options(p)
    args = p.parse_args(argv)
    check_out(p, args)

    from socialtrack_plugins.evaluation.ablation import provenance
    from socialtrack_plugins.evaluation.dataset_select import DataOptions, load_dataset
    from socialtrack_plugins.evaluation.datasets import degrade_sequences, load_mot17
    from socialtrack_plugins.evaluation.detection_stats import error_stats, match_sequence, read_gt
    from socialtrack_plugins.evaluation.simulator import DEGRADE_PRESETS, PERSISTENT

    train = load_mot17(None, None, split="train-half")
    work = Path(tempfile.mkdtemp(prefix="detection-errors-"))

    def _simulated(name, seed, overrides=None):
        opts = DataOptions(uavdt_seed=seed, sim_seed=seed, sim_overrides=overrides)
        tag = "-persistent" if overrides else ""
        return load_dataset(name, "train-half", ["bytetrack"], opts, work / f"{name}-{seed}{tag}").sequences

    val = load_mot17(None, None, split="val-half")

    def stats(seqs, min_score):
        return error_stats((match_sequence(read_gt(s.gt_folder, s.name), s.detections, 0.5, min_score), s.detections)
                           for s in seqs)

    sets = {"train half": [train], "train half, --degrade-dets iid": [degrade_sequences(train, s, "iid") for s in args.seeds],
            "train half, --degrade-dets correlated": [degrade_sequences(train, s, "correlated") for s in args.seeds],
            "val half": [val],
            "UAVDT train, simulated": [_simulated("uavdt", s) for s in args.seeds],
            "DanceTrack train, simulated": [_simulated("dancetrack", s) for s in args.seeds],
            "UAVDT train, simulated, persistent": [_simulated("uavdt", s, PERSISTENT) for s in args.seeds],
            "DanceTrack train, simulated, persistent": [_simulated("dancetrack", s, PERSISTENT) for s in args.seeds]}
    table = {}
    for name, variants in sets.items():
        for ms in MIN_SCORES:
            rows = [stats(v, ms) for v in variants]
            table[name, ms] = {k: float(np.mean([r[k] for r in rows])) for k, _ in COLUMNS}

    prov = provenance()
    command, commit = stamp_lines("detection_errors.py", argv, prov)
    lines = ["# Detection errors against the ground truth: MOT17 halves and the degradations", "", command,
             f"{commit}, numpy {prov['versions']['numpy']}",
             f"- bundled YOLOX-X detections (benchmarks/data), all 7 sequences; matched per frame to the scored "
             f"ground truth (Hungarian on IoU >= 0.5); degraded rows: mean over seeds {args.seeds}; the presets: "
             f"`{DEGRADE_PRESETS}`",
             f"- simulated rows: the bundled UAVDT and DanceTrack train subsets (every frame of each sequence) with "
             f"`evaluation.simulator` detections (presets \"uavdt\" and \"dancetrack\"), mean over seeds "
             f"{args.seeds}; UAVDT's ground truth has no consider flag, so every box is scored; \"persistent\": "
             f"with `{PERSISTENT}` (evaluation.simulator.PERSISTENT)", ""]
    for ms in MIN_SCORES:
        lines += [f"## Detections with score >= {ms}", "",
                  "| detections | " + " | ".join(label for _, label in COLUMNS) + " |",
                  "|---|" + "---:|" * len(COLUMNS)]
        for name in sets:
            row = table[name, ms]
            lines.append(f"| {name} | " + " | ".join(f"{row[k]:.3f}" for k, _ in COLUMNS) + " |")
        lines.append("")
    lines += ["sd: 1.4826 x the median absolute deviation (fractions of the ground-truth box; log ratios); ac1: the "
              "lag-1 autocorrelation of one object's error over consecutive found frames (errors clipped to the "
              "median +- 4 sd). P(miss after miss): over consecutive frames of one object. Score logit: "
              "log(s / (1 - s)) of the matched detection's score s (clipped to [0.005, 0.995]).", ""]
    emit("\n".join(lines), args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
