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

Column headers: :func:`column_header` names a table's (machine) column for people, with its
unit: the one mapping (:data:`HEADERS`) of the compact summary (its short form, for 80
columns) and of the HTML report's tables (the long form). The CSV files keep the machine names.
Every small table's counts are integer columns (:func:`dualarm._format.is_count`).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import pandas as pd

from dualarm._format import is_count
from dualarm.experiments.paper import PAPER, ExperimentOutput
from dualarm.experiments.scorecard import scorecard_table
from dualarm.reproduce import Reproduction

__all__ = [
    "HEADERS",
    "MAX_COLUMNS",
    "BriefTable",
    "brief_tables",
    "column_header",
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
        frame: its cells (numbers as numbers; the printer formats them), under headers for
            people (:func:`column_header`, short).
    """

    title: str
    frame: pd.DataFrame


HEADERS: dict[str, tuple[str, str]] = {
    "tracking_error_mean_rad": ("mean error [rad]", "e mean [rad]"),
    "tracking_error_max_rad": ("max error [rad]", "e max [rad]"),
    "tracking_error_rms_rad": ("RMS error [rad]", "e RMS [rad]"),
    "tracking_error_mean_rad_over_weld": ("mean error / weld's", "e mean/weld"),
    "tracking_error_max_rad_over_weld": ("max error / weld's", "e max/weld"),
    "tracking_error_rms_rad_over_weld": ("RMS error / weld's", "e RMS/weld"),
    "accel_limit_violations": ("samples |a| > a_max", "n > a_max"),
    "accel_peak_ratio": ("peak |a| / a_max", "peak/a_max"),
    "lr_accel_mismatch_rms": ("L/R accel mismatch", "L/R accel"),
    "lr_sync_error_rms_rad": ("L/R sync error RMS [rad]", "L/R sync [rad]"),
    "torque_rms_nm": ("torque RMS [N m]", "tau RMS [N m]"),
    "torque_saturation_fraction": ("torque saturated (fraction)", "tau sat"),
    "chattering_index": ("chattering index", "chatter"),
    "control_compute_us_p50": ("compute time p50 [us]", "compute p50 [us]"),
    "control_compute_us_p99": ("compute time p99 [us]", "compute p99 [us]"),
    "internal_force_rms_n": ("squeeze RMS [N]", "sq RMS [N]"),
    "internal_force_max_n": ("squeeze max [N]", "squeeze [N]"),
    "internal_force_error_rms_n": ("squeeze error RMS [N]", "sq err [N]"),
    "squeeze_setpoint_n": ("squeeze set-point [N]", "set [N]"),
    "setpoint_n": ("squeeze set-point [N]", "set [N]"),
    "squeeze_error_rms_over_setpoint": ("squeeze RMS error / set-point", "sq RMS/set"),
    "squeeze_peak_over_setpoint": ("squeeze peak / set-point", "sq peak/set"),
    "slip_max_mm": ("slip max [mm]", "slip [mm]"),
    "box_dropped": ("box dropped", "dropped"),
    "friction_margin_min": ("friction margin min", "margin"),
    "slip_in_excess_pct": ("slip in excess of a_max [%]", "slip in excess [%]"),
    "time_in_excess_pct": ("time in excess of a_max [%]", "time in excess [%]"),
    "object_position_error_final_m": ("box position error [m]", "box err [m]"),
    "object_orientation_error_final_deg": ("box orientation error [deg]", "box err [deg]"),
    "tool_position_error_max_m": ("tool position error max [m]", "tool err [m]"),
    "final_joint_error_max_rad": ("final joint error max [rad]", "final e [rad]"),
    "a_max_rad_s2": ("a_max [rad/s^2]", "a_max [rad/s^2]"),
    "peak_abs_accel_rad_s2": ("peak |a| [rad/s^2]", "peak |a| [rad/s^2]"),
    "peak_ratio": ("peak |a| / a_max", "peak |a|/a_max"),
    "samples_over_a_max": ("samples |a| > a_max", "n > a_max"),
    "cells_over_a_max": ("cells |a| > a_max", "cells > a_max"),
    "worst_peak_ratio": ("worst peak |a| / a_max", "worst |a|/a_max"),
    "completed": ("completed", "done"),
    "slip_over_1mm": ("slip > 1 mm", "slip>1mm"),
    "placed_but_slipped": ("placed, slip > 1 mm", "placed, slip>1mm"),
    "correct_strict": ("correct (strict)", "correct strict"),
    "n_placed": ("placed trials", "n placed"),
    "ran_to_end": ("ran to the end", "to end"),
    "fewest_violations": ("fewest samples |a| > a_max", "min n>a_max"),
    "its_error_mean_rad": ("its mean error [rad]", "its e [rad]"),
    "its_peak_ratio": ("its peak |a| / a_max", "its |a|/a_max"),
    "start_violations": ("start: samples |a| > a_max", "start n"),
    "start_error_mean_rad": ("start: mean error [rad]", "start e [rad]"),
    "start_stopped": ("start stopped", "start stopped"),
}
"""Column (metric) name -> (header in the report, short header in the 80-column summary).

Units in brackets, as docs/metrics.md gives them; a column not named here gets its header by
:func:`column_header`'s rule."""

_SYMBOLS = re.compile(r"(?<![a-z])(tau_max|a_max|v_max|q_min|q_max)(?![a-z])")
"""Symbols written with their underscore in a header (every other underscore is a space)."""

_UNIT_SUFFIXES = {
    "_rad_s2": "rad/s^2",
    "_rad_s": "rad/s",
    "_mps2": "m/s^2",
    "_pct": "%",
    "_rad": "rad",
    "_deg": "deg",
    "_mm": "mm",
    "_nm": "N m",
    "_us": "us",
    "_kg": "kg",
    "_m": "m",
    "_s": "s",
    "_n": "N",
}
"""A column name's unit suffix -> the unit its header shows in brackets (the first that fits)."""

_GROUPS = ("left", "right", "torso", "carrier")
_SHORT_WORDS = {"left_": "L_", "right_": "R_", "upper": "up", "lower": "low"}


def column_header(column: object, short: bool = False) -> str:
    """A table column's header for people: its name in words, with its unit.

    The names of :data:`HEADERS` get theirs (``short``: the 80-column summary's); a metric of
    one group (``accel_limit_violations_torso``) the metric's, with the group; any other name
    its words, a unit suffix as the unit ("paper_left_upper_rad" -> "paper left upper [rad]",
    short "paper L up [rad]"). A name without an underscore (a header already, a controller's
    label) is kept as it is.

    Args:
        column: the column's name.
        short: the short form, for the terminal's 80 columns.
    """
    name = str(column)
    known = HEADERS.get(name)
    if known is not None:
        return known[1] if short else known[0]
    for group in _GROUPS:
        metric = name.removesuffix(f"_{group}")
        if metric != name and metric in HEADERS:
            return f"{column_header(metric, short)} ({group})"
    if "_" not in name:
        return name
    unit = ""
    for suffix, text in _UNIT_SUFFIXES.items():
        if name.endswith(suffix) and len(name) > len(suffix):
            name, unit = name[: -len(suffix)], f" [{text}]"
            break
    if short:
        for word, abbreviation in _SHORT_WORDS.items():
            name = name.replace(word, abbreviation)
    # the split keeps the symbols (odd places), their underscores too
    parts = _SYMBOLS.split(name)
    words = [part if k % 2 else part.replace("_", " ") for k, part in enumerate(parts)]
    return "".join(words) + unit


def _named(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` for the summary: counts as integer columns, headers by :func:`column_header`."""
    counts = {
        column: "Int64"
        for column in frame.columns
        if is_count(str(column))
        and pd.api.types.is_float_dtype(frame[column])
        and bool((frame[column].dropna() % 1 == 0).all())
    }
    return frame.astype(counts).rename(columns=lambda c: column_header(c, short=True))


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


def _tracking(prefix: str) -> Callable[[ExperimentOutput], list[BriefTable]]:
    def brief(exp: ExperimentOutput) -> list[BriefTable]:
        frame = _table(exp, prefix)
        if frame is None or "measure" not in frame:
            return _first(exp)
        # one row per source (paper, target, each run), the measures as columns: the run
        # labels are long, so they go down the side, not across
        side = frame.set_index("measure").T
        side = side.rename_axis("run").reset_index()
        return [BriefTable(exp.name, side.iloc[:, :MAX_COLUMNS])]

    return brief


_E4_RATES = (
    ("completion", "completion_pct", None),
    ("success", "success_pct", None),
    ("precision", "precision_pct", 0),
    ("recall", "recall_pct", 1),
    ("F1", "f1_pct", 2),
)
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


_ABLATION_COLUMNS = (
    "variant",
    "tracking_error_max_rad",
    "accel_limit_violations",
    "accel_peak_ratio",
    "lr_accel_mismatch_rms",
)
"""The ablation's metrics in the summary (their short headers: :data:`HEADERS`)."""


def _ablation(exp: ExperimentOutput) -> list[BriefTable]:
    frame = _table(exp, "ablation")
    if frame is None or "scenario" not in frame.columns:
        return _first(exp)
    out = []
    for scenario, part in frame.groupby("scenario", sort=False):
        out.append(BriefTable(f"{exp.name}, {scenario}", _columns(part, _ABLATION_COLUMNS)))
    return out


def _e5(exp: ExperimentOutput) -> list[BriefTable]:
    rows = [
        {"controller": variant, **values}
        for variant, values in exp.summary.items()
        if isinstance(values, Mapping)
    ]
    if not rows:
        return _first(exp)
    frame = pd.DataFrame(rows)
    return [BriefTable(f"{exp.name}, per controller over its cells", frame.iloc[:, :MAX_COLUMNS])]


_GRASP_HOLD = (
    "arm",
    "scenario",
    "slip_max_mm",
    "box_dropped",
    "squeeze_error_rms_over_setpoint",
    "squeeze_peak_over_setpoint",
)
_GRASP_MOTION = (
    "arm",
    "scenario",
    "accel_limit_violations",
    "accel_peak_ratio",
    "tracking_error_mean_rad_over_weld",
    "tracking_error_max_rad_over_weld",
)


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


_E4_FRICTION_RATES = (
    ("completion [%]", "completion_pct"),
    ("success [%]", "success_pct"),
    ("slip p95 [mm]", "slip_p95_mm"),
)
_E4_FRICTION_COUNTS = (("dropped", "dropped"), ("placed, slip > 1 mm", "placed_but_slipped"))
"""E4 with the friction grasp: its rates and its counts (a table each: the counts as integers)."""


def _e4_friction(exp: ExperimentOutput) -> list[BriefTable]:
    controllers = [c for c, v in exp.summary.items() if isinstance(v, Mapping) and "n" in v]
    if not controllers:
        return _first(exp)
    shown = controllers[: MAX_COLUMNS - 1]

    def rows(keys: tuple[tuple[str, str], ...], dtype: str) -> pd.DataFrame:
        cells = [{"measure": m, **{c: exp.summary[c].get(k) for c in shown}} for m, k in keys]
        return pd.DataFrame(cells).astype({c: dtype for c in shown})

    n = ", ".join(f"{c} {exp.summary[c]['n']}" for c in controllers)
    return [
        BriefTable(f"{exp.name}, trials: {n}", rows(_E4_FRICTION_RATES, "float64")),
        BriefTable(
            f"{experiment_key(exp)}: trials dropped or slipped", rows(_E4_FRICTION_COUNTS, "Int64")
        ),
    ]


_TUNING_COLUMNS = (
    "variant",
    "ran_to_end",
    "fewest_violations",
    "its_error_mean_rad",
    "start_violations",
)
"""The protocol's per-variant figures in the summary (short headers: :data:`HEADERS`; "start n":
the untuned start's samples over a_max, or "stopped" when a safety condition stopped it)."""


def _tuning(exp: ExperimentOutput) -> list[BriefTable]:
    parts = [f for name, f in exp.tables.items() if name.startswith("tuning")]
    if not parts or any("variant" not in f.columns for f in parts):
        return _first(exp)
    frame = parts[0]
    for part in parts[1:]:  # the record's table, split in parts for the page: joined again
        frame = frame.merge(part, on="variant", how="left")
    small = _columns(frame, _TUNING_COLUMNS)
    counts = {c: "Int64" for c in ("fewest_violations", "start_violations") if c in small.columns}
    small = small.astype(counts)
    if "start_violations" in small.columns and "start_stopped" in frame.columns:
        # a start a safety condition stopped counted only until the stop: say so instead
        small["start_violations"] = [
            "stopped" if stop else n
            for n, stop in zip(small["start_violations"], frame["start_stopped"], strict=True)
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
    """The small table(s) of each experiment, in order (the scorecard: :func:`scorecard_brief`).

    Their headers are the short ones of :func:`column_header`; their counts integer columns.
    """
    out: list[BriefTable] = []
    for exp in rep.experiments:
        for table in _BRIEF.get(experiment_key(exp), _first)(exp):
            out.append(BriefTable(table.title, _named(table.frame)))
    return out
