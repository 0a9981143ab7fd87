"""The paper's experiments (section 4): what the paper reports, and one experiment's output.

The experiments themselves, each a function from simulation results to an
:class:`ExperimentOutput` (pandas tables and matplotlib figures; nothing prints):

- :mod:`dualarm.experiments.tracking`: E1 (Fig. 4), E2 (Fig. 5), E3 (Fig. 6, Table 2);
- :mod:`dualarm.experiments.randomised_handling`: E4 (Table 3), the randomised handling trials;
- :mod:`dualarm.experiments.ablation`: every controller variant on both scenarios;
- :mod:`dualarm.experiments.scorecard`: :data:`TARGETS` judged on the reproduction's results;
- :mod:`dualarm.reproduce`: runs every simulation on the trial engine and builds
  all of them (``dualarm reproduce``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import pandas as pd
from matplotlib.figure import Figure

from dualarm.experiments.labels import GRASP_REGULATED, GRASP_UNREGULATED, OURS

__all__ = [
    "E4_TARGETS",
    "GRASP_REGULATED",
    "GRASP_TARGETS",
    "GRASP_UNREGULATED",
    "OURS",
    "PAPER",
    "RUN_TARGETS",
    "SCENARIOS",
    "TARGETS",
    "ExperimentOutput",
    "Target",
]

#: The paper's reported figures.
PAPER: dict[str, Any] = {
    "task_duration_s": 20.0,  # the handling task of E1-E3; Table 2 samples it at 2, 4, ..., 18 s
    "e2_mean_rad": 0.062,
    "e2_max_rad": 0.08,
    "e3_mean_rad": 0.078,
    "e3_max_rad": 0.13,
    "table2": {  # t [s]: (left upper, left lower, right upper, right lower) [rad]
        2: (0.11, 0.11, 0.12, 0.11),
        4: (0.09, 0.11, 0.10, 0.12),
        6: (0.13, 0.08, 0.09, 0.09),
        8: (0.08, 0.10, 0.10, 0.10),
        10: (0.10, 0.07, 0.08, 0.08),
        12: (0.09, 0.08, 0.06, 0.07),
        14: (0.06, 0.07, 0.07, 0.05),
        16: (0.04, 0.05, 0.05, 0.06),
        18: (0.02, 0.04, 0.02, 0.03),
    },
    "table3": {  # [%]: precision ("accuracy rate"), recall, F1
        "composite": (96.4, 95.8, 96.1),
        "pid": (84.0, 85.2, 84.6),
    },
}


SCENARIOS = ("paper-fast-nominal", "paper-fast-vibration")
"""The shipped scenarios of E1-E3 and the ablation, nominal then under base vibration.

