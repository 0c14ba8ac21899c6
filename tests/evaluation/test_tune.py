"""socialtrack tune: search-space validation and the study loop (resume, outputs), on a cheap analytic objective.

The end-to-end run on real bundled data (runner + TrackEval) is in test_tune_cli.py.
"""
from __future__ import annotations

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
        ({"ordering": {"type": "categorical", "choices": ["before_second", "sideways"]}}, None, "ordering='sideways'"),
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
