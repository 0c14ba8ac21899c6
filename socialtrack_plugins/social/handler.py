"""LowQualityHandler: GMCS -> STMP fallback -> position-only pseudo-update (paper §3.D-3.E, Algorithm 1).

The only place that orders the two social modules. It works on arrays plus a tiny ``TrackView`` protocol
(``track_id``, settable ``mean`` (9,) and ``covariance`` (9, 9)) and imports no host.

Per frame, the adapter calls

1. ``step(low, high, frame_id)`` right after the host's first (high-score) association (Algorithm 1):
   ``low`` = every track of the first-association pool left unmatched (Tracked and Lost alike), already
   predicted for this frame; ``high`` = the tracks matched there, already updated with their detection.
   The pseudo-updated states then enter the host's second (low-score) association, so GMCS/STMP can help it.

   For each low track, in this order: **GMCS** (Eq. 7-9) if it has a neighbour among ``high``; else **STMP** if its
   history holds ``stmp.history_length`` (8) consecutive observed frames, possibly followed by gap-free
   predicted / pseudo-updated frames ("lost tracks roll the predictor forward"), the window being the last 8
   recorded centres; else **nothing**. Then one batched ``kf.update_position`` with the compensated /
   predicted centres as a pseudo-measurement of the box centre, R = ``gmcs_noise_scale**2`` (or
   ``stmp_noise_scale**2``) times the host's position R (VACKF docs): the mean moves by the Kalman gain, the
   velocity only through it, and the track keeps its predicted covariance (a pseudo-measurement is partly the
   track's own prediction, so a covariance update would count that twice; docs/config.md). One GMCS call, at most one STMP call and
   one ``update_position`` call per frame, whatever the number of tracks.

2. ``record(tracks, frame_id, observed)`` once per frame after the host finished its update, with every live
   track (Tracked and Lost); ``observed[i]``: track i was updated with a real detection this frame.

Quantities taken from the 9-state mean ``[x, y, a|w, h, vx, vy, va|vw, vh, acc]``: the centre ``mean[0:2]``,
the centre velocity ``mean[4:6]`` (pixels / frame; the host steps one frame at a time), the size
``w = a * h`` (xyah) or ``mean[2]`` (xywh) and ``h = mean[3]``.

Eq. 9's own-motion term of a low track: ``T̄_p + T̄_v`` := its predicted centre ``T_p`` and ``T̄_v`` := ``T_v``
(identical to the recorded previous-frame centre and velocity for the host's linear filter without camera motion,
and immune to camera-motion compensation and to VACKF's acceleration term).

A choice beyond the paper (a ``SocialTrackConfig`` field; default in brackets, the paper's reading):

* ``lowq_max_missed`` [0] (frames; 0 = no limit): Algorithm 1 compensates every track unmatched in the first
  association, Lost ones included, every frame. A positive value restricts GMCS / STMP to tracks whose
  frames since the last real detection (counting the current one) are at most this many.

On the MOT17 train-half and UAVDT train-split occlusion replays (``benchmarks/gmcs_occlusion.py``, oracle
association) GMCS itself barely changed how often a track is re-found after an occlusion (within about a
point either way); see ``benchmarks/results/gmcs_occlusion*.md``.

SocialTrack+ options (``SocialTrackConfig`` fields, all off by default, so the paper's reading is unchanged;
docs/plus.md), in the order ``step`` applies them, all before GMCS / STMP:

* ``lost_velocity_decay``: the
  centre velocity of a low track missing its second or later frame in a row is multiplied by it.
* ``reupdate`` (``reupdate(tracks, frame_id, measurements)``, called by the adapter for the tracks updated with a
  real detection this frame, before ``record``): OC-SORT's observation-centric re-update from the state stored at
  the track's last real detection (the stored states follow the host's camera motion through ``state_warp``).

Decay-only configurations (GMCS and STMP off, as in ``preset("plus")``) read nothing of the
history but each track's last observed frame: ``record`` then keeps only that (a dict id -> frame), and with
``reupdate`` the observed tracks' snapshots, and ``step`` applies the decay track by track without gathering the
low and high tracks' states. The result (means, stats) is the same as the full path's; ``history`` stays empty.

Camera motion: hosts that warp their tracks each frame (BoT-SORT's global motion compensation) must also call
``apply_camera_motion(warp)`` before ``step``, so the history (GMCS's previous-frame states, STMP's windows) is in
the current frame's coordinates.

Previous-frame states missing from the history (first frame of a track, or the frame after a gap) get the
substitutes listed in ``gmcs.GMCS``'s docstring.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from operator import attrgetter
from typing import Any, Protocol, Sequence, runtime_checkable

import numpy as np

import socialtrack_plugins.kernels as _kernels
from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.social.gmcs import compensate
from socialtrack_plugins.social.history import TrackHistory

__all__ = ["LowQualityHandler", "TrackView", "HandlerStepResult", "box_geometry"]


@runtime_checkable
class TrackView(Protocol):
    """What the handler needs of a track (adapters pass host tracks or thin views)."""

    track_id: int
    mean: np.ndarray  # (9,), settable
    covariance: np.ndarray  # (9, 9), settable


@dataclass(frozen=True)
class HandlerStepResult:
    """What one ``step`` did. Id arrays are int64, in the order of the ``low`` argument."""

    frame_id: int
    gmcs_ids: np.ndarray
    stmp_ids: np.ndarray
    none_ids: np.ndarray
    gmcs_centres: np.ndarray = field(repr=False)
    """(len(gmcs_ids), 2) GMCS pseudo-measurements T^c (pixels)."""
    stmp_centres: np.ndarray = field(repr=False)
    """(len(stmp_ids), 2) STMP pseudo-measurements (pixels)."""

    @property
    def counts(self) -> dict[str, int]:
        return {"gmcs": int(self.gmcs_ids.size), "stmp": int(self.stmp_ids.size), "none": int(self.none_ids.size)}

    @property
    def n_gmcs(self) -> int:
        return int(self.gmcs_ids.size)

    @property
    def n_stmp(self) -> int:
        return int(self.stmp_ids.size)

    @property
    def n_none(self) -> int:
        return int(self.none_ids.size)


def box_geometry(means: np.ndarray, measurement: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, 9) means -> centres (N, 2), sizes [w, h] (N, 2), centre velocities (N, 2) in pixels(/frame)."""
    means = np.asarray(means, float)
    if means.ndim != 2 or means.shape[1] < 8:
        raise ValueError(f"means must be (N, 9); got {means.shape}")
    h = means[:, 3]
    if measurement == "xyah":
        w = means[:, 2] * h
    elif measurement == "xywh":
        w = means[:, 2]
    else:
        raise ValueError(f"measurement must be 'xyah' or 'xywh'; got {measurement!r}")
    return means[:, 0:2].copy(), np.stack([w, h], axis=1), means[:, 4:6].copy()


