from __future__ import annotations

import dataclasses

import pytest

from socialtrack_plugins.config import SocialTrackConfig

#: options removed from the product (docs/findings.md) -> the value that kept each off; a committed results YAML
#: written before a removal holds them: each must be off there (its other fields then acted on nothing)
REMOVED_OFF = {"group_comp": False, "observation_recovery": False, "depth_levels_second": 1,
               "depth_thresh_second": 0.0, "frame_shift_model": "translation", "frame_shift_velocity": 0.0,
               "frame_shift_velocity_noise": 1.0, "std_weight_velocity_init": 0.0,
               "velocity_noise_adapt": 1.0, "velocity_noise_adapt_with_cmc": 0.0,
               "measurement_noise_scale_with_cmc": 0.0, "std_weight_velocity_with_cmc_hosts": "",
               "lost_buffer_scale": 1.0, "pseudo_gate": 0.0,
               "direction_weight": 0.0, "confidence_predict": "linear", "confidence_with_cmc": True,
               "gmcs_anchor": "prediction", "gmcs_velocity": "kalman", "pseudo_update_covariance": "keep",
               "vackf_heading": "mean", "vackf_acc_moments": "cubature", "ordering": "before_second"}
#: the removed options' other fields (inert while the option is off): option -> field-name prefix
REMOVED_PREFIXES = {"group_comp": "group_comp_", "observation_recovery": "observation_recovery_",
                    "depth_levels_second": "depth_", "frame_shift_model": "frame_shift_similarity_",
                    "frame_shift_velocity": "frame_shift_velocity_",
                    "direction_weight": "direction_"}


def _committed(path) -> SocialTrackConfig:
    """A committed results YAML as a config of the current fields, after checking that every removed option it
    holds was off there."""
    import yaml

    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    known = {f.name for f in dataclasses.fields(SocialTrackConfig)}
    for key in sorted(set(data) - known):
        if key in REMOVED_OFF:
            assert data[key] == REMOVED_OFF[key], (path, key, data[key])
        else:
            assert any(key.startswith(p) for p in REMOVED_PREFIXES.values()), (path, key)
        del data[key]
    return SocialTrackConfig.from_dict(data)


def test_defaults_are_the_paper_and_host_constants():
    c = SocialTrackConfig()
    assert (c.accel_threshold, c.accel_decay_rate) == (0.1, 0.1)  # Eq. 3
    assert (c.std_weight_position, c.std_weight_velocity) == (1 / 20, 1 / 160)  # host Kalman filters


def test_yaml_round_trip(tmp_path):
    c = SocialTrackConfig().replace(gmcs=False, gmcs_similarity_threshold=0.75, lowq_max_missed=5)
    path = tmp_path / "st.yaml"
    c.to_yaml(path)
    assert SocialTrackConfig.from_yaml(path) == c


def test_yaml_under_socialtrack_section(tmp_path):
    path = tmp_path / "tracker.yaml"
    path.write_text("tracker_type: bytetrack\nsocialtrack:\n  stmp: false\n  gmcs_noise_scale: 4.0\n")
    c = SocialTrackConfig.from_yaml(path)
    assert c.stmp is False and c.gmcs_noise_scale == 4.0


def test_unknown_key_is_named():
    with pytest.raises(ValueError, match="gmcs_treshold"):
        SocialTrackConfig.from_dict({"gmcs_treshold": 1.0})


@pytest.mark.parametrize(
    "change, word",
    [({"lowq_max_missed": -1}, "lowq_max_missed"), ({"stmp_noise_scale": 0.0}, "stmp_noise_scale"),
     ({"accel_threshold": -1.0}, "accel_threshold"), ({"std_weight_position": float("nan")}, "std_weight_position")],
)
def test_invalid_values_raise_naming_the_field(change, word):
    with pytest.raises(ValueError, match=word):
        SocialTrackConfig().replace(**change)


def test_frozen_and_hashable():
    c = SocialTrackConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.gmcs = False  # type: ignore[misc]
    assert hash(c) == hash(SocialTrackConfig())


def test_coerce_accepts_every_config_form(tmp_path):
    c = SocialTrackConfig().replace(stmp=False)
    path = tmp_path / "c.yaml"
    c.to_yaml(path)
    assert SocialTrackConfig.coerce(None) == SocialTrackConfig()
    assert SocialTrackConfig.coerce(c) is c
    assert SocialTrackConfig.coerce({"stmp": False}) == c
    assert SocialTrackConfig.coerce(path) == c and SocialTrackConfig.coerce(str(path)) == c
    with pytest.raises(TypeError, match="got int"):
        SocialTrackConfig.coerce(3)


