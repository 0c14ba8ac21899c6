"""SocialTrack plug-ins for boxmot 25.0.0 ``ByteTrack`` and ``BotSort`` (Python backend).

Use it in your tracker::

    from boxmot import ByteTrack
    from socialtrack_plugins.adapters.boxmot import patch
    tracker = patch(ByteTrack(track_thresh=0.6, match_thresh=0.9, track_buffer=30))   # preset "plus"

or ``SocialByteTrack(...)`` / ``SocialBotSort(...)`` (same keywords as the host plus ``socialtrack=`` config), or
``register()`` so that ``boxmot.create_tracker(TrackerSpec("bytetrack"))`` builds the patched classes.

``patch`` swaps the instance's class for the generated subclass ``SocialByteTrack`` / ``SocialBotSort`` (for a
user subclass ``C`` of the host: ``SocialC``, generated once); other instances and the host classes are untouched,
and ``copy.deepcopy`` / ``pickle`` keep the patch. The subclass overrides, each calling the host through ``super()``:

* **VACKF** (paper §3.C) replaces ``tracker.kalman_filter`` ("xyah" for ByteTrack, "xywh" for BotSort, the
  tracker's ``kalman_noise_config`` passed through), and again after every ``reset()`` (the host's ``reset``
  rebuilds its linear filter). Tracks take the filter in ``activate`` and ``BoxTrack.multi_predict`` groups by
  filter, so nothing else is replaced. The 9th state (acceleration) sits at index 8, so every host index keeps its
  meaning.
* **GMCS / STMP** (paper §3.D-E, ``LowQualityHandler``) run at the seam after the host's first association.
  BotSort: ``_second_association``. ByteTrack (``_track_detections`` runs its three association stages inline):
  the stage cost methods. Its first stage calls ``_fused_association_cost(strack_pool, detections)``, the second
  calls ``association_distance(r_tracked, detections_second)`` directly (after the first stage's updates), the
  third ``_fused_association_cost(unconfirmed, ...)`` (after the second stage's updates and ``mark_lost``). So the
  subclass remembers the pool at the first call; at the second, low-quality tracks = pool tracks not updated this
  frame (``track.frame_id != frame_count``: boxmot stamps ``frame_id`` only in activate / update / re_activate)
  and high = the updated ones, in pool order (the host's assignment lists matches and leftovers in track order);
  the handler runs there, before the second association (Algorithm 1). After each frame ``handler.record`` gets
  every live track (``active_tracks + lost_stracks``) with ``observed = track.frame_id == tracker.frame_count``.
* **Presets per host** (``PRESET_TABLE``, docs/adapters.md): a BotSort with a ``cmc`` (its own, or a
  ``camera_motion`` / ``install_file_cmc`` source given before or in ``patch``) and a ByteTrack given a
  ``camera_motion`` source compensate camera motion (decided at patch time); there a shipped preset keeps the
  host's motion model. ``effective_config`` tells what a patch would run.
* **SocialTrack+ re-update** (``config.reupdate``): after the host's update, the tracks updated this frame are
  re-updated with their detection rows (``dets[det_ind]``).
* **SocialTrack+ frame shift** (``config.frame_shift``): at the first association's cost call (ByteTrack: the
  first ``_fused_association_cost``; BotSort: ``_first_association_cost``, after the host's predict and
  camera-motion step) the pool is moved by the frame shift of the detections (``SocialTrackState.shift_pool``; the host's
  Tracked tracks vote; ByteTrack: the frame's first ``_fused_association_cost`` call).
* **SocialTrack+ Mahalanobis bonus** (``config.mahalanobis_weight``): the cost that call returns gets the bonus of
  ``social/mahalanobis.py`` inside ``match_thresh``, from the pool's VACKF states and the detections' boxes in
  the filter's measurement space (ByteTrack ``xyah``, BotSort ``xywh``).
* **SocialTrack+ confidence term** (``config.confidence_weight``, boxmot only): that cost also gets
  ``weight * |c_hat - s|`` inside ``match_thresh`` (``social/confidence.py``; the tracks' expected scores from a
  memory of their ``conf`` fed by the per-frame ``record``); on ByteTrack the frame's one ``association_distance``
  call outside the fused cost calls (the second association, the low-score detections) gets the same term inside
  the host's gate 0.5. With it on, ``update`` refuses a frame whose detection scores leave [0, 1], before the host
  runs.
* **SocialTrack+ height-modulated IoU** (``config.height_modulated_iou``, boxmot only): ``association_distance``,
  which every association stage of both hosts calls (inside the score fusion where the host fuses), returns
  ``1 - IoU x HIoU`` (``social/cost.py`` ``height_iou``) instead of ``1 - IoU``; the terms above act on that cost.
* **SocialTrack+ detection-box output** (``config.output_detection_box``): ``_track_box_for_output`` reports, for
  a track updated with a detection this frame, that detection's box instead of the filter's posterior.
* **Bad detections**: ``update`` with NumPy rows drops those with a non-finite value or no area before the host
  (which refuses the whole frame), counted in ``tracker.socialtrack.stats["dropped_detections"]`` and warned
  once per tracker; the output's ``det_ind`` column still indexes the caller's rows. In every mode, all
  modules off included.
* **Camera motion (ByteTrack)**: the host option ``camera_motion`` gives ByteTrack, which has no camera-motion
  step, BoT-SORT's camera-motion compensation: at the frame's first ``_fused_association_cost`` call (after the
  host's predict, before the frame shift and the first association) the source's warp moves the pool and the
  unconfirmed tracks (centre and centre velocity; ``motion.cmc.camera_motion`` with ``sizes="keep"``, since the
  xyah state's aspect and height are left as they are), and the handler's history follows. The source is a GMC
  file / (F, 2, 3) array / ``FileCMC`` (one line per frame), or any object with ``apply(img, dets) -> (2, 3)``
  (e.g. boxmot's own ``SOF`` / ``ECC``, which need the frame: ``update(dets, img)``). It works on an unpatched
  ByteTrack too (the instance becomes ``SocialByteTrack`` with no patch), and a patched one counts as
  compensating camera motion for the camera-aware switches.
* **Camera motion (BotSort)**: ``_apply_aabb_camera_motion_compensation`` applies the formula of the ``cmc``
  option to 9-state (and, with ``cmc="official"``, 8-state) means, and warps the handler's history with the same
  matrix (the host's ``STrack.multi_gmc`` raises for 9 states). ``cmc="host"`` (default) is boxmot's own semantics
  (box corners warped, enclosing box taken; ``motion.cmc.aabb_camera_motion``), so a patched tracker with
  ``adaptive=False`` reproduces the unpatched one; ``cmc="official"`` is BoT-SORT's ``kron(I4, R)``
  (``motion.cmc.camera_motion``).

Host-emulation options (``patch(..., **host_options)`` or ``apply_protocol(tracker, **host_options)`` on a tracker
that stays unpatched; see ``adapters._common.HostOptions``): ``new_track_thresh`` (ByteTrack's ``det_thresh``),
``iou="official"`` (+1-pixel IoU), ``cmc`` (above), ``camera_motion`` (BotSort: a BoT-SORT GMC file / (F, 2, 3)
array / ``FileCMC`` installed by ``install_file_cmc``; ByteTrack: the same, or an image-based CMC object, above).
``unconfirmed_outputs(tracker)`` gives the rows of the tracks started this frame, which the official BoT-SORT also
outputs. ``official_host_kwargs`` / ``make_tracker`` build the official-protocol trackers.

Refused with a clear error: the C++ backend (``TrackerSpec(..., backend="cpp")``: nothing to patch), OBB
trackers, GMCS / STMP with ``per_class=True`` or ``variable_dt=True`` (the handler's neighbours, speeds and
history assume one pass per frame and a one-frame step; VACKF alone works in both modes), patching a
tracker that has already run frames (call ``reset()`` first), any other class (``UnsupportedHostError``, a
``TypeError``), and a second ``patch`` with different settings (``ValueError``; the same settings are a no-op).

Spawned evaluation workers (``boxmot eval`` runs one spawned process per sequence) do not see a patch made in the
parent. Three ways, in order of preference:

1. the injected-tracker path: ``replay_build(..., tracker=patch(ByteTrack(...)))`` (serial, in-process);
2. call ``register()`` at the *top level* of your script (spawn re-imports ``__main__``, so workers run it too);
3. for the ``boxmot`` CLI, an env-gated start-up hook: put ``import socialtrack_plugins.adapters.boxmot as m;
   m.register_from_env()`` in a ``sitecustomize.py`` on ``PYTHONPATH`` (or as one ``import ...`` line in a ``.pth``
   file in site-packages) and run with ``SOCIALTRACK_BOXMOT=1`` (and optionally ``SOCIALTRACK_CONFIG=cfg.yaml``).
   Environment variables and ``PYTHONPATH`` are inherited by spawned workers; without ``SOCIALTRACK_BOXMOT`` the
   hook does nothing.
"""
from __future__ import annotations

