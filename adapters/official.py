"""SocialTrack plug-ins for the official ByteTrack and BoT-SORT code layouts.

Hosts (neither repository is installable; the user has its source on ``sys.path``):

* official ByteTrack, ``yolox.tracker.byte_tracker`` (ifzhang/ByteTrack): ``STrack`` with the class attribute
  ``shared_kalman`` used by the static ``STrack.multi_predict``; ``BYTETracker(args, frame_rate=30)`` with
  ``kalman_filter`` (used for initiate / update through ``track.kalman_filter``) and an inline
  ``update(output_results, img_info, img_size)``; xyah state.
* official BoT-SORT, ``tracker.bot_sort`` (NirAharon/BoT-SORT): the same plus the static ``STrack.multi_gmc``
  (camera motion, an 8x8 ``kron(I4, R)``) and ``BoTSORT(args, frame_rate=30)`` with ``update(output_results, img)``;
  xywh state.

Seams (decided here, because ``update()`` is one inline function with no hook):

1. ``patch_module(module)`` — process-wide but behaviour-neutral for unpatched trackers:

   * ``STrack.multi_predict`` becomes a dispatcher: tracks whose mean has 9 states (made by a patched tracker's
     VACKF) are predicted in one batch per filter instance with ``track.kalman_filter.multi_predict`` (Eq. 1-3),
     after the host's zeroing of the size velocity of non-Tracked tracks (index 7 for ByteTrack, 6 and 7 for
     BoT-SORT); every other track goes to the original ``multi_predict`` (and so to ``STrack.shared_kalman``).
     ``STrack.shared_kalman`` itself is left alone: replacing it would hand 8-state tracks of unpatched trackers to
     a 9-state filter.
   * BoT-SORT: ``STrack.multi_gmc`` becomes a dispatcher the same way; 9-state tracks go to
     ``socialtrack_plugins.motion.camera_motion`` (``kron(I4, R)`` on the host's 8 states, acceleration scaled by the speed factor;
     widths and heights floored at VACKF's ``MIN_SIZE`` afterwards, since the rotation can turn a thin box's width negative),
     8-state tracks to the original; inside a patched tracker's ``update()`` the GMCS / STMP history is warped
     once per frame with the same matrix.
   * the module's global ``matching`` (the only name through which ``update()`` reaches the association
     functions) becomes a proxy that forwards every attribute to the real ``matching`` module. Outside a patched
     tracker's ``update()`` the proxy only forwards.

2. ``patch(tracker)`` — per instance: ``tracker.kalman_filter`` becomes the VACKF (so new tracks are 9-state) and
   the instance's class becomes the generated subclass ``Social<Host>`` whose ``update`` wraps the host's (so
   ``copy.deepcopy`` and ``pickle`` keep the patch). While it runs, the ``matching`` proxy
   follows the official call order, which is the same in both repositories:

   ``iou_distance(strack_pool, detections)``  (1st association)  ->  ``linear_assignment(...)`` giving
   ``matches, u_track`` -> the host applies the first-stage updates -> ``iou_distance(r_tracked_stracks,
   detections_second)`` (2nd association) -> ``linear_assignment`` -> ``iou_distance(unconfirmed, ...)``.

   The GMCS / STMP pseudo-update (paper Algorithm 1) runs at the start of the 2nd ``iou_distance`` call with
   ``low = [strack_pool[i] for i in u_track]`` (Tracked and Lost) and ``high`` = the first-stage matches, already
   updated — i.e. after the first association and before the second, so the second association sees the
   compensated boxes. The wrapper checks that the 2nd call's tracks are a subset of ``low`` and that all three
   calls happened; if the host's call order differs it raises ``RuntimeError`` instead of patching the wrong
   place. After the host's update it records every live track for STMP's history.

   SocialTrack+ camera-aware switches:
   a BoT-SORT whose ``gmc.method`` is not "none" counts as compensating camera motion (decided at patch time).
   ``frame_shift``: at the 1st ``iou_distance`` call the pool is moved by the frame shift of the detections
   (``SocialTrackState.shift_pool``; the Tracked tracks vote) before the host computes the cost.
   ``mahalanobis_weight``: the 1st ``linear_assignment`` gets the host's (fused) cost minus the Mahalanobis bonus
   inside its ``thresh`` (``SocialTrackState.mahalanobis_cost``; the detections from the 1st ``iou_distance``).
   ``reupdate`` / ``confidence_weight*`` are boxmot-only and
   refused. Before the host's ``update``, rows of ``output_results`` with a non-finite value or no area are
   dropped (``SocialTrackState.screen_detections``).

Known host traits that stay as they are: ``BaseTrack._count`` is a process-global id counter (BoT-SORT clears it
in every ``BoTSORT.__init__``), the official trackers have no ``reset()`` (the official evaluators build a new
tracker per sequence — patch each new one), and both repositories use ``np.float``, removed in NumPy >= 1.24
(``np.float = float`` before importing them).
"""
from __future__ import annotations

