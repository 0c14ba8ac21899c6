"""Issue 11, bad inputs refused early and clearly: the config (every way it is built), VACKF's covariances and
``adaptive``, STMP's weights and box sizes, SOFEPNet's ``max_det`` and checkpoints.

Each test reproduces one row of the issue's table (named in its docstring) and checks the error names what was
wrong, or that the value is now accepted where it should be.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.motion import VACKF
from socialtrack_plugins.social import stmp_weights
from socialtrack_plugins.social.stmp import WEIGHTS_DIR, STMP, STMPWeightsError, sha256_file


def _yaml(tmp_path: Path, text: str, name: str = "st.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# ------------------------------------------------------------------------------------------------------------------
# config: booleans, numbers, enums, stmp_weights (rows 3-5)
# ------------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("text", ['"false"', "'no'", '"true"', "'off'"])
def test_row3_string_booleans_are_refused_from_yaml_and_dict(tmp_path, text):
    """Row 3: ``vackf: "false"`` / ``'no'`` was accepted and switched the module on."""
    import yaml

    value = yaml.safe_load(text)
    assert isinstance(value, str)
    with pytest.raises(ValueError, match="vackf must be True or False; got '"):
        SocialTrackConfig.from_yaml(_yaml(tmp_path, f"vackf: {text}\n"))
    with pytest.raises(ValueError, match="vackf must be True or False"):
        SocialTrackConfig.from_dict({"vackf": value})
    with pytest.raises(ValueError, match="gmcs must be True or False"):
        SocialTrackConfig.coerce({"gmcs": value})
    with pytest.raises(ValueError, match="stmp must be True or False"):
        SocialTrackConfig().replace(stmp=value)
    assert SocialTrackConfig.from_yaml(_yaml(tmp_path, "vackf: false\n")).vackf is False  # a real YAML bool


def test_row3_string_booleans_refused_through_ultralytics_args_socialtrack(tmp_path):
    """Row 3, ultralytics: a tracker YAML's ``socialtrack:`` section read by ultralytics' own YAML loader."""
    pytest.importorskip("ultralytics")
    from ultralytics.trackers.byte_tracker import BYTETracker
    from ultralytics.utils import YAML, IterableSimpleNamespace

    from socialtrack_plugins.adapters import ultralytics as ad

    path = _yaml(tmp_path, "tracker_type: bytetrack\ntrack_high_thresh: 0.6\ntrack_low_thresh: 0.1\n"
                           "new_track_thresh: 0.7\ntrack_buffer: 30\nmatch_thresh: 0.8\nfuse_score: true\n"
                           "socialtrack:\n  vackf: 'no'\n", "bytetrack_st.yaml")
    args = IterableSimpleNamespace(**YAML.load(path))
    with pytest.raises(ValueError, match="vackf must be True or False; got 'no'"):
        ad.SocialBYTETracker(args)
    with pytest.raises(ValueError, match="vackf must be True or False; got 'no'"):
        ad.patch(BYTETracker(args))
    # and a YAML number without a decimal point reaches the tracker as that number
    path.write_text(path.read_text().replace("vackf: 'no'", "accel_threshold: 1e-1\n  stmp: false"))
    t = ad.SocialBYTETracker(IterableSimpleNamespace(**YAML.load(path)))
    assert t.socialtrack.config.accel_threshold == 0.1 and t.socialtrack.config.stmp is False


def test_row3_string_booleans_refused_through_socialtrack_config_env(tmp_path):
    """Row 3, boxmot's start-up hook: ``SOCIALTRACK_CONFIG`` names a YAML with ``gmcs: "no"``."""
    pytest.importorskip("boxmot")
    from socialtrack_plugins.adapters import boxmot as ad

    path = _yaml(tmp_path, "socialtrack:\n  gmcs: \"no\"\n")
    try:
        with pytest.raises(ValueError, match="gmcs must be True or False; got 'no'"):
            ad.register_from_env({"SOCIALTRACK_BOXMOT": "1", "SOCIALTRACK_CONFIG": str(path)})
        path.write_text("socialtrack:\n  gmcs: false\n  gmcs_noise_scale: 4e0\n")
        assert ad.register_from_env({"SOCIALTRACK_BOXMOT": "1", "SOCIALTRACK_CONFIG": str(path)}) is True
        bt, _ = ad.register(path)
        assert bt._socialtrack_default_config.gmcs is False
        assert bt._socialtrack_default_config.gmcs_noise_scale == 4.0
    finally:
        ad.unregister()