import dataclasses
import functools
import os
import types
import warnings
from pathlib import Path
from typing import Any, Mapping

import numpy as np

import boxmot.trackers.box.botsort.tracker as _bs_module
import boxmot.trackers.box.bytetrack.tracker as _bt_module
from boxmot.motion.cmc.base_cmc import BaseCMC
from boxmot.trackers.box.botsort.track import TrackState as _BSTrackState
from boxmot.trackers.box.bytetrack.track import TrackState as _BTTrackState

from socialtrack_plugins.adapters._common import (
    ADAPTER_OPTIONS,
    HOST_ASSOCIATION,
    HOST_MOTION,
    check_host_option_names,
    SocialTrackState,
    ConstructorPatchMixin,
    UnsupportedHostError,
    attach_state,
    build_handler,
    build_kf,
    check_repatch,
    for_host,
    detach_state,
    get_options,
    get_state,
    iou_plus_one,
    kf_mode,
    needs_handler,
    observed_mask,
    resolve_config,
    set_options,
    settings_key,
    state_xyxy,
    tlwh_to_measurement,
    xywh_to_xyxy,
)
from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.data.gmc import FileCMC as _FileCMC
from socialtrack_plugins.social.cost import height_iou
from socialtrack_plugins.data.protocols import PROTOCOLS
from socialtrack_plugins.motion.cmc import (  # noqa: F401  (aabb_camera_motion: its old name here)
    aabb_camera_motion,
    normalise_warp,
    warp_tracks,
)

__all__ = [
    "PRESET_TABLE",
    "WIRES",
    "effective_config",
    "FileCMC",
    "SocialBotSort",
    "SocialByteTrack",
    "UnsupportedHostError",
    "aabb_camera_motion",
    "apply_protocol",
    "has_camera_motion",
    "install_file_cmc",
    "is_patched",
    "make_tracker",
    "official_host_kwargs",
    "patch",
    "register",
    "register_from_env",
    "social_class_for",
    "unconfirmed_outputs",
    "unpatch",
    "unregister",
]


def _host_class(module: types.ModuleType, name: str) -> type:
    """The host class even if this module is re-imported while ``register()`` is active."""
    for cls in getattr(module, name).__mro__:
        if cls.__module__.startswith("boxmot."):
            return cls
    raise ImportError(f"cannot find boxmot's own {name} class")  # pragma: no cover


HostByteTrack = _host_class(_bt_module, "ByteTrack")
HostBotSort = _host_class(_bs_module, "BotSort")

_ENV_ENABLE = "SOCIALTRACK_BOXMOT"
_ENV_CONFIG = "SOCIALTRACK_CONFIG"

#: the camera-motion formulas of the ``cmc`` host option
CMC_FORMULAS = ("host", "official")
#: the gate of boxmot ByteTrack's second association (its ``AssociationStage`` threshold on 1 - IoU)
_BYTE_SECOND_THRESH = 0.5
#: host methods the generated subclasses override (an instance attribute of the same name would shadow them)
_OVERRIDES = ("update", "reset", "_track_detections", "_fused_association_cost", "association_distance",
              "_second_association", "_apply_aabb_camera_motion_compensation", "_first_association_cost")


