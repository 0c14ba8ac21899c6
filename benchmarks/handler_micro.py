"""Cost of the GMCS / STMP handler per frame, and its memory over a long stream with track churn.

What is timed, per frame: ``LowQualityHandler.step(low, high, frame)`` followed by
``LowQualityHandler.record(all tracks, frame, observed)`` (the two calls an adapter makes each frame), with
``SocialTrackConfig`` defaults (GMCS and STMP on, the shipped MOT17 STMP weights) and a VACKF ``xyah`` filter.
The host's own work (predict, association, updates) is done by the driver outside the timed region.

Synthetic scene: ``low + high`` pedestrian-like tracks in 1920x1080, box heights 60..400 px (aspect w/h 0.41), in
groups of 1..4 walking together (group velocity ~N(0, 2.5) px/frame per axis, a third of the groups standing),
detections jittered by 2 % of the box height. Each frame exactly ``low`` tracks are unmatched (a window that
slides round the track list, so a track is low for about 10 frames, then matched for about 10 * high / low
frames), the others are updated
with their detection. GMCS finds neighbours for tracks in a group; isolated low tracks with 8 observed frames go
to STMP. The table gives the mean number of GMCS / STMP pseudo-updates per frame.

Times: ``time.perf_counter`` around the two calls, summed over ``--frames`` frames after ``--warmup`` frames, per
frame; the minimum over ``--repeats`` repeats (each repeat a fresh scene, same seed). BLAS limited to one thread.

Memory: ``--memory-frames`` frames of a stream with churn (tracks live 10..300 frames, then die and a new id is
born; about ``--memory-live`` tracks alive, half of them low each frame). Reported: peak RSS
(``resource.getrusage``), the resident set after the first 10 % of the stream and at the end, and the handler
history's slot count (ids held must stay bounded: ``TrackHistory`` prunes ids not recorded for ``prune_after``
frames).

Usage::

    python benchmarks/handler_micro.py [--low 10 30 100 300] [--high 10 30 100 300] [--frames 300] [--warmup 50]
        [--repeats 5] [--memory-frames 100000] [--out benchmarks/results/handler_micro.md] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

ASPECT = 0.41
IMG_W, IMG_H = 1920.0, 1080.0


class _Track:
    __slots__ = ("track_id", "mean", "covariance")

    def __init__(self, track_id: int, mean: np.ndarray, covariance: np.ndarray) -> None:
        self.track_id = track_id
        self.mean = mean
        self.covariance = covariance


def _rss_kib() -> int:
    """Current resident set size in KiB (Linux ``/proc/self/statm``; 0 elsewhere)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") // 1024
    except (OSError, ValueError, IndexError):
        return 0


class Scene:
    """Ground-truth boxes ``[cx, cy, a, h]`` moving in groups, and one Kalman track per box."""

    def __init__(self, kf, n: int, rng: np.random.Generator, first_id: int = 1) -> None:
        self.kf = kf
        self.rng = rng
        self.next_id = first_id
        self.z = np.zeros((0, 4))
        self.v = np.zeros((0, 2))
        self.tracks: list[_Track] = []
        self.add(n)

    def add(self, n: int) -> None:
        rng = self.rng
        z, v = [], []
        while len(z) < n:
            k = int(rng.integers(1, 5))
            h = rng.uniform(60, 400)
            c = np.array([rng.uniform(100, IMG_W - 100), rng.uniform(h / 2, IMG_H - h / 2)])
            gv = np.zeros(2) if rng.random() < 1 / 3 else rng.normal(0, 2.5, 2)
            for j in range(k):
                hj = h * rng.uniform(0.9, 1.1)
                z.append([c[0] + j * ASPECT * h * rng.uniform(0.6, 1.2), c[1] + rng.normal(0, 0.05 * h), ASPECT, hj])
                v.append(gv + rng.normal(0, 0.2, 2))
        z, v = np.array(z[:n]), np.array(v[:n])
        for zi in z:
            m, P = self.kf.initiate(zi)
            self.tracks.append(_Track(self.next_id, m, P))
            self.next_id += 1
        self.z = np.concatenate([self.z, z])
        self.v = np.concatenate([self.v, v])

    def remove(self, idx: np.ndarray) -> None:
        keep = np.setdiff1d(np.arange(len(self.tracks)), idx)
        self.tracks = [self.tracks[i] for i in keep]
        self.z, self.v = self.z[keep], self.v[keep]

    def advance(self, low_idx: np.ndarray) -> np.ndarray:
        """Move the boxes, predict every track, update the matched ones; returns the ``observed`` mask."""
        n = len(self.tracks)
        self.z[:, :2] += self.v + self.rng.normal(0, 0.3, (n, 2))
        means = np.array([t.mean for t in self.tracks])
        covs = np.array([t.covariance for t in self.tracks])
        means, covs = self.kf.multi_predict(means, covs)
        observed = np.ones(n, bool)
        observed[low_idx] = False
        hi = np.flatnonzero(observed)
        if hi.size:
            det = self.z[hi] + self.rng.normal(0, 1, (hi.size, 4)) * (0.02 * self.z[hi, 3:4]) * [1, 1, 0, 1]
            means[hi], covs[hi] = self.kf.multi_update(means[hi], covs[hi], det)
        for t, m, P in zip(self.tracks, means, covs):
            t.mean, t.covariance = m, P
        return observed


