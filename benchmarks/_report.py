"""What the Markdown-writing benchmark scripts share: the ``--out`` / ``--exist-ok`` options, checked before any
work (``socialtrack_plugins.cmdline.check_out_file``: a ``.md`` file, a writable folder, not replaced without
``--exist-ok``), the stamp's head (command, commit, date, machine, Python), and writing the report.

The scripts run as ``python benchmarks/<name>.py``, so this folder is on their import path.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_out_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default=None, help="write the Markdown report here (.md); printed either way")
    parser.add_argument("--exist-ok", action="store_true", help="replace an existing --out")


def check_out(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse a bad ``--out`` through the parser (exit 2) before any work starts."""
    from socialtrack_plugins.cmdline import UsageError, check_out_file

    if args.out is not None:
        try:
            check_out_file(args.out, ".md", exist_ok=args.exist_ok)
        except UsageError as exc:
            parser.error(str(exc))


def stamp_lines(script: str, argv: list[str] | None, prov: dict) -> tuple[str, str]:
    """The stamp's ``- command: ...`` line and the head of its ``- commit ...`` line (commit, uncommitted changes,
    date, machine, Python), which the caller extends with its versions."""
    args = " ".join(argv if argv is not None else sys.argv[1:])
    dirty = " (uncommitted changes)" if prov["dirty"] else ""
    return (f"- command: `python benchmarks/{script} {args}`",
            f"- commit {prov['commit']}{dirty}, {prov['date_utc']} UTC, {prov['machine']}, Python {prov['python']}")


def emit(text: str, out: str | None) -> None:
    """Print the report and, with ``out``, write it there."""
    print(text)
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(text)
