"""Build host trackers (boxmot 25 / ultralytics 8.4) with the official MOT17 protocol settings, patched or not.

One :class:`TrackerRunner` per (row, sequence): ``step(dets)`` calls the host's ``update`` on one frame of
``[x1, y1, x2, y2, score, cls]`` detections and returns ``(tlwh, ids, scores)``; only the ``update`` call is timed
(tracker-only speed). The runner builds the host tracker with the protocol's constructor keywords and then talks to
it only through the adapters' public functions: ``adapter.patch(tracker, ..., **host_options)`` for patched rows,
``adapter.apply_protocol(tracker, **host_options)`` for the unpatched baseline (the host options are
:class:`Emulation` translated by :meth:`Emulation.host_options`), ``boxmot.unconfirmed_outputs`` for the official
BoT-SORT output. It never sets a host attribute itself, except the official BoT-SORT's ``gmc`` (below).

Host-forced differences from the official protocols (all written into the results' ``notes``):

* boxmot ByteTrack starts new tracks at ``det_thresh = track_thresh``, not ``track_thresh + 0.1``; the
  ``new_track_thresh`` host option sets it to 0.7 ("new_tracks": official). ``new_tracks="host"`` keeps boxmot's
  own 0.6 (the anchors' "boxmot 25.0.0 ByteTrack" row).
* boxmot BotSort fuses the detection score into the first-association IoU only with ``fuse_first_associate=True``
  (the official code always does unless mot20), so we pass it. No ReID: ``use_embeddings=False``.
* boxmot BotSort's CMC needs an image; the ``camera_motion`` host option installs :class:`FileCMC`, which returns
  the precomputed warp of the current frame and ignores the image (BoT-SORT's own ``GMC(method="file")`` reads the
  same files line by line).
* ultralytics takes first-stage detections with ``score >= track_high_thresh`` (official: ``>``); its
  ``track_buffer`` is not scaled by fps (all protocols here use 30 fps, so equal); BOTSORT's GMC runs only when an
  image is passed, so we pass a 1x1 dummy image together with :class:`FileCMC`.
* The official trackers compute IoU with the "+1 pixel" convention (cython_bbox); boxmot and ultralytics do not
  (host option ``iou="official"`` on boxmot).
* Official BoT-SORT also outputs not-yet-activated tracks; boxmot and ultralytics output activated tracks only.
* official ByteTrack / BoT-SORT code (``--host official``): the real repositories' modules when they are importable
  (``yolox.tracker.byte_tracker``, ``tracker.bot_sort`` on ``sys.path``), else the in-repo stand-in of their layout
  (``tests/adapters/official_standin``, a test fixture, so only in a checkout); results say which
  (:func:`official_modules`). It is the official protocol itself (no emulation options). Its BoT-SORT gets the
  sequence's warps as its ``gmc`` object (:class:`FileCMC`, what its ``GMC(method="file")`` reads).
* roboflow ``trackers`` (``--host trackers``): settings mapped as in ``adapters.trackers.PROTOCOL_MAPPING`` (no score
  fusion and one IoU threshold for both stages in its ByteTrack; output = the matched detection boxes); the runner
  drops detections at or below the low threshold (its ByteTrack has no low floor) and passes a 1x1 dummy image so
  that BoTSORTTracker runs its camera-motion step with :class:`FileCMC`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from socialtrack_plugins.data.gmc import FileCMC  # noqa: F401  (re-exported: the runner's camera motion)
from socialtrack_plugins.adapters._common import iou_plus_one  # noqa: F401  (re-exported: the official IoU)
from socialtrack_plugins.data.protocols import Protocol
from socialtrack_plugins.motion.cmc import warp_tracks

from .datasets import SequenceData

HOSTS = ("boxmot", "ultralytics", "trackers", "official")

OFFICIAL_STANDIN = Path(__file__).resolve().parents[2] / "tests" / "adapters" / "official_standin"
"""The in-repo stand-in of the official ByteTrack / BoT-SORT module layouts (a test fixture; only in a checkout)."""
OFFICIAL_STANDIN_LABEL = "in-repo stand-in of the official code (tests/adapters/official_standin)"


def official_modules() -> tuple[Any, Any, str]:
    """``(yolox.tracker.byte_tracker, tracker.bot_sort, source)`` for ``--host official``: the official code when
    it is importable (its folders on ``sys.path``), else the in-repo stand-in (``OFFICIAL_STANDIN``, imported with
    that folder on ``sys.path`` for the import only). ``source`` says which ("official code (<file>)" or
    ``OFFICIAL_STANDIN_LABEL``). ``ValueError`` when neither is there."""
    import importlib
    import sys

    try:
        bt = importlib.import_module("yolox.tracker.byte_tracker")
        bs = importlib.import_module("tracker.bot_sort")
    except ImportError:
        pass
    else:
        standin = str(OFFICIAL_STANDIN) in str(getattr(bt, "__file__", ""))
        return bt, bs, OFFICIAL_STANDIN_LABEL if standin else f"official code ({Path(bt.__file__).name})"
    if not OFFICIAL_STANDIN.is_dir():
        raise ValueError("--host official needs the official ByteTrack / BoT-SORT code on sys.path "
                         "(yolox.tracker.byte_tracker, tracker.bot_sort) or a repository checkout with "
                         "tests/adapters/official_standin")
    for name in [n for n in sys.modules if n in ("yolox", "tracker") or n.startswith(("yolox.", "tracker."))]:
        del sys.modules[name]  # a half-imported other package of the same name
    sys.path.insert(0, str(OFFICIAL_STANDIN))
    try:
        bt = importlib.import_module("yolox.tracker.byte_tracker")
        bs = importlib.import_module("tracker.bot_sort")
    finally:
        sys.path.remove(str(OFFICIAL_STANDIN))
    return bt, bs, OFFICIAL_STANDIN_LABEL


@dataclass(frozen=True)
class Emulation:
    """How far the runner bends a host towards the official protocol (see the module docstring).

    ``new_tracks``: "official" starts tracks at ``new_track_thresh`` (boxmot ByteTrack: ``det_thresh`` set to 0.7);
    "host" keeps boxmot ByteTrack's ``det_thresh = track_thresh``. Other hosts already take ``new_track_thresh``.
    ``cmc``: "host" (default) keeps boxmot BotSort's own corner-mapping CMC, which the boxmot adapter reproduces
    (batched) for patched 9-state tracks, so baseline and patched rows share one camera-motion model; "official"
    gives the unpatched boxmot BotSort BoT-SORT's linear ``kron(I4, R)`` formula (:func:`official_camera_motion`).
    ``iou``: "host" keeps the host's IoU; "official" gives boxmot trackers the +1-pixel IoU of the official code.
    Each maps onto an adapter host option (:meth:`host_options`).
    """

    new_tracks: str = "official"
    cmc: str = "host"
    iou: str = "host"
    unconfirmed: str = "host"
    """BoT-SORT on boxmot: "official" also outputs the tracks started this frame (not yet activated), as the
    official BoT-SORT does (its ``BoTSORT.update`` outputs every tracked track); "host" outputs activated
    tracks only."""

    def __post_init__(self):
        for name, value in (("new_tracks", self.new_tracks), ("cmc", self.cmc), ("iou", self.iou),
                            ("unconfirmed", self.unconfirmed)):
            if value not in ("official", "host"):
                raise ValueError(f"Emulation.{name} must be 'official' or 'host'; got {value!r}")

    def to_dict(self) -> dict:
        return {"new_tracks": self.new_tracks, "cmc": self.cmc, "iou": self.iou, "unconfirmed": self.unconfirmed}

    def host_options(self, host: str, protocol: Protocol, warps=None) -> dict:
        """The adapter host options (``patch(..., **options)`` / ``apply_protocol(tracker, **options)``) that
        realise this emulation for ``host`` under ``protocol``; ``warps``: the camera-motion source, if any."""
        if host == "official":  # the official code is the protocol itself (its own GMC reads the warps)
            return {}
        if host in ("ultralytics", "trackers"):
            return {} if warps is None else {"camera_motion": warps}
        if protocol.name == "bytetrack":
            opts = {"new_track_thresh": protocol.new_track_thresh} if self.new_tracks == "official" else {}
            if warps is not None:  # a row with camera motion (``RowSpec.camera_motion``)
                opts["camera_motion"] = warps
        else:
            opts = {"cmc": self.cmc}
            if warps is not None:
                opts["camera_motion"] = warps
        if self.iou == "official":
            opts["iou"] = "official"
        return opts


@dataclass
class RowSpec:
    """One ablation row: which modules are on (all False and ``patched=False`` = the unpatched host), or, with
    ``preset`` (e.g. "plus"), that ``SocialTrackConfig`` preset as the host's adapter resolves it, then the field
    ``overrides`` ((name, value) pairs; the toggles are then ignored). See ``ablation.row_config``."""

    key: str
    label: str
    vackf: bool = False
    gmcs: bool = False
    stmp: bool = False
    patched: bool = False
    preset: str | None = None
    overrides: tuple = ()
    postprocess: str | None = None
    """Offline post-processing of the row's result tracks before scoring: "linear" or "gsi"
    (``socialtrack_plugins.postprocess.interpolate``, gaps of at most 20 frames); None = online output."""
    camera_motion: bool = False
    """The sequence's camera-motion warps (GMC files) given to a host whose protocol has none (ByteTrack: the
    ``camera_motion`` host option; boxmot and trackers, and patched ultralytics rows); a protocol with camera
    motion has them anyway."""
    peer: str | None = None
    """A boxmot peer tracker (``PEERS``) run instead of the host, at boxmot's defaults, motion only; the protocol
    gives only the output filter and the skipping of frames without detections."""

    def to_dict(self) -> dict:
        out = {"key": self.key, "label": self.label, "vackf": self.vackf, "gmcs": self.gmcs, "stmp": self.stmp,
               "patched": self.patched}
        if self.preset is not None:  # paper rows keep their record unchanged
            out.update(preset=self.preset, overrides=dict(self.overrides))
        if self.postprocess is not None:
            out["postprocess"] = self.postprocess
        if self.camera_motion:
            out["camera_motion"] = True
        if self.peer is not None:
            out["peer"] = self.peer
        return out


PEERS: dict[str, dict[str, Any]] = {
    "boosttrack": {"use_embeddings": False, "use_cmc": False},
    "deepocsort": {"use_embeddings": False, "cmc_off": True},
    "hybridsort": {"use_embeddings": False, "cmc_method": None},
    "occluboost": {"use_embeddings": False, "use_cmc": False},
    "ocsort": {},
    "sfsort": {},
}
"""boxmot 25's trackers that run on boxes alone (``--peers``), with the options that turn off their ReID and their
image camera motion (read off their constructors: ``use_embeddings``, ``use_cmc`` / ``cmc_off`` / ``cmc_method``;
OC-SORT and SFSORT have neither). Everything else is boxmot's default, i.e. its tracker YAML as
``boxmot.create_tracker(TrackerSpec(name))`` resolves it (:func:`peer_settings`). Not peers: StrongSORT (needs
embeddings), ByteTrack / BotSort (the hosts themselves)."""
PEER_LABELS = {"boosttrack": "BoostTrack", "deepocsort": "DeepOCSORT", "hybridsort": "Hybrid-SORT",
               "occluboost": "OccluBoost", "ocsort": "OC-SORT", "sfsort": "SFSORT"}


def peer_settings(name: str) -> dict[str, Any]:
    """The settings a ``--peers`` tracker runs with: boxmot's defaults (its tracker YAML) with ReID and camera
    motion off (``PEERS``)."""
    from boxmot.trackers.config import load_tracker_config

    return load_tracker_config(name, None, PEERS[name])


def _boxmot_peer(name: str):
    """A boxmot peer tracker through boxmot's own factory (``create_tracker(TrackerSpec(name, options))``)."""
    import logging

    from boxmot import create_tracker
    from boxmot.trackers.registry import get_tracker_class
    from boxmot.trackers.specs import TrackerSpec

    get_tracker_class(name)  # importing its module may (re)configure the "boxmot" logger at INFO
    logging.getLogger("boxmot").setLevel(logging.WARNING)
    return create_tracker(TrackerSpec(name=name, options=tuple(sorted(PEERS[name].items()))))


