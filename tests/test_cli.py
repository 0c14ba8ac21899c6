"""The ``socialtrack`` command as a user meets it: every bad input refused before any job runs with one line
``socialtrack: error: ...`` and exit status 2; results written into a fresh ``runs/<task>/expN`` under the current
directory by default, existing results replaced only with ``--exist-ok``; temporary folders removed; Ctrl-C ends the
worker pool at once, leaving no worker, no temporary folder and no partial output. Real data: the bundle."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

pytest.importorskip("boxmot")
pytest.importorskip("trackeval")

from socialtrack_plugins.cli import main  # noqa: E402
from socialtrack_plugins.data.bundled import mot17_split  # noqa: E402

QUICK = ["--sequences", "MOT17-09-FRCNN", "--frames", "20", "--trackers", "bytetrack", "--rows", "baseline,full",
         "--workers", "1", "--no-progress", "--no-idsw-analysis"]
SOCIALTRACK = Path(sys.executable).with_name("socialtrack")


@pytest.fixture
def no_jobs(monkeypatch):
    """Any job run fails the test: the errors below must come before the first job."""
    from socialtrack_plugins.evaluation import runner, speed

    def refuse(*a, **k):
        raise AssertionError("a job ran before the input was refused")

    monkeypatch.setattr(runner, "run_jobs", refuse)
    monkeypatch.setattr(speed, "track_sequence", refuse)  # speed.py binds it at import


def _cli(argv, capsys) -> tuple[int, str]:
    """``(exit status, stderr)`` of ``socialtrack *argv`` run in this process (argparse errors exit via SystemExit)."""
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    return rc, capsys.readouterr().err


def _assert_one_line_error(rc: int, err: str, needle: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip() and "UserWarning" not in ln and "warnings.warn" not in ln]
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith("socialtrack: error: "), err
    assert needle in lines[0], lines[0]
    assert "Traceback" not in err


def _user_error_cases(tmp: Path) -> list[tuple[list[str], str]]:
    (tmp / "empty").mkdir(parents=True)
    (tmp / "a_file").write_text("x")
    (tmp / "old").mkdir()
    (tmp / "old" / "mot17_ablation.md").write_text("committed table")
    (tmp / "w").mkdir()
    (tmp / "w" / "stmp.pt").write_bytes(b"weights")
    (tmp / "det").mkdir()
    (tmp / "det" / "best.pt").write_bytes(b"weights")
    train_gt = str(mot17_split("train-half").gt)
    return [
        (["ablation", "--data", str(tmp / "missing")], "no such folder"),
        (["ablation", "--data", str(tmp / "a_file")], "is a file, not a folder"),
        (["ablation", "--data", str(tmp / "empty")], "no val_half/ folder"),
        (["ablation", "--sequences", "MOT17-99-FRCNN"], "unknown MOT17 sequence(s) ['MOT17-99-FRCNN']"),
        (["ablation", "--rows", "baseline,nope"], "unknown row(s) ['nope']"),
        (["ablation", "--trackers", "deepsort"], "unknown tracker 'deepsort'"),
        (["ablation", "--workers", "0"], "argument --workers: must be >= 1; got 0"),
        (["ablation", "--config", str(tmp / "missing.yaml")], "neither a preset name"),
        (["ablation", "--frames", "0"], "argument --frames: must be >= 1; got 0"),
        (["ablation", "--frames", "-5"], "argument --frames: must be >= 1; got -5"),
        (["ablation", "--frames", "ten"], "argument --frames: expected an integer; got 'ten'"),
        (["ablation", "--track-high-thresh", "1.5"], "argument --track-high-thresh: must be in [0, 1]"),
        (["ablation", "--out", str(tmp / "a_file")], "is a file; --out names a folder"),
        (["ablation", "--out", str(tmp / "a_file" / "sub")], "is a file, not a folder"),
        (["ablation", "--out", str(tmp / "old")], "already holds mot17_ablation.md: pass --exist-ok"),
        (["ablation", "--dataset", "uavdt", "--sequences", "M9999"], "unknown UAVDT sequence(s) ['M9999']"),
        (["ablation", "--dataset", "uavdt", "--uavdt-frames", "500"], "needs the full UAVDT data"),
        (["ablation", "--dataset", "mot"], "--dataset mot needs --data ROOT"),
        (["ablation", "--dataset", "uavdt", "--sim-seed", "1"], "UAVDT's simulator takes --uavdt-seed"),
        (["speed", "--repeats", "0"], "argument --repeats: must be >= 1; got 0"),
        (["speed", "--out", str(tmp)], "is a folder; --out names a .md file"),
        (["speed", "--out", str(tmp / "speed.txt")], "must end in .md"),
        (["speed", "--rows", "nope"], "unknown row(s) ['nope']"),
        (["train-stmp", "--gt", str(tmp / "missing"), "--format", "mot17"], "ground-truth folder not found"),
        (["train-stmp", "--gt", train_gt, "--format", "mot17", "--out", str(tmp / "w" / "stmp.pt")],
         "already exist(s); pass --exist-ok"),
        (["train-stmp", "--gt", train_gt, "--format", "mot17", "--epochs", "0"], "argument --epochs: must be >= 1"),
        (["detector", "train", "--data", str(tmp / "missing.yaml"), "--out", str(tmp / "det")],
         "already holds best.pt: pass --exist-ok"),
        (["detector", "train", "--data", str(tmp / "missing.yaml"), "--out", str(tmp / "fresh")], "missing.yaml"),
        (["tune", "--trials", "0"], "argument --trials: must be >= 1; got 0"),
        (["ablation", "--no-such-flag"], "unrecognized arguments: --no-such-flag"),
    ]


def test_every_user_error_is_one_line_and_exit_2_before_any_job(tmp_path, capsys, monkeypatch, no_jobs):
    monkeypatch.chdir(tmp_path)
    cases = _user_error_cases(tmp_path / "in")
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    for argv, needle in cases:
        rc, err = _cli(argv, capsys)
        _assert_one_line_error(rc, err, needle)
    # nothing written: no run folder, the existing results and weights untouched
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before
    assert (tmp_path / "in" / "old" / "mot17_ablation.md").read_text() == "committed table"
    assert (tmp_path / "in" / "w" / "stmp.pt").read_bytes() == b"weights"


def test_console_script_prints_no_traceback(tmp_path):
    """The installed ``socialtrack`` script itself: one line on stderr, exit status 2."""
    if not SOCIALTRACK.is_file():
        pytest.skip(f"no socialtrack script beside {sys.executable}")
    r = subprocess.run([str(SOCIALTRACK), "ablation", "--data", str(tmp_path / "missing")], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    _assert_one_line_error(r.returncode, r.stderr, "no such folder")


def test_a_genuine_bug_keeps_its_traceback(monkeypatch, tmp_path):
    """Only input errors are shortened: an exception while the jobs run propagates unchanged."""
    from socialtrack_plugins.evaluation import runner

    def boom(*a, **k):
        raise ValueError("a bug inside a job")

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(runner, "run_jobs", boom)
    with pytest.raises(ValueError, match="a bug inside a job"):
        main(["ablation", *QUICK])
    assert not (tmp_path / "runs").exists()


def test_ablation_writes_fresh_run_folders_and_prints_the_table(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    assert main(["ablation", *QUICK]) == 0
    out = capsys.readouterr().out
    assert "## Table 3: ByteTrack (boxmot)" in out and "| ByteTrack+VACKF+GMCS+STMP |" in out
    assert f"wrote {Path('runs/ablation/exp/mot17_ablation.md')}" in out
    first = (tmp_path / "runs" / "ablation" / "exp" / "mot17_ablation.md").read_text()
    assert main(["ablation", *QUICK]) == 0  # a second run does not touch the first one
    assert f"wrote {Path('runs/ablation/exp2/mot17_ablation.md')}" in capsys.readouterr().out
    assert (tmp_path / "runs" / "ablation" / "exp" / "mot17_ablation.md").read_text() == first
    assert {p.name for p in (tmp_path / "runs" / "ablation" / "exp2").iterdir()} == {
        "mot17_ablation.md", "mot17_ablation.json", "mot17_ablation.png"}
    assert list(tmp.iterdir()) == []  # the temporary result folders are gone
    # an explicit --out holding results: replaced only with --exist-ok
    target = tmp_path / "runs" / "ablation" / "exp"
    rc, err = _cli(["ablation", *QUICK, "--out", str(target)], capsys)
    _assert_one_line_error(rc, err, "--exist-ok")
    assert main(["ablation", *QUICK, "--out", str(target), "--exist-ok", "--name", "mot17_ablation"]) == 0
    assert (target / "mot17_ablation.md").read_text() != first  # new provenance (date, runtime)
    # --work-dir is kept, with the per-sequence result files
    work = tmp_path / "work"
    assert main(["ablation", *QUICK, "--work-dir", str(work)]) == 0
    assert (work / "boxmot-bytetrack-full" / "data" / "MOT17-09-FRCNN.txt").is_file()
    assert list(tmp.iterdir()) == []


def test_the_main_job_adds_baseline_vs_plus_and_prints_what_each_patched_row_ran(tmp_path, capsys, monkeypatch):
    """The default rows (the paper's and "plus"): Tables 3/4 hold the paper's rows, a "Baseline vs plus" table per
    tracker follows, and the report lists each patched row's effective settings as its tracker ran them."""
    import json

    monkeypatch.chdir(tmp_path)
    quick = ["--sequences", "MOT17-09-FRCNN", "--frames", "12", "--workers", "1", "--no-progress",
             "--no-idsw-analysis", "--out", "out"]
    assert main(["ablation", *quick]) == 0
    out = capsys.readouterr().out
    table3 = out[out.index("## Table 3: ByteTrack (boxmot)"):out.index("## Table 4")]
    assert "| ByteTrack+VACKF+GMCS+STMP |" in table3 and "ByteTrack+plus" not in table3
    for tracker in ("ByteTrack", "BoT-SORT"):
        section = out[out.index(f"## Baseline vs plus: {tracker} (boxmot)"):]
        assert f"| {tracker}+plus |" in section.split("\n\n")[1]
    report = (tmp_path / "out" / "mot17_ablation.md").read_text()
    data = json.loads((tmp_path / "out" / "mot17_ablation.json").read_text())
    from socialtrack_plugins.config import SocialTrackConfig

    ran = {t: {r["row"]["key"]: r["effective_config"] for r in rows} for t, rows in data["trackers"].items()}
    assert ran["bytetrack"]["plus"] == SocialTrackConfig.preset("plus").to_dict()  # boxmot ByteTrack: the preset
    botsort = SocialTrackConfig.from_dict(ran["botsort"]["plus"])  # BoT-SORT with its camera motion: host motion
    assert not botsort.vackf_acceleration and not botsort.frame_shift and botsort.confidence_weight == 0.0
    assert ran["bytetrack"]["baseline"] is None and ran["bytetrack"]["full"] == SocialTrackConfig().to_dict()
    assert "- BoT-SORT+plus: gmcs=False, stmp=False, vackf_acceleration=False, std_weight_acceleration" in report
    assert "- ByteTrack+VACKF+GMCS+STMP: the paper defaults" in report


def test_speed_writes_a_fresh_run_folder_and_removes_its_temp_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    argv = ["speed", "--sequences", "MOT17-09-FRCNN", "--frames", "10", "--trackers", "bytetrack", "--rows",
            "baseline,vackf"]
    assert main(argv) == 0
    assert (tmp_path / "runs" / "speed" / "exp" / "speed.md").is_file()
    assert list(tmp.iterdir()) == []
    out = tmp_path / "speed.md"
    out.write_text("kept")
    rc, err = _cli([*argv, "--out", str(out)], capsys)
    _assert_one_line_error(rc, err, "--exist-ok")
    assert out.read_text() == "kept"


def test_train_stmp_default_run_folder_and_no_silent_overwrite(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["train-stmp", "--gt", str(mot17_split("train-half").gt), "--format", "mot17", "--epochs", "1",
            "--batch-size", "64", "--max-windows", "200", "--quiet"]
    assert main(argv) == 0
    pt = tmp_path / "runs" / "train-stmp" / "exp" / "stmp_mot17.pt"
    assert pt.is_file() and pt.with_suffix(".json").is_file()
    weights = pt.read_bytes()
    rc, err = _cli([*argv, "--out", str(pt)], capsys)
    _assert_one_line_error(rc, err, "--exist-ok")
    assert pt.read_bytes() == weights
    assert main([*argv, "--out", str(pt), "--exist-ok", "--seed", "1"]) == 0
    assert pt.read_bytes() != weights


def _descendants(pid: int) -> list[int]:
    """Process ids below ``pid`` (psutil when installed, else /proc)."""
    try:
        import psutil
    except ImportError:
        children: dict[int, list[int]] = {}
        for d in Path("/proc").iterdir():
            if d.name.isdigit():
                try:
                    ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
                except (OSError, IndexError, ValueError):
                    continue
                children.setdefault(ppid, []).append(int(d.name))
        out, todo = [], [pid]
        while todo:
            kids = children.get(todo.pop(), [])
            out += kids
            todo += kids
        return out
    try:
        return [p.pid for p in psutil.Process(pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to follow the worker processes")
@pytest.mark.parametrize("target", ["process", "group"])
def test_ctrl_c_ends_the_worker_pool_at_once_and_leaves_nothing(tmp_path, target):
    """SIGINT to the main process only, or to its whole process group as a terminal's Ctrl-C does, while two
    workers run: exit 130 without finishing the jobs left, no worker left, no temporary folder, no output."""
    if not SOCIALTRACK.is_file():
        pytest.skip(f"no socialtrack script beside {sys.executable}")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp))
    # a terminal's Ctrl-C: the child starts with SIGINT at its default action. (Started from a non-interactive
    # shell's background job, this test inherits SIGINT ignored; Python then keeps it ignored in the child.)
    p = subprocess.Popen([str(SOCIALTRACK), "ablation", "--sequences", "MOT17-04-FRCNN,MOT17-02-FRCNN",
                          "--workers", "2", "--no-progress"], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        workers: list[int] = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and p.poll() is None:  # the pool's workers running, the temp folder made
            workers = _descendants(p.pid)
            if len(workers) >= 2 and any(tmp.iterdir()):
                break
            time.sleep(0.2)
        time.sleep(3)
        workers = sorted(set(workers) | set(_descendants(p.pid)))
        if p.poll() is not None:  # it ended before the signal: say how
            tail = p.stdout.read().decode()[-3000:]
            pytest.fail(f"the ablation ended before the signal (exit {p.returncode}):\n{tail}")
        assert len(workers) >= 2, "the ablation did not start its workers"
        if target == "group":
            os.killpg(p.pid, signal.SIGINT)
        else:
            p.send_signal(signal.SIGINT)
        try:  # a hang guard, not a speed margin: the 24 jobs left take minutes, an orderly exit well under this
            out, _ = p.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            pytest.fail("the ablation was still running 60 s after the signal")
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    text = out.decode(errors="replace")
    assert p.returncode == 130, text
    deadline = time.monotonic() + 10  # the workers may still be in the kernel's exit path
    while time.monotonic() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.1)
    assert [w for w in workers if _alive(w)] == [], "worker processes left running"
    assert list(tmp.iterdir()) == [], "temporary folder left"
    assert not (tmp_path / "runs").exists(), "partial output written"
    assert "socialtrack: interrupted" in text
    if target == "process":  # the workers got no signal: the only output is the parent's line
        assert "Traceback" not in text, text


def test_detector_train_default_run_folder(tmp_path, monkeypatch):
    pytest.importorskip("torch")
    from socialtrack_plugins.detector.synthetic import write_yolo_dataset

    root = write_yolo_dataset(tmp_path / "syn", num_train=2, num_val=1, size=64, seed=2)
    monkeypatch.chdir(tmp_path)
    argv = ["detector", "train", "--data", str(root / "data.yaml"), "--epochs", "1", "--batch", "2", "--imgsz", "64",
            "--warmup-iters", "1"]
    assert main(argv) == 0
    out = tmp_path / "runs" / "detector" / "exp"
    assert {"last.pt", "best.pt", "results.csv"} <= {p.name for p in out.iterdir()}


def test_bad_motchallenge_data_is_one_line_naming_file_and_line_before_any_job(tmp_path, capsys, monkeypatch, no_jobs):
    """issue 31 item 10: a bad det.txt score, a duplicate GT (frame, id), a seqinfo.ini without [Sequence] or with a
    duplicate key, a sequence folder without seqinfo.ini: one line naming the file (and line), exit 2, no job."""
    monkeypatch.chdir(tmp_path)
    info = "[Sequence]\nname=S\nimDir=img1\nframeRate=30\nseqLength=5\nimWidth=640\nimHeight=480\n"
    gt = "".join(f"{f},1,10,20,30,60,1,1,1\n" for f in range(1, 6))
    det = "".join(f"{f},-1,10,20,30,60,0.9,-1,-1,-1\n" for f in range(1, 6))

    def folder(name, *, info=info, gt=gt, det=det):
        seq = tmp_path / name / "S"
        (seq / "gt").mkdir(parents=True)
        (seq / "det").mkdir()
        if info is not None:
            (seq / "seqinfo.ini").write_text(info)
        (seq / "gt" / "gt.txt").write_text(gt)
        (seq / "det" / "det.txt").write_text(det)
        return tmp_path / name

    cases = [
        (folder("score", det=det.replace("0.9", "1.7", 1)), "S/det/det.txt:1: detection score 1.7 outside [0, 1]"),
        (folder("neg", det=det.replace("0.9", "-0.2", 1)), "S/det/det.txt:1: detection score -0.2 outside [0, 1]"),
        (folder("dup", gt=gt + "3,1,11,20,30,60,1,1,1\n"), "S/gt/gt.txt:6: duplicate (frame, id) = (3, 1)"),
        (folder("sixcol", gt="".join(f"{f},1,10,20,30,60\n" for f in range(1, 6))), "S/gt/gt.txt:1: 6 columns"),
        (folder("emptygt", gt=""), "S/gt/gt.txt: empty"),
        (folder("nosection", info=info.replace("[Sequence]", "[Seq]")), "S/seqinfo.ini: no [Sequence] section"),
        (folder("dupkey", info=info + "seqLength=9\n"), "S/seqinfo.ini:8: duplicate key 'seqlength'"),
        (folder("noinfo", info=None), "S/seqinfo.ini: missing"),
    ]
    for root, needle in cases:
        rc, err = _cli(["ablation", "--dataset", "mot", "--data", str(root), "--trackers", "bytetrack",
                        "--rows", "baseline", "--workers", "1", "--no-progress"], capsys)
        _assert_one_line_error(rc, err, needle)
    assert not (tmp_path / "runs").exists()


def test_ablation_rows_help_names_every_row(capsys, monkeypatch):
    """``socialtrack ablation --help`` lists every row key the runner knows (the paper's, the presets', the parts)."""
    from socialtrack_plugins.cli import main
    from socialtrack_plugins.evaluation import ablation as A

    monkeypatch.setenv("COLUMNS", "100000")  # argparse wraps at the terminal width: one line per option
    with pytest.raises(SystemExit):
        main(["ablation", "--help"])
    rows_help = next(ln for ln in capsys.readouterr().out.splitlines() if ln.strip().startswith("--rows ROWS "))
    named = set(re.findall(r"[a-z_]+", rows_help))
    assert [r.key for r in (*A.ROWS, *A.PLUS_ROWS) if r.key not in named] == []
