"""SocialTrack plug-ins for the ultralytics trackers (``ultralytics.trackers``, studied at 8.4.190).

Two subclasses, each overriding only the host's own seams (no host method body is copied — ultralytics is
AGPL-3.0; this module calls ``super()`` for everything the host already does):

=================================  ===========================================================================
host seam (``byte_tracker.py``)    what the subclass does
=================================  ===========================================================================
``get_kalmanfilter()``             returns the tracker's VACKF (paper §3.C, Eq. 1-6) — called by ``__init__``
                                   and ``reset()``, so the filter survives ``reset()``.
``multi_predict(tracks)``          batched ``VACKF.multi_predict`` on this tracker's pool. The host routes this
                                   through the class attribute ``STrack.shared_kalman`` / ``BOTrack.
                                   shared_kalman``, which every tracker in the process shares; it is never
                                   touched here, so unpatched trackers keep working beside patched ones.
``_pre_first_associate``           BOTSORT: the host's camera-motion step (``STrack.multi_gmc``)
                                   hard-codes an 8x8 transform; for 9-state means this applies
                                   ``socialtrack_plugins.motion.cmc.camera_motion(..., sizes="abs")``, the same
                                   map on the 8 host states (|R| for the extents, as the host) plus the
                                   acceleration's speed scaling; the GMCS / STMP history is warped with the
                                   same matrix (``SocialTrackState.apply_camera_motion``). A patched
                                   BYTETracker given ``camera_motion`` (a ``gmc``; the host's ``multi_gmc``
                                   assumes xywh): ``camera_motion(..., sizes="keep")`` on its xyah tracks
                                   (centre and centre velocity follow the warp), history warped alike.
``_post_first_association``       the paper's seam (Algorithm 1): tracks left unmatched by the first,
                                   high-score association get a GMCS (Eq. 7-9) or STMP (§3.E) pseudo-update
                                   before the second association.
                                   SocialTrack+ ``frame_shift``: ``_pre_first_associate`` (after predict
                                   and, on BOTSORT, the camera-motion step) moves the pool by the frame
                                   shift of ``results_high`` (``SocialTrackState.shift_pool``).
``get_dists`` (1st association)   ``mahalanobis_weight``: the host's cost minus the Mahalanobis bonus inside
                                   ``match_thresh`` (``SocialTrackState.mahalanobis_cost``).
``update`` / ``reset``             ``update`` refuses OBB input, drops detection rows with a non-finite value
                                   or no area (``SocialTrackState.screen_detections``; the output's ``idx``
                                   column still indexes the caller's rows) and, after the host's update,
                                   records every live track's state for STMP's history; ``reset`` clears that
                                   history.
=================================  ===========================================================================

Presets per host (``PRESET_TABLE``, docs/adapters.md): a tracker counts as compensating camera motion when its GMC
has a method (``args.gmc_method`` not "none" / None, or a ``camera_motion`` source), decided at patch /
construction time; there a shipped preset keeps the host's motion model. ``reupdate``: after the host's
``update``, the tracks updated this frame are re-updated with their detection (the row ``idx`` names); with the
host's GMC the snapshots do not follow the warp and are dropped, so it acts only without camera motion. The
association options ``WIRES`` leaves out (confidence term, height-modulated IoU, detection-box output) are refused
here.

State layout: the host's 8 states first (xyah + velocities for ``BYTETracker``, xywh + velocities for
``BOTSORT``), acceleration at index 8, so every host index (``mean[:4]``, ``mean[6]``, ``mean[7]``,
``cov[:4, :4]``) keeps its meaning and no ``STrack`` override is needed.

Use::

    from socialtrack_plugins.adapters.ultralytics import tracker_yaml
    model.track(source, tracker=tracker_yaml("bytetrack"))      # or "botsort"

or patch a tracker you built yourself: ``patch(BYTETracker(args))``. The shipped YAMLs carry the host keys plus a
``socialtrack:`` section with every ``SocialTrackConfig`` field.
"""
from __future__ import annotations

import functools
import logging
from pathlib import Path
from typing import Any

