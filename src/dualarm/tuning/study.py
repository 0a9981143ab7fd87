"""Gain tuning with Optuna (the ``tune`` extra): one study per controller, resumable.

A study minimises the mean tracking error of one controller over every given scenario and
seed, subject to constraints that are constraints, not penalties folded into the objective
(Optuna's ``trial.set_constraint``; a trial is feasible when every value is <= 0):

- ``accel_violations``: executed joint-samples over a_max, summed over the runs (must be 0);
- ``saturation``: the largest torque saturation fraction of a run, minus 1 %;
- ``squeeze``: the largest peak squeeze (``internal_force_max_n``) minus the scenario's grip
  limit (``safety.grip_force_limit_n``); 0 on a task without an object;
- ``safety_stop``: the planned joint-samples of the runs a safety condition stopped and of
  those skipped after them (a stopped run counts as violating every joint throughout).

Runs use ``stop_on_safety``: a run that trips a safety condition ends there, and so does its
trial (the remaining scenario x seed runs are skipped; on the dask backend they all run); the
trial is then *infeasible*, never pruned silently. With ``multi_objective`` the study has two
objectives, the mean error and the peak executed ``|a| / a_max`` (its Pareto front);
``accel_violations`` is then left out of the constraints (the second objective measures the
same thing).

The parameters searched are those of the controller's ``Params.SEARCH_SPACE`` (a scalar
each; on a per-joint parameter it sets every joint), less any the scenario overrides fix
(``controllers.NAME.KEY``); the rest come from the scenario and its gains file.

**Counting and resuming.** ``trials = N`` asks for N *finished* trials: COMPLETE (feasible or
not) plus FAIL (the trial raised: divergence, an infeasible gain, ...; its error is kept as
the user attributes ``error_type`` and ``error``). A rerun of the same study (same storage
and name) continues it: it first marks the RUNNING trials of processes that are gone (a run
killed with SIGKILL) as FAIL with ``interrupted = true``, which are *not* counted, and
queues their parameters again, so the interrupted points are retried; then it runs exactly
the missing number of trials. A trial stopped by Ctrl-C is marked and queued the same way.
A study's settings (controller, scenarios, seeds, overrides, sampler, objectives) are stored
with it; a rerun with other settings is an error.

**Parallelism.** ``jobs = J`` runs J processes that share the storage, each a share of the
missing trials (a journal file storage suits several processes best); the ``dask`` backend
runs each trial's simulations on the trial engine's Dask cluster
(:mod:`dualarm.trials.engine`), batches of trials at a time, from this process.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import socket
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from dualarm.control.registry import CONTROLLERS
from dualarm.errors import ConfigError
from dualarm.scenario import Scenario, load_scenario
from dualarm.trials.engine import Backend, Trial, TrialOptions, open_store, run_trials
from dualarm.tuning.spec import (
    CONSTRAINTS,
    DEFAULT_STORAGE,
    SAMPLERS,
    SATURATION_MAX,
    Evaluation,
    RunOutcome,
    TuneSpec,
    constraint_names,
    evaluate,
    evaluation_of,
    load_scenarios,
    optuna_module,
    planned_samples,
    search_space,
)
from dualarm.tuning.storage import (
    INTERRUPTED,
    WORKER,
    StudyResult,
    count_finished,
    in_flight,
    open_study,
    pareto_front,
    recover_interrupted,
    study_result,
    worker_id,
)

__all__ = [
    "CONSTRAINTS",
    "DEFAULT_STORAGE",
    "INTERRUPTED",
    "SAMPLERS",
    "SATURATION_MAX",
    "Evaluation",
    "RunOutcome",
    "StudyResult",
    "TuneSpec",
    "count_finished",
    "evaluate",
    "open_study",
    "pareto_front",
    "run_study",
    "search_space",
    "study_result",
]

_ERROR_METRIC = "tracking_error_mean_rad"


def _suggest(trial: Any, spec: TuneSpec) -> dict[str, Any]:
    return {
        name: trial.suggest_float(name, r.low, r.high, log=r.log)
        for name, r in search_space(spec).items()
    }


def _record(trial: Any, spec: TuneSpec, ev: Evaluation) -> tuple[float, ...]:
    """Store a finished trial's constraints and measurements; its objective values."""
    names = constraint_names(spec.multi_objective)
    if hasattr(trial, "set_constraint"):  # Optuna >= 5; older ones read constraints_func
        for name in names:
            trial.set_constraint(name, ev.constraints[name])
    trial.set_user_attr("constraints", [ev.constraints[n] for n in names])
    trial.set_user_attr("feasible", all(ev.constraints[n] <= 0 for n in names))
    trial.set_user_attr("error_mean_rad", ev.error_mean_rad)
    trial.set_user_attr("peak_ratio", ev.peak_ratio)
    trial.set_user_attr("skipped_runs", ev.skipped)
    trial.set_user_attr("skipped_samples", ev.skipped_samples)
    trial.set_user_attr(
        "runs",
        [
            {
                "scenario": r.scenario,
                "seed": r.seed,
                "safety_stop": r.safety_stop,
                "tracking_error_mean_rad": r.metrics[_ERROR_METRIC],
                "accel_limit_violations": r.metrics["accel_limit_violations"],
                "accel_peak_ratio": r.metrics["accel_peak_ratio"],
                "planned_samples": r.planned_samples,
            }
            for r in ev.runs
        ],
    )
    if spec.multi_objective:
        return (ev.error_mean_rad, ev.peak_ratio)
    return (ev.error_mean_rad,)


