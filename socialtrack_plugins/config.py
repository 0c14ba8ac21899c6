"""SocialTrackConfig: every threshold of the plug-ins, named once, with its unit and provenance.

One frozen dataclass. ``SocialTrackConfig.from_yaml(path)`` / ``.to_yaml(path)`` and ``from_dict`` /
``to_dict`` round-trip it; unknown keys raise ``ValueError`` naming the key (a typo never silently falls
back to a default).

How the defaults were chosen (none was tuned on the MOT17 val half unless the field says so):

* ``accel_threshold`` and ``accel_decay_rate`` are the constants of Eq. 3 of the paper
  (|a| <= 0.1 -> 0, else a * exp(-0.1 dt)).
* Kalman noise weights (``std_weight_position`` 1/20, ``std_weight_velocity`` 1/160) are the hosts' own
  (ByteTrack / BoT-SORT / boxmot / ultralytics), so ``adaptive=False`` reproduces the host filter exactly.
* ``std_weight_acceleration``: see the field comment.
* GMCS / STMP values are documented at their fields.
"""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

_ORDERINGS = ("before_second", "after_second")

#: named presets: field overrides of the defaults. "paper" = the defaults, which reproduce the paper's Tables 3/4
#: (benchmarks/results/mot17_ablation.md).
PRESETS: dict[str, dict[str, Any]] = {"paper": {}}

_FLOAT_FIELDS = ("accel_threshold", "accel_decay_rate", "std_weight_position", "std_weight_velocity",
                 "std_weight_acceleration", "gmcs_similarity_threshold", "gmcs_min_speed", "gmcs_noise_scale",
                 "gmcs_min_distance", "stmp_noise_scale")