_EMPTY2 = np.zeros((0, 2))
_EMPTY2.flags.writeable = False


def _screened_predict(pred: Any) -> Any:
    """``pred.predict``, or for the shipped ``STMP`` (its ``predict`` not overridden) its ``_predict_screened``,
    the same computation without re-checking the input: the handler sends complete history windows (finite, the
    history refuses non-finite entries) and sizes it screened against ``min_size`` and ``_gather`` found finite.
    (``social.stmp`` is imported only when STMP runs.)"""
    from socialtrack_plugins.social import stmp

    shipped = getattr(getattr(stmp, "STMP", None), "predict", None)
    return pred._predict_screened if shipped is not None and type(pred).predict is shipped else pred.predict


def _stmp_predict(pred: Any, windows: np.ndarray, sizes: np.ndarray, rows: np.ndarray,
                  use_stmp: np.ndarray) -> np.ndarray:
    """STMP's next centres for the low tracks ``rows`` from their ``windows`` (R, L, 2) and ``sizes`` (R, 2):
    marks the rows with a finite prediction in ``use_stmp`` (in place) and returns those predictions (K, 2)."""
    out = np.asarray(_screened_predict(pred)(windows, sizes), float)
    if out.shape != (rows.size, 2):
        raise ValueError(f"STMP predict returned shape {out.shape}; expected ({rows.size}, 2)")
    finite = np.isfinite(out).all(axis=1)
    use_stmp[rows[finite]] = True
    return out[finite]