def _fail(trial: Any, exc: BaseException) -> None:
    trial.set_user_attr("error_type", type(exc).__name__)
    trial.set_user_attr("error", str(exc).strip()[:2000])


class _Objective:
    """The in-process objective: evaluate a trial's parameters, record, return its values."""

    def __init__(self, spec: TuneSpec) -> None:
        self.spec = spec
        self.scenarios = load_scenarios(spec)
        self.samples = planned_samples(self.scenarios)

    def __call__(self, trial: Any) -> tuple[float, ...]:
        trial.set_user_attr(WORKER, worker_id())
        try:
            ev = evaluate(self.spec, _suggest(trial, self.spec), self.scenarios, self.samples)
        except Exception as exc:
            _fail(trial, exc)
            raise
        except KeyboardInterrupt:  # Ctrl-C: Optuna fails the trial; it is not its outcome
            trial.set_user_attr(INTERRUPTED, True)
            trial.study.enqueue_trial(dict(trial.params), user_attrs={"retry_of": trial.number})
            raise
        return _record(trial, self.spec, ev)


def _start_trial(study: Any, spec: TuneSpec) -> None:
    """Queue the scenario's own gains (the study's starting point) as its first trial."""
    if not spec.start_from_scenario or study.get_trials(deepcopy=False):
        return
    scn = load_scenario(spec.scenarios[0], overrides=dict(spec.overrides))
    own = scn.controller_params(spec.controller)
    ranges = search_space(spec)
    start = {}
    for name, r in ranges.items():
        value = own.get(name, getattr(CONTROLLERS[spec.controller].Params(), name))
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            start[name] = float(min(max(value, r.low), r.high))
    study.enqueue_trial(start, user_attrs={"start": True})


# ------------------------------------------------------------------ running a study


