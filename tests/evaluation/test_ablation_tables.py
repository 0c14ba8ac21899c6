"""What ``socialtrack ablation`` writes into its tables, on tiny runs of bundled data (issue 31 items 4 and 5,
issue 32 build 1): no speed column measured in parallel workers (``socialtrack speed`` is named instead); tables
titled by dataset and tracker, the paper's "Table 3" / "Table 4" only on the MOT17 val half; ``--peers`` rows of
boxmot's motion-only trackers on the same detections and evaluator."""
from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest

pytest.importorskip("boxmot")
pytest.importorskip("trackeval")

from socialtrack_plugins.cli import main  # noqa: E402
from socialtrack_plugins.data.bundled import mot17_root  # noqa: E402

SEQ = "MOT17-02-FRCNN"
TINY = ["--frames", "20", "--sequences", SEQ, "--trackers", "bytetrack", "--rows", "baseline", "--workers", "1",
        "--no-progress", "--no-idsw-analysis"]


def _run(argv, out: Path, capsys) -> tuple[str, dict, str]:
    """``(report markdown, results JSON, printed output)`` of ``socialtrack ablation *argv --out out``."""
    assert main(["ablation", *argv, "--out", str(out), "--name", "t"]) == 0
    printed = capsys.readouterr().out
    return (out / "t.md").read_text(), json.loads((out / "t.json").read_text()), printed


def _table(text: str, heading: str) -> list[str]:
    """The markdown table lines under ``## <heading>``."""
    lines = text.splitlines()
    i = lines.index(f"## {heading}")
    rows = []
    for ln in lines[i + 1:]:
        if ln.startswith("|"):
            rows.append(ln)
        elif rows:
            break
    assert rows, heading
    return rows


def _tiny_motchallenge(root: Path, frames: int = 20) -> Path:
    """``root/<name>/{seqinfo.ini, gt/gt.txt, det/det.txt}``: the first ``frames`` frames of the bundled MOT17-02
    val half, in MOTChallenge layout (det.txt with -1 ids)."""
    src = mot17_root()
    seq = root / SEQ
    (seq / "gt").mkdir(parents=True)
    (seq / "det").mkdir()
    info = (src / "val_half" / SEQ / "seqinfo.ini").read_text()
    info = "\n".join(f"seqLength={frames}" if ln.startswith("seqLength") else ln for ln in info.splitlines())
    (seq / "seqinfo.ini").write_text(info + "\n")
    gt = [ln for ln in (src / "val_half" / SEQ / "gt" / "gt.txt").read_text().splitlines()
          if ln and int(ln.split(",")[0]) <= frames]
    (seq / "gt" / "gt.txt").write_text("\n".join(gt) + "\n")
    det = [ln.split(",") for ln in (src / "detections" / "yolox_x_ablation_valhalf" / f"{SEQ[:8]}.txt")
           .read_text().splitlines() if ln]
    (seq / "det" / "det.txt").write_text("".join(",".join([p[0], "-1", *p[2:]]) + "\n" for p in det
                                                 if int(float(p[0])) <= frames))
    return root


def test_no_parallel_fps_column_and_socialtrack_speed_named(tmp_path, capsys):
    md, data, printed = _run(TINY, tmp_path / "a", capsys)
    table = _table(md, "Table 3: ByteTrack (boxmot)")
    assert "FPS" not in table[0] and table[0].startswith("| Method | HOTA |")
    assert all(len(ln.split("|")) == len(table[0].split("|")) for ln in table)
    # the printed table is the report's main part: no FPS column there either, and the pointer to `speed`
    printed_table = _table(printed, "Table 3: ByteTrack (boxmot)")
    assert printed_table == table
    assert "`socialtrack speed`" in printed and "`socialtrack speed`" in md
    # the JSON has no per-row FPS; it says why and where speed is measured
    rows = data["trackers"]["bytetrack"]
    assert [r["row"]["key"] for r in rows] == ["baseline"]
    assert not any("fps" in k.lower() for r in rows for k in r)
    assert "socialtrack speed" in data["speed"] and "parallel" in data["speed"]
    # a report rebuilt from that JSON still works
    from socialtrack_plugins.evaluation.report import rebuild_report

    again = rebuild_report(tmp_path / "a" / "t.json", tmp_path / "b").read_text()
    assert "FPS" not in _table(again, "Table 3: ByteTrack (boxmot)")[0]


