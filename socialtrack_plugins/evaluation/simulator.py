"""A seeded detection simulator on real ground truth, for datasets that ship no detector output (UAVDT, DanceTrack).

Every number produced with simulated detections must be labelled as simulated. The simulator models the four things
that matter to a tracking-by-detection tracker, with the parameters of :class:`SimulatorParams`:

1. **Size-dependent misses, bursty in time.** The miss probability of a GT box of size ``s = sqrt(w h)`` (pixels) is
   ``p(s) = p_min + (p_max - p_min) / (1 + exp((s - s_half) / s_scale))``, raised by occlusion (UAVDT occlusion
   2 = medium: ``+ occl_medium``; 3 = heavy: ``+ occl_heavy``) and out-of-view (2 or 3: ``+ out_of_view``), capped at
   0.95. Misses of one object are correlated in time by a two-state Markov chain with that marginal ``p`` and
   persistence ``rho``: ``P(miss | missed before) = p + rho (1 - p)``, ``P(miss | seen before) = p (1 - rho)``.
2. **Box jitter.** Centre ``+ N(0, (jitter_centre w, jitter_centre_y h))``, size ``* exp(N(0, jitter_size))``;
   independent from frame to frame, or with ``jitter_rho`` > 0 an AR(1) along each object (over all its frames,
   found or not: lag-1 correlation ``jitter_rho``), as a real detector's errors persist.
3. **Scores.** ``score = sigmoid(N(m, score_sigma))`` (the normal an AR(1) along each object with ``score_rho`` > 0)
   with ``m = score_mu0 + score_mu_slope * tanh((s - s_half) /
   s_scale)`` minus ``score_occl_penalty`` per occlusion level above 1, rounded to 0.01.
4. **False positives.** Per frame ``Poisson(fp_rate)`` boxes at uniform positions with sizes drawn from the GT boxes
   (clipped to the image), scored ``sigmoid(N(fp_score_mu, score_sigma))``; plus ``clutter_per_seq`` static clutter
   boxes per sequence, each present in a frame with probability ``clutter_prob``. Scores below ``min_score`` are
   dropped.

``SimulatorParams.preset("uavdt" | "dancetrack")``: the calibrations, documented in ``docs/simulator.md``.
``seed`` makes every sequence reproducible (one generator per sequence, seeded by ``(seed, name)``).
"""
from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass

import numpy as np

UAVDT_WIDTH, UAVDT_HEIGHT, UAVDT_FPS = 1024, 540, 30