def _frame(frame_id: Any) -> int:
    if isinstance(frame_id, (bool, np.bool_)) or not isinstance(frame_id, (int, np.integer)):
        raise ValueError(f"frame_id must be an int; got {frame_id!r}")
    return int(frame_id)


def _geometry(means: np.ndarray, measurement: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`box_geometry` of the handler's own (N, 9) float means, unchecked: centres and velocities are views."""
    h = means[:, 3]
    w = means[:, 2] * h if measurement == "xyah" else means[:, 2]
    return means[:, 0:2], np.stack([w, h], axis=1), means[:, 4:6]


def _gather(tracks: Sequence[Any], what: str, covariances: bool = True, id_attr: str = "track_id",
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Ids (N,), means (N, 9) and (with ``covariances``) covariances (N, 9, 9) of tracks, checked once: the id
    is the attribute ``id_attr``, the means must be finite."""
    n = len(tracks)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros((0, 9)), (np.zeros((0, 9, 9)) if covariances else None)
    try:
        ids = np.fromiter(map(attrgetter(id_attr), tracks), np.int64, n)
        means = np.array([t.mean for t in tracks], dtype=np.float64)
        covs = np.array([t.covariance for t in tracks], dtype=np.float64) if covariances else None
    except (AttributeError, ValueError, TypeError) as exc:
        raise ValueError(
            f"{what} tracks must have int {id_attr}, mean (9,) and covariance (9, 9) of one shape: {exc}"
        ) from exc
    if means.shape != (n, 9) or (covs is not None and covs.shape != (n, 9, 9)):
        got = means.shape[1:], None if covs is None else covs.shape[1:]
        raise ValueError(f"{what} tracks must have mean (9,) and covariance (9, 9); got {got[0]} and {got[1]}")
    if not math.isfinite(means.sum()) and not np.isfinite(means).all():  # (the sum can overflow: then look)
        bad = ids[~np.isfinite(means).all(axis=1)]
        raise ValueError(f"{what} tracks must have finite means; got NaN or inf for ids {bad.tolist()}")
    if n > 1 and len(set(ids.tolist())) != n:
        raise ValueError(f"{what} track ids must be unique; got {ids.tolist()}")
    return ids, means, covs


class LowQualityHandler:
    """GMCS / STMP treatment of low-quality tracks (see the module docstring).

    Parameters
    ----------
    kf:
        The tracker's ``VACKF`` (needs ``.measurement`` and ``.update_position``).
    config:
        ``SocialTrackConfig``: ``gmcs``, ``stmp`` toggles; ``gmcs_similarity_threshold``, ``gmcs_min_speed``,
        ``gmcs_min_distance``, ``gmcs_noise_scale``; ``stmp_weights``, ``stmp_noise_scale``;
        ``lowq_max_missed`` (the adapter calls ``step`` at the seam after the first association).
    stmp:
        A predictor with ``.predict(centres (B, L, 2), sizes (B, 2)) -> (B, 2)`` and ``.history_length`` L, or
        None: ``STMP.pretrained(config.stmp_weights)`` is loaded here, when the handler is built (at patch
        time), if ``config.stmp`` is True (never when it is False), so that bad weights fail before the first frame.
        A predictor's optional ``min_size`` (pixels): tracks with a smaller width or height are not sent to it.
    history_capacity:
        Frames kept per track (>= ``history_length`` + 1).
    """

    def __init__(self, kf: Any, config: SocialTrackConfig | None = None, stmp: Any = None, *, history_capacity: int = 16):
        config = SocialTrackConfig() if config is None else config
        if not isinstance(config, SocialTrackConfig):
            raise ValueError(f"config must be a SocialTrackConfig; got {type(config).__name__}")
        measurement = getattr(kf, "measurement", None)
        if measurement not in ("xyah", "xywh"):
            raise ValueError(f"kf must be a VACKF with measurement 'xyah' or 'xywh'; got {kf!r}")
        if not callable(getattr(kf, "update_position", None)):
            raise ValueError("kf must provide update_position(means, covs, centres, noise_scale) (a VACKF)")
        if stmp is not None:
            self._check_predictor(stmp)
        self.kf = kf
        #: the pseudo-update: VACKF's ``update_position_own`` (the low tracks' states are its own, gathered and
        #: checked finite here), else the kf's ``update_position``
        self._update_position = getattr(kf, "update_position_own", kf.update_position)
        self.config = config
        self.measurement = measurement
        self._stmp = stmp
        self.history = TrackHistory(capacity=history_capacity)
        #: decay-only configuration: the history is each track's last observed frame (module docstring)
        self._decay_only = not (config.gmcs or config.stmp)
        #: the configurations whose GMCS / STMP selection ``kernels.handler_select`` computes in one call
        self._compiled_select = (
            _kernels.ENABLED and (config.gmcs or config.stmp)
            and config.lost_velocity_decay == 1.0 and config.lowq_max_missed <= 0
        )
        self._last_observed: dict[int, int] = {}
        self.stats: dict[str, int] = {"gmcs": 0, "stmp": 0, "none": 0, "frames": 0, "steps": 0, "reupdate": 0, "decayed": 0}
        if self._stmp is None and config.stmp:
            _ = self.stmp  # load (and verify) the weights now, not mid-sequence
        self._snapshots: dict[int, tuple[int, np.ndarray, np.ndarray]] = {}
        """``config.reupdate``: track id -> (frame, mean, covariance) right after its last real detection update."""
        self.state_warp: Any = None
        """Set by the adapter of a camera-motion host: ``(means (N, 9), covs (N, 9, 9), warp (2, 3)) -> (means,
        covs)``, the host's camera-motion map of full states, applied to the ``reupdate`` snapshots in
        ``apply_camera_motion`` (without it a non-identity warp drops the snapshots)."""

    # ---- STMP ----------------------------------------------------------------------------------
    @staticmethod
    def _check_predictor(pred: Any) -> None:
        length = getattr(pred, "history_length", None)
        if not callable(getattr(pred, "predict", None)) or not isinstance(length, (int, np.integer)) or length < 1:
            raise ValueError(
                "stmp must have predict(centres (B, L, 2), sizes (B, 2)) -> (B, 2) and an int history_length L; "
                f"got {pred!r}"
            )

    @property
    def stmp(self) -> Any:
        """The STMP predictor (``config.stmp`` and none given: the one loaded when the handler was built)."""
        if self._stmp is None and self.config.stmp:
            from socialtrack_plugins.social.stmp import STMP

            pred = STMP.pretrained(self.config.stmp_weights)
            self._check_predictor(pred)
            self._stmp = pred
        return self._stmp

    # ---- lifecycle -----------------------------------------------------------------------------
    def apply_camera_motion(self, warp) -> None:
        """Map the stored history into this frame's coordinates with the host's camera-motion warp.

        Hosts with global camera-motion compensation (BoT-SORT) call this once per frame with the (2, 3) affine
        they apply to the track states, before ``step``; see ``TrackHistory.apply_camera_motion``.
        """
        self.history.apply_camera_motion(warp)
        if not self._snapshots:
            return
        if self.state_warp is None:
            self._snapshots.clear()
            return
        keys = list(self._snapshots)
        means, covs = self.state_warp(np.stack([self._snapshots[k][1] for k in keys]),
                                      np.stack([self._snapshots[k][2] for k in keys]), warp)
        for k, m, c in zip(keys, np.asarray(means, float), np.asarray(covs, float)):
            self._snapshots[k] = (self._snapshots[k][0], m, c)

    def reset(self) -> None:
        """Forget all history (call from the host tracker's ``reset()``); ``stats`` are kept."""
        self.history.reset()
        self._snapshots.clear()
        self._last_observed.clear()

    def record(self, tracks: Sequence[TrackView], frame_id: int, observed, *, id_attr: str = "track_id") -> None:
        """Append this frame's centre, size and velocity of every live track to its history.

        ``observed[i]``: track i was updated with a real detection this frame (False: predicted or
        pseudo-updated). Call once per frame after the host's update. ``id_attr``: the tracks' id attribute
        (adapters pass host tracks directly, e.g. boxmot's ``id``).
        """
        if self._decay_only:
            self._record_last_observed(tracks, _frame(frame_id), observed, id_attr)
            if self.config.reupdate:
                self._record_snapshots(tracks, int(frame_id), observed, id_attr)
            return
        ids, means, covs = _gather(tracks, "record", covariances=self.config.reupdate, id_attr=id_attr)
        observed = np.asarray(observed, dtype=bool).reshape(-1)
        if observed.shape != (ids.size,):
            raise ValueError(f"observed must have one flag per track ({ids.size}); got shape {observed.shape}")
        frame = _frame(frame_id)
        if not self.history._record_held(ids, frame, means, self.measurement == "xyah", observed):
            # the history's entry layout [cx, cy, w, h, vx, vy] is mean[0:6] with a -> w = a * h for xyah
            values = means[:, 0:6].copy()
            if self.measurement == "xyah":
                values[:, 2] *= values[:, 3]
                if not np.isfinite(values[:, 2]).all():  # (a * h can overflow)
                    raise ValueError(f"record: box widths a * h must be finite; got {values[:, 2].tolist()}")
            self.history._record_rows(ids, frame, values, observed)
        self.stats["frames"] += 1
        if self.config.reupdate:
            live = set(ids.tolist())
            for k in [k for k in self._snapshots if k not in live]:
                del self._snapshots[k]
            for i in np.flatnonzero(observed).tolist():
                self._snapshots[int(ids[i])] = (int(frame_id), means[i].copy(), covs[i].copy())

    def _record_last_observed(self, tracks: Sequence[Any], frame: int, observed: Any, id_attr: str) -> None:
        """``record`` of a decay-only handler: the frame of each observed track; ids of tracks no longer live are
        dropped once the table holds more than twice as many as there are live tracks (plus 64)."""
        flags = np.asarray(observed, dtype=bool).reshape(-1)
        if flags.shape != (len(tracks),):
            raise ValueError(f"observed must have one flag per track ({len(tracks)}); got shape {flags.shape}")
        last = self._last_observed
        try:
            for t, seen in zip(tracks, flags.tolist()):
                if seen:
                    last[int(getattr(t, id_attr))] = frame
            if len(last) > 2 * len(tracks) + 64:
                live = {int(getattr(t, id_attr)) for t in tracks}
                for k in [k for k in last if k not in live]:
                    del last[k]
        except (AttributeError, ValueError, TypeError) as exc:
            raise ValueError(f"record tracks must have an int {id_attr}: {exc}") from exc
        self.stats["frames"] += 1

    def _record_snapshots(self, tracks: Sequence[Any], frame_id: int, observed: Any, id_attr: str) -> None:
        """``record`` of a decay-only handler with ``config.reupdate``: the full path's snapshots (frame, mean,
        covariance) of the observed tracks, read track by track; ids no longer live are dropped."""
        flags = np.asarray(observed, dtype=bool).reshape(-1)  # (checked by _record_last_observed)
        ids = [int(getattr(t, id_attr)) for t in tracks]
        live = set(ids)
        snaps = self._snapshots
        for k in [k for k in snaps if k not in live]:
            del snaps[k]
        for t, k, seen in zip(tracks, ids, flags.tolist()):
            if seen:
                mean = np.array(t.mean, dtype=np.float64)
                cov = np.array(t.covariance, dtype=np.float64)
                if mean.shape != (9,) or cov.shape != (9, 9):
                    raise ValueError(f"record: track {k} must carry a (9,) mean and a (9, 9) covariance; got "
                                     f"{mean.shape} and {cov.shape}")
                snaps[k] = (frame_id, mean, cov)

    def _step_decay_only(self, low: Sequence[Any], frame_id: int, id_attr: str) -> "HandlerStepResult":
        """``step`` of a decay-only handler: the full path's decay (and stats) on the tracks one by one."""
        cfg = self.config
        n = len(low)
        self.stats["steps"] += 1
        try:
            ids = np.fromiter((int(getattr(t, id_attr)) for t in low), dtype=np.int64, count=n)
        except (AttributeError, ValueError, TypeError) as exc:
            raise ValueError(f"low tracks must have an int {id_attr}: {exc}") from exc
        if n and cfg.lost_velocity_decay != 1.0:
            last, decay, done = self._last_observed, cfg.lost_velocity_decay, 0
            for t, k in zip(low, ids.tolist()):
                seen = last.get(k)
                if seen is not None and frame_id - seen < 2:
                    continue
                mean = np.array(t.mean, dtype=np.float64)
                if mean.shape != (9,) or not np.isfinite(mean).all():
                    raise ValueError(f"low track {k} must have a finite mean (9,); got {mean!r}")
                mean[4:6] *= decay
                t.mean = mean
                done += 1
            self.stats["decayed"] += done
        self.stats["none"] += n
        empty = np.zeros(0, np.int64)
        return HandlerStepResult(frame_id, empty, empty, ids, _EMPTY2, _EMPTY2)

    # ---- observation-centric re-update ---------------------------------------------------------------
    def reupdate(self, tracks: Sequence[TrackView], frame_id: int, measurements, *, id_attr: str = "track_id") -> int:
        """OC-SORT's re-update (``config.reupdate``) of tracks updated with a real detection in ``frame_id``.

        ``measurements`` (N, 4): each track's detection in the filter's measurement space (xyah / xywh). A track
        whose last real detection (its snapshot from ``record``) is ``gap`` >= 2 frames old is rebuilt from the snapshot: ``gap`` times ``predict`` then
        ``update``, with the box linearly interpolated between the snapshot's box and the detection, the last
        update with the detection itself. Call before ``record``. Returns how many tracks were rebuilt.
        ``id_attr``: the tracks' id attribute.
        """
        cfg = self.config
        if not cfg.reupdate or not len(tracks):
            return 0
        z1s = np.asarray(measurements, dtype=np.float64)
        if z1s.shape != (len(tracks), 4) or not np.isfinite(z1s).all():
            raise ValueError(f"measurements must be finite with shape ({len(tracks)}, 4); got {z1s.shape}")
        done = 0
        for t, z1 in zip(tracks, z1s):
            snap = self._snapshots.get(int(getattr(t, id_attr)))
            if snap is None:
                continue
            f0, m, P = snap
            gap = int(frame_id) - f0
            if gap < 2:
                continue
            z0 = m[:4].copy()
            for k in range(1, gap + 1):
                m, P = self.kf.predict(m, P)
                m, P = self.kf.update(m, P, z1 if k == gap else z0 + (z1 - z0) * (k / gap))
            t.mean, t.covariance = m, P
            done += 1
        self.stats["reupdate"] += done
        return done

    # ---- the frame step ------------------------------------------------------------------------
    def step(self, low: Sequence[TrackView], high: Sequence[TrackView], frame_id: int, *,
             id_attr: str = "track_id") -> HandlerStepResult:
        """Compensate the low-quality tracks of frame ``frame_id`` (see the module docstring).

        ``id_attr``: the tracks' id attribute (adapters pass host tracks directly, e.g. boxmot's ``id``)."""
        frame_id = _frame(frame_id)
        cfg = self.config
        if self._decay_only:
            return self._step_decay_only(low, frame_id, id_attr)
        if not len(low):  # nothing to compensate: the high tracks are not even read
            self.stats["steps"] += 1
            empty = np.zeros(0, np.int64)
            return HandlerStepResult(frame_id, empty, empty, empty, np.zeros((0, 2)), np.zeros((0, 2)))
        low_ids, low_means, low_covs = _gather(low, "low", id_attr=id_attr)
        self.stats["steps"] += 1
        n = low_ids.size
        high_ids, high_means, _ = _gather(high, "high", covariances=False, id_attr=id_attr)
        m = high_ids.size
        if m:
            both = np.concatenate([low_ids, high_ids])
            both.sort()
            shared = both[1:][both[1:] == both[:-1]]  # each list is unique, so a repeat is in both
            if shared.size:
                raise ValueError(f"a track cannot be both low and high quality: ids {np.unique(shared).tolist()}")
        if self._compiled_select and _kernels.ENABLED:
            selected = self._select_compiled(low_ids, low_means, high_ids, high_means, frame_id)
            if selected is not None:
                return self._pseudo_update(low, low_ids, low_means, low_covs, frame_id, *selected)

        history = self.history
        if cfg.lost_velocity_decay != 1.0:
            stale = history.missed(low_ids, frame_id) >= 2
            if stale.any():
                self.stats["decayed"] += int(stale.sum())
                low_means = low_means.copy()
                low_means[stale, 4:6] *= cfg.lost_velocity_decay
                for i in np.flatnonzero(stale).tolist():
                    low[i].mean = low_means[i]  # a row of this frame's array (the rows are never shared)

        pos, size, vel = _geometry(low_means, self.measurement)
        if cfg.lowq_max_missed > 0:
            eligible = history.missed(low_ids, frame_id) <= cfg.lowq_max_missed
            idx = np.flatnonzero(eligible)
        else:
            eligible = None  # every low track
            idx = np.arange(n)

        # ---- GMCS (Eq. 7-9) ----
        use_gmcs = np.zeros(n, bool)
        gmcs_centres = _EMPTY2
        if cfg.gmcs and m and idx.size:
            h_pos = high_means[:, 0:2].copy()  # (contiguous operands, as the products were always given)
            h_vel = high_means[:, 4:6].copy()
            h_prev = history.at(high_ids, frame_id - 1)
            h_prev_vel = np.where(h_prev.valid[:, None], h_prev.velocities, h_vel)
            l_pos, l_vel = pos[idx], vel[idx]
            l_prev_pos, l_prev_vel = l_pos - l_vel, l_vel  # T̄_p + T̄_v := T_p, T̄_v := T_v
            l_width = size[idx, 0]
            if not (l_width > 0).all():
                raise ValueError(f"low_width must be > 0 pixels; got {l_width[l_width <= 0][:5].tolist()}")
            res = compensate(l_pos, l_vel, l_width, l_prev_pos, l_prev_vel, h_pos, h_vel, h_prev_vel,
                             cfg.gmcs_similarity_threshold, cfg.gmcs_min_speed, cfg.gmcs_min_distance)
            if res.has_neighbour.any():
                use_gmcs[idx[res.has_neighbour]] = True
                gmcs_centres = res.centres[res.has_neighbour]

        # ---- STMP (§3.E) ----
        use_stmp = np.zeros(n, bool)
        stmp_centres = _EMPTY2
        if cfg.stmp:
            cand = ~use_gmcs if eligible is None else eligible & ~use_gmcs
            cidx = np.flatnonzero(cand)
            if cidx.size:
                run = history.observed_run(low_ids[cidx], frame_id)
                pred = self.stmp
                length = int(pred.history_length)
                long_run = run >= length
                if long_run.any():
                    win = history.window(low_ids[cidx], frame_id, length)
                    ready = long_run & win.complete
                    min_size = getattr(pred, "min_size", None)
                    if min_size is not None:  # degenerate boxes: no STMP prediction (the predictor refuses them)
                        ready &= (size[cidx] >= min_size).all(axis=1)
                    if ready.any():
                        sel = cidx[ready]
                        stmp_centres = _stmp_predict(pred, win.centres[ready], size[sel], sel, use_stmp)

        return self._pseudo_update(low, low_ids, low_means, low_covs, frame_id, use_gmcs, gmcs_centres, use_stmp,
                                   stmp_centres)

    def _pseudo_update(self, low: Sequence[TrackView], low_ids: np.ndarray, low_means: np.ndarray,
                       low_covs: np.ndarray, frame_id: int, use_gmcs: np.ndarray, gmcs_centres: np.ndarray,
                       use_stmp: np.ndarray, stmp_centres: np.ndarray) -> HandlerStepResult:
        """The end of ``step``: one batched position-only pseudo-update of the selected low tracks (GMCS rows
        first), written to the tracks, the stats, and the step's result."""
        cfg = self.config
        n = low_ids.size
        g_idx = np.flatnonzero(use_gmcs)
        s_idx = np.flatnonzero(use_stmp)
        n_g, n_s = g_idx.size, s_idx.size
        if n_g or n_s:
            if not n_s:
                upd, centres = g_idx, gmcs_centres
                scales = float(cfg.gmcs_noise_scale)
            elif not n_g:
                upd, centres = s_idx, stmp_centres
                scales = float(cfg.stmp_noise_scale)
            else:
                upd = np.concatenate([g_idx, s_idx])
                centres = np.concatenate([gmcs_centres, stmp_centres])
                scales = np.empty(upd.size)
                scales[:n_g] = float(cfg.gmcs_noise_scale)
                scales[n_g:] = float(cfg.stmp_noise_scale)
            new_means, _ = self._update_position(low_means[upd], low_covs[upd], centres, scales)
            new_means = np.asarray(new_means, float)
            # attribute assignment only (the maths above is batched); the rows of this frame's arrays are never
            # shared between tracks. The tracks keep their own predicted covariance objects.
            for k, i in enumerate(upd.tolist()):
                low[i].mean = new_means[k]

        n_none = n - n_g - n_s
        stats = self.stats
        stats["gmcs"] += n_g
        stats["stmp"] += n_s
        stats["none"] += n_none
        none_ids = low_ids if n_none == n else low_ids[~(use_gmcs | use_stmp)]
        return HandlerStepResult(frame_id, low_ids[g_idx], low_ids[s_idx], none_ids, gmcs_centres, stmp_centres)

    def _select_compiled(self, low_ids: np.ndarray, low_means: np.ndarray, high_ids: np.ndarray,
                         high_means: np.ndarray, frame_id: int):
        """GMCS / STMP selection by ``kernels.handler_select`` (the NumPy path's values; the configurations of
        ``_compiled_select``), then STMP's prediction; returns ``(use_gmcs, gmcs_centres, use_stmp, stmp_centres)``
        for ``_pseudo_update``, or None where the NumPy path must run (an STMP window longer than
        the history keeps: it raises there)."""
        cfg = self.config
        history = self.history
        pred = self.stmp if cfg.stmp else None
        length = int(pred.history_length) if pred is not None else 1
        if not 1 <= length <= history.capacity:
            return None
        min_size = getattr(pred, "min_size", None) if pred is not None else None
        ring = history._ring()
        use_gmcs, gmcs_centres, rows, windows, sizes, bad = _kernels.handler_select(
            low_means, low_ids, high_means, high_ids, *history._index(), self.measurement == "xyah", frame_id,
            bool(cfg.gmcs), bool(cfg.stmp), float(cfg.gmcs_similarity_threshold), float(cfg.gmcs_min_speed),
            float(cfg.gmcs_min_distance), length, -np.inf if min_size is None else float(min_size), *ring)
        if bad >= 0:
            _, size, _ = _geometry(low_means, self.measurement)
            w = size[:, 0]
            raise ValueError(f"low_width must be > 0 pixels; got {w[w <= 0][:5].tolist()}")
        use_stmp = np.zeros(low_ids.size, bool)
        stmp_centres = _EMPTY2
        if rows.size:
            stmp_centres = _stmp_predict(pred, windows, sizes, rows, use_stmp)
        return use_gmcs, gmcs_centres, use_stmp, stmp_centres