import contextvars
import functools
import importlib
import sys
import types
import weakref
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from socialtrack_plugins.adapters._common import (
    HOST_ASSOCIATION,
    HOST_MOTION,
    check_host_option_names,
    HostOptions,
    SocialTrackState,
    ConstructorPatchMixin,
    UnsupportedHostError,
    attach_state,
    build_handler,
    build_kf,
    check_repatch,
    for_host,
    detach_state,
    get_state,
    kf_mode,
    observed_mask,
    refuse_unwired,
    tlwh_to_measurement,
    resolve_config,
    settings_key,
)
from socialtrack_plugins.config import SocialTrackConfig

__all__ = ["FLAVOURS", "PRESET_TABLE", "WIRES", "effective_config", "UnsupportedHostError", "apply_protocol", "install_gmc", "is_patched", "patch", "patch_module",
           "register", "social_class_for", "unpatch", "unpatch_module", "unregister"]

_MARK = "_socialtrack_module_patch"

#: the options of ``_common.ADAPTER_OPTIONS`` this adapter wires
WIRES = ("frame_shift", "mahalanobis_weight")
#: what each shipped preset means on the official layouts: (host, compensates camera motion) -> preset -> the
#: settings that replace the preset's (docs/adapters.md): the host's association and lifecycle
PRESET_TABLE = {
    (f"official.{name}", cmc): dict.fromkeys(("plus", "crossing"),
                                             {**HOST_ASSOCIATION, "reupdate": False, **(HOST_MOTION if cmc else {})})
    for name in ("BYTETracker", "BoTSORT") for cmc in (False, True)
}


@dataclass(frozen=True)
class _Flavour:
    name: str
    tracker_class: str
    measurement: str
    zero_on_lost: tuple
    has_multi_gmc: bool


FLAVOURS = {
    "bytetrack": _Flavour("bytetrack", "BYTETracker", "xyah", (7,), False),
    "botsort": _Flavour("botsort", "BoTSORT", "xywh", (6, 7), True),
}


@dataclass(eq=False)
class _ModulePatch:
    module: types.ModuleType
    flavour: _Flavour
    multi_predict: Callable
    multi_gmc: Callable | None
    matching: Any
    trackers: "weakref.WeakSet" = field(default_factory=weakref.WeakSet)


# the update() in progress on this thread / task, if it belongs to a patched tracker (None elsewhere)
_SESSION: contextvars.ContextVar = contextvars.ContextVar("socialtrack_official_update", default=None)


# ---------------------------------------------------------------------------------------------------------------
# module level
# ---------------------------------------------------------------------------------------------------------------
def _as_module(module: Any) -> types.ModuleType:
    if isinstance(module, str):
        return importlib.import_module(module)
    if not isinstance(module, types.ModuleType):
        raise UnsupportedHostError(f"patch_module needs a module or a module name; got {type(module).__name__}")
    return module


