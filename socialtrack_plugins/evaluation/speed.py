"""``socialtrack speed``: tracker-only FPS of every ablation row against the unpatched host, in one process.

Only the host's ``update`` calls are timed (detections are already in memory; no file writing, no evaluation).
Rows are interleaved per sequence (baseline, then each patched row, on the same sequence, before the next
sequence) so that load from other processes on a shared machine affects them alike; with ``--repeats`` the best
pass per row is kept. One thread (``torch.set_num_threads(1)``), one process.
"""
from __future__ import annotations

import cProfile
import io
import pstats
import time
from pathlib import Path

from . import ablation as A
from .hosts import Emulation
from .protocols import PROTOCOLS
from .runner import make_jobs, track_sequence


def measure(host: str, tracker: str, rows, seqs, *, emulation: Emulation, config=None, repeats: int = 1,
            workdir: Path | None = None) -> dict[str, dict]:
    """``{row_key: {"fps", "frames", "seconds", "passes": [fps per pass]}}``."""
    proto = PROTOCOLS[tracker]
    jobs = {r.key: make_jobs(host, proto, [r], seqs, workdir or Path("."), emulation=emulation,
                             config_for=lambda rr: A.row_config(rr, config) if rr.patched else None) for r in rows}
    passes: dict[str, list[tuple[int, float]]] = {r.key: [] for r in rows}
    for _ in range(max(1, repeats)):
        acc = {r.key: [0, 0.0] for r in rows}
        for i in range(len(seqs)):
            for r in rows:
                _, runner, _ = track_sequence(jobs[r.key][i])
                acc[r.key][0] += runner.calls
                acc[r.key][1] += runner.elapsed
        for k, (n, s) in acc.items():
            passes[k].append((n, s))
    out = {}
    for k, ps in passes.items():
        best = max(ps, key=lambda p: p[0] / p[1] if p[1] > 0 else 0.0)
        out[k] = {"fps": best[0] / best[1] if best[1] > 0 else float("nan"), "frames": best[0], "seconds": best[1],
                  "passes": [n / s if s > 0 else float("nan") for n, s in ps]}
    return out


def profile_row(host: str, tracker: str, row, seqs, *, emulation: Emulation, config=None, top: int = 25) -> str:
    proto = PROTOCOLS[tracker]
    jobs = make_jobs(host, proto, [row], seqs, Path("."), emulation=emulation,
                     config_for=lambda rr: A.row_config(rr, config) if rr.patched else None)
    pr = cProfile.Profile()
    for j in jobs:
        pr.enable()
        track_sequence(j)
        pr.disable()
    buf = io.StringIO()
    st = pstats.Stats(pr, stream=buf)
    st.sort_stats("tottime").print_stats(top)
    return buf.getvalue()


def run_speed(args) -> int:
    import sys

    import torch

    from .commands import RESULTS, _csv, _load

    torch.set_num_threads(1)
    t0 = time.perf_counter()
    trackers = _csv(args.trackers) or ["bytetrack", "botsort"]
    rows = A.select_rows(_csv(args.rows))
    if rows[0].key != "baseline":
        rows = [A.ROWS[0]] + [r for r in rows if r.key != "baseline"]
    emulation = Emulation(new_tracks=args.new_tracks, cmc=args.cmc, iou=args.iou)
    import tempfile

    work = Path(tempfile.mkdtemp(prefix="socialtrack-speed-"))
    seqs = _load(args, work)
    results = {}
    for t in trackers:
        results[t] = measure(args.host, t, rows, seqs, emulation=emulation, config=args.config,
                             repeats=args.repeats, workdir=work)
        base = results[t]["baseline"]["fps"]
        for r in rows:
            v = results[t][r.key]
            print(f"{t:10s} {r.key:12s} {v['fps']:8.1f} FPS  x{v['fps'] / base:5.2f}", flush=True)
    prof = None
    if args.profile:
        row = A.select_rows([args.profile])[0]
        prof = {t: profile_row(args.host, t, row, seqs, emulation=emulation, config=args.config) for t in trackers}
        for t, p in prof.items():
            print(f"--- profile {t} {row.key}\n{p}")
    argv = sys.argv[1:] if sys.argv and sys.argv[0].endswith("socialtrack") else None
    meta = A.provenance(argv)
    meta["runtime_seconds"] = time.perf_counter() - t0
    out = Path(args.out) if args.out else RESULTS / ("speed.md" if args.host == "boxmot" else f"speed_{args.host}.md")
    L = ["# Tracker-only speed: every ablation row against the unpatched host", "",
         f"- command: `{meta.get('command') or 'socialtrack speed'}`",
         f"- commit {meta['commit']}{' (dirty tree)' if meta['dirty'] else ''}, {meta['date_utc']} UTC, "
         f"{meta['machine']}; " + ", ".join(f"{k} {v}" for k, v in meta["versions"].items() if v),
         f"- host **{args.host}**, emulation {emulation.to_dict()}; MOT17 half-val, "
         f"{sum(s.length for s in seqs)} frames over {len(seqs)} sequences, best of {args.repeats} pass(es); "
         f"one process, one thread; only the tracker's `update` is timed; rows interleaved per sequence",
         f"- runtime {meta['runtime_seconds']:.0f} s. The machine is shared: absolute FPS vary between runs, "
         "the ratios (same run, interleaved) are the figure to read.", ""]
    for t in trackers:
        label = A.TRACKER_LABELS[t]
        base = results[t]["baseline"]["fps"]
        L += [f"## {label}", "", "| row | tracker FPS | x unpatched | passes (FPS) |", "|---|---|---|---|"]
        for r in rows:
            v = results[t][r.key]
            L.append(f"| {r.label.format(host=label)} | {v['fps']:.0f} | {v['fps'] / base:.2f} | "
                     + ", ".join(f"{p:.0f}" for p in v["passes"]) + " |")
        L.append("")
    if prof:
        L += ["## Profile", ""]
        for t, p in prof.items():
            L += [f"`{args.profile}` row on {A.TRACKER_LABELS[t]} (cProfile, sorted by own time):", "", "```",
                  p.strip(), "```", ""]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(L) + "\n")
    print(f"wrote {out}")
    return 0
