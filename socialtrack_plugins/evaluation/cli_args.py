"""Argument helpers shared by the ``ablation`` and ``speed`` sub-commands (``commands.py``, ``speed.py``)."""
from __future__ import annotations

from pathlib import Path


def _csv(s: str | None) -> list[str] | None:
    """``"a, b,,c"`` -> ``["a", "b", "c"]``; ``None`` / empty -> ``None``."""
    return [x.strip() for x in s.split(",") if x.strip()] if s else None


def _load(args, workdir: Path):
    """The MOT17 sequences the arguments name (``--data``, ``--sequences``, ``--frames``)."""
    from .datasets import load_mot17, slice_sequence

    seqs = load_mot17(args.data, _csv(args.sequences), split=getattr(args, "split", "val-half"))
    if args.frames:
        seqs = [slice_sequence(s, min(args.frames, s.length), workdir / "gt_slices") for s in seqs]
    return seqs
