"""The one place where a dataset name and a split become sequences, host protocols and config overrides, for
``socialtrack ablation`` and ``socialtrack tune`` alike.

Datasets:

* ``mot17``: the bundled MOT17 half of ``split`` (YOLOX-X ablation detections, BoT-SORT camera-motion files), or
  the half-val folder ``DataOptions.data``.
* ``uavdt``: the bundled UAVDT subset (or ``uavdt_root``) with simulated detections; the train split for
  ``train-half``, the test split for ``val-half``; the paper's UAVDT protocol and the UAVDT STMP weights.
* ``dancetrack``: the bundled DanceTrack train subset (or ``data``) with simulated detections (preset
  "dancetrack", or ``sim_preset``), no camera motion; training data only, so ``val-half`` is refused.
* ``mot``: any MOTChallenge folder ``data`` (``dets``, ``gmc``, ``simulate_dets``), taken as it is: which split it
  is, is the caller's statement.

``degrade_dets`` (real detections made worse, for choosing settings) applies to ``mot17`` and ``mot`` and is refused
on the MOT17 val half. ``frames`` cuts every sequence to its first N frames.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from socialtrack_plugins.cmdline import UsageError

__all__ = ["DATASETS", "SPLITS", "DataOptions", "LoadedDataset", "load_dataset", "default_split"]

DATASETS = ("mot17", "uavdt", "dancetrack", "mot")
SPLITS = ("train-half", "val-half")


@dataclass(frozen=True)
class DataOptions:
    """What the command line says about the data, beside the dataset name and split."""

    data: str | None = None
    """mot17: a half-val folder; dancetrack: a DanceTrack train folder; mot: the MOTChallenge folder (required)."""
    dets: str | None = None
    """mot: per-sequence detection files DIR/<seq>.txt (default <seq>/det/det.txt)."""
    gmc: str | None = None
    """mot: BoT-SORT camera-motion files DIR/GMC-<seq>.txt."""
    sequences: Sequence[str] | None = None
    frames: int | None = None
    simulate_dets: bool = False
    """mot: simulate detections from the GT (preset ``sim_preset``, default "uavdt")."""
    sim_preset: str | None = None
    sim_seed: int = 0
    """Seed of the simulated (dancetrack, mot) and degraded detections."""
    sim_overrides: dict | None = None
    """``SimulatorParams`` fields set on top of the preset of every simulated dataset (uavdt, dancetrack, mot)."""
    degrade_dets: bool | str = False
    """False, or the ``DegradeParams.preset`` that makes real detections worse: "iid" (also True) or "correlated"."""
    uavdt_root: str | None = None
    uavdt_frames: int | None = None
    uavdt_seed: int = 0


@dataclass
class LoadedDataset:
    name: str
    sequences: list
    protocols: dict[str, Any]
    """tracker name -> the host protocol it runs under on this dataset."""
    config_overrides: dict[str, Any] = field(default_factory=dict)
    """SocialTrackConfig fields this dataset always sets (UAVDT: its STMP weights)."""
    simulated: bool | str = False
    """True: simulated detections; "degraded": real detections made worse."""
    meta: dict[str, Any] = field(default_factory=dict)
    """Provenance for reports (simulator parameters, data folder, camera-motion note, split note)."""


def default_split(name: str) -> str:
    """The split a dataset is read from when none is named: DanceTrack has training data only."""
    return "train-half" if name == "dancetrack" else "val-half"


def load_dataset(name: str, split: str, trackers: Sequence[str], opts: DataOptions, workdir: Path) -> LoadedDataset:
    """Sequences, per-tracker protocols, config overrides and provenance of dataset ``name`` (module docstring)."""
    from .datasets import degrade_sequences, load_mot17, load_mot_folder, slice_sequence
    from .protocols import PROTOCOLS, uavdt_protocol
    from .simulator import DegradeParams, SimulatorParams

    if name not in DATASETS:
        raise UsageError(f"unknown dataset {name!r}; known: {list(DATASETS)}")
    if split not in SPLITS:
        raise UsageError(f"unknown split {split!r}; known: {list(SPLITS)}")
    unknown = [t for t in trackers if t not in PROTOCOLS]
    if unknown:
        raise UsageError(f"unknown tracker(s) {unknown}; known: {list(PROTOCOLS)}")
    workdir = Path(workdir)
    sequences = list(opts.sequences) if opts.sequences else None
    protocols = {t: PROTOCOLS[t] for t in trackers}
    out = LoadedDataset(name, [], protocols)
    if opts.degrade_dets:
        if name not in ("mot17", "mot"):
            raise UsageError(f"--degrade-dets makes real detections worse: --dataset mot17 or mot, not {name}")
        if name == "mot17" and split != "train-half":
            raise UsageError("--degrade-dets is for choosing settings: use it with --split train-half (or --dataset "
                             "mot); the val half is reported with its real detections")
    if name == "mot17":
        out.sequences = load_mot17(opts.data, sequences, split=split)
        out.meta["split"] = split
        if split == "train-half":
            out.meta["split_note"] = ("MOT17 train half: the YOLOX-X ablation detector was trained on these frames, "
                                      "so its detections are cleaner than on unseen data; for choosing settings, not "
                                      "for reporting")
    elif name == "uavdt":
        from .uavdt import load_uavdt_simulated

        params = SimulatorParams(seed=opts.uavdt_seed, **(opts.sim_overrides or {}))
        if opts.uavdt_frames:
            params = params.replace(max_frames=opts.uavdt_frames)
        uavdt_split = "train" if split == "train-half" else "test"
        out.sequences = load_uavdt_simulated(opts.uavdt_root, workdir / "uavdt_gt", params=params,
                                             sequences=sequences, split=uavdt_split)
        out.protocols = {t: uavdt_protocol(p) for t, p in protocols.items()}
        out.config_overrides = {"stmp_weights": "uavdt"}
        out.simulated = True
        out.meta.update(simulator=params.to_dict(), uavdt_split=uavdt_split)
    else:  # dancetrack, mot: a MOTChallenge-layout folder
        from socialtrack_plugins.data.bundled import dancetrack_root

        dance = name == "dancetrack"
        if dance and split != "train-half":
            raise UsageError("--dataset dancetrack has only training data here (the bundled train subset): use "
                             "--split train-half")
        if not dance and not opts.data:
            raise UsageError("--dataset mot needs --data ROOT (a MOTChallenge folder: <seq>/{seqinfo.ini,gt/gt.txt,"
                             "det/det.txt})")
        simulate = None
        if dance or opts.simulate_dets:
            simulate = SimulatorParams.preset(opts.sim_preset or ("dancetrack" if dance else "uavdt"),
                                              seed=opts.sim_seed, **(opts.sim_overrides or {}))
        root = Path(opts.data) if opts.data else dancetrack_root() / "train"
        out.sequences = load_mot_folder(root, dets=opts.dets, gmc=opts.gmc, sequences=sequences, simulate=simulate)
        has_gmc = bool(out.sequences) and all(s.warps is not None for s in out.sequences)
        out.protocols = {t: dataclasses.replace(p, camera_motion=p.camera_motion and has_gmc)
                         for t, p in protocols.items()}
        out.simulated = simulate is not None
        out.meta["data"] = "bundled DanceTrack train subset" if dance and not opts.data else str(root)
        if simulate is not None:
            out.meta["simulator"] = simulate.to_dict()
        if not has_gmc:
            out.meta["camera_motion"] = "no camera-motion files: BoT-SORT runs without file camera motion"
    if opts.degrade_dets:
        model = "iid" if opts.degrade_dets is True else str(opts.degrade_dets)
        out.sequences = degrade_sequences(out.sequences, opts.sim_seed, model)
        out.simulated = "degraded"
        out.meta["degraded_detections"] = {"model": model, **DegradeParams.preset(model, seed=opts.sim_seed).to_dict()}
    if opts.frames:
        out.sequences = [slice_sequence(s, min(opts.frames, s.length), workdir / f"{name}_slices")
                         for s in out.sequences]
    if not out.sequences:
        raise UsageError("no sequence selected (--sequences)")
    return out