@dataclass(frozen=True)
class SocialTrackConfig:
    # ---- module toggles -------------------------------------------------------------------------
    vackf: bool = True
    """Replace the host's linear Kalman filter by VACKF (paper §3.C)."""
    gmcs: bool = True
    """Group motion compensation for tracks unmatched after the first association (paper §3.D)."""
    stmp: bool = True
    """Cascade-LSTM fallback when GMCS finds no neighbour (paper §3.E)."""

    # ---- VACKF: acceleration law (Eq. 3) -------------------------------------------------------
    accel_threshold: float = 0.1
    """|a| at or below this is snapped to 0 (constant-velocity mode). Unit: the acceleration's unit,
    pixels / frame^2 along the velocity direction. Paper Eq. 3."""
    accel_decay_rate: float = 0.1
    """Decay rate lambda of a_{k+1} = a_k exp(-lambda dt) above the threshold. Unit: 1 / frame. Paper Eq. 3."""
    std_weight_position: float = 1.0 / 20
    """Host Kalman noise weight for positions (fraction of box height / width). Host default."""
    std_weight_velocity: float = 1.0 / 160
    """Host Kalman noise weight for velocities (fraction of box height / width per frame). Host default."""
    std_weight_acceleration: float = 1.0 / 640
    """Process-noise std of VACKF's acceleration state per frame step, as a fraction of the box scale along
    the heading (h for xyah; sqrt((w u_x)^2 + (h u_y)^2) for xywh), in pixels / frame^2. Chosen on synthetic
    targets only (never on MOT17 val): the host's velocity weight 1/160 made the one-step prediction error on
    constant-velocity targets 13-19 % worse than the host filter (the acceleration state is extra process
    noise there); 1/640 keeps that penalty <= 5 % for h = 25..200 px, and cuts the error on accelerating /
    decelerating, turning targets by 5-19 % when detections are 4x more precise than the host's R assumes
    (-4 % .. +2 % when they are exactly as noisy as R). Sweep over 1/160 .. 1/800, h = 25, 100, 200; see the
    VACKF docstring and tests/motion/test_vackf_tracking.py. Below ~h = 20 px the acceleration noise stays
    inside Eq. 3's dead zone and VACKF behaves as the constant-velocity filter."""
    vackf_heading: str = "mean"
    """Direction the acceleration acts along within one time step: "mean" (the prior mean velocity's heading,
    held for the step) or "point" (each cubature point's own velocity). "mean" is the default because the
    point-wise heading is biased when the speed is not large against its uncertainty (some cubature points have
    reversed velocity; on a straight 5 px/frame synthetic target it settled at -0.27 px/frame^2). See the VACKF
    module docstring."""
    vackf_acc_moments: str = "cubature"
    """How the time update treats Eq. 3's dead zone: "cubature" (the paper's 18-point rule, Eq. 4; default) or
    "gaussian" (exact Gaussian moments through the dead zone). With host-sized noise the 18-point rule leaves
    16 points at the mean acceleration, so the state learns only ~6 % of a true acceleration; "gaussian" learns
    ~30 % (tests/motion/test_vackf_tracking.py). The default stays the paper's rule."""

    # ---- GMCS (Eq. 7-9) ------------------------------------------------------------------------
    gmcs_similarity_threshold: float = 0.5
    """A matched track is a neighbour of a low-quality track when S = 1 / (D_sim * V_sim) exceeds this.
    Unitless (D_sim is a distance in units of the low track's width, V_sim in [1, 3))."""
    gmcs_min_speed: float = 0.5
    """Velocities below this norm (pixels / frame) count as 'standing'; see GMCS degenerate cases."""
    gmcs_noise_scale: float = 2.0
    """Measurement-noise std multiplier for a GMCS pseudo-update relative to a real detection's R."""
    gmcs_min_distance: float = 0.01
    """Floor of D_sim (Eq. 7), in units of the low track's width: keeps S = 1 / (D_sim * V_sim) finite when
    two centres coincide (then that neighbour dominates the weighted mean of Eq. 9). A numerical guard, not a
    tuned value: 1/100 of a box width is below any meaningful localisation accuracy."""
    gmcs_anchor: str = "prediction"
    """Where Eq. 9's own-motion term T̄_p + T̄_v comes from: "history" (the low track's centre and velocity
    recorded in the previous frame, the literal reading) or "prediction" (T̄_p + T̄_v := the track's own
    predicted centre T_p this frame, T̄_v := T_v). For the host's linear filter without camera motion the two are
    identical (one predict step is exactly T̄_p + T̄_v). Default "prediction": it stays right when a host warps
    its tracks for camera motion (BoT-SORT) and respects VACKF's motion model; on the MOT17 train-half occlusion
    replay (benchmarks/results/gmcs_occlusion.md) the two gave the same figures to 3 decimals."""
    gmcs_velocity: str = "kalman"
    """How a GMCS pseudo-update changes the centre velocity: "kalman" (only through the filter's gain, like
    any position measurement; Algorithm 1's VACKF_update) or "group" (set to the group-motion velocity of
    Eq. 9, T̄_v + the similarity-weighted change of the neighbours' velocities, pixels / frame). Default: the
    paper's update."""

    # ---- STMP (§3.E) ---------------------------------------------------------------------------
    stmp_weights: str = "mot17"
    """Name of the shipped STMP weights ("mot17" or "uavdt"), or a path to a .pt file with a card."""
    stmp_noise_scale: float = 3.0
    """Measurement-noise std multiplier for an STMP pseudo-update relative to a real detection's R."""

    # ---- handler -------------------------------------------------------------------------------
    ordering: str = "before_second"
    """When pseudo-updates run: "before_second" (before the host's second, low-score association, as in
    the paper's Algorithm 1 order) or "after_second" (only for tracks still unmatched after it)."""
    lowq_max_missed: int = 0
    """GMCS / STMP treat a low-quality track only while its frames since the last real detection, counting
    the current frame, are at most this many (1 = only in the first frame it goes unmatched). Unit: frames;
    0 = no limit, the paper's Algorithm 1 (every track unmatched in the first association, Lost ones
    included, every frame)."""
    pseudo_update_covariance: str = "keep"
    """Covariance after a GMCS / STMP pseudo-update: "kalman" (the Kalman posterior, shrinking like a real
    update; Algorithm 1's VACKF_update read literally) or "keep" (the mean moves by the same Kalman gain, the
    predicted covariance is kept). Default "keep": a pseudo-measurement is built from the track's own
    prediction (GMCS: T^c = its one-step motion + the neighbours' velocity change; STMP: its own past centres),
    so its error is not independent of the prior's and a Kalman covariance update would count that
    information twice, leaving a re-found track over-confident (smaller gain on its real detection). On the
    train-half / train-split occlusion replays (benchmarks/results/gmcs_occlusion*.md) "keep" was at least
    as good as "kalman" on every summary figure (MOT17 IoU 0.535 vs 0.528, UAVDT 0.698 vs 0.695)."""

    def __post_init__(self) -> None:
        import math
        from numbers import Real

        for name in ("vackf", "gmcs", "stmp"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False; got {getattr(self, name)!r}")
        for name in _FLOAT_FIELDS:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, Real) or not math.isfinite(float(v)):
                raise ValueError(f"{name} must be a finite real number; got {v!r}")
        if not isinstance(self.stmp_weights, str) or not self.stmp_weights:
            raise ValueError(f"stmp_weights must be a weights name or a .pt path; got {self.stmp_weights!r}")
        if self.vackf_heading not in ("mean", "point"):
            raise ValueError(f"vackf_heading must be 'mean' or 'point'; got {self.vackf_heading!r}")
        if self.vackf_acc_moments not in ("cubature", "gaussian"):
            raise ValueError(f"vackf_acc_moments must be 'cubature' or 'gaussian'; got {self.vackf_acc_moments!r}")
        if self.ordering not in _ORDERINGS:
            raise ValueError(f"ordering must be one of {_ORDERINGS}; got {self.ordering!r}")
        if self.gmcs_anchor not in ("history", "prediction"):
            raise ValueError(f"gmcs_anchor must be 'history' or 'prediction'; got {self.gmcs_anchor!r}")
        if self.gmcs_velocity not in ("kalman", "group"):
            raise ValueError(f"gmcs_velocity must be 'kalman' or 'group'; got {self.gmcs_velocity!r}")
        if self.pseudo_update_covariance not in ("kalman", "keep"):
            raise ValueError(f"pseudo_update_covariance must be 'kalman' or 'keep'; got {self.pseudo_update_covariance!r}")
        if isinstance(self.lowq_max_missed, bool) or not isinstance(self.lowq_max_missed, int) or self.lowq_max_missed < 0:
            raise ValueError(f"lowq_max_missed must be an int >= 0 frames (0 = no limit); got {self.lowq_max_missed!r}")
        if not (self.gmcs_min_distance > 0 and self.gmcs_min_distance < float("inf")):
            raise ValueError(f"gmcs_min_distance must be > 0 and finite; got {self.gmcs_min_distance!r}")
        for name in ("accel_threshold", "accel_decay_rate", "std_weight_acceleration", "gmcs_min_speed"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0; got {getattr(self, name)!r}")
        for name in ("std_weight_position", "std_weight_velocity", "gmcs_noise_scale", "stmp_noise_scale"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0; got {getattr(self, name)!r}")

    # ---- presets and (de)serialisation -----------------------------------------------------------
    @classmethod
    def preset(cls, name: str) -> "SocialTrackConfig":
        """A named configuration: ``"paper"`` (the defaults; reproduces the paper's Tables 3/4)."""
        if name not in PRESETS:
            raise ValueError(f"unknown SocialTrackConfig preset {name!r}; known presets: {sorted(PRESETS)}")
        return cls(**PRESETS[name])

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> "SocialTrackConfig":
        data = dict(data or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown SocialTrackConfig key(s) {unknown}; known keys: {sorted(known)}")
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

        with open(path, "r", encoding="utf-8") as fh:
            data = yaml.safe_load(fh) or {}
        if not isinstance(data, dict):
            raise ValueError(f"{path}: expected a mapping of SocialTrackConfig keys, got {type(data).__name__}")
        # allow the keys to sit under a "socialtrack:" section (as in the shipped tracker YAMLs)
        if "socialtrack" in data and isinstance(data["socialtrack"], dict):
            data = data["socialtrack"]
        return cls.from_dict(data)

    def to_yaml(self, path: str | Path) -> None:
        import yaml

        with open(path, "w", encoding="utf-8") as fh:
            yaml.safe_dump(self.to_dict(), fh, sort_keys=False)
