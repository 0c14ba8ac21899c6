"""Cost of VACKF's covariance checks (finite, symmetric, positive definite; issue 11), side by side.

Two runs in one process, interleaved: the checks as shipped ("on") and the two check functions of
``socialtrack_plugins.motion.vackf`` (``_check_pd`` for batches, ``_check_pd1`` for one matrix) replaced by no-ops
("off"), which is the code before the checks. Everything else is identical.

1. Per call: ``update``, ``project``, ``predict``, ``gating_distance`` (30 measurements) on one track's state, and
   ``multi_predict`` / ``multi_update`` / ``update_position`` on N = 1, 30, 300 copies of it (``xyah``, the state
   after three predict + update steps). Minimum over ``--repeats`` of the mean over ``--number`` calls.
2. Per tracker frame: boxmot ``ByteTrack`` and ``BotSort`` patched with the paper preset on the first ``--frames``
   frames of the bundled MOT17-05 val half detections (no camera motion); the minimum over ``--repeats`` of the mean
   time per frame of ``tracker.update``.

BLAS limited to one thread. Usage::

    python benchmarks/vackf_pd_check.py [--repeats 5] [--number 5000] [--frames 300]
        [--out benchmarks/results/vackf_pd_check.md]
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import timeit
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import socialtrack_plugins.motion.vackf as V  # noqa: E402


def _noop(covs, name="covariance"):
    return None


MODES = {"on": (V._check_pd, V._check_pd1), "off": (_noop, _noop)}


def _set(mode: str) -> None:
    V._check_pd, V._check_pd1 = MODES[mode]


def _state():
    kf = V.VACKF("xyah")
    m, P = kf.initiate(np.array([100.0, 200.0, 0.4, 120.0]))
    for _ in range(3):
        m, P = kf.predict(m, P)
        m, P = kf.update(m, P, np.array([101.0, 201.0, 0.4, 121.0]))
    return kf, m, P


def per_call(repeats: int, number: int) -> dict:
    kf, m, P = _state()
    z = np.array([101.0, 201.0, 0.4, 121.0])
    cases = {"update": lambda: kf.update(m, P, z), "project": lambda: kf.project(m, P),
             "predict": lambda: kf.predict(m, P),
             "gating_distance (M=30)": lambda: kf.gating_distance(m, P, np.repeat(z[None], 30, 0))}
    for n in (1, 30, 300):
        Ms, Ps, Zs = np.repeat(m[None], n, 0), np.repeat(P[None], n, 0), np.repeat(z[None], n, 0)
        cases[f"multi_predict N={n}"] = lambda Ms=Ms, Ps=Ps: kf.multi_predict(Ms, Ps)
        cases[f"multi_update N={n}"] = lambda Ms=Ms, Ps=Ps, Zs=Zs: kf.multi_update(Ms, Ps, Zs)
        cases[f"update_position N={n}"] = lambda Ms=Ms, Ps=Ps, Zs=Zs: kf.update_position(Ms, Ps, Zs[:, :2])
    out: dict = {}
    for _ in range(repeats):
        for mode in ("off", "on"):
            _set(mode)
            for name, f in cases.items():
                k = max(number // (30 if "300" in name else 1), 50)
                t = min(timeit.repeat(f, number=k, repeat=1)) / k * 1e6
                out[(name, mode)] = min(t, out.get((name, mode), float("inf")))
    _set("on")
    return out


def per_frame(repeats: int, frames: int) -> dict:
    from boxmot import BotSort, ByteTrack

    from socialtrack_plugins.adapters import boxmot as ad
    from socialtrack_plugins.data import iter_frames, to_tracker_input
    from socialtrack_plugins.evaluation.datasets import load_mot17

    (seq,) = load_mot17(None, ["MOT17-05-FRCNN"])
    dets = [to_tracker_input(r).astype(np.float32) for _, r in iter_frames(seq.detections, frames)]
    build = {"boxmot ByteTrack": lambda: ByteTrack(track_thresh=0.6, match_thresh=0.9, track_buffer=30, min_conf=0.1),
             "boxmot BotSort": lambda: BotSort(track_high_thresh=0.6, track_low_thresh=0.1, new_track_thresh=0.7,
                                               match_thresh=0.8, use_cmc=False, fuse_first_associate=True,
                                               use_embeddings=False)}
    out: dict = {}
    for _ in range(repeats):
        for mode in ("off", "on"):
            _set(mode)
            for name, make in build.items():
                t = ad.patch(make(), config="paper")
                t0 = time.perf_counter()
                for f in dets:
                    t.update(f)
                ms = (time.perf_counter() - t0) / len(dets) * 1e3
                out[(name, mode)] = min(ms, out.get((name, mode), float("inf")))
    _set("on")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--number", type=int, default=5000)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    calls = per_call(args.repeats, args.number)
    frames = per_frame(args.repeats, args.frames)
    lines = ["# VACKF covariance checks: cost side by side", "",
             f"`python benchmarks/vackf_pd_check.py --repeats {args.repeats} --number {args.number} --frames "
             f"{args.frames}`; {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
             f"numpy {np.__version__}, one BLAS thread, a shared 2-core machine (other jobs running: compare the "
             "ratios, not the absolute times). off = the check functions replaced by no-ops (the code before them).",
             "", "| call | off (us) | on (us) | on / off |", "|---|---:|---:|---:|"]
    for name in dict.fromkeys(k[0] for k in calls):
        a, b = calls[(name, "off")], calls[(name, "on")]
        lines.append(f"| {name} | {a:.1f} | {b:.1f} | {b / a:.2f} |")
    lines += ["", f"Per tracker frame (paper preset, bundled MOT17-05 val half, first {args.frames} frames):", "",
              "| tracker | off (ms / frame) | on (ms / frame) | on / off |", "|---|---:|---:|---:|"]
    for name in dict.fromkeys(k[0] for k in frames):
        a, b = frames[(name, "off")], frames[(name, "on")]
        lines.append(f"| {name} | {a:.3f} | {b:.3f} | {b / a:.3f} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        out = Path(args.out)
        if out.exists():
            print(f"{out} exists: not overwritten (remove it first)", file=sys.stderr)
            return 1
        out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