# ---------------------------------------------------------------------------------------------------------------
# the generated subclasses: every override defers to the host when the instance is not patched
# ---------------------------------------------------------------------------------------------------------------
class _BoxmotMixin(ConstructorPatchMixin):
    """Overrides shared by the boxmot ``Social*`` classes (see the module docstring); the constructor is
    ``ConstructorPatchMixin``'s (host keywords plus ``socialtrack=`` / toggles)."""

    _st_adapter = __name__

    def update(self, detections, frame=None, **kwargs):
        """NumPy rows with a non-finite value or without area are dropped before the host (which would refuse the
        whole frame); the output's ``det_ind`` column still indexes the caller's rows."""
        state = get_state(self)
        keep = None
        if state is not None and type(detections) is np.ndarray and detections.ndim == 2 and len(detections) \
                and detections.shape[1] >= 5:
            keep = state.screen_detections(detections[:, :4], detections[:, 4:])
            if state.confidences is not None:  # the confidence term reads scores as probabilities
                conf = detections[:, 4] if keep is None else detections[keep, 4]
                if ((conf < 0) | (conf > 1)).any():
                    raise ValueError(f"{state.host}: confidence_weight needs detection scores in [0, 1] (column "
                                     f"4); got {float(conf.min())!r} .. {float(conf.max())!r}")
        if keep is None:
            return super().update(detections, frame, **kwargs)
        out = super().update(detections[keep], frame, **kwargs)
        if len(out):
            out = np.array(out, copy=True)
            out[:, -1] = np.flatnonzero(keep)[out[:, -1].astype(np.int64)]
        return out

    def association_distance(self, atracks, btracks):
        """``height_modulated_iou``: the host's IoU distance ``1 - IoU`` as ``1 - IoU x HIoU`` (social/cost.py
        ``height_iou`` of the same boxes the host scores); every association stage reads it, ByteTrack's and
        BotSort's score fusion included."""
        cost = super().association_distance(atracks, btracks)
        state = get_state(self)
        if state is None or not state.config.height_modulated_iou or not np.size(cost):
            return cost
        hiou = height_iou(self._association_boxes(atracks), self._association_boxes(btracks))
        return (1.0 - (1.0 - np.asarray(cost, dtype=np.float64)) * hiou).astype(np.asarray(cost).dtype, copy=False)

    def reset(self) -> None:
        super().reset()  # the host rebuilds its linear filter: put the VACKF back
        camera = self.__dict__.get(_CAMERA_ATTR)
        if camera is not None:  # ByteTrack's camera motion (BotSort's host resets its own cmc)
            if callable(getattr(camera, "reset", None)):
                camera.reset()
            self.__dict__.pop(_CAMERA_FRAME_ATTR, None)
        state = get_state(self)
        if state is None:
            return
        if state.kf is not None:
            self.kalman_filter = state.kf
        state.reset()
        state.seam.clear()

    def _track_detections(self, dets, img=None, embs=None, masks=None):
        state = get_state(self)
        if state is not None and state.config.output_detection_box:
            self.__dict__[_DETS_ATTR] = np.asarray(dets)  # read by _track_box_for_output while the frame runs
            try:
                return self._track_detections_camera(dets, img, embs, masks)
            finally:
                self.__dict__.pop(_DETS_ATTR, None)
        return self._track_detections_camera(dets, img, embs, masks)

    def _track_box_for_output(self, track):
        """``output_detection_box``: a track updated with a detection this frame reports that detection's box."""
        dets = self.__dict__.get(_DETS_ATTR)
        if dets is not None and track.frame_id == self.frame_count and not getattr(track, "is_obb", False):
            return np.asarray(dets[int(track.det_ind), :4], dtype=np.float64)
        return super()._track_box_for_output(track)

    def _track_detections_camera(self, dets, img, embs, masks):
        camera = self.__dict__.get(_CAMERA_ATTR)
        if camera is not None:  # ByteTrack's camera motion reads them at the first cost
            if isinstance(camera, _FileCMC):
                camera.check_next()  # refused before the host runs
            self.__dict__[_CAMERA_INPUT_ATTR] = (img, dets)
            try:
                return self._track_detections_social(dets, img, embs, masks)
            finally:
                self.__dict__.pop(_CAMERA_INPUT_ATTR, None)  # (no reference to the frame is kept)
        return self._track_detections_social(dets, img, embs, masks)

    def _track_detections_social(self, dets, img, embs, masks):
        state = get_state(self)
        if state is None or not state.records:
            return super()._track_detections(dets, img, embs, masks)
        state.seam.clear()
        out = super()._track_detections(dets, img, embs, masks)
        state.seam.clear()  # drop this frame's track references
        live = list(self.active_tracks) + list(self.lost_stracks)
        observed = observed_mask(live, self.frame_count)
        if state.config.reupdate:
            seen = [t for t, o in zip(live, observed) if o]
            if seen:
                # the boxes x1, y1, x2, y2 of the detections the observed tracks were updated with
                rows = np.asarray(dets, dtype=np.float64)[[int(t.det_ind) for t in seen], :4]
                state.reupdate(seen, self.frame_count, _xyxy_to_measurement(rows, state.kf.measurement),
                               id_attr="id")
        state.record(live, self.frame_count, observed, id_attr="id")
        return out


def _shift_pool(state: SocialTrackState, tracks, detections, tracked: Any, measurement: str) -> None:
    """``frame_shift``: move the first association's pool (predicted) by the frame shift; the host's Tracked
    tracks vote. ``measurement``: the state layout of the host's tracks ("xyah" ByteTrack, "xywh" BotSort)."""
    if not len(tracks) or not len(detections):
        return
    dets = xywh_to_xyxy([x.xywh for x in detections])  # detections carry centre, w, h
    state.shift_pool(tracks, state_xyxy(tracks, measurement), [t.state == tracked for t in tracks], dets)


def _first_cost_terms(state: SocialTrackState, tracks, detections, cost, thresh: float, boxes: str):
    """The first association's cost with the SocialTrack+ terms that are on: the Mahalanobis bonus (detections'
    ``boxes``: "xyah" ByteTrack, "xywh" BotSort) and the confidence term, each inside ``thresh``."""
    if state.config.mahalanobis_weight > 0:
        cost = state.mahalanobis_cost(tracks, cost, [getattr(d, boxes) for d in detections], thresh)
    if state.config.confidence_weight > 0:
        cost = _confidence_cost(state, tracks, detections, cost, thresh, state.config.confidence_weight)
    return cost


