"""``socialtrack ablation`` and ``socialtrack speed`` (registered by ``socialtrack_plugins/cli.py``).

    socialtrack ablation                      # MOT17 Tables 3/4, boxmot, 2 workers -> runs/ablation/expN/mot17_ablation.*
    socialtrack ablation --host ultralytics   # the same rows on ultralytics' BYTETracker / BOTSORT
    socialtrack ablation --dataset uavdt      # UAVDT, simulated detections -> runs/ablation/expN/uavdt_ablation.*
    socialtrack speed                         # tracker-only FPS per row vs the unpatched host -> runs/speed/expN/speed.md
    socialtrack ablation --out benchmarks/results --exist-ok   # regenerate the committed tables

Results go to a fresh run folder under the current directory (``runs/<task>/exp``, ``exp2``, ...) unless ``--out``
names one; results already in an ``--out`` folder are replaced only with ``--exist-ok``, and so are this run's result
files already in a ``--work-dir``. While it runs, a run holds its ``--out`` and ``--work-dir`` (a lock file): a second
run naming either is refused. Every result file is written whole or not at all. The output location, the
names (rows, trackers, sequences) and the data are checked before any job runs. The main table is printed at the end.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

from socialtrack_plugins.cmdline import (
    UsageError,
    check_out_dir,
    non_negative_float,
    out_dir_or_fresh,
    positive_int,
    remove_partial_files,
    reserve_dir,
    unit_float,
    user_input,
)

from .cli_args import _csv


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", choices=("boxmot", "ultralytics", "trackers", "official"), default="boxmot",
                   help="host implementation of ByteTrack / BoT-SORT (default: boxmot 25; trackers: roboflow "
                        "trackers 2.6, settings mapped as in adapters.trackers.PROTOCOL_MAPPING; official: the "
                        "official code if importable, else the in-repo stand-in of its layout)")
    p.add_argument("--trackers", default=None,
                   help="comma list of bytetrack, botsort (default both; UAVDT: bytetrack, as the paper's Table 2)")
    p.add_argument("--rows", default=None,
                   help="comma list of rows: the paper's baseline,vackf,vackf_gmcs,full,gmcs,stmp, the presets plus "
                        "and crossing, plus's parts one at a time (plus_no_vackf,plus_no_decay,plus_no_shift,"
                        "plus_no_mahalanobis,plus_no_velocity_noise,plus_no_reupdate,plus_no_confidence,"
                        "plus_no_detection_box,plus_no_hmiou), and with the sequence's "
                        "camera motion (GMC files; ByteTrack on boxmot and trackers, patched rows on ultralytics) "
                        "baseline_cmc,plus_cmc; default: the paper's rows and plus (the main job), e.g. --rows "
                        "baseline,plus,plus_no_vackf,plus_no_decay")
    p.add_argument("--data", default=None, help="MOT17 half-val folder (default: the bundled benchmarks/data/MOT17)")
    p.add_argument("--sequences", default=None, help="comma list of sequence names (default: all 7)")
    p.add_argument("--frames", type=positive_int, default=None,
                   help="only the first N frames of each sequence (quick runs; N >= 1)")
    p.add_argument("--config", default=None, help="SocialTrackConfig YAML for the patched rows (default: defaults)")
    p.add_argument("--plus-config", default=None,
                   help="SocialTrackConfig YAML (or preset name) for the plus rows (default: preset 'plus' with the "
                        "dataset's STMP weights); --config does not apply to them")
    p.add_argument("--new-tracks", choices=("official", "host"), default="official",
                   help="boxmot ByteTrack: start tracks at track_thresh+0.1 as the official code (default) or at "
                        "boxmot's track_thresh")
    p.add_argument("--cmc", choices=("host", "official"), default="host",
                   help="unpatched boxmot BotSort camera motion: boxmot's own (default; the boxmot adapter uses the "
                        "same for patched rows) or BoT-SORT's kron(I4,R) formula")
    p.add_argument("--iou", choices=("host", "official"), default="host",
                   help="boxmot only: host IoU (default) or the official +1-pixel IoU (reproduces the official "
                        "ByteTrack numbers exactly)")
    p.add_argument("--unconfirmed", choices=("host", "official"), default="host",
                   help="boxmot BotSort: output activated tracks only (host, default) or also the tracks started "
                        "this frame, as the official BoT-SORT does")
    p.add_argument("--no-progress", action="store_true")


def register(subparsers) -> None:
    a = subparsers.add_parser("ablation", help="MOT17 ablation (paper Tables 3/4) or the UAVDT variant",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_common(a)
    a.add_argument("--dataset", choices=("mot17", "uavdt", "dancetrack", "mot"), default="mot17",
                   help="mot17 (bundled halves), uavdt (bundled subset, simulated detections), dancetrack (bundled "
                        "train subset, simulated detections), mot (any MOTChallenge folder: --data ROOT)")
    a.add_argument("--postprocess", choices=("linear", "gsi"), default=None,
                   help="also score the baseline, full and plus rows after offline interpolation of gaps of at most "
                        "20 frames (rows marked 'offline'; not comparable with online rows)")
    a.add_argument("--split", choices=("val-half", "train-half"), default=None,
                   help="MOT17 half, or UAVDT test (val-half) / train (train-half) split (default val-half, the only "
                        "split for reported tables; dancetrack: train-half, its only data; train-half is for "
                        "choosing settings)")
    a.add_argument("--dets", default=None, help="--dataset mot: per-sequence detection files DIR/<seq>.txt "
                                                "(default: <seq>/det/det.txt)")
    a.add_argument("--gmc", default=None, help="--dataset mot: BoT-SORT camera-motion files DIR/GMC-<seq>.txt "
                                               "(default: none, BoT-SORT runs without file camera motion)")
    a.add_argument("--simulate-dets", action="store_true",
                   help="--dataset mot: simulate detections from the GT (seeded; labelled simulated)")
    a.add_argument("--sim-preset", choices=("uavdt", "dancetrack"), default=None,
                   help="simulator calibration for --simulate-dets (default: uavdt; --dataset dancetrack: dancetrack)")
    a.add_argument("--sim-seed", type=int, default=0,
                   help="seed of the simulated (dancetrack, mot) / degraded detections (default 0; UAVDT: "
                        "--uavdt-seed)")
    a.add_argument("--degrade-dets", nargs="?", const="iid", default=False, choices=("iid", "correlated"),
                   help="make real detections worse so the MOT17 train half stands in for unseen data (evaluation."
                        "simulator.DegradeParams.preset): iid (the bare flag; drop 10 %%, white jitter, false "
                        "positives) or correlated (drops and jitter persistent along each ground-truth object, "
                        "fitted to unseen-frame detection statistics); --split train-half or --dataset mot only")
    for flag, field, kind in (("--track-high-thresh", "track_high_thresh", unit_float),
                              ("--track-low-thresh", "track_low_thresh", unit_float),
                              ("--new-track-thresh", "new_track_thresh", unit_float),
                              ("--match-thresh", "match_thresh", unit_float),
                              ("--track-buffer", "track_buffer", positive_int),
                              ("--min-box-area", "min_box_area", non_negative_float)):
        a.add_argument(flag, dest=f"proto_{field}", type=kind, default=None,
                       help=f"protocol {field} (default: the official MOT17 value of each tracker)")
    a.add_argument("--max-aspect-ratio", dest="proto_max_aspect_ratio", type=non_negative_float, default=None,
                   help="output filter: drop boxes with w/h above this (default: the official MOT17 value, 1.6; "
                        "0 = no aspect-ratio filter)")
    a.add_argument("--workers", type=positive_int, default=2,
                   help="worker processes over (row, sequence) jobs (default 2)")
    a.add_argument("--out", default=None, help="folder for the .md/.json/.png (default: a fresh runs/ablation/expN "
                                               "under the current directory)")
    a.add_argument("--exist-ok", action="store_true",
                   help="replace results of the same name already in --out (e.g. the committed benchmarks/results) "
                        "and this run's result files already in --work-dir")
    a.add_argument("--name", default=None, help="file stem (default mot17_ablation / uavdt_ablation; with "
                                                "--host ultralytics: mot17_ablation_ultralytics)")
    a.add_argument("--work-dir", default=None, help="where result .txt files go, kept afterwards (default: a "
                                                    "temporary folder, removed at the end); refused if it already "
                                                    "holds result files this run would write, unless --exist-ok")
    a.add_argument("--peers", default=None,
                   help="comma list of boxmot 25 motion-only trackers to run as extra rows peer-<name> in each "
                        "tracker's table: boosttrack, deepocsort, hybridsort, occluboost, ocsort, sfsort (no ReID, "
                        "no image camera motion, otherwise boxmot's default settings; the same detections, output "
                        "filter and TrackEval). They are boxmot trackers and run whatever --host is (boxmot must be "
                        "installed), e.g. --peers hybridsort,ocsort")
    a.add_argument("--no-idsw-analysis", action="store_true",
                   help="skip the identity-switch comparison of the full row against the baseline")
    a.add_argument("--check-baselines", action="store_true",
                   help="also run the unpatched hosts under the other emulation settings and compare with the "
                        "anchors' measured rows (MOT17 only; about 30 more jobs)")
    a.add_argument("--uavdt-root", default=None, help="full UAVDT folder (default: the bundled subset, frames 1..300)")
    a.add_argument("--uavdt-frames", type=positive_int, default=None,
                   help="UAVDT: frames per test sequence (default: the simulator's documented default)")
    a.add_argument("--uavdt-seed", type=int, default=0)
    a.set_defaults(func=cmd_ablation)

    s = subparsers.add_parser("speed", help="tracker-only FPS of each row vs the unpatched host")
    _add_common(s)
    s.add_argument("--repeats", type=positive_int, default=1,
                   help="passes over the sequences (best pass is reported; >= 1)")
    s.add_argument("--profile", default=None, help="row key to profile with cProfile (prints the top functions)")
    s.add_argument("--out", default=None, help="markdown file (default: speed.md in a fresh runs/speed/expN under "
                                               "the current directory)")
    s.add_argument("--exist-ok", action="store_true", help="replace an existing --out file")
    s.set_defaults(func=cmd_speed)


# ------------------------------------------------------------------------------------------------------------------
def _ablation_stem(args) -> str:
    """File stem of the outputs: ``--name``, else ``<dataset>_ablation[_trainhalf][_<host>]``."""
    if args.name:
        if Path(args.name).name != args.name or args.name in (".", ".."):
            raise UsageError(f"--name {args.name!r}: a file stem, not a path")
        return args.name
    host = "" if args.host == "boxmot" else f"_{args.host}"
    train = {"mot17": "_trainhalf", "uavdt": "_train"}.get(args.dataset, "") if args.split == "train-half" else ""
    return f"{args.dataset}_ablation{train}{host}"


def cmd_ablation(args) -> int:
    import torch

    from . import ablation as A
    from .hosts import Emulation
    from .protocols import PROTOCOLS
    from .runner import aggregate, run_jobs

    torch.set_num_threads(1)
    t_start = time.perf_counter()
    argv = sys.argv[1:] if sys.argv and sys.argv[0].endswith("socialtrack") else None
    with user_input():  # everything the user named is checked before any job runs
        if args.split is None:
            from .dataset_select import default_split

            args.split = default_split(args.dataset)
        trackers = _csv(args.trackers) or (["bytetrack"] if args.dataset == "uavdt" else ["bytetrack", "botsort"])
        for t in trackers:
            if t not in PROTOCOLS:
                raise UsageError(f"unknown tracker {t!r}; known: {list(PROTOCOLS)}")
        rows = A.select_rows(_csv(args.rows))
        peers = A.peer_rows(_csv(args.peers))
        if args.postprocess:
            rows += A.offline_rows(rows, args.postprocess)
        if args.dataset == "uavdt" and args.sim_seed:
            raise UsageError("--sim-seed seeds the dancetrack / mot simulators and --degrade-dets; UAVDT's simulator "
                             "takes --uavdt-seed")
        if args.check_baselines and (args.dataset != "mot17" or args.split != "val-half"):
            raise UsageError("--check-baselines compares with the anchors' MOT17 val-half rows: use it with the "
                             "default --dataset mot17 --split val-half")
        stem = _ablation_stem(args)
        out_checked = check_out_dir(args.out, [f"{stem}{s}" for s in (".md", ".json", ".png")],
                                    exist_ok=args.exist_ok, task="ablation")
        if args.work_dir and Path(args.work_dir).exists() and not Path(args.work_dir).is_dir():
            raise UsageError(f"--work-dir {args.work_dir}: is a file, not a folder")
    emulation = Emulation(new_tracks=args.new_tracks, cmc=args.cmc, iou=args.iou, unconfirmed=args.unconfirmed)
    own_workdir = not args.work_dir
    workdir = Path(tempfile.mkdtemp(prefix="socialtrack-ablation-")) if own_workdir else Path(args.work_dir)
    held = contextlib.ExitStack()  # --out and --work-dir, held for this run (cmdline.reserve_dir) until it ends
    try:
        with user_input():
            workdir.mkdir(parents=True, exist_ok=True)
            if out_checked is not None:  # checked again under the hold: two runs at once cannot both pass
                held.enter_context(reserve_dir(out_checked, files=[f"{stem}{s}" for s in (".md", ".json", ".png")],
                                               exist_ok=args.exist_ok, task="ablation"))
            if not own_workdir and (out_checked is None or out_checked.resolve() != workdir.resolve()):
                held.enter_context(reserve_dir(workdir, flag="--work-dir"))
            seqs, protocols, base_cfg, extra_meta = _ablation_data(args, trackers, workdir)
            jobs, checks = _ablation_jobs(args, trackers, rows, seqs, protocols, base_cfg, emulation, workdir,
                                          peers=peers)
        groups = A.peer_groups({t: protocols[t] for t in trackers}) if peers else {}
        if not own_workdir and not args.exist_ok:
            _refuse_kept_results(jobs, workdir)
        print(f"{len(jobs)} jobs ({len(trackers)} trackers x {len(rows)} rows x {len(seqs)} sequences"
              + (f" + {len(peers)} boxmot peers x {len(set(groups.values()))} output filter(s) x {len(seqs)} "
                 "sequences" if peers else "")
              + (f" + {len(checks)} baseline checks" if checks else "") + "), "
              f"{args.workers} worker(s); result files under "
              + (f"{workdir} (temporary)" if own_workdir else str(workdir)), flush=True)
        results = run_jobs(jobs, workers=args.workers, progress=not args.no_progress)
        tables = []
        for t in trackers:
            rs = [r for r in results if r.tracker_name.startswith(f"{args.host}-{t}-")]
            peer_rs = [r for r in results if r.tracker_name.startswith(f"peers-{groups.get(t)}-")]
            tables.append(A.TrackerTable(t, aggregate(rs, rows) + aggregate(peer_rs, peers)))
        baseline_checks = []
        for row, h, t, label, anchor in checks:
            rs = [r for r in results if r.tracker_name == f"check-{h}-{t}-{row.key}"]
            agg = aggregate(rs, [row])[0]
            baseline_checks.append({"label": label, "host": h, "tracker": t, "summary": agg.summary,
                                    "anchor": anchor, "anchor_row": A.ANCHOR_ROWS.get(anchor) if anchor else None})
        results = [r for r in results if not r.tracker_name.startswith("check-")]
        idsw = None
        if not args.no_idsw_analysis:
            from .idsw import compare_rows

            idsw = {}
            for t in trackers:
                pre = f"{args.host}-{t}-"
                by_row = {}
                for r in results:
                    if r.tracker_name.startswith(pre):
                        by_row.setdefault(r.row_key, []).append(r)
                if "baseline" in by_row:
                    idsw[t] = {k: compare_rows(by_row["baseline"], v) for k, v in by_row.items() if k != "baseline"}
        runtime = time.perf_counter() - t_start
        meta = A.provenance(argv)
        meta.update({"runtime_seconds": runtime, "workers": args.workers, "dataset": args.dataset,
                     "sequences": [s.name for s in seqs], "frames": {s.name: s.length for s in seqs},
                     "sliced": bool(args.frames), "subset": bool(args.frames or args.sequences), **extra_meta})
        if baseline_checks:
            meta["baseline_checks"] = baseline_checks
        cfg_record = A.row_config(A.ROWS[3], base_cfg).to_dict()
        meta["stmp_weights"] = _weights_card(cfg_record.get("stmp_weights"))
        if peers:  # recorded only when peers ran, so other reports are unchanged
            from .hosts import peer_settings

            meta["peers"] = {"settings": {r.peer: peer_settings(r.peer) for r in peers},
                             "output_filter_of": groups}
        plus_rows = [r for r in rows if r.preset is not None]
        if plus_rows:  # recorded only when plus rows ran, so paper-only reports are unchanged
            meta["plus_config"] = A.row_config(A.PLUS_ROWS[0], base_cfg, args.plus_config).config.to_dict()
        from socialtrack_plugins.data.mot import MOT17_VAL_SEQUENCES

        from .report import write_ablation_report

        complete = (args.dataset == "mot17" and args.split == "val-half" and not args.frames
                    and sorted(s.name for s in seqs) == sorted(MOT17_VAL_SEQUENCES))
        out_dir = out_dir_or_fresh(out_checked, "ablation")  # created only now: an interrupted run leaves none
        main_table = write_ablation_report(out_dir, stem, tables, host=args.host, protocols=protocols,
                                           emulation=emulation, config=cfg_record, meta=meta, idsw=idsw,
                                           uavdt=args.dataset == "uavdt", complete=complete)
    finally:
        if own_workdir:
            shutil.rmtree(workdir, ignore_errors=True)
        else:  # the temporary files of writers killed mid-write (an interrupted pool), in each <tracker>/data
            for folder in workdir.glob("*/data"):
                remove_partial_files(folder)
        held.close()
    print("\n" + main_table.rstrip() + "\n", flush=True)
    print(f"wrote {out_dir / (stem + '.md')} (+ .json, .png) in {runtime:.0f} s", flush=True)
    return 0


def _refuse_kept_results(jobs, workdir: Path) -> None:
    """``UsageError`` if ``workdir`` already holds result files these jobs would write (an earlier run's)."""
    kept = [j.result_path for j in jobs if j.result_path.exists()]
    if kept:
        names = ", ".join(str(p.relative_to(workdir)) for p in kept[:3])
        more = f" and {len(kept) - 3} more" if len(kept) > 3 else ""
        raise UsageError(f"--work-dir {workdir} already holds result files of this run ({names}{more}): pass "
                         "--exist-ok to replace them, or name another --work-dir")


def _ablation_data(args, trackers: list[str], workdir: Path):
    """``(sequences, protocols, base config, extra provenance)`` of the dataset the arguments name
    (``dataset_select.load_dataset``, shared with ``socialtrack tune``)."""
    import dataclasses

    from socialtrack_plugins.config import SocialTrackConfig

    from .dataset_select import DataOptions, load_dataset

    opts = DataOptions(data=args.data, dets=args.dets, gmc=args.gmc, sequences=_csv(args.sequences),
                       frames=args.frames, simulate_dets=args.simulate_dets, sim_preset=args.sim_preset,
                       sim_seed=args.sim_seed, degrade_dets=args.degrade_dets, uavdt_root=args.uavdt_root,
                       uavdt_frames=args.uavdt_frames, uavdt_seed=args.uavdt_seed)
    ds = load_dataset(args.dataset, args.split, trackers, opts, workdir)
    seqs, protocols, extra_meta = ds.sequences, ds.protocols, dict(ds.meta)
    base_cfg = SocialTrackConfig.coerce(args.config)
    if ds.config_overrides:
        base_cfg = base_cfg.replace(**ds.config_overrides)
    overrides = {k[len("proto_"):]: v for k, v in vars(args).items() if k.startswith("proto_") and v is not None}
    if overrides.get("max_aspect_ratio") == 0:  # 0: the filter off
        overrides["max_aspect_ratio"] = None
    if overrides:
        protocols = {t: dataclasses.replace(p, **overrides) for t, p in protocols.items()}
        extra_meta["protocol_overrides"] = overrides
    return seqs, protocols, base_cfg, extra_meta


def _ablation_jobs(args, trackers, rows, seqs, protocols, base_cfg, emulation, workdir: Path, *, peers=()):
    """The (row, sequence) jobs of every tracker, the ``--peers`` jobs (once per distinct output filter,
    ``ablation.peer_groups``), plus the baseline-check jobs of ``--check-baselines``."""
    from . import ablation as A
    from .hosts import Emulation
    from .protocols import PROTOCOLS
    from .runner import make_jobs, make_peer_jobs

    jobs = []
    for t in trackers:
        jobs += make_jobs(args.host, protocols[t], rows, seqs, workdir, emulation=emulation,
                          config_for=lambda r: A.row_config(r, base_cfg, args.plus_config) if r.patched else None,
                          keep_tracks=False)
    if peers:
        for g in sorted(set(A.peer_groups({t: protocols[t] for t in trackers}).values()), key=trackers.index):
            jobs += make_peer_jobs(peers, protocols[g], seqs, workdir)
    checks = []
    if args.check_baselines:
        for i, (h, t, emu, label, anchor) in enumerate(A.BASELINE_CHECKS):
            row = A.RowSpec(f"check{i}", label, patched=False)
            checks.append((row, h, t, label, anchor))
            jobs += make_jobs(h, PROTOCOLS[t], [row], seqs, workdir, emulation=Emulation(**emu), prefix="check-")
    return jobs, checks


def _weights_card(name: str | None) -> dict | None:
    """sha256 / name / date of the STMP weights a run used (from their model card), for the provenance record."""
    if not name:
        return None
    from socialtrack_plugins.social.stmp import WEIGHTS_DIR

    pt = Path(name) if name.endswith(".pt") else WEIGHTS_DIR / f"stmp_{name}.pt"
    card = pt.with_suffix(".json")
    if not card.is_file():
        return {"name": name, "card": None}
    try:
        c = json.loads(card.read_text())
    except ValueError:
        return {"name": name, "card": "unreadable"}
    return {"name": name, "sha256": c.get("sha256"), "date": c.get("date"), "file": pt.name}


def cmd_speed(args) -> int:
    from .speed import run_speed

    return run_speed(args)
