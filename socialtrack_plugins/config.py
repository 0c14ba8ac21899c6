"""SocialTrackConfig: the settings that ship, each named once with its unit and default.

One frozen dataclass of 30 fields: the paper's hyperparameters (VACKF, GMCS, STMP) and the options a shipped preset
sets. It is validated once, in ``__post_init__``, from one table (``_RANGES``), whichever way it was built (the
constructor, ``replace``, ``from_dict``, ``from_yaml``, ``coerce``, a tracker YAML's ``socialtrack:`` section, a
config file named by an environment variable): a ``ValueError`` names the field for a switch that is not a real ``bool``
(the string ``"false"`` is an error, not False), a number that is a bool, a string, NaN / inf or outside its range,
an int field given a float, and ``stmp_weights`` (when ``stmp`` is on) that is not a shipped name or an existing
``.pt`` file whose model card's sha256 matches (``social/stmp_weights.verify``; the tensors themselves are checked
when a patched tracker loads them).

Presets (``SocialTrackConfig.preset(name)``): ``"paper"`` is the defaults and reproduces the paper's Tables 3/4;
``"plus"`` (docs/plus.md) is the default of ``patch()``; ``"crossing"`` is ``plus`` for non-linear, crossing motion.
This module names no host: what a preset means on a given host class, with or without camera motion, is declared by
that host's adapter (``PRESET_TABLE`` in ``adapters/<host>.py``, docs/adapters.md). A config equal to a preset is
resolved by that table at patch time; any other config runs as given.

Numbers in YAML: PyYAML (YAML 1.1) reads ``1e-1`` (no decimal point) as the string ``"1e-1"``. ``from_dict`` (and so
``from_yaml``, ``replace``, ``coerce`` of a dict) converts a float field's string that is a plain decimal number
(sign, digits, optional fraction and exponent; not ``nan`` / ``inf``) to that float; the constructor takes Python
values only.
"""
from __future__ import annotations

import dataclasses
import math
import os
import re
from dataclasses import dataclass, fields
from numbers import Real
from pathlib import Path
from typing import Any, Mapping

#: the shipped presets: field values that differ from the defaults. How each value was chosen: docs/plus.md
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "plus": {
        "gmcs": False, "stmp": False,
        "std_weight_velocity": 1 / 640, "std_weight_acceleration": 0.0007286946773107187,
        "stmp_noise_scale": 3.878238429938152, "lowq_max_missed": 10,
        "reupdate": True, "lost_velocity_decay": 0.9904573982065339,
        "frame_shift": True, "mahalanobis_weight": 0.25,
        "confidence_weight": 0.5, "output_detection_box": True, "height_modulated_iou": True,
    },
}
PRESETS["crossing"] = {**PRESETS["plus"], "measurement_noise_scale": 0.1}

#: the range of every number field, in interval notation, with what the number is. Int fields are those whose
#: default is an int. The bounds of the noise weights and scales lie far beyond any useful value; they keep the
#: filter's arithmetic finite and its covariances positive definite
_RANGES: dict[str, tuple[str, str]] = {
    "accel_threshold": ("[0, inf)", "pixels / frame^2"),
    "accel_decay_rate": ("[0, inf)", "1 / frame"),
    "std_weight_position": ("[1e-6, 10]", "box sizes; the host's 1/20"),
    "std_weight_velocity": ("[1e-6, 10]", "box sizes per frame; the host's 1/160"),
    "std_weight_acceleration": ("[1e-6, 10]", "box sizes per frame^2"),
    "gmcs_similarity_threshold": ("[0, inf)", "unitless"),
    "gmcs_min_speed": ("[0, inf)", "pixels / frame"),
    "gmcs_noise_scale": ("[1e-3, 1e3]", "times a detection's measurement std"),
    "gmcs_min_distance": ("(0, inf)", "low track's widths"),
    "stmp_noise_scale": ("[1e-3, 1e3]", "times a detection's measurement std"),
    "lowq_max_missed": ("[0, inf)", "frames; 0 = no limit"),
    "lost_velocity_decay": ("(0, 1]", "a per-frame factor; 1 = off"),
    "measurement_noise_scale": ("[0.01, 100]", "a factor on the measurement noise variance; 1 = the host's"),
    "frame_shift_min_iou": ("(0, 1]", "IoU"),
    "frame_shift_min_pairs": ("[0, inf)", "pairs"),
    "frame_shift_coherence": ("[0, inf)", "unitless; 0 = gate off"),
    "frame_shift_significance": ("[0, inf)", "standard errors; 0 = gate off"),
    "frame_shift_rounds": ("[1, inf)", "rounds"),
    "mahalanobis_weight": ("[0, 1]", "cost at zero distance; 0 = off"),
    "mahalanobis_chi2": ("(0, inf)", "a squared Mahalanobis distance"),
    "confidence_weight": ("[0, 1]", "cost per unit of score difference; 0 = off"),
}
#: a float written as text that ``from_dict`` reads as a number (YAML 1.1 leaves ``1e-1`` a string)
_FLOAT_TEXT = re.compile(r"[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")
_INTERVAL = re.compile(r"([\[(])\s*([^,]+),\s*([^\])]+)([\])])")


