"""Identity-switch events, as TrackEval's CLEAR metric counts them, and a comparison between two rows.

:func:`switch_events` replays the IDSW bookkeeping of ``trackeval.metrics.CLEAR.eval_sequence`` (TrackEval 1.3.0,
MIT; re-implemented here from its description: per frame, a Hungarian match on ``1000 * continues-previous-match +
IoU`` with IoU >= 0.5, and a switch when a GT id is matched to a tracker id other than the one it was last matched
to) on TrackEval's own preprocessed data, and returns the events instead of only their count. The number of events
equals TrackEval's IDSW (a test checks it). Tracker ids are mapped back to the ids in the result file, so they can be
joined with the handler's per-frame GMCS / STMP decisions.
"""
from __future__ import annotations

import contextlib
import io
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from . import trackeval_wrapper as te


def _preprocessed(gt_folder: Path, trackers_folder: Path, tracker: str, seq: str, length: int, benchmark: str):
    import trackeval

    with contextlib.redirect_stdout(io.StringIO()):
        ds = trackeval.datasets.MotChallenge2DBox(
            te._dataset_config(gt_folder, trackers_folder, [tracker], {seq: length}, benchmark)
        )
        raw = ds.get_raw_seq_data(tracker, seq)
        data = ds.get_preprocessed_seq_data(raw, "pedestrian")
    # relabelled tracker id -> id in the result file (the relabelling is order preserving within a frame)
    back: dict[int, int] = {}
    for t in range(data["num_timesteps"]):
        new, old = data["tracker_ids"][t], raw["tracker_ids"][t]
        if len(new) == len(old):
            for a, b in zip(new.tolist(), old.tolist()):
                back.setdefault(int(a), int(b))
    return data, back


def switch_events(gt_folder: str | Path, trackers_folder: str | Path, tracker: str, seq: str, length: int, *,
                  benchmark: str = "MOT17", threshold: float = 0.5) -> dict[str, Any]:
    """``{"events": [(frame, gt, prev_tid, new_tid), ...], "matches": {frame: {gt: tid}}}`` (frames 1-based,
    tracker ids as in the result file, gt ids TrackEval's relabelled ones — the same for every tracker)."""
    data, back = _preprocessed(Path(gt_folder), Path(trackers_folder), tracker, seq, length, benchmark)
    n_gt = data["num_gt_ids"]
    prev_tid = np.full(n_gt, np.nan)
    prev_step = np.full(n_gt, np.nan)
    events, matches = [], {}
    eps = np.finfo("float").eps
    for t, (g, k) in enumerate(zip(data["gt_ids"], data["tracker_ids"])):
        if len(g) == 0 or len(k) == 0:  # TrackEval keeps its previous-step matches over such frames
            continue
        sim = data["similarity_scores"][t]
        score = 1000.0 * (k[None, :] == prev_step[g[:, None]]) + sim
        score[sim < threshold - eps] = 0
        r, c = linear_sum_assignment(-score)
        ok = score[r, c] > eps
        r, c = r[ok], c[ok]
        mg, mk = g[r], k[c]
        pm = prev_tid[mg]
        sw = ~np.isnan(pm) & (mk != pm)
        for gi, old, new in zip(mg[sw], pm[sw], mk[sw]):
            events.append((t + 1, int(gi), back.get(int(old), int(old)), back.get(int(new), int(new))))
        prev_tid[mg] = mk
        prev_step[:] = np.nan
        prev_step[mg] = mk
        matches[t + 1] = {int(a): back.get(int(b), int(b)) for a, b in zip(mg, mk)}
    return {"events": events, "matches": matches}


def _pseudo_updated(trace: dict | None, tid: int, frame: int, window: int, kind: str) -> bool:
    if not trace or kind not in trace:
        return False
    frames, ids = trace[kind]
    m = (ids == tid) & (frames < frame) & (frames >= frame - window)
    return bool(m.any())


def _last_match(matches: dict, gt: int, frame: int, lookback: int = 30) -> int | None:
    for f in range(frame, frame - lookback - 1, -1):  # analysis only, a few hundred events
        tid = matches.get(f, {}).get(gt)
        if tid is not None:
            return tid
    return None


def compare_rows(base: Sequence, other: Sequence, *, tolerance: int = 2, window: int = 30) -> dict[str, Any]:
    """Fixed / caused identity switches of one row against another.

    ``base`` / ``other``: the runner's ``JobResult`` lists of the two rows (one per sequence, with ``switches`` and,
    for ``other``, the handler ``trace``). A switch of ``base`` is *fixed* when ``other`` has none for the same GT id
    within ``tolerance`` frames; the remaining switches of ``other`` are *caused*. For each, whether ``other``'s
    handler pseudo-updated the involved track (for a caused switch: the track the GT was matched to before; for a
    fixed one: the track ``other`` kept on that GT) by GMCS or STMP in the ``window`` frames before.
    """
    b_by = {r.seq: r for r in base}
    counts = dict(baseline=0, full=0, common=0, fixed=0, caused=0, caused_gmcs=0, caused_stmp=0, caused_none=0,
                  fixed_gmcs=0, fixed_stmp=0)
    per_seq, examples = {}, []
    for o in sorted(other, key=lambda r: r.seq):
        b = b_by.get(o.seq)
        if b is None or b.switches is None or o.switches is None:
            continue
        ea, eb = b.switches["events"], o.switches["events"]
        counts["baseline"] += len(ea)
        counts["full"] += len(eb)
        used, fixed_list = set(), []
        for ev in ea:
            hit = next((j for j, e in enumerate(eb)
                        if j not in used and e[1] == ev[1] and abs(e[0] - ev[0]) <= tolerance), None)
            if hit is None:
                fixed_list.append(ev)
            else:
                used.add(hit)
        caused_list = [e for j, e in enumerate(eb) if j not in used]
        tr = o.trace
        for f, g, old, new in caused_list:
            gm = _pseudo_updated(tr, old, f, window, "gmcs")
            st = _pseudo_updated(tr, old, f, window, "stmp")
            counts["caused_gmcs"] += gm
            counts["caused_stmp"] += st
            counts["caused_none"] += not (gm or st)
            if len(examples) < 12:
                examples.append({"seq": o.seq, "frame": f, "gt": g, "from": old, "to": new, "kind": "caused",
                                 "gmcs_before": gm, "stmp_before": st})
        for f, g, old, new in fixed_list:
            tid = _last_match(o.switches["matches"], g, f)
            if tid is not None:
                counts["fixed_gmcs"] += _pseudo_updated(tr, tid, f + 1, window + 1, "gmcs")
                counts["fixed_stmp"] += _pseudo_updated(tr, tid, f + 1, window + 1, "stmp")
        counts["common"] += len(ea) - len(fixed_list)
        counts["fixed"] += len(fixed_list)
        counts["caused"] += len(caused_list)
        per_seq[o.seq] = {"baseline": len(ea), "full": len(eb), "fixed": len(fixed_list), "caused": len(caused_list)}
    return {"counts": counts, "per_sequence": per_seq, "examples": examples, "window_frames": window,
            "tolerance_frames": tolerance}
