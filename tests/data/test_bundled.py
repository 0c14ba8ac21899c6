"""The bundled evaluation data (benchmarks/data, installed as socialtrack_plugins.bundle): every file present with the
manifest's sha256 and counts, the MOT17 train half cut by the half rule, the UAVDT subset complete for the UAVDT
ablation's default frames. Tests marked "extra" compare with the full data in ../shared and skip without it; all
others read only what the repository ships."""
from __future__ import annotations

import csv
import hashlib
import importlib.util
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.data.bundled import (
    DANCETRACK_BUNDLED_FRAMES,
    UAVDT_BUNDLED_FRAMES,
    bundle_counts,
    bundled_root,
    dancetrack_root,
    manifest,
    mot17_root,
    mot17_split,
    uavdt_root,
)

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "data"
extra_needs_shared = pytest.mark.skipif(
    not SHARED.is_dir(), reason="extra: needs the full ../shared data (not present); the bundle itself is checked by "
    "the other tests")
# Official MOTChallenge MOT17 train sequence lengths (motchallenge.net; also the seqinfo.ini of the full data)
MOT17_LENGTHS = {"02": 600, "04": 1050, "05": 837, "09": 525, "10": 654, "11": 900, "13": 750}
IDENTITY = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]


def _seq_length(folder: Path) -> int:
    for line in (folder / "seqinfo.ini").read_text().splitlines():
        if line.startswith("seqLength="):
            return int(line.split("=")[1])
    raise AssertionError(f"{folder}: no seqLength")


def _rows(path: Path, delimiter=",") -> np.ndarray:
    return np.loadtxt(path, delimiter=delimiter, ndmin=2) if path.stat().st_size else np.zeros((0, 9))


def test_bundle_resolves_through_importlib_resources():
    spec = importlib.util.find_spec("socialtrack_plugins.bundle")
    assert spec is not None, "socialtrack_plugins.bundle is not importable: reinstall (pip install -e .)"
    assert bundled_root() == Path(spec.origin).parent
    assert mot17_root() == bundled_root() / "MOT17"


def test_every_file_matches_the_manifest_and_no_file_is_unlisted():
    root = bundled_root()
    listed = manifest()
    on_disk = {p.relative_to(root).as_posix() for d in ("MOT17", "UAVDT", "DanceTrack")
               for p in (root / d).rglob("*") if p.is_file()}
    assert on_disk == set(listed)
    counts = bundle_counts()
    assert set(counts) == set(listed)
    for rel, digest in listed.items():
        data = (root / rel).read_bytes()
        assert hashlib.sha256(data).hexdigest() == digest, rel
        assert (data.count(b"\n"), len(data)) == counts[rel], rel


def _halves(seq: str):
    """(N, h = N//2 + 1, sequence name, bundled train-half paths, bundled val-half paths)."""
    n = MOT17_LENGTHS[seq]
    return n, n // 2 + 1, f"MOT17-{seq}-FRCNN", mot17_split("train-half"), mot17_split("val-half")


@pytest.mark.parametrize("seq", sorted(MOT17_LENGTHS))
def test_mot17_train_half_is_frames_1_to_half_and_val_half_the_rest(seq):
    n, h, name, train, val = _halves(seq)
    assert _seq_length(train.gt / name) == h
    assert _seq_length(val.gt / name) == n - h
    gt = _rows(train.gt / name / "gt" / "gt.txt")
    assert set(np.unique(gt[:, 0]).astype(int)) == set(range(1, h + 1))  # every frame, never a val-half frame
    dets = _rows(train.detections / f"MOT17-{seq}.txt")
    assert dets.shape[1] == 10 and (dets[:, 7:] == -1).all()  # frame,idx,x,y,w,h,score,-1,-1,-1 as the val files
    assert set(np.unique(dets[:, 0]).astype(int)) == set(range(1, h + 1))
    assert dets[:, 6].min() >= 0.1
    for gmc_dir, length in ((train.gmc, h), (val.gmc, n - h)):
        g = _rows(gmc_dir / f"GMC-MOT17-{seq}.txt", delimiter=None)
        assert g.shape == (length, 7)
        np.testing.assert_array_equal(g[:, 0], np.arange(length))  # line i = frame i+1 of its half
        assert g[0, 1:].tolist() == IDENTITY
    assert name in train.seqmap.read_text().split()


@extra_needs_shared
@pytest.mark.parametrize("seq", sorted(MOT17_LENGTHS))
def test_extra_mot17_halves_partition_the_full_data(seq):
    n, h, name, train, val = _halves(seq)
    full = _rows(SHARED / "MOT17" / "train" / name / "gt" / "gt.txt")
    tr = _rows(train.gt / name / "gt" / "gt.txt")
    va = _rows(val.gt / name / "gt" / "gt.txt")
    assert len(tr) + len(va) == len(full)
    key = np.lexsort((full[:, 1], full[:, 0]))
    both = np.concatenate([tr, va + np.r_[h, np.zeros(8)]])
    np.testing.assert_allclose(both[np.lexsort((both[:, 1], both[:, 0]))], full[key], rtol=0, atol=5e-6)
    dets = _rows(SHARED / "MOT17" / "detections" / "yolox_x_ablation" / f"MOT17-{seq}.txt")
    ref = dets[(dets[:, 0] <= h) & (dets[:, 6] >= 0.1)]
    np.testing.assert_array_equal(_rows(train.detections / f"MOT17-{seq}.txt"), ref)
    gmc = _rows(SHARED / "MOT17" / "gmc" / "MOTChallenge" / f"GMC-MOT17-{seq}.txt", delimiter=None)
    np.testing.assert_array_equal(_rows(train.gmc / f"GMC-MOT17-{seq}.txt", delimiter=None), gmc[:h])


