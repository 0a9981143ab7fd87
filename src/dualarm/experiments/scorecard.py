"""The scorecard: each of :data:`~dualarm.experiments.paper.TARGETS`, ours, the paper's, met or not.

A target reads one value from the reproduction's measured values (:func:`measured_values`: the
metrics of every run by scenario and variant, and E4's summary) and compares it with its bound.
A value that is missing or NaN (the run or trial was not made, or failed) is "not run", which
counts as missed.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import pandas as pd

from dualarm._format import num
from dualarm.experiments.paper import TARGETS, Target
from dualarm.sim.result import SimResult

__all__ = [
    "SCORECARD_NOTES",
    "Score",
    "measured_values",
    "score",
    "scorecard",
    "scorecard_json",
    "scorecard_table",
]

Status = Literal["met", "missed", "not run"]

_OPS = {"<=": operator.le, ">=": operator.ge, "==": operator.eq}

SCORECARD_NOTES = (
    "Every target is the composite method's, seed 0; tracking errors and acceleration "
    "violations over all joints, violations at every physics substep.",
    "The grasp targets: the composite with internal-force regulation and the friction grasp "
    "on paper-fast-vibration; its tracking errors over the weld run's on the same scenario.",
    "The paper's figures are from hardware and are not comparable with simulated errors: "
    "its 0.062 rad, at one shoulder joint, moves the tool 40-50 mm in this task's poses.",
    'A target whose run or trial is missing or failed is "not run", and counts as missed.',
)
"""What the scorecard's numbers mean (shown with it)."""


@dataclass(frozen=True)
class Score:
    """One target judged.

    Attributes:
        target: the target.
        value: the measured value (NaN: not run).
        status: "met", "missed" or "not run" (a missing or NaN value).
    """

    target: Target
    value: float
    status: Status

    @property
    def met(self) -> bool:
        """The target is met (a target not run is not)."""
        return self.status == "met"


def measured_values(
    runs: Mapping[tuple[str, str], SimResult],
    e4_summary: Mapping[str, Any] | None = None,
    grasp_summary: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The values :data:`TARGETS` read.

    ``{scenario: {variant: metrics}, "E4": summary, "Grasp": {scenario: {arm: values}}}``.

    Args:
        runs: (variant label, scenario) -> the run's result (its ``metrics``).
        e4_summary: E4's summary (:func:`~dualarm.experiments.randomised_handling.experiment_e4`),
            controller -> its rates; None when E4 was not run.
        grasp_summary: the grasp section's summary
            (:func:`~dualarm.experiments.grasp_section.grasp_summary`); None when not run.
    """
    out: dict[str, Any] = {}
    for (variant, scenario), res in runs.items():
        out.setdefault(scenario, {})[variant] = dict(res.metrics)
    if e4_summary is not None:
        out["E4"] = dict(e4_summary)
    if grasp_summary is not None:
        out["Grasp"] = dict(grasp_summary)
    return out


def _lookup(values: Mapping[str, Any], path: Sequence[str]) -> float:
    """The number at ``path`` in the nested ``values``; NaN when missing or not a number."""
    node: Any = values
    for key in path:
        if not isinstance(node, Mapping) or key not in node:
            return math.nan
        node = node[key]
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        return math.nan
    return float(node)


def score(target: Target, values: Mapping[str, Any]) -> Score:
    """Judge one target on the measured values (:func:`measured_values`)."""
    value = _lookup(values, target.path)
    if math.isnan(value):
        return Score(target, value, "not run")
    met = _OPS[target.op](value, target.bound)
    return Score(target, value, "met" if met else "missed")


def scorecard(values: Mapping[str, Any], targets: Sequence[Target] = TARGETS) -> list[Score]:
    """Judge every target on the measured values (:func:`measured_values`), in order."""
    return [score(t, values) for t in targets]


def scorecard_table(scores: Sequence[Score]) -> pd.DataFrame:
    """One row per target: scope, measure, ours, target, paper, result (text cells).

    The numbers are written with :func:`dualarm._format.num` (3 significant digits, a count
    as an integer, "-" when not run); the target as its operator and bound ("<= 0.001",
    "= 0"); the paper's figure "-" where it has none.
    """
    rows = [
        {
            "scope": s.target.scope,
            "measure": s.target.measure,
            "ours": num(int(s.value) if s.target.count and math.isfinite(s.value) else s.value),
            "target": f"{s.target.op} {num(float(s.target.bound))}".replace("== ", "= "),
            "paper": "-" if s.target.paper is None else num(float(s.target.paper)),
            "result": s.status,
        }
        for s in scores
    ]
    columns = ["scope", "measure", "ours", "target", "paper", "result"]
    return pd.DataFrame(rows, columns=columns)


def scorecard_json(scores: Sequence[Score]) -> list[dict[str, Any]]:
    """The scores as JSON data (for metrics.json): the target's fields, value and status.

    ``value`` is None when not run; ``met`` is the status "met".
    """
    return [
        {
            "scope": s.target.scope,
            "measure": s.target.measure,
            "path": list(s.target.path),
            "op": s.target.op,
            "bound": s.target.bound,
            "paper": s.target.paper,
            "value": s.value if math.isfinite(s.value) else None,
            "status": s.status,
            "met": s.met,
        }
        for s in scores
    ]