def _module_flavour(module: types.ModuleType) -> _Flavour:
    name = module.__name__
    if name.startswith(("ultralytics", "boxmot")):
        raise UnsupportedHostError(
            f"{name} is not an official ByteTrack / BoT-SORT module; use socialtrack_plugins.adapters."
            f"{name.split('.')[0]} instead"
        )
    if isinstance(getattr(module, "BoTSORT", None), type):
        flavour = FLAVOURS["botsort"]
    elif isinstance(getattr(module, "BYTETracker", None), type):
        flavour = FLAVOURS["bytetrack"]
    else:
        raise UnsupportedHostError(
            f"module {name} defines neither BYTETracker (official ByteTrack, yolox.tracker.byte_tracker) nor "
            "BoTSORT (official BoT-SORT, tracker.bot_sort)"
        )
    needed = ["STrack", "STrack.multi_predict", "matching", "matching.iou_distance", "matching.linear_assignment"]
    if flavour.has_multi_gmc:
        needed.append("STrack.multi_gmc")
    for dotted in needed:
        obj: Any = module
        for part in dotted.split("."):
            obj = getattr(obj, part, None)
        if obj is None:
            raise UnsupportedHostError(f"module {name} lacks {dotted}, which the official {flavour.name} layout has")
    return flavour


def _static_function(cls: type, name: str) -> Callable:
    raw = cls.__dict__.get(name)
    if isinstance(raw, staticmethod):
        return raw.__func__
    return getattr(cls, name)


def patch_module(module: Any) -> _ModulePatch:
    """Install the dispatchers and the ``matching`` proxy in an official tracker module (idempotent).

    ``module``: the module object or its name (``"yolox.tracker.byte_tracker"``, ``"tracker.bot_sort"``).
    Behaviour-neutral for trackers that are not patched (see the module docstring). Returns the patch record.
    """
    module = _as_module(module)
    existing = module.__dict__.get(_MARK)
    if isinstance(existing, _ModulePatch):
        return existing
    flavour = _module_flavour(module)
    strack = module.STrack
    record = _ModulePatch(
        module=module,
        flavour=flavour,
        multi_predict=_static_function(strack, "multi_predict"),
        multi_gmc=_static_function(strack, "multi_gmc") if flavour.has_multi_gmc else None,
        matching=module.matching,
    )
    strack.multi_predict = staticmethod(_make_predict_dispatch(record))
    if flavour.has_multi_gmc:
        strack.multi_gmc = staticmethod(_make_gmc_dispatch(record))
    module.matching = _MatchingProxy(record)
    setattr(module, _MARK, record)
    return record


def unpatch_module(module: Any) -> None:
    """Restore ``STrack.multi_predict`` / ``multi_gmc`` and ``matching``. ``ValueError`` while patched trackers of
    this module are alive (unpatch them first); a no-op on a module that is not patched."""
    module = _as_module(module)
    record = module.__dict__.get(_MARK)
    if not isinstance(record, _ModulePatch):
        return
    alive = [t for t in record.trackers if get_state(t) is not None]
    if alive:
        raise ValueError(f"{len(alive)} patched tracker(s) of {module.__name__} still alive; unpatch them first")
    module.STrack.multi_predict = staticmethod(record.multi_predict)
    if record.multi_gmc is not None:
        module.STrack.multi_gmc = staticmethod(record.multi_gmc)
    module.matching = record.matching
    delattr(module, _MARK)


def _split_nine(stracks) -> tuple[list, list]:
    nine, other = [], []
    for t in stracks:
        (nine if np.shape(t.mean) == (9,) else other).append(t)
    return nine, other


def _make_predict_dispatch(record: _ModulePatch) -> Callable:
    tracked = getattr(getattr(record.module, "TrackState", None), "Tracked", 1)
    zero = list(record.flavour.zero_on_lost)
    original = record.multi_predict

    def multi_predict(stracks):
        """STrack.multi_predict patched by socialtrack_plugins: 9-state tracks -> their VACKF, others -> host."""
        if len(stracks) == 0:
            return
        nine, other = _split_nine(stracks)
        if other:
            original(other)
        groups: dict[int, list] = {}
        for t in nine:
            groups.setdefault(id(t.kalman_filter), []).append(t)
        for group in groups.values():
            kf = group[0].kalman_filter
            means = np.asarray([t.mean for t in group], dtype=np.float64)
            covs = np.asarray([t.covariance for t in group], dtype=np.float64)
            lost = np.fromiter((t.state != tracked for t in group), dtype=bool, count=len(group))
            means[np.ix_(lost, zero)] = 0.0  # host: size velocity of non-Tracked tracks zeroed before predict
            means, covs = getattr(kf, "multi_predict_own", kf.multi_predict)(means, covs)
            for t, m, c in zip(group, means, covs):
                t.mean, t.covariance = m, c

    return multi_predict


