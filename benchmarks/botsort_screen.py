"""The tenth SocialTrack+ step's screen (docs/plus.md): options that act on a host compensating camera motion, on
boxmot BoT-SORT (BoT-SORT's MOT17 camera-motion files), scored on the MOT17 train half, clean and made worse by
``--degrade-dets correlated`` (seeds 0-2), the stand-in that ``benchmarks/degrade_check.py`` found to predict the
val half's sign where the iid one did not (training data only).

Each variant is the shipped ``plus`` preset with one change (``benchmarks/results/tune_plus10/<variant>.yaml``); the
preset's own runs are the ``rows`` runs of ``benchmarks/degrade_check.py`` (BoT-SORT's ``plus`` row):

    for det in clean correlated0 correlated1 correlated2; do
      x=""; [ $det != clean ] && x="--degrade-dets correlated --sim-seed ${det: -1}"
      for v in accel maha10 maha25 reupdate decay095 sv320 sv80; do
        socialtrack ablation --host boxmot --split train-half $x --trackers botsort --rows plus \\
            --plus-config benchmarks/results/tune_plus10/$v.yaml --no-idsw-analysis --no-progress \\
            --name boxmot_${det}_$v --out RUNS
      done; done
    # the chosen variant on the other BoT-SORT hosts (official: the in-repo stand-in), against their plus:
    for host in ultralytics official trackers; do for det in clean correlated0 correlated1 correlated2; do
      x=""; [ $det != clean ] && x="--degrade-dets correlated --sim-seed ${det: -1}"
      socialtrack ablation --host $host --split train-half $x --trackers botsort --rows plus --no-idsw-analysis \\
          --no-progress --name ${host}_${det}_preset --out HOSTRUNS
      socialtrack ablation --host $host --split train-half $x --trackers botsort --rows plus \\
          --plus-config benchmarks/results/tune_plus10/sv320.yaml --no-idsw-analysis --no-progress \\
          --name ${host}_${det}_sv320 --out HOSTRUNS
    done; done
    python benchmarks/botsort_screen.py --runs RUNS --preset-runs benchmarks/results/degrade_check/runs \\
        [--host-runs HOSTRUNS] --out benchmarks/results/tune_plus10/screen.md

The choice rule, the screens' standing one over two cells (clean; correlated, the mean over the seeds): a variant
replaces the preset only when its HOTA is at least the preset's in both cells and higher by more than 0.1 in one;
among those that pass, the largest mean HOTA change. None passing keeps the preset. ``--host-runs``: the same
rule for the chosen variant on each other host (a host where it fails keeps the preset).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from _report import add_out_options, check_out, emit, stamp_lines
from degrade_check import METRICS, read_run, row_metrics

VARIANTS = {"accel": "vackf_accel_with_cmc true", "maha10": "Mahalanobis bonus 0.1 with camera motion",
            "maha25": "Mahalanobis bonus 0.25 with camera motion", "reupdate": "reupdate (OC-SORT's ORU)",
            "decay095": "lost_velocity_decay_with_cmc 0.95", "sv320": "std_weight_velocity_with_cmc 1/320",
            "sv80": "std_weight_velocity_with_cmc 1/80"}
CELLS = {"clean": ["clean"], "correlated": ["correlated0", "correlated1", "correlated2"]}


def _plus_row(path: Path, det: str) -> dict[str, float]:
    """BoT-SORT's ``plus`` row of the train-half run table at ``path`` on detections ``det``."""
    return row_metrics(read_run(path, det), "botsort", "plus")


def cell_means(runs: Path, preset_runs: Path) -> dict[str, dict[str, dict[str, float]]]:
    """``res[variant][cell]`` = the mean HOTA / IDF1 / IDSW over the cell's detections (variant ``preset`` too)."""
    res: dict = {}
    for v in ("preset", *VARIANTS):
        for cell, dets in CELLS.items():
            rows = [_plus_row(preset_runs / f"boxmot_{d}_rows.json" if v == "preset" else runs / f"boxmot_{d}_{v}.json",
                              d) for d in dets]
            res.setdefault(v, {})[cell] = {k: sum(r[k] for r in rows) / len(rows) for k in METRICS}
    return res


HOSTS = ("ultralytics", "official", "trackers")


def host_cells(host_runs: Path, variant: str) -> dict[str, dict[str, dict[str, dict[str, float]]]]:
    """``res[host][preset | variant][cell]`` from the host checks' tables ``<host>_<det>_<preset|variant>.json``."""
    out: dict = {}
    for host in HOSTS:
        for v in ("preset", variant):
            for cell, dets in CELLS.items():
                rows = [_plus_row(host_runs / f"{host}_{d}_{v}.json", d) for d in dets]
                out.setdefault(host, {}).setdefault(v, {})[cell] = {k: sum(r[k] for r in rows) / len(rows)
                                                                     for k in METRICS}
    return out


