"""SocialTrack plug-ins for roboflow ``trackers`` 2.6 ``ByteTrackTracker`` and ``BoTSORTTracker`` (Apache-2.0).

Use it in your tracker::

    from trackers import ByteTrackTracker
    from socialtrack_plugins.adapters.trackers import patch
    tracker = patch(ByteTrackTracker())                      # VACKF + GMCS + STMP
    tracked = tracker.update(detections)                     # unchanged call: supervision Detections in and out

``patch`` swaps the instance's class for the generated subclass ``SocialByteTrackTracker`` /
``SocialBoTSORTTracker`` (for a user subclass ``C`` of a host: ``SocialC``, generated once). Every generated class
sets its own ``tracker_id = None``: the host registry (``BaseTracker.__init_subclass__``) registers any subclass
that carries a ``tracker_id``, and an inherited ``"bytetrack"`` would silently replace the host's entry.
``register()`` adds ``"socialbytetrack"`` / ``"socialbotsort"`` entries instead. Each override calls the host
through ``super()``; no host method body is reproduced.

==========================================  ======================================================================
host seam                                   what the subclass does
==========================================  ======================================================================
``state_estimator_class`` (constructor      replaced by a factory of :class:`VACKFStateEstimator`, a
argument, read by every new tracklet)       ``BaseStateEstimator`` holding a 9-state VACKF mean / covariance
                                            (paper §3.C) in centre-width-height layout ``[cx, cy, w, h, vx, vy,
                                            vw, vh, acc]``. BoT-SORT's own estimator (``XCYCWHStateEstimator``
                                            with the tracklet's scale-aware noise) *is* VACKF's ``"xywh"`` face.
                                            ByteTrack's default ``XYXYStateEstimator`` (corners, R = 0.1 I,
                                            Q = 0.01 I, P0 = I from ``ByteTrackTracklet._configure_noise``) is the
                                            same linear filter after the linear change of coordinates corners ->
                                            centre-size, which commutes with the constant-velocity transition:
                                            VACKF ``"xywh"`` with ``fixed_noise=TRACKERS_BYTETRACK_NOISE``.
                                            With ``adaptive=False`` both reduce to the host filter
                                            (tests/motion/test_vackf_trackers_equivalence.py, against the host's own
                                            tracklets).
``_predict_tracklets`` (``BaseTracker``)    one batched ``VACKF.multi_predict`` over all tracks; the host's
                                            per-tracklet ``predict`` (miss clocks, counters) then runs as before
                                            and its estimator call picks up the batched result. SocialTrack+
                                            ``frame_shift``: then the tracks move by the frame shift of the high
                                            boxes ``update`` kept (``SocialTrackState.shift_pool``; refused on a
                                            BoT-SORT with CMC, whose CMC comes after this seam).
``_get_associated_indices`` (1st call)      remembers the first association's pool and its matched / unmatched
                                            rows.
second association's IoU                    Algorithm 1's seam: after the host has updated the first-stage
                                            matches, GMCS / STMP pseudo-update the unmatched tracks, and the
                                            second association's IoU is computed from the *pseudo-updated* boxes.
                                            ByteTrack computes the boxes of the second association before the
                                            first one, so its IoU object (``tracker.iou``) is wrapped: the second
                                            ``compute`` call of a frame gets the compensated tracks' current
                                            boxes. BoT-SORT: ``_get_iou_matrix`` (2nd call) with an updated box
                                            cache.
``_spawn_new_tracks``                       if no second association ran this frame (it always does on these
                                            hosts; defensive), the pseudo-update runs here.
``tracker.cmc`` (BoT-SORT)                  wrapped: ``estimate`` returns the host's warp to nobody — it warps the
                                            9-state tracks itself with ``motion.cmc.camera_motion(...,
                                            sizes="keep")`` (the host's ``CMC.apply_batch`` formula for this
                                            layout: centre and centre velocity follow the warp, sizes do not; the
                                            acceleration is scaled by ``|R u|``) and moves the GMCS / STMP history
                                            with it, then returns ``None`` so the host's own ``apply_batch`` is a
                                            no-op.
``update`` / ``reset``                      ``update`` drops detection rows with a non-finite box or confidence or
                                            no area (``SocialTrackState.screen_detections``) and records every
                                            live track for STMP's history after the host update (``observed`` =
                                            ``time_since_update == 0``); ``reset`` clears that history.
==========================================  ======================================================================

SocialTrack+ camera-aware switches: a BoT-SORT with ``enable_cmc`` and a ``cmc`` (or a ``camera_motion`` source) counts as compensating
camera motion (decided at patch time). ``reupdate`` / ``confidence_weight*`` are boxmot-only
and refused.

Track identity for GMCS / STMP: the host's ``tracker_id`` is -1 for every unconfirmed track, so the handler keys
its history on a serial number of the estimator (``VACKFStateEstimator.key``), which survives ``deepcopy`` and
``pickle`` (``id()`` would not).

Refused with a clear error: other ``trackers`` classes (SORT, OC-SORT, CBIoU (a BoT-SORT subclass with its own
flow), McByte) (``UnsupportedHostError``); VACKF / GMCS / STMP with another ``state_estimator_class`` than the
host's default (its noise would differ); GMCS / STMP with timestamps (``update(..., timestamp=)``: their speeds and
histories are per frame; VACKF alone runs the step ``frame_step`` with its own continuous-time noise, which
differs from the host's gap-scaled Q); patching a tracker that has run frames; a second ``patch`` with different
settings.

Host options (``patch(..., **host_options)`` / ``apply_protocol``): ``camera_motion`` (BoT-SORT: a BoT-SORT GMC
file, an (F, 2, 3) array or a :class:`FileCMC`; installed as ``tracker.cmc`` and turns ``enable_cmc`` on.
ByteTrackTracker, which has no camera-motion step: the same or a CMC with ``estimate(frame, dets)``, applied by
``_predict_tracklets`` after the predict and before the host computes its boxes, to VACKF estimators with
``camera_motion(..., sizes="keep")`` and to the host's own estimators with its ``CMC.apply_batch``; the history
follows; an unpatched tracker becomes the generated class without a patch). The BoT-SORT host calls its CMC
only when ``update`` gets a frame; with a :class:`FileCMC` any placeholder image will do (the evaluation passes a
1x1 one). ``new_track_thresh``, ``iou="official"`` and ``cmc="official"`` are refused: the
host takes ``track_activation_threshold`` in its constructor and has one IoU and one camera-motion formula.

How the evaluation maps the official MOT17 protocols onto these hosts: :data:`PROTOCOL_MAPPING` and
:func:`official_host_kwargs`.
"""
from __future__ import annotations

