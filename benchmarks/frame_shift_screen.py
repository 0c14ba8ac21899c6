"""Screens of SocialTrack+ options (docs/plus.md) on training data only, against the unpatched host on the same
detections.

``--study frame_shift`` (the third step): the shipped preset of the second study without and with the frame shift
at its a-priori settings, then one setting changed at a time (and two combinations).

    python benchmarks/frame_shift_screen.py --out benchmarks/results/tune_plus3/screen.md

``--study step4_trackers --host trackers`` (the fourth step on roboflow trackers' ByteTrackTracker): the third
step's preset, without VACKF, the frame shift alone, and the host's own tracking.

``--study host_check --host H``: the shipped preset against the unpatched host H on the same training data (a
check, no choice).

The fourth step's study ``step4`` (the direction-consistency bonus and the similarity frame motion added to the
shipped ``plus``) went with those options: docs/findings.md.

``--study step5`` (the fifth step): the shipped ``plus`` preset, then the Mahalanobis bonus
(``mahalanobis_weight``) at three weights added to it. With ``--tracker botsort`` only the MOT17 train half is run
(the one training set with camera-motion files), with the host's camera-motion compensation on (the bonus on with
the host's CMC: ``mahalanobis_with_cmc`` is True by default).

    python benchmarks/frame_shift_screen.py --study step5 --out benchmarks/results/tune_plus5/screen.md
    python benchmarks/frame_shift_screen.py --study step5 --tracker botsort \
        --out benchmarks/results/tune_plus5/screen_botsort.md

``--study step5_host --host ultralytics|official``: the shipped preset without and with the bonus on that host
(whether ``mahalanobis_hosts`` should name it).

``--study step8`` (the eighth step, hosts without camera-motion compensation): the shipped ``plus`` preset, then
its velocity process noise ``std_weight_velocity`` lowered from the hosts' 1/160 (the weights the eighth step's
camera-motion screen had run, ``benchmarks/results/tune_plus8/``). Since the ninth step the shipped preset holds
1/640 itself on boxmot and the official layout, so the committed tables come from the commit in their stamps.

    python benchmarks/frame_shift_screen.py --study step8 --out benchmarks/results/tune_plus8/screen.md

``--study step8_host --host ultralytics|official``: the shipped preset against it with the velocity noise the
``step8`` screen chose (1/640) on that host, the same rule.

``--study step10_host --host ultralytics``: the shipped preset against it with the re-update on that host too
(``reupdate_hosts`` ""), on the four datasets of step10, the same rule.

    python benchmarks/frame_shift_screen.py --study step10_host --host ultralytics --out benchmarks/results/tune_plus10/check_ultralytics.md

The eleventh step's studies ``step11`` and ``step11b`` (the frame shift carried into the velocity) went with that
option: docs/findings.md.

The twelfth step's studies ``step12`` and ``step12_host`` (the innovation-adaptive velocity noise) and ``step12b``
(the velocity noise grown in frames with a frame shift) went with those options: docs/findings.md.

``--study step13`` (ByteTrack): ``measurement_noise_scale`` 0.5, 0.25, 0.125 and 0.25 with ``std_weight_velocity``
1/1280, the grid set from benchmarks/results/innovation_stats.md (its camera-motion study ``step13_cmc`` went with
``measurement_noise_scale_with_cmc``: docs/findings.md)::

    python benchmarks/frame_shift_screen.py --study step13 --out benchmarks/results/tune_plus13/screen.md

``--study step14`` (ByteTrack): the tracklet-confidence term (``confidence_weight`` 0.1, 0.25, 0.5 in the first
association, ``confidence_weight_second`` 0.25, 0.5 in the second; the grid set before any figure of it was
read); ``--study step14_cmc --tracker botsort``: ``confidence_weight`` 0.1, 0.25, 0.5 on BoT-SORT with its
camera-motion files::

    python benchmarks/frame_shift_screen.py --study step14 --out benchmarks/results/tune_plus14/screen.md
    python benchmarks/frame_shift_screen.py --study step14_cmc --tracker botsort --out benchmarks/results/tune_plus14/screen_botsort.md

The BoT-SORT screen was re-run with ``--correlated-seeds`` (the correlated stand-in on seeds 0, 1, 2; decided
after the one-draw screen had been read, because its choice rested on that one draw)::

    python benchmarks/frame_shift_screen.py --study step14_cmc --tracker botsort --correlated-seeds --out benchmarks/results/tune_plus14/screen_botsort_3seeds.md

``--sim-persistent`` (any study): the UAVDT and DanceTrack detections simulated with errors and scores that
persist along each object (``evaluation.simulator.PERSISTENT``, the lag-1 autocorrelations of the real detections
on the MOT17 train half) instead of independent frames. Built after the step14b screen had been read, when
benchmarks/results/detection_errors.md showed the simulated scores without the persistence a real detector's
have (its first use, ``step14b`` on the persistent simulation, went with that study).

``--study step14_parts --sim-persistent``: a diagnostic, not a choice: the shipped ``plus`` with each of its parts
removed, on the persistent simulation, where ``plus`` lost UAVDT IDF1 against the unpatched host::

    python benchmarks/frame_shift_screen.py --study step14_parts --sim-persistent --out benchmarks/results/tune_plus14/parts_persistent.md

The fourteenth step's second study ``step14b`` (the last observed score as the expected one,
``confidence_predict="last"``) went with that option: docs/findings.md.

The fifteenth step's first study ``step15`` (a new track's velocity prior, ``std_weight_velocity_init``) went
with that option: docs/findings.md.

``--camera-pan`` adds the MOT17 train half seen by a camera that pans (``evaluation.camera_pan``, one draw per
seed) as a dataset of the study and of its rule; ``--datasets`` keeps only the named ones.

``--study step15b`` (ByteTrack): ``frame_shift_prior`` (each frame's search started from the previous frame's
accepted shift); built after the step15 screens (the committed table also has the prior with the new-track
velocity prior 1/160, since removed: docs/findings.md)::

    python benchmarks/frame_shift_screen.py --study step15b --camera-pan --out benchmarks/results/tune_plus15/screen_b.md

``--study step15_host --host ultralytics|official --camera-pan``: the shipped preset against it with the prior on
that host, the same datasets and rule.

The sixteenth step's studies ``step16`` (the observation recovery) and ``step16b`` (SparseTrack's depth cascade in
the second association) went with those options: docs/findings.md.

``--study step10`` (the tenth step, ByteTrack): the shipped ``plus`` preset, then the modules that act on lost
tracks switched on one at a time (STMP, GMCS, both, the re-update; the committed table also has the group
compensation, since removed: docs/findings.md), scored on one more
dataset: the MOT17 train half made worse by ``--degrade-dets correlated`` on seeds 0, 1, 2 (``mot17_correlated``,
the mean over the seeds). Its misses come in runs, as the val half's do (docs/simulator.md); the clean train
half, on which these modules were first switched off, rarely loses a track for long. For this study the rule's
tie-break is the largest HOTA on ``mot17_correlated`` (set before the screen ran).

    python benchmarks/frame_shift_screen.py --study step10 --out benchmarks/results/tune_plus10/screen_bytetrack.md

Datasets (``--split train-half``): the MOT17 train half (bundled YOLOX-X detections, one draw), the bundled UAVDT
and DanceTrack train subsets with simulated detections on simulator seeds 0, 1, 2 (a subset's figure is its mean
over the seeds). Host boxmot ByteTrack, the official MOT17 settings.

The choice rule (``--chosen-yaml``): a variant replaces the a-priori settings only when its HOTA is at least
theirs on every dataset and higher by more than 0.1 on one; among the variants that pass, the one with the
largest MOT17 train-half HOTA (the one dataset with real detections); ties: the earlier row. The rule was written
after a first pass of this screen had been read (docs/plus.md says so).
"""
from __future__ import annotations

