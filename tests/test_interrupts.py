"""Issue 31 items 8 and 9: ``socialtrack ablation`` / ``tune`` stopped by a signal, and the result files it writes.

* Item 8: SIGTERM (what ``timeout`` or a scheduler sends) ends the worker pool at once, removes the temporary folder
  and exits with status 143, as Ctrl-C does with 130.
* Item 9: result and report files are written whole or not at all (a temporary file in the same folder, then
  ``os.replace``); a rerun into a ``--work-dir`` that holds this run's result files is refused unless ``--exist-ok``;
  two runs naming the same ``--out`` at once cannot both start.

The signal tests start the real command on the bundled data and make the outcome independent of timing: they wait
(bounded, generously) until the worker processes exist, then *stop* them (SIGSTOP), so that no job can finish before
the signal, and only then signal the main process. A fix that merely asks the workers to end (SIGTERM, which a
stopped process does not act on) leaves them behind; the pool must be ended for good.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("boxmot")
pytest.importorskip("trackeval")

from socialtrack_plugins import cmdline  # noqa: E402
from socialtrack_plugins.cli import main  # noqa: E402

SOCIALTRACK = Path(sys.executable).with_name("socialtrack")
TINY = ["--frames", "30", "--sequences", "MOT17-02-FRCNN", "--no-progress"]
ABLATION = ["ablation", *TINY, "--trackers", "bytetrack", "--rows", "baseline", "--no-idsw-analysis"]
RESULT = Path("boxmot-bytetrack-baseline") / "data" / "MOT17-02-FRCNN.txt"
"""The one result file of ``ABLATION``, relative to its work dir."""
WAIT = 300.0
"""Seconds: bound of every wait for the command to reach a state (start-up imports torch on 2 shared cores)."""

needs_proc = pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to follow the worker processes")


# ---- processes -----------------------------------------------------------------------------------------------------
def _stat(pid: int) -> list[str] | None:
    """Fields of ``/proc/<pid>/stat`` after the command name (state first), or None when there is no such process."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None


