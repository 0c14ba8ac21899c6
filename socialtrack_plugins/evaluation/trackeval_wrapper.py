"""TrackEval (the MOTChallenge reference evaluator, 1.3.0) behind three small functions.

* :func:`evaluate_sequence` scores one result file against one ground-truth sequence and returns TrackEval's raw
  per-sequence metric dictionaries (HOTA, CLEAR, Identity), so sequences can be scored in parallel worker processes;
* :func:`combine_sequences` merges per-sequence raw results exactly as ``trackeval.Evaluator`` does for its
  ``COMBINED_SEQ`` entry (each metric's own ``combine_sequences``);
* :func:`summarize` turns raw results into the flat numbers of the tables (percentages as TrackEval prints them);
* :func:`evaluate_folder` is the plain ``trackeval.Evaluator`` call on a whole results folder, the independent
  reference the tests compare the per-sequence path against.

Layout TrackEval expects (``SKIP_SPLIT_FOL=True``): ``<gt_folder>/<seq>/gt/gt.txt`` (+ ``seqinfo.ini``) and
``<trackers_folder>/<tracker>/data/<seq>.txt``. Preprocessing is TrackEval's MOTChallenge one (``DO_PREPROC``):
tracker boxes matched to distractor GT classes are removed, only class 1 (pedestrian) rows with consider-flag 1 are
evaluated. UAVDT ground truth converted to ``frame,id,x,y,w,h,1,1,-1`` passes through it unchanged.
"""
from __future__ import annotations

import contextlib
import io
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

METRIC_NAMES = ("HOTA", "CLEAR", "Identity")

# flat key -> (metric class, field, scale) ; HOTA fields are arrays over the 19 alpha thresholds -> mean
_FIELDS: dict[str, tuple[str, str, float]] = {
    "HOTA": ("HOTA", "HOTA", 100.0),
    "DetA": ("HOTA", "DetA", 100.0),
    "AssA": ("HOTA", "AssA", 100.0),
    "MOTA": ("CLEAR", "MOTA", 100.0),
    "MOTP": ("CLEAR", "MOTP", 100.0),
    "IDF1": ("Identity", "IDF1", 100.0),
    "IDR": ("Identity", "IDR", 100.0),
    "IDP": ("Identity", "IDP", 100.0),
    "IDSW": ("CLEAR", "IDSW", 1.0),
    "MT": ("CLEAR", "MT", 1.0),
    "ML": ("CLEAR", "ML", 1.0),
    "FP": ("CLEAR", "CLR_FP", 1.0),
    "FN": ("CLEAR", "CLR_FN", 1.0),
    "Frag": ("CLEAR", "Frag", 1.0),
}
SUMMARY_KEYS = tuple(_FIELDS)
INTEGER_KEYS = ("IDSW", "MT", "ML", "FP", "FN", "Frag")


def _metrics():
    import trackeval

    return {
        "HOTA": trackeval.metrics.HOTA({"PRINT_CONFIG": False}),
        "CLEAR": trackeval.metrics.CLEAR({"PRINT_CONFIG": False, "THRESHOLD": 0.5}),
        "Identity": trackeval.metrics.Identity({"PRINT_CONFIG": False, "THRESHOLD": 0.5}),
    }


def _dataset_config(gt_folder: Path, trackers_folder: Path, trackers: Sequence[str], seq_info: Mapping[str, int],
                    benchmark: str) -> dict[str, Any]:
    return {
        "GT_FOLDER": str(gt_folder),
        "TRACKERS_FOLDER": str(trackers_folder),
        "OUTPUT_FOLDER": None,
        "TRACKERS_TO_EVAL": list(trackers),
        "CLASSES_TO_EVAL": ["pedestrian"],
        "BENCHMARK": benchmark,
        "SPLIT_TO_EVAL": "train",
        "INPUT_AS_ZIP": False,
        "PRINT_CONFIG": False,
        "DO_PREPROC": True,
        "TRACKER_SUB_FOLDER": "data",
        "OUTPUT_SUB_FOLDER": "",
        "SEQ_INFO": {k: int(v) for k, v in seq_info.items()},
        "SKIP_SPLIT_FOL": True,
    }