import argparse
import json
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
#: the frame shift's a-priori settings (set before any figure was read; config.py's defaults)
A_PRIORI = dict(frame_shift=True, frame_shift_with_cmc=False)
#: the screen's rows: label -> changes to the a-priori settings (None: the shipped preset without frame shift)
VARIANTS: dict[str, dict | None] = {
    "plus of study 2 (no frame shift)": None,
    "frame shift, a-priori settings": {},
    "rounds 1": dict(frame_shift_rounds=1),
    "significance 2": dict(frame_shift_significance=2.0),
    "coherence off": dict(frame_shift_coherence=0.0),
    "coherence 0.5": dict(frame_shift_coherence=0.5),
    "min IoU 0.5": dict(frame_shift_min_iou=0.5),
    "min IoU 0.2": dict(frame_shift_min_iou=0.2),
    "min IoU 0.1": dict(frame_shift_min_iou=0.1),
    "min pairs 3": dict(frame_shift_min_pairs=3),
    "min IoU 0.2 + significance 2": dict(frame_shift_min_iou=0.2, frame_shift_significance=2.0),
    "min IoU 0.2 + min pairs 3": dict(frame_shift_min_iou=0.2, frame_shift_min_pairs=3),
}
DEFAULT_ROW = "frame shift, a-priori settings"
#: the fourth step on roboflow trackers' ByteTrackTracker (``--host trackers``): the third step's preset, its parts,
#: and the host's own tracking (``host_own_on``)
STEP4_TRACKERS: dict[str, dict | None] = {
    "plus of the third step": dict(host_own_on=""),
    "without VACKF": dict(host_own_on="", vackf=False),
    "frame shift only": dict(host_own_on="", vackf=False, lost_velocity_decay=1.0),
    "host's own (host_own_on)": dict(host_own_on="trackers.ByteTrackTracker"),
}
#: the fifth step's rows: the Mahalanobis bonus (social/mahalanobis.py) added to the shipped ``plus``; the weights
#: are the ones first tried by hand (docs/plus.md says which figures were seen before this screen was written)
STEP5: dict[str, dict | None] = {
    "plus (shipped)": None,
    "mahalanobis 0.1": dict(mahalanobis_weight=0.1),
    "mahalanobis 0.25": dict(mahalanobis_weight=0.25),
    "mahalanobis 0.5": dict(mahalanobis_weight=0.5),
}
#: the fifth step on the other hosts (``--host ultralytics|official``): the shipped preset with the bonus off, and
#: with it on (``mahalanobis_hosts`` "": every host)
STEP5_HOST: dict[str, dict | None] = {
    "plus without the bonus": dict(mahalanobis_weight=0.0),
    "plus with the bonus (0.25)": dict(mahalanobis_hosts=""),
}
#: the eighth step's rows: the velocity process noise of the shipped ``plus`` (hosts' 1/160) lowered
STEP8: dict[str, dict | None] = {
    "plus (shipped)": None,
    **{f"velocity noise 1/{d}": dict(std_weight_velocity=1 / d) for d in (240, 320, 480, 640)},
}
#: the eighth step on the other hosts (``--host ultralytics|official``): the shipped preset and the weight step8 chose
STEP8_HOST: dict[str, dict | None] = {
    "plus (shipped)": None,
    "velocity noise 1/640": dict(std_weight_velocity=1 / 640),
}
#: the tenth step's rows (ByteTrack): the modules for lost tracks, off in the shipped ``plus``, switched on
STEP10: dict[str, dict | None] = {
    "plus (shipped)": None,
    "+ STMP": dict(stmp=True),
    "+ GMCS": dict(gmcs=True),
    "+ GMCS + STMP": dict(gmcs=True, stmp=True),
    "+ re-update": dict(reupdate=True),
}
#: the tenth step on another host (``--host ultralytics``): the shipped preset (the re-update resolved off there by
#: ``reupdate_hosts`` "boxmot") against it with the re-update on that host too
STEP10_HOST: dict[str, dict | None] = {
    "plus (shipped)": None,
    "+ re-update": dict(reupdate_hosts=""),
}
#: the thirteenth step's rows: the detections' measurement noise R scaled (``measurement_noise_scale``; the grid set
#: from benchmarks/results/innovation_stats.md, before any tracking figure of it was read), the last one keeping the
#: ninth step's ratio of velocity noise to R (R x 0.25 and the velocity std / 2)
STEP13: dict[str, dict | None] = {
    "plus (shipped)": None,
    **{f"R x {c:g}": dict(measurement_noise_scale=c) for c in (0.5, 0.25, 0.125)},
    "R x 0.25, velocity noise 1/1280": dict(measurement_noise_scale=0.25, std_weight_velocity=1 / 1280),
}
#: the fourteenth step's rows: the tracklet-confidence term (Hybrid-SORT's idea; social/confidence.py); its
#: second-association rows went with ``confidence_weight_second``, now part of ``confidence_weight``
STEP14: dict[str, dict | None] = {
    "plus (shipped)": None,
    **{f"confidence {w:g}, first association": dict(confidence_weight=w) for w in (0.1, 0.25, 0.5)},
}
#: a diagnostic after the fourteenth step: the shipped ``plus`` with each of its parts removed (the ablation's
#: ``plus_no_*`` rows), for the persistent simulation (``--sim-persistent``), on which ``plus`` lost UAVDT IDF1
STEP14_PARTS: dict[str, dict | None] = {
    "plus (shipped)": None,
    "plus without the frame shift": dict(frame_shift=False),
    "plus without VACKF": dict(vackf=False),
    "plus without the decay": dict(lost_velocity_decay=1.0),
    "plus without the Mahalanobis bonus": dict(mahalanobis_weight=0.0),
    "plus without the velocity noise": dict(std_weight_velocity=1 / 160),
    "plus without the re-update": dict(reupdate=False),
}
#: the fourteenth step on BoT-SORT with camera motion: STEP14's first-association rows (its second is not wired)
STEP14_CMC: dict[str, dict | None] = dict(STEP14)
#: the fifteenth step's second screen (ByteTrack; built after the step15 screens had been read, and after
#: benchmarks/results/tune_plus15/frame_shift_pan.md showed the frame shift missing most moving frames of the
#: panned MOT17-13): each frame's search started from the previous frame's shift (``frame_shift_prior``)
STEP15B: dict[str, dict | None] = {
    "plus (shipped)": None,
    "frame-shift prior": dict(frame_shift_prior=True),
}
#: the fifteenth step's check on another host (``--study step15_host --host ultralytics|official``): the prior alone
STEP15_HOST: dict[str, dict | None] = {k: v for k, v in STEP15B.items() if k in ("plus (shipped)", "frame-shift prior")}
#: studies that also score the MOT17 train half degraded by ``--degrade-dets correlated`` (one draw per seed), and
#: the dataset their rule breaks ties on
CORRELATED_STUDIES = {"step10": "mot17_correlated", "step10_host": "mot17_correlated",
                      "step13": "mot17_correlated",
                      "step14": "mot17_correlated", "step14_cmc": "mot17_correlated",
                      "step14_parts": "mot17_correlated",
                      "step15b": "mot17_correlated", "step15_host": "mot17_correlated"}
