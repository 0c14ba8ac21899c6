"""Why VACKF helps ByteTrack but not BoT-SORT: camera-motion compensation on and off, both MOT17 halves.

The MOT17 ablation (``socialtrack ablation``) shows VACKF gaining IDF1 on boxmot ByteTrack and losing a little on
boxmot BoT-SORT. BoT-SORT differs from ByteTrack by its camera-motion compensation (CMC, BoT-SORT's precomputed
warps). This script runs BoT-SORT baseline and +VACKF with the warps applied and with CMC switched off, on the val
half (bundled data) and on the train half (full-sequence files from ``../shared/data/MOT17``; the YOLOX-X detector
was trained on those frames, so its detections there are optimistic: read the train half for the *direction* of
the effect only). Per-sequence IDF1 changes are printed so the moving-camera sequences (05, 10, 11, 13) can be
told from the static ones (02, 04, 09). Nothing here is tuned; the SocialTrackConfig defaults are used.

    python benchmarks/vackf_cmc_diagnosis.py [--halves val,train] [--workers 2]
        -> benchmarks/results/vackf_cmc_diagnosis.md
    python benchmarks/vackf_cmc_diagnosis.py --tracker bytetrack   (no CMC step: one row pair per half)
    python benchmarks/vackf_cmc_diagnosis.py --config my.yaml      (a SocialTrackConfig variant for +VACKF)
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.data.mot import (
    MOT17_VAL_SEQUENCES,
    read_detections,
    read_gmc,
    read_gt,
    read_seqinfo,
    split_half,
    val_half_offset,
)
from socialtrack_plugins.evaluation import trackeval_wrapper as te
from socialtrack_plugins.evaluation.ablation import provenance
from socialtrack_plugins.evaluation.datasets import SequenceData, load_mot17
from socialtrack_plugins.evaluation.hosts import RowSpec
from socialtrack_plugins.evaluation.protocols import PROTOCOLS
from socialtrack_plugins.evaluation.runner import Job, run_jobs

ROOT = Path(__file__).resolve().parents[1]
SHARED_MOT17 = ROOT.parent / "shared" / "data" / "MOT17"
ROWS = (RowSpec("baseline", "baseline"), RowSpec("vackf", "+VACKF", vackf=True, patched=True))
MOVING_CAMERA = ("MOT17-05", "MOT17-10", "MOT17-11", "MOT17-13")


def train_half(shared: Path, work: Path) -> list[SequenceData]:
    """The train half (frames 1..N//2+1) of the 7 sequences, with its GT cut and a seqinfo for TrackEval."""
    out = []
    for name in MOT17_VAL_SEQUENCES:
        info = read_seqinfo(shared / "train" / name)
        n_train = val_half_offset(info.length)
        gt_dir = work / name / "gt"
        gt_dir.mkdir(parents=True, exist_ok=True)
        gt = split_half(read_gt(shared / "train" / name / "gt" / "gt.txt"), info.length, "train_half")
        np.savetxt(gt_dir / "gt.txt", gt, delimiter=",", fmt="%g")
        (work / name / "seqinfo.ini").write_text(
            f"[Sequence]\nname={name}\nimDir=img1\nframeRate={info.frame_rate:g}\nseqLength={n_train}\n"
            f"imWidth={info.width}\nimHeight={info.height}\nimExt=.jpg\n"
        )
        dets = split_half(read_detections(shared / "detections" / "yolox_x_ablation" / f"{name[:8]}.txt"),
                          info.length, "train_half")
        warps = read_gmc(shared / "gmc" / "MOTChallenge" / f"GMC-{name[:8]}.txt")[:n_train]
        out.append(SequenceData(name=name, length=n_train, frame_rate=info.frame_rate, width=info.width,
                                height=info.height, detections=dets, gt_folder=work, warps=warps))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--halves", default="val,train")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--shared", type=Path, default=SHARED_MOT17, help="full MOT17 files (train half)")
    ap.add_argument("--tracker", choices=sorted(PROTOCOLS), default="botsort")
    ap.add_argument("--config", default=None, help="SocialTrackConfig YAML for the +VACKF rows (default: defaults)")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "vackf_cmc_diagnosis.md")
    args = ap.parse_args(argv)
    t0 = time.time()
    work = Path(tempfile.mkdtemp(prefix="vackf-cmc-"))
    halves = {}
    for half in args.halves.split(","):
        halves[half] = load_mot17() if half == "val" else train_half(args.shared, work / "gt_train")
    cfg = SocialTrackConfig.coerce(args.config)
    protocol = PROTOCOLS[args.tracker]
    cmc_modes = ({"on": protocol, "off": dataclasses.replace(protocol, camera_motion=False)}
                 if protocol.camera_motion else {"none": protocol})
    jobs, keys = [], []
    for half, seqs in halves.items():
        for cmc, protocol in cmc_modes.items():
            for row in ROWS:
                name = f"{half}-cmc{cmc}-{row.key}"
                for seq in seqs:
                    jobs.append(Job(host="boxmot", protocol=protocol, row=row, seq=seq, out_dir=work / "res",
                                    tracker_name=name, config=cfg.replace(gmcs=False, stmp=False),
                                    switch_events=False))
                    keys.append((half, cmc, row.key, seq.name))
    results = run_jobs(jobs, workers=args.workers, progress=False)
    per: dict[tuple, dict] = {}
    for key, res in zip(keys, results):
        per.setdefault(key[:3], {})[key[3]] = res.metrics

    metrics = ("HOTA", "IDF1", "IDSW")
    lines = [
        f"# VACKF on {args.tracker}: baseline vs +VACKF" + (", camera-motion compensation on and off"
                                                            if protocol.camera_motion else ""),
        "",
        __doc__.split("\n\n")[1].replace("\n", " "),
        "",
        "- command: `" + " ".join(["python benchmarks/vackf_cmc_diagnosis.py", *(argv or sys.argv[1:])]) + "`",
    ]
    p = provenance()
    lines += [f"- commit {p['commit']}{' (dirty tree)' if p['dirty'] else ''}, {p['date_utc']} UTC, {p['machine']}",
              f"- runtime {time.time() - t0:.0f} s, {args.workers} worker(s); boxmot 25 {args.tracker}, official "
              "settings, no ReID; patched rows: VACKF only (GMCS, STMP off)",
              f"- config of the +VACKF rows: `{cfg.replace(gmcs=False, stmp=False).to_dict()}`", ""]
    lines += ["| half | CMC | baseline HOTA / IDF1 / IDSW | +VACKF HOTA / IDF1 / IDSW | Δ HOTA | Δ IDF1 | Δ IDSW |",
              "|---|---|---|---|---|---|---|"]
    deltas = {}
    for half in halves:
        for cmc in cmc_modes:
            b = te.summarize(te.combine_sequences(per[(half, cmc, "baseline")]))
            v = te.summarize(te.combine_sequences(per[(half, cmc, "vackf")]))
            d = {m: v[m] - b[m] for m in metrics}
            fmt = lambda s: f"{s['HOTA']:.2f} / {s['IDF1']:.2f} / {int(s['IDSW'])}"  # noqa: E731
            lines.append(f"| {half} | {cmc} | {fmt(b)} | {fmt(v)} | {d['HOTA']:+.2f} | {d['IDF1']:+.2f} | "
                         f"{int(d['IDSW']):+d} |")
            deltas[(half, cmc)] = {
                s: te.summarize(per[(half, cmc, "vackf")][s])["IDF1"] - te.summarize(per[(half, cmc, "baseline")][s])["IDF1"]
                for s in per[(half, cmc, "baseline")]
            }
    seqs = [s.name for s in next(iter(halves.values()))]
    lines += ["", "Per-sequence Δ IDF1 (+VACKF − baseline); moving camera: " + ", ".join(MOVING_CAMERA), "",
              "| half | CMC | " + " | ".join(s[:8] + (" (moving)" if s[:8] in MOVING_CAMERA else "") for s in seqs) + " |",
              "|---|---|" + "---|" * len(seqs)]
    for (half, cmc), d in deltas.items():
        lines.append(f"| {half} | {cmc} | " + " | ".join(f"{d[s]:+.2f}" for s in seqs) + " |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