@pytest.mark.parametrize("text, value", [("1e-1", 0.1), ("1E-1", 0.1), ("+2.5e-1", 0.25), ("5e-2", 0.05),
                                         ("1.0e-1", 0.1), (".1", 0.1)])
def test_row4_yaml_numbers_with_exponents_are_numbers(tmp_path, text, value):
    """Row 4: ``accel_threshold: 1e-1`` (PyYAML reads a string) gave ``TypeError: '>=' not supported``."""
    cfg = SocialTrackConfig.from_yaml(_yaml(tmp_path, f"accel_threshold: {text}\nstmp_noise_scale: {text}\n"))
    assert cfg.accel_threshold == value and isinstance(cfg.accel_threshold, float)
    assert cfg.stmp_noise_scale == value


@pytest.mark.parametrize("text", ["high", "nan", ".nan", "inf", "-.inf", "1e400", "1e-1e", "--1", "'1e-1 px'", "[1]"])
def test_row4_non_numbers_are_refused_naming_the_field(tmp_path, text):
    """Row 4 / 5: a float field given text that is not a decimal number, NaN or inf."""
    with pytest.raises(ValueError, match="accel_threshold"):
        SocialTrackConfig.from_yaml(_yaml(tmp_path, f"accel_threshold: {text}\n"))


def test_row4_the_constructor_takes_python_values_only():
    """The text-to-number reading is ``from_dict``'s (YAML / dict input); Python callers pass numbers."""
    with pytest.raises(ValueError, match="accel_threshold must be a finite real number; got '1e-1'"):
        SocialTrackConfig(accel_threshold="1e-1")
    assert SocialTrackConfig().replace(accel_threshold="1e-1").accel_threshold == 0.1


@pytest.mark.parametrize("change, word", [
    ({"gmcs_similarity_threshold": float("nan")}, "gmcs_similarity_threshold"),
    ({"gmcs_similarity_threshold": "high"}, "gmcs_similarity_threshold"),
    ({"gmcs_similarity_threshold": -0.5}, "gmcs_similarity_threshold"),
    ({"gmcs_noise_scale": float("inf")}, "gmcs_noise_scale"),
    ({"stmp_noise_scale": float("-inf")}, "stmp_noise_scale"),
    ({"std_weight_velocity": 10**400}, "std_weight_velocity"),
    ({"lowq_max_missed": 2.0}, "lowq_max_missed"),
    ({"frame_shift_rounds": True}, "frame_shift_rounds"),
    ({"frame_shift_min_pairs": "3"}, "frame_shift_min_pairs"),
    ({"reupdate_max_gap": -1}, "reupdate_max_gap"),
    ({"lost_velocity_decay": 1.5}, "lost_velocity_decay"),
    ({"lost_velocity_decay_with_cmc": 1.2}, "lost_velocity_decay_with_cmc"),
    ({"lost_velocity_decay_with_cmc": -0.5}, "lost_velocity_decay_with_cmc"),
    ({"std_weight_velocity_with_cmc": -1e-3}, "std_weight_velocity_with_cmc"),
    ({"std_weight_velocity_with_cmc": 11.0}, "std_weight_velocity_with_cmc"),
    ({"std_weight_velocity_hosts": "ultralytics.BOT SORT"}, "std_weight_velocity_hosts"),
])
def test_row5_out_of_range_and_wrongly_typed_values_are_refused(change, word):
    """Row 5: ``gmcs_similarity_threshold: nan`` or ``'high'``, a noise scale ``inf`` (and the other fields)."""
    with pytest.raises(ValueError, match=word):
        SocialTrackConfig.from_dict(change)


@pytest.mark.parametrize("text, needle", [("vackf: 'no'", "vackf must be True or False; got 'no'"),
                                           ("gmcs_similarity_threshold: high", "gmcs_similarity_threshold"),
                                           ("stmp_weights: mot71", "stmp_weights='mot71': unknown STMP weights")])
