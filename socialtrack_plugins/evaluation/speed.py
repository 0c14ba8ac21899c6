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
    """``{row_key: {"fps", "frames", "seconds", "per_sequence": {seq: fps}, "passes": [fps per pass]}}``.

    Every (row, sequence) run is repeated ``repeats`` times, rows interleaved within each sequence and pass; the
    fastest run of each (row, sequence) counts (the minimum is the estimate least disturbed by other load)."""
    proto = PROTOCOLS[tracker]
    jobs = {r.key: make_jobs(host, proto, [r], seqs, workdir or Path("."), emulation=emulation,
                             config_for=lambda rr: A.row_config(rr, config) if rr.patched else None) for r in rows}
    # warm-up (not timed): every row once over the first 30 frames of the first sequence, so lazy imports, first
    # allocations and the STMP weights load are not charged to whichever row happens to run first
    from .datasets import slice_sequence

    warm_seq = slice_sequence(seqs[0], min(30, seqs[0].length), (workdir or Path(".")) / "warmup")
    for r in rows:
        track_sequence(make_jobs(host, proto, [r], [warm_seq], workdir or Path("."), emulation=emulation,
                                 config_for=lambda rr: A.row_config(rr, config) if rr.patched else None)[0])
    times: dict[str, dict[str, list[float]]] = {r.key: {s.name: [] for s in seqs} for r in rows}
    calls: dict[str, dict[str, int]] = {r.key: {} for r in rows}
    for _ in range(max(1, repeats)):
        for i, s in enumerate(seqs):
            for r in rows:
                _, runner, _ = track_sequence(jobs[r.key][i])
                times[r.key][s.name].append(runner.elapsed)
                calls[r.key][s.name] = runner.calls
    out = {}
    for r in rows:
        n = sum(calls[r.key].values())
        best = sum(min(v) for v in times[r.key].values())
        passes = [sum(v[p] for v in times[r.key].values()) for p in range(max(1, repeats))]
        out[r.key] = {"fps": n / best if best > 0 else float("nan"), "frames": n, "seconds": best,
                      "per_sequence": {k: calls[r.key][k] / min(v) for k, v in times[r.key].items()},
                      "passes": [n / t if t > 0 else float("nan") for t in passes]}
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
    return _relative_paths(buf.getvalue())


def _relative_paths(text: str) -> str:
    """Profile text without machine paths: installed packages as ``site-packages/...``, ours relative to the repo."""
    import re

    text = re.sub(r"\S*?/site-packages/", "site-packages/", text)
    root = str(Path(__file__).resolve().parents[2]) + "/"
    return text.replace(root, "")


PRESET_ROWS = (("full", "full (paper)"), ("plus", "plus"))
"""The two presets of every speed table's summary: the paper's all-modules row and SocialTrack+."""


def preset_table(results: dict, trackers, host: str) -> list[str]:
    """Markdown lines: per tracker, the unpatched FPS and each preset's FPS and ratio over the whole val half and
    per sequence (presets as columns; a preset whose row was not measured is left out)."""
    out = []
    for t in trackers:
        res = results[t]
        presets = [(k, lab) for k, lab in PRESET_ROWS if k in res]
        if not presets:
            continue
        base = res["baseline"]
        seqs = list(base["per_sequence"])
        head = "| sequence | unpatched FPS | " + " | ".join(f"{lab} FPS | {lab} x" for _, lab in presets) + " |"
        L = [f"## Presets against the unpatched {A.TRACKER_LABELS[t]} ({host})", "", head,
             "|---|---:|" + "---:|---:|" * len(presets)]

        def line(name, b, vals):
            return f"| {name} | {b:.0f} | " + " | ".join(f"{v:.0f} | {v / b:.2f}" for v in vals) + " |"

        L.append(line("**all sequences**", base["fps"], [res[k]["fps"] for k, _ in presets]))
        for sq in seqs:
            L.append(line(sq.replace("-FRCNN", ""), base["per_sequence"][sq],
                          [res[k]["per_sequence"][sq] for k, _ in presets]))
        worst = [min(res[k]["per_sequence"][sq] / base["per_sequence"][sq] for sq in seqs) for k, _ in presets]
        L += ["", "Worst sequence: " + ", ".join(f"{lab} {w:.2f}" for (_, lab), w in zip(presets, worst))
              + " (issue 10's targets: >= 0.80 over the val half, >= 0.75 on every sequence).", ""]
        out += L
    return out