def official_camera_motion(tracks, warp: np.ndarray) -> None:
    """BoT-SORT's ``kron(I4, R)`` camera motion on 8-state xywh tracks, in place (the ``cmc="official"`` host option;
    ``socialtrack_plugins.motion.cmc.warp_tracks(tracks, warp, "kron")``)."""
    warp_tracks(tracks, warp, "kron")


def _boxmot_tracker(protocol: Protocol, seq: SequenceData):
    if protocol.name == "bytetrack":
        from boxmot.trackers.box.bytetrack.tracker import ByteTrack

        tr = ByteTrack(
            min_conf=protocol.track_low_thresh,
            track_thresh=protocol.track_high_thresh,
            match_thresh=protocol.match_thresh,
            track_buffer=protocol.buffer_for(seq.name),
            frame_rate=protocol.frame_rate,
        )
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
            use_cmc=False,  # FileCMC comes as the camera_motion host option (boxmot's own CMC methods need images)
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


def _trackers_tracker(protocol: Protocol, seq: SequenceData):
    """roboflow ``trackers`` with the protocol mapped as in ``adapters.trackers.PROTOCOL_MAPPING``."""
    from socialtrack_plugins.adapters.trackers import protocol_host_kwargs

    kwargs = protocol_host_kwargs(protocol, seq.name)
    if protocol.name == "bytetrack":
        from trackers import ByteTrackTracker

        return ByteTrackTracker(**kwargs)
    from trackers import BoTSORTTracker

    return BoTSORTTracker(**kwargs)


