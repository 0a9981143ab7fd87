"""The friction grasp in the reproduction: its runs, one by one or on the trial engine.

:func:`run_friction_grasp` runs a scenario with ``task.grasp.mode = "friction"`` and one
controller, with the internal-force layer "auto" (on), forced on or off, and returns what a
comparison of the grasp needs (docs/grasp.md's tables come from it).

:func:`run_grasp` runs the reproduction's grasp section on the trial engine: the three
:data:`GRASP_ARMS` (the composite with and without internal-force regulation, PID with it) on
both binding :data:`~dualarm.experiments.paper.SCENARIOS`, with their time series, stored and
resumable like every other stage; a run that fails is recorded with its error, not a crash of
the reproduction. The section's table and figures are
:func:`dualarm.experiments.grasp_section.experiment_grasp`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import DualArmError
from dualarm.experiments.ablation import ABLATION, RIGID_VARIANT, variant_params
from dualarm.experiments.labels import PID
from dualarm.experiments.paper import GRASP_REGULATED, GRASP_UNREGULATED, SCENARIOS
from dualarm.run import simulate
from dualarm.scenario import Scenario, load_scenario
from dualarm.sim.result import SimResult
from dualarm.tasks.handling_metrics import internal_force_series_n, slip_series_mm
from dualarm.trials.engine import Backend, Trial, TrialOptions, TrialRun, run_trials
from dualarm.trials.store import TrialStore

__all__ = [
    "GRASP_ARMS",
    "PID_ARM",
    "REGULATED",
    "UNREGULATED",
    "GraspArm",
    "GraspKey",
    "GraspOutcome",
    "GraspRun",
    "GraspRuns",
    "grasp_trials",
    "weld_trials",
    "run_friction_grasp",
    "run_grasp",
]


@dataclass(frozen=True, eq=False)
class GraspRun:
    """A friction-grasp run's figures.

    Attributes:
        metrics: every metric of the run (the joint metrics and the handling task's, with
            ``slip_max_mm``, ``box_dropped``, ``internal_force_error_rms_n``,
            ``squeeze_setpoint_n``, ``friction_margin_min``).
        t_s: record times [s], (T,).
        squeeze_n: the squeeze through the box at each step [N], (T,).
        setpoint_n: the squeeze set-point [N].
        slip_mm: each pad's slip over the box at each step [mm], (T, 2).
        safety_stop: the first safety event (reason, time, where, value) or None.
        result: the full :class:`SimResult`.
    """

    metrics: dict[str, float]
    t_s: NDArray[np.float64]
    squeeze_n: NDArray[np.float64]
    setpoint_n: float
    slip_mm: NDArray[np.float64]
    safety_stop: dict[str, Any] | None
    result: SimResult


def run_friction_grasp(  # noqa: PLR0913 - the documented keywords of one run
    scenario: Scenario | str | Path,
    controller: str = "composite",
    internal_force: bool | str = "auto",
    seed: int = 0,
    overrides: Mapping[str, Any] | None = None,
    controller_params: Mapping[str, Any] | None = None,
) -> GraspRun:
    """Run ``scenario`` with the friction grasp and ``controller``; return its figures.

    Args:
        scenario: a Scenario, a shipped name or a TOML path.
        controller: a registered controller name.
        internal_force: the layer: "auto" (on, the grasp being friction), True or False.
        seed: the run's seed.
        overrides: more dotted-key overrides (``task.grasp.mode`` is set to "friction").
        controller_params: parameters on top of the scenario's.
    """
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    scn = scn.with_overrides({"task.grasp.mode": "friction", **(overrides or {})})
    params = {**(controller_params or {}), "internal_force": internal_force}
    res = simulate(scn, controller=controller, seed=seed, controller_params=params)
    return GraspRun(
        metrics=dict(res.metrics),
        t_s=np.asarray(res.t),
        squeeze_n=internal_force_series_n(res),
        setpoint_n=float(res.metrics["squeeze_setpoint_n"]),
        slip_mm=slip_series_mm(res),
        safety_stop=res.info.get("safety_stop"),
        result=res,
    )


class GraspArm(NamedTuple):
    """One arm of the grasp section: an ablation variant with the friction grasp.

    Attributes:
        variant: the :data:`~dualarm.experiments.ablation.ABLATION` variant whose controller,
            parameters and model the arm runs; its weld run on the same scenario (the
            ablation's) is the arm's weld counterpart.
        internal_force: the internal-force layer on (True) or off (False).
    """

    variant: str
    internal_force: bool


REGULATED = GRASP_REGULATED
"""The composite (ours, the rigid-body model) with internal-force regulation."""
UNREGULATED = GRASP_UNREGULATED
"""The same composite without the layer: the squeeze is the reference's inward offset alone."""
PID_ARM = "PID, regulation"
"""PID with the same internal-force layer (the default, "auto", of a friction grasp): the
baseline gets the layer ours gets, so the comparison is of the joint controllers."""

GRASP_ARMS: dict[str, GraspArm] = {
    REGULATED: GraspArm(RIGID_VARIANT, True),
    UNREGULATED: GraspArm(RIGID_VARIANT, False),
    PID_ARM: GraspArm(PID, True),
}
"""The grasp section's arms, label -> :class:`GraspArm`, in the order of its table."""

GraspKey = tuple[str, str, int]
"""(arm label, scenario name, seed): one run of the grasp section."""


def _trials(
    label: str,
    variant: str,
    overrides: Mapping[str, Any],
    seeds: Sequence[int],
    scenarios: Mapping[str, Scenario],
) -> list[tuple[GraspKey, Trial]]:
    """The trials of ``variant`` with ``overrides`` (on top of its own) on ``scenarios``."""
    controller, _, model = ABLATION[variant]
    own = {f"controllers.{controller}.{k}": v for k, v in sorted(variant_params(variant).items())}
    both = {**own, **overrides}
    out = []
    for name, base in scenarios.items():
        scn = base.with_overrides(both)
        for seed in seeds:
            trial = Trial.for_scenario(controller, int(seed), scn, both, name, model=model)
            out.append(((label, name, int(seed)), trial))
    return out


def grasp_trials(
    seeds: Sequence[int],
    scenarios: Mapping[str, Scenario] | None = None,
    arms: Mapping[str, GraspArm] = GRASP_ARMS,
    overrides: Mapping[str, Any] | None = None,
) -> list[tuple[GraspKey, Trial]]:
    """The engine trials of the grasp section: every arm, scenario and seed.

    An arm runs its variant's parameters (with the tuned ones, as the ablation does) and
    model, the friction grasp and its internal-force setting; runs go to their end (no
    safety stop), so a slip or a drop shows in the whole record.

    Args:
        seeds: the seeds, each run on every arm and scenario.
        scenarios: the loaded scenarios by name, in order (default: the binding
            :data:`SCENARIOS`).
        arms: the arms (default: :data:`GRASP_ARMS`).
        overrides: more overrides of every run (e.g. a shorter task, for a test).

    Returns:
        ((arm, scenario, seed), trial) pairs: arm by arm, scenario by scenario, seed by seed.
    """
    scns = dict(scenarios) if scenarios is not None else {s: load_scenario(s) for s in SCENARIOS}
    out = []
    for label, arm in arms.items():
        controller = ABLATION[arm.variant].controller
        grasp = {
            "task.grasp.mode": "friction",
            f"controllers.{controller}.internal_force": arm.internal_force,
        }
        out += _trials(label, arm.variant, {**grasp, **(overrides or {})}, seeds, scns)
    return out


def weld_trials(
    seeds: Sequence[int],
    scenarios: Mapping[str, Scenario] | None = None,
    arms: Mapping[str, GraspArm] = GRASP_ARMS,
    overrides: Mapping[str, Any] | None = None,
) -> list[tuple[GraspKey, Trial]]:
    """The weld counterparts of the arms: each arm's variant, every scenario and seed.

    Without ``overrides`` these are the ablation's trials (the same ids,
    :func:`~dualarm.experiments.ablation.ablation_trials`), already in the store at the
    reproduction's seed.

    Returns:
        ((variant, scenario, seed), trial) pairs.
    """
    scns = dict(scenarios) if scenarios is not None else {s: load_scenario(s) for s in SCENARIOS}
    variants = dict.fromkeys(arm.variant for arm in arms.values())
    out = []
    for variant in variants:
        out += _trials(variant, variant, dict(overrides or {}), seeds, scns)
    return out


@dataclass(frozen=True, eq=False)
class GraspOutcome:
    """One run of the grasp section, as stored.

    Attributes:
        key: (arm, scenario, seed).
        result: the run's result with its time series (None: the run failed).
        error: the failed run's error type and message ("" when it ran).
    """

    key: GraspKey
    result: SimResult | None
    error: str = ""


@dataclass(frozen=True, eq=False)
class GraspRuns:
    """What :func:`run_grasp` read from the store.

    Attributes:
        outcomes: one per (arm, scenario, seed), in :func:`grasp_trials`' order.
        weld: (variant, scenario, seed) -> the weld run of each arm's variant (the
            ablation's trial: at the reproduction's seed it is already in the store).
    """

    outcomes: list[GraspOutcome]
    weld: dict[tuple[str, str, int], SimResult]


def _read(store: TrialStore, key: GraspKey, trial: Trial) -> GraspOutcome:
    rec = store.record(trial.trial_id)
    if rec is None:  # not possible after run_trials: every trial has a record
        return GraspOutcome(key, None, "unfinished")
    if rec.status != "ok":
        return GraspOutcome(key, None, f"{rec.error_type}: {rec.error}")
    return GraspOutcome(key, SimResult.read(store.path(trial.trial_id)))


def run_grasp(
    store: TrialStore,
    seeds: Sequence[int],
    backend: Backend | None = None,
    progress: Callable[[int, int], None] | None = None,
    arms: Mapping[str, GraspArm] = GRASP_ARMS,
    overrides: Mapping[str, Any] | None = None,
    scenarios: Sequence[str] = SCENARIOS,
) -> tuple[GraspRuns, TrialRun]:
    """Run the unfinished trials of the grasp section into ``store`` and read every run.

    The friction runs of :func:`grasp_trials`, and the weld runs of the arms' variants at
    the same seeds (the ablation's trials, the same ids: at the reproduction's own seed they
    are finished already). A failure of the library (an unreachable pose, a set-point above
    the grip limit, a diverged simulation, ...) or a worker's death is that run's outcome,
    recorded in the store; the reproduction goes on.

    Args:
        store: the trial store (its lock held).
        seeds: the seeds (:func:`grasp_trials`).
        backend: where the trials run (default: a local pool).
        progress: ``progress(done, total)`` over the trials.
        arms: the arms (default: :data:`GRASP_ARMS`).
        overrides: more overrides of every run, friction and weld (e.g. a shorter task).
        scenarios: the shipped scenarios to run (default: both binding ones).

    Returns:
        The runs read back, and what the engine ran.
    """
    scns = {name: load_scenario(name) for name in scenarios}
    pairs = grasp_trials(seeds, scns, arms, overrides)
    welds = weld_trials(seeds, scns, arms, overrides)
    options = TrialOptions(errors=(DualArmError,))
    trials = [t for _, t in pairs] + [t for _, t in welds]
    ran = run_trials(store, trials, scns, backend, options, progress)
    outcomes = [_read(store, key, trial) for key, trial in pairs]
    weld = {}
    for key, trial in welds:
        read = _read(store, key, trial)
        if read.result is not None:
            weld[key] = read.result
    return GraspRuns(outcomes, weld), ran