def _make_gmc_dispatch(record: _ModulePatch) -> Callable:
    original = record.multi_gmc

    def multi_gmc(stracks, H=np.eye(2, 3)):
        """STrack.multi_gmc patched by socialtrack_plugins: 9-state tracks -> 9-state camera motion."""
        if len(stracks) == 0:
            return
        nine, other = _split_nine(stracks)
        if other:
            original(other, H)
        if nine:
            from socialtrack_plugins.motion import camera_motion

            session = _SESSION.get()
            if session is not None and session.record is record and not session.warped:
                # once per frame (update() calls multi_gmc for the pool and for the unconfirmed tracks): the
                # GMCS / STMP history follows the same warp as the track states
                session.state.apply_camera_motion(np.asarray(H, dtype=np.float64))
                session.warped = True

            from socialtrack_plugins.motion.vackf import MIN_SIZE

            means = np.asarray([t.mean for t in nine], dtype=np.float64)
            covs = np.asarray([t.covariance for t in nine], dtype=np.float64)
            means, covs = camera_motion(means, covs, np.asarray(H, dtype=np.float64))
            # kron(I4, R) turns (w, h) like a vector, so a box thinner than about sin(angle) * h would get a
            # negative width: sizes are floored at VACKF's MIN_SIZE, as its updates floor them
            np.maximum(means[:, 2:4], MIN_SIZE, out=means[:, 2:4])
            for t, m, c in zip(nine, means, covs):
                t.mean, t.covariance = m, c

    return multi_gmc


class _MatchingProxy:
    """Stands in for the tracker module's ``matching``; forwards everything, observes two functions."""

    def __init__(self, record: _ModulePatch) -> None:
        self._record = record
        self._real = record.matching

    def __getattr__(self, name: str) -> Any:
        return getattr(self._real, name)

    def __repr__(self) -> str:
        return f"<socialtrack_plugins proxy for {self._real!r}>"

    def iou_distance(self, atracks, btracks):
        session = _SESSION.get()
        if session is not None and session.record is self._record:
            session.before_iou(atracks, btracks)
        return self._real.iou_distance(atracks, btracks)

    def linear_assignment(self, cost_matrix, thresh):
        session = _SESSION.get()
        if session is not None and session.record is self._record:
            cost_matrix = session.first_cost(cost_matrix, thresh)
        result = self._real.linear_assignment(cost_matrix, thresh)
        if session is not None and session.record is self._record:
            session.after_assignment(result)
        return result


class _UpdateSession:
    """Follows one official ``update()`` through its matching calls (see the module docstring)."""

    def __init__(self, tracker: Any, state: SocialTrackState, record: _ModulePatch) -> None:
        self.tracker = tracker
        self.state = state
        self.record = record
        self.stage = 0
        self.pool: list = []
        self.low: list = []
        self.high: list = []
        self.warped = False
        self.first_dets: Any = None  # mahalanobis_weight: (M, 4) the first association's detections (measurement)

    def before_iou(self, atracks, btracks=()) -> None:
        if self.stage == 0:  # first association: iou_distance(strack_pool, detections)
            self.pool = list(atracks)
            if self.state.config.frame_shift and self.pool and len(btracks):
                # after multi_predict and (BoT-SORT) multi_gmc: the frame shift moves the pool in place
                tracked = getattr(getattr(self.record.module, "TrackState", None), "Tracked", 1)
                self.state.shift_pool(self.pool, [t.tlbr for t in self.pool],
                                      [t.state == tracked for t in self.pool],
                                      np.array([d.tlbr for d in btracks], dtype=np.float64))
            if self.state.config.mahalanobis_weight > 0 and self.pool and len(btracks):
                self.first_dets = tlwh_to_measurement([d.tlwh for d in btracks], self.record.flavour.measurement)
            self.stage = 1
        elif self.stage == 2:  # second association: iou_distance(r_tracked_stracks, detections_second)
            low_ids = {id(t) for t in self.low}
            if not all(id(t) in low_ids for t in atracks):
                raise RuntimeError(
                    "official update(): the second iou_distance call got tracks that were matched in the first "
                    "association; this module's update() does not follow the ByteTrack / BoT-SORT call order "
                    "the socialtrack adapter relies on"
                )
            self.state.step(self.low, self.high, self.tracker.frame_id)
            self.stage = 3
        elif self.stage == 4:  # unconfirmed tracks: iou_distance(unconfirmed, detections)
            self.stage = 5

    def first_cost(self, cost_matrix, thresh):
        """The first association's cost (the host's, score-fused where the host fuses it) minus the Mahalanobis
        bonus inside the assignment's ``thresh`` (``mahalanobis_weight``); any other cost as it is."""
        if self.stage != 1 or self.first_dets is None:
            return cost_matrix
        return self.state.mahalanobis_cost(self.pool, cost_matrix, self.first_dets, float(thresh))

    def after_assignment(self, result) -> None:
        if self.stage == 1:
            matches, u_track = np.asarray(result[0]).reshape(-1, 2), np.asarray(result[1], dtype=np.int64)
            self.low = [self.pool[i] for i in u_track.tolist()]
            self.high = [self.pool[i] for i in matches[:, 0].astype(np.int64).tolist()]
            self.stage = 2
        elif self.stage == 3:
            self.stage = 4

    def finish(self) -> None:
        if self.stage < 5:
            raise RuntimeError(
                f"official update() made an unexpected sequence of matching calls (reached stage {self.stage} of "
                "5); the socialtrack seam after the first association was not found"
            )