def _confidence_cost(state: SocialTrackState, tracks, detections, cost, thresh: float, weight: float):
    """``confidence_weight*``: an association's cost with the confidence term (social/confidence.py)."""
    return state.confidence_cost(tracks, cost, [float(d.conf) for d in detections], thresh, weight, id_attr="id")


def _xyxy_to_measurement(xyxy: np.ndarray, measurement: str) -> np.ndarray:
    """(N, 4) ``x1, y1, x2, y2`` -> the filter's measurement space (``tlwh_to_measurement``)."""
    tlwh = np.column_stack([xyxy[:, 0], xyxy[:, 1], xyxy[:, 2] - xyxy[:, 0], xyxy[:, 3] - xyxy[:, 1]])
    return tlwh_to_measurement(tlwh, measurement)


def _handler_state(tracker: Any) -> SocialTrackState | None:
    state = get_state(tracker)
    return state if state is not None and state.handler is not None else None


class _ByteTrackMixin(_BoxmotMixin):
    """ByteTrack's seam through its stage cost methods (see the module docstring)."""

    def _fused_association_cost(self, tracks, detections):
        if self.__dict__.get(_CAMERA_ATTR) is not None and self.__dict__.get(_CAMERA_FRAME_ATTR) != self.frame_count:
            self.__dict__[_CAMERA_FRAME_ATTR] = self.frame_count  # the frame's first call: the predicted pool
            self._byte_camera_motion(tracks)
        state = get_state(self)
        first = state is not None and state.first_cost_frame != self.frame_count
        if first:  # the frame's first cost call: the predicted pool
            state.first_cost_frame = self.frame_count
            if state.config.frame_shift:
                _shift_pool(state, tracks, detections, _BTTrackState.Tracked, "xyah")
        if state is None:
            return self._seam_cost(tracks, detections)
        state.cost_depth += 1  # (the host's fused cost calls ``association_distance`` inside)
        try:
            cost = self._seam_cost(tracks, detections)
        finally:
            state.cost_depth -= 1
        if first:
            cost = _first_cost_terms(state, tracks, detections, cost, self.match_thresh, "xyah")
        return cost

    def _byte_camera_motion(self, pool) -> None:
        """``camera_motion`` on ByteTrack: the frame's warp applied to the predicted pool and the unconfirmed
        tracks (centre and centre velocity), and to the handler's history (see the module docstring)."""
        camera = self.__dict__[_CAMERA_ATTR]
        img, dets = self.__dict__.get(_CAMERA_INPUT_ATTR, (None, None))  # (an image source sets _requires_frame)
        boxes = None if dets is None else np.asarray(dets)[:, :4]
        if isinstance(camera, _FileCMC):
            warp = normalise_warp(camera.apply(img, boxes))
        else:  # an estimate from the frame: a failure is not the caller's error; the frame goes on unwarped
            try:
                warp = normalise_warp(camera.apply(img, boxes))
            except Exception as exc:  # (OpenCV and the CMC classes raise various types)
                warnings.warn(f"camera_motion source {type(camera).__name__} failed on frame {self.frame_count} "
                              f"({exc}); this frame uses the identity warp", RuntimeWarning, stacklevel=2)
                warp = np.eye(2, 3)
        tracks = list(pool) + [t for t in self.active_tracks if not t.is_activated]
        warp_tracks(tracks, warp, "kron", sizes="keep", skip_identity=True)
        state = get_state(self)
        if state is not None:
            state.apply_camera_motion(warp)

    def _seam_cost(self, tracks, detections):
        state = _handler_state(self)
        if state is None:
            return super()._fused_association_cost(tracks, detections)
        seam = state.seam
        if seam.depth == 0 and seam.stage == 0:  # first association: the pool, before any update of this frame
            seam.pool, seam.stage = list(tracks), 1
        seam.depth += 1
        try:
            return super()._fused_association_cost(tracks, detections)
        finally:
            seam.depth -= 1

    def association_distance(self, atracks, btracks):
        full = get_state(self)
        if (full is not None and full.config.confidence_weight > 0 and full.cost_depth == 0
                and full.first_cost_frame == self.frame_count and full.second_cost_frame != self.frame_count):
            # the frame's one direct call after the first association: the second (low-score) association
            full.second_cost_frame = self.frame_count
            cost = self._association_distance_seam(atracks, btracks)
            return _confidence_cost(full, atracks, btracks, cost, _BYTE_SECOND_THRESH, full.config.confidence_weight)
        return self._association_distance_seam(atracks, btracks)

    def _association_distance_seam(self, atracks, btracks):
        state = _handler_state(self)
        if state is not None and state.seam.depth == 0 and state.seam.stage == 1:
            # the second association's cost: the first stage's matches are updated (frame_id stamped)
            seam, frame = state.seam, self.frame_count
            seam.high = [t for t in seam.pool if t.frame_id == frame]
            seam.low = [t for t in seam.pool if t.frame_id != frame]
            state.step(seam.low, seam.high, frame, id_attr="id")
            seam.stage = 2
        return super().association_distance(atracks, btracks)


