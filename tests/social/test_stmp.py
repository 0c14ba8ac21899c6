"""STMP (paper §3.E): the predictor, its shipped weights, and the train-stmp command."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.social.stmp import (
    HISTORY_LENGTH,
    STMP,
    WEIGHTS_DIR,
    STMPWeightsError,
    build_module,
    normalise,
    sha256_file,
)
from socialtrack_plugins.social import train as train_mod

ROOT = Path(__file__).resolve().parents[2]


def _histories(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Smooth random tracks: (n, 8, 2) centres around (500, 300) px and (n, 2) [w, h] sizes."""
    rng = np.random.default_rng(seed)
    h = rng.uniform(40, 300, n)
    w = h * rng.uniform(0.3, 0.5, n)
    v = rng.normal(0, 0.01, (n, 1, 2)) * h[:, None, None]
    a = rng.normal(0, 0.001, (n, 1, 2)) * h[:, None, None]
    t = np.arange(8)[None, :, None]
    c = rng.uniform(100, 900, (n, 1, 2)) + v * t + 0.5 * a * t**2 + rng.normal(0, 0.3, (n, 8, 2))
    return c, np.stack([w, h], axis=1)


@pytest.fixture(scope="module")
def mot17() -> STMP:
    return STMP.pretrained("mot17")


# ---- forward pass -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("residual", [True, False])
def test_numpy_forward_matches_torch_module(residual):
    import torch

    torch.manual_seed(3)
    m = build_module(16, residual=residual).eval()
    for p in m.parameters():  # larger weights than the init, so that every gate matters
        p.data.mul_(3.0)
    pred = STMP.from_module(m)
    c, s = _histories(37)
    f = normalise(c, s[:, 1])
    with torch.inference_mode():
        ref = m(torch.as_tensor(f, dtype=torch.float32)).numpy()
    out = pred.predict_normalised(f)
    assert np.abs(ref).max() > 0.1  # not a trivially small output
    np.testing.assert_allclose(out, ref, atol=2e-5)
    np.testing.assert_allclose(pred.predict(c, s), c[:, -1] + ref * s[:, 1:2], atol=2e-5 * 300)


def test_normalise_features_by_hand():
    c = np.array([[[float(10 + 2 * t), float(20 - t)] for t in range(8)]])  # vx = 2, vy = -1 px / frame
    f = normalise(c, np.array([4.0]))
    np.testing.assert_allclose(f[0, :, 0], (np.arange(8) - 7) * 2 / 4)
    np.testing.assert_allclose(f[0, :, 1], -(np.arange(8) - 7) / 4)
    np.testing.assert_allclose(f[0, 0, 2:], 0.0)
    np.testing.assert_allclose(f[0, 1:, 2:], np.tile([0.5, -0.25], (7, 1)))


def test_shapes_and_empty_batch(mot17):
    assert mot17.history_length == HISTORY_LENGTH == 8
    for b in (1, 5, 16):
        c, s = _histories(b)
        out = mot17.predict(c, s)
        assert out.shape == (b, 2) and out.dtype == np.float64 and np.isfinite(out).all()
    assert mot17.predict(np.zeros((0, 8, 2)), np.zeros((0, 2))).shape == (0, 2)
    c, s = _histories(4)
    r = mot17.rollout(c, s, 3)
    assert r.shape == (4, 3, 2)
    np.testing.assert_allclose(r[:, 0], mot17.predict(c, s))
    np.testing.assert_allclose(r[:, 1], mot17.predict(np.concatenate([c[:, 1:], r[:, :1]], axis=1), s))


def test_batched_equals_one_by_one_and_deterministic(mot17):
    c, s = _histories(20, seed=1)
    batch = mot17.predict(c, s)
    single = np.concatenate([mot17.predict(c[i : i + 1], s[i : i + 1]) for i in range(20)])
    np.testing.assert_allclose(batch, single, rtol=0, atol=1e-4)
    np.testing.assert_array_equal(batch, mot17.predict(c, s))
    np.testing.assert_array_equal(batch, STMP.pretrained("mot17").predict(c, s))


@pytest.mark.parametrize("name", ["mot17", "uavdt"])
def test_translation_and_scale_equivariance(name):
    m = STMP.pretrained(name)
    c, s = _histories(50, seed=2)
    base = m.predict(c, s)
    d = np.array([[-317.25, 1234.5]])
    np.testing.assert_allclose(m.predict(c + d[:, None, :], s), base + d, rtol=0, atol=1e-4)
    for k in (0.37, 2.5, 8.0):
        np.testing.assert_allclose(m.predict(k * c, k * s), k * base, rtol=1e-6, atol=1e-4 * k)
    # the width does not enter the normalisation (height only): changing it changes nothing
    np.testing.assert_array_equal(m.predict(c, s * [[3.0, 1.0]]), base)


