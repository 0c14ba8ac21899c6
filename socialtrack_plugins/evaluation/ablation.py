"""The MOT17 ablation (paper Tables 3 and 4) and its UAVDT variant (our Table 2): rows, runs, tables, plot.

Rows, for each host tracker (ByteTrack, BoT-SORT): the unpatched host, +VACKF, +VACKF+GMCS, +VACKF+GMCS+STMP (the
paper's four), then each module alone (+GMCS, +STMP; +VACKF alone is the paper's second row). GMCS or STMP without
VACKF runs on VACKF's linear mode (numerically the host's Kalman filter in the 9-state layout; the pseudo-updates
need its ``update_position``), as the adapters decide (``adapters/_common.py`` ``kf_mode``).

Metrics come from TrackEval (HOTA, CLEAR, Identity) on per-sequence result files, combined as TrackEval combines
sequences. Nothing here was tuned on the val half: every SocialTrack hyperparameter is the ``SocialTrackConfig``
default (its docstrings say how each was chosen), unless ``--config`` passes another file, which the outputs record.
"""
from __future__ import annotations

import platform
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple, Sequence

import numpy as np

from .hosts import Emulation, RowSpec
from .protocols import Protocol
from .runner import RowResult

ROWS: tuple[RowSpec, ...] = (
    RowSpec("baseline", "{host}", patched=False),
    RowSpec("vackf", "{host}+VACKF", vackf=True, patched=True),
    RowSpec("vackf_gmcs", "{host}+VACKF+GMCS", vackf=True, gmcs=True, patched=True),
    RowSpec("full", "{host}+VACKF+GMCS+STMP", vackf=True, gmcs=True, stmp=True, patched=True),
    RowSpec("gmcs", "{host}+GMCS", gmcs=True, patched=True),
    RowSpec("stmp", "{host}+STMP", stmp=True, patched=True),
)
ROW_KEYS = tuple(r.key for r in ROWS)
#: the shipped presets' rows (docs/plus.md): ``SocialTrackConfig.preset("plus")`` (or ``--plus-config``) as the host
#: runs it (its adapter's ``PRESET_TABLE``), then with each of its parts removed, and "crossing". The main job runs
#: "plus" beside the paper's rows; select the others with e.g. ``--rows baseline,plus,plus_no_vackf``.
PLUS_ROWS: tuple[RowSpec, ...] = (
    RowSpec("plus", "{host}+plus", patched=True, preset="plus"),
    RowSpec("plus_no_vackf", "{host}+plus-VACKF", patched=True, preset="plus", overrides=(("vackf", False),)),
    RowSpec("plus_no_decay", "{host}+plus-decay", patched=True, preset="plus",
            overrides=(("lost_velocity_decay", 1.0),)),
    RowSpec("plus_no_shift", "{host}+plus-frame_shift", patched=True, preset="plus",
            overrides=(("frame_shift", False),)),
    RowSpec("plus_no_mahalanobis", "{host}+plus-mahalanobis", patched=True, preset="plus",
            overrides=(("mahalanobis_weight", 0.0),)),
    RowSpec("plus_no_velocity_noise", "{host}+plus-velocity_noise", patched=True, preset="plus",
            overrides=(("std_weight_velocity", 1.0 / 160),)),
    RowSpec("plus_no_reupdate", "{host}+plus-reupdate", patched=True, preset="plus",
            overrides=(("reupdate", False),)),
    RowSpec("plus_no_confidence", "{host}+plus-confidence", patched=True, preset="plus",
            overrides=(("confidence_weight", 0.0),)),
    RowSpec("plus_no_detection_box", "{host}+plus-detection_box", patched=True, preset="plus",
            overrides=(("output_detection_box", False),)),
    RowSpec("plus_no_hmiou", "{host}+plus-hmiou", patched=True, preset="plus",
            overrides=(("height_modulated_iou", False),)),
    RowSpec("crossing", "{host}+crossing", patched=True, preset="crossing"),
    # with the sequence's camera motion (BoT-SORT's GMC files) on a host whose protocol has none (ByteTrack on
    # boxmot); on BoT-SORT the same as baseline / plus
    RowSpec("baseline_cmc", "{host}+CMC", patched=False, camera_motion=True),
    RowSpec("plus_cmc", "{host}+plus+CMC", patched=True, preset="plus", camera_motion=True),
)
PLUS_ROW_KEYS = tuple(r.key for r in PLUS_ROWS)
TRACKER_LABELS = {"bytetrack": "ByteTrack", "botsort": "BoT-SORT"}

