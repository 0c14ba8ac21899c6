"""Rebuild the bundled evaluation data in ``benchmarks/data`` from the project's shared data (see its README.md).

    python benchmarks/make_bundle.py [--src ../shared/data]

``--src`` is the folder holding ``MOT17/``, ``UAVDT/`` and ``DanceTrack/`` (relative paths are taken from the
current directory; the default is ``../shared/data`` beside the repository). Every kept line is copied verbatim
(line endings included); only whole lines are dropped, except for ``seqLength`` in the cut ``seqinfo.ini`` files.
What it writes under ``benchmarks/data`` (and nothing else):

MOT17, for each of the 7 train sequences (N frames, half point ``h = N // 2 + 1``):

* ``MOT17/val_half/<seq>/{gt/gt.txt, seqinfo.ini}``: the curated half-val GT (frames h+1..N renumbered from 1),
  copied byte for byte.
* ``MOT17/detections/yolox_x_ablation_valhalf/MOT17-XX.txt``: YOLOX-X ablation detections of frames h+1..N,
  renumbered ``new = old - h``, only the rows with score >= 0.1 (no protocol used here reads the others; every frame
  keeps at least one row, checked).
* ``MOT17/gmc/MOT17_ablation/GMC-MOT17-XX.txt``: BoT-SORT's val-half camera-motion file, copied (checked: line 0 is
  the identity, line k >= 1 equals line k + h of the full-sequence file).
* ``MOT17/train_half/<seq>/{gt/gt.txt, seqinfo.ini}``: the GT rows of frames 1..h of the full GT (frames unchanged)
  and the full seqinfo with ``seqLength=h``.
* ``MOT17/detections/yolox_x_ablation_trainhalf/MOT17-XX.txt``: detections of frames 1..h, frames unchanged, score
  >= 0.1 (every frame keeps a row, checked).
* ``MOT17/gmc/MOT17_trainhalf/GMC-MOT17-XX.txt``: the first h lines of the full-sequence GMC file (line i = frame i+1,
  line 0 the identity: the same convention as the val-half file, whose sequence also starts at its line 0).
* ``MOT17/seqmaps/MOT17-{val_half,train_half}.txt``: TrackEval seqmaps.

UAVDT (what ``socialtrack ablation --dataset uavdt`` reads, cut to the frames it evaluates):

* ``UAVDT/UAV-benchmark-MOTD_v1.0/GT/M*_{gt,gt_whole,gt_ignore}.txt``: the rows of frames 1..300 (the simulator's
  default ``max_frames``) of the 20 test sequences and of every third train sequence (10 of 30).
* ``UAVDT/test.txt`` (copied), ``UAVDT/train.txt`` (the bundled train sequences only), ``UAVDT/sequences.csv``
  (copied: full per-sequence counts of all 50 sequences).

DanceTrack (train split, GT only): every eighth train sequence (5 of 40), frames 1..300:
``DanceTrack/train/<seq>/{gt/gt.txt, seqinfo.ini}`` (``seqLength`` cut to match) and ``DanceTrack/train_seqmap.txt``.

Then ``MANIFEST.sha256`` (``sha256sum -c`` format) and ``BUNDLE.csv`` (path, lines, bytes) over every written file.
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import io
import re
import shutil
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DST = REPO / "benchmarks" / "data"
MOT17_SEQS = ("02", "04", "05", "09", "10", "11", "13")
MIN_SCORE = 0.1
UAVDT_FRAMES = 300
UAVDT_TRAIN_EVERY = 3
DANCE_FRAMES = 300
DANCE_EVERY = 8


def _lines(path: Path) -> list[str]:
    """Lines of ``path`` with their endings (the last one given a newline if it has none); empty lines dropped."""
    out = []
    for ln in path.read_bytes().decode("utf-8").splitlines(keepends=True):
        if ln.strip():
            out.append(ln if ln.endswith("\n") else ln + "\n")
    return out


def _frame(line: str) -> int:
    return int(float(line.replace("\t", ",").split(",")[0]))


def _write(path: Path, lines: list[str], written: list[Path]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes("".join(lines).encode("utf-8"))
    written.append(path)


def _copy(src: Path, dst: Path, written: list[Path]) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src, dst)
    written.append(dst)


def _seq_length(seqinfo: Path) -> int:
    for line in _lines(seqinfo):
        if line.startswith("seqLength="):
            return int(line.split("=", 1)[1])
    raise ValueError(f"{seqinfo}: no seqLength")


def _cut_seqinfo(seqinfo: Path, length: int) -> list[str]:
    raw = seqinfo.read_bytes().decode("utf-8")
    out, n = re.subn(r"^seqLength=\d+", f"seqLength={length}", raw, flags=re.M)
    if n != 1:
        raise ValueError(f"{seqinfo}: expected one seqLength line")
    return [out]


def _dets(path: Path, keep_frame, renumber: int, n_frames: int, name: str) -> list[str]:
    kept, frames = [], set()
    for line in _lines(path):
        cols = line.rstrip("\r\n").split(",")
        f = _frame(line)
        if not keep_frame(f) or float(cols[6]) < MIN_SCORE:
            continue
        cols[0] = str(f - renumber)
        kept.append(",".join(cols) + "\n")
        frames.add(f - renumber)
    if frames != set(range(1, n_frames + 1)):
        raise ValueError(f"{name}: some frame has no detection with score >= {MIN_SCORE}")
    return kept


def _gmc_values(line: str) -> list[float]:
    return [float(v) for v in line.split()[1:]]


def mot17(src: Path, dst: Path, written: list[Path]) -> None:
    for s in MOT17_SEQS:
        name = f"MOT17-{s}-FRCNN"
        for rel in (f"val_half/{name}/gt/gt.txt", f"val_half/{name}/seqinfo.ini", f"gmc/MOT17_ablation/GMC-MOT17-{s}.txt"):
            _copy(src / rel, dst / rel, written)
        n_full = _seq_length(src / "train" / name / "seqinfo.ini")
        n_val = _seq_length(src / "val_half" / name / "seqinfo.ini")
        h = n_full // 2 + 1
        if n_full - h != n_val:
            raise ValueError(f"{name}: val length {n_val} != {n_full} - {h}")
        det_src = src / "detections" / "yolox_x_ablation" / f"MOT17-{s}.txt"
        _write(dst / "detections" / "yolox_x_ablation_valhalf" / f"MOT17-{s}.txt",
               _dets(det_src, lambda f: f > h, h, n_val, name), written)
        _write(dst / "detections" / "yolox_x_ablation_trainhalf" / f"MOT17-{s}.txt",
               _dets(det_src, lambda f: f <= h, 0, h, name), written)
        # train-half GT: frames 1..h of the full GT, verbatim
        gt = [ln for ln in _lines(src / "train" / name / "gt" / "gt.txt") if _frame(ln) <= h]
        if {_frame(ln) for ln in gt} != set(range(1, h + 1)):
            raise ValueError(f"{name}: train-half GT does not cover frames 1..{h}")
        _write(dst / "train_half" / name / "gt" / "gt.txt", gt, written)
        _write(dst / "train_half" / name / "seqinfo.ini", _cut_seqinfo(src / "train" / name / "seqinfo.ini", h),
               written)
        # GMC: check the val-half convention, then cut the full file the same way for the train half
        full = _lines(src / "gmc" / "MOTChallenge" / f"GMC-MOT17-{s}.txt")
        val = _lines(src / "gmc" / "MOT17_ablation" / f"GMC-MOT17-{s}.txt")
        identity = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
        if len(full) != n_full or len(val) != n_val:
            raise ValueError(f"{name}: GMC files have {len(full)} / {len(val)} lines for {n_full} / {n_val} frames")
        if _gmc_values(full[0]) != identity or _gmc_values(val[0]) != identity:
            raise ValueError(f"{name}: GMC line 0 is not the identity")
        if any(_gmc_values(val[k]) != _gmc_values(full[k + h]) for k in range(1, n_val)):
            raise ValueError(f"{name}: val-half GMC line k != full line k + {h}")
        if [int(ln.split()[0]) for ln in full[:h]] != list(range(h)):
            raise ValueError(f"{name}: full GMC frame column is not 0..N-1")
        _write(dst / "gmc" / "MOT17_trainhalf" / f"GMC-MOT17-{s}.txt", full[:h], written)
    _copy(src / "seqmaps" / "MOT17-val_half.txt", dst / "seqmaps" / "MOT17-val_half.txt", written)
    _write(dst / "seqmaps" / "MOT17-train_half.txt", ["name\n"] + [f"MOT17-{s}-FRCNN\n" for s in MOT17_SEQS], written)


def uavdt(src: Path, dst: Path, written: list[Path]) -> None:
    test = (src / "test.txt").read_text().split()
    train = sorted((src / "train.txt").read_text().split())[::UAVDT_TRAIN_EVERY]
    gt_src, gt_dst = src / "UAV-benchmark-MOTD_v1.0" / "GT", dst / "UAV-benchmark-MOTD_v1.0" / "GT"
    for name in test + train:
        for suffix in ("_gt.txt", "_gt_whole.txt", "_gt_ignore.txt"):
            lines = _lines(gt_src / f"{name}{suffix}")
            kept = [ln for ln in lines if _frame(ln) <= UAVDT_FRAMES]
            if suffix == "_gt_whole.txt":
                # the loader takes the sequence length from the last frame of gt_whole: the cut must keep it
                full_len = max(_frame(ln) for ln in lines)
                if max(_frame(ln) for ln in kept) != min(full_len, UAVDT_FRAMES):
                    raise ValueError(f"{name}: frame {min(full_len, UAVDT_FRAMES)} has no gt_whole row")
            _write(gt_dst / f"{name}{suffix}", kept, written)
    _copy(src / "test.txt", dst / "test.txt", written)
    _write(dst / "train.txt", [f"{n}\n" for n in train], written)
    _copy(src / "sequences.csv", dst / "sequences.csv", written)


def dancetrack(src: Path, dst: Path, written: list[Path]) -> None:
    seqs = sorted(p.name for p in (src / "train").iterdir() if p.is_dir())[::DANCE_EVERY]
    for name in seqs:
        n = _seq_length(src / "train" / name / "seqinfo.ini")
        length = min(n, DANCE_FRAMES)
        gt = [ln for ln in _lines(src / "train" / name / "gt" / "gt.txt") if _frame(ln) <= length]
        _write(dst / "train" / name / "gt" / "gt.txt", gt, written)
        _write(dst / "train" / name / "seqinfo.ini", _cut_seqinfo(src / "train" / name / "seqinfo.ini", length),
               written)
    _write(dst / "train_seqmap.txt", ["name\n"] + [f"{n}\n" for n in seqs], written)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--src", type=Path, default=REPO.parent / "shared" / "data")
    src: Path = ap.parse_args().src
    written: list[Path] = []
    sizes = {}
    for label, fn in (("MOT17", mot17), ("UAVDT", uavdt), ("DanceTrack", dancetrack)):
        start = len(written)
        fn(src / label, DST / label, written)
        sizes[label] = sum(p.stat().st_size for p in written[start:])
    if len(set(written)) != len(written):
        raise RuntimeError("a file was written twice")
    ordered = sorted(written)
    rel = [p.relative_to(DST).as_posix() for p in ordered]
    (DST / "MANIFEST.sha256").write_text(
        "".join(f"{hashlib.sha256(p.read_bytes()).hexdigest()}  {r}\n" for p, r in zip(ordered, rel)))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["path", "lines", "bytes"])
    for p, r in zip(ordered, rel):
        data = p.read_bytes()
        w.writerow([r, data.count(b"\n"), len(data)])
    (DST / "BUNDLE.csv").write_text(buf.getvalue())
    for label, size in sizes.items():
        print(f"{label}: {size / 2**20:.2f} MiB")
    print(f"wrote {len(written)} files, {sum(sizes.values()) / 2**20:.2f} MiB under {DST.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