def _in_interval(value: float, interval: str) -> bool:
    left, low, high, right = _INTERVAL.fullmatch(interval).groups()
    low, high = float(low), float(high)
    return ((value >= low) if left == "[" else (value > low)) and ((value <= high) if right == "]" else (value < high))


def _finite(v: Real) -> bool:
    try:
        return math.isfinite(float(v))
    except OverflowError:  # an int beyond the float range
        return False


@dataclass(frozen=True)
class SocialTrackConfig:
    # ---- module toggles (the paper's three parts) -----------------------------------------------
    vackf: bool = True
    """Replace the host's linear Kalman filter by VACKF (paper §3.C)."""
    gmcs: bool = True
    """Group motion compensation for tracks unmatched after the first association (paper §3.D)."""
    stmp: bool = True
    """Cascade-LSTM fallback when GMCS finds no neighbour (paper §3.E)."""

    # ---- VACKF (Eq. 1-6) ---------------------------------------------------------------------
    vackf_acceleration: bool = True
    """VACKF's acceleration law (Eq. 3-6). False: its constant-velocity case, numerically the host's linear Kalman
    filter in the 9-state layout (the adapters run it on a host that compensates camera motion, where the
    acceleration state would absorb nothing but noise; docs/adapters.md)."""
    accel_threshold: float = 0.1
    """|a| at or below this is snapped to 0 (constant-velocity mode). Unit: pixels / frame^2 along the velocity
    direction. Paper Eq. 3."""
    accel_decay_rate: float = 0.1
    """Decay rate lambda of a_{k+1} = a_k exp(-lambda dt) above the threshold. Unit: 1 / frame. Paper Eq. 3."""
    std_weight_position: float = 1.0 / 20
    """Process and measurement noise std of the positions, a fraction of the box height / width. The hosts'."""
    std_weight_velocity: float = 1.0 / 160
    """Process noise std of the velocities, a fraction of the box height / width per frame. The hosts' 1/160;
    "plus": 1/640 (velocities change less from frame to frame than the hosts assume)."""
    std_weight_acceleration: float = 1.0 / 640
    """Process noise std of VACKF's acceleration per frame step, a fraction of the box scale along the heading
    (pixels / frame^2 per pixel)."""

    # ---- GMCS (Eq. 7-9) ------------------------------------------------------------------------
    gmcs_similarity_threshold: float = 0.5
    """A matched track is a neighbour of a low-quality track when S = 1 / (D_sim * V_sim) exceeds this.
    Unitless (D_sim is a distance in units of the low track's width, V_sim in [1, 3))."""
    gmcs_min_speed: float = 0.5
    """Velocities below this norm (pixels / frame) count as 'standing'; see GMCS degenerate cases."""
    gmcs_noise_scale: float = 2.0
    """Measurement-noise std multiplier for a GMCS pseudo-update relative to a real detection's R."""
    gmcs_min_distance: float = 0.01
    """Floor of D_sim (Eq. 7) in units of the low track's width, so S stays finite when two centres coincide."""

    # ---- STMP (§3.E) ---------------------------------------------------------------------------
    stmp_weights: str = "mot17"
    """Name of the shipped STMP weights ("mot17" or "uavdt"), or a path to a .pt file with a card."""
    stmp_noise_scale: float = 3.0
    """Measurement-noise std multiplier for an STMP pseudo-update relative to a real detection's R."""

    # ---- low-quality tracks (Algorithm 1) ----------------------------------------------------------
    lowq_max_missed: int = 0
    """Treat a low-quality track only while its frames since the last detection (this one included) are at most
    this many. Unit: frames; 0 = no limit (Algorithm 1)."""
    lost_velocity_decay: float = 1.0
    """Per-frame factor on the centre velocity of a low-quality track from its second missed frame on (before
    GMCS / STMP). Unitless, in (0, 1]; 1 = the host's constant velocity (the paper)."""
    reupdate: bool = False
    """Observation-centric re-update (after OC-SORT's ORU): a track matched to a real detection after missed frames
    is rebuilt from its state at its last real detection, through the same filter, along boxes linearly
    interpolated to the new detection. False = the paper."""

    # ---- measurement and output ---------------------------------------------------------------------
    measurement_noise_scale: float = 1.0
    """A factor on the variances of R, the detections' measurement noise (the hosts' position std of
    ``std_weight_position`` box heights / widths, times a host's own noise factor where it has one), leaving Q and P0
    as they are; the pseudo-measurements' R (GMCS / STMP ``*_noise_scale``) scales with it. Unit: a factor on a
    variance, in [0.01, 100]; 1 = the hosts' R."""
    output_detection_box: bool = False
    """True: a track updated with a detection this frame reports that detection's box (x1, y1, x2, y2) instead of
    the filter's posterior box; the filter's state, and so every association, is unchanged. False: the host's
    output."""

    # ---- frame shift (social/frame_shift.py) ----------------------------------------------------------
    frame_shift: bool = False
    """Image-free frame shift before the host's first association: the median offset between the Tracked tracks'
    predicted boxes and their unambiguous detections (mutual best IoU >= ``frame_shift_min_iou``), where the gates
    below pass, moves every track of the first association's pool (position only). Each frame's search starts from
    the previous frame's accepted shift (a camera that pans keeps panning); where that fails, the plain search
    runs. False = the paper."""
    frame_shift_min_iou: float = 0.3
    """IoU a (track, detection) pair needs to vote, in (0, 1]. Unitless."""
    frame_shift_min_pairs: int = 5
    """Apply the shift only with at least this many voting pairs. Unit: pairs."""
    frame_shift_coherence: float = 1.0
    """Coherence gate: the pairs' robust spread (1.4826 x MAD, norm; pixels) at most this times the median's norm.
    Unitless; 0 = gate off."""
    frame_shift_significance: float = 3.0
    """Significance gate: the median's norm at least this many standard errors (1.2533 x spread / sqrt(pairs)) from
    zero. Unit: standard errors; 0 = gate off."""
    frame_shift_rounds: int = 2
    """Estimation rounds (each on the boxes moved by the shift so far). Unit: rounds, >= 1."""

    # ---- association terms -------------------------------------------------------------------------------
    mahalanobis_weight: float = 0.0
    """Mahalanobis similarity (after BoostTrack's Mahalanobis term): a bonus ``weight * max(0, 1 - d2 / chi2)``
    subtracted from the host's first-association cost inside its gate, ``d2`` the squared Mahalanobis distance
    between the detection and the track's predicted box under the filter's innovation covariance ``H P H^T + R``
    (social/mahalanobis.py). Unit: cost at zero distance, in [0, 1]; 0 = off (the paper)."""
    mahalanobis_chi2: float = 9.4877
    """Squared distance at which the Mahalanobis bonus reaches 0. Unit: squared Mahalanobis distance over the 4
    box coordinates; the default is the 95 % quantile of chi-square with 4 degrees of freedom (the hosts' gate)."""
    confidence_weight: float = 0.0
    """Tracklet confidence (after Hybrid-SORT's tracklet confidence modelling): ``weight * |c_hat - s|`` added to
    the host's association cost inside its gate, ``s`` the detection's score and ``c_hat`` the score the track is
    expected to have (its observed scores' last change carried one step on; social/confidence.py), in every
    association the adapter reaches. Unit: cost per unit of score difference, in [0, 1]; 0 = off (the paper)."""
    height_modulated_iou: bool = False
    """Height-modulated IoU (after M. Yang et al., Hybrid-SORT, AAAI 2024): in every association the host scores by
    IoU, the IoU is multiplied by the height IoU (the overlap of the two boxes' ``[y1, y2]`` intervals over their
    union, 0 when disjoint; social/cost.py ``height_iou``), so the cost ``1 - IoU`` becomes ``1 - IoU x HIoU``
    (with the host's score fusion ``1 - IoU x HIoU x score``). False = the host's IoU (the paper)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            v, default = getattr(self, f.name), f.default
            if isinstance(default, bool):
                if not isinstance(v, bool):
                    raise ValueError(f"{f.name} must be True or False; got {v!r}")
            elif isinstance(default, (int, float)):
                kind = "an int" if isinstance(default, int) else "a finite real number"
                if (isinstance(v, bool) or not isinstance(v, int if isinstance(default, int) else Real)
                        or not _finite(v)):
                    raise ValueError(f"{f.name} must be {kind}; got {v!r}")
                interval, unit = _RANGES[f.name]
                if not _in_interval(v, interval):
                    raise ValueError(f"{f.name} must be in {interval} ({unit}); got {v!r}")
        if not isinstance(self.stmp_weights, str) or not self.stmp_weights:
            raise ValueError(f"stmp_weights must be a weights name or a .pt path; got {self.stmp_weights!r}")
        if self.stmp:  # last: the one check that reads files (once per file version)
            from socialtrack_plugins.social.stmp_weights import verify

            try:
                verify(self.stmp_weights)
            except (OSError, ValueError) as exc:
                raise ValueError(f"stmp_weights={self.stmp_weights!r}: {exc}") from exc

    # ---- presets and (de)serialisation -----------------------------------------------------------
    @classmethod
    def preset(cls, name: str) -> "SocialTrackConfig":
        """A named configuration: ``"paper"`` (the defaults; reproduces the paper's Tables 3/4), ``"plus"``
        (SocialTrack+, docs/plus.md) or ``"crossing"`` ("plus" for non-linear, crossing motion)."""
        if name not in PRESETS:
            raise ValueError(f"unknown SocialTrackConfig preset {name!r}; known presets: {sorted(PRESETS)}")
        return cls(**PRESETS[name])

    @property
    def preset_name(self) -> str | None:
        """The name of the preset this config equals field for field, or None (a config of its own)."""
        mine = self.to_dict()
        defaults = {f.name: f.default for f in fields(self)}
        return next((name for name, values in PRESETS.items() if {**defaults, **values} == mine), None)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> "SocialTrackConfig":
        """A config from a mapping of its keys (unknown keys: ``ValueError``); a float field's value written as a
        decimal number in text (``"1e-1"``, what PyYAML leaves of ``1e-1``) is read as that number."""
        if data is not None and not isinstance(data, Mapping):
            raise TypeError(f"SocialTrackConfig.from_dict needs a mapping of its keys; got {type(data).__name__}")
        data = dict(data or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known, key=str)
        if unknown:
            raise ValueError(f"unknown SocialTrackConfig key(s) {unknown}; known keys: {sorted(known)}")
        for name in (f.name for f in fields(cls) if type(f.default) is float):
            v = data.get(name)
            if isinstance(v, str) and _FLOAT_TEXT.fullmatch(v.strip()):
                data[name] = float(v)
        return cls(**data)

    @classmethod
    def coerce(cls, config: "SocialTrackConfig | Mapping[str, Any] | str | os.PathLike | None") -> "SocialTrackConfig":
        """Any accepted config form -> a ``SocialTrackConfig``: itself, a dict of its keys, a preset name
        (``"paper"``), a YAML path, or None (the defaults). A string that is neither a preset nor an existing file
        is a ``ValueError``."""
        if config is None:
            return cls()
        if isinstance(config, cls):
            return config
        if isinstance(config, Mapping):
            return cls.from_dict(config)
        if isinstance(config, str) and config in PRESETS and not Path(config).is_file():
            return cls.preset(config)
        if isinstance(config, (str, os.PathLike)):
            if not Path(config).is_file():
                raise ValueError(f"config {str(config)!r} is neither a preset name ({', '.join(sorted(PRESETS))}) "
                                 "nor an existing YAML file")
            return cls.from_yaml(config)
        raise TypeError(
            f"config must be a SocialTrackConfig, a preset name, a dict of its keys, a YAML path or None; got "
            f"{type(config).__name__}"
        )

    def replace(self, **changes: Any) -> "SocialTrackConfig":
        return self.from_dict({**self.to_dict(), **changes})

    @classmethod
    def from_yaml(cls, path: str | Path) -> "SocialTrackConfig":
        import yaml

        try:
            with open(path, "r", encoding="utf-8") as fh:
                data = yaml.safe_load(fh) or {}
        except UnicodeDecodeError as exc:
            raise ValueError(f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason}); save the config as "
                             "UTF-8") from None
        if not isinstance(data, dict):
            raise ValueError(f"{path}: expected a mapping of SocialTrackConfig keys, got {type(data).__name__}")
        # allow the keys to sit under a "socialtrack:" section (as in the shipped tracker YAMLs); the host's keys may
        # sit beside it, ours may not (they would be ignored)
        if isinstance(data.get("socialtrack"), str):  # a preset name
            return cls.preset(data["socialtrack"])
        if "socialtrack" in data and isinstance(data["socialtrack"], dict):
            ours = sorted(set(data) & {f.name for f in fields(cls)}, key=str)
            if ours:
                raise ValueError(f"{path}: SocialTrackConfig key(s) {ours} at the top level beside its socialtrack: "
                                 "section would be ignored; move them into the section")
            data = data["socialtrack"]
        return cls.from_dict(data)

    def to_yaml(self, path: str | Path) -> None:
        import yaml

        with open(path, "w", encoding="utf-8") as fh:
            yaml.safe_dump(self.to_dict(), fh, sort_keys=False)