TABLE_COLUMNS = ("HOTA", "MOTA", "IDF1", "IDR", "IDP", "IDSW")  # the paper's Tables 3/4
EXTRA_COLUMNS = ("MT", "ML", "FP", "FN")
UAVDT_COLUMNS = ("MOTA", "MOTP", "IDF1", "IDSW", "MT", "ML")  # the paper's Table 2

# paper/socialtrack.tex Tables 3 and 4 (YOLOX-X ablation detections, MOT17 half-val); anchors.md
PAPER_MOT17: dict[str, dict[str, dict[str, float]]] = {
    "bytetrack": {
        "baseline": dict(HOTA=68.0, MOTA=76.6, IDF1=79.3, IDR=75.1, IDP=84.1, IDSW=159),
        "vackf": dict(HOTA=68.1, MOTA=76.7, IDF1=79.7, IDR=75.4, IDP=84.4, IDSW=160),
        "vackf_gmcs": dict(HOTA=68.4, MOTA=76.7, IDF1=80.2, IDR=75.9, IDP=85.0, IDSW=156),
        "full": dict(HOTA=68.3, MOTA=76.7, IDF1=80.4, IDR=76.1, IDP=85.3, IDSW=139),
    },
    "botsort": {
        "baseline": dict(HOTA=69.1, MOTA=78.3, IDF1=81.4, IDR=76.9, IDP=86.5, IDSW=140),
        "vackf": dict(HOTA=69.1, MOTA=78.4, IDF1=81.4, IDR=76.9, IDP=86.5, IDSW=140),
        "vackf_gmcs": dict(HOTA=69.3, MOTA=78.4, IDF1=81.7, IDR=76.9, IDP=87.0, IDSW=123),
        "full": dict(HOTA=69.4, MOTA=78.4, IDF1=82.2, IDR=77.4, IDP=87.6, IDSW=122),
    },
}
# paper Table 2 (UAVDT, the authors' own SOFEPNet detector; not comparable with simulated detections)
PAPER_UAVDT = {
    "baseline": dict(MOTA=62.5, MOTP=76.0, IDF1=74.1, IDSW=319, MT=645, ML=174),  # "+SOFEPNet" row
    "vackf": dict(MOTA=63.2, MOTP=76.1, IDF1=74.7, IDSW=304, MT=663, ML=170),
    "vackf_gmcs": dict(MOTA=64.2, MOTP=76.2, IDF1=75.4, IDSW=286, MT=689, ML=169),
    "full": dict(MOTA=64.6, MOTP=76.3, IDF1=76.1, IDSW=276, MT=702, ML=170),
}


# anchors.md "Measured on this kind of machine" (TrackEval 1.3.0, same detections, official ByteTrack settings)
ANCHOR_ROWS = {
    "official ByteTrack code (new tracks at thresh+0.1)": dict(HOTA=67.80, MOTA=77.79, IDF1=79.89, IDR=74.91,
                                                               IDP=85.59, IDSW=170),
    "ultralytics 8.4.190 BYTETracker (new 0.7)": dict(HOTA=67.65, MOTA=77.78, IDF1=79.66, IDR=74.95, IDP=85.00,
                                                      IDSW=180),
    "boxmot 25.0.0 ByteTrack (new tracks at thresh)": dict(HOTA=67.50, MOTA=77.95, IDF1=79.28, IDR=74.75,
                                                           IDP=84.39, IDSW=203),
}
# (host, tracker, Emulation kwargs, label, anchor row it should reproduce or None)
BASELINE_CHECKS = (
    ("boxmot", "bytetrack", dict(new_tracks="host"), "boxmot ByteTrack, new tracks at track_thresh (host)",
     "boxmot 25.0.0 ByteTrack (new tracks at thresh)"),
    ("boxmot", "bytetrack", dict(new_tracks="official", iou="official"),
     "boxmot ByteTrack, new tracks +0.1 and +1-pixel IoU", "official ByteTrack code (new tracks at thresh+0.1)"),
    ("boxmot", "botsort", dict(cmc="official"), "boxmot BotSort with BoT-SORT's kron(I4,R) camera motion", None),
    ("boxmot", "botsort", dict(iou="official"), "boxmot BotSort with +1-pixel IoU", None),
    ("ultralytics", "bytetrack", dict(), "ultralytics BYTETracker", "ultralytics 8.4.190 BYTETracker (new 0.7)"),
)


