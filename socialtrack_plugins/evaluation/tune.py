"""``socialtrack tune``: choose ``SocialTrackConfig`` values on training data with Optuna.

A study samples configurations from a *search space* (a YAML over ``SocialTrackConfig`` fields), runs the patched
host tracker on one or more datasets with each, scores the output with TrackEval and optimises one metric
aggregated over the datasets (``AGGREGATES``): ``mean``, the mean of the metric (so a setting that only helps one
dataset does not win), or ``worst``, the worst dataset's change against the unpatched host (so a setting that
loses on any dataset does not win either: the value is below zero as long as one dataset is below its baseline).

Search-space YAML::

    fixed:                      # SocialTrackConfig fields held at a value in every trial (optional)
      stmp: false
    params:                     # fields sampled per trial
      vackf: {type: bool}
      std_weight_acceleration: {type: float, low: 1.0e-4, high: 1.0e-2, log: true, when: vackf}
      gmcs_similarity_threshold: {type: float, low: 0.1, high: 2.0, when: gmcs}
      lowq_max_missed: {type: int, low: 0, high: 30}
      stmp_weights: {type: categorical, choices: [mot17, uavdt], when: stmp}

``type`` is ``bool``, ``float`` (``low``, ``high``, optional ``log``, ``step``), ``int`` (``low``, ``high``, optional
``step``) or ``categorical`` (``choices``). ``when: FIELD`` makes a parameter conditional: it is sampled only in
trials where the boolean field ``FIELD`` (a module toggle, sampled or fixed) is true, and otherwise keeps the base
value. ``unit`` and ``note`` keys are free text for the reader. A space is checked against ``SocialTrackConfig``
before any trial runs (unknown fields, wrong types, empty ranges, values the config refuses): the error names the
field.

Storage: an SQLite file (``sqlite:///DIR/study.db``, the default), an Optuna journal file (``journal:PATH``, safe
for several processes of one machine), or a database server's SQLAlchemy URL (``postgresql+psycopg://...``, the
``tune-pg`` extra) for several machines working on one study. Re-running with the same storage and study name resumes
it and adds ``--trials`` new trials; a resume on other data, another base configuration or another search space is
refused, naming what differs (the study records them when it is created; the data by a fingerprint of its
sequences, so another machine may hold it under another path).

Several processes on one study, on one machine or many:

- Trial 0 of a new study is the base configuration, so ``tune.md`` can compare the best trial with it; it runs once
  per study, queued again only while no base trial has finished, waits or runs.
- A process does not evaluate a configuration that a finished or running trial of the study already has: such a trial
  is marked FAIL with the user attribute ``repeats`` and does not count towards ``--trials``
  (:func:`repeated_trial`). The TPE sampler runs with ``constant_liar``, so that processes sampling at the same time
  steer away from each other's running trials; a resumed study's processes draw fresh seeds (:func:`sampler_seed`).
- A trial left RUNNING by a process that died is failed and its configuration queued again: by the next process to
  start on the study on the same machine (the trial records its machine and process id), and, on an RDB storage
  (SQLite, a server), by any process on any machine once the trial's heartbeat (every ``heartbeat_s`` seconds) is
  ``2 * heartbeat_s`` old.
- Any process can write ``best.yaml`` and ``tune.md`` from the shared study (:func:`write_outputs`, ``--report``).
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from socialtrack_plugins.config import SocialTrackConfig

__all__ = [
    "AGGREGATES",
    "HEARTBEAT_S",
    "MAX_REPEATS",
    "OBJECTIVES",
    "ParamSpec",
    "RepeatedConfiguration",
    "SearchSpace",
    "TuneResult",
    "check_same_study",
    "default_space_path",
    "describe_storage",
    "existing_study",
    "hide_password",
    "open_study",
    "optuna_storage",
    "repeated_trial",
    "resolve_storage",
    "run_study",
    "sampler_seed",
    "study_definition",
    "study_names",
    "study_result",
    "write_outputs",
]

OBJECTIVES = ("HOTA", "IDF1", "MOTA", "AssA", "DetA", "IDSW")
"""Metrics a study can optimise (``IDSW`` is minimised, every other one maximised)."""

AGGREGATES = ("mean", "worst")
"""How a trial's per-dataset metric becomes one value: ``mean`` over the datasets, or ``worst``: the least favourable
per-dataset change against the unpatched host (``min`` of metric - baseline; for ``IDSW`` the ``max``)."""

_TYPES = ("bool", "float", "int", "categorical")
_SPEC_KEYS = {"type", "low", "high", "log", "step", "choices", "when", "unit", "note"}


def default_space_path() -> Path:
    """The shipped default search space (``socialtrack_plugins/configs/tune_space.yaml``)."""
    return Path(__file__).resolve().parents[1] / "configs" / "tune_space.yaml"


# ------------------------------------------------------------------------------------------------------------------
# search space
# ------------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ParamSpec:
    """One sampled ``SocialTrackConfig`` field."""

    name: str
    type: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    step: float | None = None
    choices: tuple = ()
    when: str | None = None

    def suggest(self, trial) -> Any:
        if self.type == "bool":
            return bool(trial.suggest_categorical(self.name, [False, True]))
        if self.type == "categorical":
            return trial.suggest_categorical(self.name, list(self.choices))
        if self.type == "int":
            return int(trial.suggest_int(self.name, int(self.low), int(self.high), step=int(self.step or 1)))
        return float(trial.suggest_float(self.name, float(self.low), float(self.high), log=self.log, step=self.step))

    def values_to_check(self) -> list[Any]:
        """Representative values (ends of the range, every choice) that the config must accept."""
        if self.type == "bool":
            return [False, True]
        if self.type == "categorical":
            return list(self.choices)
        if self.type == "int":
            return [int(self.low), int(self.high)]
        return [float(self.low), float(self.high)]


@dataclass(frozen=True)
class SearchSpace:
    params: tuple[ParamSpec, ...]
    fixed: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.params]

    def to_dict(self) -> dict[str, Any]:
        """The space as plain data (what a study records of it): ``fixed`` and every parameter's settings."""
        import dataclasses

        params = {p.name: {k: v for k, v in dataclasses.asdict(p).items() if k != "name"} for p in self.params}
        return {"fixed": dict(self.fixed), "params": params}

    @classmethod
    def from_yaml(cls, path: str | os.PathLike, base: SocialTrackConfig | None = None) -> "SearchSpace":
        import yaml

        path = Path(path)
        if not path.is_file():
            raise ValueError(f"search space {path}: no such file")
        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8"))
        except yaml.YAMLError as exc:
            raise ValueError(f"search space {path}: not valid YAML: {exc}") from exc
        return cls.from_dict(data, base=base, source=str(path))

    @classmethod
    def from_dict(cls, data: Any, *, base: SocialTrackConfig | None = None, source: str = "") -> "SearchSpace":
        where = f"search space {source}" if source else "search space"
        if not isinstance(data, Mapping) or "params" not in data:
            raise ValueError(f"{where}: expected a mapping with a 'params:' section")
        unknown_top = sorted(set(data) - {"params", "fixed"})
        if unknown_top:
            raise ValueError(f"{where}: unknown section(s) {unknown_top}; expected 'params' and 'fixed'")
        base = base or SocialTrackConfig()
        types = _field_types()
        fixed = dict(data.get("fixed") or {})
        for name in fixed:
            if name not in types:
                raise ValueError(f"{where}: fixed field {name!r} is not a SocialTrackConfig field")
        try:
            base_fixed = base.replace(**fixed)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{where}: fixed values refused by SocialTrackConfig: {exc}") from exc
        raw = data.get("params") or {}
        if not isinstance(raw, Mapping) or not raw:
            raise ValueError(f"{where}: 'params' must be a non-empty mapping of SocialTrackConfig fields")
        specs = []
        for name, spec in raw.items():
            specs.append(_parse_param(where, name, spec, types))
        for p in specs:
            if p.name in fixed:
                raise ValueError(f"{where}: field {p.name!r} is both fixed and sampled")
            if p.when is not None:
                if p.when not in types or types[p.when] is not bool:
                    raise ValueError(f"{where}: {p.name}.when must name a boolean SocialTrackConfig field; got {p.when!r}")
                sampled_toggle = next((q for q in specs if q.name == p.when), None)
                if sampled_toggle is not None and sampled_toggle.type != "bool":
                    raise ValueError(f"{where}: {p.name}.when={p.when!r} is sampled but not as type: bool")
                if sampled_toggle is None and not getattr(base_fixed, p.when):
                    raise ValueError(
                        f"{where}: {p.name} is conditional on {p.when!r}, which is fixed to False: it would never be "
                        "sampled"
                    )
            for v in p.values_to_check():
                try:
                    base_fixed.replace(**{p.name: v})
                except (TypeError, ValueError) as exc:
                    raise ValueError(f"{where}: {p.name}={v!r} is refused by SocialTrackConfig: {exc}") from exc
        return cls(params=tuple(specs), fixed=fixed, source=source)

    def sample(self, trial, base: SocialTrackConfig) -> SocialTrackConfig:
        """This trial's configuration: ``base`` + ``fixed`` + the sampled values (conditional ones when enabled)."""
        values: dict[str, Any] = dict(self.fixed)
        # toggles first, so that conditional parameters see this trial's value
        ordered = sorted(self.params, key=lambda p: p.when is not None)
        for p in ordered:
            if p.when is not None:
                on = values.get(p.when, getattr(base, p.when))
                if not on:
                    continue
            values[p.name] = p.suggest(trial)
        return base.replace(**values)

    def base_params(self, base: SocialTrackConfig) -> dict[str, Any]:
        """The parameter dict that reproduces ``base`` (+ fixed) as a trial (for ``enqueue_trial``)."""
        cfg = base.replace(**self.fixed)
        out = {}
        for p in sorted(self.params, key=lambda p: p.when is not None):
            if p.when is not None and not (out.get(p.when, getattr(cfg, p.when))):
                continue
            v = getattr(cfg, p.name)
            if p.type in ("float", "int") and not (p.low <= v <= p.high):
                continue  # outside the range: let the sampler choose
            if p.type == "categorical" and v not in p.choices:
                continue
            out[p.name] = v
        return out