#: study -> (changes applied to every row but the None one, rows, the row the rule compares against, title)
STUDIES = {
    "frame_shift": (A_PRIORI, VARIANTS, DEFAULT_ROW, "Frame-shift screen"),
    "step4_trackers": ({}, STEP4_TRACKERS, "plus of the third step",
                       "Fourth-step screen on trackers' ByteTrackTracker"),
    "host_check": ({}, {"plus (shipped)": None}, "plus (shipped)", "Training-data check of the shipped preset"),
    "step5": ({}, STEP5, "plus (shipped)", "Fifth-step screen: Mahalanobis bonus"),
    "step5_host": ({}, STEP5_HOST, "plus without the bonus", "Fifth-step check: the Mahalanobis bonus on this host"),
    "step8": ({}, STEP8, "plus (shipped)", "Eighth-step screen: velocity process noise without camera motion"),
    "step8_host": ({}, STEP8_HOST, "plus (shipped)", "Eighth-step check: the velocity process noise on this host"),
    "step10": ({}, STEP10, "plus (shipped)", "Tenth-step screen: the modules for lost tracks on ByteTrack"),
    "step10_host": ({}, STEP10_HOST, "plus (shipped)", "Tenth-step check: the re-update on this host"),
    "step13": ({}, STEP13, "plus (shipped)", "Thirteenth-step screen: the detections' measurement noise"),
    "step14": ({}, STEP14, "plus (shipped)", "Fourteenth-step screen: the tracklet-confidence term"),
    "step14_parts": ({}, STEP14_PARTS, "plus (shipped)",
                     "Diagnostic after the fourteenth step: the shipped plus with each part removed"),
    "step14_cmc": ({}, STEP14_CMC, "plus (shipped)",
                   "Fourteenth-step screen with camera motion: the tracklet-confidence term"),
    "step15b": ({}, STEP15B, "plus (shipped)",
                "Fifteenth-step second screen: the frame shift started from the previous frame's"),
    "step15_host": ({}, STEP15_HOST, "plus (shipped)", "Fifteenth-step check: the frame-shift prior on this host"),
}


