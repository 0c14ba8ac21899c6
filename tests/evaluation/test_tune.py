"""socialtrack tune: search-space validation and the study loop (resume, outputs), on a cheap analytic objective.

The end-to-end run on real bundled data (runner + TrackEval) is in test_tune_cli.py.
"""
from __future__ import annotations

import os
import time

import pytest

optuna = pytest.importorskip("optuna")

from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.evaluation import tune as T


def _space(params, fixed=None):
    return T.SearchSpace.from_dict({"params": params, **({"fixed": fixed} if fixed else {})})


@pytest.mark.parametrize(
    "params, fixed, needle",
    [
        ({"gmcs_similarity_treshold": {"type": "float", "low": 0.1, "high": 1}}, None, "gmcs_similarity_treshold"),
        ({"vackf": {"type": "float", "low": 0, "high": 1}}, None, "vackf is a bool field"),
        ({"gmcs_noise_scale": {"type": "float", "low": 2.0, "high": 1.0}}, None, "gmcs_noise_scale: empty range"),
        ({"gmcs_noise_scale": {"type": "float", "low": 0.0, "high": 1.0}}, None, "gmcs_noise_scale=0.0 is refused"),
        ({"gmcs_noise_scale": {"type": "float", "low": 0.0, "high": 1.0, "log": True}}, None, "log scale needs low > 0"),
        ({"gmcs_noise_scale": {"type": "float", "low": 1, "high": 2, "when": "gmcs_min_speed"}}, None, "boolean"),
        ({"gmcs_noise_scale": {"type": "float", "low": 1, "high": 2, "when": "gmcs"}}, {"gmcs": False}, "never be sampled"),
        ({"stmp_weights": {"type": "categorical", "choices": ["mot17", "sideways"]}}, None,
         "stmp_weights='sideways'"),
        ({"lowq_max_missed": {"type": "int", "low": 0.5, "high": 3}}, None, "integer low/high"),
        ({"gmcs_noise_scale": {"type": "float", "low": 1, "high": 2, "step": 0.1, "log": True}}, None, "step and log"),
        ({"gmcs_noise_scale": {"type": "float", "low": 1, "high": 2, "lo": 3}}, None, "unknown key"),
    ],
)
def test_invalid_space_is_refused_naming_the_field(params, fixed, needle):
    with pytest.raises(ValueError, match=needle.replace("(", r"\(").replace("[", r"\[")):
        _space(params, fixed)


def test_shipped_default_space_is_valid_and_reproduces_the_defaults():
    space = T.SearchSpace.from_yaml(T.default_space_path())
    base = SocialTrackConfig()
    params = space.base_params(base)
    trial = optuna.trial.FixedTrial(params)
    assert space.sample(trial, base) == base


def test_conditional_parameters_follow_their_toggle():
    space = _space({"gmcs": {"type": "bool"},
                    "gmcs_noise_scale": {"type": "float", "low": 1.0, "high": 4.0, "when": "gmcs"}})
    base = SocialTrackConfig()
    off = space.sample(optuna.trial.FixedTrial({"gmcs": False}), base)
    assert off.gmcs is False and off.gmcs_noise_scale == base.gmcs_noise_scale
    on = space.sample(optuna.trial.FixedTrial({"gmcs": True, "gmcs_noise_scale": 3.5}), base)
    assert on.gmcs is True and on.gmcs_noise_scale == 3.5


def _evaluate(cfg):
    # a smooth analytic objective with its maximum at gmcs_noise_scale = 3 (per "dataset"), unpatched = 50
    if cfg is None:
        return {"a": {"HOTA": 50.0, "IDF1": 60.0, "MOTA": 70.0, "IDSW": 100}}
    x = cfg.gmcs_noise_scale
    return {"a": {"HOTA": 60.0 - (x - 3.0) ** 2, "IDF1": 61.0, "MOTA": 70.0, "IDSW": 90},
            "b": {"HOTA": 58.0 - (x - 3.0) ** 2, "IDF1": 59.0, "MOTA": 70.0, "IDSW": 95}}


