"""Helpers shared by every host adapter (boxmot, ultralytics, official). Host-agnostic; imports no host.

Stable API (other adapters import these names; signatures do not change without telling every adapter owner):

``resolve_config(config=None, *, vackf=None, gmcs=None, stmp=None) -> SocialTrackConfig``
    ``config`` is a ``SocialTrackConfig``, a preset name, a mapping of its keys, a YAML path (``str`` /
    ``os.PathLike``; keys at top level or under ``socialtrack:``) or ``None`` (``DEFAULT_PRESET``, "plus"). A
    keyword that is not ``None`` overrides the config's toggle; ``None`` keeps it. Anything else -> ``TypeError``;
    bad keys / values -> ``ValueError`` (raised by ``SocialTrackConfig``).

``for_host(config, table, host, host_cmc) -> SocialTrackConfig``
    What a config means on one host: a config equal to a shipped preset takes the settings the adapter's
    ``PRESET_TABLE`` declares for that preset on ``(host, host_cmc)`` (``host`` as ``tracker.socialtrack.host``
    shows it; ``host_cmc``: the host compensates camera motion itself, decided by the adapter at patch time); any
    other config is returned as it is. The building blocks of the tables: ``HOST_MOTION``, ``HOST_ASSOCIATION``,
    ``HOST_TRACKING``. The adapter stores the result as ``state.config``.

``kf_mode(config, adaptive=None) -> "host" | "linear" | "adaptive"``
    Which motion filter a patched tracker runs. ``"host"``: every module off (``needs_handler`` False, VACKF off)
    and ``adaptive`` not given -> the host's own filter is left in place (output identical to unpatched).
    ``"adaptive"``: VACKF with its acceleration law (paper §3.C, Eq. 1-6). ``"linear"``: VACKF with
    ``adaptive=False`` (numerically the host's linear KF, 9-state layout) — used for VACKF with
    ``vackf_acceleration`` False, when a handler module is on but
    VACKF is off, because the pseudo-updates need ``VACKF.update_position``, and when VACKF is off but the
    ``std_weight_position`` / ``std_weight_velocity`` differ from the host's, ``measurement_noise_scale`` is not 1
    or the Mahalanobis bonus is on (the host's filter would ignore them). ``adaptive`` (True / False) forces the
    VACKF kind regardless of the config.

``needs_handler(config) -> bool``  — a ``LowQualityHandler`` module is on (GMCS, STMP, reupdate,
    lost_velocity_decay != 1).
``refuse_unwired(config, adapter, wired)``  — ``ValueError`` naming the options of ``ADAPTER_OPTIONS`` (those that
    need wiring in an adapter) that differ from their defaults although the adapter's ``WIRES`` does not list them.
``valid_detection_mask(xyxy, scores=None) -> np.ndarray[bool]``  — per detection row: every coordinate (and
    score column) finite and ``x2 > x1``, ``y2 > y1`` (a box with area). ``SocialTrackState.screen_detections``
    counts and warns about the rows it rejects; every adapter calls it at its ``update`` entry.

``build_kf(measurement, config, mode, *, noise_config=None) -> VACKF``
    ``measurement`` is "xyah" (ByteTrack layouts) or "xywh" (BoT-SORT layouts). ``mode`` from ``kf_mode`` (not
    "host"). ``noise_config``: boxmot ``KalmanNoiseConfig`` (or None) passed through to VACKF.

``build_handler(kf, config, stmp=None) -> LowQualityHandler | None``
    ``None`` when ``needs_handler(config)`` is False.

``SocialTrackState``  — the object stored as ``tracker.socialtrack`` (attribute name ``STATE_ATTR``), typed:
    ``.config`` (SocialTrackConfig), ``.kf`` (VACKF or None), ``.handler`` (LowQualityHandler or None),
    ``.mode`` (kf_mode), ``.host`` (str, e.g. "boxmot.ByteTrack"), ``.key`` (settings fingerprint),
    ``.host_class`` (the tracker's class before ``patch``; ``unpatch`` restores it), ``.host_kf`` (the host's
    filter before ``patch``), ``.seam`` (:class:`StageSeam`, per-frame bookkeeping between the association stages),
    ``.frames`` (frames seen by ``record`` since the last ``reset``), ``.stats`` (dict: a copy of ``handler.stats``
    — cumulative over resets: "gmcs", "stmp", "none" (low-quality tracks handled by each), "frames", "steps" — or
    zero counters without a handler; plus "frames_recorded" = ``.frames`` and "dropped_detections" (rows refused by
    ``.screen_detections``, cumulative)), ``.screen_detections(xyxy, scores)`` (None if every row is valid, else
    the keep mask; counts the rest and warns once per tracker),
    ``.step(low, high, frame_id, id_attr=...)`` -> HandlerStepResult | None  (passes the host
    tracks to a ``LowQualityHandler`` with their id attribute ``id_attr``, wraps them in ``TrackView`` for any
    other handler object),
    ``.reupdate(tracks, frame_id, measurements, id_attr=...)`` (``config.reupdate``; before ``record``),
    ``.record(tracks, frame_id, observed, id_attr=...)`` (once per frame, every live track),
    ``.reset()`` (clears the handler's history; call from the host's ``reset()``),
    ``.apply_camera_motion(warp)`` (hosts with global camera-motion compensation: once per frame, with the (2, 3)
    affine applied to the track states, before ``step``; maps the handler's history into this frame).

``HostOptions(new_track_thresh=None, iou="host", cmc="host")``  — the host-emulation options every adapter's
    ``patch(..., **host_options)`` / ``apply_protocol(tracker, **host_options)`` takes (plus ``camera_motion=``, a
    camera-motion source to install); see the class. Stored as ``tracker.socialtrack_options`` (``OPTIONS_ATTR``).
    An adapter refuses an option its host cannot honour with ``ValueError``.
``UnsupportedHostError``  — the one "not a tracker this adapter supports" error (a ``TypeError`` and a
    ``ValueError``, so ``except TypeError`` keeps working).
``iou_plus_one(a, b)``  — IoU with the "+1 pixel" convention of the official trackers (the ``iou="official"``
    option).
``SubclassPickleMixin``  — base of every generated ``Social<Host>`` subclass: ``copy`` / ``pickle`` rebuild the
    generated class from its host class (so generated classes for user subclasses pickle too).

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

The contract every adapter module implements (same signatures in boxmot, ultralytics, official):
``patch(tracker, *, vackf=None, gmcs=None, stmp=None, config=None, adaptive=None, stmp_model=None,
**host_options) -> tracker``, ``unpatch(tracker) -> tracker``, ``is_patched(tracker) -> bool``,
``apply_protocol(tracker, **host_options) -> tracker``, ``register(config=None, *, vackf=None, gmcs=None,
stmp=None)``, ``unregister()``. A patched tracker is an instance of a generated subclass ``Social<Host>`` (its
``__class__`` is swapped; the host class is its base), so ``copy.deepcopy`` gives an independent tracker and
``pickle`` round-trips the patch.

Nothing here patches anything or keeps module-level mutable state.
"""
from __future__ import annotations

