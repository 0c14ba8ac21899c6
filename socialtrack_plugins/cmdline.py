"""What the ``socialtrack`` sub-commands share: user errors, argument types, output locations.

* :class:`UsageError`: an error in what the user gave (an argument, a path, a name, a range). ``socialtrack`` prints
  it as one line, ``socialtrack: error: ...``, and exits with status 2, without a traceback; any other exception keeps
  its traceback. :func:`user_input` turns the ``ValueError`` / ``OSError`` / YAML errors raised while a command checks
  its arguments and loads its data (before any job runs) into ``UsageError``.
* argparse types: :func:`positive_int`, :func:`non_negative_int`, :func:`unit_float`, :func:`non_negative_float`.
* output locations. By default every command that writes results writes them into a fresh run folder under the
  current directory, ``runs/<task>/exp``, ``exp2``, ... (ultralytics' convention, :func:`fresh_run_dir`). An
  explicit ``--out`` is checked before any work starts (:func:`check_out_dir`, :func:`check_out_file`): it must be
  of the right kind (a folder, or a file with the right suffix), its parent must be a writable folder, and results
  already there are replaced only with ``--exist-ok``. A folder a run writes into is held for it
  (:func:`reserve_dir`: a lock file made with ``O_EXCL``), so two runs naming the same folder cannot both start.
* signals: :func:`sigterm_as_interrupt` turns SIGTERM (``timeout``, a scheduler) into :class:`Terminated`, a
  ``KeyboardInterrupt``, so every clean-up that Ctrl-C runs (ending the worker pool, removing temporary folders)
  runs too; :func:`interrupt_status` is the exit status, 130 after Ctrl-C, 143 after SIGTERM.
* whole files: :func:`atomic_path` / :func:`atomic_write_text` write a result under a temporary name in the same
  folder and ``os.replace`` it, so an interrupted write leaves the earlier file or none, never a truncated one.
"""
from __future__ import annotations

import argparse
import contextlib
import math
import os
import secrets
import signal
import socket
import threading
from pathlib import Path
from typing import Iterator, Sequence

__all__ = [
    "UsageError",
    "user_input",
    "ArgumentParser",
    "positive_int",
    "non_negative_int",
    "unit_float",
    "non_negative_float",
    "fresh_run_dir",
    "check_out_dir",
    "check_out_file",
    "out_dir_or_fresh",
    "reserve_dir",
    "LOCK_NAME",
    "Terminated",
    "sigterm_as_interrupt",
    "interrupt_status",
    "atomic_path",
    "atomic_write_text",
    "remove_partial_files",
]

RUNS = Path("runs")
"""Run folders go under ``./runs`` (relative to the current directory)."""


class UsageError(ValueError):
    """Bad user input to a ``socialtrack`` command; printed as ``socialtrack: error: <message>``, exit status 2."""


def _user_error_types() -> tuple[type[BaseException], ...]:
    types: list[type[BaseException]] = [ValueError, OSError]
    try:
        import yaml
    except ImportError:  # pragma: no cover - pyyaml is a dependency
        pass
    else:
        types.append(yaml.YAMLError)
    return tuple(types)


@contextlib.contextmanager
def user_input() -> Iterator[None]:
    """Inside this block (argument checks, data and config loading: nothing has run yet) a ``ValueError``,
    ``OSError`` (file not found, not a folder, permission) or YAML error is the user's input being wrong: it is
    re-raised as :class:`UsageError` with the same message."""
    try:
        yield
    except UsageError:
        raise
    except _user_error_types() as exc:
        raise UsageError(" ".join(str(exc).split()) or type(exc).__name__) from exc


class ArgumentParser(argparse.ArgumentParser):
    """argparse with errors as one line, ``socialtrack: error: <message> (see '<prog> --help')``, exit status 2."""

    def error(self, message: str):  # noqa: D102 - argparse's hook
        self.exit(2, f"socialtrack: error: {message} (see '{self.prog} --help')\n")


# ---- argparse types ------------------------------------------------------------------------------------------------
def _number(text: str, kind: type, low: float, high: float | None = None):
    """``kind(text)``, finite and in ``[low, high]``, else argparse's ``ArgumentTypeError`` saying why."""
    try:
        v = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected {'an integer' if kind is int else 'a number'}; got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number; got {text!r}")
    if v < low or (high is not None and v > high):
        raise argparse.ArgumentTypeError(f"must be {f'in [{low:g}, {high:g}]' if high is not None else f'>= {low:g}'}"
                                         f"; got {v:g}")
    return v


def positive_int(text: str) -> int:
    """An integer >= 1 (counts: frames, workers, repeats, trials, epochs)."""
    return _number(text, int, 1)


