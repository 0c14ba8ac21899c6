"""Host adapters, one module per host, and the one table that says which module serves which tracker.

``ADAPTERS`` maps each adapter module name to the module prefixes of the host classes it patches; ``adapter_for``
reads it to find the adapter of a tracker instance (``socialtrack_plugins.patch`` dispatches through it). Nothing
here imports a host package: an adapter module is imported only once a tracker of its host is seen.
"""
from __future__ import annotations

from importlib import import_module
from types import ModuleType
from typing import Any

#: adapter module (``socialtrack_plugins.adapters.<name>``) -> the module prefixes of the host classes it patches
ADAPTERS: dict[str, tuple[str, ...]] = {
    "boxmot": ("boxmot.",),
    "ultralytics": ("ultralytics.",),
    "trackers": ("trackers.",),
    "official": ("yolox.tracker.", "tracker."),
}


def adapter_name(tracker: Any) -> str | None:
    """The ``ADAPTERS`` name of the adapter that serves ``tracker``'s class, or None. The class's MRO is read, so a
    subclass of a host class (the adapters' own ``Social<Host>`` classes included) dispatches like its host."""
    for klass in type(tracker).__mro__:
        module = f"{klass.__module__ or ''}."
        for name, prefixes in ADAPTERS.items():
            if module.startswith(prefixes):
                return name
    return None


def adapter_for(tracker: Any) -> ModuleType:
    """The adapter module of ``tracker`` (imported on first use); ``UnsupportedHostError`` for any other object."""
    name = adapter_name(tracker)
    if name is None:
        from ._common import UnsupportedHostError

        supported = ", ".join(ADAPTERS)
        raise UnsupportedHostError(
            f"unknown host tracker {type(tracker).__module__}.{type(tracker).__qualname__}; supported hosts: "
            f"{supported} (boxmot ByteTrack/BotSort, ultralytics BYTETracker/BOTSORT, roboflow trackers "
            "ByteTrackTracker/BoTSORTTracker, official ByteTrack/BoT-SORT)")
    return import_module(f"{__name__}.{name}")