def test_presets_and_preset_names_as_config(tmp_path):
    from socialtrack_plugins.config import PRESETS

    assert SocialTrackConfig.preset("paper") == SocialTrackConfig()  # the defaults reproduce Tables 3/4
    assert "paper" in PRESETS
    with pytest.raises(ValueError, match="unknown SocialTrackConfig preset 'nope'.*paper"):
        SocialTrackConfig.preset("nope")
    assert SocialTrackConfig.coerce("paper") == SocialTrackConfig()
    with pytest.raises(ValueError, match="neither a preset name .* nor an existing YAML file"):
        SocialTrackConfig.coerce("papr")
    path = tmp_path / "c.yaml"
    SocialTrackConfig(stmp=False).to_yaml(path)
    assert SocialTrackConfig.coerce(str(path)).stmp is False


def test_every_value_is_validated_in_the_config():
    for bad in ({"std_weight_position": float("inf")}, {"accel_threshold": float("nan")}, {"vackf": 1},
                {"gmcs_noise_scale": True}, {"stmp_weights": ""}, {"host_own_on": 3}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            SocialTrackConfig(**bad)


def test_plus_preset_is_the_committed_choice_of_the_frame_shift_screens():
    """PRESETS["plus"] equals the configuration benchmarks/frame_shift_screen.py's choice rule wrote last (the fifth
    step's screen on boxmot ByteTrack) with the two fields its BoT-SORT screen and the wiring decide; the fourth
    step's choice (trackers' ByteTrackTracker) but for the fifth step's fields; the third step's but for the fourth
    step's one field (provenance in config.PRESETS and benchmarks/results/tune_plus3/, tune_plus4/, tune_plus5/)."""
    from pathlib import Path

    results = Path(__file__).resolve().parents[1] / "benchmarks" / "results"
    plus = SocialTrackConfig.preset("plus")
    # the eighth step: its screen chose 1/640 (benchmarks/results/tune_plus8/screen_cmc.md) on the preset its runs
    # started from; the preset keeps the hosts' 1/160 there (labelled in config.PRESETS: the val half read a loss)
    assert "**1/640**" in (results / "tune_plus8" / "screen_cmc.md").read_text()
    # the ninth step: the step8 screen's row (its choice, tune_plus8/screen.md) on the hosts its checks kept, and
    # the hosts' own weight on camera-motion hosts
    assert "**velocity noise 1/640**" in (results / "tune_plus8" / "screen.md").read_text()
    step8 = dict(std_weight_velocity=1 / 640, std_weight_velocity_hosts="boxmot,official",
                 std_weight_velocity_with_cmc=1 / 160)
    # the tenth step: the step10 screen's row (its choice, tune_plus10/screen_bytetrack.md) on the adapter that
    # wires it, off with camera motion (its BoT-SORT screen, tune_plus10/screen.md, found no gain)
    assert "**+ re-update**" in (results / "tune_plus10" / "screen_bytetrack.md").read_text()
    step10 = dict(reupdate=True, reupdate_with_cmc=False, reupdate_hosts="boxmot")
    # the fifteenth step: the step15b screen's row (its choice, tune_plus15/screen_b.md)
    assert "**frame-shift prior**" in (results / "tune_plus15" / "screen_b.md").read_text()
    step15 = dict(frame_shift_prior=True)
    # catching the peers: the choice made on DanceTrack val-A and the MOT17 train half (docs/findings.md), on the
    # host where the train half kept it
    peers = dict(confidence_weight=0.5, output_detection_box=True, association_hosts="boxmot.ByteTrack",
                 height_modulated_iou=True)
    later = dict(**step10, **step15, **peers)
    assert _committed(results / "tune_plus8" / "sv_640.yaml").replace(**step8, **later) == plus
    fifth = _committed(results / "tune_plus5" / "chosen.yaml")
    assert fifth.replace(mahalanobis_with_cmc=False, mahalanobis_hosts="boxmot,official", **step8, **later) == plus
    fourth = _committed(results / "tune_plus4" / "chosen_trackers.yaml")
    step5 = dict(mahalanobis_weight=0.25, mahalanobis_with_cmc=False, mahalanobis_hosts="boxmot,official")
    assert fourth.replace(**step5, **step8, **later) == plus
    third = _committed(results / "tune_plus3" / "chosen.yaml")
    assert third.replace(host_own_on="trackers.ByteTrackTracker", **step5, **step8, **later) == plus
    assert plus.frame_shift and not plus.frame_shift_with_cmc
    assert SocialTrackConfig.preset("crossing") == plus.replace(measurement_noise_scale=0.1, association_hosts="boxmot")


def test_every_host_list_field_is_in_the_host_scope_table():
    """A ``*_hosts`` field outside ``HOST_SCOPED`` would be neither checked nor applied by a patch."""
    import dataclasses

    from socialtrack_plugins.config import HOST_SCOPED

    lists = {f.name for f in dataclasses.fields(SocialTrackConfig) if f.name.endswith("_hosts")}
    assert lists == set(HOST_SCOPED.values())
    plus = SocialTrackConfig.preset("plus")
    assert plus.host_names("mahalanobis_weight") == ("boxmot", "official")
    with pytest.raises(KeyError, match="no host list"):
        plus.host_names("gmcs")
    with pytest.raises(ValueError, match="reupdate_hosts"):
        SocialTrackConfig(reupdate_hosts="boxmot,nohost")


def test_every_with_cmc_field_has_its_camera_motion_rule():
    """A ``*_with_cmc`` field outside ``CMC_SWITCHES`` / ``CMC_VALUES`` would do nothing on a camera-motion host
    (``vackf_accel_with_cmc`` is the filter choice's)."""
    import dataclasses

    from socialtrack_plugins.config import CMC_SWITCHES, CMC_VALUES

    fields = {f.name for f in dataclasses.fields(SocialTrackConfig)}
    with_cmc = {n for n in fields if n.endswith("_with_cmc")}
    assert with_cmc == set(CMC_SWITCHES) | set(CMC_VALUES) | {"vackf_accel_with_cmc"}
    assert not set(CMC_SWITCHES) & set(CMC_VALUES)
    for offs in CMC_SWITCHES.values():
        assert set(offs) <= fields
    assert set(CMC_VALUES.values()) <= fields
    assert all(CMC_VALUES[n] == n.removesuffix("_with_cmc") for n in CMC_VALUES)


def test_the_frame_shift_prior_departs_from_the_rule_only_below_the_tables_precision():
    """The prior is on for ultralytics and the official layout, whose checks chose "plus (shipped)" (labelled in
    config.PRESETS): their unrounded means (benchmarks/results/tune_plus15/exact/) fail the rule's ">=" by less than
    0.001 HOTA on one cell and gain or tie on the other."""
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    for host in ("ultralytics", "official"):
        run = json.loads((root / "benchmarks/results/tune_plus15/exact" / f"exact_{host}.json").read_text())
        means = run["mean_hota"]
        assert run["chosen"] == "plus (shipped)"
        change = [means["frame-shift prior"][d] - means["plus (shipped)"][d] for d in means["plus (shipped)"]]
        assert -1e-3 < min(change) < 0 <= max(change)
    assert SocialTrackConfig.preset("plus").frame_shift_prior
    assert "frame_shift_prior_hosts" not in SocialTrackConfig().to_dict()  # on every host


# ---- issue 31 item 12 -------------------------------------------------------------------------------------------
def test_yaml_keys_beside_a_socialtrack_section_are_refused_by_name(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("tracker_type: bytetrack\nvackf: false\nstmp: false\nsocialtrack:\n  gmcs: false\n")
    with pytest.raises(ValueError, match=r"c\.yaml: .*\['stmp', 'vackf'\].*beside its socialtrack: section"):
        SocialTrackConfig.from_yaml(p)
    with pytest.raises(ValueError, match=r"\['stmp', 'vackf'\]"):
        SocialTrackConfig.coerce(str(p))
    # host keys beside the section (the shipped tracker YAMLs) are the host's, not ours: accepted
    p.write_text("tracker_type: bytetrack\ntrack_high_thresh: 0.5\nsocialtrack:\n  gmcs: false\n")
    assert SocialTrackConfig.from_yaml(p) == SocialTrackConfig(gmcs=False)


def test_a_config_that_is_not_utf8_names_the_file(tmp_path):
    p = tmp_path / "latin1.yaml"
    p.write_bytes("# réglages\nvackf: false\n".encode("latin-1"))
    with pytest.raises(ValueError, match=r"latin1\.yaml: not UTF-8"):
        SocialTrackConfig.from_yaml(p)
    with pytest.raises(ValueError, match=r"latin1\.yaml: not UTF-8"):
        SocialTrackConfig.coerce(p)
