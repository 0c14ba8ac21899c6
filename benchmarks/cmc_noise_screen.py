"""The eighth SocialTrack+ step's screen (docs/plus.md): ``std_weight_velocity_with_cmc``, the velocity process
noise of hosts that compensate camera motion, on the MOT17 train half (training data only).

The runs are ``socialtrack ablation`` tables, one per (host, detections, weight), each on the bundled train-half
detections (``clean``) and on the same detections made worse by ``--degrade-dets`` (``degraded``, the stand-in for
unseen data): ``--rows plus_cmc`` on boxmot and ultralytics (ByteTrack given the sequence's GMC warps, BoT-SORT with
its own camera-motion compensation), ``--trackers botsort --rows plus`` on the official layout (the in-repo stand-in)
and roboflow trackers. The shipped preset (``preset``, the hosts' 1/160) and each weight ``svN`` (1/N) come from
``benchmarks/results/tune_plus8/sv_N.yaml``:

    for host in boxmot ultralytics; do for d in clean degraded; do
      x=""; [ $d = degraded ] && x=--degrade-dets
      socialtrack ablation --host $host --split train-half $x --rows plus_cmc --no-idsw-analysis --no-progress \
          --name ${host}_${d}_preset --out RUNS
      for n in 240 320 480 640 960; do
        socialtrack ablation --host $host --split train-half $x --rows plus_cmc \
            --plus-config benchmarks/results/tune_plus8/sv_$n.yaml --no-idsw-analysis --no-progress \
            --name ${host}_${d}_sv$n --out RUNS
      done; done; done
    # the same loop for host in official trackers with --trackers botsort --rows plus
    python benchmarks/cmc_noise_screen.py --runs RUNS [RUNS2 ...] --out benchmarks/results/tune_plus8/screen_cmc.md

The choice rule, per tracker family (BoT-SORT: its own compensation, the xywh filter; ByteTrack given camera
motion: the xyah filter): a weight replaces the preset's only when its HOTA is at least the preset's in every cell
(host, detections) of that family and higher by more than 0.1 in one, the screens' standing rule; among the weights
that pass, the largest mean HOTA change over the family's cells; ties: the weight nearer the hosts' 1/160. The
preset then takes the chosen weight for ``std_weight_velocity_with_cmc`` on that family's hosts (if both families
choose a weight and the weights differ, the family with the larger mean change; the other keeps 1/160); the host
list it names, ``std_weight_velocity_with_cmc_hosts``, went with that option (docs/findings.md); the report
still names it, as the committed table does. docs/plus.md says in which order the rule and the cells were read:
a first rule over all the cells of boxmot and ultralytics together kept the preset, the families disagreeing.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from _report import add_out_options, check_out, emit, stamp_lines

#: host -> (trackers, the row of its tables)
HOSTS = {"boxmot": (("bytetrack", "botsort"), "plus_cmc"), "ultralytics": (("bytetrack", "botsort"), "plus_cmc"),
         "official": (("botsort",), "plus"), "trackers": (("botsort",), "plus")}
DETECTIONS = ("clean", "degraded")
#: the host names (``<adapter>.<class>``) of each tracker family
HOST_NAMES = {"botsort": {"boxmot": "boxmot.BotSort", "ultralytics": "ultralytics.BOTSORT",
                          "official": "official.BoTSORT", "trackers": "trackers.BoTSORTTracker"},
              "bytetrack": {"boxmot": "boxmot.ByteTrack", "ultralytics": "ultralytics.BYTETracker"}}
WEIGHTS = (240, 320, 480, 640, 960)  # 1/N; the preset's is the hosts' 1/160
METRICS = ("HOTA", "IDF1", "IDSW")


def load(runs: list[Path]) -> tuple[dict[tuple[str, str, str], dict[str, dict[str, float]]], set[str]]:
    """``res[(host, detections, tracker)][variant] = {HOTA, IDF1, IDSW}`` (variant ``preset`` or ``svN``) and the
    commits (with a dirty mark) the tables were made at."""
    res: dict = {}
    commits: set[str] = set()
    for host, (trackers, key) in HOSTS.items():
        for det in DETECTIONS:
            for variant in ("preset", *(f"sv{n}" for n in WEIGHTS)):
                name = f"{host}_{det}_{variant}.json"
                found = [r / name for r in runs if (r / name).is_file()]
                if len(found) > 1:
                    raise SystemExit(f"{name} is in more than one --runs folder")
                if not found:
                    raise SystemExit(f"missing run table {runs[0] / name} (see the module docstring for the commands)")
                path = found[0]
                table = json.loads(path.read_text(encoding="utf-8"))
                meta = table["meta"]
                if meta.get("split") != "train-half":
                    raise SystemExit(f"{path}: not a train-half run")
                if (det == "degraded") != ("--degrade-dets" in meta["command"].split()):
                    raise SystemExit(f"{path}: its detections are not {det}")
                commits.add(meta["commit"] + (" (uncommitted changes)" if meta.get("dirty") else ""))
                for tracker in trackers:
                    (row,) = [r for r in table["trackers"][tracker] if r["row"]["key"] == key]
                    res.setdefault((host, det, tracker), {})[variant] = {k: float(row["summary"][k]) for k in METRICS}
    return res, commits


def choose(res: dict, cells: list) -> tuple[str, float]:
    """The module docstring's rule over ``cells`` of ``res``; returns (``preset`` or ``svN``, its mean HOTA change)."""
    passed = []
    for n in WEIGHTS:
        d = [res[c][f"sv{n}"]["HOTA"] - res[c]["preset"]["HOTA"] for c in cells]
        if min(d) >= 0 and max(d) > 0.1:
            passed.append((sum(d) / len(d), -abs(n - 160), n))
    return (f"sv{max(passed)[2]}", max(passed)[0]) if passed else ("preset", 0.0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", required=True, nargs="+",
                    help="folder(s) with the ablation tables (<host>_<detections>_<variant>.json)")
    add_out_options(ap)
    args = ap.parse_args(argv)
    check_out(ap, args)
    res, commits = load([Path(r) for r in args.runs])
    label = {"preset": "1/160 (the shipped preset, the hosts' own)", **{f"sv{n}": f"1/{n}" for n in WEIGHTS}}
    family = {t: [c for c in res if c[2] == t] for t in HOST_NAMES}
    choice = {t: choose(res, cells) for t, cells in family.items()}
    picked = [t for t in sorted(choice, key=lambda t: -choice[t][1]) if choice[t][0] != "preset"]
    weight = choice[picked[0]][0] if picked else "preset"
    hosts = [HOST_NAMES[t][h] for t in picked if choice[t][0] == weight for h in HOSTS if h in HOST_NAMES[t]]
    from socialtrack_plugins.evaluation.ablation import provenance

    prov = provenance()
    command, commit = stamp_lines("cmc_noise_screen.py", argv, prov)
    lines = ["# Eighth-step screen: velocity process noise with camera motion (SocialTrack+, training data only)", "",
             command, commit, f"- the runs' commits: {', '.join(sorted(commits))}"]
    lines += ["- runs: `socialtrack ablation --split train-half --rows plus_cmc` per host, detections and weight "
              "(module docstring); each table's own stamp names its commit",
              "- cells: HOTA / IDF1 / IDSW of `plus` with camera motion (ByteTrack: the GMC warps; BoT-SORT: its own "
              "compensation); d = change against the preset", ""]
    for t, cells in family.items():
        title = ("ByteTrack given camera motion (xyah filter)" if t == "bytetrack"
                 else "BoT-SORT with its own compensation (xywh filter)")
        lines += [f"## {title}", ""]
        head = [f"{h}, {d}" for (h, d, _) in cells]
        lines += ["| std_weight_velocity_with_cmc | " + " | ".join(head) + " | mean dHOTA | min dHOTA |",
                  "|---" * (3 + len(cells)) + "|"]
        for v in ("preset", *(f"sv{n}" for n in WEIGHTS)):
            out, dh = [], []
            for c in cells:
                m, p = res[c][v], res[c]["preset"]
                dh.append(m["HOTA"] - p["HOTA"])
                txt = f"{m['HOTA']:.2f} / {m['IDF1']:.2f} / {m['IDSW']:.0f}"
                if v != "preset":
                    txt += (f" (d {m['HOTA'] - p['HOTA']:+.2f} / {m['IDF1'] - p['IDF1']:+.2f} / "
                            f"{m['IDSW'] - p['IDSW']:+.0f})")
                out.append(txt)
            name = f"**{label[v]}**" if v == choice[t][0] else label[v]
            lines.append(f"| {name} | " + " | ".join(out) + f" | {sum(dh) / len(dh):+.2f} | {min(dh):+.2f} |")
        lines += ["", f"Choice rule for this family (module docstring): **{label[choice[t][0]]}**.", ""]
    value = "0 (= std_weight_velocity)" if weight == "preset" else f"1/{weight[2:]}"
    lines += [f"The preset: `std_weight_velocity_with_cmc` {value}, `std_weight_velocity_with_cmc_hosts` "
              f"\"{','.join(hosts)}\"."]
    emit("\n".join(lines) + "\n", args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