def _descendants(pid: int) -> dict[int, str]:
    """``{pid: start time}`` of every process below ``pid`` (the start time tells a reused pid apart)."""
    children: dict[int, list[tuple[int, str]]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            st = _stat(int(d.name))
            if st is not None:
                children.setdefault(int(st[1]), []).append((int(d.name), st[19]))
    out: dict[int, str] = {}
    todo = [pid]
    while todo:
        for kid, start in children.get(todo.pop(), []):
            out[kid] = start
            todo.append(kid)
    return out


def _is_worker(pid: int) -> bool:
    """A multiprocessing worker (spawned: ``spawn_main`` on its command line), not the resource tracker."""
    try:
        return b"spawn_main" in Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False


def _alive(pid: int, start: str) -> bool:
    """The process that had this pid and start time still exists and is not a zombie."""
    st = _stat(pid)
    return st is not None and st[19] == start and st[0] != "Z"


def _wait_until(p: subprocess.Popen, log: Path, what: str, cond, timeout: float = WAIT):
    """Poll ``cond()`` until it returns something true; fail (with the log) if ``p`` ends or ``timeout`` passes."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = cond()
        if got:
            return got
        if p.poll() is not None:
            pytest.fail(f"the command ended (exit {p.returncode}) before {what}:\n{log.read_text()[-3000:]}")
        time.sleep(0.1)
    pytest.fail(f"no {what} within {timeout:.0f} s:\n{log.read_text()[-3000:]}")


def _start(argv: list[str], cwd: Path, log: Path, tmpdir: Path) -> subprocess.Popen:
    """The real command in a new session, its output into ``log`` (a pipe would be held open by a stopped worker)."""
    if not SOCIALTRACK.is_file():
        pytest.skip(f"no socialtrack script beside {sys.executable}")
    with open(log, "wb") as fh:
        return subprocess.Popen([str(SOCIALTRACK), *argv], cwd=cwd, env=dict(os.environ, TMPDIR=str(tmpdir)),
                                stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)


def _stop_workers(p: subprocess.Popen, log: Path, at_least: int) -> dict[int, str]:
    """Wait until ``p`` has ``at_least`` worker processes, SIGSTOP every worker it has; returns them."""
    def workers():
        found = {pid: s for pid, s in _descendants(p.pid).items() if _is_worker(pid)}
        return found if len(found) >= at_least else None

    stopped = _wait_until(p, log, f"{at_least} worker process(es)", workers)
    for pid in stopped:
        os.kill(pid, signal.SIGSTOP)
    late = {pid: s for pid, s in _descendants(p.pid).items() if _is_worker(pid) and pid not in stopped}
    for pid in late:
        os.kill(pid, signal.SIGSTOP)
    return {**stopped, **late}


def _start_stopped(argv: list[str], tmp_path: Path, at_least: int) -> tuple[subprocess.Popen, dict[int, str], Path,
                                                                             Path]:
    """``_start`` the command in ``tmp_path`` (its TMPDIR ``tmp_path/tmp``, its output ``tmp_path/log.txt``) and
    ``_stop_workers`` it; the command is killed if its workers were not found. Returns (process, stopped workers,
    log, TMPDIR)."""
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    log = tmp_path / "log.txt"
    p = _start(argv, tmp_path, log, tmpdir)
    workers: dict[int, str] = {}
    try:
        workers = _stop_workers(p, log, at_least)
    finally:
        if not workers:
            p.kill()
            p.wait()
    return p, workers, log, tmpdir


def _kill_left(procs: dict[int, str]) -> None:
    """End what a failed test left running (only the processes this test started, by pid)."""
    for pid, start in procs.items():
        if _alive(pid, start):
            os.kill(pid, signal.SIGKILL)
            os.kill(pid, signal.SIGCONT)


def _sigterm_and_check(p: subprocess.Popen, log: Path, workers: dict[int, str], tmpdir: Path) -> str:
    """SIGTERM the main process; it exits with 143, every worker ended before it did, nothing is left below it and
    the temporary folder is gone. Returns the command's output."""
    others = {pid: s for pid, s in _descendants(p.pid).items() if pid not in workers}  # e.g. the resource tracker
    try:
        p.send_signal(signal.SIGTERM)
        try:
            p.wait(timeout=WAIT)
        except subprocess.TimeoutExpired:
            pytest.fail(f"no exit within {WAIT:.0f} s of SIGTERM:\n{log.read_text()[-3000:]}")
        text = log.read_text()
        assert p.returncode == 143, text[-3000:]
        # the main process ends its workers before it exits: none may be alive now, not even a stopped one
        assert [pid for pid, s in workers.items() if _alive(pid, s)] == [], "worker processes outlived the command"
        deadline = time.monotonic() + WAIT  # helpers such as the resource tracker end once the workers are gone
        while time.monotonic() < deadline and any(_alive(pid, s) for pid, s in others.items()):
            time.sleep(0.1)
        assert [pid for pid, s in others.items() if _alive(pid, s)] == [], "helper processes left running"
        assert list(tmpdir.iterdir()) == [], "temporary folder left"
        return text
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        _kill_left({**workers, **others})


# ---- item 8: SIGTERM -----------------------------------------------------------------------------------------------
@needs_proc
def test_item8_sigterm_ends_the_ablation_pool_and_leaves_nothing(tmp_path):
    """SIGTERM to ``ablation --workers 2`` while its worker runs: exit status 143, no worker left (the stopped one
    included), no temporary folder, no ``--out`` folder (it held only this run's reservation), no lock left."""
    out = tmp_path / "out"
    p, workers, log, tmpdir = _start_stopped([*ABLATION, "--workers", "2", "--out", str(out)], tmp_path, at_least=1)
    text = _sigterm_and_check(p, log, workers, tmpdir)
    assert "socialtrack: terminated (SIGTERM)" in text and "Traceback" not in text, text[-3000:]
    assert not out.exists(), sorted(out.rglob("*"))
    assert not (tmp_path / "runs").exists(), "partial output written"


@needs_proc
def test_item8_sigterm_ends_the_tune_workers_and_leaves_nothing(tmp_path):
    """SIGTERM to ``tune --workers 2`` while both trial processes run: exit status 143, both ended (stopped or
    not), the temporary folder removed."""
    p, workers, log, tmpdir = _start_stopped(["tune", *TINY, "--tracker", "bytetrack", "--workers", "2", "--trials",
                                              "2"], tmp_path, at_least=2)
    _sigterm_and_check(p, log, workers, tmpdir)


def test_item8_sigterm_handler_is_installed_only_while_a_command_runs(monkeypatch):
    """The handler raises ``Terminated`` (a ``KeyboardInterrupt``, so every Ctrl-C clean-up path runs), a repeated
    SIGTERM while unwinding is not raised again, and the previous handler is back afterwards."""
    before = signal.getsignal(signal.SIGTERM)
    seen = []
    with pytest.raises(cmdline.Terminated):
        with cmdline.sigterm_as_interrupt():
            assert cmdline.interrupt_status() == 130
            try:
                os.kill(os.getpid(), signal.SIGTERM)
                for _ in range(1000):  # the handler runs at the next bytecode boundary
                    time.sleep(0.001)
            except KeyboardInterrupt as exc:
                seen.append(type(exc))
                os.kill(os.getpid(), signal.SIGTERM)  # a second one while cleaning up: ignored
                time.sleep(0.01)
                assert cmdline.interrupt_status() == 143
                raise
    assert seen == [cmdline.Terminated]
    assert signal.getsignal(signal.SIGTERM) == before
    assert cmdline.interrupt_status() == 130


# ---- item 9: whole files, no silent replacement, one run per output folder -----------------------------------------
def test_item9_atomic_path_writes_whole_or_not_at_all(tmp_path):
    target = tmp_path / "sub" / "table.md"
    with cmdline.atomic_path(target) as tmp:
        assert tmp.parent == target.parent and tmp.suffix == ".md" and tmp != target
        tmp.write_text("first\n")
        assert not target.exists()  # nothing at the final name until the file is complete
    assert target.read_text() == "first\n"
    mode = target.stat().st_mode & 0o777
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask  # as open() would have made it, not mkstemp's 0600
    with pytest.raises(KeyboardInterrupt):
        with cmdline.atomic_path(target) as tmp:
            tmp.write_text("sec")
            raise KeyboardInterrupt
    assert target.read_text() == "first\n"
    assert sorted(p.name for p in target.parent.iterdir()) == ["table.md"]
    cmdline.atomic_write_text(target, "second\n")
    assert target.read_text() == "second\n"
    assert sorted(p.name for p in target.parent.iterdir()) == ["table.md"]


def test_item9_an_interrupted_result_file_is_not_kept(tmp_path, monkeypatch, capsys):
    """Ctrl-C while a result file is being written (here: after half its rows) leaves no result file at its name,
    and no partial file in the work dir (a stale one from a killed worker is removed too)."""
    from socialtrack_plugins.data import mot
    from socialtrack_plugins.evaluation import runner

    def half_then_interrupt(path, rows):
        mot.write_results(path, rows[: len(rows) // 2])
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "write_results", half_then_interrupt)
    wd = tmp_path / "wd"
    stale = wd / RESULT.parent / f".{RESULT.name}.0123abcd.partial.txt"  # what a SIGKILLed writer leaves
    stale.parent.mkdir(parents=True)
    stale.write_text("1,1,0,0,1,1,1,-1,-1,-1\n")
    monkeypatch.chdir(tmp_path)
    assert main([*ABLATION, "--workers", "1", "--work-dir", str(wd)]) == 130
    assert not (wd / RESULT).exists(), "a truncated result file was kept"
    assert [p for p in wd.rglob("*") if ".partial" in p.name] == []
    assert not (wd / cmdline.LOCK_NAME).exists()


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """One real ablation run: ``(folder, work dir, out)``."""
    base = tmp_path_factory.mktemp("run")
    wd, out = base / "wd", base / "out"
    cwd = os.getcwd()
    os.chdir(base)
    try:
        assert main([*ABLATION, "--workers", "1", "--work-dir", str(wd), "--out", str(out)]) == 0
    finally:
        os.chdir(cwd)
    assert (wd / RESULT).is_file() and (out / "mot17_ablation.png").is_file()
    return base, wd, out


def test_item9_rerun_into_a_work_dir_with_its_result_files_is_refused(finished_run, tmp_path, monkeypatch, capsys):
    """The same run again into the same ``--work-dir`` is refused before any job (one line, status 2) and the
    earlier result file is untouched; with ``--exist-ok`` it is replaced."""
    import shutil

    _, wd_done, out_done = finished_run
    wd = tmp_path / "wd"
    shutil.copytree(wd_done, wd)
    before = (wd / RESULT).read_bytes()
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    assert main([*ABLATION, "--workers", "1", "--work-dir", str(wd)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("socialtrack: error: --work-dir ") and err.count("\n") == 1, err
    assert str(RESULT) in err and "--exist-ok" in err, err
    assert (wd / RESULT).read_bytes() == before
    assert not (tmp_path / "runs").exists()
    (wd / RESULT).write_text("")  # so that the replacement shows
    assert main([*ABLATION, "--workers", "1", "--work-dir", str(wd), "--exist-ok"]) == 0
    assert (wd / RESULT).read_bytes() == before
    assert not (wd / cmdline.LOCK_NAME).exists()  # every run released its hold, the first one's included
    assert not (wd_done / cmdline.LOCK_NAME).exists() and not (out_done / cmdline.LOCK_NAME).exists()


def test_item9_an_interrupted_report_keeps_the_earlier_files_whole(finished_run, tmp_path, monkeypatch):
    """Rewriting a report (here its plot, interrupted half-way) leaves the earlier .png as it was, no partial file."""
    import shutil

    import matplotlib.figure

    from socialtrack_plugins.evaluation import report

    _, _, out_done = finished_run
    out = tmp_path / "out"
    shutil.copytree(out_done, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def half_a_plot(fig, path, **kw):
        Path(path).write_bytes(before["mot17_ablation.png"][:100])
        raise KeyboardInterrupt

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", half_a_plot)
    with pytest.raises(KeyboardInterrupt):
        report.rebuild_report(out / "mot17_ablation.json")
    assert (out / "mot17_ablation.png").read_bytes() == before["mot17_ablation.png"]
    assert sorted(p.name for p in out.iterdir()) == sorted(before)


def test_item9_a_folder_held_by_a_run_is_refused_to_another(tmp_path, monkeypatch, capsys):
    """The reservation itself: a second hold of the same folder fails with one line naming the holder, and the
    folder it had to create is removed again when the hold ends empty."""
    out = tmp_path / "a" / "out"
    with cmdline.reserve_dir(out, flag="--out"):
        assert (out / cmdline.LOCK_NAME).is_file()
        with pytest.raises(cmdline.UsageError, match=rf"--out {out} is in use by another socialtrack run \(pid "
                                                     rf"{os.getpid()}"):
            with cmdline.reserve_dir(out, flag="--out"):
                pass
        assert (out / cmdline.LOCK_NAME).is_file()  # the refused hold did not release the first
    assert not (tmp_path / "a").exists()
    (out).mkdir(parents=True)
    (out / "keep.md").write_text("x")
    with pytest.raises(cmdline.UsageError, match="already holds keep.md"):
        with cmdline.reserve_dir(out, flag="--out", files=["keep.md"]):
            pass
    assert sorted(p.name for p in out.iterdir()) == ["keep.md"]


@needs_proc
def test_item9_two_runs_with_the_same_out_at_once_cannot_both_start(tmp_path, monkeypatch, capsys):
    """Run A holds ``--out`` while its (stopped) worker runs; run B naming the same ``--out`` is refused before any
    job, although A has written nothing there yet. A then finishes normally and releases the folder."""
    out = tmp_path / "out"
    p, workers, log, _ = _start_stopped([*ABLATION, "--workers", "2", "--out", str(out)], tmp_path, at_least=1)
    try:
        assert not (out / "mot17_ablation.md").exists()
        monkeypatch.chdir(tmp_path)
        capsys.readouterr()
        rc = main([*ABLATION, "--workers", "1", "--out", str(out)])
        err = capsys.readouterr().err
        assert rc == 2, err
        assert err.startswith(f"socialtrack: error: --out {out} is in use by another socialtrack run (pid {p.pid}")
        assert err.count("\n") == 1, err
        for pid in workers:
            os.kill(pid, signal.SIGCONT)
        p.wait(timeout=WAIT)
        assert p.returncode == 0, log.read_text()[-3000:]
        assert (out / "mot17_ablation.md").is_file()
        assert not (out / cmdline.LOCK_NAME).exists()
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        _kill_left(workers)