def _official_tracker(protocol: Protocol, seq: SequenceData):
    """Official ``BYTETracker(args)`` / ``BoTSORT(args)`` (``official_modules``) with the protocol's settings.
    BoT-SORT is built with ``cmc_method="none"``; the runner then gives it the sequence's warps as its ``gmc``
    (:class:`FileCMC`, the same file the official ``GMC(method="file")`` reads line by line)."""
    bt, bs, _ = official_modules()
    if protocol.name == "bytetrack":
        return bt.BYTETracker(SimpleNamespace(track_thresh=protocol.track_high_thresh,
                                              track_buffer=protocol.buffer_for(seq.name),
                                              match_thresh=protocol.match_thresh, mot20=False),
                              frame_rate=protocol.frame_rate)
    if protocol.name == "botsort":
        return bs.BoTSORT(SimpleNamespace(
            track_high_thresh=protocol.track_high_thresh, track_low_thresh=protocol.track_low_thresh,
            new_track_thresh=protocol.new_track_thresh, track_buffer=protocol.buffer_for(seq.name),
            match_thresh=protocol.match_thresh, mot20=False, proximity_thresh=0.5, appearance_thresh=0.25,
            with_reid=False, cmc_method="none", name=seq.name, ablation=True),
            frame_rate=protocol.frame_rate)
    raise ValueError(f"unknown protocol {protocol.name!r}")


