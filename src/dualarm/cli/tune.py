"""``dualarm tune``: one controller's gains tuned with Optuna (resumable), the best written."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from dualarm.cli._output import console, fail, num, print_rows, stage_bars
from dualarm.config import parse_override
from dualarm.control.registry import CONTROLLERS
from dualarm.errors import DualArmError
from dualarm.tuning.storage import open_study
from dualarm.tuning.study import DEFAULT_STORAGE, StudyResult, TuneSpec, run_study
from dualarm.tuning.study import search_space as spec_space
from dualarm.tuning.tuned_file import write_best_gains

__all__ = ["print_study", "tune", "tune_main"]

_MAX_ERRORS = 5


def _masked(url: str) -> str:
    """A storage URL with its password, if any, replaced by ***."""
    return re.sub(r"://([^:/@]+):[^@/]+@", r"://\1:***@", url)


def _failures(spec: TuneSpec) -> list[str]:
    """``#number type: message`` of the failed trials (not the interrupted ones)."""
    out = []
    for t in open_study(spec).get_trials(deepcopy=False):
        if t.state.name == "FAIL" and not t.user_attrs.get("interrupted"):
            message = str(t.user_attrs.get("error", "")).splitlines()
            first = message[0] if message else ""
            out.append(f"#{t.number} {t.user_attrs.get('error_type', '?')}: {first}")
    return out


def print_study(out: Console, result: StudyResult, written: Path | None) -> None:
    """The study's counts, its best trial's parameters, failures and what was written."""
    spec = result.spec
    counts = [
        ["finished", str(result.n_finished)],
        ["complete", str(result.n_complete)],
        ["feasible", str(result.n_feasible)],
        ["failed", str(result.n_failed)],
        ["interrupted, retried", str(result.n_interrupted)],
        ["run now", str(result.n_run)],
    ]
    out.print(
        f"[bold]study {spec.study}[/bold]: {spec.controller} ({spec.model} model)", highlight=False
    )
    print_rows(out, "", ["trials", "count"], counts)
    if result.best_params is not None:
        space = spec_space(spec)
        rows = [
            [
                name,
                num(value),
                num(space[name].low),
                num(space[name].high),
                "log" if space[name].log else "linear",
            ]
            for name, value in result.best_params.items()
        ]
        out.print(
            f"best: trial {result.best_number}, mean error {num(result.best_value or 0.0)} rad",
            highlight=False,
        )
        print_rows(out, "", ["parameter", "value", "low", "high", "scale"], rows)
    elif spec.multi_objective:
        out.print(f"Pareto front (feasible): trials {list(result.pareto)}", highlight=False)
    else:
        out.print("[yellow]no feasible trial[/yellow]: every complete trial broke a constraint")
    failures = _failures(spec)
    for line in failures[:_MAX_ERRORS]:
        out.print(f"  failed {line}", highlight=False, markup=False)
    if len(failures) > _MAX_ERRORS:
        out.print(f"  ... and {len(failures) - _MAX_ERRORS} more failed trials", highlight=False)
    if written is not None:
        out.print(f"wrote the best gains and their provenance to {written}", highlight=False)
    elif result.best_params is None and not spec.multi_objective:
        out.print("gains not written: no feasible trial", highlight=False)
    out.print(f"{num(result.wall_time_s)} s", highlight=False)


def tune_main(
    spec: TuneSpec,
    gains_out: str | None = None,
    write: bool = True,
    variant: str | None = None,
    terminal: Console | None = None,
) -> tuple[StudyResult, Path | None]:
    """Run the study with a progress bar, write the best gains, print the summary.

    Output that is not a terminal (a log file) gets plain progress lines instead of the bar:
    the start, every tenth of the trials, the end (:class:`~dualarm.cli._output.ProgressLines`).

    Raises:
        ConfigError: a bad spec, storage or study (see :func:`run_study`).
    """
    out = terminal or console()
    where = (
        f"dask ({spec.address or f'{spec.jobs} workers'})"
        if spec.backend == "dask"
        else f"{spec.jobs} process{'es' if spec.jobs > 1 else ''}"
    )
    out.print(
        f"tune [bold]{spec.controller}[/bold] on {', '.join(spec.scenarios)} x "
        f"{spec.seeds} seeds: {spec.trials} trials, {spec.sampler}, {where}, study "
        f"{spec.study!r} in {_masked(spec.storage)}",
        highlight=False,
    )
    with stage_bars(out, transient=False) as progress:
        result = run_study(spec, lambda done, total: progress("trials", done, total))
    written = None
    if write and not spec.multi_objective:
        written = write_best_gains(result, gains_out, variant)
    print_study(out, result, written)
    return result, written


def tune(  # noqa: PLR0913 - the command's documented options
    scenarios: Annotated[
        list[str], typer.Argument(help="Scenarios (shipped names or TOML paths); all are run.")
    ],
    controller: Annotated[str, typer.Option(help=f"One of {', '.join(CONTROLLERS)}.")],
    trials: Annotated[int, typer.Option(help="Finished trials the study must reach.")] = 48,
    seeds: Annotated[int, typer.Option(help="Runs per scenario, seeds 0..K-1.")] = 2,
    storage: Annotated[
        str, typer.Option(help="Optuna RDB URL, or a journal file (.log) for several processes.")
    ] = DEFAULT_STORAGE,
    study: Annotated[
        str | None, typer.Option(help="Study name; a rerun continues it (default: controller).")
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Scenario override key=value; controllers.NAME.KEY fixes it."),
    ] = None,
    params: Annotated[
        str | None, typer.Option(help="Comma-separated parameters to search (default: all).")
    ] = None,
    model: Annotated[str, typer.Option(help="The controller's model: nominal or fuzzy.")] = (
        "nominal"
    ),
    jobs: Annotated[int, typer.Option(help="Processes sharing the storage (dask: workers).")] = 1,
    backend: Annotated[str, typer.Option(help="local (processes) or dask.")] = "local",
    address: Annotated[
        str | None, typer.Option(help="Dask scheduler tcp://HOST:PORT (dask only).")
    ] = None,
    store: Annotated[
        str | None, typer.Option(help="Dask only: the simulations' store (default results/tune).")
    ] = None,
    sampler: Annotated[str, typer.Option(help="tpe or cmaes.")] = "tpe",
    sampler_seed: Annotated[int, typer.Option(help="The sampler's (study's) seed.")] = 0,
    multi_objective: Annotated[
        bool, typer.Option("--multi-objective", help="Pareto front of error vs peak |a|/a_max.")
    ] = False,
    gains_out: Annotated[
        str | None, typer.Option(help="Tuned file to write (default: the robot's, shipped).")
    ] = None,
    write: Annotated[bool, typer.Option(help="Write the best feasible gains.")] = True,
    variant: Annotated[
        str | None, typer.Option(help="Write them as this variant's, not the controller's.")
    ] = None,
) -> None:
    """Tune a controller's gains (Optuna; resumable), then write the best feasible ones."""
    try:
        overrides = dict(parse_override(text) for text in (set_ or []))
        names = None if params is None else tuple(p.strip() for p in params.split(",") if p)
        name = study or controller
        spec = TuneSpec(
            controller,
            tuple(scenarios),
            trials,
            seeds,
            name,
            storage=storage,
            overrides=overrides,
            params=names,
            model=model,
            sampler=sampler,
            sampler_seed=sampler_seed,
            multi_objective=multi_objective,
            jobs=jobs,
            backend=backend,
            address=address,
            store_dir=store or str(Path("results") / "tune" / name),
        )
        tune_main(spec, gains_out, write, variant)
    except DualArmError as exc:
        fail(str(exc))