class _BotSortMixin(_BoxmotMixin):
    """BotSort's seams: ``_second_association`` and the camera-motion step (see the module docstring)."""

    def _first_association_cost(self, tracks, detections):
        state = get_state(self)
        if state is not None and state.config.frame_shift:  # after the host's predict and camera-motion step
            _shift_pool(state, tracks, detections, _BSTrackState.Tracked, "xywh")
        cost = super()._first_association_cost(tracks, detections)
        if state is not None:
            cost = _first_cost_terms(state, tracks, detections, cost, self.match_thresh, "xywh")
        return cost

    def _second_association(self, dets_second, activated_stracks, lost_stracks, refind_stracks, u_track_first,
                            strack_pool):
        args = (dets_second, activated_stracks, lost_stracks, refind_stracks, u_track_first, strack_pool)
        state = _handler_state(self)
        if state is None:
            return super()._second_association(*args)
        low = [strack_pool[i] for i in u_track_first]
        high = list(activated_stracks) + list(refind_stracks)  # = the first-stage matches, updated
        state.step(low, high, self.frame_count, id_attr="id")
        return super()._second_association(*args)

    def _apply_aabb_camera_motion_compensation(self, dets, img, strack_pool, unconfirmed):
        state = get_state(self)
        formula = get_options(self).cmc
        tracks = list(strack_pool) + list(unconfirmed)
        if state is not None and state.kf is not None:  # 9-state tracks
            warp = self.cmc.apply(img, self.cmc_detection_boxes(dets))
            if formula == "official":
                warp_tracks(tracks, warp, "kron", skip_identity=True)
            else:
                warp_tracks(tracks, warp, "aabb")
            state.apply_camera_motion(warp)  # the handler's history follows the same warp (no-op without one)
            return None
        if formula == "official":  # 8-state host tracks, BoT-SORT's formula
            warp_tracks(tracks, self.cmc.apply(img, None), "kron")
            return None
        return super()._apply_aabb_camera_motion_compensation(dets, img, strack_pool, unconfirmed)


class SocialByteTrack(_ByteTrackMixin, HostByteTrack):
    """boxmot ``ByteTrack`` with the SocialTrack plug-ins (see the module docstring). Host keywords unchanged."""

    _st_base = HostByteTrack


class SocialBotSort(_BotSortMixin, HostBotSort):
    """boxmot ``BotSort`` with the SocialTrack plug-ins (see the module docstring). Host keywords unchanged."""

    _st_base = HostBotSort


@functools.lru_cache(maxsize=None)
def social_class_for(cls: type) -> type:
    """The generated subclass a patched instance of ``cls`` becomes (``cls`` itself if it already is one)."""
    if issubclass(cls, _BoxmotMixin):
        return cls
    if cls is HostByteTrack:
        return SocialByteTrack
    if cls is HostBotSort:
        return SocialBotSort
    mixin = _BotSortMixin if issubclass(cls, HostBotSort) else _ByteTrackMixin
    return type(f"Social{cls.__name__}", (mixin, cls), {"__module__": __name__, "_st_base": cls,
                                                        "__doc__": cls.__doc__})


def _warp_states(means: np.ndarray, covs: np.ndarray, warp: np.ndarray, *, official: bool = False):
    """(N, 9) means and covariances through the camera-motion formula of the ``cmc`` option (reupdate snapshots)."""
    from socialtrack_plugins.motion.cmc import camera_motion

    return camera_motion(means, covs, warp) if official else aabb_camera_motion(means, covs, warp)


# ---------------------------------------------------------------------------------------------------------------
# host options (official-protocol emulation)
# ---------------------------------------------------------------------------------------------------------------
def _host_name(tracker: Any) -> str:
    mro_names = {c.__name__ for c in type(tracker).__mro__}
    if "NativeTrackerAdapter" in mro_names or type(tracker).__name__.startswith("Native"):
        raise UnsupportedHostError(
            f"{type(tracker).__name__} is boxmot's C++ backend (TrackerSpec(..., backend='cpp')): it has no Python "
            "Kalman filter or tracks to patch; use backend='python' (the default)"
        )
    if isinstance(tracker, HostBotSort):
        return "boxmot.BotSort"
    if isinstance(tracker, HostByteTrack):
        return "boxmot.ByteTrack"
    raise UnsupportedHostError(
        f"socialtrack_plugins.adapters.boxmot supports boxmot ByteTrack and BotSort; got "
        f"{type(tracker).__module__}.{type(tracker).__qualname__}"
    )


def apply_protocol(tracker: Any, *, new_track_thresh: float | None = None, iou: str | None = None,
                   cmc: str | None = None, camera_motion: Any = None) -> Any:
    """Apply host-emulation options to a boxmot tracker, patched or not; returns it.

    ``new_track_thresh`` (ByteTrack): score a leftover detection needs to start a track (boxmot's ``det_thresh``;
    the official code uses ``track_thresh + 0.1``). ``iou="official"``: the official "+1 pixel" IoU in every
    association stage (``BaseTracker.asso_func``). ``cmc`` (BotSort): "host" (boxmot's warped-corner formula) or
    "official" (BoT-SORT's ``kron(I4, R)``; an unpatched tracker becomes ``SocialBotSort`` without a patch, to run
    it). ``camera_motion``: BotSort: a GMC file, (F, 2, 3) array or ``FileCMC``, installed by
    :func:`install_file_cmc`; ByteTrack: the same or an object with ``apply(img, dets) -> (2, 3)`` warp (boxmot's
    ``SOF`` / ``ECC`` ...), applied before the first association (module docstring; an unpatched tracker becomes
    ``SocialByteTrack`` without a patch, to run it). ``None`` leaves an option as it is. See
    ``adapters._common.HostOptions``.
    """
    host = _host_name(tracker)
    given = {k: v for k, v in (("new_track_thresh", new_track_thresh), ("iou", iou), ("cmc", cmc)) if v is not None}
    options = dataclasses.replace(get_options(tracker), **given)  # validates
    if new_track_thresh is not None and host != "boxmot.ByteTrack":
        raise ValueError("new_track_thresh is a ByteTrack option; BotSort takes new_track_thresh= when built")
    if cmc == "official" and host != "boxmot.BotSort":
        raise ValueError("cmc='official' is a BotSort option (ByteTrack's camera_motion moves centres only)")
    camera = None if camera_motion is None or host != "boxmot.ByteTrack" else _camera_source(camera_motion)
    if camera is not None and getattr(tracker, "per_class", False):
        raise ValueError("camera_motion on ByteTrack needs one tracker pass per frame: use per_class=False")
    if new_track_thresh is not None:
        tracker.det_thresh = new_track_thresh  # read only when new tracks start; reset() keeps it
    if iou == "official":
        tracker.asso_func = iou_plus_one  # BaseTracker.association_similarity reads it in every stage
    if camera is not None:
        tracker.__dict__[_CAMERA_ATTR] = camera
        tracker.__dict__.pop(_CAMERA_FRAME_ATTR, None)
        if not isinstance(camera, _FileCMC):  # boxmot hands ByteTrack the frame only when it says it needs one
            tracker._requires_frame = True
    elif camera_motion is not None:
        install_file_cmc(tracker, camera_motion)
    set_options(tracker, options)
    if (options.cmc == "official" or camera is not None) and not isinstance(tracker, _BoxmotMixin):
        tracker.__class__ = social_class_for(type(tracker))
    return tracker


