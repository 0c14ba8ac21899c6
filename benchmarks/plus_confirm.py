"""Re-score chosen trials of a ``socialtrack tune`` study on fresh simulated detections (other simulator seeds) of
the training datasets, against the unpatched host under the same detections, so that a candidate is chosen on more
than one draw of the simulator (a study's best trial is also its luckiest).

    python benchmarks/plus_confirm.py --storage journal:runs/tune/plus2_bt.journal --study plus2-bytetrack \
        --trials 21,31,33 --seeds 1,2 --dataset uavdt --dataset dancetrack --out benchmarks/results/tune_plus2/confirm.md

Training data only: the datasets are read with ``--split train-half`` (MOT17 train half, UAVDT train split,
DanceTrack train subset). The study's own seed is taken from the study (its stored per-trial metrics), the others
are run here. The table gives, per trial, each dataset's change in HOTA / IDF1 / IDSW against the unpatched host,
per seed and averaged over all seeds, and the worst dataset's mean HOTA change (the study's ``worst`` aggregate).

The choice rule (``--chosen-yaml``): per trial, the worst HOTA change over every dataset of the study, where a
re-scored dataset counts with its mean over the seeds and the others with the study's own record (with
``--degrade-dets``: the study's record on the real MOT17 detections and the mean over the degraded ones). The trial
with the highest such value is chosen (ties: the lower trial number) and its configuration written as YAML.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from socialtrack_plugins.cmdline import check_out_dir  # noqa: E402
from socialtrack_plugins.config import SocialTrackConfig  # noqa: E402
from socialtrack_plugins.evaluation import tune as T  # noqa: E402
from socialtrack_plugins.evaluation.ablation import provenance  # noqa: E402
from socialtrack_plugins.evaluation.tune_command import build_datasets  # noqa: E402

METRICS = ("HOTA", "IDF1", "IDSW")


def _data_args(seed: int, degrade: bool) -> argparse.Namespace:
    return argparse.Namespace(sequences=None, sim_seed=seed, frames=None, data=None, dets=None, gmc=None,
                              simulate_dets=False, degrade_dets=degrade)


def _delta(m: dict, b: dict) -> dict:
    return {k: float(m[k]) - float(b[k]) for k in METRICS}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--storage", required=True, help="the study's storage (journal:PATH or an SQLAlchemy URL)")
    ap.add_argument("--study", required=True)
    ap.add_argument("--trials", required=True, help="comma list of trial numbers")
    ap.add_argument("--seeds", default="1,2", help="simulator seeds to add (default 1,2)")
    ap.add_argument("--dataset", action="append", choices=("uavdt", "dancetrack", "mot17"), required=True,
                    help="training datasets to re-score (repeat); mot17 only with --degrade-dets")
    ap.add_argument("--degrade-dets", action="store_true",
                    help="re-score mot17 on its degraded train-half detections (evaluation.simulator.DegradeParams; "
                         "every seed of --seeds is run, seed 0 included, since the study saw the real ones)")
    ap.add_argument("--tracker", default="bytetrack", choices=("bytetrack", "botsort"))
    ap.add_argument("--host", default="boxmot", choices=("boxmot", "ultralytics"))
    ap.add_argument("--workers", type=int, default=2, help="processes over sequences (default 2)")
    ap.add_argument("--out", required=True, help="markdown file to write")
    ap.add_argument("--chosen-yaml", default=None,
                    help="write the configuration of the trial the choice rule picks (module docstring) here")
    ap.add_argument("--exist-ok", action="store_true")
    args = ap.parse_args(argv)

    import optuna

    out = Path(args.out)
    check_out_dir(out.parent, [out.name], exist_ok=args.exist_ok, task="plus-confirm")
    if args.chosen_yaml:
        chosen_path = Path(args.chosen_yaml)
        check_out_dir(chosen_path.parent, [chosen_path.name], exist_ok=args.exist_ok, task="plus-confirm")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.load_study(study_name=args.study,
                              storage=T.optuna_storage(T.resolve_storage(args.storage, Path("."))))
    numbers = [int(x) for x in args.trials.split(",") if x.strip()]
    by_number = {t.number: t for t in study.trials}
    missing = [n for n in numbers if n not in by_number or by_number[n].state.name != "COMPLETE"]
    if missing:
        raise SystemExit(f"trial(s) {missing} are not complete trials of study {args.study!r}")
    seeds = [int(x) for x in args.seeds.split(",") if x.strip()]
    names = list(dict.fromkeys(args.dataset))
    if ("mot17" in names) != args.degrade_dets:
        raise SystemExit("mot17 is re-scored only on degraded detections: give --dataset mot17 with --degrade-dets")
    if args.degrade_dets and names != ["mot17"]:
        raise SystemExit("--degrade-dets: re-score --dataset mot17 alone")
    base0 = study.user_attrs["baseline"]
    # deltas[trial][dataset][seed] = {metric: change}; seed 0 of simulated data = the study's own record
    deltas = {n: {d: ({} if args.degrade_dets else {0: _delta(by_number[n].user_attrs["metrics"][d], base0[d])})
                  for d in names} for n in numbers}
    t0 = time.perf_counter()
    for seed in seeds:
        work = Path(tempfile.mkdtemp(prefix=f"plus-confirm-{seed}-"))
        datasets = build_datasets(names, "train-half", args.tracker, _data_args(seed, args.degrade_dets), work)
        evaluate = T.RunnerEvaluator(args.host, datasets, work / "jobs", workers=args.workers)
        base = evaluate(None)
        for n in numbers:
            metrics = evaluate(SocialTrackConfig.from_dict(by_number[n].user_attrs["config"]))
            for d in names:
                deltas[n][d][seed] = _delta(metrics[d], base[d])
            print(f"seed {seed} trial {n}: " + ", ".join(f"{d} dHOTA {deltas[n][d][seed]['HOTA']:+.2f}"
                                                          for d in names), flush=True)
    all_seeds = list(dict.fromkeys(seeds if args.degrade_dets else [0, *seeds]))
    meta = provenance(None)
    lines = [f"# Re-scoring trials of study `{args.study}` on other simulator seeds (training data)", "",
             f"- command: python benchmarks/plus_confirm.py {' '.join(argv if argv is not None else sys.argv[1:])}",
             f"- commit: {meta['commit']}{' (+ uncommitted changes)' if meta.get('dirty') else ''}",
             f"- machine: {meta['machine']}", f"- host: {args.host} {args.tracker}; split: train-half",
             f"- seeds: {all_seeds}" + (" of the degraded MOT17 train-half detections" if args.degrade_dets else
                                        " (seed 0 = the study's own detections)")
             + f"; runtime {time.perf_counter() - t0:.0f} s",
             "- cells: change against the unpatched host on the same detections, HOTA / IDF1 / IDSW; `mean` over "
             "the seeds", ""]
    kept = [d for d in base0 if args.degrade_dets or d not in names]  # datasets counted with the study's record
    head = "| trial | " + " | ".join(f"{d} seed {s}" for d in names for s in all_seeds) + " | " + " | ".join(
        f"{d} mean" for d in names) + " | worst mean dHOTA | " + " | ".join(f"{d} (study)" for d in kept) + \
        " | worst overall dHOTA |"
    lines += [head, "|---" * (3 + len(names) * (len(all_seeds) + 1) + len(kept)) + "|"]
    overall: dict[int, float] = {}
    for n in numbers:
        cells, means = [], []
        for d in names:
            for s in all_seeds:
                x = deltas[n][d][s]
                cells.append(f"{x['HOTA']:+.2f} / {x['IDF1']:+.2f} / {x['IDSW']:+.0f}")
        for d in names:
            m = {k: sum(deltas[n][d][s][k] for s in all_seeds) / len(all_seeds) for k in METRICS}
            means.append(m["HOTA"])
            cells.append(f"**{m['HOTA']:+.2f}** / {m['IDF1']:+.2f} / {m['IDSW']:+.1f}")
        study_d = [_delta(by_number[n].user_attrs["metrics"][d], base0[d]) for d in kept]
        overall[n] = min([*means, *(x["HOTA"] for x in study_d)])
        lines.append(f"| {n} | " + " | ".join(cells) + f" | {min(means):+.3f} | " + " | ".join(
            f"{x['HOTA']:+.2f} / {x['IDF1']:+.2f} / {x['IDSW']:+.0f}" for x in study_d) + f" | {overall[n]:+.3f} |")
    chosen = max(numbers, key=lambda n: (overall[n], -n))
    lines += ["", f"Choice rule (module docstring): trial **{chosen}** (worst overall dHOTA {overall[chosen]:+.3f})."]
    lines += ["", "## Trial parameters", ""]
    for n in numbers:
        p = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                      for k, v in sorted(by_number[n].params.items()))
        lines.append(f"- {n}: {p}")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {out}; chosen trial {chosen}")
    if args.chosen_yaml:
        import yaml

        head_lines = [f"# study: {args.study}", f"# trial: {chosen}",
                      f"# chosen by: python benchmarks/plus_confirm.py (choice rule), table {out.name}",
                      f"# worst overall dHOTA: {overall[chosen]:+.4f}", f"# commit: {meta['commit']}"]
        cfg = SocialTrackConfig.from_dict(by_number[chosen].user_attrs["config"])
        chosen_path.write_text("\n".join(head_lines) + "\n" + yaml.safe_dump(cfg.to_dict(), sort_keys=False),
                               encoding="utf-8")
        print(f"wrote {chosen_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