def run_study(spec: TuneSpec, progress: Callable[[int, int], None] | None = None) -> StudyResult:
    """Run (or continue) a study until it has ``spec.trials`` finished trials.

    Args:
        spec: the study.
        progress: called as ``progress(finished, trials)`` before, during and after.

    Raises:
        ConfigError: optuna missing, a bad storage, a study stored with other settings.
    """
    start = time.perf_counter()
    optuna = optuna_module()
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    study = open_study(spec)
    n_interrupted = 0
    first = before = count_finished(study)
    if progress is not None:
        progress(before, spec.trials)
    # rounds: a round whose worker processes died leaves trials to run (their own trials
    # are recorded as failed); stop when a round makes no progress
    while True:
        n_interrupted += recover_interrupted(study)
        _start_trial(study, spec)
        need = spec.trials - before - in_flight(study)
        if need <= 0:
            break
        if spec.backend == "dask":
            _run_engine(study, spec, need, progress)
        elif spec.jobs == 1:
            _run_here(study, spec, need, progress)
        else:
            _run_processes(spec, need, before, progress)
        now = count_finished(study)
        if now == before:  # e.g. every worker process failed before its first trial
            raise ConfigError(
                f"study {spec.study!r}: a round of {need} trials finished none (the worker "
                "processes ended without running a trial; run with --jobs 1 to see why)"
            )
        before = now
    after = count_finished(study)
    if progress is not None:
        progress(after, spec.trials)
    return study_result(spec, study, n_interrupted, after - first, time.perf_counter() - start)


def _progress_callback(
    spec: TuneSpec, progress: Callable[[int, int], None] | None
) -> list[Callable[[Any, Any], None]]:
    if progress is None:
        return []
    return [lambda study, _trial: progress(count_finished(study), spec.trials)]


def _run_here(
    study: Any, spec: TuneSpec, need: int, progress: Callable[[int, int], None] | None
) -> None:
    study.optimize(
        _Objective(spec),
        n_trials=need,
        catch=(Exception,),
        callbacks=_progress_callback(spec, progress),
    )


def _watch_parent(parent_pid: int) -> None:
    """End this worker when the tuner that started it is gone (e.g. killed with SIGKILL)."""
    while True:
        if os.getppid() != parent_pid:
            os._exit(3)
        time.sleep(0.5)


def _worker(spec: TuneSpec, n_trials: int, seed: int, parent_pid: int) -> None:
    """One of ``jobs`` processes: its share of the trials, on the shared storage."""
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    optuna = optuna_module()
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    study = open_study(spec, seed=seed)
    study.optimize(_Objective(spec), n_trials=n_trials, catch=(Exception,))