import numpy as np

from socialtrack_plugins.adapters._common import (
    HOST_ASSOCIATION,
    HOST_MOTION,
    check_host_option_names,
    HostOptions,
    SocialTrackState,
    SubclassPickleMixin,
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
    resolve_config,
    settings_key,
    state_xyxy,
    tlwh_to_measurement,
    xywh_to_xyxy,
)
from socialtrack_plugins.data.gmc import FileCMC
from socialtrack_plugins.motion.cmc import normalise_warp, warp_tracks

from ultralytics.trackers.basetrack import TrackState
from ultralytics.trackers.bot_sort import BOTSORT
from ultralytics.trackers.byte_tracker import BYTETracker

from socialtrack_plugins.config import SocialTrackConfig

#: the options of ``_common.ADAPTER_OPTIONS`` this adapter wires
WIRES = ("reupdate", "frame_shift", "mahalanobis_weight")
#: "plus" and "crossing" here: the host's association, velocity noise and lifecycle; VACKF, the lost-track decay
#: and the frame shift
_PRESETS_HERE = {**HOST_ASSOCIATION, "mahalanobis_weight": 0.0, "std_weight_velocity": 1 / 160, "reupdate": False}
#: what each shipped preset means on ultralytics' hosts: (host, compensates camera motion) -> preset -> the settings
#: that replace the preset's (docs/adapters.md)
PRESET_TABLE = {
    (f"ultralytics.{name}", cmc): dict.fromkeys(("plus", "crossing"), {**_PRESETS_HERE, **(HOST_MOTION if cmc else {})})
    for name in ("BYTETracker", "BOTSORT") for cmc in (False, True)
}

__all__ = [
    "PRESET_TABLE",
    "WIRES",
    "effective_config",
    "SocialBYTETracker",
    "SocialBOTSORT",
    "apply_protocol",
    "is_patched",
    "patch",
    "social_class_for",
    "unpatch",
    "register",
    "unregister",
    "tracker_yaml",
    "TRACKER_TYPES",
    "UnsupportedHostError",
]

LOGGER = logging.getLogger(__name__)
_CONFIG_DIR = Path(__file__).resolve().parent / "configs"
TRACKER_TYPES = {"socialbytetrack": "socialbytetrack.yaml", "socialbotsort": "socialbotsort.yaml"}
_YAML_ALIASES = {
    "bytetrack": "socialbytetrack",
    "socialbytetrack": "socialbytetrack",
    "botsort": "socialbotsort",
    "socialbotsort": "socialbotsort",
}


