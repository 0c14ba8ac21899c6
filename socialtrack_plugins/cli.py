"""The ``socialtrack`` command.

Each sub-command lives beside the code it drives and exposes ``register(subparsers)``, which adds its parser and
sets ``func`` (called with the parsed namespace, returns an exit code). This file only dispatches, so importing it
stays cheap: torch, boxmot and TrackEval are imported by the sub-command that needs them, when it runs.

A user error (a bad argument, path, name or range: argparse's own errors and every ``cmdline.UsageError``) is printed
as one line, ``socialtrack: error: ...``, with exit status 2 and no traceback; Ctrl-C ends with status 130 and one
line; SIGTERM runs the same clean-up and ends with status 143 (``cmdline.sigterm_as_interrupt``). Any other
exception is a bug and keeps its traceback.
"""
from __future__ import annotations

import argparse
import sys
from importlib import import_module
from typing import Sequence

from .cmdline import ArgumentParser, Terminated, UsageError, interrupt_status, sigterm_as_interrupt

# modules whose register(subparsers) adds sub-commands; a module of ours that is absent is skipped, any other
# missing dependency raises
_COMMAND_MODULES = (
    "socialtrack_plugins.evaluation.commands",  # ablation, speed
    "socialtrack_plugins.evaluation.tune_command",  # tune
    "socialtrack_plugins.social.train",  # train-stmp
    "socialtrack_plugins.detector.commands",  # detector train / export
)


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(
        prog="socialtrack",
        description="SocialTrack plug-ins: MOT17 ablation, speed benchmark, tuning, STMP training, SOFEPNet detector.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _COMMAND_MODULES:
        try:
            module = import_module(name)
        except ModuleNotFoundError as exc:  # only our own missing module is tolerated, not a missing dependency
            if exc.name != name:
                raise
            continue
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    with sigterm_as_interrupt():  # SIGTERM runs Ctrl-C's clean-up (pool ended, temporary folders removed)
        try:
            return int(args.func(args) or 0)
        except UsageError as exc:
            print(f"socialtrack: error: {exc}", file=sys.stderr)
            return 2
        except Terminated:
            print("socialtrack: terminated (SIGTERM)", file=sys.stderr)
            return interrupt_status()
        except KeyboardInterrupt:
            print("socialtrack: interrupted", file=sys.stderr)
            return interrupt_status()


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