def test_bundled_mot17_val_half_loads():
    from socialtrack_plugins.evaluation.datasets import load_mot17

    (seq,) = load_mot17(mot17_root(), sequences=["MOT17-09-FRCNN"])
    assert seq.length == 262 and seq.warps.shape == (262, 2, 3)
    assert seq.detections[:, 0].min() == 1 and seq.detections[:, 0].max() == 262


def _uavdt_lists():
    root = uavdt_root()
    with open(root / "sequences.csv", newline="") as fh:
        table = {r["sequence"]: r for r in csv.DictReader(fh)}
    return root, (root / "test.txt").read_text().split(), (root / "train.txt").read_text().split(), table


def test_uavdt_subset_covers_the_ablations_default_frames():
    from socialtrack_plugins.evaluation.uavdt import SimulatorParams

    assert SimulatorParams().max_frames <= UAVDT_BUNDLED_FRAMES
    root, test, train, table = _uavdt_lists()
    assert len(test) == 20 and {table[s]["split"] for s in test} == {"test"}
    assert len(train) == 10 and {table[s]["split"] for s in train} == {"train"}
    gt_dir = root / "UAV-benchmark-MOTD_v1.0" / "GT"
    for s in test + train:
        full_len = int(table[s]["max_frame_in_gt_whole"])
        whole = _rows(gt_dir / f"{s}_gt_whole.txt")
        # the loader takes the length from gt_whole's last frame: the cut keeps it equal to min(full, 300)
        assert int(whole[:, 0].max()) == min(full_len, UAVDT_BUNDLED_FRAMES), s
        for suffix in ("_gt.txt", "_gt_ignore.txt"):
            rows = _rows(gt_dir / f"{s}{suffix}")
            assert not len(rows) or rows[:, 0].max() <= UAVDT_BUNDLED_FRAMES


def test_uavdt_ablation_loader_runs_on_the_bundle(tmp_path):
    from socialtrack_plugins.evaluation.uavdt import load_uavdt_simulated

    seqs = load_uavdt_simulated(uavdt_root(), tmp_path, sequences=["M0203", "M1401"])
    assert [s.length for s in seqs] == [300, 300]
    assert all(len(s.detections) and s.detections[:, 0].max() <= 300 for s in seqs)


@extra_needs_shared
def test_extra_uavdt_bundle_gives_the_same_sequences_as_the_full_data(tmp_path):
    from socialtrack_plugins.evaluation.uavdt import load_uavdt_simulated

    _, test, train, _ = _uavdt_lists()
    for split, names in (("test", test), ("train", train)):
        ours = load_uavdt_simulated(uavdt_root(), tmp_path / "bundle", sequences=names, split=split)
        ref = load_uavdt_simulated(SHARED / "UAVDT", tmp_path / "full", sequences=names, split=split)
        for a, b in zip(ours, ref):
            assert (a.name, a.length) == (b.name, b.length)
            np.testing.assert_array_equal(a.detections, b.detections)
            np.testing.assert_array_equal(a.ignore_regions, b.ignore_regions)
            assert (tmp_path / "bundle" / a.name / "gt" / "gt.txt").read_bytes() == \
                (tmp_path / "full" / a.name / "gt" / "gt.txt").read_bytes()


def test_dancetrack_subset_is_cut_consistently():
    root = dancetrack_root()
    seqs = (root / "train_seqmap.txt").read_text().split()[1:]
    assert len(seqs) == 5 and sorted(p.name for p in (root / "train").iterdir()) == seqs
    for s in seqs:
        length = _seq_length(root / "train" / s)
        gt = _rows(root / "train" / s / "gt" / "gt.txt")
        assert length == DANCETRACK_BUNDLED_FRAMES
        assert set(np.unique(gt[:, 0]).astype(int)) <= set(range(1, length + 1))
        assert gt[:, 0].max() == length


@extra_needs_shared
def test_extra_dancetrack_rows_are_the_first_frames_of_the_full_gt():
    root = dancetrack_root()
    for s in (root / "train_seqmap.txt").read_text().split()[1:]:
        full = _rows(SHARED / "DanceTrack" / "train" / s / "gt" / "gt.txt")
        np.testing.assert_array_equal(_rows(root / "train" / s / "gt" / "gt.txt"),
                                      full[full[:, 0] <= DANCETRACK_BUNDLED_FRAMES])


def test_wheel_carries_every_bundled_file(tmp_path):
    pytest.importorskip("build")
    subprocess.run([sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(tmp_path), str(ROOT)],
                   check=True, capture_output=True, cwd=tmp_path)
    (path,) = tmp_path.glob("socialtrack_plugins-*.whl")
    with zipfile.ZipFile(path) as whl:
        names = set(whl.namelist())
        for rel, digest in manifest().items():
            member = f"socialtrack_plugins/bundle/{rel}"
            assert member in names, member
            assert hashlib.sha256(whl.read(member)).hexdigest() == digest, member
        for extra in ("__init__.py", "README.md", "MANIFEST.sha256", "BUNDLE.csv"):
            assert f"socialtrack_plugins/bundle/{extra}" in names
        assert "socialtrack_plugins/data/bundled.py" in names