import functools
import os
import warnings
from typing import Any, Mapping

import numpy as np

from trackers.core.base import BaseTracker
from trackers.core.botsort.tracker import BoTSORTTracker
from trackers.core.bytetrack.tracker import ByteTrackTracker
from trackers.utils.state_representations import BaseStateEstimator, XCYCWHStateEstimator, XYXYStateEstimator

from socialtrack_plugins.adapters._common import (
    HOST_ASSOCIATION,
    HOST_MOTION,
    HOST_TRACKING,
    SocialTrackState,
    SubclassPickleMixin,
    UnsupportedHostError,
    attach_state,
    build_handler,
    check_host_option_names,
    check_repatch,
    for_host,
    detach_state,
    get_state,
    kf_mode,
    refuse_unwired,
    resolve_config,
    settings_key,
    state_xyxy,
)
from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.data.gmc import FileCMC as _FileCMC
from socialtrack_plugins.data.protocols import PROTOCOLS
from socialtrack_plugins.motion.cmc import camera_motion, is_identity, normalise_warp

#: the options of ``_common.ADAPTER_OPTIONS`` this adapter wires
WIRES = ("frame_shift",)
#: "plus" and "crossing" on BoTSORTTracker: VACKF, the lost-track decay and the frame shift
_BOTSORT_HERE = {**HOST_ASSOCIATION, "mahalanobis_weight": 0.0, "std_weight_velocity": 1 / 160, "reupdate": False}
#: what each shipped preset means on roboflow trackers' hosts: (host, compensates camera motion) -> preset -> the
#: settings that replace the preset's (docs/adapters.md). On ByteTrackTracker, the host's own tracking
PRESET_TABLE = {
    **{("trackers.ByteTrackTracker", cmc): dict.fromkeys(("plus", "crossing"), HOST_TRACKING) for cmc in (False, True)},
    ("trackers.BoTSORTTracker", False): dict.fromkeys(("plus", "crossing"), _BOTSORT_HERE),
    ("trackers.BoTSORTTracker", True): dict.fromkeys(("plus", "crossing"), {**_BOTSORT_HERE, **HOST_MOTION}),
}

__all__ = [
    "PRESET_TABLE",
    "WIRES",
    "effective_config",
    "FileCMC",
    "PROTOCOL_MAPPING",
    "SocialBoTSORTTracker",
    "SocialByteTrackTracker",
    "TRACKERS_BYTETRACK_NOISE",
    "UnsupportedHostError",
    "VACKFStateEstimator",
    "apply_protocol",
    "is_patched",
    "make_tracker",
    "official_host_kwargs",
    "patch",
    "protocol_host_kwargs",
    "register",
    "social_class_for",
    "unpatch",
    "unregister",
]


def _corner_to_centre(var: float) -> np.ndarray:
    """Diagonal of ``T (var I4) T^T`` for ``T: (x1, y1, x2, y2) -> (cx, cy, w, h)`` (cx = (x1 + x2) / 2,
    w = x2 - x1): ``var * (1/2, 1/2, 2, 2)``; the off-diagonal terms cancel for an isotropic ``var``."""
    return var * np.array([0.5, 0.5, 2.0, 2.0])


#: ``ByteTrackTracklet._configure_noise`` (trackers 2.6): R = 0.1 * I4, Q = 0.01 * I8 on the filter's defaults,
#: P0 left at the filter's default I8 — as (P0, Q, R) variances of the centre-size layout (VACKF ``fixed_noise``)
TRACKERS_BYTETRACK_NOISE = (
    np.tile(_corner_to_centre(1.0), 2),
    np.tile(_corner_to_centre(0.01), 2),
    _corner_to_centre(0.1),
)

#: the host's default estimator per tracker class (the only ones the VACKF faces reproduce)
_DEFAULT_ESTIMATOR = {ByteTrackTracker: XYXYStateEstimator, BoTSORTTracker: XCYCWHStateEstimator}

#: host methods the generated subclasses override (an instance attribute of the same name would shadow them)
_OVERRIDES = ("update", "reset", "_predict_tracklets", "_get_associated_indices", "_get_iou_matrix",
              "_spawn_new_tracks")


# ---------------------------------------------------------------------------------------------------------------
# the VACKF-backed state estimator
# ---------------------------------------------------------------------------------------------------------------
class _FilterView:
    """What host code reads of ``estimator.kf``: ``state`` (9, 1) / ``state_covariance`` (9, 9) read and write
    through to the estimator, ``measurement_noise`` / ``process_noise`` are the host filter's defaults (identity;
    ``ByteTrackTracklet._configure_noise`` scales them and hands them back to ``set_kf_covariances``)."""

    dim_x = 9
    dim_z = 4

    def __init__(self, est: "VACKFStateEstimator") -> None:
        self._est = est

    @property
    def state(self) -> np.ndarray:
        return self._est.mean.reshape(9, 1)

    @state.setter
    def state(self, value: np.ndarray) -> None:
        self._est.mean = np.asarray(value, dtype=np.float64).reshape(9).copy()

    @property
    def state_covariance(self) -> np.ndarray:
        return self._est.covariance

    @state_covariance.setter
    def state_covariance(self, value: np.ndarray) -> None:
        self._est.covariance = np.asarray(value, dtype=np.float64).reshape(9, 9).copy()

    @property
    def measurement_noise(self) -> np.ndarray:
        return np.eye(4)

    @property
    def process_noise(self) -> np.ndarray:
        return np.eye(8)


