"""Build host trackers (boxmot 25 / ultralytics 8.4) with the official MOT17 protocol settings, patched or not.

One :class:`TrackerRunner` per (row, sequence): ``step(dets)`` calls the host's ``update`` on one frame of
``[x1, y1, x2, y2, score, cls]`` detections and returns ``(tlwh, ids, scores)``; only the ``update`` call is timed
(tracker-only speed). Patched rows go through the adapters (``socialtrack_plugins.adapters.<host>.patch``), imported
only when a patched row is built, so the baseline runs with no adapter installed.

Host-forced differences from the official protocols (all written into the results' ``notes``):

* boxmot ByteTrack starts new tracks at ``det_thresh = track_thresh`` (``boxmot/trackers/box/bytetrack/tracker.py:69``),
  not ``track_thresh + 0.1``. ``det_thresh`` is a plain instance attribute read only when new tracks are started
  (``:218-223``) and not touched by ``reset()``, so we set it to 0.7 after construction ("new_track_offset": official).
  ``new_tracks="host"`` keeps boxmot's own 0.6 (the anchors' "boxmot 25.0.0 ByteTrack" row).
* boxmot BotSort fuses the detection score into the first-association IoU only with ``fuse_first_associate=True``
  (the official code always does unless mot20), so we pass it. No ReID: ``use_embeddings=False``.
* boxmot BotSort's CMC needs an image; we give it :class:`FileCMC`, which returns the precomputed warp of the current
  frame and ignores the image (BoT-SORT's own ``GMC(method="file")`` reads the same files line by line).
* ultralytics takes first-stage detections with ``score >= track_high_thresh`` (official: ``>``); its
  ``track_buffer`` is not scaled by fps (all protocols here use 30 fps, so equal); BOTSORT's GMC runs only when an
  image is passed, so we pass a 1x1 dummy image together with :class:`FileCMC`.
* The official trackers compute IoU with the "+1 pixel" convention (cython_bbox); boxmot and ultralytics do not.
* Official BoT-SORT also outputs not-yet-activated tracks; boxmot and ultralytics output activated tracks only.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from socialtrack_plugins.data.gmc import FileCMC  # noqa: F401  (re-exported: the runner's camera motion)

from .datasets import SequenceData
from .protocols import Protocol

HOSTS = ("boxmot", "ultralytics")


@dataclass(frozen=True)
class Emulation:
    """How far the runner bends a host towards the official protocol (see the module docstring).

    ``new_tracks``: "official" starts tracks at ``new_track_thresh`` (boxmot ByteTrack: ``det_thresh`` set to 0.7);
    "host" keeps boxmot ByteTrack's ``det_thresh = track_thresh``. Other hosts already take ``new_track_thresh``.
    ``cmc``: "host" (default) keeps boxmot BotSort's own corner-mapping CMC, which the boxmot adapter reproduces
    (batched) for patched 9-state tracks, so baseline and patched rows share one camera-motion model; "official"
    gives the unpatched boxmot BotSort BoT-SORT's linear ``kron(I4, R)`` formula (:func:`official_camera_motion`).
    ``iou``: "host" keeps the host's IoU; "official" gives boxmot trackers the +1-pixel IoU of the official code.
    """

    new_tracks: str = "official"
    cmc: str = "host"
    iou: str = "host"
    unconfirmed: str = "host"
    """BoT-SORT on boxmot: "official" also outputs the tracks started this frame (not yet activated), as the
    official BoT-SORT does (its output is every tracked track, ``bot_sort.py:429-430``); "host" outputs activated
    tracks only."""

    def __post_init__(self):
        for name, value in (("new_tracks", self.new_tracks), ("cmc", self.cmc), ("iou", self.iou),
                            ("unconfirmed", self.unconfirmed)):
            if value not in ("official", "host"):
                raise ValueError(f"Emulation.{name} must be 'official' or 'host'; got {value!r}")

    def to_dict(self) -> dict:
        return {"new_tracks": self.new_tracks, "cmc": self.cmc, "iou": self.iou, "unconfirmed": self.unconfirmed}


@dataclass
class RowSpec:
    """One ablation row: which modules are on (all False and ``patched=False`` = the unpatched host)."""

    key: str
    label: str
    vackf: bool = False
    gmcs: bool = False
    stmp: bool = False
    patched: bool = False

    def to_dict(self) -> dict:
        return {"key": self.key, "label": self.label, "vackf": self.vackf, "gmcs": self.gmcs, "stmp": self.stmp,
                "patched": self.patched}


def official_camera_motion(tracks, warp: np.ndarray) -> None:
    """BoT-SORT's camera-motion step for 8-state xywh tracks (``BoT-SORT:tracker/bot_sort.py:67-83``, MIT), batched:
    with the warp ``[R | t]``, ``mean <- kron(I4, R) mean``, ``mean[:2] += t``, ``cov <- kron(I4, R) cov kron(I4, R)^T``.

    boxmot 25's own ``STrack.multi_gmc`` instead maps the box corners through the warp and re-fits the covariance with
    sigma points, one track at a time (``boxmot/trackers/common/geometry/obb.py:193``): different numbers and about 4x
    slower than the whole tracker. Every track's ``mean`` / ``covariance`` attribute is replaced.
    """
    live = [t for t in tracks if t.mean is not None and t.covariance is not None]
    if not live:
        return
    warp = np.asarray(warp, dtype=np.float64)
    R8 = np.kron(np.eye(4), warp[:2, :2])
    means = np.stack([t.mean for t in live]).astype(np.float64)
    covs = np.stack([t.covariance for t in live]).astype(np.float64)
    if means.shape[1] != 8:
        raise ValueError(f"official_camera_motion handles 8-state tracks; got {means.shape[1]} states")
    means = means @ R8.T
    means[:, :2] += warp[:2, 2]
    covs = R8 @ covs @ R8.T
    for t, m, c in zip(live, means, covs):
        t.mean, t.covariance = m, c


def iou_plus_one(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of (N,4) x (M,4) ``x1,y1,x2,y2`` boxes with the "+1 pixel" convention of the official trackers
    (cython_bbox ``bbox_overlaps``: width = x2 - x1 + 1), as an (N, M) matrix. Our own vectorised formula."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    area_a = (a[:, 2] - a[:, 0] + 1) * (a[:, 3] - a[:, 1] + 1)
    area_b = (b[:, 2] - b[:, 0] + 1) * (b[:, 3] - b[:, 1] + 1)
    iw = np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0]) + 1
    ih = np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1]) + 1
    inter = np.clip(iw, 0, None) * np.clip(ih, 0, None)
    return inter / (area_a[:, None] + area_b[None, :] - inter)


def _use_official_cmc(tracker) -> None:
    """Make an (unpatched) boxmot BotSort apply :func:`official_camera_motion` instead of its own CMC."""
    import types

    def _apply(self, dets, img, strack_pool, unconfirmed):
        warp = self.cmc.apply(img, None)
        official_camera_motion(list(strack_pool) + list(unconfirmed), warp)

    tracker._apply_aabb_camera_motion_compensation = types.MethodType(_apply, tracker)


def _boxmot_tracker(protocol: Protocol, seq: SequenceData, new_tracks: str):
    if protocol.name == "bytetrack":
        from boxmot.trackers.box.bytetrack.tracker import ByteTrack

        tr = ByteTrack(
            min_conf=protocol.track_low_thresh,
            track_thresh=protocol.track_high_thresh,
            match_thresh=protocol.match_thresh,
            track_buffer=protocol.buffer_for(seq.name),
            frame_rate=protocol.frame_rate,
        )
        if new_tracks == "official":
            tr.det_thresh = protocol.new_track_thresh
        return tr
    if protocol.name == "botsort":
        from boxmot.trackers.box.botsort.tracker import BotSort

        tr = BotSort(
            track_high_thresh=protocol.track_high_thresh,
            track_low_thresh=protocol.track_low_thresh,
            new_track_thresh=protocol.new_track_thresh,
            track_buffer=protocol.buffer_for(seq.name),
            match_thresh=protocol.match_thresh,
            proximity_thresh=0.5,
            use_cmc=False,  # replaced by FileCMC below (boxmot's own CMC methods need images)
            frame_rate=protocol.frame_rate,
            fuse_first_associate=True,
            use_embeddings=False,
        )
        return tr
    raise ValueError(f"unknown protocol {protocol.name!r}")


def _ultralytics_tracker(protocol: Protocol, seq: SequenceData):
    args = SimpleNamespace(
        tracker_type=protocol.name,
        track_high_thresh=protocol.track_high_thresh,
        track_low_thresh=protocol.track_low_thresh,
        new_track_thresh=protocol.new_track_thresh,
        track_buffer=int(protocol.buffer_for(seq.name) * protocol.frame_rate / 30),
        match_thresh=protocol.match_thresh,
        fuse_score=True,
        gmc_method=None,
        proximity_thresh=0.5,
        appearance_thresh=0.25,
        with_reid=False,
        model="auto",
    )
    if protocol.name == "bytetrack":
        from ultralytics.trackers.byte_tracker import BYTETracker

        return BYTETracker(args)
    if protocol.name == "botsort":
        from ultralytics.trackers.bot_sort import BOTSORT

        return BOTSORT(args)
    raise ValueError(f"unknown protocol {protocol.name!r}")


def _patch(host: str, tracker, row: RowSpec, config, emulation: Emulation):
    if host == "boxmot":
        from socialtrack_plugins.adapters import boxmot as adapter

        # patched rows use the same camera-motion formula as the unpatched baseline of this emulation
        return adapter.patch(tracker, vackf=row.vackf, gmcs=row.gmcs, stmp=row.stmp, config=config, cmc=emulation.cmc)
    if host == "ultralytics":
        from socialtrack_plugins.adapters import ultralytics as adapter

        return adapter.patch(tracker, vackf=row.vackf, gmcs=row.gmcs, stmp=row.stmp, config=config)
    raise ValueError(f"unknown host {host!r}; known: {HOSTS}")


class TrackerRunner:
    """Drive one host tracker over one sequence; times ``update`` only."""

    def __init__(self, host: str, protocol: Protocol, seq: SequenceData, row: RowSpec, *, config=None,
                 emulation: Emulation | None = None):
        emulation = emulation or Emulation()
        if host not in HOSTS:
            raise ValueError(f"unknown host {host!r}; known: {HOSTS}")
        if host == "ultralytics" and emulation.iou == "official":
            raise ValueError("iou='official' (+1 pixel IoU) is only emulated on the boxmot host")
        new_tracks = emulation.new_tracks
        self.emulation = emulation
        self.host = host
        self.protocol = protocol
        self.seq = seq
        self.row = row
        if host == "boxmot":
            tracker = _boxmot_tracker(protocol, seq, new_tracks)
        else:
            tracker = _ultralytics_tracker(protocol, seq)
        self.cmc = None
        if protocol.camera_motion:
            if seq.warps is None:
                raise ValueError(f"{seq.name}: the {protocol.name} protocol needs camera-motion warps (GMC files)")
            self.cmc = FileCMC(seq.warps)
            if host == "boxmot":
                tracker.cmc = self.cmc  # _requires_frame stays False: FileCMC needs no image
                if emulation.cmc == "official" and not row.patched:
                    _use_official_cmc(tracker)
            else:
                tracker.gmc = self.cmc
        if host == "boxmot" and emulation.iou == "official":
            tracker.asso_func = iou_plus_one  # read by BaseTracker.association_similarity for every stage
        if row.patched:
            tracker = _patch(host, tracker, row, config, emulation)
            if self.cmc is not None:  # an adapter may have wrapped / replaced the CMC object; keep ours in place
                if host == "boxmot":
                    tracker.cmc = self.cmc
                else:
                    tracker.gmc = self.cmc
        self.tracker = tracker
        self._emit_unconfirmed = (host == "boxmot" and protocol.name == "botsort" and emulation.unconfirmed == "official")
        self._frame = 0
        self._trace: dict[str, list] = {"gmcs": [], "stmp": []}
        handler = getattr(getattr(tracker, "socialtrack", None), "handler", None)
        if handler is not None:
            self._wrap_handler(handler)
        self.elapsed = 0.0
        self.calls = 0
        self._dummy_img = np.zeros((1, 1, 3), dtype=np.uint8)

    def _wrap_handler(self, handler) -> None:
        """Record which track ids GMCS / STMP pseudo-updated at which frame (for the identity-switch analysis);
        an instance attribute on this tracker's own handler, outside the timed region's hot loop (a list append)."""
        inner = handler.step
        trace = self._trace

        def step(low, high, frame_id):
            res = inner(low, high, frame_id)
            if res is not None:
                if len(res.gmcs_ids):
                    trace["gmcs"].append((self._frame, np.asarray(res.gmcs_ids, dtype=np.int64)))
                if len(res.stmp_ids):
                    trace["stmp"].append((self._frame, np.asarray(res.stmp_ids, dtype=np.int64)))
            return res

        handler.step = step

    def trace(self) -> dict[str, tuple[np.ndarray, np.ndarray]] | None:
        """``{"gmcs": (frames, ids), "stmp": (frames, ids)}`` of the pseudo-updates, or None if unpatched."""
        if getattr(getattr(self.tracker, "socialtrack", None), "handler", None) is None:
            return None
        out = {}
        for k, items in self._trace.items():
            if items:
                out[k] = (np.concatenate([np.full(len(ids), f) for f, ids in items]),
                          np.concatenate([ids for _, ids in items]))
            else:
                out[k] = (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
        return out

    def step(self, frame: int, dets: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One frame. ``dets``: (N, 6) ``[x1, y1, x2, y2, score, cls]``. Returns ``(tlwh (K,4), ids (K,), scores)``."""
        self._frame = frame
        if self.cmc is not None:
            self.cmc.seek(frame - 1)
        if self.host == "boxmot":
            d = np.ascontiguousarray(dets, dtype=np.float32)
            t0 = time.perf_counter()
            out = self.tracker.update(d, None)
            self.elapsed += time.perf_counter() - t0
        else:
            from ultralytics.engine.results import Boxes

            boxes = Boxes(np.ascontiguousarray(dets, dtype=np.float32), (self.seq.height, self.seq.width))
            img = self._dummy_img if self.cmc is not None else None
            t0 = time.perf_counter()
            out = self.tracker.update(boxes, img)
            self.elapsed += time.perf_counter() - t0
        self.calls += 1
        out = np.asarray(out, dtype=np.float64).reshape(-1, 8) if len(out) else np.zeros((0, 8))
        if self._emit_unconfirmed:
            new = [t for t in self.tracker.active_tracks if not t.is_activated and t.mean is not None]
            if new:  # xywh state (BotSort): centre x, y, w, h -> x1, y1, x2, y2
                m = np.array([t.mean[:4] for t in new], dtype=np.float64)
                extra = np.column_stack([m[:, 0] - m[:, 2] / 2, m[:, 1] - m[:, 3] / 2, m[:, 0] + m[:, 2] / 2,
                                         m[:, 1] + m[:, 3] / 2, [t.id for t in new], [t.conf for t in new],
                                         np.zeros(len(new)), -np.ones(len(new))])
                out = np.concatenate([out, extra])
        tlwh = np.column_stack([out[:, 0], out[:, 1], out[:, 2] - out[:, 0], out[:, 3] - out[:, 1]])
        return tlwh, out[:, 4].astype(np.int64), out[:, 5]

    def stats(self) -> dict | None:
        st = getattr(self.tracker, "socialtrack", None)
        if st is None:
            return None
        s = getattr(st, "stats", None)
        return dict(s) if s is not None else None