# ---------------------------------------------------------------------------------------------------------------
# the mixin holding every override
# ---------------------------------------------------------------------------------------------------------------
class _SocialMixin(SubclassPickleMixin):
    """Overrides shared by ``SocialBYTETracker`` and ``SocialBOTSORT`` (see the module table)."""

    _st_adapter = __name__
    _socialtrack_default_config: Any = None
    _socialtrack_registered = False
    _st_measurement = "xyah"  # state layout of the host filter
    _st_zero_on_lost = (7,)  # velocity entries the host zeroes for non-Tracked tracks before predicting
    _st_host_class: type = BYTETracker

    def __init__(
        self,
        args: Any,
        *,
        config: Any = None,
        vackf: bool | None = None,
        gmcs: bool | None = None,
        stmp: bool | None = None,
        adaptive: bool | None = None,
        stmp_model: Any = None,
    ) -> None:
        """``args`` as for the host (a namespace of the tracker YAML). ``config`` defaults to ``args.socialtrack``
        (the ``socialtrack:`` section of a shipped YAML), else ``SocialTrackConfig()``; the keywords override it.
        ``args.gmc_method`` (BOTSORT's key; for ``SocialBYTETracker`` too, where it is not "none"): ultralytics'
        ``GMC`` on the frames ``update`` gets, applied to the xyah tracks as a ``camera_motion`` source is.
        ``stmp_model``: an STMP predictor to use instead of ``STMP.pretrained(config.stmp_weights)``."""
        if config is None:
            config = getattr(args, "socialtrack", None)
        if config is None:
            config = type(self)._socialtrack_default_config
        host_cmc = _gmc_method_on(getattr(args, "gmc_method", None))  # BYTETracker too: below
        cfg = for_host(resolve_config(config, vackf=vackf, gmcs=gmcs, stmp=stmp), PRESET_TABLE,
                       f"ultralytics.{self._st_host_class.__name__}", host_cmc)
        refuse_unwired(cfg, "ultralytics", WIRES)
        state = _new_state(cfg, kf_mode(cfg, adaptive), self._st_measurement,
                           self._st_host_class, stmp_model)
        state.host_class = self._st_host_class
        attach_state(self, state)  # before the host __init__, which calls get_kalmanfilter()
        super().__init__(args)
        if host_cmc and self._st_host_class is BYTETracker:  # camera motion from the frames (SocialTrack+)
            from ultralytics.trackers.utils.gmc import GMC

            self.gmc = GMC(method=args.gmc_method)

    # -- host seams ------------------------------------------------------------------------------------------
    def get_kalmanfilter(self):
        state = get_state(self)
        if state is None or state.kf is None:
            return super().get_kalmanfilter()
        return state.kf

    def multi_predict(self, tracks: list) -> None:
        """Batched VACKF predict over this tracker's pool (Eq. 1-3); host behaviour when the host filter is kept."""
        state = get_state(self)
        if state is None or state.kf is None:
            return super().multi_predict(tracks)
        if not tracks:
            return None
        means = np.asarray([t.mean for t in tracks], dtype=np.float64)
        covs = np.asarray([t.covariance for t in tracks], dtype=np.float64)
        _check_state_shape(means, covs, type(self).__name__)
        lost = np.fromiter((t.state != TrackState.Tracked for t in tracks), dtype=bool, count=len(tracks))
        # host convention (STrack.multi_predict, BOTrack.multi_predict): size velocities of tracks that are not
        # Tracked are zeroed before predicting, so a lost box keeps its size
        means[np.ix_(lost, list(self._st_zero_on_lost))] = 0.0
        means, covs = state.kf.multi_predict_own(means, covs)
        for t, m, c in zip(tracks, means, covs):
            t.mean, t.covariance = m, c
        return None

    def _pre_first_associate(self, strack_pool, unconfirmed, img, results_high) -> None:
        gmc = getattr(self, "gmc", None)
        if gmc is not None and gmc.method is not None and img is not None and not isinstance(self, BOTSORT):
            # a BYTETracker given camera motion
            self._st_byte_camera_motion(gmc, strack_pool, unconfirmed, img, results_high)
        else:
            super()._pre_first_associate(strack_pool, unconfirmed, img, results_high)
        self._st_frame_shift(strack_pool, results_high)
        self._st_mark_first_cost()

    def _st_byte_camera_motion(self, gmc, strack_pool, unconfirmed, img, results_high) -> None:
        """``camera_motion`` on BYTETracker: the host's ``multi_gmc`` assumes the xywh layout, so the xyah pool and
        the unconfirmed tracks (8 or 9 states) take ``motion.cmc.camera_motion(..., sizes="keep")``: centre and
        centre velocity follow the warp, aspect and height stay; the handler's history follows too."""
        if isinstance(gmc, FileCMC):  # (its length is checked in update, before the host runs)
            warp = normalise_warp(gmc.apply(img, results_high.xyxy))
        else:
            try:
                warp = normalise_warp(gmc.apply(img, results_high.xyxy))
            except Exception as exc:  # as the host's own camera-motion step: fall back to the identity
                LOGGER.warning("GMC failed, using the identity warp: %s", exc)
                warp = np.eye(2, 3)
        for tracks in (strack_pool, unconfirmed):
            warp_tracks(tracks, warp, "kron", sizes="keep", skip_identity=True)
        state = get_state(self)
        if state is not None:
            state.apply_camera_motion(warp)

    def _st_mark_first_cost(self) -> None:
        """mahalanobis_weight: the next ``get_dists`` call is the first association's."""
        state = get_state(self)
        if state is not None and state.config.mahalanobis_weight > 0:
            state.seam.first_cost = True

    def get_dists(self, tracks, detections):
        """The host's cost; for the first association with ``mahalanobis_weight``, minus the Mahalanobis bonus
        inside ``match_thresh`` (social/mahalanobis.py)."""
        dists = super().get_dists(tracks, detections)
        state = get_state(self)
        if state is None or not state.seam.first_cost:
            return dists
        state.seam.first_cost = False
        if not len(tracks) or not len(detections):
            return dists
        boxes = tlwh_to_measurement([d.tlwh for d in detections], self._st_measurement)
        return state.mahalanobis_cost(tracks, dists, boxes, float(self.args.match_thresh))

    def _st_frame_shift(self, strack_pool, results_high) -> None:
        """frame_shift: move the predicted pool by the frame shift of the high detections (after predict and
        camera motion; the Tracked tracks vote)."""
        state = get_state(self)
        if state is None or not state.config.frame_shift or not strack_pool or not len(results_high):
            return
        state.shift_pool(strack_pool, state_xyxy(strack_pool, self._st_measurement),
                         [t.state == TrackState.Tracked for t in strack_pool],
                         np.asarray(results_high.xyxy, dtype=np.float64))

    def _post_first_association(self, strack_pool, detections, u_track, u_detection, activated, refind):
        u_track, u_detection = super()._post_first_association(
            strack_pool, detections, u_track, u_detection, activated, refind
        )
        state = get_state(self)
        if state is not None and state.handler is not None:
            low = [strack_pool[i] for i in u_track]
            high = list(activated) + list(refind)  # only first-stage matches so far, already KF-updated
            state.step(low, high, self.frame_id)
        return u_track, u_detection

    def update(self, results, img=None, feats=None, **kwargs):
        if hasattr(results, "xywhr"):
            raise ValueError(
                f"{type(self).__name__}: oriented boxes (OBB results with 'xywhr') are not supported by the "
                "SocialTrack plug-ins (VACKF, GMCS and STMP model axis-aligned boxes); use the host tracker"
            )
        gmc = getattr(self, "gmc", None)
        if isinstance(gmc, FileCMC) and img is not None and not isinstance(self, BOTSORT):
            gmc.check_next()  # a BYTETracker's camera motion: refused before the host runs
        state = get_state(self)
        keep = None if state is None or not len(results) else state.screen_detections(
            xywh_to_xyxy(results.xywh), np.column_stack([np.asarray(results.conf), np.asarray(results.cls)]))
        if keep is not None:  # bad rows dropped before the filter; output idx stays in the caller's row space
            results = results[keep]
            if feats is not None and len(feats):
                feats = feats[keep]
        out = super().update(results, img, feats, **kwargs)
        if state is not None:
            state.seam.clear()
            live = list(self.tracked_stracks) + list(self.lost_stracks)
            observed = observed_mask(live, self.frame_id)
            if state.config.reupdate and observed.any() and len(results):
                # the tracks updated this frame, re-updated with their detection (``idx``: its row in ``results``)
                seen = [t for t, o in zip(live, observed) if o]
                xywh = np.asarray(results.xywh, dtype=np.float64).reshape(-1, 4)[[int(t.idx) for t in seen]]
                tlwh = np.column_stack([xywh[:, :2] - xywh[:, 2:] / 2, xywh[:, 2:]])
                state.reupdate(seen, self.frame_id, tlwh_to_measurement(tlwh, self._st_measurement))
            state.record(live, self.frame_id, observed)
        if keep is not None and len(out):
            out = np.array(out, copy=True)
            out[:, -1] = np.flatnonzero(keep)[out[:, -1].astype(np.int64)]
        return out

    def reset(self) -> None:
        super().reset()  # host reset calls get_kalmanfilter() -> the same (stateless) VACKF
        gmc = getattr(self, "gmc", None)
        if gmc is not None and not isinstance(self, BOTSORT) and callable(getattr(gmc, "reset_params", None)):
            gmc.reset_params()  # a BYTETracker's camera motion (BOTSORT's host reset does this itself)
        state = get_state(self)
        if state is not None:
            state.reset()