def _field_types() -> dict[str, type]:
    import dataclasses
    import typing

    hints = typing.get_type_hints(SocialTrackConfig)
    return {f.name: hints[f.name] for f in dataclasses.fields(SocialTrackConfig)}


def _parse_param(where: str, name: str, spec: Any, types: Mapping[str, type]) -> ParamSpec:
    if name not in types:
        raise ValueError(f"{where}: {name!r} is not a SocialTrackConfig field")
    if not isinstance(spec, Mapping):
        raise ValueError(f"{where}: {name}: expected a mapping like {{type: float, low: ..., high: ...}}; got {spec!r}")
    extra = sorted(set(spec) - _SPEC_KEYS)
    if extra:
        raise ValueError(f"{where}: {name}: unknown key(s) {extra}; known: {sorted(_SPEC_KEYS)}")
    kind = spec.get("type")
    if kind not in _TYPES:
        raise ValueError(f"{where}: {name}.type must be one of {_TYPES}; got {kind!r}")
    ftype = types[name]
    expect = {bool: ("bool", "categorical"), float: ("float", "categorical"), int: ("int", "categorical"),
              str: ("categorical",)}.get(ftype, ("categorical",))
    if kind not in expect:
        raise ValueError(f"{where}: {name} is a {ftype.__name__} field; type {kind!r} does not fit (use {expect[0]!r})")
    when = spec.get("when")
    if kind == "bool":
        return ParamSpec(name, kind, when=when)
    if kind == "categorical":
        choices = spec.get("choices")
        if not isinstance(choices, (list, tuple)) or not choices:
            raise ValueError(f"{where}: {name}.choices must be a non-empty list")
        return ParamSpec(name, kind, choices=tuple(choices), when=when)
    low, high = spec.get("low"), spec.get("high")
    for label, v in (("low", low), ("high", high)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{where}: {name}.{label} must be a finite number; got {v!r}")
    if kind == "int" and not (float(low).is_integer() and float(high).is_integer()):
        raise ValueError(f"{where}: {name}: int range needs integer low/high; got {low!r}, {high!r}")
    if not low < high:
        raise ValueError(f"{where}: {name}: empty range, low {low!r} must be < high {high!r}")
    log = spec.get("log", False)
    if not isinstance(log, bool):
        raise ValueError(f"{where}: {name}.log must be true or false; got {log!r}")
    if log and low <= 0:
        raise ValueError(f"{where}: {name}: log scale needs low > 0; got {low!r}")
    step = spec.get("step")
    if step is not None:
        if isinstance(step, bool) or not isinstance(step, (int, float)) or not step > 0:
            raise ValueError(f"{where}: {name}.step must be a positive number; got {step!r}")
        if log:
            raise ValueError(f"{where}: {name}: step and log cannot be combined")
    return ParamSpec(name, kind, low=float(low), high=float(high), log=log, step=step, when=when)


# ------------------------------------------------------------------------------------------------------------------
# storage and study
# ------------------------------------------------------------------------------------------------------------------
def resolve_storage(storage: str | None, out_dir: Path):
    """``None`` -> SQLite file ``out_dir/study.db``; ``journal:PATH`` -> an Optuna journal file (:class:`JournalPath`);
    else an SQLAlchemy URL. The result is picklable (worker processes open it with :func:`optuna_storage`)."""
    import optuna

    if storage is None:
        return f"sqlite:///{(Path(out_dir) / 'study.db').resolve()}"
    if storage.startswith("journal:"):
        path = Path(storage[len("journal:"):]).expanduser()
        path.parent.mkdir(parents=True, exist_ok=True)
        return JournalPath(str(path.resolve()))
    if "://" not in storage:
        raise ValueError(f"--storage must be an SQLAlchemy URL (sqlite:///study.db, postgresql://...) or journal:PATH; "
                         f"got {storage!r}")
    return storage


@dataclass(frozen=True)
class JournalPath:
    """An Optuna journal file as a storage spec (picklable, so worker processes open it themselves)."""

    path: str


HEARTBEAT_S = 60
"""Seconds between the heartbeats a running trial records in an RDB storage; one that is ``2 * HEARTBEAT_S`` old
marks the trial's process dead (``--heartbeat``)."""


def optuna_storage(spec, heartbeat_s: int | None = None):
    """The Optuna storage of a spec from :func:`resolve_storage`: a :class:`JournalPath` opens its journal file; a URL
    is returned as it is, or, with ``heartbeat_s``, opened as an ``RDBStorage`` whose running trials record a
    heartbeat every ``heartbeat_s`` seconds (:data:`HEARTBEAT_S`) and whose trials found stale are queued again."""
    import warnings

    import optuna

    if isinstance(spec, JournalPath):
        from optuna.storages.journal import JournalFileBackend

        return optuna.storages.JournalStorage(JournalFileBackend(spec.path))
    if heartbeat_s is None:
        return spec
    if isinstance(heartbeat_s, bool) or not isinstance(heartbeat_s, int) or heartbeat_s < 1:
        raise ValueError(f"heartbeat must be a whole number of seconds >= 1; got {heartbeat_s!r}")
    engine = {} if spec.startswith("sqlite") else {"pool_pre_ping": True}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.storages.RDBStorage(spec, engine_kwargs=engine, heartbeat_interval=heartbeat_s,
                                          grace_period=2 * heartbeat_s, heartbeat_stale_trial_callback=_retry_stale)


def _retry_stale(study, trial) -> None:
    """Queue again the configuration of ``trial``, which Optuna has just failed because its heartbeat stopped."""
    _enqueue_retry(study, trial, "its process stopped sending heartbeats")


def _enqueue_retry(study, trial, reason: str) -> None:
    """Queue ``trial``'s configuration again as a new trial (user attributes ``retry_of``, ``retry_reason``; a
    re-run of the base configuration keeps ``role: base``)."""
    attrs = {"retry_of": trial.number, "retry_reason": reason}
    if trial.user_attrs.get("role") == "base":
        attrs["role"] = "base"
    study.enqueue_trial(dict(trial.params), user_attrs=attrs)


def describe_storage(spec) -> str:
    """``spec`` (from :func:`resolve_storage`) as the user writes it, a password in a URL shown as ``***``."""
    return f"journal:{spec.path}" if isinstance(spec, JournalPath) else hide_password(str(spec))


def hide_password(text: str) -> str:
    """``text`` with the password of a database URL in it (``scheme://user:PASSWORD@host``) shown as ``***``."""
    import re

    return re.sub(r"(\w[\w+.-]*://[^:/@\s]*:)[^@\s]*@", r"\1***@", text)


def _storage_error(spec, exc: BaseException) -> ValueError:
    if isinstance(exc, ModuleNotFoundError) or isinstance(getattr(exc, "__cause__", None), ModuleNotFoundError):
        return ValueError(f"storage {describe_storage(spec)} needs a database driver that is not installed ({exc}); "
                          "for PostgreSQL: pip install 'socialtrack-plugins[tune-pg]' and a URL "
                          "postgresql+psycopg://USER:PASSWORD@HOST/DB")
    reason = str(getattr(exc, "orig", None) or exc).strip().splitlines()
    reason = reason[0] if reason else type(exc).__name__
    advice = ("give another --storage, or move that file away to start anew"
              if isinstance(spec, JournalPath) or _sqlite_path(spec) is not None
              else "check that the server runs and that the URL's user, password, host and database are right")
    return ValueError(f"storage {describe_storage(spec)} cannot be opened as an Optuna storage "
                      f"({type(exc).__name__}: {reason}); {advice}")


def _is_creation_race(exc: BaseException) -> bool:
    """A schema or row that another process is creating at the same moment (worth another try)."""
    try:
        from sqlalchemy import exc as sa_exc
    except ImportError:  # pragma: no cover - optuna's RDB storage needs sqlalchemy
        return False
    if isinstance(exc, sa_exc.IntegrityError):
        return True
    text = str(exc).lower()
    return isinstance(exc, sa_exc.DBAPIError) and any(
        w in text for w in ("already exists", "locked", "duplicate key", "could not serialize"))


def _storage_failures() -> tuple[type[BaseException], ...]:
    import optuna

    types: list[type[BaseException]] = [ValueError, OSError, ImportError, optuna.exceptions.StorageInternalError]
    try:
        from sqlalchemy import exc as sa_exc
    except ImportError:  # pragma: no cover
        pass
    else:
        types.append(sa_exc.SQLAlchemyError)
    return tuple(types)


def _open_storage(spec, heartbeat_s: int | None = None, attempts: int = 8):
    """The opened Optuna storage of ``spec`` (:func:`optuna_storage`). A storage that cannot be opened (not a
    database, a corrupt file, a journal that is not Optuna's, a server that does not answer, a driver that is not
    installed) raises a one-line ``ValueError``; a schema that another process is creating at the same moment is
    waited for (a few tries, 50 ms doubling)."""
    import optuna

    for attempt in range(attempts):
        try:
            return optuna.storages.get_storage(optuna_storage(spec, heartbeat_s))
        except _storage_failures() as exc:
            if attempt + 1 < attempts and _is_creation_race(exc):
                time.sleep(0.05 * 2 ** attempt)
                continue
            raise _storage_error(spec, exc) from exc
    raise AssertionError("unreachable")  # pragma: no cover


def _sqlite_path(spec) -> Path | None:
    if isinstance(spec, str) and spec.startswith("sqlite:///"):
        path = spec[len("sqlite:///"):].split("?", 1)[0]
        return Path(path) if path and path != ":memory:" else None
    return None


def existing_study(spec, study_name: str):
    """The study ``study_name`` in storage ``spec`` (loaded, nothing created), or ``None`` when the storage does not
    hold it (an SQLite or journal file that does not exist yet holds no study). Bad storage: ``ValueError``."""
    import optuna

    for path in (_sqlite_path(spec), Path(spec.path) if isinstance(spec, JournalPath) else None):
        if path is not None and not path.is_file():
            return None
    storage = _open_storage(spec)
    try:
        names = [s.study_name for s in storage.get_all_studies()]
        if study_name not in names:
            return None
        return optuna.load_study(study_name=study_name, storage=storage)
    except _storage_failures() as exc:
        raise _storage_error(spec, exc) from exc


def study_names(spec) -> list[str]:
    """The names of the studies that storage ``spec`` holds (none when its file does not exist)."""
    for path in (_sqlite_path(spec), Path(spec.path) if isinstance(spec, JournalPath) else None):
        if path is not None and not path.is_file():
            return []
    try:
        return [s.study_name for s in _open_storage(spec).get_all_studies()]
    except _storage_failures() as exc:
        raise _storage_error(spec, exc) from exc


def _plain(value: Any) -> Any:
    """``value`` as it reads back from a study attribute (JSON: tuples become lists)."""
    import json

    return json.loads(json.dumps(value, sort_keys=True, default=str))


def study_definition(definition: Mapping[str, Any] | None, space: "SearchSpace", base: SocialTrackConfig) -> dict:
    """What defines a study and must not change when it is resumed: ``definition`` (the data: datasets, split,
    frames, sequences, host, seeds of simulated data, ...), the base configuration and the search space."""
    return _plain({**dict(definition or {}), "base config": base.to_dict(), "search space": space.to_dict()})


_ABSENT = object()


def _differences(old: Any, new: Any, path: str) -> list[str]:
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in list(old) + [k for k in new if k not in old]:
            a, b = old.get(k, _ABSENT), new.get(k, _ABSENT)
            if a != b:
                out += _differences(a, b, f"{path} {k}" if path else str(k))
        return out
    show = lambda v: "absent" if v is _ABSENT else repr(v)  # noqa: E731
    return [f"{path}: {show(old)} in the study, {show(new)} now"]


def check_same_study(study, objective: str, aggregate: str, definition: Mapping[str, Any] | None = None) -> None:
    """Refuse (``ValueError`` naming what differs) to resume ``study`` with another objective, aggregate or
    definition (:func:`study_definition`; a study that recorded none is not checked)."""
    attrs = study.user_attrs
    old = attrs.get("objective")
    name = study.study_name
    if old is not None and old != objective:
        raise ValueError(f"study {name!r} optimises {old}; cannot resume it with objective {objective}")
    old_agg = attrs.get("aggregate", "mean" if old is not None else None)
    if old_agg is not None and old_agg != aggregate:
        raise ValueError(f"study {name!r} aggregates its datasets by {old_agg}; cannot resume it with "
                         f"aggregate {aggregate}")
    recorded = attrs.get("definition")
    if recorded is None or definition is None:
        return
    diffs = _differences(recorded, _plain(definition), "")
    if diffs:
        shown = "; ".join(diffs[:6]) + (f"; and {len(diffs) - 6} more" if len(diffs) > 6 else "")
        raise ValueError(f"study {name!r} was made on other data, base config or search space ({shown}); resume it "
                         "with the same settings, or give another --study or --out for a new study")


def _direction(objective: str) -> str:
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}; got {objective!r}")
    return "minimize" if objective == "IDSW" else "maximize"