class VACKFStateEstimator(BaseStateEstimator):
    """A ``trackers`` state estimator whose filter is a (shared, stateless) VACKF; this object holds one track's
    9-state ``mean`` ``[cx, cy, w, h, vx, vy, vw, vh, acc]`` and ``covariance`` (9, 9).

    Built by the adapter's factory (``tracker.state_estimator_class`` of a patched tracker) as
    ``factory(bbox)``; ``key`` is its serial number (the GMCS / STMP history id). Boxes in and out are ``[x1, y1,
    x2, y2]``. The host tracklets' noise calls (``set_kf_covariances``) are accepted and ignored: the VACKF face
    already carries the host's noise (module docstring).
    """

    _POS_IDX = np.arange(4, dtype=np.int64)
    _VEL_IDX = np.arange(4, 8, dtype=np.int64)

    def __init__(self, bbox: np.ndarray, *, kf: Any, key: int) -> None:  # noqa: D107 - no host filter to build
        self.vackf = kf
        self.key = int(key)
        self._pending: tuple[np.ndarray, np.ndarray] | None = None
        self.mean, self.covariance = kf.initiate(self.bbox_to_measurement(bbox))

    @property
    def kf(self) -> _FilterView:
        return _FilterView(self)

    def _create_filter(self, bbox: np.ndarray):  # pragma: no cover - __init__ builds no host filter
        raise NotImplementedError("VACKFStateEstimator has no host KalmanFilter")

    def bbox_to_measurement(self, bbox: np.ndarray) -> np.ndarray:
        """``[x1, y1, x2, y2]`` -> ``[cx, cy, w, h]`` (the host converter's arithmetic, on Python floats: the same
        float64 results without its array dispatch; this runs once per update)."""
        x1, y1, x2, y2 = np.asarray(bbox, dtype=np.float64).reshape(4).tolist()
        w, h = x2 - x1, y2 - y1
        return np.array([x1 + w * 0.5, y1 + h * 0.5, w, h])

    def state_to_bbox(self) -> np.ndarray:
        """``mean[:4]`` as ``[x1, y1, x2, y2]`` (as ``bbox_to_measurement``: the host's arithmetic, Python floats)."""
        xc, yc, w, h = self.mean[:4].tolist()
        hw, hh = w * 0.5, h * 0.5
        return np.array([xc - hw, yc - hh, xc + hw, yc + hh])

    def clamp_velocity(self, frame_step: float = 1.0) -> None:
        """No-op: VACKF keeps w and h >= ``MIN_SIZE`` itself."""

    def predict(self, frame_step: float = 1.0, frame_rate: float | None = None) -> None:
        """One time update; takes the result of the tracker's batched predict when there is one."""
        if self._pending is not None:
            self.mean, self.covariance = self._pending
            self._pending = None
            return
        self.mean, self.covariance = self.vackf.predict(self.mean, self.covariance, dt=_dt(frame_step))

    def update(self, bbox: np.ndarray | None) -> None:
        if bbox is None:
            return
        self.mean, self.covariance = self.vackf.update(self.mean, self.covariance, self.bbox_to_measurement(bbox))

    def set_kf_covariances(self, measurement_noise=None, process_noise=None, state_covariance=None) -> None:
        """Accepted for the host tracklets' calls; the VACKF face carries the host's noise."""

    def get_state(self) -> dict:
        return {"mean": self.mean.copy(), "covariance": self.covariance.copy()}

    def set_state(self, state: dict) -> None:
        self.mean = np.asarray(state["mean"], dtype=np.float64).copy()
        self.covariance = np.asarray(state["covariance"], dtype=np.float64).copy()
        self._pending = None


def _dt(frame_step: float) -> float | None:
    return None if frame_step == 1.0 else float(frame_step)


class _EstimatorFactory:
    """``tracker.state_estimator_class`` of a patched tracker: ``factory(bbox)`` -> :class:`VACKFStateEstimator`
    on the tracker's VACKF, numbered from 0 (``reset()`` restarts the numbering)."""

    def __init__(self, kf: Any) -> None:
        self.kf = kf
        self.count = 0

    def __call__(self, bbox: np.ndarray) -> VACKFStateEstimator:
        est = VACKFStateEstimator(bbox, kf=self.kf, key=self.count)
        self.count += 1
        return est

    def __repr__(self) -> str:
        return f"VACKFStateEstimator factory ({self.kf!r})"


def _estimators(tracks, who: str) -> list[VACKFStateEstimator]:
    ests = [t.state_estimator for t in tracks]
    if not all(isinstance(e, VACKFStateEstimator) for e in ests):
        raise ValueError(f"{who}: expected VACKF tracks; tracks created before patch() cannot be continued - "
                         "patch a fresh tracker or call reset()")
    return ests


# ---------------------------------------------------------------------------------------------------------------
# the seams' helpers
# ---------------------------------------------------------------------------------------------------------------
def _frame(state: SocialTrackState) -> int:
    """The frame number of the update in progress (the hosts keep none for ByteTrack)."""
    return state.frames + 1


def _between_associations(state: SocialTrackState) -> list:
    """Run the handler at the seam between the associations (Algorithm 1); returns the tracks it moved."""
    seam = state.seam
    seam.stage = 2
    if state.handler is None:
        return []
    low = [e for e in seam.low]
    state.step(low, seam.high, _frame(state), id_attr="key")
    return low


def _record_first(state: SocialTrackState, pool: list, result) -> None:
    matched, unmatched, _ = result
    seam = state.seam
    seam.pool = pool
    seam.low = [pool[i].state_estimator for i in unmatched]
    seam.high = [pool[r].state_estimator for r, _ in matched]
    seam.stage = 1