_CAMERA_ATTR = "_socialtrack_camera"  # ByteTrack's camera_motion source (an instance attribute)
_CAMERA_FRAME_ATTR = "_socialtrack_camera_frame"  # the frame it was last applied in
_CAMERA_INPUT_ATTR = "_socialtrack_camera_input"  # (img, dets) of the frame being tracked
_DETS_ATTR = "_socialtrack_frame_dets"  # the detections of the frame being tracked (output_detection_box)


def _camera_source(source: Any) -> Any:
    """ByteTrack's ``camera_motion`` source: a GMC file path or (F, 2, 3) warps as a ``FileCMC``; a ``FileCMC`` or
    an object with ``apply(img, dets)`` as given."""
    if isinstance(source, _FileCMC):
        return source
    if isinstance(source, (str, os.PathLike, np.ndarray, list, tuple)):
        return FileCMC(np.asarray(source, dtype=np.float64) if isinstance(source, (list, tuple)) else source)
    if callable(getattr(source, "apply", None)):
        return source
    raise ValueError(f"camera_motion must be a GMC file, an (F, 2, 3) warp array, a FileCMC or an object with "
                     f"apply(img, dets) -> (2, 3) warp; got {type(source).__name__}")


def has_camera_motion(tracker: Any) -> bool:
    """Whether a boxmot tracker compensates camera motion: a BotSort with a ``cmc``, a ByteTrack given a
    ``camera_motion`` source."""
    if isinstance(tracker, HostBotSort):
        return getattr(tracker, "cmc", None) is not None
    return tracker.__dict__.get(_CAMERA_ATTR) is not None


def unconfirmed_outputs(tracker: Any) -> np.ndarray:
    """BotSort: output rows ``[x1, y1, x2, y2, id, conf, cls=0, det_ind=-1]`` (K, 8) of the tracks started this
    frame and not yet activated, which the official BoT-SORT outputs too (boxmot outputs activated tracks only)."""
    if _host_name(tracker) != "boxmot.BotSort":
        raise ValueError("unconfirmed_outputs is for BotSort (xywh state)")
    new = [t for t in tracker.active_tracks if not t.is_activated and t.mean is not None]
    if not new:
        return np.zeros((0, 8))
    boxes = xywh_to_xyxy([t.mean[:4] for t in new])  # the BotSort state: centre x, y, w, h
    return np.column_stack([boxes, [t.id for t in new], [t.conf for t in new], np.zeros(len(new)),
                            -np.ones(len(new))])


# ---------------------------------------------------------------------------------------------------------------
# file-based camera motion (BoT-SORT GMC files)
# ---------------------------------------------------------------------------------------------------------------
class FileCMC(_FileCMC, BaseCMC):
    """``socialtrack_plugins.data.gmc.FileCMC`` as a boxmot ``BaseCMC``: camera motion read from a BoT-SORT GMC
    file, one line per ``apply`` (line 0, the identity, on the first update), ``seek``/``reset`` as documented
    there. Works for patched and unpatched BotSort alike (see ``install_file_cmc``)."""


def install_file_cmc(tracker: Any, source: str | os.PathLike | np.ndarray | FileCMC, *, start: int = 0) -> FileCMC:
    """Give a (patched or unpatched) boxmot BotSort a ``FileCMC``; returns it.

    ``source``: a GMC file path, an (F, 2, 3) array of warps, or a ``FileCMC`` (this module's or the host-neutral
    ``socialtrack_plugins.data.gmc.FileCMC``; installed as given, so its owner can ``seek`` it). Also lifts the frame
    requirement that ``BotSort.__init__`` sets because of its image-based CMC, unless something else (centroid
    association) needs the frame, so ``update`` can be called with detections only.
    """
    if not isinstance(tracker, HostBotSort):
        raise UnsupportedHostError(f"install_file_cmc needs a boxmot BotSort; got {type(tracker).__name__}")
    cmc = source if isinstance(source, _FileCMC) else FileCMC(source, start=start)
    tracker.cmc = cmc
    needs_frame = bool(type(tracker)._requires_frame) or (
        bool(getattr(tracker, "uses_frame_dimensions_for_association", False))
        and getattr(tracker, "asso_func_name", "") in {"centroid", "centroid_obb"}
    )
    tracker._requires_frame = needs_frame
    return cmc



# ---------------------------------------------------------------------------------------------------------------
# presets on these hosts
# ---------------------------------------------------------------------------------------------------------------
#: the options of ``_common.ADAPTER_OPTIONS`` this adapter wires: all of them
WIRES = ADAPTER_OPTIONS
#: what each shipped preset means on boxmot's hosts: (host, compensates camera motion) -> preset -> the settings
#: that replace the preset's (docs/adapters.md). The association options of "plus" run on ByteTrack only
PRESET_TABLE = {
    ("boxmot.ByteTrack", False): {},
    ("boxmot.ByteTrack", True): {"plus": HOST_MOTION, "crossing": HOST_MOTION},
    ("boxmot.BotSort", False): {"plus": HOST_ASSOCIATION},
    ("boxmot.BotSort", True): {"plus": {**HOST_MOTION, **HOST_ASSOCIATION}, "crossing": HOST_MOTION},
}


def effective_config(tracker: Any, config: Any = None, *, vackf: bool | None = None, gmcs: bool | None = None,
                     stmp: bool | None = None, **host_options: Any) -> SocialTrackConfig:
    """The ``SocialTrackConfig`` that ``patch(tracker, config=config, ...)`` with these arguments runs on this
    tracker (a shipped preset resolved by ``PRESET_TABLE``; any other config as given)."""
    host_cmc = has_camera_motion(tracker) or host_options.get("camera_motion") is not None
    cfg = resolve_config(config, vackf=vackf, gmcs=gmcs, stmp=stmp)
    return for_host(cfg, PRESET_TABLE, _host_name(tracker), host_cmc)


