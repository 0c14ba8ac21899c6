"""Several ``socialtrack tune`` processes on one study, on each storage a user would share: a real PostgreSQL
server (the several-machines case), an SQLite file and an Optuna journal (one machine).

Each test runs the command as a user would, on a few frames of one bundled MOT17 train-half sequence: two processes
start on a new study at once (2 trials each), a third is killed in the middle of a trial, a fourth resumes; then
the study must hold distinct configurations, the base configuration evaluated once, the killed trial failed and
its configuration run again, and ``--report`` must write ``best.yaml`` / ``tune.md`` of the whole study from any
folder. On the SQLAlchemy storages the killed trial is made to look as if it ran on another machine, so only its
heartbeat can tell that it died; on the journal (no heartbeat) the same machine's process check does.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

optuna = pytest.importorskip("optuna")
pytest.importorskip("boxmot")
pytest.importorskip("trackeval")

from socialtrack_plugins.cli import main
from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.evaluation import tune as T

HEARTBEAT_S = 1
QUICK = ["tune", "--dataset", "mot17", "--sequences", "MOT17-09-FRCNN", "--frames", "40", "--no-progress",
         "--study", "s", "--heartbeat", str(HEARTBEAT_S)]
WAIT_S = 300


@pytest.fixture(scope="module")
def postgres():
    pytest.importorskip("psycopg")
    import postgres_server as P

    if P.server_binaries() is None:
        if os.environ.get("CI"):
            pytest.fail("no PostgreSQL server binaries: .ci/run installs them (apt-get install postgresql)")
        pytest.skip("no PostgreSQL server binaries (apt-get install postgresql, or set SOCIALTRACK_PG_BIN)")
    server = P.start_server()
    try:
        yield server
    finally:
        P.stop_server(server)


@pytest.fixture(params=["postgresql", "sqlite", "journal"])
def storage(request, tmp_path) -> str:
    if request.param == "postgresql":
        server = request.getfixturevalue("postgres")
        return server.url(f"tune_{os.getpid()}_{int(time.time() * 1000) % 10**8}")
    (tmp_path / "shared").mkdir()
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'shared' / 'study.db'}"
    return f"journal:{tmp_path / 'shared' / 'journal.log'}"


def _start(storage: str, out: Path, trials: int, log: Path) -> subprocess.Popen:
    argv = [sys.executable, "-m", "socialtrack_plugins.cli", *QUICK, "--storage", storage, "--trials", str(trials),
            "--out", str(out)]
    return subprocess.Popen(argv, stdout=log.open("w"), stderr=subprocess.STDOUT, cwd=out.parent)


def _finish(p: subprocess.Popen, log: Path) -> None:
    try:
        rc = p.wait(timeout=WAIT_S)
    except subprocess.TimeoutExpired:
        p.kill()
        raise AssertionError(f"tune process did not finish in {WAIT_S} s:\n{log.read_text()}")
    assert rc == 0, f"tune exited {rc}:\n{log.read_text()}"


def _study(storage: str):
    spec = T.resolve_storage(storage, Path("."))
    return optuna.load_study(study_name="s", storage=T.optuna_storage(spec))


def _evaluated(trials):
    """Trials whose configuration was evaluated (finished with metrics, or killed while running)."""
    return [t for t in trials if "repeats" not in t.user_attrs and "config" in t.user_attrs]


def _check_study(trials) -> None:
    S = optuna.trial.TrialState
    complete = [t for t in trials if t.state == S.COMPLETE]
    configs = [repr(sorted(t.user_attrs["config"].items())) for t in complete]
    assert len(set(configs)) == len(configs), "two finished trials ran one configuration"
    assert sum(1 for t in complete if t.user_attrs.get("role") == "base") == 1, "the base configuration ran twice"
    assert all(t.state in (S.COMPLETE, S.FAIL) for t in trials), [t.state for t in trials]


def _wait_for_running_trial(p: subprocess.Popen, storage: str, log: Path):
    """The trial that process ``p`` is evaluating, once it has recorded its configuration."""
    study = _study(storage)  # opened once: each read below sees the trials that other processes add
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        assert p.poll() is None, f"the third process ended before it was killed:\n{log.read_text()}"
        for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
            if (t.user_attrs.get("process") or {}).get("pid") == p.pid and "config" in t.user_attrs:
                return t
        time.sleep(0.05)
    raise AssertionError("the third process never ran a trial")


def test_workers_share_one_study_and_a_killed_worker_is_recovered(storage, tmp_path):
    S = optuna.trial.TrialState
    logs = {k: tmp_path / f"{k}.log" for k in "abcd"}
    # two processes start on a new study at the same moment
    a = _start(storage, tmp_path / "a", 2, logs["a"])
    b = _start(storage, tmp_path / "b", 2, logs["b"])
    _finish(a, logs["a"])
    _finish(b, logs["b"])
    trials = _study(storage).get_trials(deepcopy=False)
    assert sum(1 for t in _evaluated(trials) if t.state == S.COMPLETE) == 4
    assert {t.user_attrs["process"]["pid"] for t in _evaluated(trials)} == {a.pid, b.pid}
    _check_study(trials)
    for out in ("a", "b"):  # each wrote its outputs from the shared study
        assert SocialTrackConfig.from_yaml(tmp_path / out / "best.yaml") is not None

    # a third is killed in the middle of a trial
    c = _start(storage, tmp_path / "c", 3, logs["c"])
    victim = _wait_for_running_trial(c, storage, logs["c"])
    os.kill(c.pid, signal.SIGKILL)
    c.wait(timeout=30)
    elsewhere = not storage.startswith("journal:")
    if elsewhere:  # as if it had run on another machine: only its heartbeat can tell that it died
        study = _study(storage)
        study._storage.set_trial_user_attr(victim._trial_id, "process", {"host": "another-machine", "pid": c.pid})
        time.sleep(2 * HEARTBEAT_S + 1.5)  # its heartbeat is now older than the grace period (SQLite: whole seconds)
    assert _study(storage).trials[victim.number].state == S.RUNNING

    # a fourth resumes the study
    d = _start(storage, tmp_path / "d", 2, logs["d"])
    _finish(d, logs["d"])
    trials = _study(storage).get_trials(deepcopy=False)
    assert trials[victim.number].state == S.FAIL
    retries = [t for t in trials if t.user_attrs.get("retry_of") == victim.number]
    assert len(retries) == 1 and retries[0].state == S.COMPLETE
    assert retries[0].user_attrs["config"] == victim.user_attrs["config"]
    assert retries[0].user_attrs["process"]["pid"] == d.pid
    if elsewhere:
        assert "heartbeat" in retries[0].user_attrs["retry_reason"]
    else:
        assert "interrupted" in trials[victim.number].user_attrs
    assert sum(1 for t in _evaluated(trials) if t.user_attrs["process"]["pid"] == d.pid) == 2
    _check_study(trials)

    # any machine writes the study's outputs from the shared study
    report = tmp_path / "report"
    assert main(["tune", "--report", "--storage", storage, "--study", "s", "--out", str(report)]) == 0
    study = _study(storage)
    best = SocialTrackConfig.from_yaml(report / "best.yaml")
    assert best.to_dict() == SocialTrackConfig.from_dict(study.best_trial.user_attrs["config"]).to_dict()
    assert f"# trial: {study.best_trial.number}" in (report / "best.yaml").read_text()
    md = (report / "tune.md").read_text()
    for t in trials:
        assert f"\n| {t.number} | " in md
    assert f"| {victim.number} | FAIL, run again as {retries[0].number} |" in md
    assert f"(re-run of {victim.number})" in md
    assert "processes: 4 on " in md
