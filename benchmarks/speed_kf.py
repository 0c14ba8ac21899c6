"""Kalman-filter speed: predict + update per frame for N tracks, VACKF against boxmot's KalmanFilterXYAH.

Two call patterns, both timed for every filter in the same process:

* ``host``: what boxmot / ultralytics / official ByteTrack do each frame: one ``multi_predict`` over all N
  tracks, then one ``update`` call per matched track (a Python loop over tracks, in the host).
* ``batched``: ``multi_predict`` then one ``multi_update`` over all N tracks (VACKF only; boxmot's filter has
  no batched update).

Usage::

    python benchmarks/speed_kf.py [--tracks 1 10 100 1000] [--frames 200] [--repeats 5] [--out FILE.md]

Prints a markdown table (median over repeats of the per-frame time) and, with ``--out``, writes it together
with the command, git commit and machine description.
"""
from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def _machine() -> str:
    from socialtrack_plugins.provenance import cpu_model

    cpu = cpu_model()
    try:
        import os

        ncpu = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        import os

        ncpu = os.cpu_count()
    import socialtrack_plugins.kernels as kernels

    return (f"`{' '.join(platform.uname())}`; CPU: {cpu}; {ncpu} usable cores; numpy {np.__version__}; Python "
            f"{platform.python_version()}; {kernels.describe()}")


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                             cwd=Path(__file__).resolve().parent)
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "socialtrack_plugins/motion", "benchmarks/speed_kf.py"],
                               capture_output=True, text=True, cwd=Path(__file__).resolve().parents[1]).stdout.strip()
        return out.stdout.strip() + (" (+ uncommitted changes in the timed files)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def make_tracks(kf, n: int, rng: np.random.Generator, dim: int):
    """N tracks warmed up by 5 predict/update cycles on a moving box, so covariances are realistic."""
    z0 = np.c_[rng.uniform(100, 1800, n), rng.uniform(100, 1000, n), rng.uniform(0.3, 0.7, n), rng.uniform(20, 300, n)]
    v = np.c_[rng.normal(0, 3, (n, 2)), np.zeros((n, 2))]
    means, covs = zip(*(kf.initiate(z) for z in z0))
    means, covs = np.array(means), np.array(covs)
    for k in range(1, 6):
        means, covs = kf.multi_predict(means, covs)
        zs = z0 + k * v
        out = [kf.update(m, c, z) for m, c, z in zip(means, covs, zs)]
        means = np.array([o[0] for o in out])
        covs = np.array([o[1] for o in out])
    return means, covs, z0 + 6 * v, v


def time_host(kf, means, covs, zs, v, frames: int) -> float:
    """Seconds per frame: multi_predict over all tracks, then per-track update (the hosts' pattern)."""
    m, c = means.copy(), covs.copy()
    t0 = time.perf_counter()
    for k in range(frames):
        m, c = kf.multi_predict(m, c)
        z = zs + k * v
        for i in range(len(m)):
            m[i], c[i] = kf.update(m[i], c[i], z[i])
    return (time.perf_counter() - t0) / frames


def time_batched(kf, means, covs, zs, v, frames: int) -> float:
    m, c = means.copy(), covs.copy()
    t0 = time.perf_counter()
    for k in range(frames):
        m, c = kf.multi_predict(m, c)
        m, c = kf.multi_update(m, c, zs + k * v)
    return (time.perf_counter() - t0) / frames


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tracks", type=int, nargs="+", default=[1, 10, 100, 1000])
    ap.add_argument("--frames", type=int, default=200, help="frames per timing run (fewer for N=1000 automatically)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", type=Path, default=None, help="write the table (markdown) here")
    args = ap.parse_args(argv)

    try:  # single-threaded BLAS for every filter: tiny-matrix LAPACK calls stall in a busy thread pool
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=1, user_api="blas")
        blas_note = "BLAS limited to 1 thread (threadpoolctl)"
    except ImportError:
        blas_note = "BLAS threads: library default"
    from boxmot.motion.kalman_filters.xyah import KalmanFilterXYAH

    from socialtrack_plugins.motion import VACKF

    filters = {
        "boxmot KalmanFilterXYAH": (KalmanFilterXYAH(), ("host",)),
        "VACKF xyah (adaptive)": (VACKF("xyah"), ("host", "batched")),
        "VACKF xyah (adaptive=False)": (VACKF("xyah", adaptive=False), ("host", "batched")),
    }
    rows = []
    for n in args.tracks:
        frames = max(10, min(args.frames, (args.frames * 50) // max(n, 1)))
        res = {}
        for name, (kf, modes) in filters.items():
            rng = np.random.default_rng(n)
            state = make_tracks(kf, n, rng, 8 if name.startswith("boxmot") else 9)
            for mode in modes:
                fn = time_host if mode == "host" else time_batched
                fn(kf, *state, 3)  # warm-up
                ts = [fn(kf, *state, frames) for _ in range(args.repeats)]
                res[(name, mode)] = float(np.median(ts))
        base = res[("boxmot KalmanFilterXYAH", "host")]
        for (name, mode), t in res.items():
            rows.append((n, name, mode, t * 1e6, t * 1e6 / n, t / base))
        print(f"N={n} done", file=sys.stderr)

    lines = [
        "| N tracks | filter | calls | µs / frame | µs / track / frame | × boxmot host |",
        "|---:|---|---|---:|---:|---:|",
    ]
    for n, name, mode, us, ust, ratio in rows:
        calls = "multi_predict + N × update" if mode == "host" else "multi_predict + multi_update"
        lines.append(f"| {n} | {name} | {calls} | {us:,.1f} | {ust:.2f} | {ratio:.2f} |")
    table = "\n".join(lines)
    print(table)
    if args.out is not None:
        cmd = "python benchmarks/speed_kf.py " + " ".join(argv if argv is not None else sys.argv[1:])
        text = (
            "# Kalman-filter speed: VACKF vs boxmot KalmanFilterXYAH\n\n"
            f"Command: `{cmd.strip()}`\n\n"
            f"Git commit: `{_commit()}`\n\n"
            f"Machine: {_machine()}\n\n"
            f"{blas_note}. Median over repeats of the wall time per frame (predict + update of every track), single process; "
            "the machine is shared, so absolute numbers carry noise; the ratios come from the same run.\n\n"
            + table + "\n"
        )
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