#: ``--sim-persistent``: the simulator overrides every simulated dataset gets (``simulator.PERSISTENT``)
SIM_OVERRIDES: dict = {}


def _data_args(seed: int, degrade: bool | str = False) -> argparse.Namespace:
    return argparse.Namespace(sequences=None, sim_seed=seed, frames=None, data=None, dets=None, gmc=None,
                              simulate_dets=False, degrade_dets=degrade, sim_overrides=dict(SIM_OVERRIDES) or None)


def _correlated_mot17(tracker: str, seed: int, work: Path) -> list:
    """The MOT17 train half degraded by ``--degrade-dets correlated`` on ``seed``, as the dataset
    ``mot17_correlated``."""
    import dataclasses

    (ds,) = build_datasets(["mot17"], "train-half", tracker, _data_args(seed, "correlated"), work)
    return [dataclasses.replace(ds, name="mot17_correlated")]


def _panned_mot17(tracker: str, seed: int, work: Path) -> list:
    """The MOT17 train half seen by a camera that pans (``evaluation.camera_pan``, seed ``seed``), as the dataset
    ``mot17_pan``."""
    import dataclasses

    from socialtrack_plugins.evaluation.camera_pan import PanParams, pan_sequences

    (ds,) = build_datasets(["mot17"], "train-half", tracker, _data_args(seed), work)
    seqs = pan_sequences(ds.sequences, PanParams(seed=seed), work / "mot17_pan_gt")
    return [dataclasses.replace(ds, name="mot17_pan", sequences=seqs)]