def test_stationary_history_predicts_little_motion(mot17):
    c = np.tile([[[640.0, 360.0]]], (3, 8, 1))
    s = np.array([[40.0, 100.0], [20.0, 50.0], [80.0, 200.0]])
    step = np.linalg.norm(mot17.predict(c, s) - c[:, -1], axis=1)
    assert (step < 0.02 * s[:, 1]).all(), step  # under 2 % of the box height for a standing pedestrian


def test_constant_velocity_history_is_continued(mot17):
    """A clean straight walk at 1 % of the height per frame: the prediction continues it within 0.5 % of h."""
    t = np.arange(8)[None, :, None]
    v = np.array([[[1.5, 0.0]], [[0.0, -1.5]], [[-1.0, 1.0]]])
    c = 500.0 + v * t
    s = np.tile([60.0, 150.0], (3, 1))
    expect = c[:, -1] + v[:, 0]
    err = np.linalg.norm(mot17.predict(c, s) - expect, axis=1)
    assert (err < 0.005 * 150).all(), err


# ---- input validation ---------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "centres,sizes,match",
    [
        (np.zeros((2, 7, 2)), np.ones((2, 2)), "centres must have shape"),
        (np.zeros((2, 8, 3)), np.ones((2, 2)), "centres must have shape"),
        (np.zeros((8, 2)), np.ones((1, 2)), "centres must have shape"),
        (np.zeros((2, 8, 2)), np.ones((3, 2)), "sizes must have shape"),
        (np.zeros((2, 8, 2)), np.ones((2,)), "sizes must have shape"),
        (np.full((2, 8, 2), np.nan), np.ones((2, 2)), "centres contain NaN"),
        (np.zeros((2, 8, 2)), np.array([[1.0, np.inf], [1.0, 1.0]]), "sizes contain NaN"),
        (np.zeros((2, 8, 2)), np.array([[1.0, 0.0], [1.0, 1.0]]), "height"),
        (np.zeros((2, 8, 2)), np.array([[1.0, -5.0], [1.0, 1.0]]), "height"),
    ],
)
def test_bad_input_raises(mot17, centres, sizes, match):
    with pytest.raises(ValueError, match=match):
        mot17.predict(centres, sizes)


def test_rollout_rejects_bad_steps(mot17):
    c, s = _histories(2)
    with pytest.raises(ValueError, match="steps"):
        mot17.rollout(c, s, 0)


# ---- shipped weights ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("name,split", [("mot17", "train_half"), ("uavdt", "all")])
def test_shipped_weights_match_their_cards(name, split):
    pt, card_path = WEIGHTS_DIR / f"stmp_{name}.pt", WEIGHTS_DIR / f"stmp_{name}.json"
    assert pt.is_file() and card_path.is_file()
    assert pt.stat().st_size < 1_000_000
    card = json.loads(card_path.read_text())
    assert card["sha256"] == sha256_file(pt)
    assert card["size_bytes"] == pt.stat().st_size
    assert card["data"]["format"] == name and card["data"]["split"] == split
    assert card["training"]["epochs"] == 100 and card["training"]["lr"] == 0.01
    assert card["training"]["optimizer"] == "Adam"
    w = card["windows"]
    assert w["train"] > 10_000 and w["val"] > 0 and w["train"] + w["val"] == w["total"]
    r = card["results"]
    assert len(r["history"]) == 100
    for key in ("final_train_loss", "final_val_loss", "initial_train_loss"):
        assert np.isfinite(r[key]) and r[key] > 0
    assert r["final_train_loss"] < r["initial_train_loss"]
    assert card["command"].startswith("socialtrack train-stmp") and card["date"]
    m = STMP.pretrained(name)
    assert m.hidden == card["architecture"]["hidden"] and m.card["sha256"] == card["sha256"]
    import torch

    ck = torch.load(pt, map_location="cpu", weights_only=True)
    assert sum(v.numel() for v in ck["state_dict"].values()) == card["architecture"]["parameters"]


def test_shipped_weights_never_saw_evaluation_data():
    mot = json.loads((WEIGHTS_DIR / "stmp_mot17.json").read_text())
    assert mot["data"]["split"] == "train_half"  # the val half is what benchmarks/stmp_eval.py scores
    uav = json.loads((WEIGHTS_DIR / "stmp_uavdt.json").read_text())
    import csv

    from socialtrack_plugins.data.bundled import uavdt_root

    # the split of all 50 UAVDT-M sequences, as the bundle records it (sequences.csv, copied from the full data)
    with open(uavdt_root() / "sequences.csv", newline="") as fh:
        split = {r["sequence"]: r["split"] for r in csv.DictReader(fh)}
    test = {s for s, k in split.items() if k == "test"}
    train = {s for s, k in split.items() if k == "train"}
    assert len(test) == 20 and len(train) == 30
    assert test == set((uavdt_root() / "test.txt").read_text().split())
    assert set(uav["data"]["sequences"]) == train and not set(uav["data"]["sequences"]) & test


