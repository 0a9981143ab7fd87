"""A tuning study's definition and the evaluation of one trial (see :mod:`.tuning`).

:class:`TuneSpec` says what is tuned, on what, with what budget, stored where;
:func:`search_space` the parameters searched (the controller's own declaration);
:func:`evaluate` runs one trial's parameters on every scenario x seed and gives its
:class:`Evaluation`: the objective, the peak ratio and the constraint values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dualarm.control.base import SearchRange
from dualarm.control.registry import CONTROLLERS
from dualarm.errors import ConfigError
from dualarm.run import MODELS, simulate
from dualarm.scenario import Scenario, load_scenario
from dualarm.tasks.registry import build_task
from dualarm.trials.engine import Backend

__all__ = [
    "CONSTRAINTS",
    "DEFAULT_STORAGE",
    "MULTI_OBJECTIVE",
    "OBJECTIVE",
    "SAMPLERS",
    "SATURATION_MAX",
    "Evaluation",
    "RunOutcome",
    "TuneSpec",
    "constraint_names",
    "evaluate",
    "evaluation_of",
    "load_scenarios",
    "optuna_module",
    "planned_samples",
    "search_space",
]

DEFAULT_STORAGE = "sqlite:///tune.db"
"""The storage a study goes to by default: an SQLite file in the working directory."""

SAMPLERS = ("tpe", "cmaes")
"""The samplers a study may use."""

SATURATION_MAX = 0.01
"""The largest torque saturation fraction a feasible run may have."""

CONSTRAINTS = ("accel_violations", "saturation", "squeeze", "safety_stop")
"""The constraint names of a trial (feasible: every value <= 0)."""

OBJECTIVE = "mean tracking_error_mean_rad over scenarios x seeds"
MULTI_OBJECTIVE = OBJECTIVE + "; max accel_peak_ratio"

_ERROR_METRIC = "tracking_error_mean_rad"


def optuna_module() -> Any:
    """The ``optuna`` module, or ConfigError with the install hint."""
    try:
        import optuna  # noqa: PLC0415 - the tune extra
    except ImportError:
        raise ConfigError('tuning needs optuna: pip install "dualarm[tune]"') from None
    return optuna


@dataclass(frozen=True)
class TuneSpec:
    """One tuning study: what is tuned, on what, with what budget, stored where.

    Attributes:
        controller: the controller's registry name.
        scenarios: shipped scenario names or TOML paths; every trial runs all of them.
        trials: finished trials the study must have (complete + failed), >= 1.
        seeds: runs per scenario, with seeds 0 .. seeds - 1, >= 1.
        study: the study's name in the storage.
        storage: an Optuna RDB URL (``sqlite:///tune.db``, ``postgresql://...``) or a journal
            file (a path ending in ``.log`` or ``.journal``, or ``journal:PATH``).
        overrides: dotted scenario overrides applied to every scenario (``--set``); a
            ``controllers.<controller>.KEY`` override fixes that parameter.
        params: the parameters to search (None: the whole search space less the fixed ones).
        model: the controller's dynamics, "nominal" or "fuzzy".
        sampler: "tpe" or "cmaes".
        sampler_seed: seed of the sampler (the study seed).
        multi_objective: minimise (error, peak |a|/a_max) instead of the error alone.
        jobs: processes sharing the storage (local backend), or LocalCluster workers (dask).
        backend: "local" (``jobs`` processes) or "dask" (the trial engine's cluster).
        address: dask only: a running scheduler ``tcp://HOST:PORT``.
        store_dir: dask only: the trial engine's store of the simulations (resumable).
        start_from_scenario: queue the scenario's own gains as the study's first trial.
    """

    controller: str
    scenarios: tuple[str, ...]
    trials: int
    seeds: int
    study: str
    storage: str = DEFAULT_STORAGE
    overrides: Mapping[str, Any] = field(default_factory=dict)
    params: tuple[str, ...] | None = None
    model: str = "nominal"
    sampler: str = "tpe"
    sampler_seed: int = 0
    multi_objective: bool = False
    jobs: int = 1
    backend: str = "local"
    address: str | None = None
    store_dir: str | None = None
    start_from_scenario: bool = True

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise ConfigError(
                f"unknown controller {self.controller!r}; valid: {', '.join(CONTROLLERS)}"
            )
        for name in ("trials", "seeds", "jobs"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {value!r}")
        if not self.scenarios:
            raise ConfigError("scenarios: give at least one scenario")
        if not self.study.strip():
            raise ConfigError("study: the study needs a name")
        if self.sampler not in SAMPLERS:
            raise ConfigError(f"unknown sampler {self.sampler!r}; valid: {', '.join(SAMPLERS)}")
        if self.model not in MODELS:
            raise ConfigError(f"unknown model {self.model!r}; valid: {', '.join(MODELS)}")
        Backend(self.backend, None, self.address)  # checks the backend and the address
        search_space(self)  # checks the named parameters

    def fixed(self) -> dict[str, Any]:
        """The controller parameters the overrides fix: KEY -> value."""
        prefix = f"controllers.{self.controller}."
        return {k[len(prefix) :]: v for k, v in self.overrides.items() if k.startswith(prefix)}

    def settings(self) -> dict[str, Any]:
        """What makes a study this study: stored with it and checked on every rerun."""
        return {
            "controller": self.controller,
            "model": self.model,
            "scenarios": list(self.scenarios),
            "seeds": list(range(self.seeds)),
            "overrides": {k: self.overrides[k] for k in sorted(self.overrides)},
            "search_space": {k: list(v) for k, v in search_space(self).items()},
            "sampler": self.sampler,
            "sampler_seed": self.sampler_seed,
            "objective": MULTI_OBJECTIVE if self.multi_objective else OBJECTIVE,
            "constraints": list(constraint_names(self.multi_objective)),
        }


def search_space(spec: TuneSpec) -> dict[str, SearchRange]:
    """The parameters a study searches and their ranges (the controller's declaration).

    Raises:
        ConfigError: a parameter in ``spec.params`` has no search space (the message lists
            the controller's searchable parameters), or is also fixed by an override.
    """
    params = CONTROLLERS[spec.controller].Params
    fixed = spec.fixed()
    if spec.params is None:
        return {k: v for k, v in params.search_space().items() if k not in fixed}
    declared = params.search_space(on_request=True)
    out = {}
    for name in spec.params:
        if name not in declared:
            raise ConfigError(
                f"parameter {name!r} of controller {spec.controller!r} has no search space; "
                f"searchable: {', '.join(declared)} (fix others with --set "
                f"controllers.{spec.controller}.KEY=VALUE)"
            )
        if name in fixed:
            raise ConfigError(
                f"parameter {name!r} is both searched and fixed by "
                f"controllers.{spec.controller}.{name} = {fixed[name]!r}; do one"
            )
        out[name] = declared[name]
    if not out:
        raise ConfigError("params: name at least one parameter to search")
    return out


def constraint_names(multi_objective: bool) -> tuple[str, ...]:
    """The constraints of a study: :data:`CONSTRAINTS`, less the violations with two objectives.

    With two objectives the peak ratio, then an objective, measures the violations.
    """
    return CONSTRAINTS[1:] if multi_objective else CONSTRAINTS


# ------------------------------------------------------------------ evaluating one trial


@dataclass(frozen=True)
class RunOutcome:
    """One run of a trial: its scenario and seed, its metrics and how it ended.

    Attributes:
        scenario: the scenario's label.
        seed: the run's seed.
        metrics: the run's metrics (over the record up to a safety stop).
        safety_stop: the safety condition that stopped the run, or None.
        grip_limit_n: the scenario's grip force limit [N].
        planned_samples: joint-samples of the whole run (joints x control periods of the
            reference), what a stopped run counts in the ``safety_stop`` constraint.
    """

    scenario: str
    seed: int
    metrics: Mapping[str, float]
    safety_stop: str | None
    grip_limit_n: float
    planned_samples: float = 0.0


@dataclass(frozen=True)
class Evaluation:
    """A trial's outcome over its runs: objective, peak ratio and constraint values.

    Attributes:
        error_mean_rad: mean of the runs' ``tracking_error_mean_rad`` (the objective).
        peak_ratio: the largest ``accel_peak_ratio`` of the runs.
        constraints: name -> value (feasible: every value <= 0).
        runs: the runs, in the order they ran.
        skipped: runs not made because an earlier one stopped on a safety condition.
        skipped_samples: their planned joint-samples.
    """

    error_mean_rad: float
    peak_ratio: float
    constraints: dict[str, float]
    runs: tuple[RunOutcome, ...]
    skipped: int = 0
    skipped_samples: float = 0.0

    @property
    def feasible(self) -> bool:
        """Every constraint value <= 0."""
        return all(v <= 0.0 for v in self.constraints.values())


def evaluation_of(
    runs: Sequence[RunOutcome], skipped: int = 0, skipped_samples: float = 0.0
) -> Evaluation:
    """The objective, peak ratio and constraints of a trial's runs (see the module docstring).

    A run stopped on a safety condition counts as violating every joint for its whole
    planned length in ``safety_stop``, and so does each run skipped after it
    (``skipped_samples``, their planned joint-samples): a stopped trial is then more
    infeasible than any trial whose runs all finished, however long it ran before it stopped
    (a stop at the first spike must not look better than a run with a few violations).
    """
    errors = [float(r.metrics[_ERROR_METRIC]) for r in runs]
    squeeze = [
        float(r.metrics["internal_force_max_n"]) - r.grip_limit_n
        for r in runs
        if math.isfinite(r.metrics.get("internal_force_max_n", math.nan))
    ]
    constraints = {
        "accel_violations": float(sum(r.metrics["accel_limit_violations"] for r in runs)),
        "saturation": max(float(r.metrics["torque_saturation_fraction"]) for r in runs)
        - SATURATION_MAX,
        "squeeze": max(squeeze) if squeeze else 0.0,
        "safety_stop": float(
            sum(max(r.planned_samples, 1.0) for r in runs if r.safety_stop is not None)
        )
        + float(skipped_samples),
    }
    peak = max(float(r.metrics["accel_peak_ratio"]) for r in runs)
    value = float(np.mean(errors))
    if not (math.isfinite(value) and math.isfinite(peak)):
        raise ConfigError(f"a run's metrics are not finite (error {value}, peak ratio {peak})")
    return Evaluation(value, peak, constraints, tuple(runs), skipped, float(skipped_samples))


def load_scenarios(spec: TuneSpec) -> dict[str, Scenario]:
    """The study's scenarios by name, its overrides applied."""
    return {name: load_scenario(name, overrides=dict(spec.overrides)) for name in spec.scenarios}


def planned_samples(scenarios: Mapping[str, Scenario]) -> dict[str, float]:
    """Joint-samples of a whole run of each scenario: joints x control periods of its reference.

    Builds each task once (its IK and planning), as :func:`dualarm.run.simulate` would.
    """
    out = {}
    for name, scn in scenarios.items():
        task = build_task(scn)
        steps = max(round(task.reference.duration / scn.timing.control_dt_s), 1)
        out[name] = float(task.robot.nv * steps)
    return out


def evaluate(
    spec: TuneSpec,
    params: Mapping[str, Any],
    scenarios: Mapping[str, Scenario] | None = None,
    samples: Mapping[str, float] | None = None,
) -> Evaluation:
    """Run one trial's parameters on every scenario x seed, in this process.

    Runs stop at their first safety condition; after such a run the rest are skipped.
    ``scenarios`` and ``samples`` (:func:`load_scenarios`, :func:`planned_samples`) may be
    given to build them once per study.

    Raises:
        DualArmError: from building or running a run (an infeasible gain, divergence, ...).
    """
    scns = dict(scenarios) if scenarios is not None else load_scenarios(spec)
    planned = dict(samples) if samples is not None else planned_samples(scns)
    pairs = [(name, seed) for name in spec.scenarios for seed in range(spec.seeds)]
    runs: list[RunOutcome] = []
    for k, (name, seed) in enumerate(pairs):
        scn = scns[name]
        res = simulate(
            scn,
            spec.controller,
            seed=seed,
            controller_params=dict(params),
            stop_on_safety=True,
            model=spec.model,
        )
        stop = res.info.get("safety_stop")
        runs.append(
            RunOutcome(
                name,
                seed,
                dict(res.metrics),
                None if stop is None else str(stop["reason"]),
                float(scn.safety.grip_force_limit_n),
                planned[name],
            )
        )
        if stop is not None:
            rest = pairs[k + 1 :]
            return evaluation_of(runs, len(rest), sum(planned[n] for n, _ in rest))
    return evaluation_of(runs)


# ------------------------------------------------------------------ storage and study
