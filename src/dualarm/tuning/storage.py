"""A tuning study in its Optuna storage: opening, counting, recovering, the best trial.

See :mod:`.tuning` for what is counted and how a killed study is resumed.
"""

from __future__ import annotations

import importlib.util
import math
import os
import socket
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dualarm.errors import ConfigError
from dualarm.tuning.spec import TuneSpec, optuna_module

__all__ = [
    "INTERRUPTED",
    "WORKER",
    "StudyResult",
    "count_finished",
    "in_flight",
    "open_study",
    "pareto_front",
    "recover_interrupted",
    "study_result",
    "worker_id",
]

INTERRUPTED = "interrupted"
"""The user attribute that marks a trial interrupted by a killed run (not counted)."""

WORKER = "worker"
"""The user attribute naming the process (``host:pid``) that runs a trial."""


def _storage(url: str) -> Any:
    """An Optuna storage for ``url``: an RDB URL, or a journal file."""
    optuna = optuna_module()
    text = url.strip()
    if text.startswith("journal:") or text.endswith((".log", ".journal")):
        path = Path(text.removeprefix("journal:")).expanduser()
        if not path.parent.is_dir():
            raise ConfigError(
                f"storage {url!r}: the journal file's folder {str(path.parent)!r} does not exist"
            )
        from optuna.storages.journal import (  # noqa: PLC0415 - the tune extra
            JournalFileBackend,
        )

        return optuna.storages.JournalStorage(JournalFileBackend(str(path)))
    if "://" not in text:
        raise ConfigError(
            f"storage {url!r} is neither an RDB URL (e.g. sqlite:///tune.db, "
            "postgresql://user@host/db) nor a journal file (a path ending in .log or .journal)"
        )
    try:
        return optuna.storages.RDBStorage(text, engine_kwargs=_engine_kwargs(text))
    except Exception as exc:  # noqa: BLE001 - SQLAlchemy's errors vary by driver
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(f"cannot open the storage {url!r}: {first}") from None


def _engine_kwargs(url: str) -> dict[str, Any]:
    # several processes write one SQLite file: wait for its lock instead of failing at once
    return {"connect_args": {"timeout": 60}} if url.startswith("sqlite") else {}


