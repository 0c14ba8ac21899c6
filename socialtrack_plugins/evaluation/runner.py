"""The protocol runner: one (row, sequence) job = track the sequence, apply the output filter, write the MOTChallenge
result file, score it with TrackEval. Jobs are independent and picklable, so :func:`run_jobs` can spread them over a
process pool; the per-sequence TrackEval results are combined afterwards exactly as TrackEval's Evaluator does.
"""
from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from socialtrack_plugins.cmdline import atomic_path
from socialtrack_plugins.data.mot import iter_frames, to_tracker_input, write_results

from . import trackeval_wrapper as te
from .datasets import SequenceData
from .hosts import Emulation, RowSpec, TrackerRunner
from .protocols import Protocol


@dataclass
class Job:
    host: str
    protocol: Protocol
    row: RowSpec
    seq: SequenceData
    out_dir: Path
    """Results go to ``out_dir/<tracker_name>/data/<seq>.txt`` (TrackEval's layout)."""
    tracker_name: str
    config: Any = None
    emulation: Emulation = field(default_factory=Emulation)
    evaluate: bool = True
    keep_tracks: bool = False
    """Return the written rows."""
    switch_events: bool = True
    """Also extract the identity-switch events (:mod:`idsw`) in the worker."""

    @property
    def result_path(self) -> Path:
        """The job's result file, ``out_dir/<tracker_name>/data/<seq>.txt``."""
        return Path(self.out_dir) / self.tracker_name / "data" / f"{self.seq.name}.txt"


@dataclass
class JobResult:
    tracker_name: str
    row_key: str
    seq: str
    frames: int
    updates: int
    seconds: float
    """Time spent inside the tracker's ``update`` calls (tracker-only)."""
    rows: int
    metrics: dict | None
    """TrackEval raw per-sequence results (HOTA/CLEAR/Identity) or None when not evaluated."""
    stats: dict | None = None
    """``tracker.socialtrack.stats`` of a patched tracker (how often GMCS / STMP fired)."""
    tracks: np.ndarray | None = None
    result_file: str = ""
    wall_seconds: float = 0.0
    trace: dict | None = None
    """``{"gmcs" | "stmp": (frames, track ids)}`` of a patched tracker's pseudo-updates."""
    switches: dict | None = None
    """:func:`idsw.switch_events` of the written result file (when the job asked for it)."""
    config: dict | None = None
    """The ``SocialTrackConfig`` the patched tracker ran (``tracker.socialtrack.config``), as a dict."""


def _drop_ignored(tlwh: np.ndarray, frame: int, regions: np.ndarray | None) -> np.ndarray:
    """Mask of boxes kept: a box whose centre lies inside an ignore region of this frame is dropped (UAVDT)."""
    keep = np.ones(len(tlwh), dtype=bool)
    if regions is None or not len(regions) or not len(tlwh):
        return keep
    r = regions[regions[:, 0] == frame]
    if not len(r):
        return keep
    cx = tlwh[:, 0] + tlwh[:, 2] / 2
    cy = tlwh[:, 1] + tlwh[:, 3] / 2
    inside = (
        (cx[:, None] >= r[None, :, 1])
        & (cx[:, None] <= r[None, :, 1] + r[None, :, 3])
        & (cy[:, None] >= r[None, :, 2])
        & (cy[:, None] <= r[None, :, 2] + r[None, :, 4])
    )
    return ~inside.any(axis=1)