The paper's handling task with binding references: every segment at the shortest duration the
planner allows (accel_scale 0.8), so the limiting joint's reference reaches 0.8 a_max in each
segment (the 20 s ``paper-nominal`` task peaks at a few % of a_max). A run lasts about 9.7 s.
"""

NOMINAL, VIBRATION = SCENARIOS

Op = Literal["<=", ">=", "=="]


@dataclass(frozen=True)
class Target:
    """One target of the reproduction: a measured value, a bound, the paper's figure beside it.

    Attributes:
        scope: what was run, short (e.g. "fast-nominal", "E4").
        measure: what is measured, short, with its unit (e.g. "mean error [rad]").
        path: where the value is read in the reproduction's measured values
            (:func:`dualarm.experiments.scorecard.measured_values`): ``(scenario, variant,
            metric)`` for a run's metric, ``("E4", controller, key)`` for E4's summary.
        op: the value must be "<=" (at most), ">=" (at least) or "==" (exactly) ``bound``.
        bound: the bound, in the measure's unit.
        paper: the paper's own figure of the same measure, where it reports one.
        count: the measure is a count (shown as an integer).
    """

    scope: str
    measure: str
    path: tuple[str, ...]
    op: Op
    bound: float
    paper: float | None = None
    count: bool = False


def _run_targets(scenario: str, mean_rad: float, max_rad: float, experiment: str) -> list[Target]:
    """The composite's targets on one binding scenario (the paper's E2 or E3 beside them)."""
    scope = scenario.replace("paper-", "")

    def path(key: str) -> tuple[str, ...]:
        return (scenario, OURS, key)

    paper_mean, paper_max = PAPER[f"{experiment}_mean_rad"], PAPER[f"{experiment}_max_rad"]
    return [
        Target(
            scope, "mean error [rad]", path("tracking_error_mean_rad"), "<=", mean_rad, paper_mean
        ),
        Target(scope, "max error [rad]", path("tracking_error_max_rad"), "<=", max_rad, paper_max),
        Target(scope, "samples |a| > a_max", path("accel_limit_violations"), "==", 0, count=True),
        Target(scope, "L/R accel mismatch", path("lr_accel_mismatch_rms"), "<=", 0.05),
    ]


def _grasp_targets() -> list[Target]:
    """The friction grasp's targets: the regulated composite on the vibration scenario.

    Their scope is "grasp" (the scorecard's note names the scenario), short enough for the
    terminal's scorecard to keep its result column within 80 columns.
    """
    scope = "grasp"

    def path(key: str) -> tuple[str, ...]:
        return ("Grasp", VIBRATION, GRASP_REGULATED, key)

    return [
        Target(scope, "box dropped", path("box_dropped"), "==", 0, count=True),
        Target(scope, "slip max [mm]", path("slip_max_mm"), "<=", 1.0),
        Target(scope, "squeeze RMS err / set", path("squeeze_error_rms_over_setpoint"), "<=", 0.10),
        Target(scope, "squeeze peak / set", path("squeeze_peak_over_setpoint"), "<=", 1.5),
        Target(scope, "samples |a| > a_max", path("accel_limit_violations"), "==", 0, count=True),
        Target(scope, "mean error / weld's", path("tracking_error_mean_rad_over_weld"), "<=", 2.0),
        Target(scope, "RMS error / weld's", path("tracking_error_rms_rad_over_weld"), "<=", 2.0),
        Target(scope, "max error / weld's", path("tracking_error_max_rad_over_weld"), "<=", 2.0),
    ]


RUN_TARGETS: dict[str, tuple[Target, ...]] = {
    NOMINAL: tuple(_run_targets(NOMINAL, 0.001, 0.005, "e2")),
    VIBRATION: tuple(_run_targets(VIBRATION, 0.002, 0.01, "e3")),
}
"""The composite's targets on each binding scenario (E2's on the nominal one, E3's under
vibration)."""

E4_TARGETS: tuple[Target, ...] = (
    Target(
        "E4",
        "success 5 mm/1 deg [%]",
        ("E4", "composite", "success_pct"),
        ">=",
        99.5,
        PAPER["table3"]["composite"][1],
    ),
)
"""E4's target: the composite's share of trials placed within 5 mm and 1 deg."""

GRASP_TARGETS: tuple[Target, ...] = tuple(_grasp_targets())
"""The grasp section's targets: the regulated composite with the friction grasp."""

TARGETS: tuple[Target, ...] = (
    *RUN_TARGETS[NOMINAL],
    *RUN_TARGETS[VIBRATION],
    *E4_TARGETS,
    *GRASP_TARGETS,
)
"""The reproduction's targets, all for the composite method, seed 0.

Tracking errors are ``|q - q_ref|`` over every joint and control period; violations count the
executed acceleration of every joint at every physics substep (``accel_limit_violations``); the
mismatch is ``lr_accel_mismatch_rms`` (RMS of the left/right acceleration difference over
a_max). E4's success is the share of its randomised trials placed within 5 mm and 1 deg; the
paper's figure beside it is its recall (the same rate). The grasp targets are the regulated
composite's with the friction grasp on paper-fast-vibration (no drop, slip <= 1 mm, squeeze
error RMS <= 10 % and peak <= 1.5 x the set-point, no executed violation, tracking error mean,
RMS and max each <= 2 x the weld run's). The paper's tracking errors (E2, E3)
are hardware figures and are not comparable with simulated ones: 0.062 rad at one shoulder
joint (S or L) moves the tool 40-50 mm in this task's poses.
"""


@dataclass
class ExperimentOutput:
    """What one experiment produced.

    Attributes:
        name: e.g. "E3".
        tables: name -> DataFrame (the paper's figures beside ours).
        figures: file stem -> matplotlib Figure.
        summary: headline numbers for metrics.json.
        notes: observations to show with the tables (honest caveats).
    """

    name: str
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    figures: dict[str, Figure] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