def test_rows3_5_a_bad_config_file_is_one_cli_error_before_any_job(tmp_path, capsys, monkeypatch, text, needle):
    """Rows 3-5 through the command line: ``--config`` with a bad value stops before the first job."""
    pytest.importorskip("boxmot")
    from socialtrack_plugins.cli import main
    from socialtrack_plugins.evaluation import runner

    monkeypatch.setattr(runner, "run_jobs", lambda *a, **k: pytest.fail("a job ran before the config was refused"))
    path = _yaml(tmp_path, f"{text}\n", "bad.yaml")
    try:
        rc = main(["ablation", "--config", str(path), "--out", str(tmp_path / "out"), "--workers", "1",
                   "--no-progress"])
    except SystemExit as exc:
        rc = exc.code
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1 and err[0].startswith("socialtrack: error: ") and needle in err[0], err


def _copy_weights(tmp_path: Path, name: str = "mot17") -> Path:
    dst = tmp_path / f"stmp_{name}.pt"
    shutil.copy(WEIGHTS_DIR / f"stmp_{name}.pt", dst)
    shutil.copy(WEIGHTS_DIR / f"stmp_{name}.json", dst.with_suffix(".json"))
    return dst


def test_row5_stmp_weights_typo_missing_or_corrupted_refused_at_construction(tmp_path):
    """Row 5: a bad ``stmp_weights`` was accepted by the config and ``patch()``; ``update()`` raised mid-sequence."""
    with pytest.raises(ValueError, match="stmp_weights='mot71': unknown STMP weights"):
        SocialTrackConfig(stmp_weights="mot71")
    with pytest.raises(ValueError, match="stmp_weights=.*weights file not found"):
        SocialTrackConfig.from_dict({"stmp_weights": str(tmp_path / "missing.pt")})
    pt = _copy_weights(tmp_path)
    assert SocialTrackConfig(stmp_weights=str(pt)).stmp_weights == str(pt)
    pt.with_suffix(".json").unlink()
    with pytest.raises(ValueError, match="stmp_weights=.*model card not found"):
        SocialTrackConfig(stmp_weights=str(pt))
    pt = _copy_weights(tmp_path)
    data = bytearray(pt.read_bytes())
    data[len(data) // 2] ^= 0xFF
    pt.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="stmp_weights=.*do not match their card"):
        SocialTrackConfig(stmp_weights=str(pt))
    # weights that are never used are not read (stmp off), as before
    assert SocialTrackConfig(stmp=False, stmp_weights=str(pt)).stmp is False
    with pytest.raises(ValueError, match="stmp_weights"):
        SocialTrackConfig(stmp=False, stmp_weights=str(pt)).replace(stmp=True)


def test_row5_stmp_weights_hashed_once_per_file_version(tmp_path, monkeypatch):
    """Building configs stays cheap: each weights file is hashed once, again only when it changes on disk."""
    calls = []
    real = stmp_weights.sha256_file
    monkeypatch.setattr(stmp_weights, "sha256_file", lambda p: calls.append(Path(p).name) or real(p))
    pt = _copy_weights(tmp_path)
    for _ in range(50):
        SocialTrackConfig(stmp_weights=str(pt))
    assert calls == [pt.name]
    data = bytearray(pt.read_bytes())
    data[-10] ^= 0xFF
    pt.write_bytes(bytes(data))
    import os

    os.utime(pt, ns=(pt.stat().st_atime_ns, pt.stat().st_mtime_ns + 10**9))  # a new version on any file system
    with pytest.raises(ValueError, match="do not match"):
        SocialTrackConfig(stmp_weights=str(pt))
    assert calls == [pt.name, pt.name]


def _nan_weights_with_matching_card(tmp_path: Path) -> Path:
    import torch

    pt = _copy_weights(tmp_path)
    ckpt = torch.load(pt, map_location="cpu", weights_only=True)
    ckpt["state_dict"]["fc2.weight"][0, 0] = float("nan")
    torch.save(ckpt, pt)
    card = json.loads(pt.with_suffix(".json").read_text())
    card["sha256"] = sha256_file(pt)  # the card was (wrongly) written for the diverged weights
    pt.with_suffix(".json").write_text(json.dumps(card))
    return pt


