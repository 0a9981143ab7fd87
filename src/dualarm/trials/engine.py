"""The trial engine: every simulation of a sweep or of ``dualarm reproduce`` runs here.

A :class:`Trial` is one run: a controller (and the dynamics model it believes in), a seed and
scenario overrides on a base scenario.
Its id is derived from its content (:func:`trial_id`), so a rerun, a reordered grid or an
extended one finds its finished trials again. :func:`run_trials` runs the unfinished trials of
a :class:`~dualarm.trials.store.TrialStore` on a pool of spawned local processes or on a
Dask cluster (:class:`Backend`); each worker writes its own trial into the store, atomically,
so a run killed at any instant loses at most the trials it was running.

Faults: a local worker process that dies (a segfault, ``os._exit``, the out-of-memory killer)
is recorded as the failure of the one trial it was running, with its exit code or signal,
and is replaced by a fresh process; the other trials go on. Each local worker is sent one
trial at a time over its own pipe, so the parent always knows which trial a dead worker was
running: no other trial is blamed or rerun. A Dask worker lost mid-trial gets the trial
retried once (on another or a restarted worker); lost again, the trial is recorded as failed.
:class:`TrialRun` counts the trials run, failed and retried, and tells the finished trials
it did not run again apart: resumed (finished before this store object's first run, e.g. by an
earlier ``dualarm reproduce`` into the same folder) or shared (finished by an earlier
:func:`run_trials` call on the same store object, e.g. another stage of this reproduction that
asks for the same trial id).
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import json
import multiprocessing
import os
import pickle
import re
import signal
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any

from dualarm.errors import ConfigError, WorkerLost
from dualarm.run import MODELS, simulate
from dualarm.scenario import Scenario
from dualarm.sim.result import TIMESERIES_FILE
from dualarm.trials.store import TrialRecord, TrialStore

__all__ = [
    "BACKENDS",
    "Backend",
    "Trial",
    "TrialOptions",
    "TrialRun",
    "WORKER_LOST",
    "WithFailures",
    "canonical",
    "describe_exit",
    "load_plugins",
    "open_store",
    "run_trial",
    "run_trials",
    "trial_id",
]

BACKENDS = ("local", "dask")
"""Where :func:`run_trials` runs trials: a local process pool, or a Dask cluster."""

_ID_DIGITS = 12

WORKER_LOST = WorkerLost.__name__
"""``error_type`` of a trial whose worker process died (or, on Dask, was lost twice) running it."""

_PLUGIN_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")


def load_plugins(names: Sequence[str], label: str = "plugins") -> tuple[str, ...]:
    """Import the plugin modules ``names`` (importable dotted module names), in order.

    A plugin is a module that adds to dualarm when imported, e.g. a controller with
    :func:`dualarm.control.register_controller`. Sweeps import their plugins before they are
    validated and in every worker before it runs a trial.

    Returns:
        The names, as a tuple.

    Raises:
        ConfigError: a name is not a dotted module name, or the module cannot be imported
            (the message names it and gives the import error).
    """
    if isinstance(names, (str, bytes)) or not isinstance(names, Sequence):
        raise ConfigError(f"{label} must be a list of module names, got {names!r}")
    for name in names:
        if not isinstance(name, str) or not _PLUGIN_NAME.fullmatch(name):
            raise ConfigError(
                f"{label}: {name!r} is not a module name (dotted Python identifiers, e.g. "
                "'my_lab.controllers', importable from the PYTHONPATH)"
            )
        try:
            importlib.import_module(name)
        except Exception as exc:  # any error of the plugin's own code: its message
            raise ConfigError(
                f"{label}: cannot import {name!r}: {type(exc).__name__}: {exc}"
            ) from None
    return tuple(names)


def describe_exit(exitcode: int | None) -> str:
    """How a process ended, from its exit code: "exit code 1", "killed by signal SIGSEGV"."""
    if exitcode is None:
        return "ended for an unknown reason"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        note = " (the out-of-memory killer sends it)" if name == "SIGKILL" else ""
        return f"killed by signal {name}{note}"
    if exitcode == 0:
        return "exit code 0 without reporting a result"
    return f"exit code {exitcode}"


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
        plugins: modules the worker imports before running the trial (:func:`load_plugins`),
            e.g. the one that registers ``controller``.
    """

    trial_id: str
    controller: str
    seed: int
    overrides: dict[str, Any] = field(default_factory=dict)
    scenario: str = ""
    stop_on_safety: bool = False
    model: str = "nominal"
    plugins: tuple[str, ...] = ()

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
        plugins: tuple[str, ...] = (),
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
            plugins: modules the worker imports first (:func:`load_plugins`).
        """
        tid = trial_id(controller, seed, scenario, stop_on_safety, model, plugins)
        return cls(tid, controller, seed, overrides, label, stop_on_safety, model, plugins)


def trial_id(  # noqa: PLR0913 - what a run depends on
    controller: str,
    seed: int,
    scenario: Scenario,
    stop_on_safety: bool = False,
    model: str = "nominal",
    plugins: tuple[str, ...] = (),
) -> str:
    """``<controller>-s<seed>-<12 hex digits>``: a SHA-256 of what the run depends on.

    The digits hash the controller, the seed and the fully resolved scenario (its name and
    description left out), ``stop_on_safety`` when it is set, ``model`` when it is not
    "nominal" and ``plugins`` when there are any (so the ids of trials without them are those
    they had before trials carried them).
    """
    content = scenario.to_dict()
    content.pop("name", None)
    content.pop("description", None)
    data: dict[str, Any] = {"controller": controller, "seed": seed, "scenario": content}
    if stop_on_safety:
        data["stop_on_safety"] = True
    if model != "nominal":
        data["model"] = model
    if plugins:
        data["plugins"] = list(plugins)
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
            A worker's death is recorded too (error_type "WorkerLost"), unless ``errors`` is
            empty: then it ends the run as :class:`~dualarm.errors.WorkerLost`.
    """

    retry_failed: bool = False
    timeseries: bool = True
    errors: tuple[type[BaseException], ...] = (Exception,)