class _SeamIoU:
    """ByteTrack's ``tracker.iou`` on a patched tracker with GMCS / STMP: the second ``compute`` of a frame (the
    second association, rows = the first association's unmatched tracks, in order) runs the handler first and uses
    the tracks' boxes after the pseudo-update. Everything else goes to the host's IoU object (``inner``)."""

    def __init__(self, inner: Any, state: SocialTrackState) -> None:
        self.inner = inner
        self.state = state

    def compute(self, boxes_1: np.ndarray, boxes_2: np.ndarray) -> np.ndarray:
        state = self.state
        if state.seam.stage == 1:  # the second association
            moved = _between_associations(state)
            if moved:
                if len(moved) != len(boxes_1):
                    raise RuntimeError(f"trackers ByteTrack: the second association has {len(boxes_1)} rows but the "
                                       f"first left {len(moved)} tracks unmatched (host flow changed?)")
                boxes_1 = np.array([e.state_to_bbox() for e in moved]).reshape(-1, 4)
        return self.inner.compute(boxes_1, boxes_2)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or "inner" not in self.__dict__:
            raise AttributeError(name)
        return getattr(self.inner, name)


class _CMCSeam:
    """BoT-SORT's ``tracker.cmc`` on a patched (9-state) tracker; see the module table."""

    def __init__(self, inner: Any, tracker: Any) -> None:
        self.inner = inner
        self.tracker = tracker

    def estimate(self, frame: np.ndarray, dets_xyxy: np.ndarray | None = None) -> None:
        warp = self.inner.estimate(frame, dets_xyxy)
        if warp is None:
            return None
        warp = normalise_warp(warp)
        tracks = self.tracker.tracks
        state = get_state(self.tracker)
        if tracks and not is_identity(warp):
            ests = _estimators(tracks, type(self.tracker).__name__)
            means, covs = camera_motion(np.stack([e.mean for e in ests]), np.stack([e.covariance for e in ests]),
                                        warp, sizes="keep")
            for e, m, c in zip(ests, means, covs):
                e.mean, e.covariance = m, c
        if state is not None:
            state.apply_camera_motion(warp)
        return None  # the host's CMC.apply_batch(None, ...) does nothing

    def reset(self) -> None:
        self.inner.reset()

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or "inner" not in self.__dict__:
            raise AttributeError(name)
        return getattr(self.inner, name)


class FileCMC(_FileCMC):
    """``socialtrack_plugins.data.gmc.FileCMC`` with the ``trackers`` CMC call, ``estimate(frame, dets)``: the next
    line of a BoT-SORT GMC file (the frame is ignored; ``reset()`` rewinds)."""

    def estimate(self, frame_bgr: np.ndarray | None = None, dets_xyxy: np.ndarray | None = None) -> np.ndarray:
        return self.apply(frame_bgr, dets_xyxy)