def test_tables_titled_by_dataset_paper_names_only_on_mot17(tmp_path, capsys):
    md, data, printed = _run(TINY, tmp_path / "a", capsys)  # the MOT17 val half: the paper's Table 3
    assert "## Table 3: ByteTrack (boxmot)" in md and "## Table 3: ByteTrack (boxmot)" in printed
    assert data["table_titles"] == {"bytetrack": "Table 3: ByteTrack (boxmot)"}
    root = _tiny_motchallenge(tmp_path / "tinymot" / "val_a")
    argv = ["--dataset", "mot", "--data", str(root), *TINY[2:]]
    argv[argv.index("--trackers") + 1] = "bytetrack,botsort"
    md, data, printed = _run(argv, tmp_path / "m", capsys)
    assert "Table 3" not in md and "Table 4" not in md and "Table 3" not in printed
    assert data["table_titles"] == {"bytetrack": "ByteTrack on tinymot/val_a (boxmot)",
                                    "botsort": "BoT-SORT on tinymot/val_a (boxmot)"}
    for title in data["table_titles"].values():
        assert f"## {title}" in md and f"## {title}" in printed
    assert _table(md, "ByteTrack on tinymot/val_a (boxmot)")[2].startswith("| ByteTrack |")
    # simulated detections say so in the title
    md, data, _ = _run([*argv, "--simulate-dets"], tmp_path / "s", capsys)
    assert data["table_titles"]["bytetrack"] == "ByteTrack on tinymot/val_a (simulated detections) (boxmot)"
    # the MOT17 train half is MOT17 data but not the paper's tables
    md, data, _ = _run([*TINY, "--split", "train-half"], tmp_path / "h", capsys)
    assert data["table_titles"] == {"bytetrack": "ByteTrack on MOT17 train half (boxmot)"}
    assert "Table 3" not in md


def _direct_boxmot(name: str, seq, out_dir: Path) -> dict:
    """TrackEval summary of boxmot's tracker ``name`` driven here by hand, not through the runner: built from its
    class with boxmot's YAML defaults, ReID and camera motion off; every frame with detections fed as float32
    ``[x1, y1, x2, y2, score, cls]`` with a zero image of the frame's size; the ByteTrack output filter."""
    import numpy as np
    from boxmot.trackers.config import load_tracker_config
    from boxmot.trackers.registry import get_tracker_class

    from socialtrack_plugins.data.mot import iter_frames, to_tracker_input, write_results
    from socialtrack_plugins.evaluation import trackeval_wrapper as te
    from socialtrack_plugins.evaluation.protocols import PROTOCOLS

    off = {"hybridsort": {"use_embeddings": False, "cmc_method": None}, "ocsort": {}}[name]
    tracker = get_tracker_class(name)(**load_tracker_config(name, None, off))
    img = np.zeros((seq.height, seq.width, 3), dtype=np.uint8)
    proto = PROTOCOLS["bytetrack"]
    chunks = []
    for frame, rows in iter_frames(seq.detections, seq.length):
        if not len(rows):
            continue
        out = np.asarray(tracker.update(np.ascontiguousarray(to_tracker_input(rows), dtype=np.float32), img),
                         dtype=np.float64).reshape(-1, 8)
        tlwh = np.column_stack([out[:, :2], out[:, 2:4] - out[:, :2]])
        keep = proto.filter_output(tlwh)
        chunks.append(np.column_stack([np.full(int(keep.sum()), frame), out[keep, 4], tlwh[keep], out[keep, 5]]))
    write_results(out_dir / f"direct-{name}" / "data" / f"{seq.name}.txt", np.concatenate(chunks))
    return te.summarize(te.evaluate_sequence(seq.gt_folder, out_dir, f"direct-{name}", seq.name, seq.length,
                                             benchmark=seq.benchmark))