@dataclass(frozen=True)
class TrialRun:
    """What :func:`run_trials` did.

    Attributes:
        n_trials: trials asked for.
        n_skipped: trials already finished when this call started (not run again): the
            resumed ones and the shared ones.
        n_run: trials run by this call (each counted once, retried or not).
        n_failed: trials run by this call that ended with status "error" (worker deaths
            included).
        n_lost: of those, the trials whose worker died running them (``error_type``
            :data:`WORKER_LOST`).
        n_retried: trials run a second time because their Dask worker was lost.
        n_shared: of the skipped trials, those an earlier :func:`run_trials` call on the same
            store object ran (another stage asked for the same trial id).
        ran_ids: the ids of the trials this call ran.
        shared_ids: the ids of the shared trials.
    """

    n_trials: int
    n_skipped: int
    n_run: int
    n_failed: int = 0
    n_lost: int = 0
    n_retried: int = 0
    n_shared: int = 0
    ran_ids: frozenset[str] = field(default=frozenset(), repr=False, compare=False)
    shared_ids: frozenset[str] = field(default=frozenset(), repr=False, compare=False)

    @property
    def n_resumed(self) -> int:
        """Skipped trials finished before this store object's first run (an earlier run's)."""
        return self.n_skipped - self.n_shared


@dataclass(frozen=True)
class WithFailures:
    """A progress callback that is also told how many trials failed.

    Where a plain callback is called as ``progress(*args)`` (:func:`run_trials`:
    ``(done, total)``), one wrapped in this is called as ``report(*args, failed)``, ``failed``
    the trials with status "error" among the ``done`` ones (None: a caller that does not
    count them).

    Attributes:
        report: the callback, taking the plain arguments and then ``failed``.
    """

    report: Callable[..., None]

    def __call__(self, *args: Any, failed: int | None = None) -> None:
        """Call ``report(*args, failed)``."""
        self.report(*args, failed)


