"""STMP's forward pass: the compiled kernel (``kernels.stmp_forward``) against the NumPy pass, by batch size.

For each batch size B: the time of ``STMP.predict_normalised`` through the kernel and of
``STMP._predict_normalised_numpy`` (the minimum over ``--repeats`` repeats of the mean over ``--calls`` calls,
interleaved, one thread), and the largest difference between their outputs, in box heights (the network's
normalised unit). Input: random-walk histories of 8 centres (steps ~N(0, 4) px) with box heights 30..300 px, the
shipped MOT17 weights. The tracker sends batches of a few tracks (the low tracks ready for STMP in one frame);
``stmp.KERNEL_MAX_BATCH`` is where the NumPy pass takes over.

Usage::

    python benchmarks/stmp_kernel.py [--batches 1 2 4 8 16 32 48 64 128] [--calls 300] [--repeats 5]
        [--out benchmarks/results/stmp_kernel.md [--exist-ok]]

Nothing is written without ``--out`` (the table is printed); an existing ``--out`` is replaced only with
``--exist-ok``.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from _report import add_out_options, check_out, emit, stamp_lines


def _time(fn, feats, calls: int) -> float:
    t = time.perf_counter()
    for _ in range(calls):
        fn(feats)
    return (time.perf_counter() - t) / calls * 1e6


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--batches", type=int, nargs="+", default=[1, 2, 4, 8, 16, 32, 48, 64, 128])
    p.add_argument("--calls", type=int, default=300)
    p.add_argument("--repeats", type=int, default=5)
    add_out_options(p)
    args = p.parse_args(argv)
    check_out(p, args)
    if min(args.batches) < 1 or args.calls < 1 or args.repeats < 1:
        p.error("--batches, --calls and --repeats must be >= 1")

    import socialtrack_plugins.kernels as kernels
    from socialtrack_plugins.evaluation.ablation import provenance
    from socialtrack_plugins.social import stmp as S

    if kernels.stmp_forward is None:
        p.error("the compiled kernels are off (numba missing or SOCIALTRACK_KERNELS=0): nothing to compare")
    from threadpoolctl import threadpool_limits

    pred = S.STMP.pretrained("mot17")
    rng = np.random.default_rng(0)
    kernel = pred._predict_normalised_kernel  # at every batch size (predict_normalised routes large ones to NumPy)

    rows = []
    with threadpool_limits(1):
        for b in args.batches:
            c = np.cumsum(rng.normal(0, 4, (b, 8, 2)), axis=1) + rng.uniform(100, 1500, (b, 1, 2))
            feats = S.normalise(c, rng.uniform(30, 300, b))
            kernel(feats), pred._predict_normalised_numpy(feats)  # compile / warm up
            tk = tn = np.inf
            for _ in range(args.repeats):
                tk = min(tk, _time(kernel, feats, args.calls))
                tn = min(tn, _time(pred._predict_normalised_numpy, feats, args.calls))
            diff = float(np.abs(kernel(feats) - pred._predict_normalised_numpy(feats)).max())
            rows.append((b, tk, tn, diff))
            print(f"B={b}: kernel {tk:.1f} us, numpy {tn:.1f} us, max diff {diff:.1e}", flush=True)

    prov = provenance()
    command, commit = stamp_lines("stmp_kernel.py", argv, prov)
    lines = [
        "# STMP forward: compiled kernel against the NumPy pass",
        "",
        command,
        f"{commit}, numpy {prov['versions']['numpy']}, {prov['kernels']}, one thread",
        f"- time per call: minimum over {args.repeats} repeats of the mean over {args.calls} calls; shipped MOT17 "
        "weights; difference in box heights (the network's unit; x 100 px box = pixels / 100)",
        f"- `STMP.predict_normalised` takes the kernel up to `KERNEL_MAX_BATCH` = {S.KERNEL_MAX_BATCH} tracks",
        "",
        "| batch | kernel µs | NumPy µs | kernel / NumPy | max difference (box heights) |",
        "|---:|---:|---:|---:|---:|",
    ]
    lines += [f"| {b} | {tk:.1f} | {tn:.1f} | {tk / tn:.2f} | {d:.1e} |" for b, tk, tn, d in rows]
    lines.append("")
    text = "\n".join(lines)
    emit(text, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
