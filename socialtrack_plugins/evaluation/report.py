"""Write the ablation outputs: ``<stem>.md`` (tables in the paper's layout, paper figures beside ours, per-sequence
breakdown, GMCS/STMP counts, identity-switch comparison), ``<stem>.json`` (everything) and ``<stem>.png`` (deltas)."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

from socialtrack_plugins.cmdline import atomic_write_text

from . import ablation as A
from .hosts import Emulation
from .protocols import Protocol

HOST_NOTES = {
    "boxmot": [
        "boxmot 25 ByteTrack starts tracks at `det_thresh = track_thresh` (0.6); the official code at +0.1. "
        "`--new-tracks official` (default) sets the instance's `det_thresh` to 0.7 after construction (read only when "
        "new tracks start, kept by `reset()`).",
        "boxmot computes IoU without the official \"+1 pixel\" convention (cython_bbox). `--iou official` gives boxmot "
        "trackers a +1-pixel IoU; with it and `--new-tracks official` the unpatched boxmot ByteTrack reproduces the "
        "official ByteTrack code's TrackEval figures exactly (67.80 / 77.79 / 79.89 / 74.91 / 85.59 / 170, the "
        "anchors' row). Default off (the host's own geometry).",
        "boxmot BotSort fuses the score into the first association only with `fuse_first_associate=True` (passed); "
        "no ReID (`use_embeddings=False`); its camera-motion step maps box corners (boxmot's own semantics, which the "
        "boxmot adapter keeps for 9-state tracks) instead of BoT-SORT's `kron(I4, R)`; `--cmc official` switches the "
        "unpatched host and the patched rows to the latter. The warps come from BoT-SORT's precomputed MOT17_ablation files (FileCMC).",
        "Official BoT-SORT also outputs tracks that are not yet activated (their first frame); boxmot does not. "
        "`--unconfirmed official` emulates it (measured on the unpatched BotSort: IDF1 unchanged, more IDSW), default "
        "off.",
    ],
    "ultralytics": [
        "ultralytics takes first-stage detections with `score >= track_high_thresh` (official: `>`); scores are "
        "stored at 0.01 precision, so detections scored exactly 0.60 differ.",
        "ultralytics' BOTSORT camera motion uses `|R|` for the box extents; the warps come from BoT-SORT's files "
        "(FileCMC, with a 1x1 dummy image because BOTSORT only runs GMC when an image is passed).",
        "No +1-pixel IoU; outputs activated tracks only.",
    ],
    "official": [
        "The official ByteTrack / BoT-SORT code patched with `adapters.official`; when that code is not importable "
        "(neither repository is installable), the in-repo stand-in of its module layout and `update()` call order "
        "(`tests/adapters/official_standin`, written for the tests; its README says what it reproduces). The line "
        "below names which ran.",
        "BoT-SORT gets the precomputed MOT17_ablation warps as its `gmc` object (FileCMC, what its "
        "`GMC(method=\"file\")` reads line by line); no ReID.",
    ],
    "trackers": [
        "roboflow trackers 2.6: the official settings map as in `adapters.trackers.PROTOCOL_MAPPING` "
        "(first stage `score >= 0.6`, new tracks at `>= 0.7`, `minimum_consecutive_frames=2`, the per-sequence "
        "`lost_track_buffer`; the runner drops detections with score <= 0.1, ByteTrackTracker having no low floor).",
        "ByteTrackTracker cannot match: no score fusion in the first association (IoU >= 1 - 0.9 = 0.1 instead of "
        "IoU * score >= 0.1), one IoU threshold (0.1) for both stages (official second stage: IoU >= 0.5), lost "
        "tracks in the second stage, no separate unconfirmed stage, no first-frame activation; its filter runs on "
        "corners with constant noise (R = 0.1 I, Q = 0.01 I), not ByteTrack's scale-aware xyah noise.",
        "BoTSORTTracker matches the official thresholds (fused 0.2, second 0.5, unconfirmed 0.3); its camera motion "
        "(the same GMC files, FileCMC with a 1x1 dummy image) moves the box centre and velocity only, not the sizes.",
        "Both output the matched *detection* boxes (not the Kalman state) of confirmed tracks; no +1-pixel IoU.",
    ],
}


def _protocol_lines(protocols: dict[str, Protocol]) -> list[str]:
    out = []
    for name, p in protocols.items():
        bo = ", ".join(f"{k}: {v}" for k, v in p.buffer_overrides.items())
        out.append(
            f"- **{A.TRACKER_LABELS.get(name, name)}**: high {p.track_high_thresh}, low {p.track_low_thresh}, new "
            f"{p.new_track_thresh}, match {p.match_thresh}, buffer {p.track_buffer}" + (f" ({bo})" if bo else "")
            + f", output kept if w*h > {p.min_box_area:g}"
            + (f" and not w/h > {p.max_aspect_ratio}" if p.max_aspect_ratio else "")
            + (", frames without detections skipped" if p.skip_empty_frames else "")
            + (", camera motion from the precomputed BoT-SORT GMC files" if p.camera_motion else "")
            + ", no ReID."
        )
    return out


def _fired_lines(tables: Sequence[A.TrackerTable]) -> list[str]:
    lines = ["| host | row | track-frames: GMCS | STMP | none | frames | GMCS per frame | STMP per frame |",
             "|---|---|---|---|---|---|---|---|"]
    for t in tables:
        label = A.TRACKER_LABELS.get(t.tracker, t.tracker)
        for r in t.rows:
            if not r.row.patched:
                continue
            st = r.stats or {}
            fr = st.get("frames", 0) or r.frames
            g, s, n = st.get("gmcs", 0), st.get("stmp", 0), st.get("none", 0)
            lines.append(f"| {label} | {r.row.label.format(host=label)} | {g} | {s} | {n} | {fr} | "
                         f"{g / fr if fr else 0:.2f} | {s / fr if fr else 0:.2f} |")
    return lines


def data_name(meta: dict, uavdt: bool = False) -> str:
    """What the run's tables are about, for their titles: "MOT17 val half", "UAVDT test (simulated detections)",
    "DanceTrack train subset (simulated detections)", or for ``--dataset mot`` the last two parts of the ``--data``
    folder (``../shared/data/DanceTrack/val_a`` -> "DanceTrack/val_a"), with how its detections were made if not
    read from the files."""
    ds = meta.get("dataset", "uavdt" if uavdt else "mot17")
    if uavdt or ds == "uavdt":
        name = f"UAVDT {meta.get('uavdt_split', 'test')}"
    elif ds == "mot17":
        name = "MOT17 " + {"val-half": "val half", "train-half": "train half"}.get(meta.get("split", "val-half"),
                                                                                   str(meta.get("split")))
    elif ds == "dancetrack" and meta.get("data", "").startswith("bundled"):
        name = "DanceTrack train subset"
    else:
        parts = Path(str(meta.get("data") or ds)).parts
        name = "/".join(parts[-2:]) if len(parts) >= 2 and parts[-2] not in ("/", "..", ".") else parts[-1]
    if meta.get("simulator"):
        name += " (simulated detections)"
    elif meta.get("degraded_detections"):
        name += " (degraded detections)"
    return name


def table_title(tracker: str, host: str, meta: dict, uavdt: bool = False) -> str:
    """A tracker's table heading. The paper's names ("Table 3" ByteTrack, "Table 4" BoT-SORT) only on the MOT17
    val half, the paper's data (a partial run there included: the report says it is partial); any other data:
    "<tracker> on <data name> (<host>)"."""
    label = A.TRACKER_LABELS.get(tracker, tracker)
    paper_data = (not uavdt and meta.get("dataset", "mot17") == "mot17"
                  and meta.get("split", "val-half") == "val-half")
    num = {"bytetrack": "Table 3", "botsort": "Table 4"}.get(tracker) if paper_data else None
    if num:
        return f"{num}: {label} ({host})"
    return f"{label} on {data_name(meta, uavdt)} ({host})"


def _peer_lines(peers: dict | None) -> list[str]:
    """The ``--peers`` rows' settings (``meta["peers"]``)."""
    if not peers:
        return []
    from .hosts import PEER_LABELS, PEERS

    lines = ["## Peer rows (boxmot 25 motion-only trackers, `--peers`)", "",
             "Rows `peer-<name>`: boxmot's own tracker, built by `boxmot.create_tracker(TrackerSpec(name, options))`, "
             "at boxmot's default settings (its tracker YAML: detection thresholds, ages, association) with ReID and "
             "image camera motion off; they run whatever `--host` is. Same detections as the host rows, fed the same "
             "way as the boxmot hosts (`[x1, y1, x2, y2, score, cls]` per frame, frames without detections skipped), "
             "with an all-zero image of the sequence's size (read for its size only); the output filter of the table "
             "they appear in; scored by the same TrackEval wrapper. Not tuned here. Settings:", ""]
    groups = peers.get("output_filter_of") or {}
    if groups and len(set(groups.values())) > 1:
        lines += ["- run once per distinct output filter: "
                  + ", ".join(f"{A.TRACKER_LABELS.get(t, t)} table: the {A.TRACKER_LABELS.get(g, g)} protocol's filter"
                              for t, g in groups.items())]
    for name, cfg in (peers.get("settings") or {}).items():
        off = ", ".join(f"{k}={v}" for k, v in PEERS.get(name, {}).items()) or "nothing to turn off"
        lines += [f"- **{PEER_LABELS.get(name, name)}** (`peer-{name}`; set here: {off}): "
                  + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in cfg.items())]
    return lines + [""]


