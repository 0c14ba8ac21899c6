"""Helpers shared by every host adapter (boxmot, ultralytics, official). Host-agnostic; imports no host.

Stable API (other adapters import these names; signatures do not change without telling every adapter owner):

``resolve_config(config=None, *, vackf=None, gmcs=None, stmp=None) -> SocialTrackConfig``
    ``config`` is a ``SocialTrackConfig``, a mapping of its keys, a YAML path (``str`` / ``os.PathLike``; keys at
    top level or under ``socialtrack:``) or ``None`` (defaults). A keyword that is not ``None`` overrides the
    config's toggle; ``None`` keeps it. Anything else -> ``TypeError``; bad keys / values -> ``ValueError``
    (raised by ``SocialTrackConfig``).

``kf_mode(config, adaptive=None) -> "host" | "linear" | "adaptive"``
    Which motion filter a patched tracker runs. ``"host"``: all three modules off and ``adaptive`` not given ->
    the host's own filter is left in place (output identical to unpatched). ``"adaptive"``: VACKF with its
    acceleration law (paper §3.C, Eq. 1-6). ``"linear"``: VACKF with ``adaptive=False`` (numerically the host's
    linear KF, 9-state layout) — used when GMCS / STMP are on but VACKF is off, because the pseudo-updates need
    ``VACKF.update_position``. ``adaptive`` (True / False) forces the VACKF kind regardless of ``config.vackf``.

``build_kf(measurement, config, mode, *, noise_config=None) -> VACKF``
    ``measurement`` is "xyah" (ByteTrack layouts) or "xywh" (BoT-SORT layouts). ``mode`` from ``kf_mode`` (not
    "host"). ``noise_config``: boxmot ``KalmanNoiseConfig`` (or None) passed through to VACKF.

``build_handler(kf, config, stmp=None) -> LowQualityHandler | None``
    ``None`` when both GMCS and STMP are off.

``SocialTrackState``  — the object stored as ``tracker.socialtrack`` (attribute name ``STATE_ATTR``):
    ``.config`` (SocialTrackConfig), ``.kf`` (VACKF or None), ``.handler`` (LowQualityHandler or None),
    ``.mode`` (kf_mode), ``.host`` (str, e.g. "boxmot.ByteTrack"), ``.key`` (settings fingerprint),
    ``.saved`` (dict: adapter-private originals to restore on unpatch), ``.frames`` (frames seen by ``record``
    since the last ``reset``), ``.stats`` (dict: a copy of ``handler.stats`` — cumulative over resets: "gmcs",
    "stmp", "none" (low-quality tracks handled by each), "frames", "steps" — or zero counters without a handler;
    plus "frames_recorded" = ``.frames``),
    ``.step(low, high, frame_id, id_attr=...)`` -> HandlerStepResult | None  (wraps tracks in ``TrackView``),
    ``.record(tracks, frame_id, observed, id_attr=...)`` (once per frame, every live track),
    ``.reset()`` (clears the handler's history; call from the host's ``reset()``),
    ``.apply_camera_motion(warp)`` (hosts with global camera-motion compensation: once per frame, with the (2, 3)
    affine applied to the track states, before ``step``; maps the handler's history into this frame).

``settings_key(config, mode) -> tuple``  — hashable fingerprint of everything a patch depends on.
``get_state(tracker) -> SocialTrackState | None``
``check_repatch(tracker, key) -> bool``
    ``False``: not patched. ``True``: already patched with the same settings (the caller returns the tracker
    unchanged — a second identical ``patch`` is a no-op). Different settings -> ``ValueError`` telling the user to
    ``unpatch`` first.
``attach_state(tracker, state)`` / ``detach_state(tracker) -> SocialTrackState`` (``ValueError`` if not patched).

``TrackView(track, id_attr="track_id")``  — thin view satisfying the handler's ``TrackView`` protocol
    (``track_id``, settable ``mean`` / ``covariance``) over a host track whose id attribute has another name
    (boxmot: ``id``; ultralytics / official: ``track_id``). ``make_views(tracks, id_attr)`` -> list.
``observed_mask(tracks, frame_id, attr="frame_id") -> np.ndarray[bool]``
    Every host here stamps ``track.frame_id = frame`` in activate / update / re_activate only, so
    ``track.frame_id == frame_id`` after the host's update means "updated with a real detection this frame"
    (a GMCS / STMP pseudo-update does not touch ``frame_id``).

Nothing here patches anything or keeps module-level mutable state.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from socialtrack_plugins.config import SocialTrackConfig

__all__ = [
    "STATE_ATTR",
    "MEASUREMENTS",
    "SocialTrackState",
    "TrackView",
    "attach_state",
    "build_handler",
    "build_kf",
    "check_repatch",
    "detach_state",
    "get_state",
    "kf_mode",
    "make_views",
    "observed_mask",
    "resolve_config",
    "settings_key",
]

STATE_ATTR = "socialtrack"
MEASUREMENTS = ("xyah", "xywh")
_MODES = ("host", "linear", "adaptive")


# ---------------------------------------------------------------------------------------------------------------
# configuration
# ---------------------------------------------------------------------------------------------------------------
def resolve_config(
    config: SocialTrackConfig | Mapping[str, Any] | str | os.PathLike | None = None,
    *,
    vackf: bool | None = None,
    gmcs: bool | None = None,
    stmp: bool | None = None,
) -> SocialTrackConfig:
    """Turn any accepted config form into a ``SocialTrackConfig`` and apply the toggle keywords."""
    cfg = SocialTrackConfig.coerce(config)
    changes: dict[str, bool] = {}
    for name, value in (("vackf", vackf), ("gmcs", gmcs), ("stmp", stmp)):
        if value is None:
            continue
        if not isinstance(value, (bool, np.bool_)):
            raise TypeError(f"{name} must be True, False or None; got {value!r}")
        changes[name] = bool(value)
    return cfg.replace(**changes) if changes else cfg


def kf_mode(config: SocialTrackConfig, adaptive: bool | None = None) -> str:
    """Which filter a patched tracker runs ("host", "linear" or "adaptive"); see the module docstring."""
    if adaptive is not None:
        if not isinstance(adaptive, (bool, np.bool_)):
            raise TypeError(f"adaptive must be True, False or None; got {adaptive!r}")
        return "adaptive" if adaptive else "linear"
    if config.vackf:
        return "adaptive"
    if config.gmcs or config.stmp:
        return "linear"
    return "host"


def settings_key(config: SocialTrackConfig, mode: str) -> tuple:
    """Hashable fingerprint of a patch's settings (used to tell a repeated patch from a conflicting one)."""
    if mode not in _MODES:
        raise ValueError(f"mode must be one of {_MODES}; got {mode!r}")
    return (mode, tuple(sorted(config.to_dict().items())))