def _one_blas_thread():
    """BLAS limited to one thread while tracking (the pool already uses every core), when threadpoolctl exists."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # optional: without it BLAS keeps its own default
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def track_sequence(job: Job) -> tuple[np.ndarray, TrackerRunner, int]:
    """Run the tracker of ``job`` over its sequence; returns (rows ``frame,id,x,y,w,h,score``, runner, frames)."""
    with _one_blas_thread():
        return _track_sequence(job)


def _track_sequence(job: Job) -> tuple[np.ndarray, TrackerRunner, int]:
    import logging

    import torch

    torch.set_num_threads(1)
    if job.host == "boxmot":
        # importing boxmot's tracker modules (re)configures the "boxmot" logger at INFO; quieten it afterwards
        import boxmot.trackers.box.botsort.tracker  # noqa: F401
        import boxmot.trackers.box.bytetrack.tracker  # noqa: F401

        logging.getLogger("boxmot").setLevel(logging.WARNING)  # one INFO line per tracker construction otherwise
    seq = job.seq
    runner = TrackerRunner(job.host, job.protocol, seq, job.row, config=job.config, emulation=job.emulation)
    logging.getLogger("boxmot").setLevel(logging.WARNING)  # boxmot may configure its logger lazily on first use
    chunks = []
    for frame, rows in iter_frames(seq.detections, seq.length):
        if not len(rows) and job.protocol.skip_empty_frames:
            continue
        tlwh, ids, scores = runner.step(frame, to_tracker_input(rows))
        keep = job.protocol.filter_output(tlwh) & _drop_ignored(tlwh, frame, seq.ignore_regions)
        if keep.any():
            k = int(keep.sum())
            chunks.append(np.column_stack([np.full(k, frame), ids[keep], tlwh[keep], scores[keep]]))
    out = np.concatenate(chunks) if chunks else np.zeros((0, 7))
    return out, runner, seq.length


OFFLINE_MAX_GAP = 20
"""Frames: gaps of at most this many missing frames are filled in offline rows (ByteTrack's MOT17 setting)."""


def run_job(job: Job) -> JobResult:
    t0 = time.perf_counter()
    rows, runner, frames = track_sequence(job)
    if job.row.postprocess is not None:
        from socialtrack_plugins.postprocess import interpolate

        rows = interpolate(rows, max_gap=OFFLINE_MAX_GAP, method=job.row.postprocess) if len(rows) else rows
    res_file = job.result_path
    with atomic_path(res_file) as tmp:  # whole or not at all: an interrupted job leaves no truncated file
        write_results(tmp, rows)
    metrics = switches = None
    if job.evaluate:
        metrics = te.evaluate_sequence(job.seq.gt_folder, job.out_dir, job.tracker_name, job.seq.name, job.seq.length,
                                       benchmark=job.seq.benchmark)
        if job.switch_events:
            from .idsw import switch_events

            switches = switch_events(job.seq.gt_folder, job.out_dir, job.tracker_name, job.seq.name, job.seq.length,
                                     benchmark=job.seq.benchmark)
    return JobResult(
        tracker_name=job.tracker_name,
        row_key=job.row.key,
        seq=job.seq.name,
        frames=frames,
        updates=runner.calls,
        seconds=runner.elapsed,
        rows=len(rows),
        metrics=metrics,
        stats=runner.stats(),
        tracks=rows if job.keep_tracks else None,
        result_file=str(res_file),
        wall_seconds=time.perf_counter() - t0,
        trace=runner.trace(),
        switches=switches,
        config=runner.effective_config(),
    )


def _default_workers() -> int:
    return max(1, min(2, os.cpu_count() or 1))


def _terminate_pool(pool: ProcessPoolExecutor, timeout: float = 1.0) -> None:
    """Cancel the pending jobs and end the worker processes at once (SIGTERM, then SIGKILL after ``timeout`` s).

    ``ProcessPoolExecutor.shutdown`` alone waits for the running jobs to finish, and a worker that gets the
    terminal's SIGINT only abandons its current job and takes the next one."""
    procs = list((getattr(pool, "_processes", None) or {}).values())  # the executor's worker processes
    pool.shutdown(wait=False, cancel_futures=True)
    end_processes(procs, timeout)


def end_processes(procs, timeout: float = 1.0) -> None:
    """End ``multiprocessing`` processes for good before returning: SIGTERM, then SIGKILL for any still alive
    after ``timeout`` s (a process that is stopped, or busy in C code that holds off SIGTERM, acts only on SIGKILL),
    each reaped. Processes never started are skipped. Used on Ctrl-C / SIGTERM by the pool here and by ``tune``."""
    procs = [p for p in procs if p.pid is not None]
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    deadline = time.monotonic() + timeout
    for proc in procs:
        proc.join(max(0.0, deadline - time.monotonic()))
        if proc.is_alive():
            proc.kill()
            proc.join()


def run_jobs(jobs: Sequence[Job], *, workers: int | None = None, progress: bool = True,
             desc: str = "ablation") -> list[JobResult]:
    """Run jobs, in a process pool when ``workers > 1``; results in the jobs' order.

    The longest jobs are submitted first (by detection count) so the pool drains evenly. An exception in the
    parent (Ctrl-C) or in a job ends the worker processes at once and is re-raised.
    """
    workers = _default_workers() if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"workers must be >= 1; got {workers}")
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), desc=desc, unit="job", dynamic_ncols=True)
    results: list[JobResult | None] = [None] * len(jobs)
    order = sorted(range(len(jobs)), key=lambda i: -len(jobs[i].seq.detections))
    try:
        if workers == 1:
            for i in order:
                results[i] = run_job(jobs[i])
                if bar is not None:
                    bar.set_postfix_str(f"{jobs[i].tracker_name} {jobs[i].seq.name}", refresh=False)
                    bar.update()
        else:
            import multiprocessing as mp

            ctx = mp.get_context("spawn")  # no fork of a parent holding torch threads
            pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
            try:
                futs = {pool.submit(run_job, jobs[i]): i for i in order}
                for fut in as_completed(futs):
                    i = futs[fut]
                    results[i] = fut.result()
                    if bar is not None:
                        bar.set_postfix_str(f"{jobs[i].tracker_name} {jobs[i].seq.name}", refresh=False)
                        bar.update()
            except BaseException:  # Ctrl-C or a failed job: stop the workers now, not after their current jobs
                _terminate_pool(pool)
                raise
            pool.shutdown(wait=True)
    finally:
        if bar is not None:
            bar.close()
    return [r for r in results if r is not None]