def _fmt_ref(k: str, v: float) -> str:
    return f"{int(v)}" if k == "IDSW" else f"{v:.2f}"


def _verdict(d_idf1: float, d_idsw: float) -> str:
    """Changes within the noise band (|dIDF1| <= 0.05 points, |dIDSW| <= 2) count as none. helps: IDF1 up and/or
    IDSW down, neither the wrong way; hurts: the reverse; mixed: one each way; no measurable effect: both none."""
    i = 0 if abs(d_idf1) <= 0.05 else (1 if d_idf1 > 0 else -1)
    w = 0 if abs(d_idsw) <= 2 else (1 if d_idsw > 0 else -1)  # +1 = more identity switches (worse)
    if i == 0 and w == 0:
        return "no measurable effect"
    if i >= 0 and w <= 0:
        return "helps"
    if i <= 0 and w >= 0:
        return "hurts"
    return "mixed"


def _findings(tables: Sequence[A.TrackerTable]) -> list[str]:
    """Data-driven statements: which rows beat their baseline on IDF1 / HOTA / IDSW, and on which sequences."""
    out = []
    for t in tables:
        label = A.TRACKER_LABELS.get(t.tracker, t.tracker)
        base = next((r for r in t.rows if r.row.key == "baseline"), None)
        if base is None:
            continue
        for r in t.rows:
            if r is base or r.row.peer is not None:  # peers are other trackers, not modules that help or hurt
                continue
            d = {k: r.summary[k] - base.summary[k] for k in ("IDF1", "HOTA", "MOTA", "IDSW")}
            verdict = _verdict(d["IDF1"], d["IDSW"])
            worse = [s.replace("-FRCNN", "") for s in r.per_seq
                     if s in base.per_seq and r.per_seq[s]["IDF1"] < base.per_seq[s]["IDF1"] - 0.05]
            better = [s.replace("-FRCNN", "") for s in r.per_seq
                      if s in base.per_seq and r.per_seq[s]["IDF1"] > base.per_seq[s]["IDF1"] + 0.05]
            out.append(
                f"- {r.row.label.format(host=label)}: IDF1 {d['IDF1']:+.2f}, HOTA {d['HOTA']:+.2f}, MOTA "
                f"{d['MOTA']:+.2f}, IDSW {int(d['IDSW']):+d} -> **{verdict}**; IDF1 up on "
                f"{', '.join(better) or 'none'}; down on {', '.join(worse) or 'none'}."
            )
    return out