def passes(res: dict, variant: str) -> bool:
    """The rule's test of one variant against ``res["preset"]``."""
    d = [res[variant][c]["HOTA"] - res["preset"][c]["HOTA"] for c in CELLS]
    return min(d) >= 0 and max(d) > 0.1


def choose(res: dict) -> str:
    """The module docstring's rule: the chosen variant, or ``preset``."""
    passed = [(sum(res[v][c]["HOTA"] - res["preset"][c]["HOTA"] for c in CELLS) / len(CELLS), v)
              for v in VARIANTS if passes(res, v)]
    return max(passed)[1] if passed else "preset"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", required=True, help="folder with the variants' tables (boxmot_<det>_<variant>.json)")
    ap.add_argument("--preset-runs", required=True, help="folder with degrade_check.py's runs (the preset's rows)")
    ap.add_argument("--host-runs", default=None, help="folder with the chosen variant's checks on the other hosts")
    add_out_options(ap)
    args = ap.parse_args(argv)
    check_out(ap, args)
    res = cell_means(Path(args.runs), Path(args.preset_runs))
    chosen = choose(res)

    from socialtrack_plugins.evaluation.ablation import provenance

    prov = provenance()
    command, commit = stamp_lines("botsort_screen.py", argv, prov)
    lines = ["# Tenth-step screen: camera-motion options on boxmot BoT-SORT (SocialTrack+, training data only)", "",
             command, commit, "- cells: HOTA / IDF1 / IDSW of BoT-SORT `plus` on the MOT17 train half; correlated: "
             "the mean over `--degrade-dets correlated` seeds 0-2; d = change against the preset (each run table's "
             "stamp names its commit)", "",
             "| variant | clean | correlated | mean dHOTA |", "|---|---|---|---|"]
    for v in ("preset", *VARIANTS):
        cells, dh = [], []
        for c in CELLS:
            m, p = res[v][c], res["preset"][c]
            dh.append(m["HOTA"] - p["HOTA"])
            txt = f"{m['HOTA']:.2f} / {m['IDF1']:.2f} / {m['IDSW']:.1f}"
            if v != "preset":
                txt += f" (d {m['HOTA'] - p['HOTA']:+.2f} / {m['IDF1'] - p['IDF1']:+.2f} / {m['IDSW'] - p['IDSW']:+.1f})"
            cells.append(txt)
        label = "the shipped plus (= the baseline on BoT-SORT)" if v == "preset" else VARIANTS[v]
        if v == chosen:
            label = f"**{label}**"
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {sum(dh) / len(dh):+.2f} |")
    lines += ["", f"Choice rule (module docstring): **{'the preset' if chosen == 'preset' else VARIANTS[chosen]}**.",
              ""]
    if chosen != "preset":
        seeds = [_plus_row(Path(args.runs) / f"boxmot_{d}_{chosen}.json", d)["HOTA"]
                 - _plus_row(Path(args.preset_runs) / f"boxmot_{d}_rows.json", d)["HOTA"] for d in CELLS["correlated"]]
        lines += [f"Its correlated cell per seed (dHOTA): {', '.join(f'{x:+.2f}' for x in seeds)}.", ""]
    if args.host_runs and chosen != "preset":
        hres = host_cells(Path(args.host_runs), chosen)
        lines += [f"## {VARIANTS[chosen]} on the other BoT-SORT hosts", "",
                  "| host | clean | correlated | correlated, per seed (dHOTA) | rule |", "|---|---|---|---|---|"]
        for host in HOSTS:
            cells = []
            for c in CELLS:
                m, p = hres[host][chosen][c], hres[host]["preset"][c]
                cells.append(f"{m['HOTA']:.2f} / {m['IDF1']:.2f} / {m['IDSW']:.1f} (d {m['HOTA'] - p['HOTA']:+.2f} / "
                             f"{m['IDF1'] - p['IDF1']:+.2f} / {m['IDSW'] - p['IDSW']:+.1f})")
            seeds = [_plus_row(Path(args.host_runs) / f"{host}_{d}_{chosen}.json", d)["HOTA"]
                     - _plus_row(Path(args.host_runs) / f"{host}_{d}_preset.json", d)["HOTA"]
                     for d in CELLS["correlated"]]
            lines.append(f"| {host} | " + " | ".join(cells) + " | " + ", ".join(f"{x:+.2f}" for x in seeds)
                         + f" | {'passes' if passes(hres[host], chosen) else 'fails'} |")
        lines.append("")
    emit("\n".join(lines), args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
