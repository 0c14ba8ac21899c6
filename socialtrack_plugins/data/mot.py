"""MOTChallenge text I/O, the half-split rule, and camera-motion (GMC) files.

Formats (MOTChallenge, 1-based frames):

* ground truth ``gt.txt``: ``frame,id,x,y,w,h,consider_flag,class,visibility`` (MOT17) — UAVDT's
  ``M*_gt.txt`` uses the same first six columns (``frame,id,x,y,w,h,1,1,-1``).
* detections: ``frame,idx,x,y,w,h,score,-1,-1,-1`` (``idx`` is an index within the frame, not an id).
* results written by trackers: ``frame,id,x,y,w,h,score,-1,-1,-1``.
* BoT-SORT GMC files: ``frame_idx a11 a12 a13 a21 a22 a23`` (tab separated), line i = 0-based frame i.

Half split (ByteTrack / BoT-SORT / Deep-OC-SORT convention, verified on the staged data): for a sequence of N
frames the train half is frames ``1 .. N//2 + 1`` and the val half is ``N//2 + 2 .. N``, renumbered from 1
(``new = old - (N//2 + 1)``).
"""
from __future__ import annotations

import configparser
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

MOT17_VAL_SEQUENCES = (
    "MOT17-02-FRCNN",
    "MOT17-04-FRCNN",
    "MOT17-05-FRCNN",
    "MOT17-09-FRCNN",
    "MOT17-10-FRCNN",
    "MOT17-11-FRCNN",
    "MOT17-13-FRCNN",
)


@dataclass(frozen=True)
class SeqInfo:
    name: str
    frame_rate: float
    length: int
    width: int
    height: int


_SEQINFO_KEYS = (("name", str), ("frameRate", float), ("seqLength", int), ("imWidth", int), ("imHeight", int))
"""The ``[Sequence]`` keys every reader needs (TrackEval reads ``seqLength``), with their types."""


def _ini_lines(text: str) -> dict[tuple[str, str | None], int]:
    """``{(section, None): line of its header, (section, key in lower case): line of its first definition}`` of an
    ini text (for error messages; keys are case-insensitive as configparser reads them)."""
    where: dict[tuple[str, str | None], int] = {}
    section = None
    for no, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if s.startswith("[") and s.endswith("]"):
            section = s[1:-1]
            where.setdefault((section, None), no)
        elif section is not None and s and s[0] not in "#;":
            where.setdefault((section, re.split(r"[=:]", s, maxsplit=1)[0].strip().lower()), no)
    return where


def read_seqinfo(path: str | Path) -> SeqInfo:
    """Read a MOTChallenge ``seqinfo.ini`` (the file or its sequence folder).

    Every problem is a ``ValueError`` (``FileNotFoundError`` for a missing file) naming the file and, where there is
    one, the line: not UTF-8, no ``[Sequence]`` section, a duplicate key or section (TrackEval's configparser refuses
    those too), a line that is not ``key=value``, a missing key, a value that is not a number or not > 0."""
    path = Path(path)
    if path.is_dir():
        path = path / "seqinfo.ini"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: missing (seqinfo.ini not found)")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    cp = configparser.ConfigParser(interpolation=None)
    try:
        cp.read_string(text, source=str(path))
    except configparser.DuplicateOptionError as exc:
        raise ValueError(f"{path}:{exc.lineno}: duplicate key {exc.option!r} in [{exc.section}]") from None
    except configparser.DuplicateSectionError as exc:
        raise ValueError(f"{path}:{exc.lineno}: duplicate section [{exc.section}]") from None
    except configparser.MissingSectionHeaderError as exc:
        raise ValueError(f"{path}:{exc.lineno}: {exc.line.strip()!r} comes before any section header (a "
                         "MOTChallenge seqinfo.ini starts with [Sequence])") from None
    except configparser.ParsingError as exc:
        lineno, line = exc.errors[0]
        raise ValueError(f"{path}:{lineno}: {line.strip()!r} is not 'key=value'") from None
    except configparser.Error as exc:
        raise ValueError(f"{path}: {' '.join(str(exc).split())}") from None
    if not cp.has_section("Sequence"):
        raise ValueError(f"{path}: no [Sequence] section (found {cp.sections()}); a MOTChallenge seqinfo.ini holds "
                         f"[Sequence] with {', '.join(k for k, _ in _SEQINFO_KEYS)}")
    where = _ini_lines(text)
    s = cp["Sequence"]
    values = {}
    for key, kind in _SEQINFO_KEYS:
        if key not in s:
            raise ValueError(f"{path}:{where.get(('Sequence', None), 1)}: [Sequence] has no {key} (needs "
                             f"{', '.join(k for k, _ in _SEQINFO_KEYS)})")
        line = where.get(("Sequence", key.lower()), where.get(("Sequence", None), 1))
        raw = s[key].strip()
        if kind is str:
            if not raw:
                raise ValueError(f"{path}:{line}: {key} is empty")
            values[key] = raw
            continue
        try:
            v = kind(raw)
        except ValueError:
            raise ValueError(f"{path}:{line}: {key}={raw!r} is not {'an integer' if kind is int else 'a number'}") \
                from None
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{path}:{line}: {key} must be > 0; got {raw!r}")
        values[key] = v
    return SeqInfo(
        name=values["name"],
        frame_rate=values["frameRate"],
        length=values["seqLength"],
        width=values["imWidth"],
        height=values["imHeight"],
    )