class _SocialBotMixin(_SocialMixin):
    _st_measurement = "xywh"
    _st_zero_on_lost = (6, 7)
    _st_host_class = BOTSORT

    def _pre_first_associate(self, strack_pool, unconfirmed, img, results_high) -> None:
        state = get_state(self)
        if state is None or state.kf is None:  # 8-state tracks: the host's own camera-motion step
            super(_SocialMixin, self)._pre_first_associate(strack_pool, unconfirmed, img, results_high)
            self._st_frame_shift(strack_pool, results_high)
            self._st_mark_first_cost()
            return None
        gmc = getattr(self, "gmc", None)
        if gmc is None or gmc.method is None or img is None:  # same conditions as the host's _pre_first_associate
            self._st_frame_shift(strack_pool, results_high)
            self._st_mark_first_cost()
            return None
        try:
            warp = np.asarray(gmc.apply(img, results_high.xyxy), dtype=np.float64)
        except Exception as exc:  # the host falls back to the identity as well
            LOGGER.warning("GMC failed, using the identity warp: %s", exc)
            warp = np.eye(2, 3)
        state.apply_camera_motion(warp)  # GMCS / STMP history follows the same warp (no-op without a handler)
        for tracks in (strack_pool, unconfirmed):
            if not tracks:
                continue
            if any(np.shape(t.mean) != (9,) for t in tracks):
                raise ValueError(f"{type(self).__name__}: expected 9-state tracks (VACKF); tracks created before "
                                 "patch() cannot be continued - patch a fresh tracker or call reset()")
            # ultralytics' STrack.multi_gmc maps extents with |R|: sizes="abs"
            warp_tracks(tracks, warp, "kron", sizes="abs")
        self._st_frame_shift(strack_pool, results_high)
        self._st_mark_first_cost()
        return None