@dataclass
class RowResult:
    tracker_name: str
    row: RowSpec
    summary: dict[str, float]
    per_seq: dict[str, dict[str, float]]
    fps: float
    frames: int
    seconds: float
    stats: dict[str, int] | None
    per_seq_stats: dict[str, dict] = field(default_factory=dict)
    config: dict | None = None
    """The ``SocialTrackConfig`` the row's patched trackers ran (the same on every sequence), as a dict."""


def aggregate(results: Iterable[JobResult], rows: Sequence[RowSpec]) -> list[RowResult]:
    """Combine the per-sequence TrackEval results of each row (TrackEval's own combination) + speed + stats."""
    by_row: dict[str, list[JobResult]] = {}
    for r in results:
        by_row.setdefault(r.row_key, []).append(r)
    out = []
    for row in rows:
        rs = by_row.get(row.key, [])
        if not rs:
            continue
        raw = {r.seq: r.metrics for r in rs if r.metrics is not None}
        summary = te.summarize(te.combine_sequences(raw)) if raw else {}
        per_seq = {s: te.summarize(m) for s, m in sorted(raw.items())}
        frames = sum(r.updates for r in rs)
        seconds = sum(r.seconds for r in rs)
        stats = None
        per_seq_stats = {}
        for r in rs:
            if r.stats:
                per_seq_stats[r.seq] = r.stats
                stats = stats or {}
                for k, v in r.stats.items():
                    if isinstance(v, (int, float, np.integer, np.floating)):
                        stats[k] = stats.get(k, 0) + v
        out.append(RowResult(
            tracker_name=rs[0].tracker_name, row=row, summary=summary, per_seq=per_seq,
            fps=frames / seconds if seconds > 0 else float("nan"), frames=frames, seconds=seconds,
            stats=stats, per_seq_stats=dict(sorted(per_seq_stats.items())), config=rs[0].config,
        ))
    return out


def make_jobs(host: str, protocol: Protocol, rows: Sequence[RowSpec], seqs: Sequence[SequenceData], out_dir: Path,
              *, config_for: Callable[[RowSpec], Any] | None = None, emulation: Emulation | None = None,
              prefix: str = "", keep_tracks: bool = False) -> list[Job]:
    jobs = []
    for row in rows:
        name = f"{prefix}{host}-{protocol.name}-{row.key}"
        cfg = config_for(row) if config_for is not None else None
        for seq in seqs:
            jobs.append(Job(host=host, protocol=protocol, row=row, seq=seq, out_dir=Path(out_dir), tracker_name=name,
                            config=cfg, emulation=emulation or Emulation(), keep_tracks=keep_tracks))
    return jobs


def make_peer_jobs(rows: Sequence[RowSpec], protocol: Protocol, seqs: Sequence[SequenceData], out_dir: Path, *,
                   prefix: str = "peers-", keep_tracks: bool = False) -> list[Job]:
    """Jobs of boxmot peer rows (``RowSpec.peer``; ``ablation.peer_rows``), whatever the host: the peer tracker at
    boxmot's defaults on the same detections; ``protocol`` gives only the output filter and the skipping of frames
    without detections (its tracker thresholds and camera motion are not used). Named
    ``<prefix><protocol.name>-<row.key>``."""
    import dataclasses

    proto = dataclasses.replace(protocol, camera_motion=False)
    jobs = []
    for row in rows:
        if row.peer is None:
            raise ValueError(f"row {row.key!r} is not a peer row")
        for seq in seqs:
            jobs.append(Job(host="boxmot", protocol=proto, row=row, seq=seq, out_dir=Path(out_dir),
                            tracker_name=f"{prefix}{protocol.name}-{row.key}", keep_tracks=keep_tracks))
    return jobs