def _handler(kf, stmp):
    from socialtrack_plugins.config import SocialTrackConfig
    from socialtrack_plugins.social.handler import LowQualityHandler

    return LowQualityHandler(kf, SocialTrackConfig(), stmp=stmp)


def time_config(n_low: int, n_high: int, frames: int, warmup: int, repeats: int, stmp, seed: int = 0) -> dict:
    """Min over repeats of the per-frame step / record / total time (µs) for ``n_low`` low + ``n_high`` high."""
    from socialtrack_plugins.motion.vackf import VACKF

    best = {"step_us": np.inf, "record_us": np.inf, "total_us": np.inf}
    counts = {}
    n = n_low + n_high
    shift = max(1, round(n_low / 10))  # a track stays low for ~10 frames, then matched for ~10 * high / low
    for _ in range(repeats):
        kf = VACKF("xyah")
        rng = np.random.default_rng(seed)
        scene = Scene(kf, n, rng)
        handler = _handler(kf, stmp)
        t_step = t_rec = 0.0
        n_gmcs = n_stmp = 0
        for f in range(1, warmup + frames + 1):
            low_idx = (f * shift + np.arange(n_low)) % n
            observed = scene.advance(low_idx)
            low = [scene.tracks[i] for i in low_idx]
            high = [scene.tracks[i] for i in np.flatnonzero(observed)]
            tracks = scene.tracks
            t0 = time.perf_counter()
            res = handler.step(low, high, f)
            t1 = time.perf_counter()
            handler.record(tracks, f, observed)
            t2 = time.perf_counter()
            if f > warmup:
                t_step += t1 - t0
                t_rec += t2 - t1
                n_gmcs += res.n_gmcs
                n_stmp += res.n_stmp
        step_us, rec_us = t_step / frames * 1e6, t_rec / frames * 1e6
        best["step_us"] = min(best["step_us"], step_us)
        best["record_us"] = min(best["record_us"], rec_us)
        best["total_us"] = min(best["total_us"], step_us + rec_us)
        counts = {"gmcs_per_frame": n_gmcs / frames, "stmp_per_frame": n_stmp / frames}
    return {"low": n_low, "high": n_high, **best, **counts}


