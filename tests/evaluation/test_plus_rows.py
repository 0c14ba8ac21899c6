"""Ablation rows of SocialTrack+ (``plus`` and ``plus`` with each part removed) next to the paper's rows."""
from __future__ import annotations

import pytest

from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.evaluation import ablation as A


def test_default_rows_are_the_paper_rows_and_plus_rows_are_selectable():
    assert [r.key for r in A.select_rows(None)] == [*A.ROW_KEYS, "plus"]  # the main job: the paper's rows and plus
    assert "plus" not in A.ROW_KEYS
    rows = A.select_rows(["plus_no_vackf", "baseline", "plus"])
    assert [r.key for r in rows] == ["baseline", "plus", "plus_no_vackf"]
    with pytest.raises(ValueError, match="plus_nope"):
        A.select_rows(["plus_nope"])


def test_paper_rows_keep_their_config_and_record():
    base = SocialTrackConfig(gmcs_noise_scale=4.0)
    for row in A.ROWS:
        assert A.row_config(row, base, plus="plus") == base.replace(vackf=row.vackf, gmcs=row.gmcs, stmp=row.stmp)
        assert set(row.to_dict()) == {"key", "label", "vackf", "gmcs", "stmp", "patched"}


def test_plus_rows_use_the_preset_with_each_part_removed(tmp_path):
    plus = SocialTrackConfig.preset("plus")
    base = SocialTrackConfig(stmp_weights="uavdt", gmcs_noise_scale=4.0)  # --config does not reach plus rows
    cfg = {r.key: A.row_config(r, base) for r in A.PLUS_ROWS}
    # the preset itself (the runner resolves it for its host), then the row's changes
    assert all(c.config == SocialTrackConfig.preset(r.preset) for r, c in zip(A.PLUS_ROWS, cfg.values()) if r.patched)
    assert cfg["plus"].changes == {"stmp_weights": "uavdt"}
    assert cfg["plus_no_vackf"].changes == {"vackf": False, "stmp_weights": "uavdt"}
    assert cfg["plus_no_decay"].changes["lost_velocity_decay"] == 1.0 > plus.lost_velocity_decay
    assert cfg["plus_no_shift"].changes["frame_shift"] is False and plus.frame_shift
    assert cfg["plus_no_mahalanobis"].changes["mahalanobis_weight"] == 0.0 < plus.mahalanobis_weight
    assert cfg["plus_no_velocity_noise"].changes["std_weight_velocity"] == 1 / 160 > plus.std_weight_velocity
    assert cfg["plus_no_reupdate"].changes["reupdate"] is False and plus.reupdate
    for key, name in (("plus_no_confidence", "confidence_weight"), ("plus_no_detection_box", "output_detection_box"),
                      ("plus_no_hmiou", "height_modulated_iou")):
        assert not cfg[key].changes[name] and getattr(plus, name), key
    for r in A.PLUS_ROWS:  # every change is a real field the preset sets otherwise
        for name, value in (cfg[r.key].changes.items() if r.patched else ()):
            assert name == "stmp_weights" or getattr(plus, name) != value, (r.key, name)
    path = tmp_path / "best.yaml"
    plus.replace(stmp_noise_scale=5.0).to_yaml(path)
    row = A.select_rows(["plus_no_vackf"])[0]
    assert A.row_config(row, base, plus=str(path)) == (plus.replace(stmp_noise_scale=5.0),
                                                       {"vackf": False, "stmp_weights": "uavdt"})


def test_camera_rows_give_bytetrack_the_sequence_warps_where_the_adapter_wires_them():
    """``baseline_cmc`` / ``plus_cmc``: the sequence's GMC warps as ByteTrack's ``camera_motion`` source on boxmot
    and trackers (patched or not) and on patched ultralytics rows; refused elsewhere and without warps, before any
    frame."""
    import dataclasses

    pytest.importorskip("boxmot")
    from socialtrack_plugins.adapters import boxmot as ad
    from socialtrack_plugins.evaluation.datasets import load_mot17
    from socialtrack_plugins.evaluation.hosts import TrackerRunner
    from socialtrack_plugins.evaluation.protocols import PROTOCOLS

    rows = {r.key: r for r in A.select_rows(["baseline_cmc", "plus_cmc"])}
    assert rows["baseline_cmc"].to_dict()["camera_motion"] is True and not rows["baseline_cmc"].patched
    assert A.row_config(rows["plus_cmc"], None) == (SocialTrackConfig.preset("plus"), {})
    assert "camera_motion" not in A.select_rows(["plus"])[0].to_dict()  # older records keep their keys
    (seq,) = load_mot17(None, ["MOT17-05-FRCNN"])
    proto = PROTOCOLS["bytetrack"]
    base = TrackerRunner("boxmot", proto, seq, rows["baseline_cmc"])
    plus = TrackerRunner("boxmot", proto, seq, rows["plus_cmc"], config=A.row_config(rows["plus_cmc"], None))
    assert not ad.is_patched(base.tracker) and ad.has_camera_motion(base.tracker) and base.cmc is not None
    assert ad.is_patched(plus.tracker) and plus.tracker.socialtrack.mode == "linear"  # PRESET_TABLE: host motion
    assert plus.effective_config() == ad.effective_config(plus.tracker, "plus", camera_motion=seq.warps).to_dict()
    for host, row in (("official", "plus_cmc"), ("ultralytics", "baseline_cmc")):
        with pytest.raises(ValueError, match="wired on boxmot"):
            TrackerRunner(host, proto, seq, rows[row], config=A.row_config(rows[row], None) if rows[row].patched
                          else None)
    with pytest.raises(ValueError, match="row 'plus_cmc' needs camera-motion warps"):
        TrackerRunner("boxmot", proto, dataclasses.replace(seq, warps=None), rows["plus_cmc"])