def _open(spec, study_name: str, objective: str, aggregate: str, definition: Mapping[str, Any] | None,
          wait_s: float = 10.0, heartbeat_s: int | None = None):
    """``(study, created)``: the study, created in storage ``spec`` if new (``created`` says that this call made it;
    two processes creating it at once get one study), else loaded and checked by :func:`check_same_study`. A study
    that another process has just created is given ``wait_s`` to record its attributes. ``heartbeat_s``: see
    :func:`optuna_storage`."""
    import optuna
    from optuna.study import StudyDirection

    direction = _direction(objective)
    if aggregate not in AGGREGATES:
        raise ValueError(f"aggregate must be one of {AGGREGATES}; got {aggregate!r}")
    storage = _open_storage(spec, heartbeat_s)
    try:
        try:
            storage.create_new_study([StudyDirection.MINIMIZE if direction == "minimize" else StudyDirection.MAXIMIZE],
                                     study_name)
            created = True
        except optuna.exceptions.DuplicatedStudyError:
            created = False
        study = optuna.load_study(study_name=study_name, storage=storage)
    except _storage_failures() as exc:
        raise _storage_error(spec, exc) from exc
    if not created:
        deadline = time.monotonic() + wait_s
        while "objective" not in study.user_attrs and time.monotonic() < deadline:
            time.sleep(0.2)
        check_same_study(study, objective, aggregate, definition)
    return study, created