def test_peers_rows_are_boxmot_trackers_on_the_same_detections(tmp_path, capsys):
    from socialtrack_plugins.evaluation.datasets import load_mot17, slice_sequence

    argv = [*TINY, "--peers", "hybridsort,ocsort"]
    argv[argv.index("--trackers") + 1] = "bytetrack,botsort"
    md, data, printed = _run(argv, tmp_path / "a", capsys)
    seq = slice_sequence(load_mot17(sequences=[SEQ])[0], 20, tmp_path / "gt")
    direct = {n: _direct_boxmot(n, seq, tmp_path / "direct") for n in ("hybridsort", "ocsort")}
    for tracker in ("bytetrack", "botsort"):
        rows = {r["row"]["key"]: r for r in data["trackers"][tracker]}
        assert list(rows) == ["baseline", "peer-hybridsort", "peer-ocsort"]
        for name in ("hybridsort", "ocsort"):
            s = rows[f"peer-{name}"]["summary"]
            assert all(math.isfinite(v) for v in s.values()) and s["HOTA"] > 30
            assert s != rows["baseline"]["summary"]
            if tracker == "bytetrack":  # the ByteTrack table's output filter, the one used by hand above
                assert s == pytest.approx(direct[name], abs=1e-9), name
        assert rows["peer-hybridsort"]["summary"] != rows["peer-ocsort"]["summary"]
    assert "| Hybrid-SORT (boxmot peer) |" in printed and "| OC-SORT (boxmot peer) |" in md
    assert "## Peer rows" in md and "det_thresh 0.6" in md  # the peers' settings are stated
    assert set(data["meta"]["peers"]["settings"]) == {"hybridsort", "ocsort"}
    assert data["meta"]["peers"]["settings"]["hybridsort"]["use_embeddings"] is False
    # deterministic: a second run gives the same peer rows
    _, again, _ = _run(argv, tmp_path / "b", capsys)
    assert [r["summary"] for r in again["trackers"]["bytetrack"]] == [
        r["summary"] for r in data["trackers"]["bytetrack"]]


def test_unknown_peer_is_refused_before_any_job(tmp_path, capsys, monkeypatch):
    from socialtrack_plugins.evaluation import runner

    def refuse(*a, **k):
        raise AssertionError("a job ran before the input was refused")

    monkeypatch.setattr(runner, "run_jobs", refuse)
    try:
        rc = main(["ablation", *TINY, "--peers", "ocsort,strongsort", "--out", str(tmp_path / "x")])
    except SystemExit as exc:
        rc = exc.code
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1 and err[0].startswith("socialtrack: error: unknown peer(s) ['strongsort']")
    assert "hybridsort" in err[0] and "ocsort" in err[0]
    assert not (tmp_path / "x").exists()


def test_partial_run_said_only_of_a_subset(tmp_path, capsys):
    """A whole MOTChallenge folder is not a "partial run" (it is simply not the paper's data); ``--frames`` or
    ``--sequences`` make one."""
    root = _tiny_motchallenge(tmp_path / "tinymot" / "val_a", frames=12)
    whole = ["--dataset", "mot", "--data", str(root), "--trackers", "bytetrack", "--rows", "baseline",
             "--workers", "1", "--no-progress", "--no-idsw-analysis"]
    md, _, _ = _run(whole, tmp_path / "w", capsys)
    assert "**Partial run**" not in md and "Not the paper's setting" in md
    md, _, _ = _run([*whole, "--frames", "6"], tmp_path / "f", capsys)
    assert "**Partial run**" in md
    md, _, _ = _run([*whole, "--sequences", SEQ], tmp_path / "s", capsys)
    assert "**Partial run**" in md
    md, _, _ = _run(TINY, tmp_path / "v", capsys)  # the MOT17 val half cut to 20 frames of one sequence
    assert "**Partial run**" in md


def test_max_aspect_ratio_flag_sets_or_removes_the_output_filter(tmp_path, capsys):
    """``--max-aspect-ratio R`` replaces the protocols' w/h output filter (1.6, a pedestrian prior); 0 removes it.
    The run's JSON records the protocol used, and the report's protocol line says so."""
    md, data, _ = _run([*TINY, "--max-aspect-ratio", "0"], tmp_path / "off", capsys)
    assert data["protocols"]["bytetrack"]["max_aspect_ratio"] is None
    line = next(ln for ln in md.splitlines() if ln.startswith("- **ByteTrack**"))
    assert "w/h" not in line
    md, data, _ = _run([*TINY, "--max-aspect-ratio", "2.5"], tmp_path / "wide", capsys)
    assert data["protocols"]["bytetrack"]["max_aspect_ratio"] == 2.5
    assert "not w/h > 2.5" in next(ln for ln in md.splitlines() if ln.startswith("- **ByteTrack**"))
    md, data, _ = _run(TINY, tmp_path / "default", capsys)
    assert data["protocols"]["bytetrack"]["max_aspect_ratio"] == 1.6
