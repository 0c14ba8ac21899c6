"""What kind of identity switches a host makes on training data: a diagnostic, not a choice.

Every identity switch TrackEval's CLEAR metric counts (``evaluation.idsw.switch_events``: at frame ``f`` a GT
object is matched to track ``new`` after it was last matched to track ``old`` at frame ``f - gap``) is put in one
of three kinds:

* **new id after a gap** (``gap >= 2``, ``new`` first matched at ``f`` or in the two frames before): the object was
  missed for ``gap - 1`` frames and its old track was not re-found; a fresh track took it. By gap length.
* **new id without a gap** (``gap == 1``, ``new`` fresh): the object was matched in the previous frame, and a fresh
  track took it over (the old track was given another detection, or was lost in this frame).
* **taken by an older track** (``new`` was matched before ``f - 2``): an identity transfer between two tracks that
  both existed, e.g. at a crossing. ``old`` on another object: ``old`` was matched to another GT object within 2
  frames of ``f`` (a swap).

    python benchmarks/switch_kinds.py --tracker bytetrack --out benchmarks/results/tune_plus16/switch_kinds.md
    python benchmarks/switch_kinds.py --tracker botsort --out benchmarks/results/tune_plus16/switch_kinds_botsort.md

Rows: the unpatched host and the shipped ``plus`` (on BoT-SORT with its camera-motion files, ``plus`` is the host's
own motion). Data: the MOT17 train half with the bundled YOLOX-X detections, and with ``--correlated`` also its
correlated stand-in (``--degrade-dets correlated``, seed 0).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from socialtrack_plugins.cmdline import check_out_dir  # noqa: E402
from socialtrack_plugins.config import SocialTrackConfig  # noqa: E402
from socialtrack_plugins.evaluation.ablation import provenance  # noqa: E402
from socialtrack_plugins.evaluation.tune_command import build_datasets  # noqa: E402

#: the gap lengths (frames since the object was last matched) of the "new id after a gap" kind
GAPS = ((2, 5), (6, 15), (16, 30), (31, 10**9))
KINDS = ("new id after a gap", "new id without a gap", "taken by an older track")


def classify(switches: dict) -> list[tuple[str, int, bool]]:
    """``(kind, gap, old_on_another)`` per switch event of one sequence (module docstring)."""
    matches = switches["matches"]
    frames = sorted(matches)
    first: dict[int, int] = {}
    last_of: dict[int, int] = {}  # gt -> last frame matched, filled as the frames go
    on: dict[int, dict[int, int]] = {}  # frame -> {tid: gt}
    for f in frames:
        on[f] = {tid: g for g, tid in matches[f].items()}
        for tid in matches[f].values():
            first.setdefault(tid, f)
    events = sorted(switches["events"])
    out = []
    ev = iter(events)
    nxt = next(ev, None)
    for f in frames:
        while nxt is not None and nxt[0] == f:
            _, g, old, new = nxt
            gap = f - last_of.get(g, f - 1)
            fresh = first.get(new, f) >= f - 2
            kind = KINDS[2] if not fresh else (KINDS[0] if gap >= 2 else KINDS[1])
            near = [on.get(k, {}).get(old) for k in range(f - 2, f + 3)]
            out.append((kind, gap, any(x is not None and x != g for x in near)))
            nxt = next(ev, None)
        for g in matches[f]:
            last_of[g] = f
    return out


def _args(seed: int, degrade) -> argparse.Namespace:
    return argparse.Namespace(sequences=None, sim_seed=seed, frames=None, data=None, dets=None, gmc=None,
                              simulate_dets=False, degrade_dets=degrade, sim_overrides=None)


def run(host: str, tracker: str, datasets: list, configs: dict, work: Path, workers: int) -> dict:
    """``{dataset: {row: (IDSW, Counter of (kind, gap bucket or ""), swaps)}}``."""
    from socialtrack_plugins.evaluation.hosts import Emulation, RowSpec
    from socialtrack_plugins.evaluation.runner import make_jobs, run_jobs

    res: dict = {}
    for ds in datasets:
        res[ds.name] = {}
        for name, cfg in configs.items():
            if cfg is None:
                row = RowSpec("baseline", "baseline", patched=False)
            else:
                cfg = cfg.replace(**dict(ds.overrides))
                row = RowSpec("trial", "trial", vackf=cfg.vackf, gmcs=cfg.gmcs, stmp=cfg.stmp, patched=True)
            out = Path(tempfile.mkdtemp(prefix=f"{ds.name}-", dir=work))
            jobs = make_jobs(host, ds.protocol, [row], ds.sequences, out, emulation=Emulation(),
                             config_for=lambda r, cfg=cfg: cfg)
            kinds: Counter = Counter()
            swaps = total = 0
            for r in run_jobs(jobs, workers=workers, progress=False):
                for kind, gap, other in classify(r.switches):
                    total += 1
                    bucket = next(f"{a}-{b}" if b < 10**9 else f">{a - 1}" for a, b in GAPS if a <= gap <= b) \
                        if kind == KINDS[0] else ""
                    kinds[(kind, bucket)] += 1
                    swaps += kind == KINDS[2] and other
            res[ds.name][name] = (total, kinds, swaps)
            print(f"{ds.name} {name}: IDSW {total}", flush=True)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tracker", choices=("bytetrack", "botsort"), default="bytetrack")
    ap.add_argument("--host", default="boxmot")
    ap.add_argument("--correlated", action="store_true", help="also the correlated stand-in (seed 0)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", required=True)
    ap.add_argument("--exist-ok", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    check_out_dir(out.parent, [out.name], exist_ok=args.exist_ok, task="switch-kinds")
    t0 = time.perf_counter()
    work = Path(tempfile.mkdtemp(prefix="switch-kinds-"))
    datasets = build_datasets(["mot17"], "train-half", args.tracker, _args(0, False), work)
    if args.correlated:
        import dataclasses

        (ds,) = build_datasets(["mot17"], "train-half", args.tracker, _args(0, "correlated"), work)
        datasets.append(dataclasses.replace(ds, name="mot17_correlated"))
    configs = {"unpatched": None, "plus": SocialTrackConfig.preset("plus")}
    res = run(args.host, args.tracker, datasets, configs, work, args.workers)
    meta = provenance(None)
    keys = [(KINDS[0], f"{a}-{b}" if b < 10**9 else f">{a - 1}") for a, b in GAPS] + [(KINDS[1], ""), (KINDS[2], "")]
    label = {k: (f"{k[0]}, {k[1]} frames" if k[1] else k[0]) for k in keys}
    lines = [f"# Kinds of identity switches ({args.host} "
             f"{'ByteTrack' if args.tracker == 'bytetrack' else 'BoT-SORT with its camera-motion files'}, "
             "training data only)", "",
             f"- command: python benchmarks/switch_kinds.py {' '.join(argv if argv is not None else sys.argv[1:])}",
             f"- commit: {meta['commit']}{' (+ uncommitted changes)' if meta.get('dirty') else ''}",
             f"- machine: {meta['machine']}",
             f"- split train-half, official MOT17 settings; runtime {time.perf_counter() - t0:.0f} s",
             "- kinds: the module docstring of benchmarks/switch_kinds.py", ""]
    for d, rows in res.items():
        names = list(rows)
        lines += [f"## {d}", "", "| kind | " + " | ".join(names) + " |", "|---" * (1 + len(names)) + "|"]
        lines.append("| IDSW (all) | " + " | ".join(str(rows[n][0]) for n in names) + " |")
        for k in keys:
            lines.append(f"| {label[k]} | " + " | ".join(str(rows[n][1][k]) for n in names) + " |")
        lines.append("| of those taken: old track on another object (a swap) | "
                     + " | ".join(str(rows[n][2]) for n in names) + " |")
        lines.append("")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines), encoding="utf-8")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