def open_study(storage, study_name: str, objective: str, seed: int, aggregate: str = "mean",
               definition: Mapping[str, Any] | None = None, heartbeat_s: int | None = None):
    """The study (created if new, else checked by :func:`check_same_study`) with a TPE sampler seeded ``seed`` that
    treats the study's running trials as if they had scored badly (``constant_liar``), so that processes sampling
    at the same time keep apart."""
    import warnings

    import optuna

    study, _ = _open(storage, study_name, objective, aggregate, definition, heartbeat_s=heartbeat_s)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        study.sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=5, constant_liar=True)
    return study


def sampler_seed(seed: int, created: bool, n_started: int, stream: int = 0) -> int:
    """The TPE seed of one process (``stream``: 0, or worker ``i + 1``) of a study: ``seed + stream`` for the study
    it has just created (reproducible), else a seed drawn from ``seed``, the ``n_started`` trials the study holds,
    ``stream`` and a random per-process token, so that a resumed study and processes resuming it together sample
    configurations not sampled before."""
    if created:
        return seed + stream
    import hashlib
    import secrets

    text = f"{seed}/{n_started}/{stream}/{secrets.token_hex(8)}"
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "little")


_TAG: dict | None = None


def _process_tag() -> dict:
    """Which process runs a trial (user attribute ``process`` of every trial): host name, boot id (Linux; ``None``
    elsewhere) and process id. Host name and boot id together tell whether a trial ran on this machine since it last
    started, so that its process id can be looked up here."""
    global _TAG
    if _TAG is None:
        import socket

        try:
            boot = Path("/proc/sys/kernel/random/boot_id").read_text().strip() or None
        except OSError:
            boot = None
        _TAG = {"host": socket.gethostname(), "boot": boot}
    return {**_TAG, "pid": os.getpid()}