@dataclass(frozen=True)
class SimulatorParams:
    seed: int = 0
    max_frames: int | None = 300
    """Frames per test sequence (first frames); None = whole sequences."""
    p_min: float = 0.05
    """Miss probability of large, unoccluded objects."""
    p_max: float = 0.60
    """Miss probability of tiny objects (s -> 0)."""
    s_half: float = 18.0
    """Size sqrt(w h) (pixels) at which the miss probability is halfway between p_min and p_max."""
    s_scale: float = 5.0
    """Width (pixels) of the size transition."""
    occl_medium: float = 0.15
    occl_heavy: float = 0.40
    out_of_view: float = 0.10
    rho: float = 0.6
    """Temporal persistence of misses (0 = independent frames)."""
    jitter_centre: float = 0.07
    """Centre noise std as a fraction of the box width (and of the height unless ``jitter_centre_y`` is set)."""
    jitter_centre_y: float | None = None
    """Vertical centre noise std as a fraction of the box height; None = ``jitter_centre``."""
    jitter_size: float = 0.10
    """Log-size noise std."""
    jitter_rho: float = 0.0
    """Lag-1 correlation of each object's box jitter from frame to frame, in [0, 1) (0 = independent frames)."""
    score_rho: float = 0.0
    """Lag-1 correlation of each object's score noise (in logit) from frame to frame, in [0, 1) (0 = independent)."""
    score_mu0: float = 1.2
    score_mu_slope: float = 1.0
    score_sigma: float = 1.0
    score_occl_penalty: float = 0.7
    fp_rate: float = 3.0
    """Mean random false positives per frame."""
    fp_score_mu: float = -0.8
    clutter_per_seq: int = 4
    clutter_prob: float = 0.5
    clutter_score_mu: float = 0.3
    min_score: float = 0.1

    def __post_init__(self) -> None:
        for name in ("jitter_rho", "score_rho"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise ValueError(f"{name} must be in [0, 1) (a lag-1 correlation); got {getattr(self, name)!r}")

    @classmethod
    def preset(cls, name: str, **overrides) -> "SimulatorParams":
        """The calibration for a dataset: "uavdt" (the defaults) or "dancetrack" (see ``docs/simulator.md``)."""
        if name not in SIMULATOR_PRESETS:
            raise ValueError(f"unknown simulator preset {name!r}; known: {sorted(SIMULATOR_PRESETS)}")
        return cls(**{**SIMULATOR_PRESETS[name], **overrides})

    def replace(self, **kw) -> "SimulatorParams":
        return dataclasses.replace(self, **kw)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def _rng(seed: int, name: str) -> np.random.Generator:
    h = int.from_bytes(hashlib.sha256(f"{seed}:{name}".encode()).digest()[:8], "little")
    return np.random.default_rng(h)


def simulate(gt: np.ndarray, attrs: np.ndarray | None, num_frames: int, params: SimulatorParams, name: str,
             width: int = UAVDT_WIDTH, height: int = UAVDT_HEIGHT) -> np.ndarray:
    """Simulated detections ``frame, idx, x, y, w, h, score`` (M, 7) for GT rows ``frame, id, x, y, w, h`` (frames
    1..num_frames). ``attrs``: per GT row ``(out_of_view, occlusion)`` (UAVDT levels, 1 = none) or None."""
    rng = _rng(params.seed, name)
    gt = np.asarray(gt, dtype=np.float64)
    if gt.ndim != 2 or gt.shape[1] < 6:
        raise ValueError(f"gt must be (M, >=6) rows 'frame,id,x,y,w,h'; got {gt.shape}")
    n = len(gt)
    if attrs is None:
        attrs = np.ones((n, 2))
    order = np.lexsort((gt[:, 0], gt[:, 1]))  # by id, then frame
    g, at = gt[order], np.asarray(attrs, dtype=np.float64)[order]
    s = np.sqrt(np.clip(g[:, 4] * g[:, 5], 1.0, None))
    p = params.p_min + (params.p_max - params.p_min) / (1.0 + np.exp((s - params.s_half) / params.s_scale))
    p += np.where(at[:, 1] == 2, params.occl_medium, 0.0) + np.where(at[:, 1] >= 3, params.occl_heavy, 0.0)
    p += np.where(at[:, 0] >= 2, params.out_of_view, 0.0)
    p = np.clip(p, 0.0, 0.95)
    # Markov misses along each track (consecutive rows of one id, frames adjacent)
    u = rng.random(n)
    miss = np.zeros(n, dtype=bool)
    new_track = np.ones(n, dtype=bool)
    new_track[1:] = (g[1:, 1] != g[:-1, 1]) | (g[1:, 0] != g[:-1, 0] + 1)
    rho = params.rho
    for i in range(n):  # simulator only (not a tracker hot path): sequential by construction of the chain
        if new_track[i]:
            miss[i] = u[i] < p[i]
        else:
            q = p[i] + rho * (1.0 - p[i]) if miss[i - 1] else p[i] * (1.0 - rho)
            miss[i] = u[i] < q
    keep = ~miss
    tp = g[keep].copy()
    s_tp, at_tp = s[keep], at[keep]
    w, h = tp[:, 4], tp[:, 5]
    jy = params.jitter_centre if params.jitter_centre_y is None else params.jitter_centre_y

    def unit(rho: float) -> np.ndarray:
        """Unit-variance noise for the found rows: independent, or an AR(1) along each object (all its rows)."""
        return rng.normal(0.0, 1.0, len(tp)) if rho == 0.0 else _ar1(rng, n, new_track, rho)[keep]

    if params.jitter_rho == 0.0:  # (the draws of the independent model, in its order)
        cx = tp[:, 2] + w / 2 + rng.normal(0.0, params.jitter_centre, len(tp)) * w
        cy = tp[:, 3] + h / 2 + rng.normal(0.0, jy, len(tp)) * h
        w2 = w * np.exp(rng.normal(0.0, params.jitter_size, len(tp)))
        h2 = h * np.exp(rng.normal(0.0, params.jitter_size, len(tp)))
    else:
        cx = tp[:, 2] + w / 2 + params.jitter_centre * unit(params.jitter_rho) * w
        cy = tp[:, 3] + h / 2 + jy * unit(params.jitter_rho) * h
        w2 = w * np.exp(params.jitter_size * unit(params.jitter_rho))
        h2 = h * np.exp(params.jitter_size * unit(params.jitter_rho))
    m = params.score_mu0 + params.score_mu_slope * np.tanh((s_tp - params.s_half) / params.s_scale)
    m -= params.score_occl_penalty * np.clip(at_tp[:, 1] - 1, 0, None)
    if params.score_rho == 0.0:
        score = _sigmoid(rng.normal(m, params.score_sigma))
    else:
        score = _sigmoid(m + params.score_sigma * unit(params.score_rho))
    det = [np.column_stack([tp[:, 0], cx - w2 / 2, cy - h2 / 2, w2, h2, score])]
    # random false positives
    frames = np.arange(1, num_frames + 1)
    k = rng.poisson(params.fp_rate, num_frames)
    if k.sum():
        f_fp = np.repeat(frames, k)
        pool = gt[:, 4:6]
        sizes = pool[rng.integers(0, len(pool), len(f_fp))] if len(pool) else np.full((len(f_fp), 2), 20.0)
        sizes = np.minimum(sizes, [width, height])  # a GT box may be larger than the image (it is partly outside)
        det.append(_scattered_boxes(rng, f_fp, sizes, width, height, params.fp_score_mu, params.score_sigma))
    # static clutter
    for _ in range(params.clutter_per_seq):
        if not len(gt):
            break
        wh = np.minimum(gt[rng.integers(0, len(gt)), 4:6], [width, height])
        x0, y0 = rng.uniform(0, width - wh[0]), rng.uniform(0, height - wh[1])
        on = frames[rng.random(num_frames) < params.clutter_prob]
        sc = _sigmoid(rng.normal(params.clutter_score_mu, params.score_sigma, len(on)))
        jit = rng.normal(0.0, params.jitter_centre, (len(on), 2)) * wh
        det.append(np.column_stack([on, x0 + jit[:, 0], y0 + jit[:, 1], np.full(len(on), wh[0]),
                                    np.full(len(on), wh[1]), sc]))
    return _detection_rows(np.concatenate(det), params.min_score)


def _scattered_boxes(rng: np.random.Generator, frames: np.ndarray, sizes: np.ndarray, width: int, height: int,
                     score_mu: float, score_sigma: float) -> np.ndarray:
    """False positives ``frame, x, y, w, h, score`` at uniform positions inside the image (sizes already clipped to
    it), scored ``sigmoid(N(score_mu, score_sigma))``."""
    x = rng.uniform(0, width - sizes[:, 0])
    y = rng.uniform(0, height - sizes[:, 1])
    sc = _sigmoid(rng.normal(score_mu, score_sigma, len(frames)))
    return np.column_stack([frames, x, y, sizes[:, 0], sizes[:, 1], sc])


def _detection_rows(d: np.ndarray, min_score: float) -> np.ndarray:
    """Rows ``frame, x, y, w, h, score`` -> detection rows ``frame, idx, x, y, w, h, score``: scores rounded to 0.01,
    rows below ``min_score`` or at most 1 px wide / high dropped, sorted by frame then score, ``idx`` counted from 1
    within each frame."""
    d = np.array(d, dtype=np.float64)
    d[:, 5] = np.round(d[:, 5], 2)
    d = d[(d[:, 5] >= min_score) & (d[:, 3] > 1) & (d[:, 4] > 1)]
    d = d[np.lexsort((-d[:, 5], d[:, 0]))]
    idx = np.zeros(len(d))
    if len(d):
        starts = np.r_[0, np.flatnonzero(np.diff(d[:, 0])) + 1]
        idx = np.arange(len(d)) - np.repeat(starts, np.diff(np.r_[starts, len(d)])) + 1
    return np.column_stack([d[:, 0], idx, d[:, 1:6]])


SIMULATOR_PRESETS: dict[str, dict] = {
    "uavdt": {},
    # DanceTrack: large, mostly unoccluded dancers filmed by static cameras; a real YOLOX detector gives about 0.9 false
    # positives per frame at precision 0.91 and recall 0.96, with centre errors of about 0.05 w and 0.03 h
    # (measured on another DanceTrack split). docs/simulator.md records the calibration run.
    "dancetrack": dict(p_min=0.035, p_max=0.30, s_half=30.0, jitter_centre=0.05, jitter_centre_y=0.03,
                       jitter_size=0.06, fp_rate=0.9, clutter_per_seq=1, clutter_prob=0.3),
}
"""Simulator calibrations per dataset (overrides of the :class:`SimulatorParams` defaults, which are UAVDT's)."""

#: ``SimulatorParams`` overrides that make the simulated errors and scores persist along an object as a real
#: detector's do: the lag-1 autocorrelations of the bundled YOLOX-X detections on the MOT17 **train** half
#: (score >= 0.6: the four box-error components 0.77-0.83, mean 0.80; the score logit 0.965, 0.955 at >= 0.1;
#: ``evaluation/detection_stats.py``). The presets' spreads are kept. Off unless given as ``SimulatorParams``
#: overrides: every committed figure on simulated detections uses independent frames.
PERSISTENT = {"jitter_rho": 0.80, "score_rho": 0.96}


@dataclass(frozen=True)
class DegradeParams:
    """How :func:`degrade` worsens real detections (``--degrade-dets``), so that the MOT17 train half, whose frames
    the YOLOX-X ablation detector was trained on, is a closer stand-in for unseen data.

    Defaults (``preset("iid")``): the bundled halves' detection quality (benchmarks/data/README.md) is recall 0.922 /
    precision 0.974 on the train half and 0.832 / 0.939 on the val half, so ``drop`` = 1 - 0.832 / 0.922 = 0.10 and
    false positives are added at ``fp_fraction`` = 0.04 of each frame's detections (precision 0.974 -> about 0.94);
    the jitter is a small localisation error of the same form as the simulator's, independent per detection.

    ``preset("correlated")``: the detector's errors on unseen frames are persistent per object
    (``evaluation/detection_stats.py`` on the bundled detections): val-half misses come in runs (P(miss | missed
    before) 0.81, mean run 5.1 frames, against 0.65 / 2.8 on the train half) and its box errors have a lag-1 autocorrelation of
    0.82-0.91. Independent drops and white jitter make the train half *less* like that (mean miss run 1.3 frames,
    autocorrelation 0.43-0.70). The correlated preset drops and jitters along each ground-truth object instead
    (``drop_persistence``, ``jitter_rho``; :func:`degrade` then needs the ground truth), with per-axis jitter
    fitted to the val half's error spreads (the fit and the figures: ``docs/simulator.md``)."""

    seed: int = 0
    drop: float = 0.10
    """Probability that a detection is removed (the marginal; independently unless ``drop_persistence`` > 0)."""
    drop_persistence: float = 0.0
    """Persistence rho of the drops of one ground-truth object's detections, a two-state Markov chain with marginal
    ``drop``: P(drop | dropped at t-1) = drop + rho (1 - drop) (0: independent; detections matched to no
    ground-truth object are dropped independently)."""
    jitter_centre: float = 0.02
    """Centre noise std as a fraction of the box width (and of the height unless ``jitter_centre_y`` is set)."""
    jitter_centre_y: float | None = None
    """Vertical centre noise std as a fraction of the box height; None = ``jitter_centre``."""
    jitter_size: float = 0.03
    """Log-size noise std (of the width, and of the height unless ``jitter_size_h`` is set)."""
    jitter_size_h: float | None = None
    """Log-height noise std; None = ``jitter_size``."""
    jitter_rho: float = 0.0
    """AR(1) coefficient of the jitter along one ground-truth object's consecutive frames (stationary: each
    component keeps its std); 0: independent per detection."""
    fp_fraction: float = 0.04
    """Mean false positives per frame, as a fraction of that frame's detections (Poisson)."""
    fp_score_mu: float = -0.8
    score_sigma: float = 1.0

    def __post_init__(self):
        for name in ("drop", "drop_persistence", "jitter_centre", "jitter_centre_y", "jitter_size", "jitter_size_h",
                     "jitter_rho", "fp_fraction"):
            v = getattr(self, name)
            if v is None and name in ("jitter_centre_y", "jitter_size_h"):
                continue
            if not (isinstance(v, (int, float)) and 0.0 <= v < 1.0):
                raise ValueError(f"DegradeParams.{name} must be in [0, 1); got {v!r}")

    @property
    def correlated(self) -> bool:
        """Whether the drops or the jitter follow ground-truth objects (then :func:`degrade` needs ``gt``)."""
        return self.drop_persistence > 0 or self.jitter_rho > 0

    @classmethod
    def preset(cls, name: str, **overrides) -> "DegradeParams":
        """``"iid"`` (the defaults) or ``"correlated"`` (see the class docstring)."""
        if name not in DEGRADE_PRESETS:
            raise ValueError(f"unknown degradation preset {name!r}; known: {sorted(DEGRADE_PRESETS)}")
        return cls(**{**DEGRADE_PRESETS[name], **overrides})

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


DEGRADE_PRESETS: dict[str, dict] = {
    "iid": {},
    # fitted to the val half's detection statistics (docs/simulator.md, "Correlated degradation")
    "correlated": dict(drop=0.09, drop_persistence=0.92, jitter_centre=0.02, jitter_centre_y=0.008,
                       jitter_size=0.05, jitter_size_h=0.016, jitter_rho=0.98),
}
"""Degradations of real detections (overrides of the :class:`DegradeParams` defaults)."""


def _ar1(rng: np.random.Generator, n: int, new: np.ndarray, rho: float) -> np.ndarray:
    """(n,) unit-variance noise, an AR(1) with coefficient ``rho`` restarting (from N(0, 1)) where ``new``."""
    e = rng.normal(0.0, 1.0, n)
    if rho == 0.0:
        return e
    out = np.empty(n)
    c = np.sqrt(1.0 - rho * rho)
    for i in range(n):  # simulator only: sequential by construction
        out[i] = e[i] if new[i] else rho * out[i - 1] + c * e[i]
    return out


def _markov_drops(rng: np.random.Generator, n: int, new: np.ndarray, p: float, rho: float) -> np.ndarray:
    """(n,) drop flags, a two-state Markov chain with marginal ``p`` and persistence ``rho``, restarting where
    ``new``."""
    u = rng.random(n)
    if rho == 0.0:
        return u < p
    out = np.zeros(n, dtype=bool)
    for i in range(n):
        if new[i]:
            out[i] = u[i] < p
        else:
            out[i] = u[i] < (p + rho * (1.0 - p) if out[i - 1] else p * (1.0 - rho))
    return out


def degrade(dets: np.ndarray, params: DegradeParams, name: str, width: int, height: int,
            gt: np.ndarray | None = None) -> np.ndarray:
    """Real detections ``frame, idx, x, y, w, h, score`` (M, 7) made worse: dropped, jittered, plus false positives
    (seeded per sequence name). Frames keep their numbers; ``idx`` is renumbered per frame, scores sorted.

    With ``params.correlated``, ``gt`` (the sequence's scored ground-truth rows ``frame, id, x, y, w, h``) is
    required: each detection is matched to a ground-truth object (``detection_stats.match_sequence``, IoU >= 0.5)
    and the drops and the jitter of one object's detections follow it in time (in frame order); unmatched
    detections are dropped and jittered independently."""
    dets = np.asarray(dets, dtype=np.float64)
    if dets.ndim != 2 or dets.shape[1] < 7:
        raise ValueError(f"detections must be (M, >=7) rows 'frame,idx,x,y,w,h,score'; got {dets.shape}")
    rng = _rng(params.seed, f"degrade:{name}")
    n = len(dets)
    if params.correlated:
        if gt is None:
            raise ValueError("DegradeParams with drop_persistence or jitter_rho > 0 follow ground-truth objects: "
                             "pass the sequence's ground truth (gt)")
        from .detection_stats import match_sequence

        obj = match_sequence(gt, dets).gt_of_det
        order = np.lexsort((dets[:, 0], obj))  # each object's detections in frame order (unmatched ones: -1 first)
        o, f = obj[order], dets[order, 0]
        new = np.ones(n, dtype=bool)
        new[1:] = (o[1:] != o[:-1]) | (f[1:] != f[:-1] + 1)
        new |= o < 0
        inv = np.empty(n, np.int64)
        inv[order] = np.arange(n)
        dropped = _markov_drops(rng, n, new, params.drop, params.drop_persistence)[inv]
        noise = np.stack([_ar1(rng, n, new, params.jitter_rho)[inv] for _ in range(4)], axis=1)
    else:
        dropped = rng.random(n) < params.drop
        noise = None
    d = dets[~dropped][:, [0, 2, 3, 4, 5, 6]].copy()  # frame, x, y, w, h, score
    m = len(d)
    if noise is None:  # (the draws of the independent preset, in their original order)
        noise = np.stack([rng.normal(0.0, 1.0, m) for _ in range(4)], axis=1)
    else:
        noise = noise[~dropped]
    jy = params.jitter_centre if params.jitter_centre_y is None else params.jitter_centre_y
    jh = params.jitter_size if params.jitter_size_h is None else params.jitter_size_h
    w, h = d[:, 3].copy(), d[:, 4].copy()
    d[:, 1] += noise[:, 0] * params.jitter_centre * w
    d[:, 2] += noise[:, 1] * jy * h
    d[:, 3] = w * np.exp(noise[:, 2] * params.jitter_size)
    d[:, 4] = h * np.exp(noise[:, 3] * jh)
    d[:, 1] += (w - d[:, 3]) / 2  # keep the jittered centre
    d[:, 2] += (h - d[:, 4]) / 2
    frames, counts = np.unique(dets[:, 0], return_counts=True)
    k = rng.poisson(params.fp_fraction * counts)
    parts = [d]
    if k.sum() and len(dets):
        f_fp = np.repeat(frames, k)
        sizes = np.minimum(dets[rng.integers(0, len(dets), len(f_fp)), 4:6], [width, height])
        parts.append(_scattered_boxes(rng, f_fp, sizes, width, height, params.fp_score_mu, params.score_sigma))
    return _detection_rows(np.concatenate(parts), 0.1)