# ---------------------------------------------------------------------------------------------------------------
# tracker level
# ---------------------------------------------------------------------------------------------------------------
def _host_module(tracker: Any) -> tuple[types.ModuleType, _Flavour]:
    for cls in type(tracker).__mro__:
        if cls.__name__ not in ("BYTETracker", "BoTSORT"):
            continue
        module = sys.modules.get(cls.__module__)
        attr = getattr(module, cls.__name__, None) if module is not None else None
        if attr is not None and (attr is cls or getattr(attr, "_st_base", None) is cls):
            flavour = _module_flavour(module)
            if flavour.tracker_class == cls.__name__:
                return module, flavour
    cls = type(tracker)
    raise UnsupportedHostError(
        f"official adapter: {cls.__module__}.{cls.__qualname__} is not an official ByteTrack BYTETracker "
        "(yolox.tracker.byte_tracker) or BoT-SORT BoTSORT (tracker.bot_sort)"
    )


class _OfficialMixin(ConstructorPatchMixin):
    """``update`` of a patched official tracker: the host's ``update`` inside an :class:`_UpdateSession`."""

    _st_adapter = __name__

    def update(self, output_results, *args, **kwargs):
        state = get_state(self)
        if state is None:
            return super().update(output_results, *args, **kwargs)
        output_results = _screen(state, output_results)
        module, _ = _host_module(self)
        record = patch_module(module)  # idempotent; a tracker unpickled in a fresh process needs it too
        record.trackers.add(self)
        session = _UpdateSession(self, state, record)
        token = _SESSION.set(session)
        try:
            out = super().update(output_results, *args, **kwargs)
        finally:
            _SESSION.reset(token)
        session.finish()
        live = list(self.tracked_stracks) + list(self.lost_stracks)
        state.record(live, self.frame_id, observed_mask(live, self.frame_id))
        return out


def _screen(state: SocialTrackState, output_results: Any) -> Any:
    """``output_results`` without the rows that ``state.screen_detections`` refuses (columns 0-3 ``x1, y1, x2,
    y2``, the rest scores); unchanged when every row is valid or the input is not a 2-D array / tensor."""
    rows = output_results.detach().cpu().numpy() if hasattr(output_results, "detach") else output_results
    rows = np.asarray(rows)
    if rows.ndim != 2 or rows.shape[1] < 5 or not len(rows):
        return output_results
    keep = state.screen_detections(rows[:, :4], rows[:, 4:])
    return output_results if keep is None else output_results[keep]


@functools.lru_cache(maxsize=None)
def social_class_for(cls: type) -> type:
    """The generated subclass ``Social<Host>`` a patched instance of the official class ``cls`` becomes."""
    if issubclass(cls, _OfficialMixin):
        return cls
    return type(f"Social{cls.__name__}", (_OfficialMixin, cls), {"__module__": __name__, "_st_base": cls,
                                                                 "__doc__": cls.__doc__})


