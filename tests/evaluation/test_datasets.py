"""Evaluation datasets on the bundled data: MOT17 halves, any MOTChallenge folder, simulated detections."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from socialtrack_plugins.data.bundled import dancetrack_root, mot17_root
from socialtrack_plugins.data.mot import MOT17_VAL_SEQUENCES, read_seqinfo
from socialtrack_plugins.evaluation.datasets import load_mot17, load_mot_folder
from socialtrack_plugins.evaluation.simulator import SimulatorParams, simulate

# official MOT17 train lengths (MOTChallenge seqinfo), independent of the bundle
FULL_LENGTH = {"MOT17-02": 600, "MOT17-04": 1050, "MOT17-05": 837, "MOT17-09": 525, "MOT17-10": 654,
               "MOT17-11": 900, "MOT17-13": 750}


def test_train_half_is_the_first_half_of_each_sequence():
    seqs = load_mot17(split="train-half")
    assert [s.name for s in seqs] == list(MOT17_VAL_SEQUENCES)
    for s in seqs:
        n = FULL_LENGTH[s.name[:8]]
        assert s.length == n // 2 + 1
        assert s.detections[:, 0].min() >= 1 and s.detections[:, 0].max() <= s.length
        assert s.warps is not None and s.warps.shape == (s.length, 2, 3)
        assert s.gt_folder.name == "train_half"


def test_val_half_is_the_default_split_and_unknown_splits_are_refused():
    assert [s.gt_folder.name for s in load_mot17(sequences=["MOT17-09-FRCNN"])] == ["val_half"]
    with pytest.raises(ValueError, match="unknown MOT17 split 'val'"):
        load_mot17(split="val")
    with pytest.raises(ValueError, match="unknown MOT17 sequence"):
        load_mot17(sequences=["MOT17-03-FRCNN"])


def _motchallenge_copy(tmp_path, seq="MOT17-09-FRCNN", split="val_half"):
    """A MOTChallenge-layout folder made from the bundle: gt/gt.txt, seqinfo.ini and det/det.txt (id column -1)."""
    src = mot17_root()
    root = tmp_path / "mot"
    shutil.copytree(src / split / seq, root / seq)
    det_sub = {"val_half": "yolox_x_ablation_valhalf", "train_half": "yolox_x_ablation_trainhalf"}[split]
    lines = (src / "detections" / det_sub / f"{seq[:8]}.txt").read_text().splitlines()
    (root / seq / "det").mkdir()
    # MOTChallenge det.txt: the same rows with -1 in the id column
    (root / seq / "det" / "det.txt").write_text(
        "".join(",".join([p[0], "-1", *p[2:]]) + "\n" for p in (ln.split(",") for ln in lines if ln)))
    gmc = tmp_path / "gmc"
    gmc.mkdir()
    gmc_sub = {"val_half": "MOT17_ablation", "train_half": "MOT17_trainhalf"}[split]
    shutil.copy(src / "gmc" / gmc_sub / f"GMC-{seq[:8]}.txt", gmc)
    return root, gmc


def test_a_motchallenge_folder_gives_the_same_sequence_as_the_mot17_path(tmp_path):
    root, gmc = _motchallenge_copy(tmp_path)
    (ref,) = load_mot17(sequences=["MOT17-09-FRCNN"])
    (seq,) = load_mot_folder(root, gmc=gmc)
    assert (seq.name, seq.length, seq.frame_rate, seq.width, seq.height) == (
        ref.name, ref.length, ref.frame_rate, ref.width, ref.height)
    np.testing.assert_array_equal(seq.detections[:, [0, 2, 3, 4, 5, 6]], ref.detections[:, [0, 2, 3, 4, 5, 6]])
    np.testing.assert_array_equal(seq.warps, ref.warps)
    (no_cmc,) = load_mot_folder(root)
    assert no_cmc.warps is None


def test_motchallenge_folder_errors_name_the_file_and_line(tmp_path):
    root, _ = _motchallenge_copy(tmp_path)
    det = root / "MOT17-09-FRCNN" / "det" / "det.txt"
    lines = det.read_text().splitlines()
    lines[4] = "5,-1,10,20,abc,40,0.9,-1,-1,-1"
    det.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"det\.txt:5 "):
        load_mot_folder(root)
    lines[4] = "5,-1,10,20,0,40,0.9,-1,-1,-1"
    det.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"row 5: detection box with w or h <= 0"):
        load_mot_folder(root)
    det.unlink()
    with pytest.raises(FileNotFoundError, match="--simulate-dets"):
        load_mot_folder(root)
    with pytest.raises(FileNotFoundError, match="no sequence folder"):
        load_mot_folder(tmp_path)
    with pytest.raises(FileNotFoundError, match="not a folder"):
        load_mot_folder(root, dets=tmp_path / "nope")


def test_dancetrack_with_simulated_detections_is_seeded_and_calibrated():
    root = dancetrack_root() / "train"
    p = SimulatorParams.preset("dancetrack")
    a = load_mot_folder(root, simulate=p)
    b = load_mot_folder(root, simulate=p)
    c = load_mot_folder(root, simulate=p.replace(seed=1))
    assert len(a) >= 3
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.detections, y.detections)
    assert any(len(x.detections) != len(z.detections) or not np.array_equal(x.detections, z.detections)
               for x, z in zip(a, c))
    # the calibration targets a detector with about 1 false positive per frame: far fewer boxes than UAVDT's preset
    uav = load_mot_folder(root, simulate=SimulatorParams.preset("uavdt"))
    n_dance = sum(len(s.detections) for s in a)
    n_uav = sum(len(s.detections) for s in uav)
    assert n_dance < n_uav


def test_simulator_survives_a_box_larger_than_the_image():
    gt = np.array([[f, 1, -50.0, -20.0, 900.0, 700.0] for f in range(1, 11)])  # larger than 640 x 480
    d = simulate(gt, None, 10, SimulatorParams.preset("uavdt", fp_rate=5.0, clutter_per_seq=0), "big", width=640,
                 height=480)
    assert len(d) and np.isfinite(d).all()
    fp = d[(d[:, 4] == 640) & (d[:, 5] == 480)]  # false positives: the GT size clipped to the image
    assert len(fp) >= 10
    assert (fp[:, 2] >= 0).all() and (fp[:, 2] + fp[:, 4] <= 640 + 1e-9).all()


def test_unknown_simulator_preset_is_refused():
    with pytest.raises(ValueError, match="unknown simulator preset 'mot20'"):
        SimulatorParams.preset("mot20")


def test_dancetrack_bundle_seqinfo_matches_its_frames():
    root = dancetrack_root() / "train"
    for seq in sorted(p for p in root.iterdir() if p.is_dir()):
        info = read_seqinfo(seq)
        gt = np.loadtxt(seq / "gt" / "gt.txt", delimiter=",", ndmin=2)
        assert gt[:, 0].max() <= info.length


def test_ablation_on_a_motchallenge_folder_matches_the_mot17_path_digit_for_digit(tmp_path):
    pytest.importorskip("boxmot")
    pytest.importorskip("trackeval")
    import json

    from socialtrack_plugins.cli import main

    root, gmc = _motchallenge_copy(tmp_path)
    common = ["ablation", "--sequences", "MOT17-09-FRCNN", "--frames", "60", "--rows", "baseline,full",
              "--workers", "1", "--no-progress", "--no-idsw-analysis"]
    assert main([*common, "--out", str(tmp_path / "a"), "--name", "ref"]) == 0
    assert main([*common, "--dataset", "mot", "--data", str(root), "--gmc", str(gmc), "--out", str(tmp_path / "b"),
                 "--name", "mot"]) == 0
    ref = json.loads((tmp_path / "a" / "ref.json").read_text())
    got = json.loads((tmp_path / "b" / "mot.json").read_text())

    def metrics(doc):
        return {(t, r["row"]["key"] if isinstance(r["row"], dict) else r["row"]): r["summary"]
                for t, rows in doc["trackers"].items() for r in rows}

    assert metrics(got) == metrics(ref)
    assert len(metrics(ref)) == 4


def test_degrade_drops_jitters_and_adds_false_positives_seeded():
    from socialtrack_plugins.evaluation.simulator import DegradeParams, degrade

    (seq,) = load_mot17(sequences=["MOT17-09-FRCNN"], split="train-half")
    p = DegradeParams(seed=3)
    a = degrade(seq.detections, p, seq.name, seq.width, seq.height)
    np.testing.assert_array_equal(a, degrade(seq.detections, p, seq.name, seq.width, seq.height))
    n = len(seq.detections)
    kept_share = (len(a) - 0) / n
    # 10 % dropped, about 4 % added: between the two for any reasonable sample (n is several thousand)
    assert 0.88 < kept_share < 0.99
    assert a[:, 0].min() >= 1 and a[:, 0].max() <= seq.length and np.isfinite(a).all()
    assert (a[:, 4] > 1).all() and (a[:, 5] > 1).all() and (a[:, 6] >= 0.1).all()
    # nothing changes with every knob at zero
    z = degrade(seq.detections, DegradeParams(drop=0, jitter_centre=0, jitter_size=0, fp_fraction=0),
                seq.name, seq.width, seq.height)
    np.testing.assert_allclose(z[:, 2:7], seq.detections[np.lexsort((-seq.detections[:, 6], seq.detections[:, 0]))][:, 2:7])
    with pytest.raises(ValueError, match="drop must be in"):
        DegradeParams(drop=1.5)


def test_degrade_dets_is_refused_on_the_val_half(tmp_path):
    from socialtrack_plugins.cli import main

    assert main(["ablation", "--degrade-dets", "--frames", "5", "--sequences", "MOT17-09-FRCNN",
                 "--out", str(tmp_path / "o")]) == 2


@pytest.mark.parametrize("flag, model", [([], "iid"), (["correlated"], "correlated")])
def test_degrade_dets_takes_a_model_and_stamps_it(tmp_path, flag, model):
    import json

    from socialtrack_plugins.cli import main

    out = tmp_path / "o"
    assert main(["ablation", "--split", "train-half", "--degrade-dets", *flag, "--frames", "8", "--sequences",
                 "MOT17-09-FRCNN", "--rows", "baseline", "--trackers", "bytetrack", "--no-idsw-analysis",
                 "--no-progress", "--out", str(out)]) == 0
    (doc,) = [json.loads(p.read_text()) for p in out.rglob("*.json")]
    meta = json.dumps(doc)
    assert f'"model": "{model}"' in meta and ('"drop_persistence": 0.92' in meta) == (model == "correlated")
    assert f"{model}" in "".join(p.read_text() for p in out.rglob("*.md"))


# ---- issue 31 item 10: every file of a MOTChallenge folder checked before any job, errors as <file>:<line>: -----
SEQINFO = "[Sequence]\nname={name}\nimDir=img1\nframeRate=30\nseqLength=10\nimWidth=640\nimHeight=480\nimExt=.jpg\n"


def _tiny_mot(tmp_path, names=("SEQ-A", "SEQ-B")):
    """A small MOTChallenge folder: 10 frames, two objects, MOT17-format gt.txt and det.txt."""
    root = tmp_path / "tiny"
    for name in names:
        seq = root / name
        (seq / "gt").mkdir(parents=True)
        (seq / "det").mkdir()
        (seq / "seqinfo.ini").write_text(SEQINFO.format(name=name))
        gt = [f"{f},{i},{10 + 5 * f + 100 * i},50,40,80,1,1,1.0" for f in range(1, 11) for i in (1, 2)]
        (seq / "gt" / "gt.txt").write_text("\n".join(gt) + "\n")
        det = [f"{f},-1,{10 + 5 * f + 100 * i},50,40,80,0.9,-1,-1,-1" for f in range(1, 11) for i in (1, 2)]
        (seq / "det" / "det.txt").write_text("\n".join(det) + "\n")
    return root


def _edit_line(path, lineno, text):
    lines = path.read_text().splitlines()
    lines[lineno - 1] = text
    path.write_text("\n".join(lines) + "\n")


def test_tiny_folder_loads(tmp_path):
    seqs = load_mot_folder(_tiny_mot(tmp_path))
    assert [s.name for s in seqs] == ["SEQ-A", "SEQ-B"] and all(len(s.detections) == 20 for s in seqs)


@pytest.mark.parametrize("score", ["1.7", "-0.2"])
def test_a_detection_score_outside_0_1_is_refused_naming_file_and_line(tmp_path, score):
    root = _tiny_mot(tmp_path)
    det = root / "SEQ-B" / "det" / "det.txt"
    lines = det.read_text().splitlines()
    lines.insert(2, "")  # a blank line: the error names the file's line, not the row
    lines[6] = f"3,-1,20,50,40,80,{score},-1,-1,-1"
    det.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=rf"det/det\.txt:7: detection score {score} outside \[0, 1\]"):
        load_mot_folder(root)
    # the same check on a --dets folder
    dets = tmp_path / "dets"
    dets.mkdir()
    for name in ("SEQ-A", "SEQ-B"):
        (dets / f"{name}.txt").write_text((root / name / "det" / "det.txt").read_text())
    with pytest.raises(ValueError, match=rf"SEQ-B\.txt:7: detection score {score} outside \[0, 1\]"):
        load_mot_folder(root, dets=dets)


def test_a_duplicate_frame_id_in_gt_is_refused_naming_both_lines(tmp_path):
    root = _tiny_mot(tmp_path)
    gt = root / "SEQ-A" / "gt" / "gt.txt"
    _edit_line(gt, 9, "5,1,300,50,40,80,1,1,1.0")  # line 9 is frame 5 id 1 ... line 10 is frame 5 id 2
    _edit_line(gt, 10, "5,1,400,50,40,80,1,1,1.0")
    with pytest.raises(ValueError, match=r"gt/gt\.txt:10: duplicate \(frame, id\) = \(5, 1\) \(also on line 9\)"):
        load_mot_folder(root)


@pytest.mark.parametrize("content, needle", [
    ("", r"gt/gt\.txt: empty"),
    ("1,1,10,50,40,80\n2,1,12,50,40,80\n", r"gt/gt\.txt:1: 6 columns; TrackEval needs at least 8"),
    ("1,1,10,50,40,80,1,1,1\n2,1,12,50,40,80,1,99,1\n", r"gt/gt\.txt:2: class 99"),
])
def test_gt_that_trackeval_would_refuse_is_refused_by_the_loader(tmp_path, content, needle):
    root = _tiny_mot(tmp_path)
    (root / "SEQ-B" / "gt" / "gt.txt").write_text(content)
    with pytest.raises(ValueError, match=needle):
        load_mot_folder(root)
    with pytest.raises(ValueError, match=needle):  # also with simulated detections (the GT is scored all the same)
        load_mot_folder(root, simulate=SimulatorParams.preset("uavdt"))


def test_a_sequence_folder_without_seqinfo_is_refused_not_skipped(tmp_path):
    root = _tiny_mot(tmp_path)
    (root / "SEQ-B" / "seqinfo.ini").unlink()
    with pytest.raises(FileNotFoundError, match=r"SEQ-B/seqinfo\.ini: missing"):
        load_mot_folder(root)
    assert [s.name for s in load_mot_folder(root, sequences=["SEQ-A"])] == ["SEQ-A"]  # not selected: not read
    with pytest.raises(FileNotFoundError, match=r"SEQ-B/seqinfo\.ini: missing"):
        load_mot_folder(root, sequences=["SEQ-B"])
    (root / "notes").mkdir()  # a folder with no sequence layout in it is not a sequence
    (root / "SEQ-B" / "seqinfo.ini").write_text(SEQINFO.format(name="SEQ-B"))
    assert len(load_mot_folder(root)) == 2


@pytest.mark.parametrize("text, needle", [
    ("[Seq]\nname=SEQ-A\n", r"seqinfo\.ini: no \[Sequence\] section"),
    ("name=SEQ-A\nseqLength=10\n", r"seqinfo\.ini:1: "),
    (SEQINFO.format(name="SEQ-A") + "seqLength=12\n", r"seqinfo\.ini:9: duplicate key 'seqlength' in \[Sequence\]"),
    (SEQINFO.format(name="SEQ-A").replace("seqLength=10", "seqLength=ten"), r"seqinfo\.ini:5: seqLength"),
    (SEQINFO.format(name="SEQ-A").replace("seqLength=10\n", ""), r"seqinfo\.ini:1: \[Sequence\] has no seqLength"),
    (SEQINFO.format(name="SEQ-A").replace("seqLength=10", "seqLength=0"), r"seqinfo\.ini:5: seqLength"),
])
def test_a_malformed_seqinfo_is_refused_naming_file_and_line(tmp_path, text, needle):
    root = _tiny_mot(tmp_path)
    (root / "SEQ-A" / "seqinfo.ini").write_text(text)
    with pytest.raises(ValueError, match=needle):
        load_mot_folder(root)


def test_gmc_file_names_of_botsort_for_dancetrack(tmp_path):
    """``--gmc`` finds ``GMC-<seq>.txt``, the detector-less MOT17 name and BoT-SORT's hyphenated DanceTrack name."""
    from socialtrack_plugins.evaluation.datasets import _gmc_file

    for f in ("GMC-dancetrack-0005.txt", "GMC-MOT17-02.txt", "GMC-seqA.txt"):
        (tmp_path / f).write_text("")
    assert _gmc_file(tmp_path, "dancetrack0005") == tmp_path / "GMC-dancetrack-0005.txt"
    assert _gmc_file(tmp_path, "MOT17-02-FRCNN") == tmp_path / "GMC-MOT17-02.txt"
    assert _gmc_file(tmp_path, "seqA") == tmp_path / "GMC-seqA.txt"
    assert _gmc_file(tmp_path, "dancetrack0010") is None