def build_kf(measurement: str, config: SocialTrackConfig, mode: str, *, noise_config: Any = None):
    """Construct the VACKF a patched tracker uses (``mode`` "linear" -> ``adaptive=False``)."""
    if measurement not in MEASUREMENTS:
        raise ValueError(f"measurement must be one of {MEASUREMENTS}; got {measurement!r}")
    if mode not in ("linear", "adaptive"):
        raise ValueError(f"build_kf needs mode 'linear' or 'adaptive'; got {mode!r}")
    from socialtrack_plugins.motion import VACKF

    return VACKF(measurement=measurement, adaptive=(mode == "adaptive"), config=config, noise_config=noise_config)


def build_handler(kf: Any, config: SocialTrackConfig, stmp: Any = None):
    """The GMCS / STMP handler for ``kf`` (``None`` when both modules are off)."""
    if not (config.gmcs or config.stmp):
        return None
    if kf is None:
        raise ValueError("GMCS / STMP need a VACKF (its update_position); got kf=None")
    from socialtrack_plugins.social.handler import LowQualityHandler

    return LowQualityHandler(kf, config, stmp=stmp)


# ---------------------------------------------------------------------------------------------------------------
# track views
# ---------------------------------------------------------------------------------------------------------------
class TrackView:
    """View of a host track with the handler's ``TrackView`` protocol (``track_id``, ``mean``, ``covariance``).

    ``mean`` / ``covariance`` read and write through to the host track, so a handler pseudo-update lands on the
    host's object.
    """

    __slots__ = ("track", "_id_attr")

    def __init__(self, track: Any, id_attr: str = "track_id") -> None:
        self.track = track
        self._id_attr = id_attr

    @property
    def track_id(self) -> int:
        return int(getattr(self.track, self._id_attr))

    @property
    def mean(self) -> np.ndarray:
        return self.track.mean

    @mean.setter
    def mean(self, value: np.ndarray) -> None:
        self.track.mean = value

    @property
    def covariance(self) -> np.ndarray:
        return self.track.covariance

    @covariance.setter
    def covariance(self, value: np.ndarray) -> None:
        self.track.covariance = value

    def __repr__(self) -> str:  # pragma: no cover - debugging aid
        return f"TrackView({type(self.track).__name__}, track_id={self.track_id})"