import importlib
import os
import warnings
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

import socialtrack_plugins.kernels as _kernels
from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.motion.cmc import is_identity, normalise_warp

__all__ = [
    "OPTIONS_ATTR",
    "ADAPTER_OPTIONS",
    "DEFAULT_PRESET",
    "HOST_ASSOCIATION",
    "HOST_MOTION",
    "HOST_TRACKING",
    "for_host",
    "refuse_unwired",
    "tlwh_to_measurement",
    "STATE_ATTR",
    "HostOptions",
    "StageSeam",
    "ConstructorPatchMixin",
    "HOST_OPTION_NAMES",
    "SubclassPickleMixin",
    "check_host_option_names",
    "UnsupportedHostError",
    "get_options",
    "iou_plus_one",
    "set_options",
    "MEASUREMENTS",
    "SocialTrackState",
    "TrackView",
    "valid_detection_mask",
    "attach_state",
    "build_handler",
    "build_kf",
    "needs_handler",
    "state_xyxy",
    "xywh_to_xyxy",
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
OPTIONS_ATTR = "socialtrack_options"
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
    """Turn any accepted config form into a ``SocialTrackConfig`` (``None``: ``DEFAULT_PRESET``) and apply the toggle
    keywords."""
    cfg = SocialTrackConfig.coerce(DEFAULT_PRESET if config is None else config)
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
        return "adaptive" if config.vackf_acceleration else "linear"
    if (needs_handler(config) or config.mahalanobis_weight > 0
            or config.std_weight_position != _DEFAULTS.std_weight_position
            or config.std_weight_velocity != _DEFAULTS.std_weight_velocity
            or config.measurement_noise_scale != _DEFAULTS.measurement_noise_scale):
        return "linear"  # the host's filter cannot take the handler's pseudo-updates or other noise weights
    return "host"


def needs_handler(config: SocialTrackConfig) -> bool:
    """Whether a ``LowQualityHandler`` module is on (GMCS, STMP, reupdate, lost_velocity_decay)."""
    return bool(config.gmcs or config.stmp or config.reupdate
                or config.lost_velocity_decay != 1.0)


_DEFAULTS = SocialTrackConfig()
#: the preset ``patch()`` and ``register()`` use when no config is given
DEFAULT_PRESET = "plus"
#: a host that compensates camera motion itself keeps its own motion model: its linear Kalman filter (as VACKF's
#: constant-velocity case, numerically the same, batched with its camera-motion step) and velocity noise, no frame
#: shift, no re-update of re-found tracks, no lost-track velocity decay, no Mahalanobis bonus
HOST_MOTION: dict[str, Any] = {"vackf_acceleration": False,
                               "std_weight_velocity": _DEFAULTS.std_weight_velocity, "frame_shift": False,
                               "reupdate": False, "lost_velocity_decay": 1.0, "mahalanobis_weight": 0.0}
#: the host's own association cost and output box
HOST_ASSOCIATION: dict[str, Any] = {"confidence_weight": 0.0, "output_detection_box": False,
                                    "height_modulated_iou": False}
#: the host's own tracking: every module and option off
HOST_TRACKING: dict[str, Any] = {**_DEFAULTS.to_dict(), "vackf": False, "gmcs": False, "stmp": False}
#: the options that need wiring in an adapter (host attributes, association seams, the output); each adapter lists
#: those it wires in its ``WIRES`` and refuses the others (``refuse_unwired``)
ADAPTER_OPTIONS = ("reupdate", "output_detection_box", "frame_shift", "mahalanobis_weight", "confidence_weight",
                   "height_modulated_iou")

#: an adapter's ``PRESET_TABLE``: (host, the host compensates camera motion) -> {preset name: settings}
PresetTable = Mapping[tuple[str, bool], Mapping[str, Mapping[str, Any]]]


def for_host(config: SocialTrackConfig, table: PresetTable, host: str, host_cmc: bool) -> SocialTrackConfig:
    """``config`` as it runs on ``host`` (with or without its own camera motion, ``host_cmc``): a config equal to a
    shipped preset takes the settings ``table`` declares for that preset there; any other config runs as given."""
    name = config.preset_name
    if name is None:
        return config
    try:
        settings = table[(host, bool(host_cmc))]
    except KeyError:
        raise ValueError(f"no preset table entry for host {host!r} (camera motion {bool(host_cmc)}); the adapter's "
                         f"PRESET_TABLE has {sorted(table)}") from None
    return config.replace(**settings[name]) if settings.get(name) else config


def tlwh_to_measurement(tlwh: Any, measurement: str) -> np.ndarray:
    """(M, 4) boxes ``x, y, w, h`` (top-left, pixels) in a filter's measurement space: ``xyah`` (centre, w / h, h)
    or ``xywh`` (centre, w, h)."""
    b = np.asarray(tlwh, dtype=np.float64).reshape(-1, 4)
    w, h = b[:, 2], b[:, 3]
    size = w / np.where(h > 0, h, 1.0) if measurement == "xyah" else w
    return np.stack([b[:, 0] + w / 2, b[:, 1] + h / 2, size, h], axis=1)


def refuse_unwired(config: SocialTrackConfig, adapter: str, wired: Sequence[str]) -> None:
    """``ValueError`` naming the options of ``ADAPTER_OPTIONS`` that differ from their defaults although ``wired``
    (the adapter's ``WIRES``) does not list them."""
    bad = [n for n in ADAPTER_OPTIONS if n not in wired and getattr(config, n) != getattr(_DEFAULTS, n)]
    if bad:
        raise ValueError(f"{adapter}: SocialTrackConfig option(s) {bad} are not wired into this host's adapter; it "
                         f"wires {list(wired) or 'none of them'}; leave the others at their defaults here")


def settings_key(config: SocialTrackConfig, mode: str) -> tuple:
    """Hashable fingerprint of a patch's settings (used to tell a repeated patch from a conflicting one)."""
    if mode not in _MODES:
        raise ValueError(f"mode must be one of {_MODES}; got {mode!r}")
    return (mode, tuple(sorted(config.to_dict().items())))


def build_kf(measurement: str, config: SocialTrackConfig, mode: str, *, noise_config: Any = None):
    """Construct the VACKF a patched tracker uses (``mode`` "linear" -> ``adaptive=False``; ``own_states``: its
    per-track ``update`` sees only states it produced)."""
    if measurement not in MEASUREMENTS:
        raise ValueError(f"measurement must be one of {MEASUREMENTS}; got {measurement!r}")
    if mode not in ("linear", "adaptive"):
        raise ValueError(f"build_kf needs mode 'linear' or 'adaptive'; got {mode!r}")
    from socialtrack_plugins.motion import VACKF

    return VACKF(measurement=measurement, adaptive=(mode == "adaptive"), config=config, noise_config=noise_config,
                 own_states=True)


def build_handler(kf: Any, config: SocialTrackConfig, stmp: Any = None):
    """The GMCS / STMP (and SocialTrack+) handler for ``kf`` (``None`` when ``needs_handler`` is False)."""
    if not needs_handler(config):
        return None
    if kf is None:
        raise ValueError("GMCS / STMP need a VACKF (its update_position); got kf=None")
    from socialtrack_plugins.social.handler import LowQualityHandler

    return LowQualityHandler(kf, config, stmp=stmp)


# ---------------------------------------------------------------------------------------------------------------
# detections at the boundary
# ---------------------------------------------------------------------------------------------------------------
#: ``extra`` of ``kernels.boxes_valid`` when there are no score columns
_NO_EXTRA = np.empty((0, 0))


def valid_detection_mask(xyxy: Any, scores: Any = None) -> np.ndarray:
    """(N,) bool: row ``i`` of the (N, 4) ``x1, y1, x2, y2`` boxes is finite with ``x2 > x1`` and ``y2 > y1``, and
    its ``scores`` entry (an (N,) array or (N, k) columns, e.g. score and class) is finite."""
    boxes = np.asarray(xyxy, dtype=np.float64).reshape(-1, 4)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(boxes).all(axis=1) & (boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])
    if scores is not None:
        extra = np.asarray(scores, dtype=np.float64).reshape(len(boxes), -1)
        ok &= np.isfinite(extra).all(axis=1)
    return ok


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