# ---------------------------------------------------------------------------------------------------------------
# patch / unpatch
# ---------------------------------------------------------------------------------------------------------------
def is_patched(tracker: Any) -> bool:
    """Whether ``patch`` was applied to this tracker (and not undone)."""
    return get_state(tracker) is not None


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
    """Patch a boxmot ``ByteTrack`` / ``BotSort`` instance in place and return it.

    ``vackf`` / ``gmcs`` / ``stmp``: ``None`` keeps the config's toggle (all True by default), a bool overrides it.
    ``config``: SocialTrackConfig, preset name, dict, YAML path or None ("plus"). ``adaptive``: force VACKF with (True) or
    without (False) its acceleration law — ``adaptive=False`` with all modules off is the linear-equivalence check.
    ``stmp_model``: an ``STMP`` instance for the handler (default: ``STMP.pretrained(config.stmp_weights)`` on
    first need). ``host_options``: :func:`apply_protocol`'s keywords (``new_track_thresh``, ``iou``, ``cmc``,
    ``camera_motion``). All modules off and ``adaptive=None`` attach ``tracker.socialtrack`` and keep the host's
    filter.
    """
    host = _host_name(tracker)
    check_host_option_names(host_options)
    cfg = effective_config(tracker, config, vackf=vackf, gmcs=gmcs, stmp=stmp, **host_options)
    mode = kf_mode(cfg, adaptive)
    if host_options.get("cmc") is not None and host_options["cmc"] not in CMC_FORMULAS:
        raise ValueError(f"cmc must be one of {CMC_FORMULAS}; got {host_options['cmc']!r}")
    if check_repatch(tracker, settings_key(cfg, mode)):
        if host_options:
            apply_protocol(tracker, **host_options)
        return tracker
    if getattr(tracker, "is_obb", False):
        raise ValueError("socialtrack_plugins does not support OBB trackers (is_obb=True): VACKF is an AABB model")
    if needs_handler(cfg) and getattr(tracker, "variable_dt", False):
        raise ValueError(
            "GMCS / STMP are not supported with variable_dt=True (their speeds and histories are per frame); "
            "use the fixed frame step, or VACKF alone (gmcs=False, stmp=False)"
        )
    if needs_handler(cfg) and getattr(tracker, "per_class", False):
        raise ValueError(
            "GMCS / STMP need one tracker pass per frame and are not supported with per_class=True; "
            "use per_class=False, or VACKF alone (gmcs=False, stmp=False)"
        )
    shadow = sorted(n for n in _OVERRIDES if n in tracker.__dict__)
    if shadow:
        raise ValueError(f"{type(tracker).__name__} has instance attribute(s) {shadow} that would shadow the methods "
                         "the patch overrides; delete them (or patch a fresh tracker)")
    if tracker.frame_count != 0 or tracker.active_tracks or tracker.lost_stracks:
        raise ValueError(
            f"patch the tracker before its first update (it has run {tracker.frame_count} frames); "
            "call tracker.reset() first"
        )
    state = SocialTrackState(config=cfg, mode=mode, host=host, host_class=type(tracker),
                             host_kf=tracker.kalman_filter)
    if mode != "host":
        state.kf = build_kf(
            "xywh" if host == "boxmot.BotSort" else "xyah",
            cfg,
            mode,
            noise_config=getattr(tracker, "kalman_noise_config", None),
        )
        state.handler = build_handler(state.kf, cfg, stmp=stmp_model)
        if state.handler is not None and host == "boxmot.BotSort":  # reupdate snapshots follow the camera motion
            state.handler.state_warp = functools.partial(
                _warp_states, official=(host_options.get("cmc") or get_options(tracker).cmc) == "official")
    if host_options:
        apply_protocol(tracker, **host_options)
    attach_state(tracker, state)
    tracker.__class__ = social_class_for(type(tracker))
    if state.kf is not None:
        tracker.kalman_filter = state.kf
    return tracker


def unpatch(tracker: Any) -> Any:
    """Undo ``patch``: the tracker's class and the host's filter come back, ``tracker.socialtrack`` goes; returns
    the tracker. Host options stay (a tracker with ``cmc="official"`` or a ByteTrack ``camera_motion`` source keeps
    the generated class, which runs it). If the tracker has run frames it is ``reset()`` (its tracks carry 9-state
    VACKF means the host filter cannot continue). ``ValueError`` if the tracker is not patched.
    """
    state = detach_state(tracker)
    if get_options(tracker).cmc != "official" and tracker.__dict__.get(_CAMERA_ATTR) is None:
        tracker.__class__ = state.host_class
    if state.kf is not None:
        tracker.kalman_filter = state.host_kf
        if tracker.frame_count or tracker.active_tracks or tracker.lost_stracks:
            tracker.reset()
    return tracker


# ---------------------------------------------------------------------------------------------------------------
# registration
# ---------------------------------------------------------------------------------------------------------------
def _registered_class(base: type, cfg: SocialTrackConfig) -> type:
    return type(
        base.__name__,
        (base,),
        {
            "_socialtrack_default_config": cfg,
            "_socialtrack_registered": True,
            "__module__": base.__module__,
            "__qualname__": base.__qualname__,
            "__doc__": base.__doc__,
        },
    )


def register(
    config: SocialTrackConfig | Mapping[str, Any] | str | os.PathLike | None = None,
    *,
    vackf: bool | None = None,
    gmcs: bool | None = None,
    stmp: bool | None = None,
) -> tuple[type, type]:
    """Make ``boxmot.create_tracker`` (and everything that calls it in this process) build the patched classes.

    Replaces the module attributes ``boxmot.trackers.box.bytetrack.tracker.ByteTrack`` and
    ``boxmot.trackers.box.botsort.tracker.BotSort`` (boxmot's registry re-reads them on every call). The given
    config / toggles become the classes' defaults. Calling it again replaces the defaults. Returns the two
    registered classes. Undo with ``unregister()``. Process-local: see the module docstring for spawned workers.
    """
    cfg = resolve_config(config, vackf=vackf, gmcs=gmcs, stmp=stmp)
    bt = _registered_class(SocialByteTrack, cfg)
    bs = _registered_class(SocialBotSort, cfg)
    _bt_module.ByteTrack = bt
    _bs_module.BotSort = bs
    return bt, bs