def make_views(tracks: Iterable[Any], id_attr: str = "track_id") -> list[TrackView]:
    """Wrap host tracks in ``TrackView``s (``id_attr`` names the host's id attribute)."""
    return [TrackView(t, id_attr) for t in tracks]


def observed_mask(tracks: Sequence[Any], frame_id: int, attr: str = "frame_id") -> np.ndarray:
    """Boolean array: was each track updated with a real detection in frame ``frame_id``? (see module doc)."""
    return np.fromiter((getattr(t, attr) == frame_id for t in tracks), dtype=bool, count=len(tracks))


# ---------------------------------------------------------------------------------------------------------------
# per-tracker state object (tracker.socialtrack)
# ---------------------------------------------------------------------------------------------------------------
@dataclass(eq=False)
class SocialTrackState:
    """What a patched tracker carries as ``tracker.socialtrack``."""

    config: SocialTrackConfig
    mode: str
    host: str
    kf: Any = None
    handler: Any = None
    saved: dict = field(default_factory=dict)
    frames: int = 0

    @property
    def key(self) -> tuple:
        return settings_key(self.config, self.mode)

    @property
    def stats(self) -> dict:
        """Cumulative counters: how often GMCS / STMP / nothing handled a low-quality track, plus frames."""
        if self.handler is not None:
            out = dict(self.handler.stats)
        else:
            out = {"gmcs": 0, "stmp": 0, "none": 0}
        out["frames_recorded"] = self.frames
        out.setdefault("frames", self.frames)
        return out

    def step(self, low: Sequence[Any], high: Sequence[Any], frame_id: int, id_attr: str = "track_id"):
        """Run the handler on host tracks (``low``: unmatched after the first association; ``high``: matched).

        Called every frame (also with an empty ``low``) so that ``handler.stats["steps"]`` counts frames."""
        if self.handler is None:
            return None
        return self.handler.step(make_views(low, id_attr), make_views(high, id_attr), int(frame_id))

    def record(self, tracks: Sequence[Any], frame_id: int, observed: Any, id_attr: str = "track_id") -> None:
        """Feed the handler's history once per frame with every live track (Tracked and Lost)."""
        self.frames += 1
        if self.handler is None:
            return
        observed = np.asarray(observed, dtype=bool)
        if observed.shape != (len(tracks),):
            raise ValueError(f"observed must have one flag per track ({len(tracks)}); got shape {observed.shape}")
        self.handler.record(make_views(tracks, id_attr), int(frame_id), observed)

    def apply_camera_motion(self, warp: Any) -> None:
        """Move the handler's stored history into this frame's coordinates (BoT-SORT-style CMC hosts)."""
        if self.handler is None:
            return
        warp = np.asarray(warp, dtype=np.float64)
        if warp.shape == (3, 3):
            if not np.allclose(warp[2], [0.0, 0.0, 1.0]):
                raise ValueError("the GMCS / STMP history can follow an affine camera motion only, not a homography")
            warp = warp[:2]
        if warp.shape != (2, 3):
            raise ValueError(f"camera-motion warp must be (2, 3); got {warp.shape}")
        if np.array_equal(warp, np.eye(2, 3)):
            return
        self.handler.apply_camera_motion(warp)

    def reset(self) -> None:
        """Clear per-sequence history (the host's ``reset()`` calls this)."""
        self.frames = 0
        if self.handler is not None:
            self.handler.reset()


def get_state(tracker: Any) -> SocialTrackState | None:
    state = tracker.__dict__.get(STATE_ATTR) if hasattr(tracker, "__dict__") else None
    return state if isinstance(state, SocialTrackState) else None


def check_repatch(tracker: Any, key: tuple) -> bool:
    """``False`` if unpatched, ``True`` if patched with the same settings; ``ValueError`` if patched differently."""
    state = get_state(tracker)
    if state is None:
        return False
    if state.key == key:
        return True
    old = dict(state.key[1])
    new = dict(key[1])
    diff = {k: (old.get(k), new.get(k)) for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)}
    if state.key[0] != key[0]:
        diff["kf_mode"] = (state.key[0], key[0])
    raise ValueError(
        f"{type(tracker).__name__} is already patched with different settings {diff} (old, new); "
        "call unpatch(tracker) first or use a fresh tracker"
    )


def attach_state(tracker: Any, state: SocialTrackState) -> None:
    setattr(tracker, STATE_ATTR, state)


def detach_state(tracker: Any) -> SocialTrackState:
    state = get_state(tracker)
    if state is None:
        raise ValueError(f"{type(tracker).__name__} is not patched by socialtrack_plugins (nothing to unpatch)")
    delattr(tracker, STATE_ATTR)
    return state