def _idsw_lines(idsw: dict | None, tables: Sequence[A.TrackerTable]) -> list[str]:
    if not idsw:
        return []
    lines = ["## Identity switches against the baseline: which ones each module fixed or caused", "",
             "Switch events as TrackEval's CLEAR counts them (a GT id matched to another tracker id than at its last "
             "match; re-derived from TrackEval's preprocessed data, the count equals TrackEval's IDSW). *Fixed*: the "
             "baseline switches there and the row does not (same sequence and GT id, within ±2 frames); *caused*: the "
             "reverse. *after GMCS / STMP*: the track involved (for a caused switch the one the GT was matched to "
             "before it, for a fixed one the track the row kept on that GT) got a GMCS / STMP pseudo-update in the 30 "
             "frames before.", "",
             "| host | row | IDSW base | IDSW row | fixed | caused | caused after GMCS | caused after STMP | "
             "caused, no pseudo-update | fixed after GMCS | fixed after STMP |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    labels = {r.row.key: r.row.label for t in tables for r in t.rows}
    for t, rows in idsw.items():
        lab = A.TRACKER_LABELS.get(t, t)
        for key, d in rows.items():
            c = d["counts"]
            lines.append(
                f"| {lab} | {labels.get(key, key).format(host=lab)} | {c['baseline']} | {c['full']} | {c['fixed']} | "
                f"{c['caused']} | {c['caused_gmcs']} | {c['caused_stmp']} | {c['caused_none']} | {c['fixed_gmcs']} | "
                f"{c['fixed_stmp']} |")
    lines.append("")
    for t, rows in idsw.items():
        lab = A.TRACKER_LABELS.get(t, t)
        for key, d in rows.items():
            per = d.get("per_sequence", {})
            if per:
                lines.append(f"- {labels.get(key, key).format(host=lab)}, fixed/caused per sequence: " + ", ".join(
                    f"{s.replace('-FRCNN', '')} {v['fixed']}/{v['caused']}" for s, v in per.items()))
    lines.append("")
    return lines


def write_ablation_report(out_dir: Path, stem: str, tables: Sequence[A.TrackerTable], *, host: str,
                          protocols: dict[str, Protocol], emulation: Emulation, config: dict, meta: dict,
                          idsw: dict | None = None, uavdt: bool = False, complete: bool = True) -> str:
    """Writes ``out_dir/<stem>.{json,png,md}``; returns the main table(s) of the report (its markdown, one section
    per tracker), which the command prints. ``complete``: the run covered the whole MOT17 half-val (all 7 sequences,
    every frame); the paper's figures are printed beside ours only then."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paper = A.PAPER_MOT17 if (complete and not uavdt) else None
    titles = {t.tracker: table_title(t.tracker, host, meta, uavdt) for t in tables}
    extra = {"table_titles": titles}
    if idsw:
        extra["idsw_analysis"] = idsw
    data = A.results_json(tables, host=host, protocols=protocols, emulation=emulation, config=config, meta=meta,
                          extra=extra)
    atomic_write_text(out_dir / f"{stem}.json", json.dumps(data, indent=1, default=_json_default) + "\n")
    uavdt_split = meta.get("uavdt_split", "test")  # UAVDT's own train / test split
    A.plot_deltas(tables, out_dir / f"{stem}.png", paper=paper,
                  title=(f"UAVDT {uavdt_split} (SIMULATED detections)" if uavdt else data_name(meta))
                        + f", host {host}: per-row change vs the unpatched host")
    L: list[str] = []
    if uavdt:
        L += ["# UAVDT ablation — SIMULATED DETECTIONS (our variant of the paper's Table 2)", "",
              "**These detections are simulated** from the real UAVDT ground truth by the seeded simulator in "
              "`socialtrack_plugins/evaluation/uavdt.py` (parameters below): no public UAVDT detections exist here. "
              "The paper's Table 2 used the authors' own SOFEPNet detector; its figures are printed for orientation "
              "only and are *not* comparable.", ""]
    elif meta.get("dataset", "mot17") != "mot17" or meta.get("split", "val-half") != "val-half":
        ds = meta.get("dataset", "mot17")
        what = {"mot17": f"MOT17 {meta.get('split')} (YOLOX-X ablation detections)",
                "dancetrack": "DanceTrack train subset, SIMULATED detections",
                "mot": f"MOTChallenge folder {meta.get('data')}"}.get(ds, ds)
        L += [f"# Ablation on {what}", "",
              "Not the paper's setting: the paper's figures are not shown. TrackEval 1.3.0 (HOTA, CLEAR, Identity).", ""]
        L += [f"- {meta[k]}" for k in ("split_note", "camera_motion") if meta.get(k)]
        if meta.get("simulator"):
            L += ["- **detections simulated** from the ground truth by the seeded simulator "
                  "(`socialtrack_plugins/evaluation/simulator.py`, parameters at the end)"]
        if meta.get("degraded_detections"):
            L += [f"- **real detections degraded** (dropped, jittered, false positives added; seeded): "
                  f"{meta['degraded_detections']}"]
        if meta.get("protocol_overrides"):
            L += [f"- protocol settings changed by flags: {meta['protocol_overrides']}"]
        L += [""]
    else:
        L += ["# MOT17 ablation (paper Tables 3 and 4)", "",
              "YOLOX-X ablation detections (ByteTrack's `bytetrack_ablation` model), MOT17 half-val (second half of the "
              "7 train sequences), TrackEval 1.3.0 (HOTA, CLEAR, Identity). Ours first, the paper's figure in "
              "parentheses. TrackEval's MOTA runs about 1 point above the paper's (ByteTrack's py-motmetrics script), "
              "so compare IDF1 / HOTA / IDSW.", ""]
    if not uavdt and meta.get("subset", not complete):  # --frames / --sequences (older reports: not complete)
        L += ["**Partial run** (a subset of sequences or frames): not comparable with the paper, whose figures are "
              "therefore not shown.", ""]
    m = meta
    L += [f"- command: `{m.get('command') or 'socialtrack ablation'}`",
          f"- commit {m.get('commit')}{' (dirty tree)' if m.get('dirty') else ''}, {m.get('date_utc')} UTC, "
          f"{m.get('machine')}, Python {m.get('python')}, "
          + ", ".join(f"{k} {v}" for k, v in (m.get("versions") or {}).items() if v),
          f"- runtime {m.get('runtime_seconds', 0):.0f} s with {m.get('workers')} worker process(es); no speed "
          "figures (the workers share the cores): `socialtrack speed` measures each row's tracker-only FPS beside "
          "the unpatched host",
          f"- host: **{host}**; emulation of the official protocol: {emulation.to_dict()}",
          f"- STMP weights: {m.get('stmp_weights')}", ""]
    L += ["## Protocol", ""] + _protocol_lines(protocols) + [""]
    L += _peer_lines(meta.get("peers"))
    if not uavdt:
        L += ["Where the host forces a difference from the official code:", ""] + [f"- {x}" for x in HOST_NOTES[host]]
        if host == "official":
            from .hosts import official_modules

            L += [f"- This run: {official_modules()[2]}."]
        L += [""]
    L += ["SocialTrack settings of the paper's rows: the `SocialTrackConfig` defaults (preset \"paper\")"
          + (" with `stmp_weights=\"uavdt\"`" if uavdt else "") + ", **none tuned on the MOT17 val half** "
          "(docs/config.md):", "", "```", json.dumps(config), "```", ""]
    settings = A.effective_settings_lines(tables)
    if settings:
        L += ["What each patched row ran on this host (`tracker.socialtrack.config`: the settings that differ from "
              "the paper's defaults; a preset as the adapter's `PRESET_TABLE` resolves it, docs/adapters.md):", "",
              *settings, ""]
    main: list[str] = []
    split = any(r.row.key in A.ROW_KEYS and r.row.key != "baseline" for t in tables for r in t.rows) and any(
        r.row.key not in A.ROW_KEYS for t in tables for r in t.rows)  # paper rows and others: two tables each
    for t in tables:
        shown = A.TrackerTable(t.tracker, [r for r in t.rows if r.row.key in A.ROW_KEYS]) if split else t
        if uavdt:
            main += [f"## {titles[t.tracker]}", "",
                     A.markdown_table(shown, host=host, paper=None, columns=A.UAVDT_COLUMNS,
                                      extra=("HOTA", "FP", "FN")), ""]
        else:
            main += [f"## {titles[t.tracker]}", "",
                     A.markdown_table(shown, host=host, paper=(paper or {}).get(t.tracker)), ""]
    if split:
        for t in tables:
            main += [f"## Baseline vs plus: {A.TRACKER_LABELS.get(t.tracker, t.tracker)} ({host})", "",
                     A.preset_table(t, host=host), ""]
    main += [f"Speed: {A.SPEED_NOTE}", ""]
    L += main
    if uavdt:
        L += ["Paper Table 2 (SOFEPNet detections, *not comparable*): " + "; ".join(
            f"{k}: " + ", ".join(f"{c} {v}" for c, v in row.items()) for k, row in A.PAPER_UAVDT.items()), ""]
    sim = meta.get("simulator")
    if sim:
        L += ["## Simulator parameters", "", "```", json.dumps(sim, indent=1), "```", ""]
    checks = meta.get("baseline_checks")
    if checks:
        L += ["## Baseline checks (unpatched hosts, other emulation settings, same run)", "",
              "Against the anchors' rows measured on this kind of machine (`../shared/reference/anchors.md`) and "
              "the paper's baselines.", "",
              "| variant | HOTA | MOTA | IDF1 | IDR | IDP | IDSW | reproduces |", "|---|---|---|---|---|---|---|---|"]
        for c in checks:
            sm = c["summary"]
            ref = c.get("anchor_row")
            same = ""
            if ref:
                ok = all(abs(sm[k] - v) <= (0.011 if k != "IDSW" else 0) for k, v in ref.items())
                same = ("yes: " if ok else "no: ") + c["anchor"] + " (" + " / ".join(
                    _fmt_ref(k, v) for k, v in ref.items()) + ")"
            L.append(f"| {c['label']} | " + " | ".join(A._fmt(k, sm[k]) for k in A.TABLE_COLUMNS) + f" | {same} |")
        L += [""]
    L += ["## Findings (computed from the numbers above)", ""] + _findings(tables) + [""]
    L += ["## How often GMCS and STMP fired", "",
          "Counts from `tracker.socialtrack.stats`: one count per low-quality track (unmatched after the first "
          "association) per frame, by what the handler did with it.", ""] + _fired_lines(tables) + [""]
    L += _idsw_lines(idsw, tables)
    L += ["## Per-sequence breakdown", ""]
    for t in tables:
        L += [f"### {A.TRACKER_LABELS.get(t.tracker, t.tracker)}", "", A.per_sequence_table(t), ""]
    L += [f"Plot of the per-row deltas: `{stem}.png`; every number above is in `{stem}.json`.", ""]
    atomic_write_text(out_dir / f"{stem}.md", "\n".join(L))
    return "\n".join(main)


def rebuild_report(json_path: str | Path, out_dir: str | Path | None = None, stem: str | None = None) -> Path:
    """Re-write the markdown / PNG / JSON of an earlier run from its JSON (no tracking, no evaluation)."""
    from .hosts import RowSpec
    from .runner import RowResult

    json_path = Path(json_path)
    d = json.loads(json_path.read_text())
    tables = []
    for tr, rows in d["trackers"].items():
        rr = []
        for r in rows:
            spec = RowSpec(**r["row"])
            rr.append(RowResult(tracker_name=f"{d['host']}-{tr}-{spec.key}", row=spec, summary=r["summary"],
                                per_seq=r["per_sequence"], fps=r.get("tracker_fps", float("nan")),
                                frames=r["frames"], seconds=r.get("tracker_seconds", float("nan")),
                                stats=r["socialtrack_stats"],
                                per_seq_stats=r["socialtrack_stats_per_sequence"],
                                config=r.get("effective_config")))
        tables.append(A.TrackerTable(tr, rr))
    protocols = {k: Protocol(**v) for k, v in d["protocols"].items()}
    meta = d["meta"]
    uavdt = meta.get("dataset") == "uavdt"
    from socialtrack_plugins.data.mot import MOT17_VAL_SEQUENCES

    complete = (not uavdt and sorted(meta.get("sequences", [])) == sorted(MOT17_VAL_SEQUENCES)
                and not meta.get("sliced") and "--frames" not in (meta.get("command") or ""))
    out_dir = Path(out_dir) if out_dir else json_path.parent
    stem = stem or json_path.stem
    write_ablation_report(out_dir, stem, tables, host=d["host"], protocols=protocols,
                          emulation=Emulation(**d["emulation"]), config=d["config"], meta=meta,
                          idsw=d.get("idsw_analysis"), uavdt=uavdt, complete=complete)
    return out_dir / f"{stem}.md"


def _json_default(o: Any):
    import numpy as np

    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