def test_row5_and_row13_nan_weights_refused_at_patch_not_mid_sequence(tmp_path):
    """Rows 5 and 13: NaN weights whose sha matches the card gave NaN predictions; now ``patch()`` refuses them."""
    pytest.importorskip("boxmot")
    from boxmot import ByteTrack

    from socialtrack_plugins.adapters import boxmot as ad

    pt = _nan_weights_with_matching_card(tmp_path)
    with pytest.raises(STMPWeightsError, match="NaN or inf .* in fc2"):
        STMP.pretrained(str(pt))
    cfg = SocialTrackConfig(stmp_weights=str(pt))  # the card matches: the tensors are read at patch time
    with pytest.raises(STMPWeightsError, match="NaN or inf"):
        ad.patch(ByteTrack(track_thresh=0.6, match_thresh=0.9, track_buffer=30, min_conf=0.1), config=cfg)
    t = ad.patch(ByteTrack(track_thresh=0.6, match_thresh=0.9, track_buffer=30, min_conf=0.1), config="paper")
    assert t.socialtrack.handler.stmp is not None  # loaded by patch(), before any frame


def test_row13_nan_weights_refused_from_a_state_dict_too():
    mot = STMP.pretrained("mot17")
    import torch

    ckpt = torch.load(WEIGHTS_DIR / "stmp_mot17.pt", map_location="cpu", weights_only=True)
    sd = {k: v.clone() for k, v in ckpt["state_dict"].items()}
    sd["lstm2.weight_hh_l0"][3, 3] = float("inf")
    with pytest.raises(STMPWeightsError, match="lstm2"):
        STMP.from_state_dict(sd, mot.hidden)


def test_row13_sizes_below_the_minimum_are_refused_by_stmp():
    """Row 13: ``h = 1e-300`` gave NaN predictions and only a RuntimeWarning."""
    from socialtrack_plugins.social.stmp import MIN_SIZE

    mot = STMP.pretrained("mot17")
    centres = np.cumsum(np.full((2, 8, 2), 3.0), axis=1) + 100.0
    ok = np.array([[40.0, 100.0], [MIN_SIZE, MIN_SIZE]])
    assert np.isfinite(mot.predict(centres, ok)).all()
    for bad in ([40.0, 1e-300], [1e-300, 100.0], [40.0, 0.0], [40.0, -5.0], [40.0, np.nan], [np.inf, 100.0]):
        sizes = np.array([[40.0, 100.0], bad])
        with pytest.raises(ValueError, match="sizes"):
            mot.predict(centres, sizes)
        with pytest.raises(ValueError, match="sizes"):
            mot.rollout(centres, sizes, 3)


def test_row13_handler_leaves_degenerate_tracks_to_no_prediction():
    """A track whose box fell below STMP's minimum gets no STMP prediction instead of an error mid-sequence."""
    from socialtrack_plugins.social.handler import LowQualityHandler

    kf = VACKF("xyah")
    h = LowQualityHandler(kf, SocialTrackConfig(gmcs=False))

    class T:
        pass

    tracks = []
    for tid, height in ((1, 100.0), (2, 1e-4)):
        t = T()
        t.track_id = tid
        t.mean, t.covariance = kf.initiate(np.array([300.0 * tid, 200.0, 0.5, height]))
        t.mean[4] = 2.0
        tracks.append(t)
    for f in range(1, 10):
        for t in tracks:
            t.mean, t.covariance = kf.predict(t.mean, t.covariance)
        h.record(tracks, f, [True, True])
    for t in tracks:
        t.mean, t.covariance = kf.predict(t.mean, t.covariance)
    res = h.step(tracks, [], 10)
    assert res.n_stmp == 1 and res.n_none == 1
    assert np.isfinite(tracks[1].mean).all() and np.isfinite(tracks[0].mean).all()