def _alive(pid: int) -> bool:
    try:
        import psutil
    except ImportError:
        psutil = None
    if psutil is not None:
        return bool(psutil.pid_exists(pid))
    if os.name != "posix":  # pragma: no cover - cannot tell without psutil: assume it runs
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def _fail_running(study, *, pids: Sequence[int] | None = None, reason: str = "its process ended") -> list[int]:
    """Mark FAIL (user attribute ``interrupted``) the RUNNING trials of this machine's processes ``pids``, or, with
    ``pids=None``, of this machine's processes that no longer run. Trials of other machines (another host name or
    boot id: :func:`_process_tag`), and trials that do not say which process runs them, are left alone (to the
    heartbeat). Returns their numbers."""
    import optuna

    here = _process_tag()
    done = []
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        proc = t.user_attrs.get("process") or {}
        pid = proc.get("pid")
        elsewhere = proc.get("host") != here["host"] or proc.get("boot", here["boot"]) != here["boot"]
        if elsewhere or not isinstance(pid, int):
            continue
        if (pid not in pids) if pids is not None else _alive(pid):
            continue
        try:
            study._storage.set_trial_user_attr(t._trial_id, "interrupted", reason)
            study._storage.set_trial_state_values(t._trial_id, optuna.trial.TrialState.FAIL)
            done.append(t.number)
        except Exception:  # noqa: BLE001 - another process may have finished or failed it meanwhile
            pass
    return done


def _requeue(study, space: "SearchSpace", base: SocialTrackConfig) -> None:
    """Queue again the configuration of every interrupted trial (user attribute ``interrupted``) not queued again
    yet, and the base configuration when the study holds no base trial that finished, waits or runs."""
    import optuna

    S = optuna.trial.TrialState
    trials = study.get_trials(deepcopy=False)
    again = {t.user_attrs.get("retry_of") for t in trials}
    for t in trials:
        if (t.state == S.FAIL and t.user_attrs.get("interrupted") and t.user_attrs.get("role") != "base"
                and t.number not in again):
            _enqueue_retry(study, t, f"interrupted: {t.user_attrs['interrupted']}")
    if not any(t.user_attrs.get("role") == "base" and t.state in (S.COMPLETE, S.WAITING, S.RUNNING) for t in trials):
        study.enqueue_trial(space.base_params(base), user_attrs={"role": "base"})


@dataclass
class TuneResult:
    study_name: str
    objective: str
    trials: list[dict]
    """One dict per finished trial: number, state, value, params, per-dataset metrics, seconds."""
    best: dict | None
    base: dict | None
    """Trial 0 (the base configuration), when it finished."""
    baseline: dict | None
    """Per-dataset metrics of the unpatched host (study attribute ``baseline``)."""
    interrupted: bool = False
    aggregate: str = "mean"
    """How the per-dataset metric became the trial value (:data:`AGGREGATES`)."""

    @property
    def value_label(self) -> str:
        """What a trial's value is, e.g. ``HOTA`` (mean over datasets) or ``worst dHOTA``."""
        return self.objective if self.aggregate == "mean" else f"worst d{self.objective}"


# ------------------------------------------------------------------------------------------------------------------
# the study loop
# ------------------------------------------------------------------------------------------------------------------
Evaluate = Callable[[SocialTrackConfig | None], Mapping[str, Mapping[str, float]]]
"""config -> {dataset: TrackEval summary (HOTA, IDF1, ...)}; ``None`` runs the unpatched host."""


def objective_value(metrics: Mapping[str, Mapping[str, float]], objective: str, aggregate: str = "mean",
                    baseline: Mapping[str, Mapping[str, float]] | None = None) -> float:
    """One trial's value: ``objective`` aggregated over the datasets of ``metrics`` (see :data:`AGGREGATES`);
    ``worst`` needs the unpatched host's ``baseline`` metrics of the same datasets."""
    vals = [float(m[objective]) for m in metrics.values()]
    if not vals or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"objective {objective} is missing or not finite in {dict(metrics)}")
    if aggregate == "mean":
        return sum(vals) / len(vals)
    if aggregate != "worst":
        raise ValueError(f"aggregate must be one of {AGGREGATES}; got {aggregate!r}")
    missing = [k for k in metrics if baseline is None or k not in baseline or objective not in baseline[k]]
    if missing:
        raise ValueError(f"aggregate 'worst' needs the unpatched host's {objective} on {missing}")
    deltas = [float(m[objective]) - float(baseline[k][objective]) for k, m in metrics.items()]
    return max(deltas) if objective == "IDSW" else min(deltas)


MAX_REPEATS = 25
"""Consecutive sampled configurations that all repeat earlier trials after which a process stops: the search space
(or what is left of it) has been tried."""


class RepeatedConfiguration(Exception):
    """A trial's configuration is that of another finished or running trial of the study (it is not evaluated)."""


def repeated_trial(study, trial) -> int | None:
    """The number of another trial of ``study``, COMPLETE or RUNNING, whose configuration (user attribute
    ``config``) is ``trial``'s; ``None`` when there is none. Every process records a trial's configuration before
    it calls this, so of two processes that sample one configuration at once at least the later one sees the other."""
    import optuna

    S = optuna.trial.TrialState
    mine = trial.user_attrs.get("config")
    for t in study.get_trials(deepcopy=False, states=(S.COMPLETE, S.RUNNING)):
        if t.number != trial.number and t.user_attrs.get("config") == mine:
            return t.number
    return None


