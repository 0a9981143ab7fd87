"""A sweep's summary table (``summary.csv``) and plots (``plots/<grid key>.png``)."""

from __future__ import annotations

import functools
import math
import os
import re
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd
from matplotlib.figure import Figure

from dualarm._io import atomic_write
from dualarm.trials.store import as_cell
from dualarm.trials.sweep_spec import Sweep, short_repr

__all__ = ["PLOT_METRICS", "SUMMARY_METRICS", "plot_sweep", "summarize"]

SUMMARY_METRICS = (
    "tracking_error_max_rad",
    "tracking_error_rms_rad",
    "accel_peak_ratio",
    "accel_limit_violations",
    "lr_sync_error_rms_rad",
    "internal_force_max_n",
    "torque_rms_nm",
    "object_position_error_final_m",
)
"""Metrics whose mean and std over seeds go into ``summary.csv``."""

PLOT_METRICS = ("tracking_error_max_rad", "accel_peak_ratio")
"""Metrics drawn against each grid key in ``plots/<key>.png``."""


def summarize(results: pd.DataFrame, sweep: Sweep) -> pd.DataFrame:
    """Mean and std over seeds of :data:`SUMMARY_METRICS`, per controller x grid point.

    Args:
        results: :func:`~dualarm.trials.store.load_results` of the sweep.
        sweep: the sweep (its grid keys are the grouping columns).

    Returns:
        One row per controller and grid point that has finished trials, in sweep order:
        ``controller``, the grid keys, ``n_trials``, ``n_ok``, ``n_error``, then
        ``<metric>_mean`` and ``<metric>_std`` (over the ok trials; std is the sample std,
        NaN for a single seed).
    """
    keys = ["controller", *sweep.grid]
    metrics = [m for m in SUMMARY_METRICS if m in results.columns]
    columns = [*keys, "n_trials", "n_ok", "n_error"]
    columns += [f"{m}_{s}" for m in metrics for s in ("mean", "std")]
    if results.empty:
        return pd.DataFrame(columns=columns)
    rows = []
    for group, frame in results.groupby(keys, sort=False, dropna=False):
        ok = frame[frame["status"] == "ok"]
        row = dict(zip(keys, group if isinstance(group, tuple) else (group,)))
        row.update(n_trials=len(frame), n_ok=len(ok), n_error=len(frame) - len(ok))
        for m in metrics:
            row[f"{m}_mean"] = float(ok[m].mean()) if len(ok) else math.nan
            row[f"{m}_std"] = float(ok[m].std()) if len(ok) else math.nan
        rows.append(row)
    return pd.DataFrame(rows, columns=columns)


def _is_numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _file_stem(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", key)


def plot_sweep(
    results: pd.DataFrame, sweep: Sweep, plots_dir: str | os.PathLike[str]
) -> list[Path]:
    """Draw :data:`PLOT_METRICS` against each grid key, one line per controller.

    Each point is the mean over the ok trials at that key value (over seeds and every other
    grid key). Numeric keys are drawn on a numeric axis; others (lists, strings) as
    categories in the sweep's order (labelled by value, or by index ``#i`` when there are
    more than six). With no grid, one bar chart per controller is drawn
    (``plots/controllers.png``).

    Returns:
        The PNG files written, ``plots_dir/<grid key>.png``.
    """
    folder = Path(plots_dir)
    folder.mkdir(parents=True, exist_ok=True)
    ok = results[results["status"] == "ok"] if len(results) else results
    metrics = [m for m in PLOT_METRICS if m in ok.columns]
    written: list[Path] = []
    if not metrics:
        return written
    items = list(sweep.grid.items()) or [("controller", sweep.controllers)]
    for key, values in items:
        fig = Figure(figsize=(5.0 * len(metrics), 3.8), layout="constrained")
        axes = fig.subplots(1, len(metrics), squeeze=False)[0]
        for ax, metric in zip(axes, metrics):
            if key == "controller":
                _controller_bars(ax, ok, metric, list(values))
            else:
                _grid_lines(ax, ok, metric, key, values, sweep.controllers)
            if metric == "accel_peak_ratio":
                ax.axhline(1.0, color="grey", ls="--", lw=0.8)
            ax.set_ylabel(metric)
            ax.grid(True, alpha=0.3)
        fig.suptitle(
            f"{sweep.name}: mean over seeds"
            + ("" if key == "controller" else " and the other grid keys"),
            fontsize=10,
        )
        path = folder / f"{_file_stem(key)}.png"
        atomic_write(path, functools.partial(fig.savefig, dpi=110, format="png"))
        written.append(path)
    return written


def _controller_bars(ax: Any, ok: pd.DataFrame, metric: str, controllers: list[str]) -> None:
    """One bar per controller: the mean of ``metric`` over its ok trials."""
    means = [ok.loc[ok["controller"] == c, metric].mean() for c in controllers]
    ax.bar(range(len(controllers)), means)
    ax.set_xticks(range(len(controllers)), [str(c) for c in controllers])


def _grid_lines(
    ax: Any,
    ok: pd.DataFrame,
    metric: str,
    key: str,
    values: Sequence[Any],
    controllers: Sequence[str],
) -> None:
    """One line per controller: the mean of ``metric`` at each value of grid key ``key``."""
    cells = [as_cell(v) for v in values]
    numeric = _is_numeric(cells)
    xs = sorted(cells) if numeric else list(range(len(cells)))
    order = sorted(cells) if numeric else cells
    for controller in controllers:
        sub = ok[ok["controller"] == controller]
        ys = [sub.loc[sub[key] == c, metric].mean() if len(sub) else math.nan for c in order]
        ax.plot(xs, ys, marker="o", label=controller)
    if not numeric:
        if len(cells) <= 6:
            labels = [textwrap.fill(short_repr(v, 200), 28) for v in values]
        else:
            labels = [f"#{i}" for i in range(len(cells))]  # in sweep order
        ax.set_xticks(xs, labels, fontsize=7)
    ax.set_xlabel(key)
    ax.legend(fontsize=8)
