"""Where STMP weights live and whether a file is the one its model card describes (no torch, no numpy).

``resolve(name)``: a shipped name (``"mot17"``, ``"uavdt"``: ``socialtrack_plugins/weights/stmp_<name>.pt``) or a
path ending in ``.pt`` -> the weights file and its card (the same path with ``.json``). ``read_card(pt, card)``:
both files exist, the card is a JSON object with a ``sha256`` field and the file's sha256 equals it; returns the
card. ``verify(name)``: ``resolve`` + ``read_card``, remembered per (file, size, modification time) of both
files, so that building many configs hashes each file once; a file changed on disk is checked again.

``SocialTrackConfig`` calls ``verify`` when it is built with ``stmp=True``; ``STMP.load`` calls ``read_card``
before it reads the tensors (and refuses non-finite ones, which needs torch). Errors: ``FileNotFoundError`` (a
missing file), ``STMPWeightsError`` (a ``ValueError``: an unreadable card or a sha256 mismatch), ``ValueError``
(a name that is neither shipped nor a ``.pt`` path).
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

WEIGHTS_DIR = Path(__file__).resolve().parents[1] / "weights"
SHIPPED = ("mot17", "uavdt")


class STMPWeightsError(ValueError):
    """A weights file that cannot be trusted: corrupted, not an STMP checkpoint, or not the one its card describes."""


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def resolve(name: Any) -> tuple[Path, Path]:
    """(weights file, card file) of a shipped name or a ``.pt`` path (relative paths: to the working directory)."""
    if not isinstance(name, (str, os.PathLike)) or not str(name):
        raise ValueError(f"STMP weights must be a name ({', '.join(SHIPPED)}) or a .pt path; got {name!r}")
    if str(name) in SHIPPED:
        pt = WEIGHTS_DIR / f"stmp_{name}.pt"
    elif str(name).endswith(".pt"):
        pt = Path(name)
    else:
        raise ValueError(f"unknown STMP weights {str(name)!r}: use one of {SHIPPED} or a path to a .pt file")
    return pt, pt.with_suffix(".json")


def read_card(pt: str | Path, card_path: str | Path) -> dict:
    """The model card of ``pt`` after checking that both files exist and that ``pt``'s sha256 is the card's."""
    pt, card_path = Path(pt), Path(card_path)
    if not pt.is_file():
        raise FileNotFoundError(f"STMP weights file not found: {pt}")
    if not card_path.is_file():
        raise FileNotFoundError(f"STMP model card not found: {card_path} (expected next to {pt.name})")
    try:
        card = json.loads(card_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise STMPWeightsError(f"STMP model card {card_path} is not valid JSON: {exc}") from exc
    if not isinstance(card, dict) or "sha256" not in card:
        raise STMPWeightsError(f"STMP model card {card_path} has no 'sha256' field")
    digest = sha256_file(pt)
    if digest != card["sha256"]:
        raise STMPWeightsError(
            f"STMP weights {pt} do not match their card {card_path.name}: sha256 {digest} != {card['sha256']} "
            "(file corrupted, or card and weights from different runs)"
        )
    return card


_VERIFIED: set[tuple] = set()


def _stat_key(pt: Path, card: Path) -> tuple | None:
    try:
        a, b = pt.stat(), card.stat()
    except OSError:
        return None
    return (str(pt.resolve()), a.st_size, a.st_mtime_ns, str(card.resolve()), b.st_size, b.st_mtime_ns)


def verify(name: Any) -> tuple[Path, Path]:
    """``resolve(name)`` and ``read_card`` of the result (remembered while neither file changes); returns the
    (weights, card) paths."""
    pt, card = resolve(name)
    key = _stat_key(pt, card)
    if key is None or key not in _VERIFIED:
        read_card(pt, card)
        if key is not None and key == _stat_key(pt, card):  # unchanged while it was read
            _VERIFIED.add(key)
    return pt, card
