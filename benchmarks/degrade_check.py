"""Does a degradation of the MOT17 train half predict the val half? The check of ``--degrade-dets correlated``
against ``--degrade-dets iid`` (docs/simulator.md) on the settings whose val-half effect is already known.

Five comparisons, boxmot, each a change of HOTA / IDF1 / IDSW between two configurations:

* ``botsort_decay``: BoT-SORT, ``lost_velocity_decay_with_cmc`` 0.89 (the second study's trial 3) against the
  shipped ``plus`` (which on BoT-SORT is the baseline to the digit);
* ``botsort_cmc640``: BoT-SORT, ``std_weight_velocity_with_cmc`` 1/640 (the eighth step) against ``plus``;
* ``bytetrack_velocity``: ByteTrack, ``plus`` (``std_weight_velocity`` 1/640, the ninth step) against
  ``plus_no_velocity_noise`` (1/160);
* ``bytetrack_plus_before``: ByteTrack, ``plus_no_velocity_noise`` against the baseline;
* ``bytetrack_plus``: ByteTrack, ``plus`` against the baseline.

The val-half change of each is read from the committed val tables of the looks that measured it
(``benchmarks/results/mot17_plus2.json``, ``mot17_plus8.json``, ``mot17_plus9.json``; their configurations for these
rows are today's, see ``CASES``); nothing here runs the val half. The train-half changes come from ``socialtrack
ablation`` runs on the clean train half and on each degradation and seed:

    for det in clean iid0 iid1 iid2 correlated0 correlated1 correlated2; do   # <model><seed>
      x=""; [ $det != clean ] && x="--degrade-dets ${det%?} --sim-seed ${det: -1}"
      socialtrack ablation --host boxmot --split train-half $x --rows baseline,plus,plus_no_velocity_noise \\
          --no-idsw-analysis --no-progress --name boxmot_${det}_rows --out RUNS
      for v in cmc640 decay089; do
        socialtrack ablation --host boxmot --split train-half $x --trackers botsort --rows plus \\
            --plus-config benchmarks/results/degrade_check/$v.yaml --no-idsw-analysis --no-progress \\
            --name boxmot_${det}_$v --out RUNS
      done; done
    python benchmarks/degrade_check.py --runs RUNS --out benchmarks/results/degrade_check/check.md

A detection set *predicts* a comparison when its mean HOTA change has the val half's sign and is at least 0.1 from
zero (the screens' standing threshold); a change within +-0.1 predicts nothing.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from _report import add_out_options, check_out, emit, stamp_lines

METRICS = ("HOTA", "IDF1", "IDSW")
DETECTIONS = {"clean": ["clean"], "iid": ["iid0", "iid1", "iid2"], "correlated": ["correlated0", "correlated1",
                                                                                   "correlated2"]}
#: name -> (tracker, (train run, row) of the configuration, (train run, row) of its reference,
#:          (val table, row), (val table, reference row), what)
CASES = {
    "botsort_decay": ("botsort", ("decay089", "plus"), ("rows", "plus"), ("mot17_plus2", "plus"),
                      ("mot17_plus2", "baseline"), "BoT-SORT: decay 0.89 on camera-motion hosts"),
    "botsort_cmc640": ("botsort", ("cmc640", "plus"), ("rows", "plus"), ("mot17_plus8", "plus"),
                       ("mot17_plus8", "plus_no_cmc_noise"), "BoT-SORT: velocity noise 1/640 with camera motion"),
    "bytetrack_velocity": ("bytetrack", ("rows", "plus"), ("rows", "plus_no_velocity_noise"), ("mot17_plus9", "plus"),
                           ("mot17_plus9", "plus_no_velocity_noise"), "ByteTrack: velocity noise 1/640 (no camera motion)"),
    "bytetrack_plus_before": ("bytetrack", ("rows", "plus_no_velocity_noise"), ("rows", "baseline"),
                              ("mot17_plus9", "plus_no_velocity_noise"), ("mot17_plus9", "baseline"),
                              "ByteTrack: plus before the ninth step against the baseline"),
    "bytetrack_plus": ("bytetrack", ("rows", "plus"), ("rows", "baseline"), ("mot17_plus9", "plus"),
                       ("mot17_plus9", "baseline"), "ByteTrack: plus against the baseline"),
}
RESULTS = Path(__file__).resolve().parent / "results"


def row_metrics(table: dict, tracker: str, key: str) -> dict[str, float]:
    """``METRICS`` of row ``key`` of ``tracker`` in an ablation run table."""
    (row,) = [r for r in table["trackers"][tracker] if r["row"]["key"] == key]
    return {k: float(row["summary"][k]) for k in METRICS}


def read_run(path: Path, det: str) -> dict:
    """The ablation run table at ``path``, checked to be a train-half run on detections ``det`` (clean, iid0,
    correlated1, ...: the ``--degrade-dets`` model, then the seed)."""
    if not path.is_file():
        raise SystemExit(f"missing run table {path} (see the module docstring for the commands)")
    table = json.loads(path.read_text(encoding="utf-8"))
    meta = table["meta"]
    words = meta["command"].split()
    model = words[words.index("--degrade-dets") + 1] if "--degrade-dets" in words else "clean"
    if meta.get("split") != "train-half" or model != det.rstrip("0123456789"):
        raise SystemExit(f"{path}: not a train-half run on {det} detections")
    return table


def _diff(a: dict, b: dict) -> dict[str, float]:
    return {k: a[k] - b[k] for k in METRICS}


def load_runs(runs: Path) -> tuple[dict, set[str]]:
    """``res[det][run]`` = the run table of detections ``det`` (clean, iid0, ...), run ``rows`` / ``cmc640`` /
    ``decay089``; and the commits the tables were made at."""
    res, commits = {}, set()
    for dets in DETECTIONS.values():
        for det in dets:
            for run in ("rows", "cmc640", "decay089"):
                table = read_run(runs / f"boxmot_{det}_{run}.json", det)
                meta = table["meta"]
                commits.add(meta["commit"] + (" (uncommitted changes)" if meta.get("dirty") else ""))
                res.setdefault(det, {})[run] = table
    return res, commits


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", required=True, help="folder with the ablation tables (boxmot_<det>_<run>.json)")
    ap.add_argument("--val", default=str(RESULTS), help="folder of the committed val tables (default: "
                                                         "benchmarks/results)")
    add_out_options(ap)
    args = ap.parse_args(argv)
    check_out(ap, args)
    res, commits = load_runs(Path(args.runs))
    val_tables = {name: json.loads((Path(args.val) / f"{name}.json").read_text(encoding="utf-8"))
                  for name in {c[3][0] for c in CASES.values()}}

    from socialtrack_plugins.evaluation.ablation import provenance

    prov = provenance()
    command, commit = stamp_lines("degrade_check.py", argv, prov)
    lines = ["# Which train-half detections predict the val half (boxmot, known val effects)", "", command, commit,
             f"- the runs' commits: {', '.join(sorted(commits))}",
             "- each cell: the change of HOTA / IDF1 / IDSW of the configuration against its reference; degraded "
             "detections: mean over seeds 0-2 (HOTA range over the seeds in brackets); val: the committed val "
             "tables named", ""]
    head = ["val half"] + [f"train, {d}" for d in DETECTIONS]
    lines += ["| comparison | " + " | ".join(head) + " |", "|---" * (1 + len(head)) + "|"]
    hits = {d: 0 for d in DETECTIONS}
    for name, (tracker, cfg, ref, vcfg, vref, what) in CASES.items():
        v = _diff(row_metrics(val_tables[vcfg[0]], tracker, vcfg[1]), row_metrics(val_tables[vref[0]], tracker, vref[1]))
        cells = [f"{v['HOTA']:+.2f} / {v['IDF1']:+.2f} / {v['IDSW']:+.0f} ({vcfg[0]})"]
        for d, dets in DETECTIONS.items():
            ds = [_diff(row_metrics(res[x][cfg[0]], tracker, cfg[1]), row_metrics(res[x][ref[0]], tracker, ref[1])) for x in dets]
            m = {k: sum(x[k] for x in ds) / len(ds) for k in METRICS}
            ok = abs(m["HOTA"]) >= 0.1 and (m["HOTA"] > 0) == (v["HOTA"] > 0)
            hits[d] += ok
            spread = (f" [{min(x['HOTA'] for x in ds):+.2f}, {max(x['HOTA'] for x in ds):+.2f}]"
                      if len(ds) > 1 else "")
            cells.append(f"{'**' if ok else ''}{m['HOTA']:+.2f}{'**' if ok else ''} / {m['IDF1']:+.2f} / "
                         f"{m['IDSW']:+.1f}{spread}")
        lines.append(f"| {what} | " + " | ".join(cells) + " |")
    lines += ["", "Bold: the sign of the val half's HOTA change, at least 0.1 from zero. Predicted comparisons: "
              + ", ".join(f"{d} {hits[d]} of {len(CASES)}" for d in DETECTIONS) + ".", ""]
    emit("\n".join(lines), args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
