from __future__ import annotations

import dataclasses

import pytest

from socialtrack_plugins.config import SocialTrackConfig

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
                {"gmcs_noise_scale": True}, {"stmp_weights": ""}, {"frame_shift": "yes"}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            SocialTrackConfig(**bad)


def test_the_config_holds_what_ships_and_names_no_host():
    """At most 30 fields, none a per-host or per-camera-motion exception, and config.py names no host: what a
    preset means on a host is its adapter's PRESET_TABLE (tests/adapters/test_preset_tables.py)."""
    from pathlib import Path

    from socialtrack_plugins.config import PRESETS, _RANGES

    names = [f.name for f in dataclasses.fields(SocialTrackConfig)]
    assert len(names) <= 30
    assert not [n for n in names if n.endswith(("_with_cmc", "_hosts")) or n == "host_own_on"]
    source = (Path(__file__).resolve().parents[1] / "socialtrack_plugins" / "config.py").read_text(encoding="utf-8")
    for host in ("boxmot", "ultralytics", "ByteTrack", "BotSort", "BoTSORT", "BYTETracker", "trackers.", "official"):
        assert host not in source, host
    # every number field has its range in the one table, and only those
    numbers = {f.name for f in dataclasses.fields(SocialTrackConfig)
               if type(f.default) in (int, float)}
    assert set(_RANGES) == numbers
    # every field a preset sets is a field, and every preset field is used by some shipped preset or the paper
    for preset in PRESETS.values():
        assert set(preset) <= set(names)


def test_preset_name_recognises_a_config_equal_to_a_preset(tmp_path):
    plus = SocialTrackConfig.preset("plus")
    assert plus.preset_name == "plus" and SocialTrackConfig().preset_name == "paper"
    assert SocialTrackConfig.preset("crossing").preset_name == "crossing"
    assert plus.replace(stmp=True).preset_name is None
    path = tmp_path / "p.yaml"
    plus.to_yaml(path)
    assert SocialTrackConfig.from_yaml(path).preset_name == "plus"  # a YAML with the preset's values is the preset
    path.write_text("tracker_type: bytetrack\nsocialtrack: crossing\n")
    assert SocialTrackConfig.from_yaml(path) == SocialTrackConfig.preset("crossing")
    path.write_text("socialtrack: pluss\n")
    with pytest.raises(ValueError, match="unknown SocialTrackConfig preset 'pluss'"):
        SocialTrackConfig.from_yaml(path)


@pytest.mark.parametrize("field, value, words", [
    ("lost_velocity_decay", 0.0, r"\(0, 1\]"), ("frame_shift_rounds", 0, r"\[1, inf\)"),
    ("measurement_noise_scale", 1000.0, r"\[0.01, 100\]"), ("gmcs_min_distance", 0.0, r"\(0, inf\)"),
    ("frame_shift_min_iou", 1.5, r"\(0, 1\]"), ("confidence_weight", -0.1, r"\[0, 1\]"),
    ("lowq_max_missed", 2.0, "must be an int"), ("std_weight_velocity", 0.0, r"\[1e-6, 10\]"),
])
def test_each_range_of_the_table_is_enforced_and_named(field, value, words):
    with pytest.raises(ValueError, match=f"{field} must be.*{words}" if "int" not in words else f"{field} {words}"):
        SocialTrackConfig(**{field: value})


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