def _copy_weights(tmp_path: Path, name: str = "mot17") -> Path:
    dst = tmp_path / f"stmp_{name}.pt"
    shutil.copy(WEIGHTS_DIR / f"stmp_{name}.pt", dst)
    shutil.copy(WEIGHTS_DIR / f"stmp_{name}.json", dst.with_suffix(".json"))
    return dst


def test_load_from_path_equals_shipped(tmp_path, mot17):
    pt = _copy_weights(tmp_path)
    c, s = _histories(6)
    np.testing.assert_array_equal(STMP.pretrained(str(pt)).predict(c, s), mot17.predict(c, s))


def test_corrupted_weights_raise(tmp_path):
    pt = _copy_weights(tmp_path)
    data = bytearray(pt.read_bytes())
    data[len(data) // 2] ^= 0xFF
    pt.write_bytes(bytes(data))
    with pytest.raises(STMPWeightsError, match="sha256"):
        STMP.pretrained(str(pt))


def test_truncated_weights_with_matching_card_raise(tmp_path):
    """A damaged file whose card was (wrongly) updated passes the sha check but not torch.load."""
    pt = _copy_weights(tmp_path)
    pt.write_bytes(pt.read_bytes()[:1000])
    card = json.loads(pt.with_suffix(".json").read_text())
    card["sha256"] = sha256_file(pt)
    pt.with_suffix(".json").write_text(json.dumps(card))
    with pytest.raises(STMPWeightsError, match="weights_only"):
        STMP.pretrained(str(pt))


def test_mismatched_card_raises(tmp_path):
    a = _copy_weights(tmp_path, "mot17")
    uav_card = WEIGHTS_DIR / "stmp_uavdt.json"
    shutil.copy(uav_card, a.with_suffix(".json"))  # the other model's card
    with pytest.raises(STMPWeightsError, match="do not match"):
        STMP.pretrained(str(a))


def test_not_an_stmp_checkpoint_raises(tmp_path):
    import torch

    pt = tmp_path / "other.pt"
    torch.save({"state_dict": {"w": torch.zeros(2)}}, pt)
    pt.with_suffix(".json").write_text(json.dumps({"sha256": sha256_file(pt)}))
    with pytest.raises(STMPWeightsError, match="not a socialtrack-stmp checkpoint"):
        STMP.pretrained(str(pt))


def test_card_architecture_mismatch_raises(tmp_path):
    pt = _copy_weights(tmp_path)
    card = json.loads(pt.with_suffix(".json").read_text())
    card["architecture"]["hidden"] = card["architecture"]["hidden"] * 2
    pt.with_suffix(".json").write_text(json.dumps(card))
    with pytest.raises(STMPWeightsError, match="hidden"):
        STMP.pretrained(str(pt))


def test_missing_files_and_bad_names_raise(tmp_path):
    with pytest.raises(FileNotFoundError, match="weights file not found"):
        STMP.pretrained(str(tmp_path / "nope.pt"))
    pt = _copy_weights(tmp_path)
    pt.with_suffix(".json").unlink()
    with pytest.raises(FileNotFoundError, match="model card not found"):
        STMP.pretrained(str(pt))
    with pytest.raises(ValueError, match="unknown STMP weights"):
        STMP.pretrained("mot20")
    sub = tmp_path / "x"
    sub.mkdir()
    bad_json = _copy_weights(sub)
    bad_json.with_suffix(".json").write_text("{not json")
    with pytest.raises(STMPWeightsError, match="not valid JSON"):
        STMP.pretrained(str(bad_json))


# ---- training data and the train-stmp command ---------------------------------------------------------------
def _write_mot17(root: Path, seq: str, rows: list, length: int) -> None:
    d = root / seq
    (d / "gt").mkdir(parents=True)
    (d / "seqinfo.ini").write_text(
        f"[Sequence]\nname={seq}\nimDir=img1\nframeRate=30\nseqLength={length}\nimWidth=1920\nimHeight=1080\nimExt=.jpg\n"
    )
    (d / "gt" / "gt.txt").write_text("".join(",".join(str(v) for v in r) + "\n" for r in rows))


def test_windows_break_at_gaps_and_filter_pedestrians(tmp_path):
    rows = []
    for f in list(range(1, 13)) + list(range(14, 24)):  # id 1: 12 frames, a gap at 13, then 10 frames
        rows.append([f, 1, 100 + 2 * f, 50, 20, 60, 1, 1, 1.0])
    for f in range(1, 24):
        rows.append([f, 2, 300, 300, 20, 60, 0, 1, 1.0])  # flag 0: ignored
        rows.append([f, 3, 500, 300, 20, 60, 1, 7, 1.0])  # class 7 (static person): ignored
    _write_mot17(tmp_path, "SEQ-01", rows, 23)
    w = train_mod.load_windows(tmp_path, "mot17", "all")
    assert len(w) == (12 - 9 + 1) + (10 - 9 + 1) == 6 and w.segments == 2
    assert w.centres.shape == (6, 9, 2) and w.sizes.shape == (6, 9, 2)
    np.testing.assert_allclose(np.diff(w.centres[:, :, 0], axis=1), 2.0)  # no window spans the gap
    np.testing.assert_allclose(w.centres[0, 0], [100 + 2 + 10, 50 + 30])
    # train half of a 23-frame sequence = frames 1..12: only the first segment, 4 windows
    assert len(train_mod.load_windows(tmp_path, "mot17", "train_half")) == 4
    x, y = train_mod.to_training_arrays(w)
    np.testing.assert_allclose(y, np.tile([2.0 / 60, 0.0], (6, 1)))
    np.testing.assert_allclose(x[:, -1, 2:4], y)  # constant velocity: last difference == target


def test_uavdt_requires_sequences(tmp_path):
    with pytest.raises(ValueError, match="--sequences is required"):
        train_mod.load_windows(tmp_path, "uavdt", "all")
    (tmp_path / "M0001_gt.txt").write_text("".join(f"{f},1,{10 + f},20,30,15,1,1,-1\n" for f in range(1, 21)))
    w = train_mod.load_windows(tmp_path, "uavdt", "all", "M0001")
    assert len(w) == 12 and w.track_names == ["M0001:1"]


def test_split_by_track_holds_out_whole_tracks():
    rng = np.random.default_rng(0)
    track = np.repeat(np.arange(30), rng.integers(5, 40, 30))
    w = train_mod.Windows(np.zeros((len(track), 9, 2)), np.ones((len(track), 9, 2)), track, [str(i) for i in range(30)], 30)
    tr, va = train_mod.split_by_track(w, 0.1, seed=0)
    assert not set(track[tr]) & set(track[va])
    assert va.sum() >= 0.1 * len(track) and va.sum() < 0.5 * len(track)
    tr2, va2 = train_mod.split_by_track(w, 0.1, seed=0)
    np.testing.assert_array_equal(va, va2)


def test_tiny_training_run_reduces_loss_and_writes_valid_card(tmp_path):
    rng = np.random.default_rng(0)
    rows = []
    for tid in range(1, 13):
        x0, y0 = rng.uniform(200, 1500), rng.uniform(200, 800)
        vx, vy = rng.normal(0, 3), rng.normal(0, 1)
        for f in range(1, 41):
            rows.append([f, tid, round(x0 + vx * f, 1), round(y0 + vy * f, 1), 40, 100, 1, 1, 1.0])
    _write_mot17(tmp_path / "gt", "SEQ-01", rows, 40)
    out = tmp_path / "w" / "tiny.pt"
    rc = train_mod.main(["--gt", str(tmp_path / "gt"), "--format", "mot17", "--split", "all", "--out", str(out),
                         "--epochs", "2", "--batch-size", "16", "--max-windows", "300", "--quiet"])
    assert rc == 0
    card = json.loads(out.with_suffix(".json").read_text())
    assert card["sha256"] == sha256_file(out)
    assert card["training"]["epochs"] == 2 and len(card["results"]["history"]) == 2
    assert card["windows"]["train"] + card["windows"]["val"] == 300 and card["windows"]["val"] >= 30
    assert card["results"]["final_train_loss"] < card["results"]["initial_train_loss"]
    assert "--epochs 2" in card["command"] and card["data"]["sequences"] == ["SEQ-01"]
    m = STMP.pretrained(str(out))
    c, s = _histories(3)
    assert np.isfinite(m.predict(c, s)).all()
    # same seed, same weights (bit for bit)
    out2 = tmp_path / "w" / "tiny2.pt"
    train_mod.main(["--gt", str(tmp_path / "gt"), "--format", "mot17", "--split", "all", "--out", str(out2),
                    "--epochs", "2", "--batch-size", "16", "--max-windows", "300", "--quiet"])
    import torch

    a = torch.load(out, weights_only=True)["state_dict"]
    b = torch.load(out2, weights_only=True)["state_dict"]
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_cli_registers_train_stmp():
    from socialtrack_plugins.cli import build_parser

    args = build_parser().parse_args(["train-stmp", "--gt", "x", "--format", "mot17", "--out", "y.pt"])
    assert args.func is not None and args.epochs == 100 and args.lr == 0.01
