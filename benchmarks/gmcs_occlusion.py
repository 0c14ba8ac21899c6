"""GMCS design study on MOT17 **train-half** ground truth: does the pseudo-update help a track through an occlusion?

Run from the repository root (about a minute on one core):

    python benchmarks/gmcs_occlusion.py                 # writes benchmarks/results/gmcs_occlusion.md
    python benchmarks/gmcs_occlusion.py --linear --out benchmarks/results/gmcs_occlusion_linear.md

The committed tables also have the rows of the handler variants that went with their options (GMCS's anchor
"history", its velocity "group", the pseudo-update covariance "kalman": docs/findings.md).

Why this study, and why the train half: the handler's defaults (pseudo-update covariance, velocity treatment, how
long a missed track keeps being compensated) must be chosen without touching the MOT17 val half, on which the
ablation is reported. This replay uses only the train-half ground truth (frames 1 .. N//2 + 1 of each MOT17 train
sequence; pedestrians with consider flag 1, class 1).

Protocol (oracle association, so only the motion model differs between rows):

* A ground-truth box is a "high-score detection" in a frame when its visibility is >= ``--vis`` (default 0.5);
  otherwise the person is occluded / missed in that frame. On top of the real occlusions, each visible person
  starts a synthetic occlusion of 1..30 frames with probability ``--gap-rate`` (default 0.02) per frame, seeded
  and identical for every variant (this roughly doubles the number of scored re-detections). Detections get seeded Gaussian jitter (std 2 % of the
  box height on x, y and h) so the Kalman velocities are as noisy as a detector's.
* UAVDT (``--dataset uavdt``, train split, all vehicles of ``M*_gt_whole.txt``): a box is detected when its
  occlusion flag is 1 (no occlusion); the same synthetic gaps are added.
* Each identity is a track from its first detection; every frame all live tracks are predicted (VACKF), detected
  ones are updated with their box (the "high" tracks), missed ones are the "low" tracks handed to
  ``LowQualityHandler.step``, then ``record`` is called with every live track. The STMP rows (only when the
  shipped ``mot17`` weights load) are optimistic for STMP: those weights were trained on this very train-half
  ground truth. A track missed for more than 30 frames (ByteTrack's buffer) is dropped; a later detection starts a new one.
* At every **re-detection** after k >= 1 missed frames, the track's *predicted* box for that frame (what the host's
  first association sees) is scored against the true box: IoU, centre error / box height, and "kept": IoU >= 0.2
  with its own box **and** its own box is the best-overlapping detected box (a proxy for keeping the identity).
  NEES: squared Mahalanobis distance of the detected centre under the predicted centre covariance + R (2 when
  the filter's confidence is calibrated; larger = overconfident).
"""
from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np

from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.data.mot import MOT17_VAL_SEQUENCES, read_gt, read_seqinfo, split_half
from socialtrack_plugins.motion import VACKF
from socialtrack_plugins.social.handler import LowQualityHandler

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DATA = ROOT / ".." / "shared" / "data" / "MOT17" / "train"
DEFAULT_UAVDT = ROOT / ".." / "shared" / "data" / "UAVDT"
BUCKETS = ((1, 1), (2, 5), (6, 15), (16, 30))
BUFFER = 30
MOVING_CAMERA = ("MOT17-05", "MOT17-10", "MOT17-11", "MOT17-13")  # the others are filmed from a static camera


class _Track:
    __slots__ = ("track_id", "mean", "covariance", "gt_id", "missed")

    def __init__(self, tid, gt_id, mean, cov):
        self.track_id, self.gt_id, self.mean, self.covariance, self.missed = tid, gt_id, mean, cov, 0


def _xyah(boxes):
    x, y, w, h = boxes.T
    return np.stack([x + w / 2, y + h / 2, w / h, h], axis=1)


def _tlbr_from_mean(means):
    cx, cy, a, h = means[:, 0], means[:, 1], means[:, 2], means[:, 3]
    w = a * h
    return np.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], axis=1)


def _iou(a, b):
    """(N,4) x (M,4) tlbr -> (N,M)."""
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = np.clip(rb - lt, 0, None).prod(axis=2)
    area_a = np.prod(a[:, 2:] - a[:, :2], axis=1)
    area_b = np.prod(b[:, 2:] - b[:, :2], axis=1)
    return inter / (area_a[:, None] + area_b[None, :] - inter)