def _reads_host_tracks(handler: Any, method: str) -> bool:
    """Whether ``handler.<method>`` reads host tracks directly (keyword ``id_attr``): ``LowQualityHandler``'s own
    method, or a wrapper marked with the attribute ``reads_host_tracks = True`` that passes its keywords on. Any
    other handler or wrapper (a subclass overriding it, a test spy) gets ``TrackView``s as before."""
    from socialtrack_plugins.social.handler import LowQualityHandler  # (imported once a handler was built)

    fn = getattr(handler, method, None)
    return getattr(fn, "__func__", None) is getattr(LowQualityHandler, method) or \
        getattr(fn, "reads_host_tracks", False) is True


def observed_mask(tracks: Sequence[Any], frame_id: int, attr: str = "frame_id") -> np.ndarray:
    """Boolean array: was each track updated with a real detection in frame ``frame_id``? (see module doc)."""
    return np.fromiter((getattr(t, attr) == frame_id for t in tracks), dtype=bool, count=len(tracks))


# ---------------------------------------------------------------------------------------------------------------
# per-tracker state object (tracker.socialtrack)
# ---------------------------------------------------------------------------------------------------------------
class UnsupportedHostError(TypeError, ValueError):
    """The object is not a tracker (or module layout) the adapter supports. A ``TypeError`` (wrong kind of object)
    and a ``ValueError`` (for callers that caught the adapters' earlier ``ValueError``)."""


