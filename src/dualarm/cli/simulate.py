"""``dualarm simulate``: one scenario with one controller; its metrics and result files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from dualarm._io import atomic_write_bytes, output_dir, staged_dir
from dualarm.cli._output import console, fail, fraction_bar, num, print_rows
from dualarm.config import parse_override
from dualarm.errors import DualArmError
from dualarm.run import simulate as run_simulation
from dualarm.scenario import load_scenario
from dualarm.sim.bag import BagHook
from dualarm.sim.loop import ProgressHook

__all__ = ["simulate"]


def simulate(
    scenario: Annotated[str, typer.Argument(help="A shipped scenario name or a TOML path.")],
    controller: Annotated[str, typer.Option(help="Controller name.")] = "composite",
    seed: Annotated[int, typer.Option(help="Seed of the mass factors and sensor noise.")] = 0,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="Scenario override key=value (repeatable), e.g. "
            "disturbance.vibration.amplitude_mps2=0.8 or controllers.pid.omega_n=30.",
        ),
    ] = None,
    out: Annotated[
        str | None, typer.Option(help="Write timeseries, metrics and scenario here.")
    ] = None,
    bag: Annotated[
        str | None,
        typer.Option(help="Also write the run as a ROS 2 bag (.mcap), in simulated time."),
    ] = None,
) -> None:
    """Simulate one scenario with one controller; print the metrics and write the results."""
    terminal = console()
    try:
        overrides = dict(parse_override(text) for text in (set_ or []))
        scn = load_scenario(scenario, overrides=overrides)
        folder = output_dir(out, "folder of --out") if out else None  # before the long run
        if bag:
            output_dir(Path(bag).expanduser().parent, "folder of --bag")
        bag_hook = BagHook(bag) if bag else None
        with fraction_bar(terminal, f"{scn.name} / {controller}") as update:
            hooks = [ProgressHook(update), *([bag_hook] if bag_hook else [])]
            res = run_simulation(scn, controller, seed=seed, hooks=hooks)
    except DualArmError as exc:
        fail(str(exc))
        return
    # a count (accel_limit_violations, ...) is held as a float; num writes it as an integer
    rows = [[key, num(float(value), key)] for key, value in res.metrics.items()]
    print_rows(terminal, f"{scn.name}, {controller}, seed {seed}", ("metric", "value"), rows)
    for warning in res.info.get("task", {}).get("warnings", []):
        terminal.print(f"[yellow]warning:[/yellow] {escape(warning)}")
    if res.info.get("safety_stop"):
        terminal.print(f"[yellow]safety condition:[/yellow] {res.info['safety_stop']}")
    if folder is not None:
        with staged_dir(folder) as stage:  # all the files, or none
            files = res.write(stage)
            atomic_write_bytes(
                stage / "scenario.json", (json.dumps(scn.to_dict(), indent=2) + "\n").encode()
            )
        written = [folder / p.name for p in (files.timeseries, files.metrics)]
        terminal.print(
            f"wrote {written[0]}, {written[1]}, {folder / 'scenario.json'}", highlight=False
        )
    if bag_hook is not None:
        terminal.print(f"wrote {bag_hook.path}", highlight=False)
