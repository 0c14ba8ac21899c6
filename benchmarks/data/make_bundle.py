"""Rebuild the bundled MOT17 half-val data in this folder from ``../shared/data/MOT17`` (see README.md here).

    python benchmarks/data/make_bundle.py [--src ../shared/data/MOT17]

What it writes (and nothing else):

* ``MOT17/val_half/MOT17-XX-FRCNN/{gt/gt.txt, seqinfo.ini}``: copied byte for byte (half-val GT, frames from 1).
* ``MOT17/seqmaps/MOT17-val_half.txt``: copied.
* ``MOT17/detections/yolox_x_ablation_valhalf/MOT17-XX.txt``: the YOLOX-X ablation detections of the val-half frames
  only, renumbered from 1 (``new = old - (N//2 + 1)``), lines kept verbatim apart from the frame number, and only the
  rows with score >= 0.1. Every protocol run here discards them: boxmot / ultralytics / official ByteTrack and BoT-SORT
  all use detections with score strictly above 0.1 only, and every val-half frame keeps at least one detection (checked
  below), so "frames without detections are skipped" still skips the same (no) frames.
* ``MOT17/gmc/MOT17_ablation/GMC-MOT17-XX.txt``: BoT-SORT's precomputed camera-motion files for the val half, copied.
* ``MANIFEST.sha256``.
"""
from __future__ import annotations

import argparse
import hashlib
import shutil
from pathlib import Path

HERE = Path(__file__).resolve().parent
SEQS = ("02", "04", "05", "09", "10", "11", "13")
MIN_SCORE = 0.1


def _seq_length(seqinfo: Path) -> int:
    for line in seqinfo.read_text().splitlines():
        if line.startswith("seqLength="):
            return int(line.split("=", 1)[1])
    raise ValueError(f"{seqinfo}: no seqLength")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--src", type=Path, default=HERE.parents[1] / ".." / "shared" / "data" / "MOT17")
    args = ap.parse_args()
    src: Path = args.src
    dst = HERE / "MOT17"
    written: list[Path] = []
    for s in SEQS:
        name = f"MOT17-{s}-FRCNN"
        for rel in (f"val_half/{name}/gt/gt.txt", f"val_half/{name}/seqinfo.ini", f"gmc/MOT17_ablation/GMC-MOT17-{s}.txt"):
            out = dst / rel
            out.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src / rel, out)
            written.append(out)
        n_full = _seq_length(src / "train" / name / "seqinfo.ini")
        n_val = _seq_length(src / "val_half" / name / "seqinfo.ini")
        off = n_full // 2 + 1
        if n_full - off != n_val:
            raise ValueError(f"{name}: val length {n_val} != {n_full} - {off}")
        kept, frames = [], set()
        for line in (src / "detections" / "yolox_x_ablation" / f"MOT17-{s}.txt").read_text().splitlines():
            cols = line.split(",")
            frame = int(float(cols[0]))
            if frame <= off or float(cols[6]) < MIN_SCORE:
                continue
            cols[0] = str(frame - off)
            kept.append(",".join(cols))
            frames.add(frame - off)
        if frames != set(range(1, n_val + 1)):
            raise ValueError(f"{name}: some val-half frame has no detection with score >= {MIN_SCORE}")
        out = dst / "detections" / "yolox_x_ablation_valhalf" / f"MOT17-{s}.txt"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text("\n".join(kept) + "\n")
        written.append(out)
    seqmap = dst / "seqmaps" / "MOT17-val_half.txt"
    seqmap.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src / "seqmaps" / "MOT17-val_half.txt", seqmap)
    written.append(seqmap)
    lines = [f"{hashlib.sha256(p.read_bytes()).hexdigest()}  {p.relative_to(HERE).as_posix()}" for p in sorted(written)]
    (HERE / "MANIFEST.sha256").write_text("\n".join(lines) + "\n")
    total = sum(p.stat().st_size for p in written)
    print(f"wrote {len(written)} files, {total / 2**20:.2f} MiB under {dst}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