_HOST_OR_OFFICIAL = ("host", "official")


@dataclass(frozen=True)
class HostOptions:
    """Host-emulation options (the official ByteTrack / BoT-SORT protocol on a host that differs from it).

    ``new_track_thresh``: score a leftover first-stage detection needs to start a track (boxmot ``ByteTrack``:
    its ``det_thresh``, which boxmot sets to ``track_thresh``; the official code uses ``track_thresh + 0.1``).
    ``None`` keeps the host's value.
    ``iou``: "host" keeps the host's IoU; "official" uses :func:`iou_plus_one` (the official trackers' "+1 pixel"
    convention) in every association stage (boxmot only).
    ``cmc``: camera-motion formula of BoT-SORT hosts (boxmot ``BotSort``): "host" = boxmot's warped-corner box
    (``motion.cmc.aabb_camera_motion``; for the 9-state tracks of a patched tracker too), "official" = BoT-SORT's
    ``kron(I4, R)`` (``motion.cmc.camera_motion``), for unpatched and patched trackers alike.
    """

    new_track_thresh: float | None = None
    iou: str = "host"
    cmc: str = "host"

    def __post_init__(self) -> None:
        t = self.new_track_thresh
        if t is not None and (isinstance(t, bool) or not isinstance(t, (int, float, np.floating))
                              or not np.isfinite(t) or not 0.0 <= float(t) <= 1.0):
            raise ValueError(f"new_track_thresh must be a score in [0, 1] or None; got {t!r}")
        for name in ("iou", "cmc"):
            if getattr(self, name) not in _HOST_OR_OFFICIAL:
                raise ValueError(f"{name} must be one of {_HOST_OR_OFFICIAL}; got {getattr(self, name)!r}")

    @property
    def is_default(self) -> bool:
        return self == HostOptions()