#: the rows of the main job (``--rows`` not given): the paper's, then "plus"
DEFAULT_ROW_KEYS = (*ROW_KEYS, "plus")


def select_rows(keys: Sequence[str] | None) -> list[RowSpec]:
    """The rows named by ``keys`` in table order (paper rows, then plus rows); ``None`` / empty:
    ``DEFAULT_ROW_KEYS``."""
    if not keys:
        keys = DEFAULT_ROW_KEYS
    known = ROW_KEYS + PLUS_ROW_KEYS
    unknown = [k for k in keys if k not in known]
    if unknown:
        raise ValueError(f"unknown row(s) {unknown}; known: {list(known)}")
    return [r for r in (*ROWS, *PLUS_ROWS) if r.key in keys]


def peer_rows(names: Sequence[str] | None) -> list[RowSpec]:
    """``--peers``: a row ``peer-<name>`` for each boxmot motion-only tracker named (``hosts.PEERS``, in the order
    given, duplicates once); ``ValueError`` naming the known ones for any other name, or when boxmot is missing."""
    from .hosts import PEER_LABELS, PEERS

    names = list(dict.fromkeys(names or ()))
    unknown = [n for n in names if n not in PEERS]
    if unknown:
        raise ValueError(f"unknown peer(s) {unknown}; known: {list(PEERS)}")
    if names:
        import importlib.util

        if importlib.util.find_spec("boxmot") is None:
            raise ValueError("--peers runs boxmot trackers: boxmot is not installed (pip install boxmot)")
    return [RowSpec(f"peer-{n}", f"{PEER_LABELS[n]} (boxmot peer)", peer=n) for n in names]


def peer_groups(protocols: dict[str, Protocol]) -> dict[str, str]:
    """tracker -> the tracker whose peer jobs its table shows: one run of the peers per distinct output filter
    (``min_box_area``, ``max_aspect_ratio``, ``skip_empty_frames``) among the tables, so each table's peer rows
    are scored under that table's own filter, and tables with the same filter share one run."""
    out: dict[str, str] = {}
    first: dict[tuple, str] = {}
    for t, p in protocols.items():
        key = (p.min_box_area, p.max_aspect_ratio, p.skip_empty_frames)
        out[t] = first.setdefault(key, t)
    return out


OFFLINE_SOURCES = ("baseline", "full", "plus")
"""Rows that ``--postprocess`` repeats with offline interpolation."""


def offline_rows(rows: Sequence[RowSpec], method: str) -> list[RowSpec]:
    """Offline copies (key ``<key>_<method>``, label marked "offline") of the selected rows among
    ``OFFLINE_SOURCES``: the same tracker output, interpolated before scoring."""
    import dataclasses

    if method not in ("linear", "gsi"):
        raise ValueError(f"postprocess must be 'linear' or 'gsi'; got {method!r}")
    return [dataclasses.replace(r, key=f"{r.key}_{method}", label=f"{r.label} + {method.upper()} (offline)",
                                postprocess=method) for r in rows if r.key in OFFLINE_SOURCES]


class PresetRowConfig(NamedTuple):
    """A preset row's settings: the preset's config (or ``--plus-config``), which the runner resolves for its host
    with the adapter's ``effective_config``, and the row's changes applied after that."""

    config: Any
    changes: dict