def _run_processes(
    spec: TuneSpec, need: int, before: int, progress: Callable[[int, int], None] | None
) -> None:
    """``spec.jobs`` spawned processes, each optimising its share on the shared storage."""
    n = min(spec.jobs, need)
    shares = [need // n + (1 if i < need % n else 0) for i in range(n)]
    seeds = np.random.SeedSequence([spec.sampler_seed, before]).generate_state(n)
    context = multiprocessing.get_context("spawn")
    procs = [
        context.Process(target=_worker, args=(spec, share, int(seed), os.getpid()))
        for share, seed in zip(shares, seeds)
    ]
    for p in procs:
        p.start()
    study = open_study(spec)
    try:
        while any(p.is_alive() for p in procs):
            if progress is not None:
                progress(count_finished(study), spec.trials)
            for p in procs:
                p.join(timeout=1.0 / len(procs))
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
            p.join()
    dead = [p for p in procs if p.exitcode not in (0, None)]
    if dead:
        _fail_crashed(study, [p.pid for p in dead if p.pid is not None])


def _fail_crashed(study: Any, pids: Sequence[int]) -> None:
    """A worker that died mid-trial: its trial is FAIL with that cause (counted)."""
    states = optuna_module().trial.TrialState
    host = socket.gethostname()
    names = {f"{host}:{pid}" for pid in pids}
    for t in study.get_trials(deepcopy=False, states=(states.RUNNING,)):
        if t.user_attrs.get(WORKER) in names:
            study._storage.set_trial_user_attr(t._trial_id, "error_type", "WorkerDied")
            study._storage.set_trial_user_attr(
                t._trial_id, "error", f"the worker process {t.user_attrs[WORKER]} died"
            )
            study._storage.set_trial_state_values(t._trial_id, state=states.FAIL)


# ------------------------------------------------------------------ the dask backend


@contextlib.contextmanager
def _cluster(spec: TuneSpec) -> Iterator[Backend]:
    """The engine's dask backend on one cluster for the whole study.

    With no address, one LocalCluster of ``spec.jobs`` single-threaded processes is started
    here and the engine connects to it: the engine would otherwise start a cluster for every
    batch of trials.
    """
    if spec.address is not None:
        yield Backend("dask", None, spec.address)
        return
    try:
        from dask.distributed import LocalCluster  # noqa: PLC0415 - the cluster extra
    except ImportError:
        raise ConfigError(
            'the dask backend needs dask[distributed]: pip install "dualarm[cluster]"'
        ) from None
    with LocalCluster(
        n_workers=spec.jobs, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        yield Backend("dask", None, cluster.scheduler_address)


def _run_engine(
    study: Any, spec: TuneSpec, need: int, progress: Callable[[int, int], None] | None
) -> None:
    """Ask batches of trials, run their simulations on the trial engine, tell the results."""
    optuna = optuna_module()
    states = optuna.trial.TrialState
    if spec.store_dir is None:
        raise ConfigError("the dask backend needs store_dir: a folder the workers share")
    scenarios = load_scenarios(spec)
    samples = planned_samples(scenarios)
    made = 0
    batch_size = spec.jobs if spec.address is None else (os.cpu_count() or 1)
    with _cluster(spec) as backend, open_store(spec.store_dir) as (store, _):
        while made < need:
            batch = [study.ask() for _ in range(min(batch_size, need - made))]
            made += len(batch)
            runs: dict[int, list[Trial]] = {}
            for t in batch:
                t.set_user_attr(WORKER, worker_id())
                params = _suggest(t, spec)
                runs[t.number] = [
                    _engine_trial(spec, scenarios[name], name, seed, params)
                    for name in spec.scenarios
                    for seed in range(spec.seeds)
                ]
            run_trials(
                store,
                [r for rs in runs.values() for r in rs],
                scenarios,
                backend,
                TrialOptions(timeseries=False),
            )
            for t in batch:
                try:
                    ev = evaluation_of(
                        [_outcome(store, r, scenarios, samples) for r in runs[t.number]]
                    )
                except Exception as exc:  # noqa: BLE001 - a failed run fails its trial
                    _fail(t, exc)
                    study.tell(t, state=states.FAIL)
                else:
                    study.tell(t, list(_record(t, spec, ev)))
                if progress is not None:
                    progress(count_finished(study), spec.trials)


def _engine_trial(
    spec: TuneSpec, scn: Scenario, label: str, seed: int, params: Mapping[str, Any]
) -> Trial:
    overrides = {f"controllers.{spec.controller}.{k}": v for k, v in sorted(params.items())}
    return Trial.for_scenario(
        spec.controller,
        seed,
        scn.with_overrides(overrides),
        overrides,
        label,
        stop_on_safety=True,
        model=spec.model,
    )


class _RunFailed(Exception):
    """A simulation of the trial engine ended in an error (its type and message)."""


def _outcome(
    store: Any, trial: Trial, scenarios: Mapping[str, Scenario], samples: Mapping[str, float]
) -> RunOutcome:
    rec = store.record(trial.trial_id)
    if rec is None:
        raise _RunFailed(f"run {trial.trial_id} has no record")
    if rec.status != "ok":
        raise _RunFailed(f"{rec.error_type}: {rec.error}")
    grip = float(scenarios[trial.scenario].safety.grip_force_limit_n)
    return RunOutcome(
        trial.scenario,
        trial.seed,
        store.metrics(trial.trial_id),
        rec.safety_stop,
        grip,
        samples[trial.scenario],
    )