def _tell(progress: Callable[..., None] | None, *args: Any, failed: int = 0) -> None:
    """Call ``progress(*args)``; a :class:`WithFailures` also gets ``failed``; None: nothing."""
    if isinstance(progress, WithFailures):
        progress(*args, failed=failed)
    elif progress is not None:
        progress(*args)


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
    common = _record_fields(trial)
    t0 = time.perf_counter()
    try:
        load_plugins(trial.plugins)
        scn = Scenario.from_dict(scenario, source=trial.scenario or None, overrides=trial.overrides)
        result = simulate(
            scn,
            trial.controller,
            seed=trial.seed,
            stop_on_safety=trial.stop_on_safety,
            model=trial.model,
        )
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
        won = store.commit(
            record, result, replace_error=opts.retry_failed, timeseries=opts.timeseries
        )
    if not won:
        other = store.record(trial.trial_id)
        return other if other is not None else record
    return record


def _record_fields(trial: Trial) -> dict[str, Any]:
    """The fields every record of ``trial`` shares, whatever its outcome."""
    return {
        "trial_id": trial.trial_id,
        "controller": trial.controller,
        "seed": trial.seed,
        "overrides": trial.overrides,
        "scenario": trial.scenario,
        "model": trial.model,
    }


def _needs_run(store: TrialStore, trial: Trial, opts: TrialOptions) -> bool:
    """Whether ``trial`` must run (unfinished, failed with ``retry_failed``, or no time series).

    A trial another stage ran metrics-only runs again when these options want its time series.
    """
    return _needs_run_of(store, trial, opts, store.record(trial.trial_id))


def _needs_run_of(
    store: TrialStore, trial: Trial, opts: TrialOptions, rec: TrialRecord | None
) -> bool:
    """:func:`_needs_run`, given the trial's record ``rec`` (None: unfinished)."""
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
    A worker that dies running a trial makes that trial's record (status "error",
    ``error_type`` :data:`WORKER_LOST`, the exit code or signal in ``error``); the other
    trials go on (see the module docstring).

    Args:
        store: the store the workers write into.
        trials: the trials (unique ids).
        scenarios: each trial's base scenario, by its ``Trial.scenario`` label.
        backend: where to run them (default: a local pool, one process per CPU).
        options: how workers run and record trials.
        progress: called as ``progress(done, total)`` with finished trials out of all, once
            before any runs and after each trial; a :class:`WithFailures` also gets the
            failed ones among them (finished earlier with status "error" included).

    The finished trials not run again are counted as shared when an earlier call on the same
    ``store`` object ran them (:meth:`TrialStore.ran_here`), else as resumed.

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
    failed_before = 0
    for trial in trials:
        rec = store.record(trial.trial_id)
        if _needs_run_of(store, trial, opts, rec):
            pending.append(trial)
        else:
            failed_before += rec is not None and rec.status == "error"
    total = len(trials)
    done = total - len(pending)
    ran_before = store.ran_here()
    pending_ids = {t.trial_id for t in pending}
    shared = frozenset(
        t.trial_id for t in trials if t.trial_id not in pending_ids and t.trial_id in ran_before
    )
    _tell(progress, done, total, failed=failed_before)
    n_failed = n_lost = n_retried = 0
    if pending:
        data = {label: scn.to_dict() for label, scn in scenarios.items()}
        jobs = [(t, data[t.scenario], str(store.root), opts) for t in pending]
        n = min(backend.n_workers, len(pending))
        run = _run_dask if backend.kind == "dask" else _run_local
        for outcome in run(jobs, n, backend.address):
            done += 1
            store.mark_ran(outcome.record.trial_id)
            n_failed += outcome.record.status == "error"
            n_lost += outcome.record.error_type == WORKER_LOST
            n_retried += outcome.retried
            _tell(progress, done, total, failed=failed_before + n_failed)
    return TrialRun(
        n_trials=total,
        n_skipped=total - len(pending),
        n_run=len(pending),
        n_failed=n_failed,
        n_lost=n_lost,
        n_retried=n_retried,
        n_shared=len(shared),
        ran_ids=frozenset(pending_ids),
        shared_ids=shared,
    )


_Job = tuple[Trial, Mapping[str, Any], str, TrialOptions]