class SocialBYTETracker(_SocialMixin, BYTETracker):
    """ultralytics ``BYTETracker`` with VACKF + GMCS + STMP (xyah state, acceleration at index 8).

    ``SocialBYTETracker(args, *, config=None, vackf=None, gmcs=None, stmp=None, adaptive=None)``; ``args`` is the
    host's YAML namespace. ``tracker.socialtrack`` holds ``.config``, ``.handler``, ``.stats``.
    """

    _st_base = BYTETracker


class SocialBOTSORT(_SocialBotMixin, BOTSORT):
    """ultralytics ``BOTSORT`` with VACKF + GMCS + STMP (xywh state, acceleration at index 8) and 9-state camera
    motion. Same constructor as ``SocialBYTETracker``."""

    _st_base = BOTSORT


# ---------------------------------------------------------------------------------------------------------------
# patch / unpatch on existing instances
# ---------------------------------------------------------------------------------------------------------------
def _check_state_shape(means: np.ndarray, covs: np.ndarray, who: str) -> None:
    if means.ndim != 2 or means.shape[1] != 9 or covs.shape[1:] != (9, 9):
        raise ValueError(
            f"{who}: expected 9-state tracks (VACKF), got means {means.shape}; tracks created before patch() "
            "cannot be continued - patch a fresh tracker or call reset()"
        )


def _gmc_method_on(method: Any) -> bool:
    """Whether a BOTSORT with this ``gmc_method`` / ``gmc.method`` compensates camera motion (ultralytics' GMC
    turns "none" / "None" / None into no method)."""
    return method not in (None, "none", "None")


def _new_state(cfg, mode: str, measurement: str, host_class: type, stmp_model: Any = None) -> SocialTrackState:
    kf = None if mode == "host" else build_kf(measurement, cfg, mode)
    return SocialTrackState(
        config=cfg,
        mode=mode,
        host=f"ultralytics.{host_class.__name__}",
        kf=kf,
        handler=build_handler(kf, cfg, stmp=stmp_model),
    )