def _adapter(host: str):
    if host == "boxmot":
        from socialtrack_plugins.adapters import boxmot as adapter
    elif host == "ultralytics":
        from socialtrack_plugins.adapters import ultralytics as adapter
    elif host == "trackers":
        from socialtrack_plugins.adapters import trackers as adapter
    elif host == "official":
        from socialtrack_plugins.adapters import official as adapter
    else:
        raise ValueError(f"unknown host {host!r}; known: {HOSTS}")
    return adapter


class TrackerRunner:
    """Drive one host tracker over one sequence; times ``update`` only."""

    def __init__(self, host: str, protocol: Protocol, seq: SequenceData, row: RowSpec, *, config=None,
                 emulation: Emulation | None = None):
        emulation = emulation or Emulation()
        if host not in HOSTS:
            raise ValueError(f"unknown host {host!r}; known: {HOSTS}")
        if host in ("ultralytics", "trackers") and emulation.iou == "official":
            raise ValueError("iou='official' (+1 pixel IoU) is only emulated on the boxmot host")
        self.emulation = emulation
        self.host = host
        self.protocol = protocol
        self.seq = seq
        self.row = row
        self._frame = 0
        self._trace: dict[str, list] = {"gmcs": [], "stmp": []}
        self.elapsed = 0.0
        self.calls = 0
        self._dummy_img = np.zeros((1, 1, 3), dtype=np.uint8)
        if row.peer is not None:  # a boxmot peer: no adapter, no camera motion, no emulation
            if row.peer not in PEERS:
                raise ValueError(f"unknown peer {row.peer!r}; known: {list(PEERS)}")
            self.host = "boxmot"
            self.cmc = None
            self._unconfirmed = None
            self.tracker = _boxmot_peer(row.peer)
            # the image only for its size (frame dimensions: SFSORT's margins, size-aware association); all zeros,
            # allocated lazily by the OS, never read as pixels (neither ReID nor image camera motion runs)
            self._peer_img = np.zeros((seq.height, seq.width, 3), dtype=np.uint8)
            return
        if host == "boxmot":
            tracker = _boxmot_tracker(protocol, seq)
        elif host == "trackers":
            tracker = _trackers_tracker(protocol, seq)
        elif host == "official":
            tracker = _official_tracker(protocol, seq)
        else:
            tracker = _ultralytics_tracker(protocol, seq)
        self.cmc = None
        if row.camera_motion and not protocol.camera_motion and (
                host not in ("boxmot", "trackers", "ultralytics") or (host == "ultralytics" and not row.patched)):
            raise ValueError(f"row {row.key!r}: camera motion for the {protocol.name} protocol is wired on boxmot and "
                             f"trackers (patched or not) and on patched ultralytics trackers; got host {host!r}")
        if protocol.camera_motion or row.camera_motion:
            if seq.warps is None:
                what = f"the {protocol.name} protocol" if protocol.camera_motion else f"row {row.key!r}"
                raise ValueError(f"{seq.name}: {what} needs camera-motion warps (GMC files)")
            self.cmc = FileCMC(seq.warps)  # installed by the adapter; the runner seeks it before each update
        adapter = _adapter(host)
        if self.cmc is not None and host == "official":  # the official BoT-SORT's own GMC object, in file mode
            adapter.install_gmc(tracker, self.cmc)  # (before patch decides that the host compensates camera motion)
        options = emulation.host_options(host, protocol, self.cmc)
        if row.patched:
            if row.preset is not None:  # the preset as this host runs it, then the row's changes
                preset, changes = config
                config = adapter.effective_config(tracker, preset, **options)
                config = config.replace(**changes) if changes else config
                tracker = adapter.patch(tracker, config=config, **options)
            else:
                tracker = adapter.patch(tracker, config="paper" if config is None else config, vackf=row.vackf,
                                        gmcs=row.gmcs, stmp=row.stmp, **options)
        elif options:
            tracker = adapter.apply_protocol(tracker, **options)
        self.tracker = tracker
        self._unconfirmed = (adapter.unconfirmed_outputs if host == "boxmot" and protocol.name == "botsort"
                             and emulation.unconfirmed == "official" else None)
        handler = getattr(getattr(tracker, "socialtrack", None), "handler", None)
        if handler is not None:
            self._wrap_handler(handler)

    def _wrap_handler(self, handler) -> None:
        """Record which track ids GMCS / STMP pseudo-updated at which frame (for the identity-switch analysis);
        an instance attribute on this tracker's own handler, outside the timed region's hot loop (a list append)."""
        inner = handler.step
        trace = self._trace

        def step(low, high, frame_id, **kwargs):
            res = inner(low, high, frame_id, **kwargs)
            if res is not None:
                if len(res.gmcs_ids):
                    trace["gmcs"].append((self._frame, np.asarray(res.gmcs_ids, dtype=np.int64)))
                if len(res.stmp_ids):
                    trace["stmp"].append((self._frame, np.asarray(res.stmp_ids, dtype=np.int64)))
            return res

        step.reads_host_tracks = True  # keywords (id_attr) go through: the adapter passes host tracks as they are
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
            img = self._peer_img if self.row.peer is not None else None
            t0 = time.perf_counter()
            out = self.tracker.update(d, img)
            self.elapsed += time.perf_counter() - t0
        elif self.host == "trackers":
            out = self._step_trackers(dets)
        elif self.host == "official":
            out = self._step_official(dets)
        else:
            from ultralytics.engine.results import Boxes

            boxes = Boxes(np.ascontiguousarray(dets, dtype=np.float32), (self.seq.height, self.seq.width))
            img = self._dummy_img if self.cmc is not None else None
            t0 = time.perf_counter()
            out = self.tracker.update(boxes, img)
            self.elapsed += time.perf_counter() - t0
        self.calls += 1
        out = np.asarray(out, dtype=np.float64).reshape(-1, 8) if len(out) else np.zeros((0, 8))
        if self._unconfirmed is not None:
            extra = self._unconfirmed(self.tracker)
            if len(extra):
                out = np.concatenate([out, extra])
        tlwh = np.column_stack([out[:, 0], out[:, 1], out[:, 2] - out[:, 0], out[:, 3] - out[:, 1]])
        return tlwh, out[:, 4].astype(np.int64), out[:, 5]

    def _step_official(self, dets: np.ndarray) -> np.ndarray:
        """Official code: ``(N, 5) [x1, y1, x2, y2, score]`` in (ByteTrack: ``update(dets, img_info, img_size)``
        with both the frame size, so no rescaling; BoT-SORT: ``update(dets, img)``, no image needed with file GMC);
        every returned track out as ``[x1, y1, x2, y2, id, score, 0, -1]`` (the official evaluators write them all)."""
        d = np.array(dets[:, :5], dtype=np.float64)
        shape = (self.seq.height, self.seq.width)
        t0 = time.perf_counter()
        if self.protocol.name == "bytetrack":
            res = self.tracker.update(d, shape, shape)
        else:
            res = self.tracker.update(d, None)
        self.elapsed += time.perf_counter() - t0
        if not res:
            return np.zeros((0, 8))
        tlwh = np.array([t.tlwh for t in res], dtype=np.float64).reshape(-1, 4)
        n = len(res)
        return np.column_stack([tlwh[:, :2], tlwh[:, :2] + tlwh[:, 2:], [t.track_id for t in res],
                                [t.score for t in res], np.zeros(n), -np.ones(n)])

    def _step_trackers(self, dets: np.ndarray) -> np.ndarray:
        """roboflow ``trackers``: supervision ``Detections`` in (scores <= the protocol's low threshold dropped: the
        host ByteTrack has no low floor), the confirmed rows out as ``[x1, y1, x2, y2, id (1-based), score, cls,
        -1]`` (the host returns the matched detection boxes, ``tracker_id`` -1 for the rest)."""
        import supervision as sv

        d = np.asarray(dets, dtype=np.float32).reshape(-1, 6)
        d = d[d[:, 4] > self.protocol.track_low_thresh]
        det = sv.Detections(xyxy=d[:, :4], confidence=d[:, 4], class_id=d[:, 5].astype(int))
        img = self._dummy_img if self.cmc is not None else None
        t0 = time.perf_counter()
        res = self.tracker.update(det, img)
        self.elapsed += time.perf_counter() - t0
        ids = np.asarray(res.tracker_id, dtype=np.int64)
        keep = ids >= 0
        if not keep.any():
            return np.zeros((0, 8))
        conf = res.confidence[keep] if res.confidence is not None else np.ones(int(keep.sum()))
        return np.column_stack([res.xyxy[keep], ids[keep] + 1, conf, np.zeros(int(keep.sum())),
                                -np.ones(int(keep.sum()))]).astype(np.float64)

    def effective_config(self) -> dict | None:
        """The ``SocialTrackConfig`` the patched tracker runs (``tracker.socialtrack.config``) as a dict, or None."""
        st = getattr(self.tracker, "socialtrack", None)
        return None if st is None else st.config.to_dict()

    def stats(self) -> dict | None:
        st = getattr(self.tracker, "socialtrack", None)
        if st is None:
            return None
        s = getattr(st, "stats", None)
        return dict(s) if s is not None else None