def get_options(tracker: Any) -> HostOptions:
    """The tracker's host options (defaults when none were applied)."""
    opts = tracker.__dict__.get(OPTIONS_ATTR) if hasattr(tracker, "__dict__") else None
    return opts if isinstance(opts, HostOptions) else HostOptions()


def set_options(tracker: Any, options: HostOptions) -> None:
    setattr(tracker, OPTIONS_ATTR, options)


def iou_plus_one(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of (N,4) x (M,4) ``x1,y1,x2,y2`` boxes with the "+1 pixel" convention of the official trackers
    (cython_bbox ``bbox_overlaps``: width = x2 - x1 + 1), as an (N, M) matrix."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    area_a = (a[:, 2] - a[:, 0] + 1) * (a[:, 3] - a[:, 1] + 1)
    area_b = (b[:, 2] - b[:, 0] + 1) * (b[:, 3] - b[:, 1] + 1)
    iw = np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0]) + 1
    ih = np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1]) + 1
    inter = np.clip(iw, 0, None) * np.clip(ih, 0, None)
    return inter / (area_a[:, None] + area_b[None, :] - inter)


@dataclass(eq=False)
class StageSeam:
    """Per-frame bookkeeping of a host whose seam is a sequence of calls inside one ``update`` (``clear()`` at the
    start of every frame): ``stage`` (how far the frame got), ``pool`` (the first association's tracks), ``low`` /
    ``high`` (unmatched / matched after the first association), ``depth`` (nesting guard), ``warped`` (the
    handler's history already followed this frame's camera motion)."""

    stage: int = 0
    pool: list = field(default_factory=list)
    low: list = field(default_factory=list)
    high: list = field(default_factory=list)
    depth: int = 0
    warped: bool = False
    shift_dets: Any = None  # (M, 4) the frame's high-score boxes for a frame shift at a later seam (trackers)
    first_cost: bool = False  # the next cost call is the first association's (ultralytics, official)
    first_dets: Any = None  # (M, 4) the first association's detections in the filter's measurement space (official)

    def clear(self) -> None:
        self.stage, self.depth, self.warped = 0, 0, False
        self.pool, self.low, self.high = [], [], []
        self.shift_dets = None
        self.first_cost, self.first_dets = False, None


def xywh_to_xyxy(xywh: Any) -> np.ndarray:
    """(N, 4) ``cx, cy, w, h`` -> (N, 4) ``x1, y1, x2, y2`` (float64)."""
    b = np.asarray(xywh, dtype=np.float64).reshape(-1, 4)
    return np.column_stack([b[:, 0] - b[:, 2] / 2, b[:, 1] - b[:, 3] / 2, b[:, 0] + b[:, 2] / 2,
                            b[:, 1] + b[:, 3] / 2])