def _host_base(tracker: Any) -> type:
    """``BYTETracker`` or ``BOTSORT`` for a supported tracker, else ``UnsupportedHostError``."""
    cls = type(tracker)
    if not isinstance(tracker, BYTETracker):
        raise UnsupportedHostError(
            f"ultralytics adapter: {cls.__module__}.{cls.__qualname__} is not an ultralytics BYTETracker or BOTSORT"
        )
    allowed = {BYTETracker, BOTSORT, SocialBYTETracker, SocialBOTSORT}
    foreign = [
        c for c in cls.__mro__
        if c.__module__.startswith("ultralytics.") and c not in allowed and c is not object
    ]
    if foreign:
        # FASTTracker, OCSORT, DeepOCSORT subclass BYTETracker with their own flows; their seams differ
        raise UnsupportedHostError(
            f"ultralytics adapter: {cls.__qualname__} (via {foreign[0].__qualname__}) is not supported; "
            "supported hosts are BYTETracker and BOTSORT"
        )
    return BOTSORT if isinstance(tracker, BOTSORT) else BYTETracker


@functools.lru_cache(maxsize=None)
def social_class_for(cls: type) -> type:
    """The generated subclass a patched instance of ``cls`` becomes (``cls`` itself if it already is one)."""
    if issubclass(cls, _SocialMixin):
        return cls
    if cls is BYTETracker:
        return SocialBYTETracker
    if cls is BOTSORT:
        return SocialBOTSORT
    mixin = _SocialBotMixin if issubclass(cls, BOTSORT) else _SocialMixin
    return type(f"Social{cls.__name__}", (mixin, cls), {"__module__": __name__, "_st_base": cls,
                                                        "__doc__": cls.__doc__})


def is_patched(tracker: Any) -> bool:
    """Whether ``patch`` was applied to this tracker (and not undone)."""
    return get_state(tracker) is not None


def apply_protocol(tracker: Any, *, new_track_thresh: float | None = None, iou: str | None = None,
                   cmc: str | None = None, camera_motion: Any = None) -> Any:
    """Host-emulation options on an ultralytics tracker, patched or not; returns it.

    ``camera_motion``: a camera-motion object with ``apply(img, dets)`` / ``reset_params()`` and a set ``method``
    (e.g. ``socialtrack_plugins.data.gmc.FileCMC``, or ultralytics' ``GMC``), installed as ``tracker.gmc``; the
    tracker runs it when ``update`` gets an image. BOTSORT: its own camera-motion step. BYTETracker (patched
    trackers only: the host's ``multi_gmc`` assumes the xywh layout): the adapter's xyah warp
    (``_SocialMixin._st_byte_camera_motion``); a GMC file or (F, 2, 3) warp array is wrapped in a ``FileCMC``.
    ``new_track_thresh`` / ``iou`` / ``cmc``: ultralytics takes its new-track threshold
    from ``args.new_track_thresh`` already and has one camera-motion formula, so only the host values (``None``,
    "host") are accepted; ``iou="official"`` is refused (not emulated on this host).
    """
    _host_base(tracker)
    HostOptions(new_track_thresh, iou or "host", cmc or "host")  # validates the values
    if new_track_thresh is not None:
        raise ValueError("ultralytics trackers take new_track_thresh from their args (tracker YAML); "
                         "the new_track_thresh host option is boxmot's")
    if iou not in (None, "host"):
        raise ValueError("iou='official' (+1 pixel IoU) is only emulated on the boxmot host")
    if cmc not in (None, "host"):
        raise ValueError("cmc='official' is a boxmot BotSort option (ultralytics has one camera-motion formula)")
    if camera_motion is not None:
        if not isinstance(tracker, BOTSORT):
            if get_state(tracker) is None:
                raise ValueError("camera_motion on a BYTETracker is applied by the patched tracker only (the host's "
                                 "multi_gmc assumes the xywh layout): patch(tracker, config=..., camera_motion=...); "
                                 "with every module off that is the host's tracking with camera motion")
            if isinstance(camera_motion, (str, Path, np.ndarray, list, tuple)):
                camera_motion = FileCMC(np.asarray(camera_motion, dtype=np.float64)
                                        if isinstance(camera_motion, (list, tuple)) else camera_motion)
            if not callable(getattr(camera_motion, "apply", None)) or getattr(camera_motion, "method", None) is None:
                raise ValueError("camera_motion must be a GMC file, an (F, 2, 3) warp array or an object with "
                                 f"apply(img, dets) and a method; got {type(camera_motion).__name__}")
        tracker.gmc = camera_motion
    return tracker