def row_config(row: RowSpec, base: Any = None, plus: Any = None):
    """The settings of a patched row. Paper rows: the ``SocialTrackConfig`` ``base`` (config / dict / YAML path /
    None: the paper's defaults) with the row's toggles. Preset rows: a :class:`PresetRowConfig` of ``plus`` (config
    / YAML path / preset name; e.g. ``--plus-config``) if given, else the row's preset, with the row's overrides and
    ``base``'s ``stmp_weights`` (so a UAVDT run keeps its STMP weights) as changes. ``plus`` replaces the "plus"
    preset only (not "crossing")."""
    from socialtrack_plugins.config import SocialTrackConfig

    cfg = SocialTrackConfig.coerce("paper" if base is None else base)
    if row.preset is None:
        return cfg.replace(vackf=row.vackf, gmcs=row.gmcs, stmp=row.stmp)
    preset = SocialTrackConfig.coerce(plus) if plus is not None and row.preset == "plus" else \
        SocialTrackConfig.preset(row.preset)
    changes = dict(row.overrides)
    if cfg.stmp_weights != preset.stmp_weights:
        changes["stmp_weights"] = cfg.stmp_weights
    return PresetRowConfig(preset, changes)


# ------------------------------------------------------------------------------------------------------------------
# provenance
# ------------------------------------------------------------------------------------------------------------------
def provenance(argv: Sequence[str] | None = None) -> dict[str, Any]:
    root = Path(__file__).resolve().parents[2]

    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, timeout=10).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ""

    import os

    from socialtrack_plugins.provenance import cpu_model

    cpu = cpu_model()
    versions = {}
    for mod in ("numpy", "torch", "boxmot", "ultralytics", "trackeval"):
        try:
            versions[mod] = __import__(mod).__version__
        except Exception:  # noqa: BLE001 - a missing optional host is fine here
            versions[mod] = None
    import socialtrack_plugins.kernels as kernels

    return {
        "kernels": kernels.describe(),
        "command": "socialtrack " + " ".join(argv) if argv is not None else None,
        "commit": git("rev-parse", "--short", "HEAD"),
        "dirty": bool(git("status", "--porcelain", "--untracked-files=no")),
        "date_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
        "machine": f"{platform.system()} {platform.machine()}, {os.cpu_count()} CPUs ({cpu})",
        "python": platform.python_version(),
        "versions": versions,
    }


# ------------------------------------------------------------------------------------------------------------------
# tables
# ------------------------------------------------------------------------------------------------------------------
SPEED_NOTE = ("No speed figures: the jobs ran in parallel worker processes sharing the machine's cores, so a row's "
              "tracker FPS measured here is noise, not a comparison between rows; `socialtrack speed` measures "
              "tracker-only FPS of each row beside the unpatched host in one run.")
"""Printed under the ablation tables and recorded as the results JSON's ``speed`` (which has no per-row FPS)."""


def _fmt(key: str, v: float | None) -> str:
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return "–"
    if key in ("IDSW", "MT", "ML", "FP", "FN", "Frag"):
        return f"{int(round(v))}"
    return f"{v:.2f}"


def _fmt_paper(key: str, v: float | None) -> str:
    if v is None:
        return ""
    return f"{int(v)}" if key in ("IDSW", "MT", "ML") else f"{v:.1f}"


@dataclass
class TrackerTable:
    tracker: str  # "bytetrack" | "botsort"
    rows: list[RowResult]


