"""The trial engine: every simulation of a sweep or of ``dualarm reproduce`` runs here.

A :class:`Trial` is one run: a controller (and the dynamics model it believes in), a seed and
scenario overrides on a base scenario.
Its id is derived from its content (:func:`trial_id`), so a rerun, a reordered grid or an
extended one finds its finished trials again. :func:`run_trials` runs the unfinished trials of
a :class:`~dualarm.experiments.store.TrialStore` on a pool of spawned local processes or on a
Dask cluster (:class:`Backend`); each worker writes its own trial into the store, atomically,
so a run killed at any instant loses at most the trials it was running.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import multiprocessing
import os
import re
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dualarm.errors import ConfigError
from dualarm.experiments.store import TrialRecord, TrialStore
from dualarm.run import MODELS, simulate
from dualarm.sim.result import TIMESERIES_FILE
from dualarm.tasks.scenario import Scenario

__all__ = [
    "BACKENDS",
    "Backend",
    "Trial",
    "TrialOptions",
    "TrialRun",
    "canonical",
    "open_store",
    "run_trial",
    "run_trials",
    "trial_id",
]

BACKENDS = ("local", "dask")
"""Where :func:`run_trials` runs trials: a local process pool, or a Dask cluster."""

_ID_DIGITS = 12


def canonical(value: Any) -> str:
    """Compact, key-sorted, strict JSON: the text that ids and duplicate checks compare."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


@dataclass(frozen=True)
class Trial:
    """One run: a controller, its model, a seed and the scenario overrides.

    Attributes:
        trial_id: content-derived id ``<controller>-s<seed>-<hex>`` (:func:`trial_id`).
        controller: the controller's registry name.
        seed: the run's seed.
        overrides: dotted key -> value, on top of the base scenario.
        scenario: the base scenario's label (a shipped name or a file path): its key in the
            ``scenarios`` given to :func:`run_trials`, and the record's ``scenario``.
        stop_on_safety: end the run at its first safety-stop condition.
        model: the controller's dynamics, one of :data:`dualarm.run.MODELS` ("nominal":
            Pinocchio, "fuzzy": a fitted FuzzyDynamics), the ``model`` of ``simulate``.
    """

    trial_id: str
    controller: str
    seed: int
    overrides: dict[str, Any] = field(default_factory=dict)
    scenario: str = ""
    stop_on_safety: bool = False
    model: str = "nominal"

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ConfigError(f"unknown model {self.model!r}; valid: {', '.join(MODELS)}")

    def __hash__(self) -> int:
        return hash(self.trial_id)

    @classmethod
    def for_scenario(
        cls,
        controller: str,
        seed: int,
        scenario: Scenario,
        overrides: dict[str, Any],
        label: str,
        stop_on_safety: bool = False,
        model: str = "nominal",
    ) -> Trial:
        """The trial of ``controller`` and ``seed`` on ``scenario``, its id derived from them.

        Args:
            controller: the controller's registry name.
            seed: the run's seed.
            scenario: the resolved scenario the trial runs (its base with ``overrides``).
            overrides: the overrides on the base scenario ``label`` that give ``scenario``.
            label: the base scenario's label (``Trial.scenario``).
            stop_on_safety: end the run at its first safety-stop condition.
            model: the controller's dynamics ("nominal" or "fuzzy").
        """
        tid = trial_id(controller, seed, scenario, stop_on_safety, model)
        return cls(tid, controller, seed, overrides, label, stop_on_safety, model)


def trial_id(
    controller: str,
    seed: int,
    scenario: Scenario,
    stop_on_safety: bool = False,
    model: str = "nominal",
) -> str:
    """``<controller>-s<seed>-<12 hex digits>``: a SHA-256 of what the run depends on.

    The digits hash the controller, the seed and the fully resolved scenario (its name and
    description left out), ``stop_on_safety`` when it is set and ``model`` when it is not
    "nominal" (so the ids of nominal-model trials are those they had before trials carried a
    model).
    """
    content = scenario.to_dict()
    content.pop("name", None)
    content.pop("description", None)
    data: dict[str, Any] = {"controller": controller, "seed": seed, "scenario": content}
    if stop_on_safety:
        data["stop_on_safety"] = True
    if model != "nominal":
        data["model"] = model
    digest = hashlib.sha256(canonical(data).encode()).hexdigest()[:_ID_DIGITS]
    return f"{controller}-s{seed}-{digest}"