def install_gmc(tracker: Any, gmc: Any) -> Any:
    """Give an official ``BoTSORT`` (patched or not) ``gmc`` as its global-motion object: anything with the
    official ``GMC``'s ``apply(raw_frame, detections) -> (2, 3) warp``, e.g. a ``motion.cmc.FileCMC`` over
    BoT-SORT's precomputed files. Call it before ``patch``, which then sees a host that compensates camera motion.
    Returns ``gmc``."""
    if not hasattr(tracker, "gmc") or not hasattr(tracker, "tracked_stracks"):
        raise UnsupportedHostError(f"install_gmc needs an official BoTSORT; got {type(tracker).__name__}")
    if not callable(getattr(gmc, "apply", None)):
        raise TypeError(f"gmc must have apply(raw_frame, detections) -> (2, 3) warp; got {type(gmc).__name__}")
    tracker.gmc = gmc
    return gmc


def is_patched(tracker: Any) -> bool:
    """Whether ``patch`` was applied to this tracker (and not undone)."""
    return get_state(tracker) is not None


def apply_protocol(tracker: Any, *, new_track_thresh: float | None = None, iou: str | None = None,
                   cmc: str | None = None, camera_motion: Any = None) -> Any:
    """Host options for the official trackers: they *are* the official protocol, so only the host values are
    accepted (``None`` / "host"); anything else is a ``ValueError``. Returns the tracker."""
    _host_module(tracker)
    HostOptions(new_track_thresh, iou or "host", cmc or "host")  # validates the values
    given = {k: v for k, v in (("new_track_thresh", new_track_thresh), ("iou", iou), ("cmc", cmc),
                               ("camera_motion", camera_motion)) if v not in (None, "host")}
    if given:
        raise ValueError(f"the official trackers take no host options (they are the official protocol); got {given}")
    return tracker


def effective_config(tracker: Any, config: Any = None, *, vackf: bool | None = None, gmcs: bool | None = None,
                     stmp: bool | None = None, **host_options: Any) -> SocialTrackConfig:
    """The ``SocialTrackConfig`` that ``patch(tracker, config=config, ...)`` with these arguments runs on this
    tracker (``config`` None: "plus"; a shipped preset resolved by ``PRESET_TABLE``; any other config as given).
    A BoT-SORT whose ``gmc`` has a method compensates camera motion."""
    _, flavour = _host_module(tracker)
    host_cmc = flavour.has_multi_gmc and getattr(getattr(tracker, "gmc", None), "method", None) not in (
        None, "none", "None")
    return for_host(resolve_config(config, vackf=vackf, gmcs=gmcs, stmp=stmp), PRESET_TABLE,
                    f"official.{flavour.tracker_class}", host_cmc)


def patch(
    tracker: Any,
    *,
    vackf: bool | None = None,
    gmcs: bool | None = None,
    stmp: bool | None = None,
    config: Any = None,
    adaptive: bool | None = None,
    stmp_model: Any = None,
    **host_options: Any,
) -> Any:
    """Patch one official ``BYTETracker`` / ``BoTSORT`` in place and return it (``patch_module`` runs first).

    Keywords as for every adapter: ``config`` (``SocialTrackConfig`` / preset name / dict / YAML path / ``None``: "plus"),
    ``vackf`` / ``gmcs`` / ``stmp`` (``None`` keeps the config's toggle), ``adaptive`` (``False``: VACKF in linear
    mode, the host KF in the 9-state layout), ``stmp_model`` (an STMP predictor instead of ``STMP.pretrained(config.
    stmp_weights)``), ``host_options`` (:func:`apply_protocol`: host values only). The tracker must be fresh (no
    ``update`` yet). Patching twice with the same settings is a no-op; different settings raise ``ValueError``.
    """
    module, flavour = _host_module(tracker)
    check_host_option_names(host_options)
    apply_protocol(tracker, **host_options)
    cfg = effective_config(tracker, config, vackf=vackf, gmcs=gmcs, stmp=stmp)
    refuse_unwired(cfg, "official", WIRES)
    mode = kf_mode(cfg, adaptive)
    if check_repatch(tracker, settings_key(cfg, mode)):
        return tracker
    if tracker.frame_id != 0 or tracker.tracked_stracks or tracker.lost_stracks:
        raise ValueError(
            f"{type(tracker).__name__} has already run {tracker.frame_id} frame(s); patch a freshly built tracker "
            "(existing tracks hold the host's 8-state means)"
        )
    record = patch_module(module)
    kf = None if mode == "host" else build_kf(flavour.measurement, cfg, mode)
    state = SocialTrackState(
        config=cfg, mode=mode, host=f"official.{flavour.tracker_class}", kf=kf,
        handler=build_handler(kf, cfg, stmp=stmp_model), host_class=type(tracker), host_kf=tracker.kalman_filter,
    )
    attach_state(tracker, state)
    if kf is not None:
        tracker.kalman_filter = kf
    tracker.__class__ = social_class_for(type(tracker))
    record.trackers.add(tracker)
    return tracker


