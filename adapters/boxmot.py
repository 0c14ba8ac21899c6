"""SocialTrack plug-ins for boxmot 25.0.0 ``ByteTrack`` and ``BotSort`` (Python backend).

Use it in your tracker::

    from boxmot import ByteTrack
    from socialtrack_plugins.adapters.boxmot import patch
    tracker = patch(ByteTrack(track_thresh=0.6, match_thresh=0.9, track_buffer=30))   # VACKF + GMCS + STMP

or ``SocialByteTrack(...)`` / ``SocialBotSort(...)`` (same keywords as the host plus ``socialtrack=`` config), or
``register()`` so that ``boxmot.create_tracker(TrackerSpec("bytetrack"))`` builds the patched classes.

What ``patch`` changes, per instance (instance attributes only; the classes and other instances are untouched):

* **VACKF** (paper §3.C) replaces ``tracker.kalman_filter`` ("xyah" for ByteTrack, "xywh" for BotSort, the
  tracker's ``kalman_noise_config`` passed through), and again after every ``reset()`` (the host's ``reset``
  rebuilds its linear KF: boxmot ``bytetrack/tracker.py:246-253``, ``botsort/tracker.py:520-522``). Tracks take
  the filter in ``activate`` and ``BoxTrack.multi_predict`` groups by filter, so nothing else is replaced
  (host-anatomy §2.10.1). The 9th state (acceleration) sits at index 8, so every host index keeps its meaning.
* **GMCS / STMP** (paper §3.D-E, ``LowQualityHandler``) run at the seam after the host's first association.
  BotSort: an instance override of ``_second_association`` (``botsort/tracker.py:355``). ByteTrack has no method
  seam: the module global ``boxmot.trackers.box.bytetrack.tracker.run_association_stage`` is wrapped once per
  process (on the first patch); the wrapper passes every call straight through unless ``stage.cost.__self__`` is a
  tracker patched with a handler, and then acts on the stage names "bytetrack_high" (remember pool and result),
  "bytetrack_low" (``ordering="before_second"``: handler before the second association's cost is computed) and
  "bytetrack_unconfirmed" (``ordering="after_second"``: the second stage's matches and ``mark_lost`` are applied by
  then). Low-quality tracks = first-stage unmatched (Tracked and Lost); high = first-stage matches, already updated
  (also for "after_second", as the handler documents). After each frame ``handler.record`` gets every live track
  (``active_tracks + lost_stracks``) with ``observed = track.frame_id == tracker.frame_count`` (boxmot stamps
  ``frame_id`` only in activate / update / re_activate, ``common/track_state.py:125-172``).
* **Camera motion (BotSort)**: ``_apply_aabb_camera_motion_compensation`` is overridden so that 9-state means work
  and the handler's history is warped with the same matrix (``handler.apply_camera_motion``)
  (the host's ``STrack.multi_gmc`` raises for 9 states, ``common/geometry/obb.py:246-249``). The transform is
  boxmot's own AABB semantics (box corners warped, enclosing box taken; position and velocity blocks mapped by
  its Jacobian, ``common/geometry/obb.py:193-263``), computed batched with an analytic Jacobian; the acceleration
  is scaled by the warp's speed factor along the heading (1 for rotation + translation). Note: this is *not* the official BoT-SORT ``kron(I4, R)`` transform (which treats (w, h) as
  a vector); boxmot's host differs from the official code here and we follow the host so that a patched tracker
  with ``adaptive=False`` reproduces the unpatched one. ``patch(..., cmc="official")`` selects the official formula
  instead (``socialtrack_plugins.motion.camera_motion``), for comparisons against a baseline that runs it.

``FileCMC`` / ``install_file_cmc`` feed BoT-SORT's precomputed GMC files (``data/MOT17/gmc``) to patched and
unpatched BotSort alike; ``make_tracker`` builds the official-protocol trackers for the evaluation.

Refused with a clear error: the C++ backend (``TrackerSpec(..., backend="cpp")``: nothing to patch), OBB
trackers, GMCS / STMP with ``per_class=True`` or ``variable_dt=True`` (the handler's neighbours, speeds and
history assume one pass per frame and a one-frame step; VACKF alone works in both modes), patching a
tracker that has already run frames (call ``reset()`` first), any other class (``TypeError``), and a second
``patch`` with different settings (``ValueError``; the same settings are a no-op).

Spawned evaluation workers (``boxmot eval`` runs one spawned process per sequence, host-anatomy §2.9) do not see a
patch made in the parent. Three ways, in order of preference:

1. the injected-tracker path: ``replay_build(..., tracker=patch(ByteTrack(...)))`` (serial, in-process);
2. call ``register()`` at the *top level* of your script (spawn re-imports ``__main__``, so workers run it too);
3. for the ``boxmot`` CLI, an env-gated start-up hook: put ``import socialtrack_plugins.adapters.boxmot as m;
   m.register_from_env()`` in a ``sitecustomize.py`` on ``PYTHONPATH`` (or as one ``import ...`` line in a ``.pth``
   file in site-packages) and run with ``SOCIALTRACK_BOXMOT=1`` (and optionally ``SOCIALTRACK_CONFIG=cfg.yaml``).
   Environment variables and ``PYTHONPATH`` are inherited by spawned workers; without ``SOCIALTRACK_BOXMOT`` the
   hook does nothing.
"""
from __future__ import annotations