@dataclass(frozen=True)
class Backend:
    """Where trials run.

    Attributes:
        kind: "local" (a ``ProcessPoolExecutor`` of spawned processes) or "dask"
            (``dask.distributed``).
        workers: processes of the local pool or of the LocalCluster the dask backend starts
            (default: ``os.cpu_count()``, at most one per pending trial).
        address: dask only: a running scheduler, ``tcp://HOST:PORT``; None starts (and
            closes) a LocalCluster of ``workers`` single-threaded processes.

    Raises:
        ConfigError: unknown kind, bad workers or address.
    """

    kind: str = "local"
    workers: int | None = None
    address: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in BACKENDS:
            raise ConfigError(f"unknown backend {self.kind!r}; valid: {', '.join(BACKENDS)}")
        workers = self.workers
        if workers is not None and (
            isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
        ):
            raise ConfigError(
                f"workers must be an int >= 1 (or None: one per CPU), got {workers!r}"
            )
        if self.address is not None:
            self._check_address(self.address)

    def _check_address(self, address: str) -> None:
        if self.kind != "dask":
            raise ConfigError(
                f"address {address!r} is only used by the dask backend (backend={self.kind!r})"
            )
        if not re.fullmatch(r"(tcp|tls)://\S+:\d+", address):
            raise ConfigError(
                f"address must be a Dask scheduler address tcp://HOST:PORT, got {address!r}"
            )
        if self.workers is not None:
            raise ConfigError(
                "workers sets the size of a local pool or LocalCluster; with an address the "
                "cluster's own workers run the trials (leave workers unset)"
            )

    @property
    def n_workers(self) -> int:
        """The worker count asked for (``os.cpu_count()`` by default)."""
        return self.workers or os.cpu_count() or 1


@dataclass(frozen=True)
class TrialOptions:
    """How a worker runs and records its trial.

    Attributes:
        retry_failed: run again a trial whose record has status "error".
        timeseries: write each ok trial's ``timeseries.parquet`` (False: metrics only).
        errors: the exceptions that are a trial's outcome, recorded with status "error";
            any other exception propagates (and ends the run). Default: every Exception.
    """

    retry_failed: bool = False
    timeseries: bool = True
    errors: tuple[type[BaseException], ...] = (Exception,)


@dataclass(frozen=True)
class TrialRun:
    """What :func:`run_trials` did.

    Attributes:
        n_trials: trials asked for.
        n_skipped: trials already finished before this run (not run again).
        n_run: trials run by this call.
    """

    n_trials: int
    n_skipped: int
    n_run: int


@contextlib.contextmanager
def open_store(out_dir: str | os.PathLike[str]) -> Iterator[tuple[TrialStore, int]]:
    """Hold the lock of the store in ``out_dir`` (created), its stale temp folders removed.

    Yields:
        The store and how many stale temp folders were removed.

    Raises:
        ConfigError: another run holds the lock.
    """
    store = TrialStore(Path(out_dir).expanduser().resolve())
    with store.lock():
        yield store, store.clean_stale()


def run_trial(
    trial: Trial,
    scenario: Mapping[str, Any],
    out_dir: str | os.PathLike[str],
    options: TrialOptions | None = None,
) -> TrialRecord:
    """Run one trial and write it into the store; the function each worker calls.

    Any exception in ``options.errors`` from building the task or simulating
    (``UnreachablePose``, ``InfeasibleTrajectory``, ``SimulationDiverged``, ...) is recorded
    as the trial's error, not raised. A trial already finished (ok, or error without
    ``retry_failed``) is not run again: its existing record is returned.

    Args:
        trial: the trial.
        scenario: its base scenario as JSON data (``Scenario.to_dict()``), so that workers on
            other machines need no scenario file.
        out_dir: the store's folder (on a filesystem the worker shares).
        options: how to run and record it (default: :class:`TrialOptions`).
    """
    opts = options or TrialOptions()
    store = TrialStore(Path(out_dir))
    existing = store.record(trial.trial_id)
    if existing is not None and not _needs_run(store, trial, opts):
        return existing
    common: dict[str, Any] = {
        "trial_id": trial.trial_id,
        "controller": trial.controller,
        "seed": trial.seed,
        "overrides": trial.overrides,
        "scenario": trial.scenario,
        "model": trial.model,
    }
    t0 = time.perf_counter()
    try:
        scn = Scenario.from_dict(scenario, source=trial.scenario or None,
                                 overrides=trial.overrides)  # fmt: skip
        result = simulate(scn, trial.controller, seed=trial.seed,
                          stop_on_safety=trial.stop_on_safety, model=trial.model)  # fmt: skip
    except opts.errors as exc:  # a failure of the run is this trial's outcome
        record = TrialRecord(
            **common,
            status="error",
            wall_time_s=time.perf_counter() - t0,
            error_type=type(exc).__name__,
            error=str(exc),
            traceback="".join(traceback.format_exception(type(exc), exc, exc.__traceback__)),
        )
        won = store.commit(record, None, replace_error=opts.retry_failed)
    else:
        stop = result.info.get("safety_stop")
        record = TrialRecord(
            **common,
            status="ok",
            wall_time_s=time.perf_counter() - t0,
            completed=bool(result.info.get("completed", True)),
            safety_stop=None if stop is None else str(stop["reason"]),
        )
        won = store.commit(record, result, replace_error=opts.retry_failed,
                           timeseries=opts.timeseries)  # fmt: skip
    if not won:
        other = store.record(trial.trial_id)
        return other if other is not None else record
    return record