def non_negative_int(text: str) -> int:
    """An integer >= 0 (0 meaning "none" or "all", as the option's help says)."""
    return _number(text, int, 0)


def unit_float(text: str) -> float:
    """A finite number in [0, 1] (score and IoU thresholds)."""
    return _number(text, float, 0.0, 1.0)


def non_negative_float(text: str) -> float:
    """A finite number >= 0 (areas, rates)."""
    return _number(text, float, 0.0)


# ---- output locations ----------------------------------------------------------------------------------------------
def fresh_run_dir(base: str | Path, name: str = "exp") -> Path:
    """``base/exp``, else ``base/exp2``, ``exp3``, ... (the first that does not exist), created."""
    base = Path(base)
    base.mkdir(parents=True, exist_ok=True)
    i = 1
    while True:
        path = base / (name if i == 1 else f"{name}{i}")
        try:
            path.mkdir()
            return path
        except FileExistsError:
            i += 1


def _check_parent(path: Path, flag: str) -> None:
    """The nearest existing ancestor of ``path`` is a folder this process can write into."""
    anc = path.absolute().parent
    while not anc.exists():
        anc = anc.parent
    if not anc.is_dir():
        raise UsageError(f"{flag} {path}: {anc} is a file, not a folder")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise UsageError(f"{flag} {path}: cannot write into {anc}")


def check_out_dir(out: str | Path | None, files: Sequence[str] = (), *, exist_ok: bool = False,
                  flag: str = "--out", task: str | None = None) -> Path | None:
    """Check an output *folder* before any work: ``None`` (the default: a fresh run folder later) passes; a path must
    not be an existing file, its parent must be writable, and none of ``files`` may exist in it unless ``exist_ok``.
    Returns the path (not created)."""
    if out is None:
        return None
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{flag} {path}: is a file; {flag} names a folder")
    _check_parent(path, flag)
    if path.is_dir() and not exist_ok:
        present = [f for f in files if (path / f).exists()]
        if present:
            fresh = f", or leave {flag} out to write a fresh {RUNS / task}/expN" if task else ""
            raise UsageError(f"{flag} {path} already holds {', '.join(present)}: pass --exist-ok to replace "
                             f"them{fresh}")
    return path


def check_out_file(out: str | Path, suffix: str, *, companions: Sequence[str] = (), exist_ok: bool = False,
                   flag: str = "--out") -> Path:
    """Check an output *file* before any work: it must end in ``suffix``, not be a folder, have a writable parent,
    and neither it nor its ``companions`` (the same path with these suffixes, e.g. a model card ``.json``) may exist
    unless ``exist_ok``. Returns the path (nothing created)."""
    path = Path(out)
    if path.is_dir():
        raise UsageError(f"{flag} {path}: is a folder; {flag} names a {suffix} file")
    if path.suffix != suffix:
        raise UsageError(f"{flag} {path}: must end in {suffix}")
    _check_parent(path, flag)
    if not exist_ok:
        present = [p for p in [path, *(path.with_suffix(s) for s in companions)] if p.exists()]
        if present:
            raise UsageError(f"{flag} {path}: {', '.join(str(p) for p in present)} already exist(s); pass --exist-ok "
                             "to replace")
    return path


def out_dir_or_fresh(checked: Path | None, task: str) -> Path:
    """The folder to write into: ``checked`` (from :func:`check_out_dir`), created, or a fresh ``runs/<task>/expN``."""
    if checked is None:
        return fresh_run_dir(RUNS / task)
    checked.mkdir(parents=True, exist_ok=True)
    return checked


# ---- signals -------------------------------------------------------------------------------------------------------
EXIT_INTERRUPTED = 130
"""Exit status after Ctrl-C (128 + SIGINT)."""
EXIT_TERMINATED = 143
"""Exit status after SIGTERM (128 + SIGTERM)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived (under :func:`sigterm_as_interrupt`). A ``KeyboardInterrupt``, so that every ``except
    KeyboardInterrupt`` / ``finally`` that ends worker processes and removes temporary folders on Ctrl-C does the
    same here; the command then exits with :data:`EXIT_TERMINATED`."""


_terminated = False