# ------------------------------------------------------------------------------------------------------------------
# VACKF: covariances and adaptive (rows 6, 7)
# ------------------------------------------------------------------------------------------------------------------
@pytest.fixture
def state():
    kf = VACKF("xyah")
    m, P = kf.initiate(np.array([100.0, 200.0, 0.4, 120.0]))
    for _ in range(3):
        m, P = kf.predict(m, P)
        m, P = kf.update(m, P, np.array([101.0, 201.0, 0.4, 121.0]))
    return kf, m, P


def _bad_covariances(P: np.ndarray) -> dict[str, np.ndarray]:
    indefinite = P.copy()
    indefinite[0, 4] = indefinite[4, 0] = 2.0 * np.sqrt(P[0, 0] * P[4, 4])  # |correlation| 2: positive diagonal
    asym = P.copy()
    asym[0, 4] += 0.1 * P[0, 0]
    return {"-I": -np.eye(9), "indefinite": indefinite, "zero variance": np.diag(np.r_[np.ones(8), 0.0]),
            "asymmetric": asym, "nan": np.where(np.eye(9) > 0, np.nan, 0.0)}


@pytest.mark.parametrize("which", ["-I", "indefinite", "zero variance", "asymmetric", "nan"])
def test_row6_vackf_refuses_a_non_pd_covariance_in_every_method(state, which):
    """Row 6: ``VACKF.update`` with ``-I`` was accepted and returned negative variances."""
    kf, m, _ = state
    bad = _bad_covariances(state[2])[which]
    z = np.array([101.0, 201.0, 0.4, 121.0])
    calls = {
        "update": lambda: kf.update(m, bad, z),
        "predict": lambda: kf.predict(m, bad),
        "project": lambda: kf.project(m, bad),
        "gating_distance": lambda: kf.gating_distance(m, bad, z[None]),
        "multi_predict": lambda: kf.multi_predict(np.stack([m, m]), np.stack([state[2], bad])),
        "multi_update": lambda: kf.multi_update(np.stack([m, m]), np.stack([state[2], bad]), np.stack([z, z])),
        "update_position": lambda: kf.update_position(np.stack([m, m]), np.stack([state[2], bad]),
                                                      np.stack([z[:2], z[:2]])),
    }
    word = {"asymmetric": "not symmetric", "nan": "NaN or inf"}.get(which, "not positive definite")
    for name, call in calls.items():
        with pytest.raises(ValueError, match=word):
            call()
    if which != "nan":
        with pytest.raises(ValueError, match=r"covariance \[1\]"):  # the batch names the offending track
            kf.multi_predict(np.stack([m, m]), np.stack([state[2], bad]))


def test_row6_pd_tolerances(state):
    """Accepted: the filter's own covariances, rounding-level asymmetry and a rounding-level loss of definiteness
    (which its factorisations repair); refused: anything beyond ``PD_EIGEN_TOL`` / ``PD_SYMMETRY_TOL``."""
    from socialtrack_plugins.motion.vackf import PD_EIGEN_TOL, PD_SYMMETRY_TOL

    kf, m, P = state
    z = np.array([101.0, 201.0, 0.4, 121.0])

    def x_vx_correlation(excess):
        """Variances as a track's, x and vx correlated at 1 + excess: smallest eigenvalue ~ -18 excess."""
        Q = np.diag([100.0, 100.0, 1e-4, 100.0, 10.0, 10.0, 1e-10, 10.0, 0.1])
        Q[0, 4] = Q[4, 0] = np.sqrt(1000.0) * (1.0 + excess)
        w = np.linalg.eigvalsh(Q)
        return Q, w[0] / w[-1]

    slight, ratio = x_vx_correlation(6e-10)
    assert -PD_EIGEN_TOL < ratio < 0
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.cholesky(slight)  # not PD numerically, but within rounding of a PSD matrix: accepted
    kf.update(m, slight, z)
    kf.multi_predict(m[None], slight[None])
    clear, ratio = x_vx_correlation(6e-7)
    assert ratio < -PD_EIGEN_TOL
    with pytest.raises(ValueError, match="smallest eigenvalue"):
        kf.update(m, clear, z)
    near = P.copy()
    near[0, 4] += 0.1 * PD_SYMMETRY_TOL * P.max()
    kf.update(m, near, z)
    near[0, 4] += 20 * PD_SYMMETRY_TOL * P.max()
    with pytest.raises(ValueError, match="not symmetric"):
        kf.update(m, near, z)
    # a long run of the filter's own outputs (predict-only gaps, then updates) never trips the check
    for k in range(300):
        m, P = kf.predict(m, P)
        if k % 50 > 40:
            m, P = kf.update(m, P, m[:4] + 1.0)
    assert np.linalg.eigvalsh(P).min() > 0


