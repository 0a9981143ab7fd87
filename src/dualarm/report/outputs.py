"""Write what ``dualarm reproduce`` produced: report, figures, tables, results, metrics."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from dualarm._io import atomic_write, atomic_write_bytes
from dualarm.experiments.reproduce import Reproduction
from dualarm.report.html import figure_png, render_report, software_versions
from dualarm.tasks.scenario import load_scenario

__all__ = ["FIGURES", "TABLES", "write_reproduction"]

FIGURES = ("fig4_accel_nominal", "fig5_trajectories", "fig6_accel_vibration", "ablation",
           "e5_stress")  # fmt: skip
TABLES = ("table2_vibration_errors", "table3_handling_accuracy", "ablation", "e5_stress")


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
    """Write report.html, figures/, tables/, results.parquet and metrics.json into out_dir."""
    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    sections = []
    for exp in rep.experiments:
        pngs = {}
        for stem, fig in exp.figures.items():
            png = figure_png(fig)
            pngs[stem] = png
            path = out / "figures" / f"{stem}.png"
            atomic_write_bytes(path, png)
            paths[f"figures/{stem}.png"] = path
        for name, frame in exp.tables.items():
            if name in TABLES:
                path = out / "tables" / f"{name}.csv"
                atomic_write_bytes(path, frame.to_csv(index=False).encode())
                paths[f"tables/{name}.csv"] = path
        sections.append({"name": exp.name, "figures": pngs, "tables": exp.tables,
                         "notes": exp.notes})  # fmt: skip
    scenarios = {name: load_scenario(name).to_dict() for name in rep.config["scenarios"]}
    parameters = {"run": rep.config, "scenarios": scenarios}
    report = render_report(
        "dualarm: the paper's experiments reproduced on the Motoman SDA10",
        sections, parameters, software_versions(), rep.wall_time_s,
    )  # fmt: skip
    paths["report.html"] = out / "report.html"
    atomic_write_bytes(paths["report.html"], report.encode())
    frame = rep.results_frame()
    atomic_write(out / "results.parquet", lambda fh: frame.to_parquet(fh, index=False))
    paths["results.parquet"] = out / "results.parquet"
    summary: dict[str, Any] = {
        exp.name.split(":")[0]: exp.summary for exp in rep.experiments if exp.summary
    }
    summary["config"] = rep.config
    summary["wall_time_s"] = rep.wall_time_s
    paths["metrics.json"] = out / "metrics.json"
    atomic_write_bytes(paths["metrics.json"],
                  (json.dumps(_jsonable(summary), indent=2) + "\n").encode())  # fmt: skip
    return paths