def synthetic_gaps(gt, rate, seed):
    """Boolean mask of GT rows hidden by synthetic occlusions: each identity starts, in each frame, a gap with
    probability ``rate``, of a length drawn uniformly from 1..30 frames (seeded; the same for every variant)."""
    rng = np.random.default_rng(10_000 + seed)
    hidden = np.zeros(len(gt), bool)
    if rate <= 0:
        return hidden
    for g in np.unique(gt[:, 1]):
        idx = np.flatnonzero(gt[:, 1] == g)
        idx = idx[np.argsort(gt[idx, 0])]
        frames = gt[idx, 0].astype(int)
        until = -1
        for i, f in zip(idx, frames):
            if f <= until:
                hidden[i] = True
            elif rng.random() < rate:
                until = f + int(rng.integers(1, BUFFER + 1)) - 1
                hidden[i] = True
    return hidden


def run_sequence(gt, n_frames, cfg, *, handler_on, adaptive, vis, seed, gap_rate=0.0, stmp=None):
    rng = np.random.default_rng(seed)
    gt = gt[~synthetic_gaps(gt, gap_rate, seed)]
    kf = VACKF("xyah", adaptive=adaptive, config=cfg)
    handler = LowQualityHandler(kf, cfg, stmp=stmp if cfg.stmp else None) if handler_on else None
    live: dict[int, _Track] = {}
    next_id = 0
    events = []  # (k, iou, centre_err/h, kept, nees)
    frames = {int(f): gt[gt[:, 0] == f] for f in np.unique(gt[:, 0])}
    for f in range(1, n_frames + 1):
        rows = frames.get(f, np.zeros((0, 9)))
        det_rows = rows[rows[:, 8] >= vis]
        det_ids = det_rows[:, 1].astype(int)
        z_true = _xyah(det_rows[:, 2:6])
        z = z_true.copy()
        if len(z):
            h = z[:, 3:4]
            z[:, [0, 1, 3]] += rng.normal(0.0, 0.02, (len(z), 3)) * h
        tracks = list(live.values())
        if tracks:
            M, P = kf.multi_predict(np.stack([t.mean for t in tracks]), np.stack([t.covariance for t in tracks]))
            for t, m, p in zip(tracks, M, P):
                t.mean, t.covariance = m, p
        # score re-detections on the predicted boxes
        by_gt = {t.gt_id: t for t in tracks}
        det_index = {g: i for i, g in enumerate(det_ids.tolist())}
        redet = [by_gt[g] for g in det_ids.tolist() if g in by_gt and by_gt[g].missed > 0]
        if redet:
            pm = np.stack([t.mean for t in redet])
            pred_boxes = _tlbr_from_mean(pm)
            true_tlbr = np.c_[det_rows[:, 2:4], det_rows[:, 2:4] + det_rows[:, 4:6]]
            ious = _iou(pred_boxes, true_tlbr)
            for r, t in enumerate(redet):
                j = det_index[t.gt_id]
                own = ious[r, j]
                kept = own >= 0.2 and int(np.argmax(ious[r])) == j
                err = np.linalg.norm(pm[r, :2] - z_true[j, :2]) / z_true[j, 3]
                S = t.covariance[:2, :2] + np.eye(2) * (cfg.std_weight_position * t.mean[3]) ** 2
                d = z[j, :2] - t.mean[:2]
                nees = float(d @ np.linalg.solve(S, d))
                events.append((t.missed, own, err, kept, nees))
        # update detected tracks, start new ones
        high, born = [], []
        for i, g in enumerate(det_ids.tolist()):
            t = by_gt.get(g)
            if t is None:
                born.append(i)
            else:
                high.append((t, i))
        if high:
            M, P = kf.multi_update(
                np.stack([t.mean for t, _ in high]), np.stack([t.covariance for t, _ in high]),
                z[[i for _, i in high]],
            )
            for (t, _), m, p in zip(high, M, P):
                t.mean, t.covariance, t.missed = m, p, 0
        high_tracks = [t for t, _ in high]
        low = [t for t in tracks if t.gt_id not in det_index]
        for t in low:
            t.missed += 1
        if handler is not None and low:
            handler.step(low, high_tracks, f)
        for t in [t for t in low if t.missed > BUFFER]:
            del live[t.gt_id]
        for i in born:
            m, p = kf.initiate(z[i])
            live[int(det_ids[i])] = _Track(next_id, int(det_ids[i]), m, p)
            next_id += 1
        if handler is not None:
            all_t = list(live.values())
            handler.record(all_t, f, np.array([t.missed == 0 for t in all_t]))
    return events