def data_lines(path: str | Path) -> np.ndarray:
    """The 1-based line number of each data row of a MOT text file, as ``np.loadtxt`` counts rows (blank lines and
    ``#`` comments skipped): ``data_lines(path)[i]`` is the line of row ``i`` (for error messages)."""
    out = []
    with open(path, "r", encoding="utf-8", errors="replace") as fh:
        for no, line in enumerate(fh, 1):
            s = line.split("#", 1)[0].strip()
            if s:
                out.append(no)
    return np.asarray(out, dtype=np.int64)


def line_of(path: str | Path, row: int) -> int:
    """The line number of data row ``row`` (0-based) of ``path`` (:func:`data_lines`)."""
    lines = data_lines(path)
    return int(lines[row]) if 0 <= row < len(lines) else row + 1


def _load_csv(path: str | Path, min_cols: int) -> np.ndarray:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"MOT text file not found: {path}")
    if path.stat().st_size == 0:
        return np.zeros((0, min_cols), dtype=np.float64)
    try:
        arr = np.loadtxt(path, delimiter=",", dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{_first_bad_line(path, min_cols) or path}: {exc}") from exc
    if arr.shape[1] < min_cols:
        raise ValueError(f"{path}: expected at least {min_cols} comma-separated columns, got {arr.shape[1]}")
    if not np.isfinite(arr[:, :min_cols]).all():
        bad = int(np.flatnonzero(~np.isfinite(arr[:, :min_cols]).all(axis=1))[0])
        raise ValueError(f"{path}: row {bad + 1} has a non-finite value in its first {min_cols} columns")
    return arr


def _first_bad_line(path: Path, min_cols: int) -> str | None:
    """``"path:line"`` of the first line that is not ``min_cols`` or more comma-separated numbers (for errors)."""
    width = None
    with open(path, "r", encoding="utf-8", errors="replace") as fh:
        for no, line in enumerate(fh, 1):
            if not line.strip():
                continue
            parts = line.strip().split(",")
            try:
                [float(x) for x in parts]
            except ValueError:
                return f"{path}:{no} ({line.strip()[:60]!r} is not comma-separated numbers)"
            if len(parts) < min_cols or (width is not None and len(parts) != width):
                return f"{path}:{no} ({len(parts)} columns; expected {width or min_cols})"
            width = len(parts)
    return None


def read_gt(path: str | Path, *, pedestrians_only: bool = False) -> np.ndarray:
    """Read a ground-truth file as an (M, >=6) float array ``frame,id,x,y,w,h,...``.

    ``pedestrians_only`` keeps MOT17 rows with consider flag 1 and class 1 (the evaluated pedestrians).
    """
    arr = _load_csv(path, 6)
    if pedestrians_only:
        if arr.shape[1] < 8:
            raise ValueError(f"{path}: pedestrians_only needs the MOT17 9-column format")
        arr = arr[(arr[:, 6] == 1) & (arr[:, 7] == 1)]
    return arr


def read_detections(path: str | Path) -> np.ndarray:
    """Read a detection file as an (M, 7) array ``frame, idx, x, y, w, h, score``; every score must lie in [0, 1]
    (a ``ValueError`` naming the file and line otherwise: boxmot fails on such a score mid-run, ultralytics takes it
    silently)."""
    arr = _load_csv(path, 7)[:, :7]
    bad = np.flatnonzero((arr[:, 6] < 0) | (arr[:, 6] > 1))
    if bad.size:
        raise ValueError(f"{path}:{line_of(path, int(bad[0]))}: detection score {arr[bad[0], 6]:g} outside [0, 1]")
    return arr


def val_half_offset(num_frames: int) -> int:
    """Frames of the train half (= the offset subtracted from full-sequence frame numbers for the val half)."""
    return num_frames // 2 + 1


def split_half(rows: np.ndarray, num_frames: int, half: str) -> np.ndarray:
    """Rows of a full-sequence MOT array (column 0 = frame) in one half; the val half is renumbered from 1."""
    off = val_half_offset(num_frames)
    if half == "train_half":
        return rows[rows[:, 0] <= off]
    if half == "val_half":
        out = rows[rows[:, 0] > off].copy()
        out[:, 0] -= off
        return out
    raise ValueError(f"half must be 'train_half' or 'val_half'; got {half!r}")


def iter_frames(dets: np.ndarray, num_frames: int) -> Iterator[tuple[int, np.ndarray]]:
    """Yield ``(frame, rows)`` for frames 1..num_frames (rows may be empty), from an array sorted or not."""
    if len(dets):
        order = np.argsort(dets[:, 0], kind="stable")
        dets = dets[order]
        frames = dets[:, 0].astype(np.int64)
        bounds = np.searchsorted(frames, np.arange(1, num_frames + 2))
    else:
        bounds = np.zeros(num_frames + 1, dtype=np.int64)
    for f in range(1, num_frames + 1):
        yield f, dets[bounds[f - 1] : bounds[f]]


def to_tracker_input(rows: np.ndarray, cls: float = 0.0) -> np.ndarray:
    """Detection rows ``frame,idx,x,y,w,h,score`` -> tracker input (N,6) ``[x1,y1,x2,y2,score,cls]``."""
    out = np.empty((len(rows), 6), dtype=np.float64)
    out[:, 0:2] = rows[:, 2:4]
    out[:, 2:4] = rows[:, 2:4] + rows[:, 4:6]
    out[:, 4] = rows[:, 6]
    out[:, 5] = cls
    return out


def read_gmc(path: str | Path) -> np.ndarray:
    """Read a BoT-SORT GMC file as an (F, 2, 3) array of affine warps; index i = 0-based frame i."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"GMC file not found: {path}")
    arr = np.loadtxt(path, dtype=np.float64, ndmin=2)
    if arr.shape[1] != 7:
        raise ValueError(f"{path}: expected 7 columns 'frame a11 a12 a13 a21 a22 a23', got {arr.shape[1]}")
    frames = arr[:, 0].astype(np.int64)
    out = np.tile(np.eye(2, 3), (int(frames.max()) + 1, 1, 1))
    out[frames] = arr[:, 1:].reshape(-1, 2, 3)
    return out


def write_results(path: str | Path, rows: np.ndarray) -> None:
    """Write tracker results ``frame,id,x,y,w,h,score`` in MOTChallenge format (``-1,-1,-1`` appended)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", encoding="utf-8") as fh:
        for r in rows:
            fh.write(
                f"{int(r[0])},{int(r[1])},{r[2]:.2f},{r[3]:.2f},{r[4]:.2f},{r[5]:.2f},{r[6]:.2f},-1,-1,-1\n"
            )