def _needs_run(store: TrialStore, trial: Trial, opts: TrialOptions) -> bool:
    """Whether ``trial`` must run (unfinished, failed with ``retry_failed``, or no time series).

    A trial another stage ran metrics-only runs again when these options want its time series.
    """
    rec = store.record(trial.trial_id)
    if rec is None:
        return True
    if rec.status == "error":
        return opts.retry_failed
    return opts.timeseries and not (store.path(trial.trial_id) / TIMESERIES_FILE).is_file()


def run_trials(
    store: TrialStore,
    trials: Sequence[Trial],
    scenarios: Mapping[str, Scenario],
    backend: Backend | None = None,
    options: TrialOptions | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> TrialRun:
    """Run the unfinished trials into ``store``; hold its lock (:func:`open_store`) meanwhile.

    Finished trials (status ok or error) are skipped; ``options.retry_failed`` also reruns
    the trials whose status is "error", and a trial finished without its time series (run
    metrics-only by another stage) runs again when ``options.timeseries`` asks for them.

    Args:
        store: the store the workers write into.
        trials: the trials (unique ids).
        scenarios: each trial's base scenario, by its ``Trial.scenario`` label.
        backend: where to run them (default: a local pool, one process per CPU).
        options: how workers run and record trials.
        progress: called as ``progress(done, total)`` with finished trials out of all, once
            before any runs and after each trial.

    Raises:
        ConfigError: a trial's scenario label is not in ``scenarios``; dask missing (with
            the install hint).
    """
    backend = backend or Backend()
    opts = options or TrialOptions()
    missing = sorted({t.scenario for t in trials} - set(scenarios))
    if missing:
        raise ConfigError(f"no base scenario given for {', '.join(map(repr, missing))}")
    pending = []
    for trial in trials:
        if _needs_run(store, trial, opts):
            pending.append(trial)
    total = len(trials)
    done = total - len(pending)
    if progress is not None:
        progress(done, total)
    if pending:
        data = {label: scn.to_dict() for label, scn in scenarios.items()}
        jobs = [(t, data[t.scenario], str(store.root), opts) for t in pending]
        n = min(backend.n_workers, len(pending))
        run = _run_dask if backend.kind == "dask" else _run_local
        for _ in run(jobs, n, backend.address):
            done += 1
            if progress is not None:
                progress(done, total)
    return TrialRun(n_trials=total, n_skipped=total - len(pending), n_run=len(pending))


_Job = tuple[Trial, Mapping[str, Any], str, TrialOptions]


def _run_local(jobs: Sequence[_Job], n_workers: int, address: str | None) -> Iterator[Any]:
    """Yield each finished trial's record, from a pool of ``n_workers`` spawned processes."""
    # spawn: no fork of a process that may hold threads (pyarrow, Dask) or locks
    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=n_workers, mp_context=context)
    try:
        futures = [pool.submit(run_trial, *job) for job in jobs]
        for future in as_completed(futures):
            yield future.result()
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _run_dask(jobs: Sequence[_Job], n_workers: int, address: str | None) -> Iterator[Any]:
    """Yield each finished trial's record, from a Dask cluster (given, or a LocalCluster)."""
    try:
        from dask.distributed import Client, LocalCluster  # noqa: PLC0415 - the cluster extra
        from dask.distributed import as_completed as dask_completed  # noqa: PLC0415
    except ImportError:
        raise ConfigError(
            'the dask backend needs dask[distributed]: pip install "dualarm[cluster]"'
        ) from None
    cluster = None
    try:
        if address is None:
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)  # fmt: skip
            client = Client(cluster)
        else:
            try:
                client = Client(address, timeout=30)
            except (OSError, TimeoutError) as exc:
                raise ConfigError(
                    f"cannot connect to the Dask scheduler at {address!r}: {exc}"
                ) from None
        with client:
            token = os.urandom(4).hex()
            futures = [
                client.submit(
                    run_trial, *job, pure=False, key=f"dualarm-trial-{job[0].trial_id}-{token}"
                )  # fmt: skip
                for job in jobs
            ]
            for future in dask_completed(futures):
                yield future.result()
    finally:
        if cluster is not None:
            cluster.close()