def _on_sigterm(signum, frame):  # noqa: ARG001 - signal handler signature
    global _terminated
    if _terminated:  # a repeated SIGTERM while the first one's clean-up runs: let that clean-up finish
        return
    _terminated = True
    raise Terminated(f"signal {signum} (SIGTERM)")


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While inside, SIGTERM raises :class:`Terminated` in the main thread (once: further SIGTERMs are ignored
    until the block is left, so the clean-up is not cut short; SIGKILL still ends the process). The previous
    handler is restored on exit. Outside the main thread this does nothing (Python delivers signals there only).

    Spawned worker processes start with SIGTERM at its default action, so the pool can still end them with it."""
    global _terminated
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    _terminated = False
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
        _terminated = False


def interrupt_status() -> int:
    """The exit status of an interrupted command: 143 when SIGTERM ended it, else 130 (Ctrl-C)."""
    return EXIT_TERMINATED if _terminated else EXIT_INTERRUPTED


# ---- whole files ---------------------------------------------------------------------------------------------------
PARTIAL = ".partial"
"""Marks the temporary name of a file being written (:func:`atomic_path`): ``.<name>.<random>.partial<suffix>``."""


@contextlib.contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """Write ``target`` whole or not at all: yields a fresh temporary path in the same folder (created empty, with
    ``target``'s suffix so that writers choosing a format by it, e.g. ``savefig``, still do), to be written by the
    caller; when the block ends normally the file is flushed to disk and moved onto ``target`` with ``os.replace``
    (atomic within a file system), else it is removed and ``target`` keeps what it held before (or stays absent).
    The folder is created if needed; the file gets the permissions ``open()`` would give it (``0o666`` less the
    umask). A process killed mid-write leaves only the temporary name (see :func:`remove_partial_files`)."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    while True:
        tmp = target.with_name(f".{target.name}.{secrets.token_hex(4)}{PARTIAL}{target.suffix}")
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            break
        except FileExistsError:  # pragma: no cover - a random name already taken
            continue
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def atomic_write_text(target: str | Path, text: str, encoding: str = "utf-8") -> None:
    """``Path(target).write_text(text)``, whole or not at all (:func:`atomic_path`)."""
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding=encoding)


def remove_partial_files(folder: str | Path) -> list[Path]:
    """Remove the temporary files :func:`atomic_path` left in ``folder`` (not below it) when their writer was
    killed; returns them. Call it only on a folder no other run writes into (one held with :func:`reserve_dir`)."""
    removed = []
    for p in Path(folder).glob(f".*{PARTIAL}*"):
        if p.is_file():
            with contextlib.suppress(OSError):
                p.unlink()
                removed.append(p)
    return removed


# ---- one run per folder --------------------------------------------------------------------------------------------
LOCK_NAME = ".socialtrack-run.lock"
"""The file that marks a folder as held by a running ``socialtrack`` command (:func:`reserve_dir`)."""


def _lock_holder(lock: Path) -> str:
    """Who holds ``lock``, as its file says (``pid N on HOST``), and whether that process is gone."""
    try:
        words = lock.read_text().split()
    except OSError:
        return "holder unknown"
    text = " ".join(words[:4]) or "holder unknown"
    if len(words) >= 4 and words[0] == "pid" and words[2] == "on" and words[3] == socket.gethostname():
        try:
            os.kill(int(words[1]), 0)
        except ProcessLookupError:
            text += ", no longer running"
        except (PermissionError, ValueError):
            pass
    return text


@contextlib.contextmanager
def reserve_dir(path: str | Path, *, flag: str = "--out", files: Sequence[str] = (), exist_ok: bool = False,
                task: str | None = None) -> Iterator[Path]:
    """Hold the folder ``path`` for this run while the block runs: it is created if needed and marked by
    :data:`LOCK_NAME`, made with ``O_CREAT | O_EXCL`` so that of two runs naming the same folder at once exactly one
    gets it; the other is refused (:class:`UsageError`, naming the holder). Under the hold, ``files`` are checked
    again as :func:`check_out_dir` does (present ones refused unless ``exist_ok``), so no run can pass that check
    while another one is about to write them. On exit the lock is removed, and the folders created here are removed
    again if they are empty (an interrupted run leaves no empty output folder). A run killed with SIGKILL leaves its
    lock behind: the refusal then says that its holder is no longer running and names the file to remove."""
    path = Path(path)
    made = []
    anc = path
    while not anc.exists():
        made.append(anc)
        anc = anc.parent
    path.mkdir(parents=True, exist_ok=True)
    lock = path / LOCK_NAME
    try:
        try:
            fd = os.open(lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            raise UsageError(f"{flag} {path} is in use by another socialtrack run ({_lock_holder(lock)}): wait for "
                             f"it or name another folder (if no run uses it, remove {lock})") from None
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(f"pid {os.getpid()} on {socket.gethostname()}\n")
            check_out_dir(path, files, exist_ok=exist_ok, flag=flag, task=task)
            yield path
        finally:
            with contextlib.suppress(OSError):
                lock.unlink()
    finally:
        for d in made:  # innermost first
            try:
                d.rmdir()
            except OSError:  # not empty (results written), or already gone
                break