# ---------------------------------------------------------------------------------------------------------------
# the generated subclasses: every override defers to the host when the instance is not patched
# ---------------------------------------------------------------------------------------------------------------
class _TrackersMixin(BaseTracker, SubclassPickleMixin):
    """Overrides shared by both ``Social*`` classes (module table). A ``BaseTracker`` itself, so that it precedes
    the host in the MRO and the instance layout stays the host's (CPython refuses the ``__class__`` swap when a
    plain mixin comes before an ``ABC``-based host)."""

    _st_adapter = __name__
    tracker_id = None  # never registered under the host's name (module docstring)

    def update(self, detections, frame=None, timestamp=None):
        camera = self.__dict__.get(_CAMERA_ATTR)
        if camera is None:
            return self._st_update(detections, frame, timestamp)
        if frame is None and not isinstance(camera, _FileCMC):  # refused before the host runs
            raise ValueError(f"camera_motion source {type(camera).__name__} computes the warp from the frame: call "
                             "update(detections, frame)")
        if isinstance(camera, _FileCMC):
            camera.check_next()  # refused before the host runs
        self.__dict__[_CAMERA_INPUT_ATTR] = (frame, detections)
        try:  # (the host ByteTrackTracker ignores frames and warns about one; the camera step has it)
            return self._st_update(detections, None, timestamp)
        finally:
            self.__dict__.pop(_CAMERA_INPUT_ATTR, None)

    def _st_update(self, detections, frame, timestamp):
        state = get_state(self)
        if state is None:
            return super().update(detections, frame, timestamp)
        if timestamp is not None and state.handler is not None:
            raise ValueError("GMCS / STMP need one update per frame: call update() without timestamp, or use VACKF "
                             "alone (gmcs=False, stmp=False)")
        state.seam.clear()
        if len(detections):
            conf = detections.confidence
            keep = state.screen_detections(detections.xyxy, None if conf is None else conf)
            if keep is not None:  # bad rows dropped before the filter (the output rows are input rows)
                detections = detections[keep]
        if state.config.frame_shift and state.kf is not None and len(detections):
            # the frame's high-score boxes, for the frame shift after the batched predict (_predict_tracklets)
            xyxy = np.asarray(detections.xyxy, dtype=np.float64).reshape(-1, 4)
            conf = detections.confidence
            state.seam.shift_dets = xyxy if conf is None else xyxy[np.asarray(conf) >= self.high_conf_det_threshold]
        out = super().update(detections, frame, timestamp)
        state.seam.clear()
        if state.kf is None:
            state.frames += 1
            return out
        ests = _estimators(self.tracks, type(self).__name__) if self.tracks else []
        observed = np.fromiter((t.time_since_update == 0 for t in self.tracks), dtype=bool, count=len(self.tracks))
        state.record(ests, _frame(state), observed, id_attr="key")
        return out

    def reset(self) -> None:
        super().reset()
        camera = self.__dict__.get(_CAMERA_ATTR)
        if camera is not None and callable(getattr(camera, "reset", None)):
            camera.reset()  # ByteTrackTracker's camera motion (BoT-SORT's host resets its own cmc)
        state = get_state(self)
        if state is None:
            return
        state.reset()
        state.seam.clear()
        if isinstance(self.state_estimator_class, _EstimatorFactory):
            self.state_estimator_class.count = 0

    def _predict_tracklets(self, tracklets, timing) -> None:
        state = get_state(self)
        ests = None
        if state is not None and state.kf is not None and tracklets and not timing.skip_predict:
            ests = _estimators(tracklets, type(self).__name__)
            means, covs = state.kf.multi_predict_own(np.stack([e.mean for e in ests]),
                                                 np.stack([e.covariance for e in ests]), dt=_dt(timing.frame_step))
            for e, m, c in zip(ests, means, covs):
                e._pending = (m, c)
        super()._predict_tracklets(tracklets, timing)
        camera = self.__dict__.get(_CAMERA_ATTR)
        if camera is not None:  # ByteTrackTracker given camera motion: after the predict, before the boxes
            self._st_camera_motion(camera, tracklets)
        if ests is not None and state.seam.shift_dets is not None:
            # frame_shift (shift_dets is kept only with a VACKF): the predicted tracks move before the host computes
            # its boxes. Confirmed tracks (with a tracker id) matched in the previous frame vote (time_since_update
            # is 1 after the predict), as the other hosts' Tracked tracks do; tentative ones do not
            voting = [t.time_since_update == 1 and t.tracker_id != -1 for t in tracklets]
            state.shift_pool(ests, state_xyxy(ests, "xywh"), voting, state.seam.shift_dets)
        if state is not None:
            state.seam.shift_dets = None

    def _st_camera_motion(self, camera: Any, tracklets) -> None:
        """``camera_motion`` on ByteTrackTracker: the frame's warp applied to every tracklet, after the predict and
        before the host computes its boxes: VACKF estimators by ``camera_motion(..., sizes="keep")`` (as the
        BoT-SORT seam), the host's own estimators by the host's ``CMC.apply_batch``; the history follows."""
        frame, dets = self.__dict__.get(_CAMERA_INPUT_ATTR, (None, None))
        boxes = None if dets is None or not len(dets) else np.asarray(dets.xyxy, dtype=np.float64)
        if isinstance(camera, _FileCMC):  # (its length is checked in update, before the host runs)
            warp = normalise_warp(camera.estimate(frame, boxes))
        else:  # an estimate from the frame: a failure leaves the frame unwarped
            try:
                warp = camera.estimate(frame, boxes)
                warp = None if warp is None else normalise_warp(warp)
            except Exception as exc:  # (OpenCV and the CMC classes raise various types)
                warnings.warn(f"camera_motion source {type(camera).__name__} failed ({exc}); this frame uses the "
                              "identity warp", RuntimeWarning, stacklevel=3)
                warp = None
        if warp is None:
            return
        if not tracklets or is_identity(warp):
            return
        state = get_state(self)
        if state is not None and state.kf is not None:
            ests = _estimators(tracklets, type(self).__name__)
            means, covs = camera_motion(np.stack([e.mean for e in ests]), np.stack([e.covariance for e in ests]),
                                        warp, sizes="keep")
            for e, m, c in zip(ests, means, covs):
                e.mean, e.covariance = m, c
        else:
            from trackers.utils.cmc import CMC

            CMC.apply_batch(warp, list(tracklets))
        if state is not None:
            state.apply_camera_motion(warp)

    def _st_pool(self) -> list:
        return list(self.tracks)

    def _get_associated_indices(self, similarity_matrix, min_similarity_thresh):
        result = super()._get_associated_indices(similarity_matrix, min_similarity_thresh)
        state = get_state(self)
        if state is not None and state.handler is not None and state.seam.stage == 0:
            _record_first(state, self._st_pool(), result)
        return result

    def _spawn_new_tracks(self, *args, **kwargs):
        state = get_state(self)
        if state is not None and state.handler is not None:
            if state.seam.stage == 1:  # no second association ran (it always does on these hosts; defensive)
                _between_associations(state)
            state.seam.stage = 3
        return super()._spawn_new_tracks(*args, **kwargs)


class _BoTSORTMixin(_TrackersMixin):
    """BoT-SORT's seams: the first / second ``_get_iou_matrix`` calls (pool; pseudo-updated boxes)."""

    def _st_pool(self) -> list:
        return self.socialtrack.seam.pool

    def _get_iou_matrix(self, tracklets, detections, tracklet_boxes_by_id):
        state = get_state(self)
        if state is not None and state.handler is not None:
            seam = state.seam
            if seam.stage == 0:
                seam.pool = list(tracklets)  # strack_pool = confirmed + lost
            elif seam.stage == 1:
                moved = _between_associations(state)
                if moved:
                    tracklet_boxes_by_id = dict(tracklet_boxes_by_id)
                    for t in seam.pool:
                        tracklet_boxes_by_id[id(t)] = t.get_state_bbox()
        return super()._get_iou_matrix(tracklets, detections, tracklet_boxes_by_id)


class SocialByteTrackTracker(_TrackersMixin, ByteTrackTracker):
    """roboflow ``ByteTrackTracker`` with the SocialTrack plug-ins (module docstring); built by ``patch``."""

    _st_base = ByteTrackTracker


class SocialBoTSORTTracker(_BoTSORTMixin, BoTSORTTracker):
    """roboflow ``BoTSORTTracker`` with the SocialTrack plug-ins (module docstring); built by ``patch``."""

    _st_base = BoTSORTTracker


@functools.lru_cache(maxsize=None)
def social_class_for(cls: type) -> type:
    """The generated subclass a patched instance of ``cls`` becomes (``cls`` itself if it already is one)."""
    if issubclass(cls, _TrackersMixin):
        return cls
    if cls is ByteTrackTracker:
        return SocialByteTrackTracker
    if cls is BoTSORTTracker:
        return SocialBoTSORTTracker
    mixin = _BoTSORTMixin if issubclass(cls, BoTSORTTracker) else _TrackersMixin
    return type(f"Social{cls.__name__}", (mixin, cls), {"__module__": __name__, "_st_base": cls,
                                                        "tracker_id": None, "__doc__": cls.__doc__})


