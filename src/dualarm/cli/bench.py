"""``dualarm bench``: the benchmark suite, its tables, and the results as JSON."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

from dualarm._io import output_dir
from dualarm.bench import suite
from dualarm.bench.report import results_tables, title, write_results
from dualarm.cli._output import console, fail, print_frame
from dualarm.errors import DualArmError

__all__ = ["bench", "bench_main"]


def bench_main(
    quick: bool = False,
    json_path: str | os.PathLike[str] | None = "bench.json",
    terminal: Console | None = None,
) -> dict[str, Any]:
    """Run the suite with a status line, print one table per section, write the JSON.

    Args:
        quick: the quick suite (see :func:`dualarm.bench.run_benchmarks`).
        json_path: where to write the results as JSON (None: do not write); its folder is
            checked before the suite runs.
        terminal: the console to print to (default: stdout).

    Raises:
        OutputError: the folder of ``json_path`` cannot be written.
    """
    out = terminal or console()
    if json_path is not None:
        output_dir(Path(json_path).expanduser().parent, "folder of --json")  # before the runs
    with out.status("benchmarking") as status:
        results = suite.run_benchmarks(
            quick, progress=lambda name: status.update(f"benchmark: {name}")
        )
    out.print(title(results), highlight=False)
    for name, frame in results_tables(results).items():
        print_frame(out, name, frame)
    if json_path is not None:
        path = write_results(results, json_path)
        out.print(f"wrote {path} (total {results['total_wall_s']:.0f} s)", highlight=False)
    return results


def bench(
    quick: Annotated[bool, typer.Option(help="Small counts (seconds; indicative only).")] = False,
    json_out: Annotated[str, typer.Option("--json", help="Write the results here.")] = "bench.json",
) -> None:
    """Benchmarks: controllers, planner, simulation real-time factor, sweep and env scaling."""
    try:
        bench_main(quick=quick, json_path=json_out)
    except DualArmError as exc:
        fail(str(exc))
