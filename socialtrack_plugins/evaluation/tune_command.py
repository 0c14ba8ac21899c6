"""The ``socialtrack tune`` sub-command: arguments, datasets, run folder, outputs (the study loop is :mod:`.tune`).

Datasets (``--dataset``, repeatable; ``--aggregate`` makes their metrics one value): ``mot17``, ``uavdt``,
``dancetrack`` and ``mot``, read by :func:`.dataset_select.load_dataset` as the ablation reads them (its docstring
says what each is; ``--sim-seed`` seeds every simulator here).

``--split train-half`` (the default) selects every dataset's training data; ``--split val-half`` is refused unless
``--allow-val`` is given, and then every output says "tuned on the val half".
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import Any, Sequence

from socialtrack_plugins.cmdline import fresh_run_dir, interrupt_status, positive_int, user_input

from .cli_args import _csv

__all__ = ["register", "cmd_tune", "build_datasets", "fresh_run_dir"]

from .dataset_select import DATASETS, SPLITS


def register(subparsers) -> None:
    from .tune import HEARTBEAT_S

    t = subparsers.add_parser(
        "tune", help="choose SocialTrackConfig values on training data with Optuna (TPE)",
        description="Tune SocialTrackConfig fields on training data (Optuna TPE); writes DIR/best.yaml, tune.md, plots.")
    t.add_argument("--dataset", action="append", choices=DATASETS, default=None,
                   help="dataset(s) of the objective (repeat for several; see --aggregate; default mot17)")
    t.add_argument("--split", choices=SPLITS, default="train-half",
                   help="train-half: every dataset's training data (default); val-half needs --allow-val")
    t.add_argument("--allow-val", action="store_true", help="allow --split val-half (outputs are stamped so)")
    t.add_argument("--tracker", choices=("bytetrack", "botsort"), default="bytetrack")
    t.add_argument("--host", choices=("boxmot", "ultralytics"), default="boxmot")
    t.add_argument("--trials", type=positive_int, default=20, help="trials to add to the study (default 20)")
    t.add_argument("--storage", default=None,
                   help="Optuna storage: an SQLAlchemy URL (sqlite:///study.db; a server for several machines, e.g. "
                        "postgresql+psycopg://USER:PASSWORD@HOST/DB with the tune-pg extra) or journal:PATH "
                        "(default: sqlite file DIR/study.db)")
    t.add_argument("--heartbeat", type=positive_int, default=HEARTBEAT_S, metavar="SECONDS",
                   help="SQLAlchemy storages: a running trial records a heartbeat this often; one silent for twice "
                        "as long is failed and run again by any process of the study (default %(default)s)")
    t.add_argument("--report", action="store_true",
                   help="run no trial: write DIR/best.yaml and tune.md from the study in --storage (--study) as it "
                        "stands, e.g. on any machine of a study that several run")
    t.add_argument("--study", default=None, help="study name (default: derived from datasets, tracker and host)")
    t.add_argument("--out", default=None, help="output folder DIR (default: a fresh runs/tune/expN)")
    t.add_argument("--exist-ok", action="store_true", help="write into an existing --out that holds other files")
    t.add_argument("--frames", type=positive_int, default=None, help="only the first N frames of each sequence")
    t.add_argument("--sequences", default=None, help="comma list of sequence names (one dataset only)")
    t.add_argument("--workers", type=positive_int, default=1, help="trials run in this many parallel processes (default 1)")
    t.add_argument("--objective", default="HOTA", help="metric to optimise: HOTA (default), IDF1, MOTA, AssA, DetA, "
                                                       "IDSW (minimised)")
    t.add_argument("--aggregate", default="mean", choices=("mean", "worst"),
                   help="over the datasets: mean of the objective (default), or worst: the least favourable "
                        "dataset's change against the unpatched host (a setting that loses anywhere scores < 0)")
    t.add_argument("--space", default=None, help="search-space YAML (default: the shipped tune_space.yaml)")
    t.add_argument("--config", default=None, help="base config (a preset name or YAML; default: the defaults)")
    t.add_argument("--seed", type=int, default=0, help="sampler seed (default 0)")
    t.add_argument("--sim-seed", type=int, default=0, help="seed of the simulated / degraded detections (default 0)")
    t.add_argument("--degrade-dets", nargs="?", const="iid", default=False, choices=("iid", "correlated"),
                   help="mot17 / mot: make the real detections worse (evaluation.simulator.DegradeParams.preset: "
                        "iid, the bare flag, or correlated), so the MOT17 train half stands in for unseen data")
    t.add_argument("--data", default=None, help="--dataset mot: the MOTChallenge folder")
    t.add_argument("--dets", default=None, help="--dataset mot: per-sequence detection files DIR/<seq>.txt")
    t.add_argument("--gmc", default=None, help="--dataset mot: BoT-SORT camera-motion files DIR/GMC-<seq>.txt")
    t.add_argument("--simulate-dets", action="store_true", help="--dataset mot: simulate detections from the GT")
    t.add_argument("--no-progress", action="store_true")
    t.set_defaults(func=cmd_tune)


def build_datasets(names: Sequence[str], split: str, tracker: str, args: Any, workdir: Path) -> list:
    """``TuneDataset`` objects for the named datasets (``dataset_select.load_dataset``, shared with the ablation)."""
    from .dataset_select import DataOptions, load_dataset
    from .tune import TuneDataset

    sequences = _csv(getattr(args, "sequences", None))
    if sequences and len(names) > 1:
        raise ValueError("--sequences names sequences of one dataset; give one --dataset with it")
    out = []
    for name in names:
        opts = DataOptions(data=args.data if name == "mot" else None, dets=args.dets, gmc=args.gmc,
                           sequences=sequences, frames=args.frames, simulate_dets=args.simulate_dets,
                           sim_seed=args.sim_seed, degrade_dets=getattr(args, "degrade_dets", False) and name in (
                               "mot17", "mot"), uavdt_seed=args.sim_seed,
                           sim_overrides=getattr(args, "sim_overrides", None))
        ds = load_dataset(name, split, [tracker], opts, workdir)
        out.append(TuneDataset(name=name, sequences=ds.sequences, protocol=ds.protocols[tracker],
                               overrides=ds.config_overrides, simulated=ds.simulated))
    return out


def data_fingerprint(sequences: Sequence[Any]) -> str:
    """A digest of what the trials read of ``sequences`` (``SequenceData``): names, sizes, frame rates, detections,
    camera-motion warps, ignore regions and ground-truth files. Equal data gives equal digests wherever it lies."""
    import hashlib

    import numpy as np

    h = hashlib.sha256()
    for seq in sequences:
        h.update(f"{seq.name}/{seq.length}/{seq.frame_rate}/{seq.width}x{seq.height}".encode())
        for arr in (seq.detections, seq.warps, seq.ignore_regions):
            h.update(b"-" if arr is None else np.ascontiguousarray(arr, dtype=np.float64).tobytes())
        gt = Path(seq.gt_folder) / seq.name / "gt" / "gt.txt"
        h.update(gt.read_bytes() if gt.is_file() else b"no gt")
    return h.hexdigest()[:16]


def study_definition(args: Any, names: Sequence[str], datasets: Sequence[Any]) -> dict[str, Any]:
    """The data side of what defines a study (recorded when it is created, checked on resume; ``tune`` adds the
    base config and the search space): datasets and their sequences, a fingerprint of each dataset's data
    (:func:`data_fingerprint`: not its path, so machines that hold the data in other folders share a study), split,
    frames, tracker, host and the seeds of simulated or degraded detections."""
    return {"datasets": list(names), "split": args.split, "tracker": args.tracker, "host": args.host,
            "frames": args.frames, "sequences": {d.name: [s.name for s in d.sequences] for d in datasets},
            "data": {d.name: data_fingerprint(d.sequences) for d in datasets},
            "sim_seed": args.sim_seed, "degrade_dets": args.degrade_dets, "simulate_dets": args.simulate_dets,
            "sim_overrides": getattr(args, "sim_overrides", None)}


def _commit_text(meta: dict) -> str:
    """The commit line of the outputs' header, from :func:`.ablation.provenance`."""
    return f"{meta.get('commit')}" + (" (+ uncommitted changes)" if meta.get("dirty") else "")