def effective_config(tracker: Any, config: Any = None, *, vackf: bool | None = None, gmcs: bool | None = None,
                     stmp: bool | None = None, **host_options: Any) -> SocialTrackConfig:
    """The ``SocialTrackConfig`` that ``patch(tracker, config=config, ...)`` with these arguments runs on this
    tracker (``config`` None: the tracker YAML's ``socialtrack:`` section if it has one, else "plus"; a shipped
    preset resolved by ``PRESET_TABLE``; any other config as given)."""
    base = _host_base(tracker)
    if config is None and get_state(tracker) is None:
        config = getattr(getattr(tracker, "args", None), "socialtrack", None)
    host_cmc = host_options.get("camera_motion") is not None or (
        base is BOTSORT and _gmc_method_on(getattr(getattr(tracker, "gmc", None), "method", None)))
    return for_host(resolve_config(config, vackf=vackf, gmcs=gmcs, stmp=stmp), PRESET_TABLE,
                    f"ultralytics.{base.__name__}", host_cmc)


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
    """Patch one ultralytics ``BYTETracker`` / ``BOTSORT`` instance in place and return it.

    ``config``: ``SocialTrackConfig``, dict, YAML path or ``None`` (then ``tracker.args.socialtrack`` if the tracker
    YAML has that section, else "plus"). ``vackf`` / ``gmcs`` / ``stmp``: ``None`` keeps the config's toggle,
    ``True`` / ``False`` overrides it. ``adaptive``: ``False`` forces VACKF's linear mode (the host KF in 9-state
    layout; for equivalence checks), ``True`` forces VACKF even when ``vackf`` is off. ``stmp_model``: an STMP
    predictor (``predict(centres, sizes)``, ``history_length``) instead of ``STMP.pretrained(config.stmp_weights)``.
    ``host_options``: :func:`apply_protocol`'s keywords (``camera_motion``).

    The tracker must be fresh (before its first ``update`` or right after ``reset()``): tracks created by the host
    filter carry 8-state means. Only this instance changes (its class becomes the matching ``Social*`` subclass);
    ``STrack.shared_kalman`` and every other tracker are untouched. Patching twice with the same settings is a
    no-op; with different settings it raises ``ValueError`` (``unpatch`` first). OBB input is refused at
    ``update``.
    """
    base = _host_base(tracker)
    check_host_option_names(host_options)
    cfg = effective_config(tracker, config, vackf=vackf, gmcs=gmcs, stmp=stmp, **host_options)
    refuse_unwired(cfg, "ultralytics", WIRES)
    mode = kf_mode(cfg, adaptive)
    if check_repatch(tracker, settings_key(cfg, mode)):
        if host_options:
            apply_protocol(tracker, **host_options)
        return tracker
    if tracker.frame_id != 0 or tracker.tracked_stracks or tracker.lost_stracks:
        raise ValueError(
            f"{type(tracker).__name__} has already run {tracker.frame_id} frame(s); patch a fresh tracker or call "
            "tracker.reset() first (existing tracks hold the host's 8-state means)"
        )
    measurement = "xywh" if base is BOTSORT else "xyah"
    state = _new_state(cfg, mode, measurement, base, stmp_model)
    state.host_class = type(tracker)
    state.host_kf = getattr(tracker, "kalman_filter", None)
    attach_state(tracker, state)
    tracker.__class__ = social_class_for(type(tracker))
    tracker.kalman_filter = tracker.get_kalmanfilter()
    if host_options:  # (after the state: a BYTETracker takes camera_motion only when patched)
        apply_protocol(tracker, **host_options)
    return tracker


