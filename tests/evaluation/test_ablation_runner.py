"""The ablation runner on a short slice of one real MOT17 val-half sequence: the table has the expected rows and
columns, and its metrics equal a direct TrackEval (``trackeval.Evaluator``) call on the same result files."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("trackeval")
pytest.importorskip("boxmot")

from socialtrack_plugins.evaluation import ablation as A
from socialtrack_plugins.evaluation import trackeval_wrapper as te
from socialtrack_plugins.evaluation.datasets import load_mot17, slice_sequence
from socialtrack_plugins.evaluation.hosts import Emulation
from socialtrack_plugins.evaluation.idsw import switch_events
from socialtrack_plugins.evaluation.protocols import PROTOCOLS
from socialtrack_plugins.evaluation.report import write_ablation_report
from socialtrack_plugins.evaluation.runner import aggregate, make_jobs, run_jobs

SEQ = "MOT17-09-FRCNN"
FRAMES = 80
ROWS = ["baseline", "vackf", "gmcs"]  # no STMP row: keeps the test independent of the shipped weights


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    work = tmp_path_factory.mktemp("abl")
    seq = slice_sequence(load_mot17(sequences=[SEQ])[0], FRAMES, work / "gt")
    rows = A.select_rows(ROWS)
    jobs = make_jobs("boxmot", PROTOCOLS["bytetrack"], rows, [seq], work / "res", emulation=Emulation(),
                     config_for=lambda r: A.row_config(r) if r.patched else None)
    results = run_jobs(jobs, workers=1, progress=False)
    table = A.TrackerTable("bytetrack", aggregate(results, rows))
    return work, seq, rows, results, table


def test_table_has_expected_rows_and_columns(run, tmp_path):
    work, seq, rows, results, table = run
    assert [r.row.key for r in table.rows] == ROWS
    md = A.markdown_table(table, host="boxmot", paper=A.PAPER_MOT17["bytetrack"])
    header = md.splitlines()[0]
    for col in ("Method", *A.TABLE_COLUMNS, *A.EXTRA_COLUMNS, "GMCS / STMP fired"):
        assert f" {col} " in header
    assert "FPS" not in header  # measured in parallel workers: noise; `socialtrack speed` measures speed
    body = md.splitlines()[2:5]
    assert body[0].startswith("| ByteTrack |") and "(79.3)" in body[0]  # paper figure beside ours
    assert body[1].startswith("| ByteTrack+VACKF |") and body[2].startswith("| ByteTrack+GMCS |")
    n_cols = len(header.split("|"))
    assert all(len(line.split("|")) == n_cols for line in body)
    # the written report and JSON carry the same rows
    write_ablation_report(tmp_path, "t", [table], host="boxmot", protocols={"bytetrack": PROTOCOLS["bytetrack"]},
                          emulation=Emulation(), config={}, meta={"runtime_seconds": 1.0}, complete=False)
    data = json.loads((tmp_path / "t.json").read_text())
    assert [r["row"]["key"] for r in data["trackers"]["bytetrack"]] == ROWS
    assert (tmp_path / "t.png").stat().st_size > 1000
    assert "(79.3)" not in (tmp_path / "t.md").read_text()  # partial run: no paper figures


def test_metrics_equal_direct_trackeval(run):
    work, seq, rows, results, table = run
    for r in table.rows:
        name = f"boxmot-bytetrack-{r.row.key}"
        direct = te.evaluate_folder(seq.gt_folder, work / "res", name, {seq.name: seq.length})
        ref = te.summarize(direct["COMBINED_SEQ"])
        assert r.summary.keys() == ref.keys()
        for k, v in ref.items():
            assert r.summary[k] == pytest.approx(v, abs=1e-9), (r.row.key, k)
        assert te.summarize(direct[seq.name]) == pytest.approx(r.per_seq[seq.name])
    base = table.rows[0].summary
    assert 40 < base["HOTA"] < 90 and base["IDF1"] > 50  # a real tracker on real detections, not an empty file


def test_patched_rows_report_handler_stats(run):
    _, _, _, results, table = run
    by = {r.row.key: r for r in table.rows}
    assert by["baseline"].stats is None
    assert by["gmcs"].stats["gmcs"] > 0 and by["gmcs"].stats["stmp"] == 0
    assert by["vackf"].stats["gmcs"] == 0
    assert all(r.updates == FRAMES for r in results)  # every frame of the slice has detections
    assert all(r.fps > 0 for r in table.rows)


def test_switch_events_count_equals_trackeval_idsw(run):
    work, seq, rows, results, table = run
    for r in table.rows:
        name = f"boxmot-bytetrack-{r.row.key}"
        ev = switch_events(seq.gt_folder, work / "res", name, seq.name, seq.length)["events"]
        assert len(ev) == r.summary["IDSW"]


def test_combine_multiple_sequences_equals_evaluator(tmp_path):
    """Two sequences scored separately and combined = one Evaluator run over both (TrackEval's own combination)."""
    seqs = [slice_sequence(s, 40, tmp_path / "gt") for s in load_mot17(sequences=["MOT17-05-FRCNN", SEQ])]
    row = A.select_rows(["baseline"])
    res = run_jobs(make_jobs("boxmot", PROTOCOLS["botsort"], row, seqs, tmp_path / "res"), workers=1, progress=False)
    ours = aggregate(res, row)[0].summary
    direct = te.summarize(te.evaluate_folder(tmp_path / "gt", tmp_path / "res", "boxmot-botsort-baseline",
                                             {s.name: s.length for s in seqs})["COMBINED_SEQ"])
    assert ours == pytest.approx(direct)


def test_ground_truth_as_tracker_scores_perfectly(tmp_path):
    """Sanity of the wrapper: the evaluated GT rows written as a tracker result give 100 / 100 / 0 IDSW."""
    seq = slice_sequence(load_mot17(sequences=[SEQ])[0], 50, tmp_path / "gt")
    gt = np.loadtxt(seq.gt_folder / SEQ / "gt" / "gt.txt", delimiter=",")
    ped = gt[(gt[:, 6] == 1) & (gt[:, 7] == 1)]
    out = tmp_path / "res" / "gt_as_tracker" / "data"
    out.mkdir(parents=True)
    np.savetxt(out / f"{SEQ}.txt", np.column_stack([ped[:, :6], np.ones(len(ped)), -np.ones((len(ped), 3))]),
               fmt="%d,%d,%.2f,%.2f,%.2f,%.2f,%.2f,%d,%d,%d")
    s = te.summarize(te.evaluate_sequence(seq.gt_folder, tmp_path / "res", "gt_as_tracker", SEQ, seq.length))
    assert s["HOTA"] == pytest.approx(100.0) and s["IDF1"] == pytest.approx(100.0)
    assert s["MOTA"] == pytest.approx(100.0) and s["IDSW"] == 0 and s["FP"] == 0 and s["FN"] == 0


def test_missing_result_file_is_a_clear_error(tmp_path):
    seq = slice_sequence(load_mot17(sequences=[SEQ])[0], 10, tmp_path / "gt")
    with pytest.raises(FileNotFoundError, match="tracker result"):
        te.evaluate_sequence(seq.gt_folder, tmp_path / "nothing", "x", SEQ, seq.length)


def test_compare_rows_against_itself_and_counts(run):
    from socialtrack_plugins.evaluation.idsw import compare_rows

    _, _, _, results, table = run
    base = [r for r in results if r.row_key == "baseline"]
    same = compare_rows(base, base)["counts"]
    assert same["fixed"] == 0 and same["caused"] == 0 and same["baseline"] == same["full"]
    other = [r for r in results if r.row_key == "gmcs"]
    c = compare_rows(base, other)["counts"]
    by = {r.row.key: r for r in table.rows}
    assert c["baseline"] == by["baseline"].summary["IDSW"] and c["full"] == by["gmcs"].summary["IDSW"]
    assert c["full"] - c["caused"] == c["baseline"] - c["fixed"]  # the matched ("common") switches on both sides
    # the "gmcs" row has no STMP: nothing can be attributed to it, and every caused switch is either preceded by a
    # GMCS pseudo-update of the track or by none (an exact partition, so a lost or double count fails)
    assert c["caused_stmp"] == 0 and c["fixed_stmp"] == 0
    assert c["caused_gmcs"] + c["caused_none"] == c["caused"]
    assert 0 <= c["fixed_gmcs"] <= c["fixed"]


def test_cli_registers_ablation_and_speed(capsys):
    from socialtrack_plugins.cli import build_parser

    p = build_parser()
    a = p.parse_args(["ablation", "--host", "ultralytics", "--rows", "baseline,full", "--workers", "1"])
    assert a.func.__name__ == "cmd_ablation" and a.host == "ultralytics" and a.workers == 1
    s = p.parse_args(["speed", "--repeats", "2"])
    assert s.func.__name__ == "cmd_speed" and s.repeats == 2
    with pytest.raises(ValueError, match="unknown row"):
        A.select_rows(["nope"])


def test_verdicts():
    from socialtrack_plugins.evaluation.report import _verdict

    assert _verdict(0.77, 2) == "helps"  # IDSW change inside the noise band
    assert _verdict(0.5, -10) == "helps" and _verdict(0.0, -5) == "helps"
    assert _verdict(-0.55, 3) == "hurts" and _verdict(0.02, 4) == "hurts"
    assert _verdict(-0.09, -3) == "mixed" and _verdict(0.3, 5) == "mixed"
    assert _verdict(0.03, -1) == "no measurable effect"


def test_report_rebuilds_from_json(run, tmp_path):
    from socialtrack_plugins.evaluation.report import rebuild_report

    _, _, _, _, table = run
    write_ablation_report(tmp_path, "r", [table], host="boxmot", protocols={"bytetrack": PROTOCOLS["bytetrack"]},
                          emulation=Emulation(), config={}, meta={"runtime_seconds": 1.0, "sliced": True},
                          complete=False)
    first = (tmp_path / "r.md").read_text()
    rebuild_report(tmp_path / "r.json", tmp_path / "again")
    assert (tmp_path / "again" / "r.md").read_text() == first


def test_rows_help_names_every_row():
    """``socialtrack ablation --help`` lists the row keys by hand (the CLI does not import the ablation module to
    build its parser): each paper and SocialTrack+ row must be named there."""
    import re

    from socialtrack_plugins.cli import build_parser
    from socialtrack_plugins.evaluation.ablation import PLUS_ROW_KEYS, ROW_KEYS

    (action,) = [a for a in build_parser()._subparsers._group_actions[0].choices["ablation"]._actions
                 if "--rows" in a.option_strings]
    named = set(re.findall(r"[a-z_]+", action.help.replace("-", "_")))
    assert set(ROW_KEYS + PLUS_ROW_KEYS) <= named, sorted(set(ROW_KEYS + PLUS_ROW_KEYS) - named)
