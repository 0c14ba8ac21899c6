"""The social modules for low-quality tracks (tracks unmatched after the first association).

* ``gmcs.group_motion_compensation`` — Group Motion Compensation Strategy, paper §3.D, Eq. 7-9 (pure numpy
  function; ``GMCS`` is its deprecated old name).
* ``stmp.STMP`` — Spatio-Temporal Memory Prediction, the cascade LSTM of §3.E (weights loading, batched predictor).
* ``history.TrackHistory`` — per-track ring buffer of centres / sizes / velocities (hosts keep none).
* ``handler.LowQualityHandler`` — GMCS, else STMP, else nothing, then a position-only pseudo-update of VACKF
  (Algorithm 1); ``TrackView`` is the small track protocol it needs, ``HandlerStepResult`` what a step did.

Names are imported lazily, so ``import socialtrack_plugins.social`` imports neither torch nor any weights.
"""
from __future__ import annotations

from importlib import import_module
from typing import Any

_LAZY = {
    "group_motion_compensation": "socialtrack_plugins.social.gmcs",
    "GMCS": "socialtrack_plugins.social.gmcs",
    "GMCSResult": "socialtrack_plugins.social.gmcs",
    "TrackHistory": "socialtrack_plugins.social.history",
    "LowQualityHandler": "socialtrack_plugins.social.handler",
    "TrackView": "socialtrack_plugins.social.handler",
    "HandlerStepResult": "socialtrack_plugins.social.handler",
    "STMP": "socialtrack_plugins.social.stmp",
}

__all__ = list(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'socialtrack_plugins.social' has no attribute {name!r}")