def _check_layout(gt_folder: Path, trackers_folder: Path, tracker: str, seqs: Sequence[str]) -> None:
    for seq in seqs:
        gt = gt_folder / seq / "gt" / "gt.txt"
        if not gt.is_file():
            raise FileNotFoundError(f"ground truth for {seq!r} not found at {gt} (expected <gt_folder>/<seq>/gt/gt.txt)")
        res = trackers_folder / tracker / "data" / f"{seq}.txt"
        if not res.is_file():
            raise FileNotFoundError(
                f"tracker result for {seq!r} not found at {res} (expected <trackers_folder>/<tracker>/data/<seq>.txt)"
            )


def evaluate_sequence(gt_folder: str | Path, trackers_folder: str | Path, tracker: str, seq: str, seq_length: int,
                      *, benchmark: str = "MOT17") -> dict[str, dict[str, Any]]:
    """TrackEval's raw results for one sequence: ``{"HOTA": {...}, "CLEAR": {...}, "Identity": {...}}``.

    ``seq_length`` is the number of frames TrackEval iterates (the seqinfo ``seqLength`` of the evaluated span).
    """
    import trackeval

    gt_folder, trackers_folder = Path(gt_folder), Path(trackers_folder)
    if int(seq_length) < 1:
        raise ValueError(f"seq_length must be >= 1; got {seq_length!r}")
    _check_layout(gt_folder, trackers_folder, tracker, [seq])
    with contextlib.redirect_stdout(io.StringIO()):
        ds = trackeval.datasets.MotChallenge2DBox(
            _dataset_config(gt_folder, trackers_folder, [tracker], {seq: seq_length}, benchmark)
        )
        raw = ds.get_raw_seq_data(tracker, seq)
        data = ds.get_preprocessed_seq_data(raw, "pedestrian")
        return {name: m.eval_sequence(data) for name, m in _metrics().items()}


def combine_sequences(per_seq: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> dict[str, dict[str, Any]]:
    """Combine ``{seq: evaluate_sequence(...)}`` as TrackEval's Evaluator builds ``COMBINED_SEQ``."""
    if not per_seq:
        raise ValueError("combine_sequences needs at least one sequence")
    metrics = _metrics()
    return {name: m.combine_sequences({s: r[name] for s, r in per_seq.items()}) for name, m in metrics.items()}


def summarize(res: Mapping[str, Mapping[str, Any]]) -> dict[str, float]:
    """Flat table numbers from raw results: HOTA/DetA/AssA (mean over alphas), MOTA, MOTP, IDF1, IDR, IDP in percent;
    IDSW, MT, ML, FP, FN, Frag as integers."""
    out: dict[str, float] = {}
    for key, (metric, field, scale) in _FIELDS.items():
        v = res[metric][field]
        v = float(np.mean(v)) * scale
        out[key] = int(round(v)) if key in INTEGER_KEYS else v
    return out


def evaluate_folder(gt_folder: str | Path, trackers_folder: str | Path, tracker: str, seq_info: Mapping[str, int],
                    *, benchmark: str = "MOT17") -> dict[str, dict[str, dict[str, Any]]]:
    """A plain ``trackeval.Evaluator`` run on one tracker folder; returns ``{seq | "COMBINED_SEQ": raw results}``."""
    import trackeval

    gt_folder, trackers_folder = Path(gt_folder), Path(trackers_folder)
    _check_layout(gt_folder, trackers_folder, tracker, list(seq_info))
    eval_config = {
        "USE_PARALLEL": False,
        "PRINT_RESULTS": False,
        "PRINT_ONLY_COMBINED": False,
        "PRINT_CONFIG": False,
        "TIME_PROGRESS": False,
        "DISPLAY_LESS_PROGRESS": True,
        "OUTPUT_SUMMARY": False,
        "OUTPUT_EMPTY_CLASSES": False,
        "OUTPUT_DETAILED": False,
        "PLOT_CURVES": False,
        "BREAK_ON_ERROR": True,
        "LOG_ON_ERROR": None,
    }
    with contextlib.redirect_stdout(io.StringIO()):
        evaluator = trackeval.Evaluator(eval_config)
        ds = trackeval.datasets.MotChallenge2DBox(
            _dataset_config(gt_folder, trackers_folder, [tracker], seq_info, benchmark)
        )
        metrics = list(_metrics().values())
        results, _ = evaluator.evaluate([ds], metrics)
    per = results["MotChallenge2DBox"][tracker]
    return {seq: {m: per[seq]["pedestrian"][m] for m in METRIC_NAMES} for seq in per}