def state_xyxy(tracks: Sequence[Any], measurement: str) -> np.ndarray:
    """(N, 4) ``x1, y1, x2, y2`` boxes of the tracks' ``mean[:4]`` in the filter layout ``measurement`` ("xyah":
    centre, w / h, h; "xywh": centre, w, h)."""
    if not len(tracks):
        return np.zeros((0, 4))
    m = np.array([t.mean[:4] for t in tracks], dtype=np.float64)
    if measurement == "xyah":
        m[:, 2] *= m[:, 3]
    return xywh_to_xyxy(m)


def _rebuild_subclass(adapter: str, host_class: type) -> Any:
    cls = importlib.import_module(adapter).social_class_for(host_class)
    return cls.__new__(cls)


class SubclassPickleMixin:
    """Makes instances of generated ``Social<Host>`` classes copyable and picklable: the generated class is found
    again through ``<adapter>.social_class_for(host_class)``; the instance ``__dict__`` is the state."""

    _st_adapter: str = ""  # module of the adapter that generated the class
    _st_base: type = object  # the host class the generated class extends

    def __reduce_ex__(self, protocol: int):
        return (_rebuild_subclass, (type(self)._st_adapter, type(self)._st_base), self.__dict__.copy())


class ConstructorPatchMixin(SubclassPickleMixin):
    """``Social<Host>(*host_args, socialtrack=None, vackf=None, gmcs=None, stmp=None, adaptive=None,
    **host_kwargs)``: build the host, then ``<adapter>.patch`` it (``socialtrack`` defaults to the class's
    ``_socialtrack_default_config``, which ``register()`` sets). ``patch`` on an existing instance swaps its class
    without calling this."""

    _socialtrack_default_config: Any = None
    _socialtrack_registered = False

    def __init__(self, *args: Any, socialtrack: Any = None, vackf: bool | None = None, gmcs: bool | None = None,
                 stmp: bool | None = None, adaptive: bool | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        config = socialtrack if socialtrack is not None else type(self)._socialtrack_default_config
        importlib.import_module(type(self)._st_adapter).patch(self, vackf=vackf, gmcs=gmcs, stmp=stmp, config=config,
                                                               adaptive=adaptive)


HOST_OPTION_NAMES = ("new_track_thresh", "iou", "cmc", "camera_motion")


def check_host_option_names(host_options: Mapping[str, Any]) -> None:
    """``TypeError`` naming any keyword of ``patch(..., **host_options)`` that is not a host option."""
    unknown = sorted(set(host_options) - set(HOST_OPTION_NAMES))
    if unknown:
        raise TypeError(f"patch() got unknown keyword(s) {unknown}; host options are {', '.join(HOST_OPTION_NAMES)}")


@dataclass(eq=False)
class SocialTrackState:
    """What a patched tracker carries as ``tracker.socialtrack`` (see the module docstring)."""

    config: SocialTrackConfig
    mode: str
    host: str
    kf: Any = None
    handler: Any = None
    frames: int = 0
    host_class: type | None = None
    host_kf: Any = None
    seam: StageSeam = field(default_factory=StageSeam)
    dropped_detections: int = 0  # detection rows refused by ``screen_detections`` (cumulative over resets)
    warned_dropped: bool = False
    shifted_frames: int = 0  # frames whose pool ``frame_shift`` moved (cumulative over resets)
    first_cost_frame: int = -1  # the host frame whose first association cost call has run (boxmot ByteTrack)
    mahalanobis_frames: int = 0  # first associations whose cost got a Mahalanobis bonus (cumulative over resets)
    last_shift: Any = None  # the previous ``shift_pool`` call's applied shift (2,), None where none was applied
    confidences: Any = None  # a ``confidence_weight*`` > 0: the ConfidenceMemory (social/confidence.py)
    confidence_frames: int = 0  # associations whose cost got the confidence term (cumulative over resets)
    cost_depth: int = 0  # > 0 inside the host's fused first / unconfirmed cost call (boxmot ByteTrack)
    second_cost_frame: int = -1  # the host frame whose second association cost call has run (boxmot ByteTrack)

    def __post_init__(self) -> None:
        if self.confidences is None and self.config.confidence_weight > 0:
            from socialtrack_plugins.social.confidence import ConfidenceMemory

            self.confidences = ConfidenceMemory()

    @property
    def records(self) -> bool:
        """Whether the adapter must call ``record`` every frame (a handler or the confidence memory is on)."""
        return self.handler is not None or self.confidences is not None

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
        out["dropped_detections"] = self.dropped_detections
        if self.config.frame_shift:
            out["frame_shift"] = self.shifted_frames
        if self.config.mahalanobis_weight > 0:
            out["mahalanobis"] = self.mahalanobis_frames
        if self.confidences is not None:
            out["confidence"] = self.confidence_frames
        return out

    def confidence_cost(self, tracks: Sequence[Any], cost: Any, det_scores: Any, thresh: float, weight: float,
                        id_attr: str = "track_id") -> Any:
        """``config.confidence_weight`` (``weight``): an association's ``cost`` (len(tracks), len(detections))
        with ``weight * |c_hat - s|`` added inside the host's gate ``thresh`` (social/confidence.py); ``cost``
        itself where the memory is off, the weight is 0 or no track has an observed score."""
        if self.confidences is None or weight <= 0 or not len(tracks) or not len(det_scores):
            return cost
        from socialtrack_plugins.social.confidence import confidence_bonus
        from socialtrack_plugins.social.cost import apply_bonus

        expected, known = self.confidences.query([getattr(t, id_attr) for t in tracks])
        if not known.any():
            return cost
        self.confidence_frames += 1
        return apply_bonus(cost, confidence_bonus(expected, known, det_scores, weight), thresh)

    def mahalanobis_cost(self, tracks: Sequence[Any], cost: Any, det_boxes: Any, thresh: float) -> Any:
        """``config.mahalanobis_weight``: the first association's ``cost`` (len(tracks), len(detections)) with the
        Mahalanobis bonus subtracted inside the host's gate ``thresh`` (social/mahalanobis.py). ``det_boxes``
        (len(detections), 4): the detections in the filter's measurement space (xyah / xywh); the tracks carry
        this patch's VACKF states (``mean`` (9,), ``covariance`` (9, 9))."""
        if self.config.mahalanobis_weight <= 0 or not len(tracks) or not len(det_boxes):
            return cost
        from socialtrack_plugins.social.cost import apply_bonus
        from socialtrack_plugins.social.mahalanobis import mahalanobis_bonus

        means = np.array([t.mean for t in tracks], dtype=np.float64)
        covs = np.array([t.covariance for t in tracks], dtype=np.float64)
        if means.shape != (len(tracks), 9) or covs.shape != (len(tracks), 9, 9):
            raise ValueError(f"mahalanobis_weight: tracks must carry 9-state VACKF means and covariances; got "
                             f"{means.shape[1:]} and {covs.shape[1:]}")
        S = covs[:, :4, :4].copy()
        S[:, range(4), range(4)] += self.kf._meas_var(means, 0.0)
        bonus = mahalanobis_bonus(means[:, :4], S, det_boxes, self.config.mahalanobis_weight,
                                  self.config.mahalanobis_chi2)
        self.mahalanobis_frames += 1
        return apply_bonus(cost, bonus, thresh)

    def shift_pool(self, tracks: Sequence[Any], boxes_xyxy: Any, voting: Any, dets_xyxy: Any) -> np.ndarray | None:
        """``config.frame_shift``: estimate the frame shift from the voting tracks' predicted boxes (``boxes_xyxy``
        rows where ``voting``) and the detections, and move every track's ``mean[:2]`` by it (in place); returns
        the shift (2,) in pixels, or ``None`` where the gates did not pass (social/frame_shift.py)."""
        from socialtrack_plugins.social.frame_shift import frame_shift

        cfg = self.config
        boxes = np.asarray(boxes_xyxy, dtype=np.float64).reshape(-1, 4)
        res = frame_shift(boxes[np.asarray(voting, dtype=bool)], dets_xyxy, min_iou=cfg.frame_shift_min_iou,
                          min_pairs=cfg.frame_shift_min_pairs, coherence=cfg.frame_shift_coherence,
                          significance=cfg.frame_shift_significance, rounds=cfg.frame_shift_rounds,
                          prior=self.last_shift)
        self.last_shift = np.array(res.shift, dtype=np.float64) if res.applied else None
        if not res.applied:
            return None
        self.shifted_frames += 1
        dx, dy = float(res.shift[0]), float(res.shift[1])
        for t in tracks:
            t.mean[0] += dx
            t.mean[1] += dy
        return res.shift

    def screen_detections(self, xyxy: Any, scores: Any = None) -> np.ndarray | None:
        """``None`` when every detection row is valid (:func:`valid_detection_mask`), else the (N,) keep mask; the
        rejected rows are counted in ``stats["dropped_detections"]`` and the first time they occur in this tracker
        a ``RuntimeWarning`` names how many and why."""
        if _kernels.ENABLED:  # the common case, every row valid, in one compiled pass (kernels.boxes_valid)
            boxes = np.asarray(xyxy, dtype=np.float64).reshape(-1, 4)
            extra = (_NO_EXTRA if scores is None or not len(boxes)
                     else np.asarray(scores, dtype=np.float64).reshape(len(boxes), -1))
            if _kernels.boxes_valid(boxes, extra):
                return None
        keep = valid_detection_mask(xyxy, scores)
        if keep.all():
            return None
        bad = int((~keep).sum())
        self.dropped_detections += bad
        if not self.warned_dropped:
            self.warned_dropped = True
            warnings.warn(f"{self.host}: dropped {bad} detection(s) with a non-finite value or a zero / negative "
                          "width or height before the tracker (counted in tracker.socialtrack.stats"
                          "['dropped_detections']; warned once per tracker)", RuntimeWarning, stacklevel=3)
        return keep

    def step(self, low: Sequence[Any], high: Sequence[Any], frame_id: int, id_attr: str = "track_id"):
        """Run the handler on host tracks (``low``: unmatched after the first association; ``high``: matched).

        Called every frame (also with an empty ``low``) so that ``handler.stats["steps"]`` counts frames."""
        if self.handler is None:
            return None
        if _reads_host_tracks(self.handler, "step"):  # the host tracks as they are, read through ``id_attr``
            return self.handler.step(low, high, int(frame_id), id_attr=id_attr)
        return self.handler.step(make_views(low, id_attr), make_views(high, id_attr), int(frame_id))

    def reupdate(self, tracks: Sequence[Any], frame_id: int, measurements: Any, id_attr: str = "track_id") -> int:
        """``handler.reupdate`` on host tracks updated with a real detection this frame (``config.reupdate``);
        ``measurements`` (N, 4) in the filter's measurement space. Call before ``record``."""
        if self.handler is None or not self.config.reupdate or not len(tracks):
            return 0
        if _reads_host_tracks(self.handler, "reupdate"):
            return self.handler.reupdate(tracks, int(frame_id), measurements, id_attr=id_attr)
        return self.handler.reupdate(make_views(tracks, id_attr), int(frame_id), measurements)

    def record(self, tracks: Sequence[Any], frame_id: int, observed: Any, id_attr: str = "track_id") -> None:
        """Feed the handler's history (and the confidence memory) once per frame with every live track (Tracked and
        Lost)."""
        self.frames += 1
        if self.handler is None and self.confidences is None:
            return
        observed = np.asarray(observed, dtype=bool)
        if observed.shape != (len(tracks),):
            raise ValueError(f"observed must have one flag per track ({len(tracks)}); got shape {observed.shape}")
        if self.confidences is not None:  # (the tracks' ``conf``: the score of their last detection, boxmot)
            ids = [getattr(t, id_attr) for t in tracks]
            self.confidences.record(ids, [float(t.conf) if o else 0.0 for t, o in zip(tracks, observed)], observed)
        if self.handler is None:
            return
        if _reads_host_tracks(self.handler, "record"):
            self.handler.record(tracks, int(frame_id), observed, id_attr=id_attr)
        else:
            self.handler.record(make_views(tracks, id_attr), int(frame_id), observed)

    def apply_camera_motion(self, warp: Any) -> None:
        """Move the handler's stored history into this frame's coordinates (BoT-SORT-style CMC hosts)."""
        if self.handler is None:
            return
        warp = normalise_warp(warp)
        if is_identity(warp):
            return
        self.handler.apply_camera_motion(warp)

    def reset(self) -> None:
        """Clear per-sequence history (the host's ``reset()`` calls this)."""
        self.frames = 0
        self.first_cost_frame = -1
        self.second_cost_frame = -1
        self.cost_depth = 0
        self.last_shift = None
        if self.confidences is not None:
            self.confidences.reset()
        if self.handler is not None:
            self.handler.reset()


def get_state(tracker: Any) -> SocialTrackState | None:
    """The tracker's ``SocialTrackState`` or ``None`` if it is not patched."""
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