def run_speed(args) -> int:
    """``socialtrack speed``: arguments and output checked first, the temporary folder removed at the end."""
    import shutil
    import tempfile

    import torch

    from socialtrack_plugins.cmdline import UsageError, check_out_file, user_input

    from .cli_args import _csv, _load

    torch.set_num_threads(1)
    with user_input():
        trackers = _csv(args.trackers) or ["bytetrack", "botsort"]
        unknown = [t for t in trackers if t not in PROTOCOLS]
        if unknown:
            raise UsageError(f"unknown tracker(s) {unknown}; known: {list(PROTOCOLS)}")
        # default: the paper's rows and the plus preset (so every speed table has both presets)
        rows = A.select_rows(_csv(args.rows) or [*A.ROW_KEYS, "plus"])
        if args.profile:
            A.select_rows([args.profile])
        out = check_out_file(args.out, ".md", exist_ok=args.exist_ok) if args.out else None
    work = Path(tempfile.mkdtemp(prefix="socialtrack-speed-"))
    try:
        with user_input():
            seqs = _load(args, work)
        return _run_speed(args, trackers, rows, seqs, out, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _run_speed(args, trackers, rows, seqs, out: Path | None, work: Path) -> int:
    import sys

    from socialtrack_plugins.cmdline import fresh_run_dir

    t0 = time.perf_counter()
    if rows[0].key != "baseline":
        rows = [A.ROWS[0]] + [r for r in rows if r.key != "baseline"]
    emulation = Emulation(new_tracks=args.new_tracks, cmc=args.cmc, iou=args.iou, unconfirmed=args.unconfirmed)
    results = {}
    extra: dict[str, dict] = {}
    for t in trackers:
        results[t] = measure(args.host, t, rows, seqs, emulation=emulation, config=args.config,
                             repeats=args.repeats, workdir=work)
        if args.host == "boxmot" and t == "botsort" and emulation.cmc == "host":
            # reference: the same unpatched host with BoT-SORT's batched kron(I4, R) camera motion instead of
            # boxmot's per-track corner mapping (which dominates the unpatched BotSort's time)
            ref = measure(args.host, t, [A.ROWS[0]], seqs, emulation=Emulation(new_tracks=args.new_tracks,
                          cmc="official", iou=args.iou), config=args.config, repeats=args.repeats, workdir=work)
            extra[t] = ref["baseline"]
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
    if args.host == "official":
        from .hosts import official_modules

        host_line = (f"- host **official**: {official_modules()[2]}, patched with `adapters.official`; the official "
                     "protocol itself (no emulation options); MOT17 half-val, ")
    else:
        host_line = f"- host **{args.host}**, emulation {emulation.to_dict()}; MOT17 half-val, "
    L = ["# Tracker-only speed: every ablation row against the unpatched host", "",
         f"- command: `{meta.get('command') or 'socialtrack speed'}`",
         f"- commit {meta['commit']}{' (dirty tree)' if meta['dirty'] else ''}, {meta['date_utc']} UTC, "
         f"{meta['machine']}; " + ", ".join(f"{k} {v}" for k, v in meta["versions"].items() if v)
         + f"; {meta['kernels']} (socialtrack_plugins/kernels.py)",
         host_line +
         f"{sum(s.length for s in seqs)} frames over {len(seqs)} sequences; each (row, sequence) run "
         f"{args.repeats} time(s), rows interleaved, the fastest run of each counts; one process, one thread; only "
         "the tracker's `update` is timed",
         f"- runtime {meta['runtime_seconds']:.0f} s. The machine is shared: absolute FPS vary between runs, "
         "the ratios (same run, interleaved) are the figure to read.", ""]
    L += preset_table(results, trackers, args.host)
    for t in trackers:
        label = A.TRACKER_LABELS[t]
        base = results[t]["baseline"]["fps"]
        seq_names = list(results[t]["baseline"]["per_sequence"])
        L += [f"## {label}", "", "| row | tracker FPS | x unpatched | per pass (FPS) | "
              + " | ".join(s.replace("-FRCNN", "") + " x" for s in seq_names) + " |",
              "|---|---|---|---|" + "---|" * len(seq_names)]
        for r in rows:
            v = results[t][r.key]
            per = [v["per_sequence"][s] / results[t]["baseline"]["per_sequence"][s] for s in seq_names]
            L.append(f"| {r.label.format(host=label)} | {v['fps']:.0f} | {v['fps'] / base:.2f} | "
                     + ", ".join(f"{p:.0f}" for p in v["passes"]) + " | " + " | ".join(f"{x:.2f}" for x in per)
                     + " |")
        if t in extra:
            v = extra[t]
            L.append(f"| {label}, unpatched, with BoT-SORT's batched `kron(I4, R)` camera motion (`--cmc official`; "
                     f"reference, not a row of the ablation) | {v['fps']:.0f} | {v['fps'] / base:.2f} | "
                     + ", ".join(f"{p:.0f}" for p in v["passes"]) + " | "
                     + " | ".join(f"{v['per_sequence'][s] / results[t]['baseline']['per_sequence'][s]:.2f}"
                                  for s in seq_names) + " |")
        L.append("")
    if prof:
        L += ["## Profile", ""]
        for t, p in prof.items():
            L += [f"`{args.profile}` row on {A.TRACKER_LABELS[t]} (cProfile, sorted by own time):", "", "```",
                  p.strip(), "```", ""]
    if out is None:  # a fresh run folder, created only now (an interrupted run leaves none)
        out = fresh_run_dir(Path("runs") / "speed") / ("speed.md" if args.host == "boxmot" else f"speed_{args.host}.md")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(L) + "\n")
    print(f"wrote {out}")
    return 0
