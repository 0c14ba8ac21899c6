"""Stand-in for BoT-SORT's tracker/gmc.py: methods 'none' and 'file' only (verbose[0] = GMC file path here)."""
import numpy as np


class GMC:
    def __init__(self, method="sparseOptFlow", downscale=2, verbose=None):
        self.method = method
        self.downscale = max(1, int(downscale))
        if method == "file":
            rows = np.loadtxt(verbose[0], ndmin=2)
            self._warps = rows[:, 1:7].reshape(-1, 2, 3)
            self._next = 0
        elif method not in ("none", "None", None):
            raise ValueError(f"stand-in GMC supports 'none' and 'file' only, not {method!r}")

    def apply(self, raw_frame, detections=None):
        if self.method == "file":
            warp = self._warps[self._next].copy()
            self._next += 1
            return warp
        return np.eye(2, 3)