def unpatch(tracker: Any) -> Any:
    """Undo ``patch`` (or turn a ``Social*`` tracker into its host class) and ``reset()`` the tracker.

    The reset is needed because live tracks hold 9-state means that the host's filter cannot continue; the tracker
    then behaves exactly like a freshly built host tracker. ``ValueError`` if the tracker is not patched.
    """
    state = detach_state(tracker)
    tracker.__class__ = state.host_class
    tracker.reset()  # host reset: fresh host Kalman filter, empty pools, ids from 1
    return tracker


# ---------------------------------------------------------------------------------------------------------------
# TRACKER_MAP registration and shipped YAMLs
# ---------------------------------------------------------------------------------------------------------------
def _tracker_map() -> dict:
    from ultralytics.trackers.track import TRACKER_MAP

    return TRACKER_MAP


def register(config: Any = None, *, vackf: bool | None = None, gmcs: bool | None = None,
             stmp: bool | None = None) -> tuple[type, type]:
    """Add ``"socialbytetrack"`` and ``"socialbotsort"`` to ultralytics' ``TRACKER_MAP``; returns the two classes.

    ``model.track(..., tracker=yaml)`` looks ``tracker_type`` up in that dict at call time, so a YAML with
    ``tracker_type: socialbytetrack`` then builds a ``SocialBYTETracker``. ``config`` / toggles (as for ``patch``)
    become the classes' defaults for YAMLs without a ``socialtrack:`` section; with none given the stock
    ``SocialBYTETracker`` / ``SocialBOTSORT`` are registered (idempotent). The stock ``"bytetrack"`` /
    ``"botsort"`` entries are not touched. Note that the host wires its ``model: auto`` ReID feature hook only for
    the names ``botsort`` / ``tracktrack`` / ``deepocsort``, so ``with_reid: True`` with ``model: auto`` is not
    wired for ``socialbotsort``.
    """
    tmap = _tracker_map()
    classes = [SocialBYTETracker, SocialBOTSORT]
    if config is not None or vackf is not None or gmcs is not None or stmp is not None:
        cfg = resolve_config(config, vackf=vackf, gmcs=gmcs, stmp=stmp)
        classes = [type(c.__name__, (c,), {"_socialtrack_default_config": cfg, "_socialtrack_registered": True,
                                           "__module__": __name__, "__doc__": c.__doc__}) for c in classes]
    for name, cls in zip(("socialbytetrack", "socialbotsort"), classes):
        current = tmap.get(name)
        if current is not None and current is not cls and not getattr(current, "_socialtrack_registered", False):
            raise ValueError(f"TRACKER_MAP[{name!r}] is already taken by {current!r}; call unregister() first")
        tmap[name] = cls
    return classes[0], classes[1]


def unregister() -> None:
    """Remove the two entries ``register()`` added (entries owned by someone else are left alone). Trackers
    already built or patched are not changed."""
    tmap = _tracker_map()
    for name, cls in (("socialbytetrack", SocialBYTETracker), ("socialbotsort", SocialBOTSORT)):
        current = tmap.get(name)
        if current is cls or getattr(current, "_socialtrack_registered", False):
            del tmap[name]


def tracker_yaml(name: str = "bytetrack") -> str:
    """Path of a shipped tracker YAML: ``"bytetrack"`` / ``"socialbytetrack"`` -> ``socialbytetrack.yaml``,
    ``"botsort"`` / ``"socialbotsort"`` -> ``socialbotsort.yaml``. Calls ``register()`` (the YAMLs name the
    registered tracker types), so ``model.track(source, tracker=tracker_yaml("bytetrack"))`` works directly."""
    key = _YAML_ALIASES.get(str(name).lower().removesuffix(".yaml"))
    if key is None:
        raise ValueError(f"unknown tracker {name!r}; choose one of {sorted(_YAML_ALIASES)}")
    path = _CONFIG_DIR / TRACKER_TYPES[key]
    if not path.is_file():
        raise FileNotFoundError(f"shipped tracker YAML missing: {path} (broken installation?)")
    register()
    return str(path)