def unregister() -> None:
    """Restore boxmot's own ``ByteTrack`` / ``BotSort`` module attributes. Trackers already built or patched keep
    their patch (it lives in their class and instance state, nothing process-wide)."""
    _bt_module.ByteTrack = HostByteTrack
    _bs_module.BotSort = HostBotSort


def register_from_env(environ: Mapping[str, str] | None = None) -> bool:
    """Start-up hook: ``register()`` iff ``SOCIALTRACK_BOXMOT`` is set to 1/true/yes; config from
    ``SOCIALTRACK_CONFIG`` (YAML path) if set. Returns whether it registered."""
    env = os.environ if environ is None else environ
    if str(env.get(_ENV_ENABLE, "")).strip().lower() not in ("1", "true", "yes", "on"):
        return False
    path = env.get(_ENV_CONFIG) or None
    if path is not None and not Path(path).is_file():
        raise ValueError(f"{_ENV_CONFIG}={path!r} is not a file")
    register(path)
    return True


# ---------------------------------------------------------------------------------------------------------------
# official-protocol trackers for the evaluation
# ---------------------------------------------------------------------------------------------------------------
def official_host_kwargs(host: str, sequence: str | None = None) -> dict[str, Any]:
    """boxmot keywords that reproduce the official MOT17 half-val settings, with the per-sequence overrides.

    ByteTrack (``tools/track.py`` and ``yolox/evaluators/mot_evaluator.py`` of ByteTrack): track_thresh
    0.6 (0.65 for MOT17-01/06, 0.7 for -12, 0.67 for -14), match_thresh 0.9, track_buffer 30 (14 for -05/06, 25 for
    -13/14), frame_rate 30, low threshold 0.1. BoT-SORT (``tools/track.py`` of BoT-SORT): track_high
    0.6 (same per-sequence overrides), low 0.1, new_track = high + 0.1, match 0.8, track_buffer as ByteTrack,
    proximity 0.5, appearance 0.25, score fusion on (not MOT20), no ReID, frame_rate 30. ``make_tracker`` also sets
    ByteTrack's ``det_thresh = track_thresh + 0.1`` (official ``BYTETracker.__init__``; boxmot uses track_thresh).
    """
    if host not in PROTOCOLS:
        raise ValueError(f"host must be 'bytetrack' or 'botsort'; got {host!r}")
    protocol = PROTOCOLS[host]
    seq = (sequence or "").upper()
    buffer = protocol.buffer_for(seq)
    # MOT17 *test* sequences run with a higher first-association threshold in both official evaluators
    high = protocol.track_high_thresh
    if any(s in seq for s in ("MOT17-01", "MOT17-06")):
        high = 0.65
    elif "MOT17-12" in seq:
        high = 0.7
    elif "MOT17-14" in seq:
        high = 0.67
    new_offset = protocol.new_track_thresh - protocol.track_high_thresh  # 0.1 in both protocols
    if host == "bytetrack":
        return dict(track_thresh=high, match_thresh=protocol.match_thresh, track_buffer=buffer,
                    min_conf=protocol.track_low_thresh, frame_rate=30)
    return dict(
        track_high_thresh=high,
        track_low_thresh=protocol.track_low_thresh,
        new_track_thresh=round(high + new_offset, 10),
        track_buffer=buffer,
        match_thresh=protocol.match_thresh,
        proximity_thresh=0.5,
        appearance_thresh=0.25,
        fuse_first_associate=True,
        use_embeddings=False,
        second_match_thresh=0.5,
        unconfirmed_match_thresh=0.7,
        frame_rate=30,
    )


def make_tracker(
    host: str = "bytetrack",
    vackf: bool | None = None,
    gmcs: bool | None = None,
    stmp: bool | None = None,
    config: SocialTrackConfig | Mapping[str, Any] | str | os.PathLike | None = None,
    *,
    sequence: str | None = None,
    gmc_file: str | os.PathLike | np.ndarray | None = None,
    protocol: str = "official",
    adaptive: bool | None = None,
    stmp_model: Any = None,
    cmc: str = "host",
    **host_kwargs: Any,
) -> Any:
    """Build a boxmot ``ByteTrack`` / ``BotSort`` for the evaluation, patched with the chosen modules.

    ``protocol="official"``: ``official_host_kwargs(host, sequence)`` as defaults (``host_kwargs`` win), plus
    ByteTrack's official ``det_thresh = track_thresh + 0.1``. ``protocol="boxmot"``: the class defaults.
    ``gmc_file`` (BotSort only): a BoT-SORT GMC file (or (F, 2, 3) array) installed as ``FileCMC``; without it,
    BotSort runs with ``use_cmc=False``. ``cmc``: the ``cmc`` host option (see :func:`patch`). The tracker is always patched (``tracker.socialtrack`` exists; with all
    modules off and ``adaptive=None`` nothing else changes).
    """
    if protocol not in ("official", "boxmot"):
        raise ValueError(f"protocol must be 'official' or 'boxmot'; got {protocol!r}")
    kwargs = dict(official_host_kwargs(host, sequence)) if protocol == "official" else {}
    kwargs.update(host_kwargs)
    if host == "bytetrack":
        if gmc_file is not None:
            raise ValueError("gmc_file is for BotSort only (ByteTrack has no camera-motion step)")
        tracker = HostByteTrack(**kwargs)
        if protocol == "official":
            apply_protocol(tracker, new_track_thresh=tracker.track_thresh + 0.1)
    elif host == "botsort":
        if gmc_file is not None or "use_cmc" not in kwargs:
            kwargs.setdefault("use_cmc", False)
        tracker = HostBotSort(**kwargs)
        if gmc_file is not None:
            install_file_cmc(tracker, gmc_file)
    else:
        raise ValueError(f"host must be 'bytetrack' or 'botsort'; got {host!r}")
    return patch(tracker, vackf=vackf, gmcs=gmcs, stmp=stmp, config=config, adaptive=adaptive, stmp_model=stmp_model,
                 cmc=cmc)