def test_study_resumes_and_writes_a_loadable_best_yaml(tmp_path):
    space = _space({"gmcs_noise_scale": {"type": "float", "low": 0.5, "high": 6.0}})
    storage = T.resolve_storage(None, tmp_path)
    kw = dict(storage=storage, study_name="s", objective="HOTA", seed=0, space=space, base=SocialTrackConfig(),
              evaluate=_evaluate, n_trials=2, progress=False)
    r1 = T.run_study(**kw)
    assert [t["state"] for t in r1.trials] == ["COMPLETE", "COMPLETE"]
    assert r1.base is not None and r1.base["number"] == 0  # trial 0 is the base configuration
    assert r1.base["value"] == pytest.approx(59.0 - (2.0 - 3.0) ** 2)  # mean over the two datasets
    r2 = T.run_study(**kw)
    assert len(r2.trials) == 4
    assert r2.best["value"] == max(t["value"] for t in r2.trials)
    paths = T.write_outputs(r2, tmp_path / "out", header={"dataset": "a+b", "split": "train-half"},
                            study=optuna.load_study(study_name="s", storage=T.optuna_storage(storage)))
    cfg = SocialTrackConfig.from_yaml(paths["best"])
    assert cfg.gmcs_noise_scale == pytest.approx(r2.best["params"]["gmcs_noise_scale"])
    text = paths["best"].read_text()
    assert "# study: s" in text and "# objective: HOTA" in text and "# split: train-half" in text
    md = paths["md"].read_text()
    assert "unpatched host" in md and "base config (trial 0)" in md
    assert paths["history"].stat().st_size > 0


def test_resuming_with_another_objective_is_refused(tmp_path):
    space = _space({"gmcs_noise_scale": {"type": "float", "low": 0.5, "high": 6.0}})
    storage = T.resolve_storage(None, tmp_path)
    T.run_study(storage=storage, study_name="s", objective="HOTA", seed=0, space=space, base=SocialTrackConfig(),
                evaluate=_evaluate, n_trials=1, progress=False)
    with pytest.raises(ValueError, match="optimises HOTA"):
        T.run_study(storage=storage, study_name="s", objective="IDF1", seed=0, space=space,
                    base=SocialTrackConfig(), evaluate=_evaluate, n_trials=1, progress=False)


def test_journal_storage_and_minimised_idsw(tmp_path):
    space = _space({"gmcs_noise_scale": {"type": "float", "low": 0.5, "high": 6.0}})
    storage = T.resolve_storage(f"journal:{tmp_path / 'j.log'}", tmp_path)

    def ev(cfg):
        if cfg is None:
            return {"a": {"IDSW": 100.0}}
        return {"a": {"IDSW": 80.0 + abs(cfg.gmcs_noise_scale - 2.5)}}

    r = T.run_study(storage=storage, study_name="j", objective="IDSW", seed=1, space=space,
                    base=SocialTrackConfig(), evaluate=ev, n_trials=3, progress=False)
    assert r.best["value"] == min(t["value"] for t in r.trials if t["value"] is not None)


def test_bad_storage_string_is_refused(tmp_path):
    with pytest.raises(ValueError, match="SQLAlchemy URL"):
        T.resolve_storage("study.db", tmp_path)


def _evaluate_top_level(cfg):
    return _evaluate(cfg)


def test_parallel_workers_share_a_journal_study(tmp_path):
    space = _space({"gmcs_noise_scale": {"type": "float", "low": 0.5, "high": 6.0}})
    storage = T.resolve_storage(f"journal:{tmp_path / 'j.log'}", tmp_path)
    r = T.run_study(storage=storage, study_name="p", objective="HOTA", seed=0, space=space, base=SocialTrackConfig(),
                    evaluate=_evaluate_top_level, n_trials=4, workers=2, progress=False)
    assert sorted(t["state"] for t in r.trials) == ["COMPLETE"] * 4
    assert r.base is not None and r.base["number"] == 0


def _evaluate_tradeoff(cfg):
    # dataset a gains x over the unpatched host, dataset b loses it: the mean is flat, the worst change peaks at x=3
    if cfg is None:
        return {"a": {"HOTA": 50.0, "IDSW": 100.0}, "b": {"HOTA": 50.0, "IDSW": 100.0}}
    x = cfg.gmcs_noise_scale
    return {"a": {"HOTA": 50.0 + x, "IDSW": 100.0 - x}, "b": {"HOTA": 56.0 - x, "IDSW": 94.0 + x}}