@dataclass(frozen=True)
class _Outcome:
    """A finished trial's record, and whether it was run a second time to get it."""

    record: TrialRecord
    retried: bool = False


def _record_lost(job: _Job, cause: str, wall_time_s: float, pid: int | None) -> TrialRecord:
    """Record the trial of ``job`` as failed: its worker died (``cause``) running it.

    A worker that finished the trial and died afterwards left its record: that one stands.

    Raises:
        WorkerLost: ``TrialOptions.errors`` is empty (no failure is a trial's outcome: the
            run ends, and the trial stays unfinished for a rerun).
    """
    trial, _, out_dir, opts = job
    store = TrialStore(Path(out_dir))
    existing = store.record(trial.trial_id)
    if existing is not None and pid is not None and existing.pid == pid:
        return existing
    if pid is not None:
        store.discard_partial(trial.trial_id, pid)
    message = f"worker died: {cause}, while running this trial"
    if not opts.errors:
        raise WorkerLost(f"trial {trial.trial_id}: {message}")
    record = TrialRecord(
        **_record_fields(trial),
        status="error",
        wall_time_s=wall_time_s,
        error_type=WORKER_LOST,
        error=message,
        pid=pid,
    )
    if not store.commit(record, None, replace_error=opts.retry_failed):
        other = store.record(trial.trial_id)
        return other if other is not None else record
    return record


def _worker_loop(conn: Connection) -> None:
    """A local pool worker: run each job the parent sends, reply with its record.

    Says ``("ready", None)`` once started; then replies ``("ok", record)``, or
    ``("raised", exception)`` for an exception that is not a trial's outcome
    (``TrialOptions.errors``). Ends on ``None`` or when the parent is gone.
    """
    conn.send(("ready", None))
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        try:
            reply: tuple[str, Any] = ("ok", run_trial(*job))
        except Exception as exc:
            reply = ("raised", _portable(exc))
        conn.send(reply)


def _portable(exc: BaseException) -> BaseException:
    """``exc`` if it survives pickling, else a RuntimeError with its type, text and traceback."""
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:
        text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        return RuntimeError(f"{type(exc).__name__}: {exc}\n{text}")
    return exc


class _Worker:
    """One spawned worker process and its pipe; it runs one job at a time."""

    def __init__(self, context: Any) -> None:
        parent, child = context.Pipe()
        self.process = context.Process(target=_worker_loop, args=(child,), daemon=True)
        self.process.start()
        child.close()
        self.conn: Connection = parent
        self.job: _Job | None = None
        self.started = 0.0
        self.ready = False  # it started (its bootstrap, the main module's import, passed)

    def give(self, job: _Job) -> None:
        """Send ``job``; a worker already dead gets it too, and is found dead by its sentinel."""
        self.job, self.started = job, time.perf_counter()
        with contextlib.suppress(OSError):  # broken pipe: it died (e.g. at start-up)
            self.conn.send(job)

    def reply(self) -> tuple[str, Any] | None:
        """The job's reply, or None when there is none (yet, or the worker died)."""
        try:
            while self.conn.poll():
                reply: tuple[str, Any] = self.conn.recv()
                if reply[0] != "ready":
                    return reply
                self.ready = True
        except (EOFError, OSError):
            pass
        return None

    def stop(self, kill: bool = False) -> None:
        """End the process: asked to (it finishes its job first), or killed."""
        if kill:
            self.process.kill()
        with contextlib.suppress(OSError):
            self.conn.send(None)
        self.process.join(timeout=5.0)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()


