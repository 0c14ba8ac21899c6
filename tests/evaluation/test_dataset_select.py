"""dataset_select.load_dataset: the one reader of datasets for ``socialtrack ablation`` and ``socialtrack tune``,
on the bundled data."""
from __future__ import annotations

import argparse

import pytest

from socialtrack_plugins.cmdline import UsageError
from socialtrack_plugins.data.bundled import uavdt_root
from socialtrack_plugins.evaluation.dataset_select import DataOptions, default_split, load_dataset


def test_uavdt_split_follows_the_split_and_sets_its_protocol_and_weights(tmp_path):
    train = (uavdt_root() / "train.txt").read_text().split()
    test = (uavdt_root() / "test.txt").read_text().split()
    ds = load_dataset("uavdt", "train-half", ["bytetrack"], DataOptions(sequences=train[:1], frames=20), tmp_path)
    assert [s.name for s in ds.sequences] == train[:1] and ds.sequences[0].length == 20
    assert ds.config_overrides == {"stmp_weights": "uavdt"} and ds.simulated is True
    assert ds.meta["uavdt_split"] == "train"
    with pytest.raises(ValueError, match="unknown UAVDT sequence"):  # a test sequence is not in the train split
        load_dataset("uavdt", "train-half", ["bytetrack"], DataOptions(sequences=test[:1]), tmp_path)


def test_dancetrack_has_training_data_only_and_no_camera_motion(tmp_path):
    assert default_split("dancetrack") == "train-half" and default_split("mot17") == "val-half"
    with pytest.raises(UsageError, match="only training data"):
        load_dataset("dancetrack", "val-half", ["botsort"], DataOptions(), tmp_path)
    ds = load_dataset("dancetrack", "train-half", ["botsort"], DataOptions(frames=10), tmp_path)
    assert ds.protocols["botsort"].camera_motion is False and ds.simulated is True


@pytest.mark.parametrize("name, split, needle", [
    ("uavdt", "train-half", "mot17 or mot"),
    ("mot17", "val-half", "for choosing settings"),
])
def test_degraded_detections_only_on_real_training_detections(tmp_path, name, split, needle):
    with pytest.raises(UsageError, match=needle):
        load_dataset(name, split, ["bytetrack"], DataOptions(degrade_dets=True), tmp_path)


@pytest.mark.parametrize("name, split, tracker, needle", [
    ("kitti", "val-half", "bytetrack", "unknown dataset"),
    ("mot17", "test", "bytetrack", "unknown split"),
    ("mot17", "val-half", "sort", "unknown tracker"),
    ("mot", "val-half", "bytetrack", "needs --data"),
])
def test_bad_names_are_refused(tmp_path, name, split, tracker, needle):
    with pytest.raises(UsageError, match=needle):
        load_dataset(name, split, [tracker], DataOptions(), tmp_path)


def test_ablation_stem_names_the_training_splits():
    from socialtrack_plugins.evaluation.commands import _ablation_stem

    def stem(dataset, split, host="boxmot"):
        return _ablation_stem(argparse.Namespace(name=None, host=host, dataset=dataset, split=split))

    assert stem("mot17", "val-half") == "mot17_ablation"
    assert stem("mot17", "train-half", "ultralytics") == "mot17_ablation_trainhalf_ultralytics"
    assert stem("uavdt", "val-half") == "uavdt_ablation" and stem("uavdt", "train-half") == "uavdt_ablation_train"
    assert stem("dancetrack", "train-half") == "dancetrack_ablation"
