"""Where the bundled evaluation data lives: the package ``socialtrack_plugins.bundle`` (``benchmarks/data`` in the
repository), found with :mod:`importlib.resources`, so the same calls work from a clone, an editable install and an
installed wheel.

Layout and provenance: ``benchmarks/data/README.md``; the files are listed, with their sha256, in ``MANIFEST.sha256``
and, with their line and byte counts, in ``BUNDLE.csv``; ``benchmarks/make_bundle.py`` rebuilds them.
"""
from __future__ import annotations

import csv
import importlib.resources
import importlib.util
from dataclasses import dataclass
from pathlib import Path

BUNDLE_PACKAGE = "socialtrack_plugins.bundle"
_SOURCE_TREE = Path(__file__).resolve().parents[2] / "benchmarks" / "data"

MOT17_SPLITS = {
    # split: (GT folder, detections folder, GMC folder, seqmap) under MOT17/
    "val-half": ("val_half", "detections/yolox_x_ablation_valhalf", "gmc/MOT17_ablation", "seqmaps/MOT17-val_half.txt"),
    "train-half": ("train_half", "detections/yolox_x_ablation_trainhalf", "gmc/MOT17_trainhalf",
                   "seqmaps/MOT17-train_half.txt"),
}
UAVDT_BUNDLED_FRAMES = 300
"""Frames 1..300 of each bundled UAVDT sequence are present (the UAVDT simulator's default ``max_frames``)."""
DANCETRACK_BUNDLED_FRAMES = 300
"""Frames 1..300 of each bundled DanceTrack train sequence are present (``seqinfo.ini`` says so)."""

__all__ = [
    "BUNDLE_PACKAGE",
    "MOT17_SPLITS",
    "UAVDT_BUNDLED_FRAMES",
    "DANCETRACK_BUNDLED_FRAMES",
    "MOT17Split",
    "bundled_root",
    "mot17_root",
    "mot17_split",
    "uavdt_root",
    "dancetrack_root",
    "manifest",
    "bundle_counts",
]


def bundled_root() -> Path:
    """The folder holding the bundle (``MOT17/``, ``UAVDT/``, ``DanceTrack/``, ``MANIFEST.sha256``) as a real path.

    Resolved through :func:`importlib.resources.files` on ``socialtrack_plugins.bundle``. Only when that package is
    not importable (an editable install made before the bundle was mapped in ``pyproject.toml``) does it fall back to
    ``benchmarks/data`` of the source tree this module sits in, if that exists."""
    if importlib.util.find_spec(BUNDLE_PACKAGE) is not None:
        root = importlib.resources.files(BUNDLE_PACKAGE)
        if not isinstance(root, Path):
            raise RuntimeError(
                f"{BUNDLE_PACKAGE} is not installed as plain files ({type(root).__name__}); the evaluation data needs"
                " a normal (unzipped) install"
            )
        return root
    if (_SOURCE_TREE / "MANIFEST.sha256").is_file():
        return _SOURCE_TREE
    raise FileNotFoundError(
        f"the bundled data package {BUNDLE_PACKAGE} is not installed and no source tree holds benchmarks/data; "
        "reinstall socialtrack-plugins (pip install .)"
    )


def _sub(name: str) -> Path:
    path = bundled_root() / name
    if not path.is_dir():
        raise FileNotFoundError(f"bundled data folder missing: {path}")
    return path


def mot17_root() -> Path:
    """Bundled MOT17 (val half and train half of the 7 train sequences; the layout ``load_mot17`` reads)."""
    return _sub("MOT17")


def uavdt_root() -> Path:
    """Bundled UAVDT subset, in the layout of the full data (``UAV-benchmark-MOTD_v1.0/GT/``, ``test.txt``,
    ``train.txt``): the 20 test sequences and 10 train sequences, frames 1..``UAVDT_BUNDLED_FRAMES``."""
    return _sub("UAVDT")


def dancetrack_root() -> Path:
    """Bundled DanceTrack train subset (GT only): ``train/<seq>/{gt/gt.txt,seqinfo.ini}``, ``train_seqmap.txt``."""
    return _sub("DanceTrack")


@dataclass(frozen=True)
class MOT17Split:
    gt: Path
    """Folder with ``MOT17-XX-FRCNN/{gt/gt.txt,seqinfo.ini}`` (frames 1..seqLength)."""
    detections: Path
    """Folder with ``MOT17-XX.txt`` (YOLOX-X ablation detections, frames numbered as in ``gt``)."""
    gmc: Path
    """Folder with ``GMC-MOT17-XX.txt`` (line i = frame i+1, line 0 the identity)."""
    seqmap: Path


def mot17_split(split: str = "val-half") -> MOT17Split:
    """Paths of one bundled MOT17 split: ``"val-half"`` (frames N//2+2..N renumbered from 1; the only split for
    reported results) or ``"train-half"`` (frames 1..N//2+1, unchanged; for choosing settings)."""
    if split not in MOT17_SPLITS:
        raise ValueError(f"unknown MOT17 split {split!r}; known: {list(MOT17_SPLITS)}")
    root = mot17_root()
    gt, dets, gmc, seqmap = (root / p for p in MOT17_SPLITS[split])
    return MOT17Split(gt=gt, detections=dets, gmc=gmc, seqmap=seqmap)


def manifest() -> dict[str, str]:
    """``MANIFEST.sha256`` as ``{path relative to the bundle root: sha256 hex}``."""
    out = {}
    for line in (bundled_root() / "MANIFEST.sha256").read_text().splitlines():
        if line.strip():
            digest, rel = line.split(maxsplit=1)
            out[rel.strip()] = digest
    return out


def bundle_counts() -> dict[str, tuple[int, int]]:
    """``BUNDLE.csv`` as ``{path relative to the bundle root: (lines, bytes)}``."""
    with open(bundled_root() / "BUNDLE.csv", newline="") as fh:
        return {row["path"]: (int(row["lines"]), int(row["bytes"])) for row in csv.DictReader(fh)}