def _held_studies(storage) -> str:
    """`` (it holds 'a', 'b')`` for the studies in ``storage``, or nothing when it holds none."""
    from .tune import study_names

    held = ", ".join(repr(n) for n in study_names(storage))
    return f" (it holds {held})" if held else ""


def _command_line() -> list[str] | None:
    """This command's arguments for the outputs' provenance (a database password shown as ``***``), or ``None``
    when it was not started as ``socialtrack``."""
    from .tune import hide_password

    if not (sys.argv and sys.argv[0].endswith("socialtrack")):
        return None
    return [hide_password(a) for a in sys.argv[1:]]


def default_study_name(args: Any) -> str:
    """The study name when ``--study`` is not given: datasets, split, tracker and host."""
    return "-".join(["+".join(dict.fromkeys(args.dataset or ["mot17"])), args.split, args.tracker, args.host])


_OUTPUTS = {"best.yaml", "tune.md", "study.db"}
"""Files that mark a folder as one that ``tune`` wrote (``--report`` writes into it without ``--exist-ok``)."""


def cmd_report(args) -> int:
    """``socialtrack tune --report``: ``best.yaml``, ``tune.md`` and the plots of the study as it stands, from any
    machine that reaches its storage; runs no trial and reads no data."""
    from . import tune as T
    from .ablation import provenance

    with user_input():
        study_name = args.study or default_study_name(args)
        if args.storage is None and not args.out:
            raise ValueError("--report needs the study's --storage (or the --out folder holding its study.db)")
        out_dir = Path(args.out) if args.out else None
        if out_dir is not None and out_dir.exists():
            if not out_dir.is_dir():
                raise ValueError(f"--out {out_dir}: exists and is not a folder")
            held = sorted(p.name for p in out_dir.iterdir())
            if held and not (set(held) & _OUTPUTS) and not args.exist_ok:
                raise ValueError(f"--out {out_dir} holds files and is no tune folder ({', '.join(held[:3])}); give "
                                 "an empty folder or one that tune wrote, or pass --exist-ok")
        storage = T.resolve_storage(args.storage, out_dir or Path("."))
        study = T.existing_study(storage, study_name)
        if study is None:
            raise ValueError(f"storage {T.describe_storage(storage)} holds no study {study_name!r}"
                             + _held_studies(storage))
        result = T.study_result(study)
        if result.best is None:
            raise ValueError(f"study {study_name!r} has no finished trial yet; nothing to write")
    meta = provenance(_command_line())
    header = {**(study.user_attrs.get("header") or {}),
              "commit": _commit_text(meta),
              "command": meta.get("command")}
    if out_dir is None:
        out_dir = fresh_run_dir(Path("runs") / "tune")
    paths = T.write_outputs(result, out_dir, header=header, study=study)
    done = sum(1 for r in result.trials if r["state"] == "COMPLETE")
    running = sum(1 for r in result.trials if r["state"] == "RUNNING")
    best = result.best
    print(f"study {study_name!r}: {len(result.trials)} trial(s), {done} complete, {running} running; best trial "
          f"{best['number']}: {result.value_label} {best['value']:.3f} -> {paths['best']}, {paths['md']}")
    return 0


