"""Write what ``dualarm reproduce`` produced: report, figures, tables, results, metrics.

The report opens with the scorecard (every target, ours, the paper's, met or missed), which
``metrics.json`` also holds (key ``"scorecard"``) and ``tables/scorecard.csv``. Every table of
every experiment is written to ``tables/<name>.csv`` (:func:`table_stem`).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

from dualarm._io import atomic_write, atomic_write_bytes
from dualarm.experiments.scorecard import SCORECARD_NOTES, scorecard_json, scorecard_table
from dualarm.report.brief import scorecard_title
from dualarm.report.html import figure_png, render_report, software_versions
from dualarm.reproduce import Reproduction
from dualarm.scenario import load_scenario

__all__ = ["FIGURES", "TABLES", "table_stem", "write_reproduction"]

FIGURES = (
    "fig4_accel_nominal",
    "fig5_trajectories",
    "fig6_accel_vibration",
    "grasp_squeeze",
    "grasp_slip",
    "ablation",
    "e5_stress",
)
TABLES = (
    "table2_vibration_errors",
    "table3_handling_accuracy",
    "grasp_hold",
    "grasp_motion",
    "ablation",
    "e5_stress",
)
"""The tables named as files already (every other table gets a file name by :func:`table_stem`)."""


def table_stem(name: str) -> str:
    """A table's file name stem: its name with every run of other characters as one "_".

    "E4 final box error (placed trials)" -> "E4_final_box_error_placed_trials"; the names of
    :data:`TABLES` are kept as they are.
    """
    return re.sub(r"[^A-Za-z0-9-]+", "_", name).strip("_")


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item"):
        return _jsonable(value.item())
    return value


def write_reproduction(rep: Reproduction, out_dir: str | Path) -> dict[str, Path]:
    """Write report.html, figures/, tables/, results.parquet and metrics.json into out_dir.

    Returns:
        Each file written, by its path relative to ``out_dir`` ("tables/ablation.csv").
    """
    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    card = scorecard_table(rep.scores)
    sections: list[dict[str, Any]] = [
        {
            "name": scorecard_title(rep),
            "tables": {"scorecard": card},
            "notes_below": list(SCORECARD_NOTES),
        }
    ]
    _write_table(out, "scorecard", card, paths)
    for exp in rep.experiments:
        pngs = {}
        for stem, fig in exp.figures.items():
            png = figure_png(fig)
            pngs[stem] = png
            path = out / "figures" / f"{stem}.png"
            atomic_write_bytes(path, png)
            paths[f"figures/{stem}.png"] = path
        for name, frame in exp.tables.items():
            _write_table(out, name, frame, paths)
        sections.append(
            {"name": exp.name, "figures": pngs, "tables": exp.tables, "notes": exp.notes}
        )
    scenarios = {name: load_scenario(name).to_dict() for name in rep.config["scenarios"]}
    parameters = {"run": rep.config, "scenarios": scenarios}
    report = render_report(
        "dualarm: the paper's experiments reproduced on the Motoman SDA10",
        sections,
        parameters,
        software_versions(),
        rep.wall_time_s,
    )
    paths["report.html"] = out / "report.html"
    atomic_write_bytes(paths["report.html"], report.encode())
    frame = rep.results_frame()
    atomic_write(out / "results.parquet", lambda fh: frame.to_parquet(fh, index=False))
    paths["results.parquet"] = out / "results.parquet"
    summary: dict[str, Any] = {"scorecard": scorecard_json(rep.scores)}
    summary.update({exp.name.split(":")[0]: exp.summary for exp in rep.experiments if exp.summary})
    summary["config"] = rep.config
    summary["wall_time_s"] = rep.wall_time_s
    paths["metrics.json"] = out / "metrics.json"
    atomic_write_bytes(
        paths["metrics.json"], (json.dumps(_jsonable(summary), indent=2) + "\n").encode()
    )
    return paths


def _write_table(out: Path, name: str, frame: Any, paths: dict[str, Path]) -> None:
    """Write one table to ``out/tables/<stem>.csv`` and record it in ``paths``."""
    stem = name if name in TABLES else table_stem(name)
    path = out / "tables" / f"{stem}.csv"
    atomic_write_bytes(path, frame.to_csv(index=False).encode())
    paths[f"tables/{stem}.csv"] = path