def memory_stream(frames: int, live: int, stmp, seed: int = 1) -> dict:
    """Run ``frames`` frames with track churn; RSS and history size along the way."""
    from socialtrack_plugins.motion.vackf import VACKF

    kf = VACKF("xyah")
    rng = np.random.default_rng(seed)
    scene = Scene(kf, live, rng)
    life = rng.integers(10, 301, live)
    handler = _handler(kf, stmp)
    born = live
    checkpoints = {}
    marks = {max(1, frames // 10): "rss_10pct_kib", frames: "rss_end_kib"}
    max_slots = max_held = 0
    t0 = time.perf_counter()
    for f in range(1, frames + 1):
        n = len(scene.tracks)
        low_idx = np.sort(rng.choice(n, n // 2, replace=False))
        observed = scene.advance(low_idx)
        low = [scene.tracks[i] for i in low_idx]
        high = [scene.tracks[i] for i in np.flatnonzero(observed)]
        handler.step(low, high, f)
        handler.record(scene.tracks, f, observed)
        life -= 1
        dead = np.flatnonzero(life <= 0)
        if dead.size:
            scene.remove(dead)
            life = np.delete(life, dead)
            scene.add(dead.size)
            born += dead.size
            life = np.concatenate([life, rng.integers(10, 301, dead.size)])
        # pull boxes that walked off the image back in (a new pedestrian enters)
        out = (scene.z[:, 0] < 0) | (scene.z[:, 0] > IMG_W) | (scene.z[:, 1] < 0) | (scene.z[:, 1] > IMG_H)
        scene.z[out, 0] %= IMG_W
        scene.z[out, 1] %= IMG_H
        max_slots = max(max_slots, int(handler.history._ids.size))
        max_held = max(max_held, len(handler.history))
        if f in marks:
            checkpoints[marks[f]] = _rss_kib()
    return {
        "frames": frames,
        "live_tracks": live,
        "track_ids_born": int(born),
        "history_ids_held_max": max_held,
        "history_slots_max": max_slots,
        "peak_rss_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
        **checkpoints,
        "wall_s": time.perf_counter() - t0,
    }


def _table(rows: list[dict]) -> str:
    lines = [
        "| low tracks | high tracks | step µs | record µs | total µs / frame | GMCS / frame | STMP / frame |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(f"| {r['low']} | {r['high']} | {r['step_us']:.1f} | {r['record_us']:.1f} | {r['total_us']:.1f} "
                     f"| {r['gmcs_per_frame']:.1f} | {r['stmp_per_frame']:.1f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--low", type=int, nargs="+", default=[10, 30, 100, 300])
    ap.add_argument("--high", type=int, nargs="+", default=[10, 30, 100, 300])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--memory-frames", type=int, default=100_000, help="0 skips the memory stream")
    ap.add_argument("--memory-live", type=int, default=60)
    ap.add_argument("--out", type=Path, help="write the markdown report here")
    ap.add_argument("--json", type=Path, help="write the raw numbers here")
    args = ap.parse_args(argv)
    if min(args.low + args.high) < 0 or args.frames < 1 or args.repeats < 1 or args.warmup < 0:
        ap.error("--low/--high must be >= 0, --frames and --repeats >= 1, --warmup >= 0")
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=1, user_api="blas")
        blas = "BLAS limited to 1 thread (threadpoolctl)"
    except ImportError:
        blas = "BLAS threads not limited (threadpoolctl missing)"
    from socialtrack_plugins.evaluation.ablation import provenance
    from socialtrack_plugins.social.stmp import STMP

    stmp = STMP.pretrained("mot17")
    load = os.getloadavg()
    rows = []
    for n_low in args.low:
        for n_high in args.high:
            rows.append(time_config(n_low, n_high, args.frames, args.warmup, args.repeats, stmp))
            print(_table(rows[-1:]).splitlines()[-1], flush=True)
    mem = memory_stream(args.memory_frames, args.memory_live, stmp) if args.memory_frames > 0 else None
    load_end = os.getloadavg()
    prov = provenance()
    cmd = "python benchmarks/handler_micro.py " + " ".join(sys.argv[1:] if argv is None else argv)
    table = _table(rows)
    print(table)
    if mem:
        print(json.dumps(mem))
    if args.json:
        args.json.write_text(json.dumps({"provenance": prov, "command": cmd, "rows": rows, "memory": mem,
                                         "load": [load, load_end]}, indent=1))
    if args.out:
        text = [
            "# Handler cost per frame (LowQualityHandler.step + record)",
            "",
            f"Command: `{cmd}`",
            "",
            f"Commit: `{prov['commit']}`{' (working tree had uncommitted changes)' if prov['dirty'] else ''}; "
            f"{prov['date_utc']} UTC",
            "",
            f"Machine: {prov['machine']}; Python {prov['python']}, numpy {prov['versions']['numpy']}; {blas}; "
            f"{prov['kernels']}. "
            f"Load average (1, 5, 15 min) at start {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}, at end "
            f"{load_end[0]:.2f}, {load_end[1]:.2f}, {load_end[2]:.2f} (a shared machine: absolute times carry noise).",
            "",
            "Scene, timing and memory method: the docstring of `benchmarks/handler_micro.py`. Times are the minimum over "
            f"{args.repeats} repeats of the mean over {args.frames} frames (after {args.warmup} warm-up frames).",
            "",
            table,
            "",
        ]
        if mem:
            text += [
                f"Memory, {mem['frames']:,} frames with churn ({mem['live_tracks']} live tracks, "
                f"{mem['track_ids_born']:,} track ids born): peak RSS {mem['peak_rss_kib'] / 1024:.1f} MiB; RSS after "
                f"10 % of the stream {mem['rss_10pct_kib'] / 1024:.1f} MiB, at the end {mem['rss_end_kib'] / 1024:.1f} "
                f"MiB; the history held at most {mem['history_ids_held_max']} ids in {mem['history_slots_max']} "
                f"slots ({mem['wall_s']:.0f} s).",
                "",
            ]
        args.out.write_text("\n".join(text))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