class _QuietRepeats:
    """A logging filter for Optuna's optimiser: drops its 'Trial N failed' warnings for the trials in ``numbers``
    (repeated configurations, which are not failures)."""

    def __init__(self) -> None:
        self.numbers: set[int] = set()

    def filter(self, record) -> bool:
        text = record.getMessage()
        return not any(text.startswith(f"Trial {n} failed ") for n in self.numbers)


def _optimise(storage, study_name: str, objective: str, seed: int, space: SearchSpace, base: SocialTrackConfig,
              evaluate: Evaluate, n_trials: int, on_trial: Callable[[Any], None] | None = None,
              aggregate: str = "mean", heartbeat_s: int | None = HEARTBEAT_S) -> None:
    """Run ``n_trials`` trials in this process (also the body of each ``--workers`` process); ``seed`` is this
    process's sampler seed (:func:`sampler_seed`). Every trial records the process that runs it (``process``) and
    its configuration (``config``) before it is evaluated; a trial that repeats another's configuration
    (:func:`repeated_trial`) is failed unevaluated and not counted; the process stops early after
    :data:`MAX_REPEATS` repeats in a row."""
    import logging

    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    quiet = _QuietRepeats()
    logging.getLogger("optuna.study._optimize").addFilter(quiet)
    study = open_study(storage, study_name, objective, seed, aggregate, heartbeat_s=heartbeat_s)
    baseline = study.user_attrs.get("baseline")
    counts = {"done": 0, "in_a_row": 0}

    def run_trial(trial) -> float:
        trial.set_user_attr("process", _process_tag())
        try:
            cfg = space.sample(trial, base)
            trial.set_user_attr("config", cfg.to_dict())
            earlier = repeated_trial(study, trial)
            if earlier is not None:
                quiet.numbers.add(trial.number)
                trial.set_user_attr("repeats", earlier)
                raise RepeatedConfiguration(f"trial {trial.number} repeats the configuration of trial {earlier}")
            t0 = time.perf_counter()
            metrics = evaluate(cfg)
        except KeyboardInterrupt:
            trial.set_user_attr("interrupted", "Ctrl-C")
            raise
        trial.set_user_attr("metrics", {k: dict(v) for k, v in metrics.items()})
        trial.set_user_attr("seconds", time.perf_counter() - t0)
        return objective_value(metrics, objective, aggregate, baseline)

    def after(st, frozen) -> None:
        if "repeats" in frozen.user_attrs:
            counts["in_a_row"] += 1
            if counts["in_a_row"] >= MAX_REPEATS:
                print(f"socialtrack tune: the last {MAX_REPEATS} configurations sampled all repeat earlier trials; "
                      f"the search space looks exhausted, so this process stops after {counts['done']} trial(s)",
                      flush=True)
                st.stop()
            return
        counts["done"] += 1
        counts["in_a_row"] = 0
        if on_trial is not None:
            on_trial(frozen)
        if counts["done"] >= n_trials:
            st.stop()

    try:
        study.optimize(run_trial, n_trials=None, callbacks=[after], catch=(RepeatedConfiguration,))
    finally:
        logging.getLogger("optuna.study._optimize").removeFilter(quiet)


def _worker_main(args: tuple) -> None:
    # a spawned process: ignore Ctrl-C here, the parent terminates the pool
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _optimise(*args)


def run_study(*, storage, study_name: str, objective: str, seed: int, space: SearchSpace, base: SocialTrackConfig,
              evaluate: Evaluate, n_trials: int, workers: int = 1, progress: bool = True,
              study_attrs: Mapping[str, Any] | None = None, aggregate: str = "mean",
              definition: Mapping[str, Any] | None = None, heartbeat_s: int | None = HEARTBEAT_S) -> TuneResult:
    """Add ``n_trials`` trials to the study, creating it if new.

    A new study records what defines it as user attributes: ``objective``, ``aggregate``, ``definition``
    (:func:`study_definition` of ``definition``, ``space`` and ``base``) and ``study_attrs``; its first trial is the
    base configuration. Resuming checks them (:func:`check_same_study`); then trials that this host's dead processes
    left RUNNING are marked FAIL, and the configurations of interrupted trials, and the base configuration while
    no base trial finished, are queued again (they count towards ``n_trials``). Sampler seeds: :func:`sampler_seed`.
    Trials that repeat a configuration of the study are not evaluated and do not count (:func:`repeated_trial`).
    ``heartbeat_s`` (RDB storages; ``None``: no heartbeat) lets any process fail and queue again a trial whose
    process stopped, on any machine (:func:`optuna_storage`).

    ``workers > 1`` runs trials in that many spawned processes on the same storage (an SQLite file serialises
    their writes; prefer ``journal:`` or a server URL for many workers). Ctrl-C stops the study: running trials are
    abandoned (marked failed, to be run again on resume), finished ones are kept, and the result says
    ``interrupted``.
    """
    import optuna

    if n_trials < 1:
        raise ValueError(f"trials must be >= 1; got {n_trials}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1; got {workers}")
    full = study_definition(definition, space, base)
    study, created = _open(storage, study_name, objective, aggregate, full)
    if "objective" not in study.user_attrs:  # new (or its creator died before recording it)
        if not study.get_trials(deepcopy=False):
            study.enqueue_trial(space.base_params(base), user_attrs={"role": "base"})
        for k, v in (study_attrs or {}).items():
            study.set_user_attr(k, v)
        study.set_user_attr("definition", full)
        study.set_user_attr("aggregate", aggregate)
        study.set_user_attr("objective", objective)  # last: the study is ready
    _fail_running(study)
    _requeue(study, space, base)
    if "baseline" not in study.user_attrs:
        study.set_user_attr("baseline", {k: dict(v) for k, v in evaluate(None).items()})
    trials = study.get_trials(deepcopy=False)
    done_before = len(trials)
    n_started = sum(1 for t in trials if t.state != optuna.trial.TrialState.WAITING)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_trials, desc=f"tune {study_name}", unit="trial", dynamic_ncols=True)

    def on_trial(trial) -> None:
        if bar is None:
            return
        try:
            best = study.best_value
            bar.set_postfix_str(f"best {objective} {best:.3f}", refresh=False)
        except ValueError:
            pass
        bar.update()

    interrupted = False
    try:
        if workers == 1:
            _optimise(storage, study_name, objective, sampler_seed(seed, created, n_started), space, base, evaluate,
                      n_trials, on_trial, aggregate, heartbeat_s)
        else:
            seeds = [sampler_seed(seed, created, n_started, 1 + i) for i in range(workers)]
            _run_parallel(storage, study_name, objective, seeds, space, base, evaluate, n_trials, workers, study, bar,
                          done_before, aggregate, heartbeat_s)
    except KeyboardInterrupt:
        interrupted = True
        _fail_running(study, pids=[os.getpid()], reason="Ctrl-C")
    finally:
        if bar is not None:
            bar.close()
    return _result(study, objective, interrupted)