def _sampler(spec: TuneSpec, seed: int, n_trials: int) -> Any:
    optuna = optuna_module()
    if spec.sampler == "cmaes":
        if importlib.util.find_spec("cmaes") is None:  # CmaEsSampler's own dependency
            raise ConfigError("the cmaes sampler needs the cmaes package: pip install cmaes")
        return optuna.samplers.CmaEsSampler(
            seed=seed, n_startup_trials=1, warn_independent_sampling=False
        )
    startup = max(4, min(10, n_trials // 4))
    if hasattr(optuna.trial.Trial, "set_constraint"):
        return optuna.samplers.TPESampler(seed=seed, n_startup_trials=startup)
    return optuna.samplers.TPESampler(
        seed=seed, n_startup_trials=startup, constraints_func=_constraints_of
    )


def _constraints_of(trial: Any) -> list[float]:
    """A finished trial's constraint values (feasible: all <= 0); none for a failed one."""
    return list(trial.user_attrs.get("constraints", []))


def _feasible(trial: Any) -> bool:
    values = _constraints_of(trial)
    return bool(values) and all(v <= 0.0 for v in values)


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the non-dominated points (both coordinates minimised), by first coordinate."""
    order = sorted(range(len(points)), key=lambda i: points[i])
    front: list[int] = []
    best_y = math.inf
    for i in order:
        if points[i][1] < best_y:
            front.append(i)
            best_y = points[i][1]
    return front


def open_study(spec: TuneSpec, seed: int | None = None) -> Any:
    """Create the study, or load it to continue; its settings are checked against ``spec``.

    Raises:
        ConfigError: the storage cannot be opened; the stored study has other settings.
    """
    optuna = optuna_module()
    storage = _storage(spec.storage)
    directions = ["minimize", "minimize"] if spec.multi_objective else ["minimize"]
    sampler = _sampler(spec, spec.sampler_seed if seed is None else seed, spec.trials)
    try:
        study = optuna.create_study(
            storage=storage,
            study_name=spec.study,
            sampler=sampler,
            directions=directions,
            load_if_exists=True,
        )
    except ValueError as exc:  # e.g. the stored study has other directions
        raise ConfigError(f"study {spec.study!r} in {spec.storage!r}: {exc}") from None
    stored = study.user_attrs.get("settings")
    mine = spec.settings()
    if stored is None:
        study.set_user_attr("settings", mine)
    elif stored != mine:
        diff = sorted(k for k in mine if stored.get(k) != mine[k])
        raise ConfigError(
            f"study {spec.study!r} in {spec.storage!r} was created with other settings "
            f"({', '.join(diff)} differ: stored {[stored.get(k) for k in diff]!r}, asked "
            f"{[mine[k] for k in diff]!r}); continue it with its settings or name a new study"
        )
    return study


def worker_id() -> str:
    """The current process as ``host:pid`` (a trial's :data:`WORKER`)."""
    return f"{socket.gethostname()}:{os.getpid()}"


def _alive(worker: str) -> bool:
    """Whether the process named ``host:pid`` may still run (another host: assumed so)."""
    host, _, pid = worker.rpartition(":")
    if host != socket.gethostname():
        return True
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except (PermissionError, ValueError):
        return True
    return True


def _is_interrupted(trial: Any) -> bool:
    return bool(trial.user_attrs.get(INTERRUPTED, False))


def count_finished(study: Any) -> int:
    """Finished trials: COMPLETE plus FAIL, less the FAILs marked ``interrupted``."""
    states = optuna_module().trial.TrialState
    return sum(
        1
        for t in study.get_trials(deepcopy=False)
        if t.state == states.COMPLETE or (t.state == states.FAIL and not _is_interrupted(t))
    )


def recover_interrupted(study: Any) -> int:
    """Mark RUNNING trials of dead processes FAIL (interrupted) and queue their parameters.

    A RUNNING trial without a recorded worker (killed before it recorded one) counts as
    interrupted too: a study is not meant to be run by two tuners at once.

    Returns:
        How many trials were interrupted.
    """
    states = optuna_module().trial.TrialState
    n = 0
    for t in study.get_trials(deepcopy=False, states=(states.RUNNING,)):
        worker = t.user_attrs.get(WORKER)
        if worker is not None and _alive(str(worker)):
            continue
        study._storage.set_trial_user_attr(t._trial_id, INTERRUPTED, True)
        study._storage.set_trial_state_values(t._trial_id, state=states.FAIL)
        study.enqueue_trial(dict(t.params), user_attrs={"retry_of": t.number})
        n += 1
    return n


def in_flight(study: Any) -> int:
    """Trials RUNNING now (by live processes, once :func:`recover_interrupted` ran)."""
    states = optuna_module().trial.TrialState
    return len(study.get_trials(deepcopy=False, states=(states.RUNNING,)))


# ------------------------------------------------------------------ the objective


@dataclass(frozen=True)
class StudyResult:
    """What a study holds after a run.

    Attributes:
        spec: the study's spec.
        n_finished: finished trials (complete + failed, interrupted ones not counted).
        n_complete: complete trials.
        n_failed: failed trials (not interrupted).
        n_feasible: complete trials that meet every constraint.
        n_interrupted: trials found interrupted (by a killed run) and queued again, this run.
        n_run: trials this call ran.
        best_params: the best feasible trial's parameters, or None when none is feasible
            (multi-objective: None; see ``pareto``).
        best_value: its objective value (the mean error [rad]).
        best_number: its trial number.
        pareto: trial numbers of the feasible Pareto front (multi-objective only).
        wall_time_s: wall time of this call [s].
    """

    spec: TuneSpec
    n_finished: int
    n_complete: int
    n_failed: int
    n_feasible: int
    n_interrupted: int
    n_run: int
    best_params: dict[str, float] | None
    best_value: float | None
    best_number: int | None
    pareto: tuple[int, ...]
    wall_time_s: float


def study_result(
    spec: TuneSpec, study: Any, n_interrupted: int = 0, n_run: int = 0, wall_time_s: float = 0.0
) -> StudyResult:
    """The counts and the best feasible trial of a study (infeasible trials never best)."""
    states = optuna_module().trial.TrialState
    trials = study.get_trials(deepcopy=False)
    complete = [t for t in trials if t.state == states.COMPLETE]
    feasible = [t for t in complete if _feasible(t)]
    failed = [t for t in trials if t.state == states.FAIL and not _is_interrupted(t)]
    best = None
    pareto: tuple[int, ...] = ()
    if spec.multi_objective:
        points = [(float(t.values[0]), float(t.values[1])) for t in feasible]
        pareto = tuple(sorted(feasible[i].number for i in pareto_front(points)))
    elif feasible:
        best = min(feasible, key=lambda t: (t.value, t.number))
    return StudyResult(
        spec,
        len(complete) + len(failed),
        len(complete),
        len(failed),
        len(feasible),
        n_interrupted,
        n_run,
        None if best is None else dict(best.params),
        None if best is None else float(best.value),
        None if best is None else best.number,
        pareto,
        wall_time_s,
    )