def _config(base: SocialTrackConfig, changes: dict | None, common: dict | None = None) -> SocialTrackConfig:
    return base if changes is None else base.replace(**{**(A_PRIORI if common is None else common), **changes})


def choose(mean_hota: dict[str, dict[str, float]], default: str = DEFAULT_ROW, first: str = "mot17",
           variants: dict | None = None) -> str:
    """The choice rule of the module docstring over ``mean_hota[row][dataset]``; returns the chosen row."""
    variants = VARIANTS if variants is None else variants
    ref = mean_hota[default]
    passed = [r for r, m in mean_hota.items() if r != default and variants.get(r, {}) is not None
              and all(m[d] >= ref[d] for d in ref) and any(m[d] > ref[d] + 0.1 for d in ref)]
    if not passed:
        return default
    return max(passed, key=lambda r: (mean_hota[r][first], -list(mean_hota).index(r)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="0,1,2", help="simulator seeds of the UAVDT / DanceTrack subsets")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", required=True, help="markdown file to write")
    ap.add_argument("--chosen-yaml", default=None, help="write the chosen row's configuration here")
    ap.add_argument("--exist-ok", action="store_true")
    ap.add_argument("--study", choices=sorted(STUDIES), default="frame_shift")
    ap.add_argument("--host", choices=("boxmot", "ultralytics", "official", "trackers"), default="boxmot")
    ap.add_argument("--sim-persistent", action="store_true",
                    help="simulated UAVDT / DanceTrack detections whose errors and scores persist along an object "
                         "(evaluation.simulator.PERSISTENT) instead of independent frames")
    ap.add_argument("--correlated-seeds", action="store_true",
                    help="botsort: score the correlated stand-in on every --seeds draw (default: the first only)")
    ap.add_argument("--camera-pan", action="store_true",
                    help="also score the MOT17 train half seen by a camera that pans (evaluation.camera_pan), one "
                         "draw per --seeds seed")
    ap.add_argument("--datasets", default=None,
                    help="comma list: score only these of the study's datasets (mot17, mot17_correlated, uavdt, "
                         "dancetrack, mot17_pan); the rule then reads only them")
    ap.add_argument("--tracker", choices=("bytetrack", "botsort"), default="bytetrack",
                    help="botsort: the MOT17 train half only, with the host's camera-motion compensation")
    args = ap.parse_args(argv)
    out = Path(args.out)
    check_out_dir(out.parent, [out.name, out.with_suffix(".json").name], exist_ok=args.exist_ok,
                  task="frame-shift-screen")
    if args.sim_persistent:
        from socialtrack_plugins.evaluation.simulator import PERSISTENT

        SIM_OVERRIDES.update(PERSISTENT)
    common, variants, default_row, title = STUDIES[args.study]
    base = SocialTrackConfig.preset("plus")
    seeds = [int(x) for x in args.seeds.split(",") if x.strip()]
    data = ["mot17", "uavdt", "dancetrack"] if args.tracker == "bytetrack" else ["mot17"]
    correlated = args.study in CORRELATED_STUDIES
    if correlated:
        data.insert(1, "mot17_correlated")
    if args.camera_pan:
        data.append("mot17_pan")
    if args.datasets:
        keep = [d.strip() for d in args.datasets.split(",") if d.strip()]
        unknown = [d for d in keep if d not in data]
        if unknown:
            ap.error(f"--datasets: {unknown} not among this study's datasets {data}")
        data = [d for d in data if d in keep]
        correlated = correlated and "mot17_correlated" in data
    pan = "mot17_pan" in data
    if args.tracker == "botsort" and not (correlated and args.correlated_seeds) and not pan:
        seeds = seeds[:1]  # real detections: one draw
    # res[seed][row or "baseline"][dataset] = metrics
    res: dict[int, dict[str, dict]] = {}
    t0 = time.perf_counter()
    later = ["uavdt", "dancetrack"] if args.tracker == "bytetrack" else []  # the datasets with several draws
    derived = ("mot17_correlated", "mot17_pan")  # built from the train half per seed, below
    for seed in seeds:
        names = [d for d in data if d not in derived] if seed == seeds[0] else [d for d in later if d in data]
        work = Path(tempfile.mkdtemp(prefix=f"fs-screen-{seed}-"))
        datasets = build_datasets(names, "train-half", args.tracker, _data_args(seed), work) if names else []
        if correlated:
            datasets += _correlated_mot17(args.tracker, seed, work)
            names = [*names, "mot17_correlated"]
        if pan:
            datasets += _panned_mot17(args.tracker, seed, work)
            names = [*names, "mot17_pan"]
        evaluate = T.RunnerEvaluator(args.host, datasets, work / "jobs", workers=args.workers)
        res[seed] = {"baseline": evaluate(None)}
        for row, changes in variants.items():
            res[seed][row] = evaluate(_config(base, changes, common))
            print(f"seed {seed} {row}: " + ", ".join(f"{d} HOTA {res[seed][row][d]['HOTA']:.2f}" for d in names),
                  flush=True)
    rows = ["baseline", *variants]

    def mean(row: str, d: str, k: str) -> float:
        ss = [s for s in seeds if d in res[s][row]]
        return sum(float(res[s][row][d][k]) for s in ss) / len(ss)

    mean_hota = {r: {d: mean(r, d, "HOTA") for d in data} for r in variants}
    first = CORRELATED_STUDIES.get(args.study, "mot17")
    chosen = choose(mean_hota, default_row, first=first if first in data else data[0], variants=variants)
    meta = provenance(None)
    label = {"mot17": "MOT17 train half", "mot17_correlated": f"MOT17 train half, correlated (mean of seeds {seeds})",
             "uavdt": f"UAVDT train (mean of seeds {seeds})",
             "dancetrack": f"DanceTrack train (mean of seeds {seeds})",
             "mot17_pan": f"MOT17 train half, camera pan (mean of seeds {seeds})"}
    lines = [f"# {title} (SocialTrack+, training data only)", "",
             f"- command: python benchmarks/frame_shift_screen.py {' '.join(argv if argv is not None else sys.argv[1:])}",
             f"- commit: {meta['commit']}{' (+ uncommitted changes)' if meta.get('dirty') else ''}",
             f"- machine: {meta['machine']}",
             f"- host: {args.host} "
             f"{'ByteTrack' if args.tracker == 'bytetrack' else 'BoT-SORT with its camera-motion files'}"
             f", official MOT17 settings; split train-half; runtime {time.perf_counter() - t0:.0f} s",
             (f"- base: `SocialTrackConfig.preset(\"plus\")` of the second study (docs/plus.md); a-priori frame-shift "
              f"settings: {', '.join(f'{k}={getattr(base.replace(**A_PRIORI), k)}' for k in sorted(SocialTrackConfig().to_dict()) if k.startswith('frame_shift'))}")
             if args.study == "frame_shift" else
             "- base: the shipped `SocialTrackConfig.preset(\"plus\")` (docs/plus.md); each row adds the settings its "
             "label names",
             "- cells: HOTA / IDF1 / IDSW (the UAVDT and DanceTrack cells: means over the seeds); "
             "d = change against the unpatched host",
             *([f"- simulated detections with persistent errors and scores: `{SIM_OVERRIDES}` "
                "(evaluation.simulator.PERSISTENT); not the datasets of the other screens"] if SIM_OVERRIDES else []),
             ""]
    lines += ["| row | " + " | ".join(label[d] for d in data) + " | " + " | ".join(f"d {d}" for d in data) + " |",
              "|---" * (1 + 2 * len(data)) + "|"]
    for r in rows:
        cells = [f"{mean(r, d, 'HOTA'):.2f} / {mean(r, d, 'IDF1'):.2f} / {mean(r, d, 'IDSW'):.1f}" for d in data]
        deltas = ["–" if r == "baseline" else
                  f"{mean(r, d, 'HOTA') - mean('baseline', d, 'HOTA'):+.2f} / "
                  f"{mean(r, d, 'IDF1') - mean('baseline', d, 'IDF1'):+.2f} / "
                  f"{mean(r, d, 'IDSW') - mean('baseline', d, 'IDSW'):+.1f}" for d in data]
        lines.append(f"| {'**' + r + '**' if r == chosen else r} | " + " | ".join(cells + deltas) + " |")
    if len(data) > 1:
        lines += ["", "Per seed (HOTA; the datasets with several draws):", ""]
        lines += ["| row | " + " | ".join(f"{d} seed {s}" for d in data[1:] for s in seeds) + " |",
                  "|---" * (1 + len(data[1:]) * len(seeds)) + "|"]
        for r in rows:
            lines.append(f"| {r} | " + " | ".join(f"{float(res[s][r][d]['HOTA']):.2f}" for d in data[1:]
                                                  for s in seeds) + " |")
    lines += ["", f"Choice rule (module docstring): **{chosen}**."]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    # the unrounded means the rule read, beside the table
    out.with_suffix(".json").write_text(json.dumps({"chosen": chosen, "mean_hota": mean_hota}, indent=1) + "\n",
                                        encoding="utf-8")
    print(f"wrote {out}; chosen: {chosen}")
    if args.chosen_yaml:
        import yaml

        path = Path(args.chosen_yaml)
        cfg = _config(base, variants[chosen], common)
        head = [f"# {args.study} screen row: {chosen}", f"# table: {out.name}", f"# commit: {meta['commit']}"]
        path.write_text("\n".join(head) + "\n" + yaml.safe_dump(cfg.to_dict(), sort_keys=False), encoding="utf-8")
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