def _run_parallel(storage, study_name, objective, seeds, space, base, evaluate, n_trials, workers, study, bar,
                  done_before, aggregate="mean", heartbeat_s=HEARTBEAT_S) -> None:
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    shares = [n_trials // workers + (1 if i < n_trials % workers else 0) for i in range(workers)]
    procs = [ctx.Process(target=_worker_main,
                         args=((storage, study_name, objective, seeds[i], space, base, evaluate, n, None,
                                aggregate, heartbeat_s),))
             for i, n in enumerate(shares) if n]
    for p in procs:
        p.start()
    try:
        seen = 0
        while any(p.is_alive() for p in procs):
            time.sleep(1.0)
            finished = sum(1 for t in study.get_trials(deepcopy=False)[done_before:]
                           if t.state.is_finished() and "repeats" not in t.user_attrs)
            if bar is not None and finished > seen:
                bar.update(finished - seen)
                seen = finished
        bad = [p.exitcode for p in procs if p.exitcode]
        if bad:
            raise RuntimeError(f"tune worker(s) failed with exit code(s) {bad}; see their output above")
    except KeyboardInterrupt:
        for p in procs:
            p.terminate()
        for p in procs:
            p.join(timeout=2)
            if p.is_alive():
                p.kill()
                p.join()
        _fail_running(study, pids=[p.pid for p in procs], reason="Ctrl-C")
        raise


def study_result(study) -> TuneResult:
    """The :class:`TuneResult` of ``study`` as it stands (all its trials, from every process that worked on it)."""
    return _result(study, study.user_attrs.get("objective", "HOTA"), False)


def _result(study, objective: str, interrupted: bool) -> TuneResult:
    recs = _records(study)
    complete = [r for r in recs if r["state"] == "COMPLETE"]
    best = None
    if complete:
        key = (lambda r: r["value"]) if objective == "IDSW" else (lambda r: -r["value"])
        best = sorted(complete, key=lambda r: (key(r), r["number"]))[0]
    base = next((r for r in complete if r.get("role") == "base"), None)
    return TuneResult(study.study_name, objective, recs, best, base, study.user_attrs.get("baseline"), interrupted,
                      study.user_attrs.get("aggregate", "mean"))


def _records(study) -> list[dict]:
    out = []
    for t in study.get_trials(deepcopy=False):
        proc = t.user_attrs.get("process") or {}
        out.append({"number": t.number, "state": t.state.name, "value": t.value, "params": dict(t.params),
                    "metrics": t.user_attrs.get("metrics"), "config": t.user_attrs.get("config"),
                    "seconds": t.user_attrs.get("seconds"), "role": t.user_attrs.get("role"),
                    "repeats": t.user_attrs.get("repeats"), "retry_of": t.user_attrs.get("retry_of"),
                    "worker": f"{proc['host']}:{proc['pid']}" if proc.get("host") else None})
    return out


def _state_text(r: Mapping[str, Any], retried_as: Mapping[int, int]) -> str:
    """A trial's state as ``tune.md`` shows it: repeats and re-runs say which trial they concern."""
    if r.get("repeats") is not None:
        return f"skipped: repeats {r['repeats']}"
    text = r["state"]
    if r["number"] in retried_as:
        text += f", run again as {retried_as[r['number']]}"
    if r.get("retry_of") is not None:
        text += f" (re-run of {r['retry_of']})"
    return text


# ------------------------------------------------------------------------------------------------------------------
# outputs
# ------------------------------------------------------------------------------------------------------------------
def write_outputs(result: TuneResult, out_dir: Path, *, header: Mapping[str, Any], study=None) -> dict[str, Path]:
    """``best.yaml`` (a config ``config=`` accepts, headed by its provenance), ``tune.md`` and PNG plots, each file
    written whole or not at all (any process of a study may write them from the shared study at any time)."""
    import yaml

    from socialtrack_plugins.cmdline import atomic_write_text

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    if result.best is None:
        raise ValueError(f"study {result.study_name!r} has no finished trial; nothing to write")
    best_cfg = SocialTrackConfig.from_dict(result.best["config"])
    head = {**header, "study": result.study_name, "trial": result.best["number"], "objective": result.objective,
            "aggregate": result.aggregate, "value": round(float(result.best["value"]), 4)}
    lines = [f"# {k}: {v}" for k, v in head.items()]
    body = yaml.safe_dump(best_cfg.to_dict(), sort_keys=False)
    paths["best"] = out_dir / "best.yaml"
    atomic_write_text(paths["best"], "\n".join(lines) + "\n" + body)
    paths["md"] = out_dir / "tune.md"
    atomic_write_text(paths["md"], _markdown(result, head))
    if study is not None:
        paths.update(_plots(study, result, out_dir))
    return paths


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _markdown(result: TuneResult, head: Mapping[str, Any]) -> str:
    out = [f"# socialtrack tune: study `{result.study_name}`", ""]
    out += [f"- {k}: {v}" for k, v in head.items()]
    finished = [r for r in result.trials if r["state"] == "COMPLETE"]
    repeats = [r for r in result.trials if r.get("repeats") is not None]
    workers = sorted({r["worker"] for r in result.trials if r.get("worker") and r.get("repeats") is None})
    hosts = sorted({w.rsplit(":", 1)[0] for w in workers})
    out.append(f"- trials: {len(result.trials)} ({len(finished)} complete"
               + (f", {len(repeats)} skipped as repeats" if repeats else "") + ")"
               + ("; **interrupted** (finished trials kept)" if result.interrupted else ""))
    out.append(f"- processes: {len(workers)} on {len(hosts)} machine(s) ({', '.join(hosts)})")
    out.append("")
    datasets = sorted((result.best or {}).get("metrics") or {})
    cols = ("HOTA", "IDF1", "MOTA", "IDSW")
    out += ["## Best vs base configuration vs unpatched host", "",
            "| dataset | row | " + " | ".join(cols) + " |", "|---|---|" + "---|" * len(cols)]
    for ds in datasets:
        for label, m in (("unpatched host", (result.baseline or {}).get(ds)),
                         ("base config (trial 0)", ((result.base or {}).get("metrics") or {}).get(ds)),
                         (f"best (trial {result.best['number']})", result.best["metrics"].get(ds))):
            if m:
                out.append(f"| {ds} | {label} | " + " | ".join(_fmt(m.get(c)) for c in cols) + " |")
    out += ["", "## Best parameters", ""]
    out += [f"- `{k}`: {_fmt(v)}" for k, v in sorted(result.best["params"].items())]
    names = sorted({k for r in result.trials for k in r["params"]})
    per_ds = [f"{result.objective} {ds}" for ds in datasets]
    out += ["", "## Trials", "", "| # | state | " + result.value_label + " | "
            + " | ".join(per_ds + ["s", "process"] + names) + " |",
            "|---|---|---|" + "---|" * (len(per_ds) + 2 + len(names))]
    retried_as = {r["retry_of"]: r["number"] for r in result.trials
                  if r.get("retry_of") is not None and r.get("repeats") is None}
    for r in result.trials:
        val = "" if r["value"] is None else f"{r['value']:.3f}"
        secs = "" if r["seconds"] is None else f"{r['seconds']:.0f}"
        ms = r.get("metrics") or {}
        dvals = [_fmt((ms.get(ds) or {}).get(result.objective, "")) for ds in datasets]
        out.append(f"| {r['number']} | {_state_text(r, retried_as)} | {val} | "
                   + " | ".join(dvals + [secs, r.get("worker") or ""]) + " | "
                   + " | ".join(_fmt(r["params"].get(n, "")) for n in names) + " |")
    return "\n".join(out) + "\n"


def _plots(study, result: TuneResult, out_dir: Path) -> dict[str, Path]:
    import matplotlib

    from socialtrack_plugins.cmdline import atomic_path

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = {}
    done = [r for r in result.trials if r["state"] == "COMPLETE"]
    if done:
        fig, ax = plt.subplots(figsize=(6, 3.5))
        xs = [r["number"] for r in done]
        ys = [r["value"] for r in done]
        best = []
        for y in ys:
            best.append(y if not best else (min(best[-1], y) if result.objective == "IDSW" else max(best[-1], y)))
        ax.plot(xs, ys, "o", ms=4, label="trial")
        ax.step(xs, best, where="post", label="best so far")
        ax.set_xlabel("trial")
        ax.set_ylabel(result.value_label)
        ax.set_title(f"{result.study_name}: optimisation history")
        ax.legend()
        fig.tight_layout()
        paths["history"] = out_dir / "history.png"
        with atomic_path(paths["history"]) as tmp:
            fig.savefig(tmp, dpi=110)
        plt.close(fig)
    try:
        import warnings

        import optuna

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "some regimes have less than 2 trials" on short studies
            imp = optuna.importance.get_param_importances(study)
    except Exception:  # noqa: BLE001 - needs >= 2 complete trials with varied parameters
        imp = {}
    if imp:
        fig, ax = plt.subplots(figsize=(6, 0.4 * len(imp) + 1.2))
        names = list(imp)[::-1]
        ax.barh(names, [imp[n] for n in names])
        ax.set_xlabel("importance (Optuna get_param_importances)")
        ax.set_title(f"{result.study_name}: parameter importances")
        fig.tight_layout()
        paths["importances"] = out_dir / "importances.png"
        with atomic_path(paths["importances"]) as tmp:
            fig.savefig(tmp, dpi=110)
        plt.close(fig)
    return paths


# ------------------------------------------------------------------------------------------------------------------
# the objective on real data: the evaluation runner
# ------------------------------------------------------------------------------------------------------------------
@dataclass
class TuneDataset:
    """One dataset of a study: its sequences, the host protocol for it, and config fields it always overrides
    (e.g. ``{"stmp_weights": "uavdt"}``)."""

    name: str
    sequences: list
    protocol: Any
    overrides: Mapping[str, Any] = field(default_factory=dict)
    simulated: bool | str = False
    """True: simulated detections; "degraded": real detections made worse (``--degrade-dets``)."""


@dataclass
class RunnerEvaluator:
    """``config -> {dataset: TrackEval summary}`` by running the host tracker (patched with ``config``, or unpatched
    for ``None``) on every sequence of every dataset through the evaluation runner. Picklable (``--workers``).

    ``base_preset``: the preset the study's base config is (``SocialTrackConfig.preset_name``), or None. With one, a
    trial runs as a preset row: the preset as the host's adapter resolves it (``PRESET_TABLE``), then the fields in
    which the trial differs from the preset, so the base config (trial 0) is what ``patch()`` runs on that host and
    every trial differs from it only in its sampled values."""

    host: str
    datasets: list[TuneDataset]
    workdir: Path
    emulation: Any = None
    workers: int = 1
    base_preset: str | None = None

    def __call__(self, config: SocialTrackConfig | None) -> dict[str, dict[str, float]]:
        import shutil
        import tempfile

        from .hosts import Emulation, RowSpec
        from .runner import aggregate, make_jobs, run_jobs

        emulation = self.emulation or Emulation()
        out: dict[str, dict[str, float]] = {}
        Path(self.workdir).mkdir(parents=True, exist_ok=True)
        for ds in self.datasets:
            if config is None:
                row, cfg = RowSpec("baseline", "baseline", patched=False), None
            elif self.base_preset is not None:
                from .ablation import PresetRowConfig

                preset = SocialTrackConfig.preset(self.base_preset)
                base = preset.to_dict()
                trial = config.replace(**dict(ds.overrides)).to_dict()
                changes = {k: v for k, v in trial.items() if base[k] != v}
                row = RowSpec("trial", "trial", patched=True, preset=self.base_preset)
                cfg = PresetRowConfig(preset, changes)
            else:
                cfg = config.replace(**dict(ds.overrides))
                row = RowSpec("trial", "trial", vackf=cfg.vackf, gmcs=cfg.gmcs, stmp=cfg.stmp, patched=True)
            tmp = Path(tempfile.mkdtemp(prefix=f"{ds.name}-", dir=self.workdir))
            try:
                jobs = make_jobs(self.host, ds.protocol, [row], ds.sequences, tmp, emulation=emulation,
                                 config_for=lambda r, cfg=cfg: cfg)
                for job in jobs:
                    job.switch_events = False
                results = run_jobs(jobs, workers=self.workers, progress=False)
                (agg,) = aggregate(results, [row])
                out[ds.name] = dict(agg.summary)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
        return out