def cmd_tune(args) -> int:
    from socialtrack_plugins.config import SocialTrackConfig

    from . import tune as T
    from .ablation import provenance

    if args.report:
        return cmd_report(args)
    with user_input():  # arguments, config, search space and output folder, before any trial
        if args.trials < 1:
            raise ValueError(f"--trials must be >= 1; got {args.trials}")
        if args.workers < 1:
            raise ValueError(f"--workers must be >= 1; got {args.workers}")
        if args.frames is not None and args.frames < 1:
            raise ValueError(f"--frames must be >= 1; got {args.frames}")
        if args.objective not in T.OBJECTIVES:
            raise ValueError(f"--objective must be one of {list(T.OBJECTIVES)}; got {args.objective!r}")
        if args.split == "val-half" and not args.allow_val:
            raise ValueError("--split val-half is for reporting, not for choosing settings; pass --allow-val to tune "
                             "on it anyway (every output is then stamped 'tuned on the val half')")
        names = list(dict.fromkeys(args.dataset or ["mot17"]))
        base = SocialTrackConfig.coerce(args.config)
        space = T.SearchSpace.from_yaml(args.space or T.default_space_path(), base=base)
        study_name = args.study or default_study_name(args)
        # output folder: fresh by default; an existing one that holds files only when its storage holds the study
        # (a resume) or with --exist-ok
        out_dir = None
        if args.out:
            out_dir = Path(args.out)
            if out_dir.exists() and not out_dir.is_dir():
                raise ValueError(f"--out {out_dir}: exists and is not a folder")
            if out_dir.is_dir() and any(out_dir.iterdir()) and not args.exist_ok:
                storage = T.resolve_storage(args.storage, out_dir)
                if T.existing_study(storage, study_name) is None:
                    raise ValueError(
                        f"--out {out_dir} holds files and storage {T.describe_storage(storage)} holds no study "
                        f"{study_name!r} to resume" + _held_studies(storage)
                        + "; pass --exist-ok to start that study and write into the folder, or give the --storage "
                        "and --study of a study to resume")
    workdir = Path(tempfile.mkdtemp(prefix="socialtrack-tune-"))
    try:
        with user_input():
            datasets = build_datasets(names, args.split, args.tracker, args, workdir)
            if out_dir is None:  # created once the inputs are known to be good
                out_dir = fresh_run_dir(Path("runs") / "tune")
            storage = T.resolve_storage(args.storage, out_dir)
            definition = study_definition(args, names, datasets)
            existing = T.existing_study(storage, study_name)
            if existing is not None:  # a resume: the same objective, data, base config and search space
                T.check_same_study(existing, args.objective, args.aggregate,
                                   T.study_definition(definition, space, base))
            out_dir.mkdir(parents=True, exist_ok=True)
        evaluate = T.RunnerEvaluator(args.host, datasets, workdir / "jobs", base_preset=base.preset_name)
        meta = provenance(_command_line())
        stamp = "tuned on the val half" if args.split == "val-half" else "tuned on training data only"
        header = {
            "dataset": " + ".join(f"{d.name} ({len(d.sequences)} seqs"
                                  + {True: ", simulated detections", "degraded": ", degraded detections"}.get(
                                      d.simulated, "") + ")"
                                  for d in datasets),
            "split": args.split, "host": f"{args.host} {args.tracker}", "note": stamp,
            "frames": args.frames or "all",
            "commit": _commit_text(meta),
            "command": meta.get("command"),
        }
        print(f"study {study_name!r} on {header['dataset']}, {args.split} ({stamp}); {args.trials} trial(s), "
              f"{args.workers} worker(s); output {out_dir}", flush=True)
        study_header = {k: header[k] for k in ("dataset", "split", "host", "note", "frames")}
        result = T.run_study(storage=storage, study_name=study_name, objective=args.objective, seed=args.seed,
                             space=space, base=base, evaluate=evaluate, n_trials=args.trials, workers=args.workers,
                             progress=not args.no_progress, aggregate=args.aggregate, definition=definition,
                             study_attrs={"split": args.split, "datasets": names, "header": study_header},
                             heartbeat_s=args.heartbeat)
        import optuna

        study = optuna.load_study(study_name=study_name, storage=T.optuna_storage(storage))
        if result.best is None:
            print("socialtrack tune: no trial finished; nothing written", file=sys.stderr)
            return interrupt_status() if result.interrupted else 1
        paths = T.write_outputs(result, out_dir, header=header, study=study)
    finally:
        import shutil

        shutil.rmtree(workdir, ignore_errors=True)
    best = result.best
    print(f"best trial {best['number']}: {result.value_label} {best['value']:.3f} "
          + (f"(base config {result.base['value']:.3f}) " if result.base else "")
          + f"-> {paths['best']}" + (" [interrupted: finished trials kept]" if result.interrupted else ""))
    return interrupt_status() if result.interrupted else 0
