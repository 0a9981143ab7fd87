"""The compact summary of a reproduction: the scorecard, then one small table per experiment.

What ``dualarm reproduce`` prints (in 80 columns); the full tables are in the report and in
``tables/*.csv``. Each small table has at most :data:`MAX_COLUMNS` columns and is built from
an experiment's own tables and summary, generic over the variants and controllers they hold:

- E1: the lower joints' peak acceleration ratio and samples over a_max, per controller;
- E2, E3: the tracking-error table (the paper's, ours, the target);
- the grasp section: per arm and scenario (the first seed), how it held the box (slip, drop,
  squeeze error RMS and peak over the set-point) and how it moved (samples over a_max, peak
  ratio, mean and max tracking error over the weld run's);
- E4: the rates of each controller [%], the paper's Table 3 beside them; E4 with the friction
  grasp: the rates and the drops and slips over 1 mm;
- the ablation: per scenario, each variant's max error, samples over a_max, peak ratio and
  left/right mismatch;
- E5 (and E5 with the friction grasp): per variant, the cells run, over a_max and completed,
  and the worst peak ratio;
- the tuning protocol: the trials and the feasible ones in its title; per variant, its trials
  run to the end, the fewest samples over a_max a trial reached with that trial's mean error,
  and the untuned start's;
- any other experiment: its first table, cut to :data:`MAX_COLUMNS` columns.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import pandas as pd

from dualarm.experiments.paper import PAPER, ExperimentOutput
from dualarm.experiments.reproduce import Reproduction
from dualarm.experiments.scorecard import scorecard_table

__all__ = [
    "MAX_COLUMNS",
    "BriefTable",
    "brief_tables",
    "experiment_key",
    "scorecard_brief",
    "scorecard_title",
]

MAX_COLUMNS = 6
"""The most columns a table of the compact summary has."""


class BriefTable(NamedTuple):
    """One small table of the compact summary.

    Attributes:
        title: the table's title.
        frame: its cells (numbers as numbers; the printer formats them).
    """

    title: str
    frame: pd.DataFrame


def experiment_key(exp: ExperimentOutput) -> str:
    """The experiment's short name: its name up to the colon ("E1", "E4", "Ablation")."""
    return exp.name.split(":")[0].strip()


def scorecard_title(rep: Reproduction) -> str:
    """The scorecard's title: "Scorecard: k of n targets met"."""
    met = sum(s.met for s in rep.scores)
    return f"Scorecard: {met} of {len(rep.scores)} targets met"


def _table(exp: ExperimentOutput, prefix: str) -> pd.DataFrame | None:
    """The experiment's first table whose name starts with ``prefix`` (None: none)."""
    return next((f for name, f in exp.tables.items() if name.startswith(prefix)), None)


def _columns(frame: pd.DataFrame, columns: tuple[str, ...]) -> pd.DataFrame:
    """``columns`` of ``frame`` that it has, in that order."""
    return frame[[c for c in columns if c in frame.columns]]


def _first(exp: ExperimentOutput) -> list[BriefTable]:
    """The experiment's first table, cut to :data:`MAX_COLUMNS` columns."""
    if not exp.tables:
        return []
    name, frame = next(iter(exp.tables.items()))
    return [BriefTable(f"{exp.name}: {name}", frame.iloc[:, :MAX_COLUMNS])]


def _e1(exp: ExperimentOutput) -> list[BriefTable]:
    frame = _table(exp, "E1 lower-joint accelerations")
    if frame is None:
        return _first(exp)
    cols = ("controller", "joint", "peak_ratio", "samples_over_a_max")
    return [BriefTable(exp.name, _columns(frame, cols))]


_TRACKING_NAMES = {
    "tracking_error_mean_rad": "e mean [rad]",
    "tracking_error_max_rad": "e max [rad]",
}


def _tracking(prefix: str) -> Callable[[ExperimentOutput], list[BriefTable]]:
    def brief(exp: ExperimentOutput) -> list[BriefTable]:
        frame = _table(exp, prefix)
        if frame is None or "measure" not in frame:
            return _first(exp)
        # one row per source (paper, target, each run), the measures as columns: the run
        # labels are long, so they go down the side, not across
        side = frame.set_index("measure").T.rename(columns=_TRACKING_NAMES)
        side = side.rename_axis("run").reset_index()
        return [BriefTable(exp.name, side.iloc[:, :MAX_COLUMNS])]

    return brief


_E4_RATES = (("completion", "completion_pct", None), ("success", "success_pct", None),
             ("precision", "precision_pct", 0), ("recall", "recall_pct", 1),
             ("F1", "f1_pct", 2))  # fmt: skip
"""E4's rates: measure, its summary key, its index in the paper's Table 3 (None: not there)."""