# ---------------------------------------------------------------------------------------------------------------
# patch / unpatch / host options
# ---------------------------------------------------------------------------------------------------------------
def _host_base(tracker: Any) -> type:
    """``ByteTrackTracker`` or ``BoTSORTTracker`` for a supported tracker, else ``UnsupportedHostError``."""
    cls = type(tracker)
    if not isinstance(tracker, (ByteTrackTracker, BoTSORTTracker)):
        raise UnsupportedHostError(f"trackers adapter: {cls.__module__}.{cls.__qualname__} is not a roboflow "
                                   "trackers ByteTrackTracker or BoTSORTTracker")
    foreign = [c for c in cls.__mro__ if c.__module__.startswith("trackers.")
               and c not in (ByteTrackTracker, BoTSORTTracker, BaseTracker)]
    if foreign:
        raise UnsupportedHostError(f"trackers adapter: {cls.__qualname__} (via {foreign[0].__qualname__}) has its own "
                                   "update flow; supported hosts are ByteTrackTracker and BoTSORTTracker")
    return BoTSORTTracker if isinstance(tracker, BoTSORTTracker) else ByteTrackTracker


def is_patched(tracker: Any) -> bool:
    """Whether ``patch`` was applied to this tracker (and not undone)."""
    return get_state(tracker) is not None


def _install_cmc(tracker: Any, cmc: Any) -> None:
    """``tracker.cmc = cmc`` (under the 9-state wrapper when the tracker runs VACKF) and ``enable_cmc = True``."""
    state = get_state(tracker)
    if isinstance(tracker.__dict__.get("cmc"), _CMCSeam):
        tracker.cmc.inner = cmc
    elif state is not None and state.kf is not None:
        tracker.cmc = _CMCSeam(cmc, tracker)
    else:
        tracker.cmc = cmc
    tracker.enable_cmc = True


def apply_protocol(tracker: Any, *, new_track_thresh: float | None = None, iou: str | None = None,
                   cmc: str | None = None, camera_motion: Any = None) -> Any:
    """Host options on a ``trackers`` tracker, patched or not; returns it.

    ``camera_motion``: a GMC file path, an (F, 2, 3) array of warps, a ``FileCMC`` (this module's, or
    ``socialtrack_plugins.data.gmc.FileCMC``'s warps) or a CMC with ``estimate(frame, dets)`` (the host's ``CMC``).
    BoT-SORT: installed as ``tracker.cmc`` with ``enable_cmc = True`` (used when ``update`` gets a frame).
    ByteTrackTracker, which has no camera-motion step: the adapter applies the warp after the predict (an
    unpatched tracker becomes the generated class without a patch; an image-based source needs
    ``update(detections, frame)``). ``new_track_thresh`` / ``iou="official"`` / ``cmc="official"`` are refused
    (module docstring).
    """
    base = _host_base(tracker)
    if new_track_thresh is not None:
        raise ValueError("trackers hosts take the new-track threshold as track_activation_threshold in their "
                         "constructor; the new_track_thresh host option is boxmot's")
    if iou not in (None, "host"):
        raise ValueError("iou='official' (+1 pixel IoU) is only emulated on the boxmot host")
    if cmc not in (None, "host"):
        raise ValueError("cmc='official' is a boxmot BotSort option (trackers has one camera-motion formula)")
    if camera_motion is not None:
        if isinstance(camera_motion, FileCMC):
            source = camera_motion
        elif isinstance(camera_motion, _FileCMC):
            source = FileCMC(camera_motion.warps, start=camera_motion.start)
        elif isinstance(camera_motion, (str, os.PathLike, np.ndarray)):
            source = FileCMC(camera_motion)
        elif callable(getattr(camera_motion, "estimate", None)):
            source = camera_motion
        else:
            raise ValueError(f"camera_motion must be a GMC file, an (F, 2, 3) array or a CMC with estimate(); got "
                             f"{type(camera_motion).__name__}")
        if base is BoTSORTTracker:
            _install_cmc(tracker, source)
        else:  # ByteTrackTracker: the adapter's camera step (an unpatched tracker becomes the generated class)
            tracker.__dict__[_CAMERA_ATTR] = source
            if not isinstance(tracker, _TrackersMixin):
                tracker.__class__ = social_class_for(type(tracker))
    return tracker


_CAMERA_ATTR = "_socialtrack_camera"  # ByteTrackTracker's camera_motion source (an instance attribute)
_CAMERA_INPUT_ATTR = "_socialtrack_camera_input"  # (frame, detections) of the update being run


def _has_run(tracker: Any) -> bool:
    return bool(tracker.tracks) or tracker._next_track_id != 0 or getattr(tracker, "frame_id", 0) != 0


def _host_cmc(tracker: Any, host_options: Mapping[str, Any]) -> bool:
    """Whether the tracker compensates camera motion: a ``camera_motion`` source (given now or before), or a
    BoTSORTTracker with its CMC enabled."""
    return host_options.get("camera_motion") is not None or tracker.__dict__.get(_CAMERA_ATTR) is not None or (
        _host_base(tracker) is BoTSORTTracker and bool(tracker.enable_cmc) and tracker.cmc is not None)


def effective_config(tracker: Any, config: Any = None, *, vackf: bool | None = None, gmcs: bool | None = None,
                     stmp: bool | None = None, **host_options: Any) -> SocialTrackConfig:
    """The ``SocialTrackConfig`` that ``patch(tracker, config=config, ...)`` with these arguments runs on this
    tracker (``config`` None: "plus"; a shipped preset resolved by ``PRESET_TABLE``; any other config as given)."""
    return for_host(resolve_config(config, vackf=vackf, gmcs=gmcs, stmp=stmp), PRESET_TABLE,
                    f"trackers.{_host_base(tracker).__name__}", _host_cmc(tracker, host_options))


