"""How surprised the patched filter is by the detections it is updated with, on the training data: the normalised
innovation squared ``NIS = y^T S^-1 y`` (``y`` detection minus predicted box, ``S`` the filter's innovation
covariance; chi-square with 4 degrees of freedom, mean 4, if the filter's noise model were right) of every
``VACKF.update`` boxmot ByteTrack with ``SocialTrackConfig.preset("plus")`` makes on the MOT17 train half (clean and
``--degrade-dets correlated``), the UAVDT train subset and the DanceTrack train subset (simulated detections).

This is the evidence behind the twelfth step's reading of ``velocity_noise_adapt`` (docs/plus.md; the option has
since been removed, docs/findings.md): its reference
(NIS above 4) is the filter's own chi-square mean, and how often that binds depends on how far the hosts' R (a
position std of 1/20 of the box height) is from the detections' real error.

Usage (needs the compiled kernels: the NIS is read from ``kernels.kalman_update4``; one process)::

    python benchmarks/innovation_stats.py [--seed 0] [--out benchmarks/results/innovation_stats.md [--exist-ok]]
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from _report import add_out_options, check_out, emit, stamp_lines

QUANTILES = (50, 90, 99, 99.9)
DATASETS = (("mot17", False), ("mot17", "correlated"), ("uavdt", False), ("dancetrack", False))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seed", type=int, default=0, help="simulator / degradation seed")
    add_out_options(p)
    args = p.parse_args(argv)
    check_out(p, args)

    from socialtrack_plugins import kernels
    from socialtrack_plugins.config import SocialTrackConfig
    from socialtrack_plugins.evaluation import tune as T
    from socialtrack_plugins.evaluation.ablation import provenance
    from socialtrack_plugins.evaluation.tune_command import build_datasets

    if not kernels.ENABLED:
        p.error("the compiled kernels are off (numba missing): the NIS is read from kernels.kalman_update4")
    seen: list[float] = []
    kernel = kernels.kalman_update4

    def recording(*a):
        out = kernel(*a)
        if out[0]:
            seen.append(out[3])
        return out

    kernels.kalman_update4 = recording
    rows = []
    try:
        for name, degrade in DATASETS:
            data_args = argparse.Namespace(sequences=None, sim_seed=args.seed, frames=None, data=None, dets=None,
                                           gmc=None, simulate_dets=False, degrade_dets=degrade)
            work = Path(tempfile.mkdtemp(prefix="nis-"))
            (ds,) = build_datasets([name], "train-half", "bytetrack", data_args, work)
            seen.clear()
            T.RunnerEvaluator("boxmot", [ds], work / "jobs", workers=1)(SocialTrackConfig.preset("plus"))
            a = np.asarray(seen)
            rows.append((name + (f", --degrade-dets {degrade}" if degrade else ""), a))
    finally:
        kernels.kalman_update4 = kernel

    prov = provenance()
    command, commit = stamp_lines("innovation_stats.py", argv, prov)
    lines = ["# Normalised innovation squared of the patched filter's updates (training data)", "", command,
             f"{commit}, numpy {prov['versions']['numpy']}",
             f"- boxmot ByteTrack, `SocialTrackConfig.preset(\"plus\")`, official MOT17 settings, split train-half; "
             f"simulator / degradation seed {args.seed}; every `VACKF.update` (real detections and the re-update's "
             "virtual ones)", "- if the filter's noise model were right, NIS would follow chi-square(4): mean 4, "
             "P(NIS > 4) = 0.41, median 3.36", "",
             "| data | updates | mean | " + " | ".join(f"q{q:g}" for q in QUANTILES) + " | P(NIS > 4) | P(NIS > 16) |",
             "|---|---:|---:|" + "---:|" * len(QUANTILES) + "---:|---:|"]
    for label, a in rows:
        qs = np.percentile(a, QUANTILES)
        lines.append(f"| {label} | {a.size} | {a.mean():.3f} | " + " | ".join(f"{q:.2f}" for q in qs)
                     + f" | {np.mean(a > 4):.4f} | {np.mean(a > 16):.4f} |")
    lines += ["", "A mean far below 4 says the hosts' R overstates the detections' error (the gain is set by the "
              "ratio of Q to R, so tracking is unaffected, but a chi-square reference rarely binds); far above, "
              "that the simulated detections are noisier or jumpier than R assumes.", ""]
    emit("\n".join(lines), args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
