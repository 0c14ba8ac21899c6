"""Camera motion read from BoT-SORT's precomputed GMC files, for any host tracker.

``FileCMC`` stands in for a host's image-based camera-motion object: ``apply(img, dets)`` ignores the image and
returns the next precomputed 2x3 warp. The boxmot adapter subclasses it into boxmot's ``BaseCMC``; ultralytics'
``BOTSORT`` takes it as ``tracker.gmc`` (it checks ``gmc.method`` and calls ``reset_params``).
"""
from __future__ import annotations

import os

import numpy as np

from socialtrack_plugins.data.mot import read_gmc


class FileCMC:
    """Camera motion read from a BoT-SORT GMC file (``frame a11 a12 a13 a21 a22 a23``, line i = 0-based frame i).

    Indexing follows the official BoT-SORT ``GMC.applyFile`` (``tracker/gmc.py``): one line per ``apply`` call,
    starting at line 0 (the identity) on the tracker's first update. So the k-th update of a sequence uses line
    k-1, which is the 0-based frame index when every frame is fed. If frames are skipped (no detections), call
    ``seek(frame_index_0_based)`` before the update, or feed every frame. Running past the end of the file raises
    ``ValueError``. ``reset()`` (called by the tracker's ``reset()``) rewinds to ``start``.

    ``source`` is a path or an (F, 2, 3) array of warps mapping the previous frame's coordinates into the current's.
    """

    method = "file"  # ultralytics' BOTSORT runs its GMC step only when ``gmc.method`` is set
    grayscale = False
    scale = None

    def __init__(self, source: str | os.PathLike | np.ndarray, *, start: int = 0) -> None:
        if isinstance(source, (str, os.PathLike)):
            warps = read_gmc(source)
            self.path: str | None = str(source)
        else:
            warps = np.asarray(source, dtype=np.float64)
            self.path = None
        if warps.ndim != 3 or warps.shape[1:] != (2, 3) or len(warps) == 0:
            raise ValueError(f"GMC warps must be a non-empty (F, 2, 3) array; got shape {warps.shape}")
        if not np.all(np.isfinite(warps)):
            raise ValueError("GMC warps contain non-finite values")
        if not 0 <= int(start) < len(warps):
            raise ValueError(f"start must be in [0, {len(warps)}); got {start}")
        self.warps = warps
        self.start = int(start)
        self.index = self.start

    def __len__(self) -> int:
        return len(self.warps)

    def seek(self, index: int) -> None:
        """Make the next ``apply`` return line ``index`` (0-based frame index)."""
        if not 0 <= int(index) < len(self.warps):
            raise ValueError(f"GMC index {index} out of range [0, {len(self.warps)})")
        self.index = int(index)

    def check_next(self) -> None:
        """``ValueError`` if no line is left for the next ``apply``: a tracker calls this before its update starts,
        so that running out of warps refuses the frame before any track changes."""
        if self.index >= len(self.warps):
            raise ValueError(f"camera_motion: the warps have {len(self.warps)} lines and this update needs line "
                             f"{self.index}; is it the right sequence / half? (nothing was tracked)")

    def apply(self, img: np.ndarray | None = None, dets: np.ndarray | None = None) -> np.ndarray:
        if self.index >= len(self.warps):
            where = f" ({self.path})" if self.path else ""
            raise ValueError(
                f"GMC file{where} has {len(self.warps)} lines but update #{self.index + 1} asked for line "
                f"{self.index}; is it the right sequence / half?"
            )
        warp = self.warps[self.index].copy()
        self.index += 1
        return warp

    def reset(self) -> None:
        self.index = self.start

    reset_params = reset  # ultralytics' name