@pytest.mark.parametrize("value", [None, "no", "yes", 1, 0, "False"])
def test_row7_vackf_adaptive_must_be_a_bool(value):
    """Row 7: ``VACKF(adaptive=None)`` was silently linear, ``adaptive="no"`` silently adaptive."""
    with pytest.raises(TypeError, match="adaptive must be True .* or False"):
        VACKF("xyah", adaptive=value)
    assert VACKF("xyah", adaptive=np.bool_(False)).adaptive is False
    assert VACKF("xywh", adaptive=True).adaptive is True


# ------------------------------------------------------------------------------------------------------------------
# SOFEPNet (row 14)
# ------------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("max_det", [0, -1, 2.5, True, None])
def test_row14_sofepnet_max_det_below_one_refused(max_det):
    """Row 14: ``max_det=0`` / ``-1`` returned one detection."""
    pytest.importorskip("torch")
    import torch

    from socialtrack_plugins.detector.infer import SOFEPNetDetector, nms, postprocess

    with pytest.raises(ValueError, match="max_det must be an int >= 1"):
        SOFEPNetDetector(max_det=max_det)
    boxes = torch.tensor([[0.0, 0, 10, 10], [50, 50, 60, 60]])
    scores = torch.tensor([[0.9], [0.8]])
    with pytest.raises(ValueError, match="max_det must be an int >= 1"):
        postprocess(boxes, scores, max_det=max_det)
    if max_det is not None:
        with pytest.raises(ValueError, match="max_keep must be an int >= 1"):
            nms(boxes, scores[:, 0], 0.5, max_det)
    assert postprocess(boxes, scores, max_det=1).shape == (1, 6)
    assert postprocess(boxes, scores, max_det=5).shape == (2, 6)


def test_row14_sofepnet_junk_checkpoint_gives_our_message(tmp_path):
    """Row 14: a junk weights file gave torch's advice to load with ``weights_only=False``."""
    import torch

    from socialtrack_plugins.detector.infer import SOFEPNetDetector, load_checkpoint, save_checkpoint
    from socialtrack_plugins.detector.model import ModelSpec, SOFEPNet

    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"these are not weights\n" * 40)
    other = tmp_path / "other.pt"
    torch.save({"epoch": 3, "optimizer": {"lr": 0.01}}, other)
    unsafe = tmp_path / "unsafe.pt"
    torch.save({"spec": {"size": "n"}, "state_dict": {}, "obj": _Opaque()}, unsafe)  # needs weights_only=False
    for path, word in ((junk, "cannot read it"), (other, "needs 'spec' and 'state_dict'"), (unsafe, "cannot read")):
        with pytest.raises(ValueError, match=f"is not a SOFEPNet checkpoint.*{word}") as err:
            SOFEPNetDetector(weights=path)
        assert "weights_only=False" not in str(err.value)
        assert err.value.__cause__ is None  # no chained torch traceback with its advice either
    model = SOFEPNet(ModelSpec("n", "ded", 1))
    good = tmp_path / "good.pt"
    save_checkpoint(good, model)
    assert load_checkpoint(good).num_classes == 1
    with torch.no_grad():
        next(model.parameters()).view(-1)[0] = float("nan")
    save_checkpoint(tmp_path / "nan.pt", model)
    with pytest.raises(ValueError, match="NaN or inf"):
        load_checkpoint(tmp_path / "nan.pt")
    with pytest.raises(FileNotFoundError, match="SOFEPNet weights not found"):
        load_checkpoint(tmp_path / "missing.pt")


class _Opaque:
    """A pickled object torch.load(weights_only=True) refuses."""
