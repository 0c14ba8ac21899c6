"""socialtrack-plugins: the SocialTrack motion models (VACKF, GMCS, STMP) for existing trackers.

Public face (contract): ``VACKF``, ``GMCS``, ``STMP``, ``SocialTrackConfig``, ``patch``.
Names are imported lazily so that ``import socialtrack_plugins`` stays cheap (no torch import) and
never patches anything.

Paper: "SocialTrack: Multi-Object Tracking in Complex Urban Traffic Scenes Inspired by Social Behavior"
(see README for the full citation).
"""
from __future__ import annotations

from importlib import import_module
from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "SocialTrackConfig": ("socialtrack_plugins.config", "SocialTrackConfig"),
    "VACKF": ("socialtrack_plugins.motion.vackf", "VACKF"),
    "GMCS": ("socialtrack_plugins.social.gmcs", "GMCS"),
    "group_motion_compensation": ("socialtrack_plugins.social.gmcs", "group_motion_compensation"),
    "STMP": ("socialtrack_plugins.social.stmp", "STMP"),
    "LowQualityHandler": ("socialtrack_plugins.social.handler", "LowQualityHandler"),
}

__all__ = ["__version__", "patch", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'socialtrack_plugins' has no attribute {name!r}")


def patch(tracker: Any, *, vackf: bool | None = None, gmcs: bool | None = None, stmp: bool | None = None,
          config: Any = None, **options: Any) -> Any:
    """Patch a host tracker instance in place, choosing the adapter from the tracker's class.

    ``config`` is a ``SocialTrackConfig``, a preset name, a dict, a YAML path or None (preset "plus"; "paper" is the
    paper's three modules as its Tables 3/4 ran them); a keyword that is not None overrides the config's toggle of
    that module. A preset runs as the host's adapter declares it for that host (``PRESET_TABLE``, docs/adapters.md);
    any other config runs as given. ``tracker.socialtrack.config`` is what the patched tracker runs. Every other keyword (``adaptive``,
    ``stmp_model``, the host options ``new_track_thresh`` / ``iou`` / ``cmc`` / ``camera_motion``) is forwarded to
    the adapter's ``patch`` unchanged.

    Supported hosts (``socialtrack_plugins.adapters.ADAPTERS``, the one table of them): boxmot 25 ``ByteTrack`` /
    ``BotSort``, ultralytics ``BYTETracker`` / ``BOTSORT``, roboflow trackers ``ByteTrackTracker`` /
    ``BoTSORTTracker``, and the official ByteTrack / BoT-SORT ``BYTETracker`` / ``BoTSORT`` layouts. Anything else
    raises ``UnsupportedHostError`` (a ``TypeError``).
    """
    from socialtrack_plugins.adapters import adapter_for

    return adapter_for(tracker).patch(tracker, vackf=vackf, gmcs=gmcs, stmp=stmp, config=config, **options)