def test_worst_aggregate_scores_the_least_favourable_dataset_against_the_unpatched_host(tmp_path):
    space = _space({"gmcs_noise_scale": {"type": "float", "low": 0.5, "high": 6.0}})
    storage = T.resolve_storage(None, tmp_path)
    r = T.run_study(storage=storage, study_name="w", objective="HOTA", seed=0, space=space, base=SocialTrackConfig(),
                    evaluate=_evaluate_tradeoff, n_trials=6, progress=False, aggregate="worst")
    assert r.aggregate == "worst" and r.value_label == "worst dHOTA"
    for t in r.trials:
        x = t["config"]["gmcs_noise_scale"]
        assert t["value"] == pytest.approx(min(x, 6.0 - x))  # the mean (53) would be the same for every trial
    assert r.best["value"] == max(t["value"] for t in r.trials)
    paths = T.write_outputs(r, tmp_path / "out", header={"dataset": "a+b"})
    assert "# aggregate: worst" in paths["best"].read_text()
    assert "worst dHOTA" in paths["md"].read_text()
    with pytest.raises(ValueError, match="aggregates its datasets by worst"):
        T.run_study(storage=storage, study_name="w", objective="HOTA", seed=0, space=space,
                    base=SocialTrackConfig(), evaluate=_evaluate_tradeoff, n_trials=1, progress=False)


def test_worst_aggregate_of_idsw_is_the_largest_increase_and_needs_a_baseline():
    metrics = {"a": {"IDSW": 90.0}, "b": {"IDSW": 104.0}}
    base = {"a": {"IDSW": 100.0}, "b": {"IDSW": 100.0}}
    assert T.objective_value(metrics, "IDSW", "worst", base) == pytest.approx(4.0)
    assert T.objective_value(metrics, "IDSW", "mean") == pytest.approx(97.0)
    with pytest.raises(ValueError, match=r"unpatched host's IDSW on \['b'\]"):
        T.objective_value(metrics, "IDSW", "worst", {"a": {"IDSW": 100.0}})
    with pytest.raises(ValueError, match="aggregate must be one of"):
        T.objective_value(metrics, "IDSW", "median", base)


# ---- resuming: new configurations, the same study definition, storage faults (issue 31 items 6, 7, 11) ----------
def _gmcs_study(tmp_path, **over):
    kw = dict(storage=T.resolve_storage(None, tmp_path), study_name="s", objective="HOTA", seed=0,
              space=_space({"gmcs_noise_scale": {"type": "float", "low": 0.5, "high": 6.0}}), base=SocialTrackConfig(),
              evaluate=_evaluate, n_trials=2, progress=False)
    kw.update(over)
    return kw


def _sampled(result):
    return [t["params"]["gmcs_noise_scale"] for t in result.trials if t["role"] != "base" and t["params"]]


def test_a_resumed_study_samples_new_configurations(tmp_path):
    kw = _gmcs_study(tmp_path, n_trials=3)
    T.run_study(**kw)
    r = T.run_study(**kw)
    assert len(r.trials) == 6
    assert len(set(_sampled(r))) == len(_sampled(r)) == 5, _sampled(r)