def summarise(events):
    ev = np.array(events, dtype=float).reshape(-1, 5)
    out = {}
    for lo, hi in BUCKETS + ((1, BUFFER),):
        sel = ev[(ev[:, 0] >= lo) & (ev[:, 0] <= hi)]
        if len(sel) == 0:
            out[(lo, hi)] = dict(n=0, iou=np.nan, err=np.nan, kept=np.nan, nees=np.nan)
            continue
        out[(lo, hi)] = dict(
            n=len(sel), iou=sel[:, 1].mean(), err=np.median(sel[:, 2]), kept=sel[:, 3].mean(),
            nees=np.median(sel[:, 4]),
        )
    return out


VARIANTS = [
    ("no handler (filter only)", dict(), False),
    ("GMCS, package defaults (anchor 'prediction', velocity 'kalman', covariance 'keep', no miss limit)", dict(), True),
    ("GMCS, lowq_max_missed 1", dict(lowq_max_missed=1), True),
    ("GMCS, lowq_max_missed 5", dict(lowq_max_missed=5), True),
]
STMP_VARIANTS = [  # run only when the shipped STMP weights load
    ("STMP only (GMCS off)", dict(gmcs=False, stmp=True), True),
    ("GMCS + STMP (package defaults)", dict(stmp=True), True),
    ("GMCS + STMP, lowq_max_missed 5", dict(stmp=True, lowq_max_missed=5), True),
]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dataset", choices=("mot17", "uavdt"), default="mot17",
                    help="mot17: train half of the 7 MOT17 train sequences; uavdt: the UAVDT train split")
    ap.add_argument("--data", type=Path, default=None,
                    help="MOT17 train folder (MOT17-XX-FRCNN/gt/gt.txt) or the UAVDT folder (train.txt, "
                         "UAV-benchmark-MOTD_v1.0/GT); default: ../shared/data/...")
    ap.add_argument("--max-seqs", type=int, default=0, help="UAVDT: use only the first N train sequences (0 = all)")
    ap.add_argument("--vis", type=float, default=0.5, help="visibility at or above which a GT box is detected")
    ap.add_argument("--gap-rate", type=float, default=0.02,
                    help="per-frame probability that a visible person starts a synthetic 1..30-frame occlusion")
    ap.add_argument("--no-stmp", action="store_true", help="skip the STMP rows")
    ap.add_argument("--stmp-weights", default="mot17", help="STMP weights name or .pt path (card beside it)")
    ap.add_argument("--linear", action="store_true", help="use VACKF(adaptive=False) (the host's linear KF)")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "gmcs_occlusion.md")
    args = ap.parse_args(argv)
    if args.data is None:
        args.data = DEFAULT_DATA if args.dataset == "mot17" else DEFAULT_UAVDT
    if not args.data.is_dir():
        print(f"{args.dataset} data not found at {args.data}", file=sys.stderr)
        return 2
    seqs = []
    if args.dataset == "mot17":
        for name in MOT17_VAL_SEQUENCES:
            d = args.data / name
            info = read_seqinfo(d)
            gt = split_half(read_gt(d / "gt" / "gt.txt", pedestrians_only=True), info.length, "train_half")
            seqs.append((name, gt, int(gt[:, 0].max())))
    else:
        names = (args.data / "train.txt").read_text().split()
        for name in names[: args.max_seqs or None]:
            raw = np.loadtxt(args.data / "UAV-benchmark-MOTD_v1.0" / "GT" / f"{name}_gt_whole.txt", delimiter=",", ndmin=2)
            # frame,id,x,y,w,h,out_of_view,occlusion(1 = none),category -> MOT layout with visibility 1 / 0
            gt = np.zeros((len(raw), 9))
            gt[:, :6] = raw[:, :6]
            gt[:, 6] = gt[:, 7] = 1
            gt[:, 8] = (raw[:, 7] == 1).astype(float)
            seqs.append((name, gt, int(gt[:, 0].max())))
    variants = list(VARIANTS)
    stmp_note = "STMP off (no variant uses it)."
    if not args.no_stmp:
        try:
            from socialtrack_plugins.social.stmp import STMP

            stmp = STMP.pretrained(args.stmp_weights)
            variants += STMP_VARIANTS
            trained_on = {"mot17": "the MOT17 train half", "uavdt": "the UAVDT train split"}.get(str(args.stmp_weights))
            stmp_note = f"STMP rows use the `{args.stmp_weights}` weights" + (
                f" (shipped; trained on {trained_on}, so optimistic here)." if trained_on else ".")
        except Exception as exc:  # noqa: BLE001 - report why the STMP rows are missing
            stmp = None
            stmp_note = f"STMP rows skipped: the shipped weights did not load ({type(exc).__name__}: {exc})."
    else:
        stmp = None
    rows, cam_rows = [], []
    t0 = time.time()
    for label, change, on in variants:
        cfg = SocialTrackConfig(**{"stmp": False, **change})
        events, by_cam = [], {"static": [], "moving": []}
        for k, (name, gt, n) in enumerate(seqs):
            ev = run_sequence(gt, n, cfg, handler_on=on, adaptive=not args.linear, vis=args.vis, seed=k,
                              gap_rate=args.gap_rate, stmp=stmp)
            events += ev
            by_cam["moving" if (name[:8] in MOVING_CAMERA or args.dataset == "uavdt") else "static"] += ev
        rows.append((label, summarise(events)))
        cam_rows.append((label, {c: summarise(e)[(1, BUFFER)] for c, e in by_cam.items()}))
        print(f"{label}: done ({time.time() - t0:.0f} s)", flush=True)

    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
    except OSError:
        commit = "?"
    kfname = "VACKF(adaptive=False)" if args.linear else "VACKF(adaptive=True)"
    lines = [
        "# GMCS occlusion replay on " + ("MOT17 train-half" if args.dataset == "mot17" else "UAVDT train-split")
        + " ground truth",
        "",
        f"Command: `python benchmarks/gmcs_occlusion.py --dataset {args.dataset}"
        f"{f' --max-seqs {args.max_seqs}' if args.max_seqs else ''}{' --linear' if args.linear else ''}"
        f"{' --no-stmp' if args.no_stmp else ''} --vis {args.vis}"
        f" --gap-rate {args.gap_rate}"
        f"{'' if args.stmp_weights == 'mot17' or args.no_stmp else f' --stmp-weights {args.stmp_weights}'}` "
        f"(commit {commit}, {platform.machine()}, {platform.python_version()}; filter {kfname}).",
        stmp_note,
        "Protocol: see the script's docstring (oracle association; visibility >= "
        f"{args.vis} = detected; 2 % jitter; buffer {BUFFER}). Scored at each re-detection after k missed frames,",
        "on the predicted box: mean IoU with the true box, median centre error / box height, 'kept' = IoU >= 0.2 "
        "and best-overlapping detected box is its own, median NEES of the centre (2 = calibrated).",
        "",
    ]
    for lo, hi in BUCKETS + ((1, BUFFER),):
        n = rows[0][1][(lo, hi)]["n"]
        lines += [f"## k = {lo}" + (f"..{hi}" if hi != lo else "") + f" missed frames ({n} re-detections)", "",
                  "| variant | mean IoU | median err / h | kept | median NEES |", "|---|---|---|---|---|"]
        for label, s in rows:
            r = s[(lo, hi)]
            lines.append(f"| {label} | {r['iou']:.4f} | {r['err']:.4f} | {r['kept']:.4f} | {r['nees']:.2f} |")
        lines.append("")
    if args.dataset == "mot17":
        lines += ["## k = 1..30 by camera (static: MOT17-02/04/09; moving: MOT17-05/10/11/13)", "",
                  "| variant | static: n | IoU | kept | moving: n | IoU | kept |", "|---|---|---|---|---|---|---|"]
        for label, c in cam_rows:
            st, mv = c["static"], c["moving"]
            lines.append(f"| {label} | {st['n']} | {st['iou']:.4f} | {st['kept']:.4f} | {mv['n']} | {mv['iou']:.4f} | "
                         f"{mv['kept']:.4f} |")
        lines.append("")
    text = "\n".join(lines)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