def patch(
    tracker: Any,
    *,
    vackf: bool | None = None,
    gmcs: bool | None = None,
    stmp: bool | None = None,
    config: SocialTrackConfig | Mapping[str, Any] | str | os.PathLike | None = None,
    adaptive: bool | None = None,
    stmp_model: Any = None,
    **host_options: Any,
) -> Any:
    """Patch one ``trackers`` ``ByteTrackTracker`` / ``BoTSORTTracker`` instance in place and return it.

    ``vackf`` / ``gmcs`` / ``stmp``: ``None`` keeps the config's toggle, a bool overrides it. ``config``:
    ``SocialTrackConfig``, preset name, dict, YAML path or ``None`` ("plus"). ``adaptive``: ``False`` forces VACKF's linear mode (the
    host filter in the 9-state layout), ``True`` forces VACKF even when ``vackf`` is off. ``stmp_model``: an STMP
    predictor instead of ``STMP.pretrained(config.stmp_weights)``. ``host_options``: :func:`apply_protocol`'s
    keywords. All modules off and ``adaptive=None`` attach ``tracker.socialtrack`` and change nothing else.
    """
    base = _host_base(tracker)
    check_host_option_names(host_options)
    cfg = effective_config(tracker, config, vackf=vackf, gmcs=gmcs, stmp=stmp, **host_options)
    refuse_unwired(cfg, "trackers", WIRES)
    if cfg.frame_shift and _host_cmc(tracker, host_options) and base is BoTSORTTracker:
        raise ValueError("trackers BoTSORTTracker with camera-motion compensation: this host applies its CMC after "
                         "the predict, where the frame shift runs, so frame_shift is refused with CMC here; set "
                         "frame_shift=False (preset 'plus' does so here) or switch the host's CMC off")
    mode = kf_mode(cfg, adaptive)
    if cfg.frame_shift and mode == "host":
        mode = "linear"  # the shift moves VACKF estimators (the host's own keep their state elsewhere)
    if check_repatch(tracker, settings_key(cfg, mode)):
        if host_options:
            apply_protocol(tracker, **host_options)
        return tracker
    if _has_run(tracker):
        raise ValueError(f"patch the {type(tracker).__name__} before its first update (it has tracks); call "
                         "tracker.reset() first")
    shadow = sorted(n for n in _OVERRIDES if n in tracker.__dict__)
    if shadow:
        raise ValueError(f"{type(tracker).__name__} has instance attribute(s) {shadow} that would shadow the methods "
                         "the patch overrides; delete them (or patch a fresh tracker)")
    if mode != "host" and tracker.state_estimator_class is not _DEFAULT_ESTIMATOR[base]:
        raise ValueError(f"VACKF reproduces {base.__name__}'s default {_DEFAULT_ESTIMATOR[base].__name__} only; got "
                         f"state_estimator_class={tracker.state_estimator_class!r} (use the default, or patch with "
                         "all modules off)")
    if host_options:
        apply_protocol(tracker, **host_options)
    state = SocialTrackState(config=cfg, mode=mode, host=f"trackers.{base.__name__}", host_class=type(tracker),
                             host_kf=tracker.state_estimator_class)
    if mode != "host":
        from socialtrack_plugins.motion import VACKF

        fixed = TRACKERS_BYTETRACK_NOISE if base is ByteTrackTracker else None
        state.kf = VACKF("xywh", adaptive=(mode == "adaptive"), config=cfg, fixed_noise=fixed, own_states=True)
        state.handler = build_handler(state.kf, cfg, stmp=stmp_model)
        tracker.state_estimator_class = _EstimatorFactory(state.kf)
        if state.handler is not None and base is ByteTrackTracker:
            tracker.iou = _SeamIoU(tracker.iou, state)
        if base is BoTSORTTracker and tracker.cmc is not None:
            tracker.cmc = _CMCSeam(tracker.cmc, tracker)
    attach_state(tracker, state)
    tracker.__class__ = social_class_for(type(tracker))
    return tracker


def unpatch(tracker: Any) -> Any:
    """Undo ``patch``: the host class, estimator class, IoU and CMC objects come back and ``tracker.socialtrack``
    goes; a tracker that has run frames is ``reset()`` (its tracks hold 9-state VACKF states). ``ValueError`` if
    the tracker is not patched."""
    state = detach_state(tracker)
    tracker.__class__ = state.host_class
    tracker.state_estimator_class = state.host_kf
    if isinstance(tracker.__dict__.get("iou"), _SeamIoU):
        tracker.iou = tracker.iou.inner
    if isinstance(tracker.__dict__.get("cmc"), _CMCSeam):
        tracker.cmc = tracker.cmc.inner
    if _has_run(tracker):
        tracker.reset()
    return tracker


# ---------------------------------------------------------------------------------------------------------------
# registration in the host's tracker registry
# ---------------------------------------------------------------------------------------------------------------
_REGISTERED = {"socialbytetrack": ByteTrackTracker, "socialbotsort": BoTSORTTracker}


def _registered_class(name: str, host: type, cfg: SocialTrackConfig) -> type:
    @functools.wraps(host.__init__)
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        host.__init__(self, *args, **kwargs)
        patch(self, config=type(self)._socialtrack_default_config)

    social = social_class_for(host)
    return type(social.__name__, (social,), {
        "__init__": __init__, "__module__": __name__, "__doc__": social.__doc__, "tracker_id": name,
        "_socialtrack_default_config": cfg, "_socialtrack_registered": True, "_st_base": host,
    })


def register(config: SocialTrackConfig | Mapping[str, Any] | str | os.PathLike | None = None, *,
             vackf: bool | None = None, gmcs: bool | None = None, stmp: bool | None = None) -> tuple[type, type]:
    """Add ``"socialbytetrack"`` and ``"socialbotsort"`` to the host's tracker registry (what ``trackers``' CLI
    and tuner look trackers up in); returns the two classes, which take the host's constructor keywords and patch
    themselves with ``config`` / toggles. The host's own entries are not touched. Undo with ``unregister()``."""
    cfg = resolve_config(config, vackf=vackf, gmcs=gmcs, stmp=stmp)
    registry = BaseTracker._registry
    for name in _REGISTERED:
        current = registry.get(name)
        if current is not None and not getattr(current.tracker_class, "_socialtrack_registered", False):
            raise ValueError(f"trackers registry entry {name!r} is already taken by {current.tracker_class!r}")
    classes = tuple(_registered_class(name, host, cfg) for name, host in _REGISTERED.items())  # registers them
    return classes  # type: ignore[return-value]