import os
import types
from pathlib import Path
from typing import Any, Mapping

import numpy as np

import boxmot.trackers.box.botsort.tracker as _bs_module
import boxmot.trackers.box.bytetrack.tracker as _bt_module
from boxmot.motion.cmc.base_cmc import BaseCMC
from boxmot.trackers.box.botsort.track import TrackState as _BSTrackState

from socialtrack_plugins.adapters._common import (
    SocialTrackState,
    attach_state,
    build_handler,
    build_kf,
    check_repatch,
    detach_state,
    get_state,
    kf_mode,
    observed_mask,
    resolve_config,
    settings_key,
)
from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.data.gmc import FileCMC as _FileCMC

__all__ = [
    "FileCMC",
    "SocialBotSort",
    "SocialByteTrack",
    "aabb_camera_motion",
    "install_file_cmc",
    "is_patched",
    "make_tracker",
    "official_host_kwargs",
    "patch",
    "register",
    "register_from_env",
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

# instance attributes a patch installs (removed again by unpatch)
_METHOD_NAMES = ("reset", "_track_detections", "_second_association", "_apply_aabb_camera_motion_compensation")
_SEAM_ATTR = "_socialtrack_seam"


# ---------------------------------------------------------------------------------------------------------------
# camera motion for 9-state (and 8-state) AABB means
# ---------------------------------------------------------------------------------------------------------------
_CORNER_SIGNS = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])  # (x1,y1) (x2,y1) (x2,y2) (x1,y2)


