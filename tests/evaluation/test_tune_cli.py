"""``socialtrack tune`` end to end on bundled real data (a few frames of one MOT17 train-half sequence)."""
from __future__ import annotations

import pytest

pytest.importorskip("optuna")
pytest.importorskip("boxmot")
pytest.importorskip("trackeval")

from socialtrack_plugins.cli import main
from socialtrack_plugins.config import SocialTrackConfig

QUICK = ["tune", "--dataset", "mot17", "--sequences", "MOT17-09-FRCNN", "--frames", "30", "--no-progress"]


def test_two_trials_then_two_more_on_the_same_storage(tmp_path):
    out = tmp_path / "study"
    assert main([*QUICK, "--trials", "2", "--out", str(out)]) == 0
    cfg = SocialTrackConfig.from_yaml(out / "best.yaml")
    assert isinstance(cfg, SocialTrackConfig)
    text = (out / "best.yaml").read_text()
    assert "# split: train-half" in text and "# note: tuned on training data only" in text
    assert main([*QUICK, "--trials", "2", "--out", str(out)]) == 0
    import optuna

    study = optuna.load_study(study_name="mot17-train-half-bytetrack-boxmot", storage=f"sqlite:///{out / 'study.db'}")
    assert len(study.trials) == 4
    assert "| 3 | COMPLETE |" in (out / "tune.md").read_text()
    # the best config runs through the ablation
    res = tmp_path / "abl"
    assert main(["ablation", "--config", str(out / "best.yaml"), "--sequences", "MOT17-09-FRCNN", "--frames", "20",
                 "--trackers", "bytetrack", "--rows", "baseline,full", "--workers", "1", "--no-progress",
                 "--no-idsw-analysis", "--out", str(res)]) == 0


def _user_error(capsys, argv, needle):
    """The command refuses ``argv`` as a user error: exit status 2, one line naming ``needle``."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("socialtrack: error: ") and needle in err and "\n" not in err, err


def test_invalid_space_fails_before_any_trial_naming_the_field(tmp_path, capsys):
    space = tmp_path / "space.yaml"
    space.write_text("params:\n  gmcs_noise_scal: {type: float, low: 1, high: 2}\n")
    _user_error(capsys, [*QUICK, "--trials", "1", "--out", str(tmp_path / "o"), "--space", str(space)],
                "gmcs_noise_scal")
    assert not (tmp_path / "o" / "study.db").exists()


def test_val_half_needs_allow_val(tmp_path, capsys):
    _user_error(capsys, [*QUICK, "--split", "val-half", "--trials", "1", "--out", str(tmp_path / "o")], "--allow-val")


def test_existing_out_folder_is_not_written_without_exist_ok(tmp_path, capsys):
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "other.txt").write_text("keep me")
    _user_error(capsys, [*QUICK, "--trials", "1", "--out", str(tmp_path / "o")], "--exist-ok")
    assert (tmp_path / "o" / "other.txt").read_text() == "keep me"


TINY = ["tune", "--dataset", "mot17", "--sequences", "MOT17-09-FRCNN", "--frames", "15", "--no-progress"]


def test_out_folder_with_explicit_storage_and_study_resumes_it(tmp_path, capsys):
    import optuna

    out, url = tmp_path / "t", f"sqlite:///{tmp_path / 't.db'}"
    argv = [*TINY, "--trials", "1", "--storage", url, "--study", "bar", "--out", str(out)]
    assert main(argv) == 0
    assert main(argv) == 0  # the same --out, storage and study: resumed
    assert len(optuna.load_study(study_name="bar", storage=url).trials) == 2
    # a study that the storage does not hold is not resumed: the message says so
    _user_error(capsys, [*TINY, "--trials", "1", "--storage", url, "--study", "baz", "--out", str(out)],
                f"holds files and storage {url} holds no study 'baz' to resume (it holds 'bar')")


def test_resuming_on_other_frames_or_space_is_refused_naming_what_differs(tmp_path, capsys):
    out = tmp_path / "o"
    assert main([*TINY, "--trials", "1", "--out", str(out)]) == 0
    other = [a if a != "15" else "12" for a in TINY]
    _user_error(capsys, [*other, "--trials", "1", "--out", str(out)], "frames: 15 in the study, 12 now")
    space = tmp_path / "space.yaml"
    space.write_text("params:\n  gmcs_noise_scale: {type: float, low: 1, high: 2}\n")
    _user_error(capsys, [*TINY, "--trials", "1", "--out", str(out), "--space", str(space)], "search space")


def test_corrupt_study_database_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "study.db").write_bytes(b"\x13not sqlite\x00" * 300)
    _user_error(capsys, [*TINY, "--trials", "1", "--out", str(tmp_path / "o")], "cannot be opened")


def test_report_of_a_study_that_the_storage_does_not_hold_is_a_user_error(tmp_path, capsys):
    out = tmp_path / "study"
    assert main([*QUICK, "--trials", "1", "--out", str(out)]) == 0
    capsys.readouterr()
    db = f"sqlite:///{out / 'study.db'}"
    _user_error(capsys, ["tune", "--report", "--storage", db, "--study", "other", "--out", str(tmp_path / "r")],
                "holds no study 'other' (it holds 'mot17-train-half-bytetrack-boxmot')")
    assert not (tmp_path / "r").exists()
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "mine.txt").write_text("keep\n")
    _user_error(capsys, ["tune", "--report", "--storage", db, "--out", str(tmp_path / "notes")], "is no tune folder")
    assert main(["tune", "--report", "--out", str(out)]) == 0  # the study's own folder: its study.db, the default
    assert "| 0 | COMPLETE |" in (out / "tune.md").read_text()