def unregister() -> None:
    """Remove the entries ``register()`` added (entries owned by someone else are left alone)."""
    registry = BaseTracker._registry
    for name in _REGISTERED:
        current = registry.get(name)
        if current is not None and getattr(current.tracker_class, "_socialtrack_registered", False):
            del registry[name]


# ---------------------------------------------------------------------------------------------------------------
# official-protocol trackers for the evaluation
# ---------------------------------------------------------------------------------------------------------------
#: how each official MOT17 half-val setting reaches these hosts ("-": cannot be matched)
PROTOCOL_MAPPING = """\
| official setting | ByteTrackTracker | BoTSORTTracker |
|---|---|---|
| first association: score > 0.6 | `high_conf_det_threshold=0.6` (score >= 0.6) | `high_conf_det_threshold=0.6` (score >= 0.6) |
| second association: 0.1 < score | the runner drops detections with score <= 0.1 (the host has no low floor; such detections could only enter the second association) | host: score > 0.1 (same) |
| new track: score >= 0.7 | `track_activation_threshold=0.7` | `track_activation_threshold=0.7` |
| first association: cost 1 - IoU * score <= match_thresh | `minimum_iou_threshold = 1 - 0.9 = 0.1` on plain IoU: - (no score fusion) | `minimum_iou_threshold_first_assoc = 1 - 0.8 = 0.2` on IoU * score (same) |
| second association: 1 - IoU <= 0.5 | - (the same `minimum_iou_threshold` 0.1 serves both stages) | `minimum_iou_threshold_second_assoc=0.5` (same) |
| second association on Tracked tracks only | - (every track unmatched in the first stage, lost ones too) | host: tracked only (same) |
| unconfirmed tracks: own stage, cost 0.7 on fused IoU | - (no separate stage; immature tracks are in the pool) | `minimum_iou_threshold_unconfirmed_assoc=0.3` (same) |
| activation after the 2nd match; frame 1 activates at once | `minimum_consecutive_frames=2`; - (no first-frame activation) | `minimum_consecutive_frames=2`, `instant_first_frame_activation=True` |
| track_buffer 30 (14 for MOT17-05/06, 25 for -13/14) at 30 fps | `lost_track_buffer` with the same overrides, `frame_rate=30` | same |
| camera motion: GMC files, kron(I4, R) on the state | - | the files as `camera_motion`; the host's formula moves centre and centre velocity only (sizes kept) |
| output: Kalman state of activated tracks | - (the host outputs the matched *detection* boxes with their track id) | - (same; the official BoT-SORT also outputs unconfirmed tracks) |
| w*h > 100 (ByteTrack) / 10 (BoT-SORT), w/h <= 1.6, skip empty frames | the runner (as for every host) | the runner |
"""


def official_host_kwargs(host: str, sequence: str | None = None) -> dict[str, Any]:
    """``ByteTrackTracker`` / ``BoTSORTTracker`` keywords for the official MOT17 half-val settings
    (:data:`PROTOCOL_MAPPING`), with the per-sequence ``lost_track_buffer``."""
    if host not in PROTOCOLS:
        raise ValueError(f"host must be 'bytetrack' or 'botsort'; got {host!r}")
    return protocol_host_kwargs(PROTOCOLS[host], sequence)


def protocol_host_kwargs(p: Any, sequence: str | None = None) -> dict[str, Any]:
    """:func:`official_host_kwargs` for any ``socialtrack_plugins.data.protocols.Protocol`` ``p`` (its
    ``name`` picks the tracker)."""
    if p.name not in ("bytetrack", "botsort"):
        raise ValueError(f"protocol name must be 'bytetrack' or 'botsort'; got {p.name!r}")
    host = p.name
    common = dict(lost_track_buffer=p.buffer_for((sequence or "").upper()), frame_rate=float(p.frame_rate),
                  track_activation_threshold=p.new_track_thresh, minimum_consecutive_frames=2,
                  high_conf_det_threshold=p.track_high_thresh)
    if host == "bytetrack":
        return dict(common, minimum_iou_threshold=round(1.0 - p.match_thresh, 10))
    return dict(common, minimum_iou_threshold_first_assoc=round(1.0 - p.match_thresh, 10),
                minimum_iou_threshold_second_assoc=0.5, minimum_iou_threshold_unconfirmed_assoc=0.3,
                enable_cmc=False, instant_first_frame_activation=True)


def make_tracker(host: str = "bytetrack", vackf: bool | None = None, gmcs: bool | None = None,
                 stmp: bool | None = None, config: Any = None, *, sequence: str | None = None,
                 gmc_file: Any = None, adaptive: bool | None = None, stmp_model: Any = None,
                 **host_kwargs: Any) -> Any:
    """A patched ``trackers`` tracker with :func:`official_host_kwargs` (``host_kwargs`` win); ``gmc_file``
    (BoT-SORT): the camera-motion source (without it, no camera motion)."""
    kwargs = dict(official_host_kwargs(host, sequence), **host_kwargs)
    if host == "bytetrack":
        if gmc_file is not None:
            raise ValueError("gmc_file is for BoT-SORT only (ByteTrack has no camera-motion step)")
        tracker = ByteTrackTracker(**kwargs)
        options = {}
    else:
        tracker = BoTSORTTracker(**kwargs)
        options = {} if gmc_file is None else {"camera_motion": gmc_file}
    return patch(tracker, vackf=vackf, gmcs=gmcs, stmp=stmp, config=config, adaptive=adaptive,
                 stmp_model=stmp_model, **options)