def _aabb_warp(m4: np.ndarray, warp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Warp boxes (cx, cy, w, h) by a 2x3 affine or 3x3 homography: enclosing box of the warped corners.

    Returns the warped boxes (N, 4) and the Jacobian d(warped)/d(box) (N, 4, 4), analytic (the map is the min/max
    of smooth corner maps, so its Jacobian is that of the extremal corners).
    """
    H = np.asarray(warp, dtype=np.float64)
    if H.shape == (2, 3):
        H = np.vstack([H, [0.0, 0.0, 1.0]])
    if H.shape != (3, 3) or not np.all(np.isfinite(H)):
        raise ValueError(f"camera-motion warp must be a finite 2x3 affine or 3x3 homography; got shape {H.shape}")
    n = len(m4)
    # corners (N, 4, 2) and their derivative w.r.t. (cx, cy, w, h): d x_k = (1, 0, sx_k, 0), d y_k = (0, 1, 0, sy_k)
    corners = m4[:, None, :2] + _CORNER_SIGNS[None] * m4[:, None, 2:4]
    dcorner = np.zeros((4, 2, 4))
    dcorner[:, 0, 0] = 1.0
    dcorner[:, 1, 1] = 1.0
    dcorner[:, 0, 2] = _CORNER_SIGNS[:, 0]
    dcorner[:, 1, 3] = _CORNER_SIGNS[:, 1]
    hom = corners @ H[:, :2].T + H[:, 2]  # (N, 4, 3)
    s = hom[..., 2]
    if np.any(np.abs(s) <= 1e-12):
        raise ValueError("camera-motion warp maps a track corner to infinity")
    p = hom[..., :2] / s[..., None]  # (N, 4, 2)
    # d p / d corner = (H[:2,:2] - p H[2,:2]) / s   -> (N, 4, 2, 2)
    dp_dc = (H[None, None, :2, :2] - p[..., :, None] * H[None, None, 2, :2][..., None, :]) / s[..., None, None]
    dp = dp_dc @ dcorner[None]  # (N, 4, 2, 4)
    rows = np.arange(n)
    ix_min, ix_max = p[..., 0].argmin(1), p[..., 0].argmax(1)
    iy_min, iy_max = p[..., 1].argmin(1), p[..., 1].argmax(1)
    x1, x2 = p[rows, ix_min, 0], p[rows, ix_max, 0]
    y1, y2 = p[rows, iy_min, 1], p[rows, iy_max, 1]
    dx1, dx2 = dp[rows, ix_min, 0], dp[rows, ix_max, 0]
    dy1, dy2 = dp[rows, iy_min, 1], dp[rows, iy_max, 1]
    out = np.stack([(x1 + x2) / 2, (y1 + y2) / 2, x2 - x1, y2 - y1], axis=1)
    jac = np.stack([(dx1 + dx2) / 2, (dy1 + dy2) / 2, dx2 - dx1, dy2 - dy1], axis=1)
    return out, jac


def aabb_camera_motion(means: np.ndarray, covs: np.ndarray, warp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """boxmot-BotSort camera-motion compensation for (N, 8) or (N, 9) xywh means, batched.

    Positions (cx, cy, w, h) go through the warped-corner enclosing box; the velocity block (4:8) is mapped by the
    same Jacobian J. A 9th state (VACKF acceleration: a speed change along the heading u) is multiplied by
    c = |J_xy u| (``sqrt|det J_xy|`` for a standing track), the factor by which the warp scales speeds along the
    mapped heading, as ``socialtrack_plugins.motion.camera_motion`` does (c = 1 for a pure rotation + translation).
    Covariance: T P T^T with T = blockdiag(J, J[, c]), symmetrised. An exact identity warp returns copies
    unchanged. For 8 states this is the host's own semantics (boxmot ``transform_aabb_kalman_state``), reproduced
    independently with an analytic Jacobian.
    """
    means = np.asarray(means, dtype=np.float64)
    covs = np.asarray(covs, dtype=np.float64)
    if means.ndim != 2 or means.shape[1] not in (8, 9) or covs.shape != means.shape + (means.shape[1],):
        raise ValueError(f"means must be (N, 8|9) with covs (N, d, d); got {means.shape} and {covs.shape}")
    warp = np.asarray(warp, dtype=np.float64)
    ident = np.eye(3)[: warp.shape[0]] if warp.ndim == 2 else None
    if len(means) == 0 or (ident is not None and warp.shape == ident.shape and np.array_equal(warp, ident)):
        return means.copy(), covs.copy()
    mapped, jac = _aabb_warp(means[:, :4], warp)
    d = means.shape[1]
    T = np.zeros((len(means), d, d))
    T[:, :4, :4] = jac
    T[:, 4:8, 4:8] = jac
    if d == 9:
        jxy = jac[:, :2, :2]
        v = means[:, 4:6]
        speed = np.hypot(v[:, 0], v[:, 1])
        u = v / np.where(speed > 0, speed, 1.0)[:, None]
        ju = np.einsum("nij,nj->ni", jxy, u)
        c = np.where(speed > 0, np.hypot(ju[:, 0], ju[:, 1]), np.sqrt(np.abs(np.linalg.det(jxy))))
        T[:, 8, 8] = c
    out_m = means.copy()
    out_m[:, :4] = mapped
    out_m[:, 4:8] = np.einsum("nij,nj->ni", jac, means[:, 4:8])
    if d == 9:
        out_m[:, 8] = T[:, 8, 8] * means[:, 8]
    out_c = T @ covs @ np.swapaxes(T, 1, 2)
    out_c = 0.5 * (out_c + np.swapaxes(out_c, 1, 2))
    return out_m, out_c


CMC_FORMULAS = ("host", "official")


def _apply_warp_to_tracks(tracks: list, warp: np.ndarray, formula: str = "host") -> None:
    live = [t for t in tracks if t.mean is not None and t.covariance is not None]
    if not live:
        return
    means, covs = np.stack([t.mean for t in live]), np.stack([t.covariance for t in live])
    if formula == "official":
        from socialtrack_plugins.motion import camera_motion

        warp = np.asarray(warp, dtype=np.float64)
        if warp.shape == (3, 3):
            if not np.allclose(warp[2], [0.0, 0.0, 1.0]):
                raise ValueError("cmc='official' (BoT-SORT's affine formula) cannot apply a projective homography")
            warp = warp[:2]
        if np.array_equal(warp, np.eye(2, 3)):
            return
        means, covs = camera_motion(means, covs, warp)
    else:
        means, covs = aabb_camera_motion(means, covs, warp)
    for t, m, c in zip(live, means, covs):
        t.mean, t.covariance = m, c


# ---------------------------------------------------------------------------------------------------------------
# file-based camera motion (BoT-SORT GMC files)
# ---------------------------------------------------------------------------------------------------------------
class FileCMC(_FileCMC, BaseCMC):
    """``socialtrack_plugins.data.gmc.FileCMC`` as a boxmot ``BaseCMC``: camera motion read from a BoT-SORT GMC
    file, one line per ``apply`` (line 0, the identity, on the first update), ``seek``/``reset`` as documented
    there. Works for patched and unpatched BotSort alike (see ``install_file_cmc``)."""


def install_file_cmc(tracker: Any, source: str | os.PathLike | np.ndarray | FileCMC, *, start: int = 0) -> FileCMC:
    """Give a (patched or unpatched) boxmot BotSort a ``FileCMC``; returns it.

    Also lifts the frame requirement that BotSort sets because of its image-based CMC
    (``botsort/tracker.py:133``), unless something else (centroid association) needs the frame, so ``update``
    can be called with detections only.
    """
    if not isinstance(tracker, HostBotSort):
        raise TypeError(f"install_file_cmc needs a boxmot BotSort; got {type(tracker).__name__}")
    cmc = source if isinstance(source, FileCMC) else FileCMC(source, start=start)
    tracker.cmc = cmc
    needs_frame = bool(type(tracker)._requires_frame) or (
        bool(getattr(tracker, "uses_frame_dimensions_for_association", False))
        and getattr(tracker, "asso_func_name", "") in {"centroid", "centroid_obb"}
    )
    tracker._requires_frame = needs_frame
    return cmc


# ---------------------------------------------------------------------------------------------------------------
# ByteTrack seam: a process-wide pass-through wrapper of run_association_stage
# ---------------------------------------------------------------------------------------------------------------
class _ByteTrackSeam:
    """Per-tracker bookkeeping between the three association stages of one ByteTrack frame."""

    __slots__ = ("tracker", "state", "first", "second")

    def __init__(self, tracker: Any, state: SocialTrackState) -> None:
        self.tracker = tracker
        self.state = state
        self.first = None  # (pool, result) of "bytetrack_high"
        self.second = None  # (tracks, result) of "bytetrack_low"

    def run(self, run_stage, stage, tracks, detections, kwargs):
        name = stage.name
        ordering = self.state.config.ordering
        if name == "bytetrack_high":
            result = run_stage(stage, tracks, detections, **kwargs)
            self.first, self.second = (list(tracks), result), None
            return result
        if name == "bytetrack_low" and self.first is not None:
            if ordering == "before_second":
                pool, res = self.first
                low = [pool[i] for i in res.unmatched_tracks]
                high = [pool[i] for i in res.matches[:, 0]] if len(res.matches) else []
                self.state.step(low, high, self.tracker.frame_count, id_attr="id")
            result = run_stage(stage, tracks, detections, **kwargs)
            self.second = (list(tracks), result)
            return result
        if name == "bytetrack_unconfirmed" and self.first is not None:
            if ordering == "after_second":
                pool, res = self.first
                r_tracks, res2 = self.second if self.second is not None else ([], None)
                matched2 = [r_tracks[i] for i in res2.matches[:, 0]] if res2 is not None and len(res2.matches) else []
                matched2_ids = {id(t) for t in matched2}
                low = [pool[i] for i in res.unmatched_tracks if id(pool[i]) not in matched2_ids]
                high = [pool[i] for i in res.matches[:, 0]] if len(res.matches) else []
                self.state.step(low, high, self.tracker.frame_count, id_attr="id")
            self.first = self.second = None
            return run_stage(stage, tracks, detections, **kwargs)
        return run_stage(stage, tracks, detections, **kwargs)


def _install_stage_wrapper() -> None:
    """Wrap ``bytetrack.tracker.run_association_stage`` once; unpatched trackers pass straight through."""
    current = _bt_module.run_association_stage
    if getattr(current, "__socialtrack_wrapped__", None) is not None:
        return

    def run_association_stage(stage, tracks, detections, **kwargs):
        owner = getattr(stage.cost, "__self__", None)
        seam = getattr(owner, "__dict__", {}).get(_SEAM_ATTR) if owner is not None else None
        if seam is None:
            return current(stage, tracks, detections, **kwargs)
        return seam.run(current, stage, tracks, detections, kwargs)

    run_association_stage.__socialtrack_wrapped__ = current
    run_association_stage.__doc__ = "socialtrack_plugins pass-through wrapper of boxmot's run_association_stage."
    _bt_module.run_association_stage = run_association_stage


def _remove_stage_wrapper() -> None:
    inner = getattr(_bt_module.run_association_stage, "__socialtrack_wrapped__", None)
    if inner is not None:
        _bt_module.run_association_stage = inner


# ---------------------------------------------------------------------------------------------------------------
# patch / unpatch
# ---------------------------------------------------------------------------------------------------------------
def _host_name(tracker: Any) -> str:
    mro_names = {c.__name__ for c in type(tracker).__mro__}
    if "NativeTrackerAdapter" in mro_names or type(tracker).__name__.startswith("Native"):
        raise ValueError(
            f"{type(tracker).__name__} is boxmot's C++ backend (TrackerSpec(..., backend='cpp')): it has no Python "
            "Kalman filter or tracks to patch; use backend='python' (the default)"
        )
    if isinstance(tracker, HostBotSort):
        return "boxmot.BotSort"
    if isinstance(tracker, HostByteTrack):
        return "boxmot.ByteTrack"
    raise TypeError(
        f"socialtrack_plugins.adapters.boxmot supports boxmot ByteTrack and BotSort; got "
        f"{type(tracker).__module__}.{type(tracker).__qualname__}"
    )


def is_patched(tracker: Any) -> bool:
    return get_state(tracker) is not None


def patch(
    tracker: Any,
    vackf: bool | None = None,
    gmcs: bool | None = None,
    stmp: bool | None = None,
    config: SocialTrackConfig | Mapping[str, Any] | str | os.PathLike | None = None,
    *,
    adaptive: bool | None = None,
    stmp_model: Any = None,
    cmc: str = "host",
) -> Any:
    """Patch a boxmot ``ByteTrack`` / ``BotSort`` instance in place and return it.

    ``vackf`` / ``gmcs`` / ``stmp``: ``None`` keeps the config's toggle (all True by default), a bool overrides it.
    ``config``: SocialTrackConfig, dict, YAML path or None. ``adaptive``: force VACKF with (True) or without
    (False) its acceleration law — ``adaptive=False`` with all modules off is the linear-equivalence check.
    ``stmp_model``: an ``STMP`` instance for the handler (default: ``STMP.pretrained(config.stmp_weights)`` on
    first need). ``cmc`` (BotSort): the camera-motion formula for the 9-state means — "host" (boxmot's
    warped-corner box, :func:`aabb_camera_motion`; a linear-VACKF tracker then reproduces unpatched boxmot) or
    "official" (BoT-SORT's ``kron(I4, R)``, ``socialtrack_plugins.motion.camera_motion``; use it when the baseline
    runs the official formula). All modules off and ``adaptive=None`` attaches ``tracker.socialtrack`` and changes
    nothing else (the host's own CMC then runs, whatever ``cmc`` says).
    """
    host = _host_name(tracker)
    if cmc not in CMC_FORMULAS:
        raise ValueError(f"cmc must be one of {CMC_FORMULAS}; got {cmc!r}")
    cfg = resolve_config(config, vackf=vackf, gmcs=gmcs, stmp=stmp)
    mode = kf_mode(cfg, adaptive)
    if check_repatch(tracker, settings_key(cfg, mode)):
        if tracker.socialtrack.saved.get("cmc", "host") != cmc:
            raise ValueError(
                f"{type(tracker).__name__} is already patched with cmc={tracker.socialtrack.saved.get('cmc')!r}; "
                "call unpatch(tracker) first"
            )
        return tracker
    if getattr(tracker, "is_obb", False):
        raise ValueError("socialtrack_plugins does not support OBB trackers (is_obb=True): VACKF is an AABB model")
    if (cfg.gmcs or cfg.stmp) and getattr(tracker, "variable_dt", False):
        raise ValueError(
            "GMCS / STMP are not supported with variable_dt=True (their speeds and histories are per frame); "
            "use the fixed frame step, or VACKF alone (gmcs=False, stmp=False)"
        )
    if (cfg.gmcs or cfg.stmp) and getattr(tracker, "per_class", False):
        raise ValueError(
            "GMCS / STMP need one tracker pass per frame and are not supported with per_class=True; "
            "use per_class=False, or VACKF alone (gmcs=False, stmp=False)"
        )
    if tracker.frame_count != 0 or tracker.active_tracks or tracker.lost_stracks:
        raise ValueError(
            f"patch the tracker before its first update (it has run {tracker.frame_count} frames); "
            "call tracker.reset() first"
        )

    state = SocialTrackState(config=cfg, mode=mode, host=host)
    state.saved["cmc"] = cmc
    if mode != "host":
        state.kf = build_kf(
            "xywh" if host == "boxmot.BotSort" else "xyah",
            cfg,
            mode,
            noise_config=getattr(tracker, "kalman_noise_config", None),
        )
        state.handler = build_handler(state.kf, cfg, stmp=stmp_model)
        state.saved["kalman_filter"] = tracker.kalman_filter
    attach_state(tracker, state)
    if mode == "host":
        return tracker

    tracker.kalman_filter = state.kf
    _install_methods(tracker, state, host)
    return tracker


def _install_methods(tracker: Any, state: SocialTrackState, host: str) -> None:
    # instance-level overrides someone installed before us are chained to and restored by unpatch
    state.saved["instance_attrs"] = {n: tracker.__dict__[n] for n in _METHOD_NAMES if n in tracker.__dict__}
    host_reset = tracker.reset
    host_track = tracker._track_detections

    def reset(self) -> None:
        host_reset()
        self.kalman_filter = state.kf
        state.reset()
        seam = self.__dict__.get(_SEAM_ATTR)
        if seam is not None:
            seam.first = seam.second = None

    tracker.reset = types.MethodType(reset, tracker)

    if state.handler is not None:

        def _track_detections(self, dets, img=None, embs=None, masks=None):
            out = host_track(dets, img, embs, masks)
            live = list(self.active_tracks) + list(self.lost_stracks)
            state.record(live, self.frame_count, observed_mask(live, self.frame_count), id_attr="id")
            return out

        tracker._track_detections = types.MethodType(_track_detections, tracker)

        if host == "boxmot.ByteTrack":
            _install_stage_wrapper()
            setattr(tracker, _SEAM_ATTR, _ByteTrackSeam(tracker, state))
        else:
            host_second = tracker._second_association

            def _second_association(
                self, dets_second, activated_stracks, lost_stracks, refind_stracks, u_track_first, strack_pool
            ):
                low = [strack_pool[i] for i in u_track_first]
                high = list(activated_stracks) + list(refind_stracks)  # = the first-stage matches, updated
                if state.config.ordering == "before_second":
                    state.step(low, high, self.frame_count, id_attr="id")
                    return host_second(
                        dets_second, activated_stracks, lost_stracks, refind_stracks, u_track_first, strack_pool
                    )
                r_tracked = [t for t in low if t.state == _BSTrackState.Tracked]
                out = host_second(
                    dets_second, activated_stracks, lost_stracks, refind_stracks, u_track_first, strack_pool
                )
                matches = out[0]
                matched = {id(r_tracked[i]) for i in np.asarray(matches).reshape(-1, 2)[:, 0]}
                still_low = [t for t in low if id(t) not in matched]
                state.step(still_low, high, self.frame_count, id_attr="id")
                return out

            tracker._second_association = types.MethodType(_second_association, tracker)

    if host == "boxmot.BotSort":

        def _apply_aabb_camera_motion_compensation(self, dets, img, strack_pool, unconfirmed):
            warp = self.cmc.apply(img, self.cmc_detection_boxes(dets))
            _apply_warp_to_tracks(list(strack_pool) + list(unconfirmed), warp, state.saved["cmc"])
            state.apply_camera_motion(warp)  # the handler's history follows the same warp (no-op without one)

        tracker._apply_aabb_camera_motion_compensation = types.MethodType(
            _apply_aabb_camera_motion_compensation, tracker
        )


def unpatch(tracker: Any) -> Any:
    """Undo ``patch``: restore the host's filter and methods, drop ``tracker.socialtrack``; returns the tracker.

    If the tracker has run frames it is ``reset()`` (its tracks carry 9-state VACKF means the host filter cannot
    continue). ``ValueError`` if the tracker is not patched.
    """
    state = detach_state(tracker)
    for name in _METHOD_NAMES:
        tracker.__dict__.pop(name, None)
    tracker.__dict__.update(state.saved.get("instance_attrs", {}))
    tracker.__dict__.pop(_SEAM_ATTR, None)
    if "kalman_filter" in state.saved:
        tracker.kalman_filter = state.saved["kalman_filter"]
        if tracker.frame_count or tracker.active_tracks or tracker.lost_stracks:
            tracker.reset()
    return tracker


# ---------------------------------------------------------------------------------------------------------------
# subclasses and registration
# ---------------------------------------------------------------------------------------------------------------
class _SocialMixin:
    """``__init__(..., socialtrack=None, vackf=None, gmcs=None, stmp=None, adaptive=None, **host_kwargs)``."""

    _socialtrack_default_config: SocialTrackConfig | None = None
    _socialtrack_registered = False

    def __init__(self, *args: Any, socialtrack: Any = None, vackf: bool | None = None, gmcs: bool | None = None,
                 stmp: bool | None = None, adaptive: bool | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        config = socialtrack if socialtrack is not None else type(self)._socialtrack_default_config
        patch(self, vackf=vackf, gmcs=gmcs, stmp=stmp, config=config, adaptive=adaptive)


class SocialByteTrack(_SocialMixin, HostByteTrack):
    """boxmot ``ByteTrack`` with the SocialTrack plug-ins (see the module docstring). Host keywords unchanged."""


class SocialBotSort(_SocialMixin, HostBotSort):
    """boxmot ``BotSort`` with the SocialTrack plug-ins (see the module docstring). Host keywords unchanged."""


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
    ``boxmot.trackers.box.botsort.tracker.BotSort`` (boxmot's registry re-reads them on every call,
    ``trackers/registry.py:157-160``). The given config / toggles become the classes' defaults. Calling it again
    replaces the defaults. Returns the two registered classes. Undo with ``unregister()``. Process-local: see the
    module docstring for spawned workers.
    """
    cfg = resolve_config(config, vackf=vackf, gmcs=gmcs, stmp=stmp)
    bt = _registered_class(SocialByteTrack, cfg)
    bs = _registered_class(SocialBotSort, cfg)
    _bt_module.ByteTrack = bt
    _bs_module.BotSort = bs
    return bt, bs


def unregister() -> None:
    """Restore boxmot's own ``ByteTrack`` / ``BotSort`` module attributes and its ``run_association_stage``."""
    _bt_module.ByteTrack = HostByteTrack
    _bs_module.BotSort = HostBotSort
    _remove_stage_wrapper()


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

    ByteTrack (``ByteTrack:tools/track.py:99-109``, ``yolox/evaluators/mot_evaluator.py:139-157``): track_thresh
    0.6 (0.65 for MOT17-01/06, 0.7 for -12, 0.67 for -14), match_thresh 0.9, track_buffer 30 (14 for -05/06, 25 for
    -13/14), frame_rate 30, low threshold 0.1. BoT-SORT (``BoT-SORT:tools/track.py:49-65, 320-363``): track_high
    0.6 (same per-sequence overrides), low 0.1, new_track = high + 0.1, match 0.8, track_buffer as ByteTrack,
    proximity 0.5, appearance 0.25, score fusion on (not MOT20), no ReID, frame_rate 30. ``make_tracker`` also sets
    ByteTrack's ``det_thresh = track_thresh + 0.1`` (official ``byte_tracker.py:154``; boxmot uses track_thresh).
    """
    from socialtrack_plugins.evaluation.protocols import PROTOCOLS  # one source of the official settings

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
    BotSort runs with ``use_cmc=False``. ``cmc``: see :func:`patch`. The tracker is always patched (``tracker.socialtrack`` exists; with all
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
            tracker.det_thresh = tracker.track_thresh + 0.1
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