def _run_local(jobs: Sequence[_Job], n_workers: int, address: str | None) -> Iterator[_Outcome]:
    """Yield each finished trial, from ``n_workers`` spawned processes, one job each at a time.

    A worker that dies is joined, its trial recorded with its exit code or signal
    (:func:`_record_lost`), and a fresh worker takes its place. A worker that dies before
    it has started (say, a script without the ``__main__`` guard) ends the run with
    :class:`~dualarm.errors.WorkerLost`: no trial is blamed for it.
    """
    # spawn: no fork of a process that may hold threads (pyarrow, Dask) or locks
    context = multiprocessing.get_context("spawn")
    queue = deque(jobs)
    workers = [_Worker(context) for _ in range(n_workers)]
    try:
        for worker in workers:
            worker.give(queue.popleft())
        while any(w.job is not None for w in workers):
            busy = [w for w in workers if w.job is not None]
            ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
            for k, worker in enumerate(workers):
                if worker.job is None or not {worker.conn, worker.process.sentinel} & ready:
                    continue
                job, reply = worker.job, worker.reply()
                if reply is None and worker.process.is_alive():
                    continue  # its pipe closed as it exits: wait for its exit code
                if reply is None:
                    worker.process.join()
                    cause = describe_exit(worker.process.exitcode)
                    if not worker.ready:  # not the trial's doing: every worker would die
                        raise WorkerLost(
                            f"a worker process died while starting ({cause}), before it ran "
                            "a trial; workers are spawned and import the main module, so a "
                            "script must start the run under `if __name__ == '__main__':`"
                        )
                    elapsed = time.perf_counter() - worker.started
                    record = _record_lost(job, cause, elapsed, worker.process.pid)
                    worker.conn.close()
                    workers[k] = worker = _Worker(context)  # the pool restarted
                elif reply[0] == "raised":
                    raise reply[1]
                else:
                    record = reply[1]
                worker.job = None
                if queue:
                    worker.give(queue.popleft())
                yield _Outcome(record)
    finally:
        for worker in workers:
            worker.stop(kill=worker.job is not None)  # a trial cut short stays unfinished


def _run_dask(jobs: Sequence[_Job], n_workers: int, address: str | None) -> Iterator[_Outcome]:
    """Yield each finished trial, from a Dask cluster (given, or a LocalCluster).

    A trial whose worker is lost (``KilledWorker``) is submitted once more; lost again, it
    is recorded as failed. The LocalCluster started here reports a loss at once
    (``allowed_failures=0``), so that one retry is the only one, and gives each worker one
    task at a time (``worker-saturation`` 1.0), so a loss suspects only the trial that was
    running. A given scheduler first retries as its own
    ``distributed.scheduler.allowed-failures`` says, and may also suspect tasks that were
    only queued on the lost worker (its ``worker-saturation``).
    """
    try:
        import dask  # noqa: PLC0415 - the cluster extra
        from dask.distributed import Client, KilledWorker, LocalCluster  # noqa: PLC0415
        from dask.distributed import as_completed as dask_completed  # noqa: PLC0415
    except ImportError:
        raise ConfigError(
            'the dask backend needs dask[distributed]: pip install "dualarm[cluster]"'
        ) from None
    cluster = None
    try:
        if address is None:
            # one task per worker at a time (saturation 1.0; the default queues a second one,
            # which a worker's death would blame too): only the trial that ran is suspected
            with dask.config.set({"distributed.scheduler.worker-saturation": 1.0}):
                cluster = LocalCluster(
                    n_workers=n_workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    scheduler_kwargs={"allowed_failures": 0},
                )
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

            def submit(job: _Job, attempt: int) -> Any:
                key = f"dualarm-trial-{job[0].trial_id}-{token}-{attempt}"
                return client.submit(run_trial, *job, pure=False, key=key)

            futures = [submit(job, 0) for job in jobs]
            job_of = {future.key: job for future, job in zip(futures, jobs)}
            attempts: dict[str, int] = {}
            t0 = time.perf_counter()
            pending = dask_completed(futures)
            for future in pending:
                job = job_of.pop(future.key)
                tid = job[0].trial_id
                try:
                    record = future.result()
                except KilledWorker as exc:
                    if attempts.get(tid, 0) == 0:
                        attempts[tid] = 1
                        again = submit(job, 1)
                        job_of[again.key] = job
                        pending.add(again)
                        continue
                    cause = f"Dask worker lost twice (the trial was retried once): {exc}"
                    record = _record_lost(job, cause, time.perf_counter() - t0, None)
                yield _Outcome(record, retried=attempts.get(tid, 0) > 0)
    finally:
        if cluster is not None:
            cluster.close()