def _e4(exp: ExperimentOutput) -> list[BriefTable]:
    controllers = [c for c, v in exp.summary.items() if isinstance(v, Mapping) and "n" in v]
    if not controllers:
        return _first(exp)
    rows = []
    for measure, key, k in _E4_RATES:
        row: dict[str, Any] = {"measure": measure}
        for c in controllers[: (MAX_COLUMNS - 1) // 2]:
            paper = PAPER["table3"].get(c.lower())
            row[f"{c} [%]"] = float(exp.summary[c][key])
            row[f"paper {c} [%]"] = float(paper[k]) if paper is not None and k is not None else None
        rows.append(row)
    n = ", ".join(f"{c} {exp.summary[c]['n']}" for c in controllers)
    return [BriefTable(f"{exp.name}, trials: {n}", pd.DataFrame(rows))]


_ABLATION_COLUMNS = {"tracking_error_max_rad": "e max [rad]",
                     "accel_limit_violations": "n > a_max", "accel_peak_ratio": "peak/a_max",
                     "lr_accel_mismatch_rms": "L/R accel"}  # fmt: skip
"""The ablation's metrics in the summary, and their (short) headers."""


def _ablation(exp: ExperimentOutput) -> list[BriefTable]:
    frame = _table(exp, "ablation")
    if frame is None or "scenario" not in frame.columns:
        return _first(exp)
    out = []
    for scenario, part in frame.groupby("scenario", sort=False):
        small = _columns(part, ("variant", *_ABLATION_COLUMNS)).rename(columns=_ABLATION_COLUMNS)
        if "n > a_max" in small.columns:  # a count, shown as one
            small = small.astype({"n > a_max": "Int64"})
        out.append(BriefTable(f"{exp.name}, {scenario}", small))
    return out


def _e5(exp: ExperimentOutput) -> list[BriefTable]:
    rows = [{"controller": variant, **values} for variant, values in exp.summary.items()
            if isinstance(values, Mapping)]  # fmt: skip
    if not rows:
        return _first(exp)
    frame = pd.DataFrame(rows)
    return [BriefTable(f"{exp.name}, per controller over its cells", frame.iloc[:, :MAX_COLUMNS])]


_GRASP_HOLD = ("arm", "scenario", "slip_max_mm", "box_dropped",
               "squeeze_error_rms_over_setpoint", "squeeze_peak_over_setpoint")  # fmt: skip
_GRASP_MOTION = ("arm", "scenario", "accel_limit_violations", "accel_peak_ratio",
                 "tracking_error_mean_rad_over_weld",
                 "tracking_error_max_rad_over_weld")  # fmt: skip


def _grasp(exp: ExperimentOutput) -> list[BriefTable]:
    hold, motion = exp.tables.get("grasp_hold"), exp.tables.get("grasp_motion")
    if hold is None or motion is None or hold.empty:
        return _first(exp)
    seed = hold["seed"].iloc[0]
    out = []
    for frame, columns, what in ((hold, _GRASP_HOLD, "hold"), (motion, _GRASP_MOTION, "motion")):
        part = _columns(frame[frame["seed"] == seed], columns)
        out.append(BriefTable(f"{exp.name}, {what} (seed {seed})", part))
    return out


def _e4_friction(exp: ExperimentOutput) -> list[BriefTable]:
    controllers = [c for c, v in exp.summary.items() if isinstance(v, Mapping) and "n" in v]
    if not controllers:
        return _first(exp)
    keys = (("completion [%]", "completion_pct"), ("success [%]", "success_pct"),
            ("dropped", "dropped"), ("placed, slip > 1 mm", "placed_but_slipped"),
            ("slip p95 [mm]", "slip_p95_mm"))  # fmt: skip
    rows = [{"measure": label, **{c: exp.summary[c].get(key) for c in controllers}}
            for label, key in keys]  # fmt: skip
    n = ", ".join(f"{c} {exp.summary[c]['n']}" for c in controllers)
    return [BriefTable(f"{exp.name}, trials: {n}", pd.DataFrame(rows).iloc[:, :MAX_COLUMNS])]


_TUNING_COLUMNS = {
    "ran_to_end": "to end",
    "fewest_violations": "min n>a_max",
    "its_error_mean_rad": "its e [rad]",
    "start_violations": "start n",
}
"""The protocol's per-variant figures in the summary, and their (short) headers ("start n":
the untuned start's samples over a_max, or "stopped" when a safety condition stopped it)."""


def _tuning(exp: ExperimentOutput) -> list[BriefTable]:
    parts = [f for name, f in exp.tables.items() if name.startswith("tuning")]
    if not parts or any("variant" not in f.columns for f in parts):
        return _first(exp)
    frame = parts[0]
    for part in parts[1:]:  # the record's table, split in parts for the page: joined again
        frame = frame.merge(part, on="variant", how="left")
    small = _columns(frame, ("variant", *_TUNING_COLUMNS)).rename(columns=_TUNING_COLUMNS)
    counts = {c: "Int64" for c in ("min n>a_max", "start n") if c in small.columns}
    small = small.astype(counts)
    if "start n" in small.columns and "start_stopped" in frame.columns:
        # a start a safety condition stopped counted only until the stop: say so instead
        small["start n"] = [
            "stopped" if stop else n
            for n, stop in zip(small["start n"], frame["start_stopped"], strict=True)
        ]
    trials = int(frame["trials"].sum()) if "trials" in frame.columns else 0
    feasible = int(frame["feasible"].sum()) if "feasible" in frame.columns else 0
    title = f"{exp.name}: {trials} trials, {feasible} feasible"
    return [BriefTable(title, small)]


_BRIEF: dict[str, Callable[[ExperimentOutput], list[BriefTable]]] = {
    "E1": _e1,
    "E2": _tracking("E2 tracking error"),
    "E3": _tracking("E3 tracking error"),
    "Grasp": _grasp,
    "E4": _e4,
    "E4 friction": _e4_friction,
    "Ablation": _ablation,
    "E5": _e5,
    "E5 friction": _e5,
    "Tuning": _tuning,
}


def scorecard_brief(rep: Reproduction) -> BriefTable:
    """The scorecard: :func:`~dualarm.experiments.scorecard.scorecard_table`, text cells."""
    return BriefTable(scorecard_title(rep), scorecard_table(rep.scores))


def brief_tables(rep: Reproduction) -> list[BriefTable]:
    """The small table(s) of each experiment, in order (the scorecard: :func:`scorecard_brief`)."""
    out: list[BriefTable] = []
    for exp in rep.experiments:
        out.extend(_BRIEF.get(experiment_key(exp), _first)(exp))
    return out