def test_a_fresh_study_is_reproducible_from_its_seed(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a = T.run_study(**_gmcs_study(tmp_path / "a", n_trials=3))
    b = T.run_study(**_gmcs_study(tmp_path / "b", n_trials=3))
    assert _sampled(a) == _sampled(b)


def test_two_processes_resuming_one_study_sample_different_configurations(tmp_path):
    kw = _gmcs_study(tmp_path)
    T.run_study(**kw)
    other = []

    def evaluate(cfg):  # while this trial runs, a second process resumes the study and adds a trial
        if cfg is not None and not other:
            other.append(T.run_study(**{**kw, "n_trials": 1}))
        return _evaluate(cfg)

    r = T.run_study(**{**kw, "n_trials": 1, "evaluate": evaluate})
    assert len(r.trials) == 4 and [t["state"] for t in r.trials] == ["COMPLETE"] * 4
    assert len(set(_sampled(r))) == 3, _sampled(r)


def test_resuming_with_other_data_space_or_base_is_refused_naming_what_differs(tmp_path):
    kw = _gmcs_study(tmp_path, n_trials=1, definition={"datasets": ["a", "b"], "frames": 60, "sequences": None})
    T.run_study(**kw)
    with pytest.raises(ValueError, match=r"frames: 60 in the study, 30 now"):
        T.run_study(**{**kw, "definition": {"datasets": ["a", "b"], "frames": 30, "sequences": None}})
    with pytest.raises(ValueError, match="search space"):
        T.run_study(**{**kw, "space": _space({"gmcs_noise_scale": {"type": "float", "low": 0.5, "high": 5.0}})})
    with pytest.raises(ValueError, match="base config.*gmcs_noise_scale"):
        T.run_study(**{**kw, "base": SocialTrackConfig(gmcs_noise_scale=2.5)})
    assert len(T.run_study(**kw).trials) == 2  # the same definition resumes


@pytest.mark.parametrize("kind", ["not-a-database", "corrupt-database", "garbage-journal"])
def test_bad_storage_is_a_one_line_error(tmp_path, kind):
    import os

    if kind == "garbage-journal":
        (tmp_path / "j.log").write_text('{"op_code": 0, garbage\nnot json either\n')
        storage = T.resolve_storage(f"journal:{tmp_path / 'j.log'}", tmp_path)
    else:
        path = tmp_path / ("notes.txt" if kind == "not-a-database" else "study.db")
        path.write_bytes(b"hello, not a database\n" * 40 if kind == "not-a-database" else os.urandom(4096))
        storage = f"sqlite:///{path}"
    with pytest.raises(ValueError) as info:
        T.run_study(**_gmcs_study(tmp_path, storage=storage, n_trials=1))
    msg = str(info.value)
    assert msg.startswith("storage ") and "cannot be opened" in msg and "\n" not in msg, msg


def test_two_processes_creating_one_study_at_once(tmp_path, monkeypatch):
    import sqlalchemy.exc
    from optuna.storages import RDBStorage

    real = RDBStorage.__init__
    calls = []

    def racing(self, url, *args, **kwargs):  # another process creates the schema while this one does
        calls.append(url)
        real(self, url, *args, **kwargs)
        if len(calls) == 1:
            raise sqlalchemy.exc.IntegrityError("CREATE TABLE studies", {}, Exception("UNIQUE constraint failed"))

    monkeypatch.setattr(RDBStorage, "__init__", racing)
    r = T.run_study(**_gmcs_study(tmp_path, n_trials=1))
    assert len(calls) >= 2 and r.base is not None and [t["state"] for t in r.trials] == ["COMPLETE"]


def test_ctrl_c_during_the_base_trial_runs_it_once_on_resume(tmp_path):
    def interrupted(cfg):
        if cfg is not None:
            raise KeyboardInterrupt
        return _evaluate(cfg)

    kw = _gmcs_study(tmp_path)
    r1 = T.run_study(**{**kw, "evaluate": interrupted})
    assert r1.interrupted and r1.base is None and [t["state"] for t in r1.trials] == ["FAIL"]
    r2 = T.run_study(**kw)
    r3 = T.run_study(**kw)
    for r in (r2, r3):
        bases = [t for t in r.trials if t["role"] == "base" and t["state"] == "COMPLETE"]
        assert len(bases) == 1 and r.base is not None
    assert [t["state"] for t in r3.trials] == ["FAIL"] + ["COMPLETE"] * 4


def test_a_trial_left_running_by_a_dead_process_is_failed_and_run_again(tmp_path):
    import socket
    import subprocess
    import sys

    kw = _gmcs_study(tmp_path, n_trials=1)
    T.run_study(**kw)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    study = optuna.load_study(study_name="s", storage=T.optuna_storage(kw["storage"]))
    study.enqueue_trial({"gmcs_noise_scale": 4.25})
    trial = study.ask()
    trial.suggest_float("gmcs_noise_scale", 0.5, 6.0)
    trial.set_user_attr("process", {"host": socket.gethostname(), "pid": dead.pid})
    r = T.run_study(**kw)
    assert [t["state"] for t in r.trials] == ["COMPLETE", "FAIL", "COMPLETE"]
    assert r.trials[2]["params"] == {"gmcs_noise_scale": 4.25}  # its configuration, run again


def test_a_study_on_a_preset_runs_each_trial_as_the_host_resolves_the_preset(tmp_path):
    """``RunnerEvaluator(base_preset="plus")``: a trial is the preset as the host's adapter resolves it, then the
    fields the trial samples. On roboflow trackers' ByteTrackTracker (``PRESET_TABLE``: the host's own tracking)
    trial 0 scores exactly the unpatched host; on ultralytics BYTETracker a trial equals the literal config "plus"
    resolves to there with the sampled field changed; an unwired option is refused by name."""
    pytest.importorskip("trackers")
    pytest.importorskip("ultralytics")
    from socialtrack_plugins.adapters import ultralytics as ua
    from socialtrack_plugins.adapters._common import for_host
    from socialtrack_plugins.evaluation.datasets import load_mot17
    from socialtrack_plugins.evaluation.protocols import PROTOCOLS
    from socialtrack_plugins.evaluation.tune import RunnerEvaluator, TuneDataset

    ds = TuneDataset("mot17", load_mot17(None, ["MOT17-09-FRCNN"]), PROTOCOLS["bytetrack"], {"stmp_weights": "uavdt"})
    plus = SocialTrackConfig.preset("plus")
    on_trackers = RunnerEvaluator("trackers", [ds], tmp_path / "t", base_preset="plus")
    assert on_trackers(plus) == on_trackers(None)
    with pytest.raises(ValueError, match="mahalanobis_weight"):
        on_trackers(plus.replace(mahalanobis_weight=0.1))
    resolved = for_host(plus, ua.PRESET_TABLE, "ultralytics.BYTETracker", False)
    assert resolved != plus and resolved.mahalanobis_weight == 0.0
    on_ultralytics = RunnerEvaluator("ultralytics", [ds], tmp_path / "u", base_preset="plus")
    literal = RunnerEvaluator("ultralytics", [ds], tmp_path / "l")
    trial = plus.replace(mahalanobis_weight=0.1)
    assert on_ultralytics(trial) == literal(resolved.replace(mahalanobis_weight=0.1))
    assert on_ultralytics(plus) == literal(resolved) != literal(plus.replace(confidence_weight=0.0,
                                                                          output_detection_box=False,
                                                                          height_modulated_iou=False))


def _grid_study(tmp_path, **over):
    """A space of four configurations (a switch and a two-valued integer), so that the sampler runs out of them."""
    space = _space({"gmcs": {"type": "bool"}, "lowq_max_missed": {"type": "int", "low": 0, "high": 1}})
    return _gmcs_study(tmp_path, space=space, **over)


def test_a_configuration_is_evaluated_once_and_an_exhausted_space_stops_the_study(tmp_path, capsys):
    calls = []

    def evaluate(cfg):
        if cfg is not None:
            calls.append((cfg.gmcs, cfg.lowq_max_missed))
        return _evaluate(cfg)

    r = T.run_study(**_grid_study(tmp_path, n_trials=8, evaluate=evaluate))
    assert sorted(calls) == [(False, 0), (False, 1), (True, 0), (True, 1)]  # the base config (True, 0) among them
    complete = [t for t in r.trials if t["state"] == "COMPLETE"]
    repeats = [t for t in r.trials if t["repeats"] is not None]
    assert len(complete) == 4 and r.trials[-T.MAX_REPEATS:] == repeats[-T.MAX_REPEATS:]  # then it stopped
    by_number = {t["number"]: t for t in r.trials}
    for t in repeats:  # each names a finished trial with the same configuration, and was not evaluated
        assert t["state"] == "FAIL" and t["metrics"] is None
        assert by_number[t["repeats"]]["state"] == "COMPLETE" and by_number[t["repeats"]]["config"] == t["config"]
    assert "search space looks exhausted" in capsys.readouterr().out
    md = T._markdown(r, {})
    assert f"| {repeats[0]['number']} | skipped: repeats {repeats[0]['repeats']} |" in md
    assert f"{len(repeats)} skipped as repeats" in md


def test_a_running_trial_of_another_process_counts_as_a_repeat(tmp_path):
    kw = _gmcs_study(tmp_path, n_trials=1)
    T.run_study(**kw)
    study = optuna.load_study(study_name="s", storage=T.optuna_storage(kw["storage"]))
    running = study.ask()
    running.set_user_attr("config", SocialTrackConfig(gmcs_noise_scale=4.0).to_dict())
    mine = study.ask()
    mine.set_user_attr("config", SocialTrackConfig(gmcs_noise_scale=4.0).to_dict())
    other = study.ask()
    other.set_user_attr("config", SocialTrackConfig(gmcs_noise_scale=4.5).to_dict())
    assert T.repeated_trial(study, mine) == running.number
    assert T.repeated_trial(study, running) == mine.number  # of two at once, each sees the other
    assert T.repeated_trial(study, other) is None


def test_a_trial_whose_heartbeat_stopped_is_failed_and_run_again_from_any_machine(tmp_path):
    kw = _gmcs_study(tmp_path, n_trials=1, heartbeat_s=1)
    T.run_study(**kw)
    storage = optuna.storages.get_storage(T.optuna_storage(kw["storage"], heartbeat_s=1))
    study = optuna.load_study(study_name="s", storage=storage)
    study.enqueue_trial({"gmcs_noise_scale": 4.25})
    with pytest.warns(UserWarning, match="Heartbeat"):  # Optuna's note that a trial asked by hand records none
        trial = study.ask()
    trial.suggest_float("gmcs_noise_scale", 0.5, 6.0)
    # a process of another machine, which this one cannot look up: only the heartbeat tells
    trial.set_user_attr("process", {"host": "another-machine", "pid": os.getpid()})
    storage.record_heartbeat(trial._trial_id)

    time.sleep(3.5)  # older than the grace period, 2 * heartbeat_s (SQLite's clock counts whole seconds)
    r = T.run_study(**kw)
    assert [t["state"] for t in r.trials] == ["COMPLETE", "FAIL", "COMPLETE"]
    assert r.trials[2]["params"] == {"gmcs_noise_scale": 4.25} and r.trials[2]["retry_of"] == 1
    md = T._markdown(r, {})
    assert "| 1 | FAIL, run again as 2 |" in md and "COMPLETE (re-run of 1)" in md


@pytest.mark.parametrize("where", ["another host", "this host name, another boot"])
def test_without_a_heartbeat_a_trial_of_another_machine_is_left_running(tmp_path, where):
    import socket
    import subprocess
    import sys

    kw = _gmcs_study(tmp_path, n_trials=1, heartbeat_s=None)
    T.run_study(**kw)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()  # a process id that runs nothing here, which a process of that machine may still have
    study = optuna.load_study(study_name="s", storage=T.optuna_storage(kw["storage"]))
    trial = study.ask()
    trial.suggest_float("gmcs_noise_scale", 0.5, 6.0)
    tag = ({"host": "another-machine", "pid": dead.pid} if where == "another host"
           else {"host": socket.gethostname(), "boot": "another-boot", "pid": dead.pid})
    trial.set_user_attr("process", tag)
    r = T.run_study(**kw)
    assert [t["state"] for t in r.trials] == ["COMPLETE", "RUNNING", "COMPLETE"]


def test_the_data_fingerprint_follows_the_data_not_its_folder(tmp_path):
    import numpy as np

    from socialtrack_plugins.evaluation.datasets import SequenceData
    from socialtrack_plugins.evaluation.tune_command import data_fingerprint

    def seq(folder, score=0.9):
        (folder / "S" / "gt").mkdir(parents=True)
        (folder / "S" / "gt" / "gt.txt").write_text("1,1,10,10,5,5,1,1,1\n")
        dets = np.array([[1, 0, 10, 10, 5, 5, score]], dtype=float)
        return SequenceData("S", 1, 30.0, 640, 480, dets, folder)

    a, b = data_fingerprint([seq(tmp_path / "a")]), data_fingerprint([seq(tmp_path / "b")])
    assert a == b
    assert data_fingerprint([seq(tmp_path / "c", score=0.8)]) != a
    (tmp_path / "b" / "S" / "gt" / "gt.txt").write_text("1,1,10,10,5,6,1,1,1\n")
    assert data_fingerprint([SequenceData("S", 1, 30.0, 640, 480, np.array([[1, 0, 10, 10, 5, 5, 0.9]]),
                                          tmp_path / "b")]) != a


def test_a_server_that_does_not_answer_is_a_one_line_error_without_the_password(tmp_path):
    pytest.importorskip("psycopg")
    url = f"postgresql+psycopg://tuner:secret@/study?host={tmp_path / 'no-server'}&port=5432"
    with pytest.raises(ValueError) as info:
        T.run_study(**_gmcs_study(tmp_path, storage=url, n_trials=1))
    msg = str(info.value)
    assert "\n" not in msg and "tuner:***@" in msg and "secret" not in msg and "server runs" in msg, msg