def markdown_table(table: TrackerTable, *, host: str, paper: dict | None, columns: Sequence[str] = TABLE_COLUMNS,
                   extra: Sequence[str] = EXTRA_COLUMNS, fired: bool = True) -> str:
    """Our numbers with the paper's in parentheses (where the paper has the row), plus extra columns. No speed
    column: the jobs ran in parallel workers sharing the cores, so per-row FPS are not comparable
    (``SPEED_NOTE``; ``socialtrack speed`` measures them side by side)."""
    label = TRACKER_LABELS.get(table.tracker, table.tracker)
    head = ["Method", *columns, *extra]
    if fired:
        head += ["GMCS / STMP fired"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    base = next((r for r in table.rows if r.row.key == "baseline"), None)
    for r in table.rows:
        name = r.row.label.format(host=label)
        p = (paper or {}).get(r.row.key)
        cells = [name]
        for c in columns:
            v = r.summary.get(c)
            s = _fmt(c, v)
            if p is not None and c in p:
                s += f" ({_fmt_paper(c, p[c])})"
            cells.append(s)
        cells += [_fmt(c, r.summary.get(c)) for c in extra]
        if fired:
            st = r.stats or {}
            cells.append(f"{st.get('gmcs', 0)} / {st.get('stmp', 0)}" if r.row.patched else "–")
        lines.append("| " + " | ".join(cells) + " |")
    if base is not None:
        full = next((r for r in table.rows if r.row.key == "full"), None)
        if full is not None:
            d_idf1 = full.summary["IDF1"] - base.summary["IDF1"]
            d_hota = full.summary["HOTA"] - base.summary["HOTA"]
            d_idsw = full.summary["IDSW"] - base.summary["IDSW"]
            lines.append("")
            lines.append(f"Full SocialTrack vs {label} ({host}): IDF1 {d_idf1:+.2f}, HOTA {d_hota:+.2f}, IDSW {d_idsw:+d}"
                         + (f"; paper: IDF1 {paper['full']['IDF1'] - paper['baseline']['IDF1']:+.1f}, "
                            f"HOTA {paper['full']['HOTA'] - paper['baseline']['HOTA']:+.1f}, "
                            f"IDSW {int(paper['full']['IDSW'] - paper['baseline']['IDSW']):+d}" if paper else ""))
    return "\n".join(lines)


def preset_table(table: TrackerTable, *, host: str) -> str:
    """Markdown: the unpatched host and every row that is not a paper row (the presets' rows, peers), with HOTA,
    IDF1, IDSW and their change against the host."""
    label = TRACKER_LABELS.get(table.tracker, table.tracker)
    base = next((r for r in table.rows if r.row.key == "baseline"), None)
    others = [r for r in table.rows if r.row.key not in ROW_KEYS]
    lines = ["| Method | HOTA | IDF1 | IDSW | HOTA vs host | IDF1 vs host | IDSW vs host |", "|---|---|---|---|---|---|---|"]
    for r in ([base] if base is not None else []) + others:
        sm = r.summary
        cells = [r.row.label.format(host=label), _fmt("HOTA", sm.get("HOTA")), _fmt("IDF1", sm.get("IDF1")),
                 _fmt("IDSW", sm.get("IDSW"))]
        if base is None or r is base:
            cells += ["–"] * 3
        else:
            b = base.summary
            cells += [f"{sm['HOTA'] - b['HOTA']:+.2f}", f"{sm['IDF1'] - b['IDF1']:+.2f}", f"{int(sm['IDSW'] - b['IDSW']):+d}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def effective_settings_lines(tables: Sequence[TrackerTable]) -> list[str]:
    """Markdown lines: per tracker and patched row, the settings its trackers ran (``tracker.socialtrack.config``)
    that differ from the paper's defaults."""
    from socialtrack_plugins.config import SocialTrackConfig

    paper = SocialTrackConfig().to_dict()
    lines = []
    for t in tables:
        label = TRACKER_LABELS.get(t.tracker, t.tracker)
        for r in t.rows:
            if not r.row.patched or r.config is None:
                continue
            diff = {k: v for k, v in r.config.items() if paper.get(k) != v}
            text = ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}" for k, v in diff.items())
            lines.append(f"- {r.row.label.format(host=label)}: {text or 'the paper defaults'}")
    return lines


def per_sequence_table(table: TrackerTable, keys: Sequence[str] = ("IDF1", "HOTA", "IDSW")) -> str:
    """IDF1 / HOTA / IDSW per sequence and row; the GMCS/STMP counts per sequence for patched rows."""
    seqs = sorted({s for r in table.rows for s in r.per_seq})
    label = TRACKER_LABELS.get(table.tracker, table.tracker)
    head = ["row"] + [s.replace("-FRCNN", "") for s in seqs]
    lines = []
    for key in keys:
        lines.append(f"**{key}**")
        lines.append("")
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for r in table.rows:
            cells = [r.row.label.format(host=label)] + [_fmt(key, r.per_seq.get(s, {}).get(key)) for s in seqs]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    patched = [r for r in table.rows if r.row.patched and r.per_seq_stats]
    if patched:
        lines.append("**GMCS / STMP / none pseudo-update decisions per sequence** (track-frames)")
        lines.append("")
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for r in patched:
            cells = [r.row.label.format(host=label)]
            for s in seqs:
                st = r.per_seq_stats.get(s, {})
                cells.append(f"{st.get('gmcs', 0)}/{st.get('stmp', 0)}/{st.get('none', 0)}")
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def results_json(tables: Sequence[TrackerTable], *, host: str, protocols: dict[str, Protocol], emulation: Emulation,
                 config: Any, meta: dict, extra: dict | None = None) -> dict:
    out = {
        "meta": meta,
        "host": host,
        "emulation": emulation.to_dict(),
        "protocols": {k: p.to_dict() for k, p in protocols.items()},
        "config": config,
        "speed": SPEED_NOTE,
        "trackers": {},
    }
    for t in tables:
        out["trackers"][t.tracker] = [
            {
                "row": r.row.to_dict(),
                "label": r.row.label.format(host=TRACKER_LABELS.get(t.tracker, t.tracker)),
                "summary": r.summary,
                "per_sequence": r.per_seq,
                "frames": r.frames,
                "socialtrack_stats": r.stats,
                "socialtrack_stats_per_sequence": r.per_seq_stats,
                "effective_config": r.config,
            }
            for r in t.rows
        ]
    if extra:
        out.update(extra)
    return out


def plot_deltas(tables: Sequence[TrackerTable], path: str | Path, *, paper: dict | None = None,
                title: str = "Per-row change vs the unpatched host") -> None:
    """PNG: for each host tracker, bars of (row - baseline) for IDF1, HOTA, MOTA (left axis) and IDSW (right panel);
    the paper's deltas as black markers where the paper has the row."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(tables)
    fig, axes = plt.subplots(n, 2, figsize=(12, 3.6 * n), squeeze=False, gridspec_kw={"width_ratios": [3, 1.3]})
    metrics = ("IDF1", "HOTA", "MOTA")
    colors = ("tab:blue", "tab:orange", "tab:green")
    for i, t in enumerate(tables):
        base = next((r for r in t.rows if r.row.key == "baseline"), None)
        if base is None:
            continue
        rows = [r for r in t.rows if r.row.key != "baseline"]
        label = TRACKER_LABELS.get(t.tracker, t.tracker)
        names = [r.row.label.format(host="").lstrip("+") or r.row.key for r in rows]
        x = np.arange(len(rows))
        ax = axes[i, 0]
        width = 0.26
        for j, (m, c) in enumerate(zip(metrics, colors)):
            d = [r.summary[m] - base.summary[m] for r in rows]
            ax.bar(x + (j - 1) * width, d, width, label=f"Δ{m}", color=c)
            if paper and t.tracker in paper:
                p = paper[t.tracker]
                for k, r in enumerate(rows):
                    if r.row.key in p and "baseline" in p:
                        ax.plot(x[k] + (j - 1) * width, p[r.row.key][m] - p["baseline"][m], "k_", ms=12, mew=2)
        ax.axhline(0, color="grey", lw=0.8)
        ax.set_xticks(x, names, rotation=15, fontsize=8)
        ax.set_ylabel("points")
        ax.set_title(f"{label}: Δ vs baseline (IDF1 {base.summary['IDF1']:.2f}, HOTA {base.summary['HOTA']:.2f})"
                     + ("; black: paper" if paper else ""), fontsize=9)
        ax.legend(fontsize=8, ncol=3)
        ax2 = axes[i, 1]
        d = [r.summary["IDSW"] - base.summary["IDSW"] for r in rows]
        ax2.bar(x, d, 0.6, color=["tab:red" if v > 0 else "tab:purple" for v in d])
        if paper and t.tracker in paper:
            p = paper[t.tracker]
            for k, r in enumerate(rows):
                if r.row.key in p:
                    ax2.plot(x[k], p[r.row.key]["IDSW"] - p["baseline"]["IDSW"], "k_", ms=12, mew=2)
        ax2.axhline(0, color="grey", lw=0.8)
        ax2.set_xticks(x, names, rotation=30, fontsize=7)
        ax2.set_title(f"ΔIDSW (baseline {int(base.summary['IDSW'])})", fontsize=9)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    from socialtrack_plugins.cmdline import atomic_path

    with atomic_path(path) as tmp:  # whole or not at all: an interrupted run keeps the earlier plot
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
