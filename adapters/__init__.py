"""Host adapters, one module per host, and the one table that says which module serves which tracker.

``ADAPTERS`` maps each adapter module name to the module prefixes of the host classes it patches; ``adapter_for``
reads it to find the adapter of a tracker instance (``socialtrack_plugins.patch`` dispatches through it). Nothing
here imports a host package: an adapter module is imported only once a tracker of its host is seen (or when
``preset_table_markdown`` reads every adapter's ``PRESET_TABLE``, for docs/adapters.md).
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


def _describe(settings: dict) -> str:
    """One table cell: the settings an adapter's ``PRESET_TABLE`` puts over a preset, by their building blocks."""
    from ._common import HOST_ASSOCIATION, HOST_MOTION, HOST_TRACKING

    if not settings:
        return "as `config.PRESETS`"
    if settings == HOST_TRACKING:
        return "the host's own tracking"
    parts, rest = [], dict(settings)
    for block, words in ((HOST_MOTION, "host motion"), (HOST_ASSOCIATION, "host association")):
        if all(rest.get(k) == v for k, v in block.items()):
            parts.append(words)
            for k in block:
                rest.pop(k)
    parts += [f"`{k}={v:.6g}`" if isinstance(v, float) else f"`{k}={v}`" for k, v in rest.items()]
    return "; ".join(parts)


def preset_table_markdown() -> str:
    """The host x preset table of docs/adapters.md, from every adapter's ``PRESET_TABLE`` (imports every host)."""
    lines = ["| host | camera motion | plus | crossing |", "|---|---|---|---|"]
    for name in ADAPTERS:
        table = import_module(f"{__name__}.{name}").PRESET_TABLE
        for (host, cmc), by_preset in table.items():
            lines.append(f"| {host} | {'yes' if cmc else 'no'} | {_describe(dict(by_preset.get('plus', {})))} | "
                         f"{_describe(dict(by_preset.get('crossing', {})))} |")
    return "\n".join(lines)