def unpatch(tracker: Any) -> Any:
    """Undo ``patch``: the host's class and Kalman filter come back. If the tracker has run, its pools are
    emptied and ``frame_id`` set to 0 (the official trackers have no ``reset()``; their 9-state tracks cannot be
    continued by the host filter), i.e. it behaves like a freshly built tracker (ids continue from the host's global
    counter, as for any new official tracker). ``ValueError`` if not patched. The module stays patched
    (behaviour-neutral); ``unpatch_module`` removes that too."""
    state = detach_state(tracker)
    tracker.__class__ = state.host_class
    tracker.kalman_filter = state.host_kf
    module, _ = _host_module(tracker)
    record = module.__dict__.get(_MARK)
    if isinstance(record, _ModulePatch):
        record.trackers.discard(tracker)
    if tracker.frame_id != 0 or tracker.tracked_stracks or tracker.lost_stracks or tracker.removed_stracks:
        tracker.tracked_stracks, tracker.lost_stracks, tracker.removed_stracks = [], [], []
        tracker.frame_id = 0
    return tracker


def register(config: Any = None, *, vackf: bool | None = None, gmcs: bool | None = None,
             stmp: bool | None = None) -> tuple[type, ...]:
    """Replace ``BYTETracker`` / ``BoTSORT`` in every official tracker module already imported
    (``yolox.tracker.byte_tracker``, ``tracker.bot_sort``) by a generated subclass that patches itself on
    construction with this config / toggles; returns the registered classes (a tuple, in the order ByteTrack,
    BoT-SORT, of those whose module is imported). Code that imports the class *after*
    ``register()`` (``from yolox.tracker.byte_tracker import BYTETracker``) builds patched trackers. Undo with
    ``unregister()``."""
    cfg = resolve_config(config, vackf=vackf, gmcs=gmcs, stmp=stmp)
    out = []
    for name, flavour in (("yolox.tracker.byte_tracker", FLAVOURS["bytetrack"]),
                          ("tracker.bot_sort", FLAVOURS["botsort"])):
        module = sys.modules.get(name)
        if module is None:
            continue
        current = getattr(module, flavour.tracker_class)
        host = getattr(current, "_st_base", current) if getattr(current, "_socialtrack_registered", False) else current
        cls = type(host.__name__, (social_class_for(host),), {
            "_socialtrack_default_config": cfg, "_socialtrack_registered": True, "__module__": host.__module__,
            "__qualname__": host.__qualname__, "__doc__": host.__doc__})
        setattr(module, flavour.tracker_class, cls)
        out.append(cls)
    return tuple(out)


def unregister() -> None:
    """Put the host classes back into the official modules ``register()`` changed. Trackers already built or
    patched keep their patch."""
    for name, flavour in (("yolox.tracker.byte_tracker", FLAVOURS["bytetrack"]),
                          ("tracker.bot_sort", FLAVOURS["botsort"])):
        module = sys.modules.get(name)
        current = getattr(module, flavour.tracker_class, None) if module is not None else None
        if current is not None and getattr(current, "_socialtrack_registered", False):
            setattr(module, flavour.tracker_class, current._st_base)
