"""The ``dualarm`` command. It only wires library calls together."""

from __future__ import annotations

import json
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

import dualarm as da

app = typer.Typer(
    name="dualarm",
    help="Cooperative control of dual-arm robots under joint angle, velocity and "
    "acceleration limits.",
    no_args_is_help=True,
    add_completion=False,
)


@app.callback()
def _root() -> None:
    """Cooperative control of dual-arm robots: plan, control, simulate, measure, report."""


def _console() -> Console:
    return Console()


def _fail(message: str) -> None:
    _console().print(f"[red]error:[/red] {message}")
    raise typer.Exit(code=2)


@app.command()
def models(
    name: Annotated[
        str | None, typer.Argument(help="A built-in robot name or a URDF/MJCF path.")
    ] = None,
    carrier: Annotated[str | None, typer.Option(help="Add a carrier: 'planar'.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")] = False,
) -> None:
    """List the built-in robots with nv, joint groups and limits."""
    names = [name] if name else list(da.BUILTIN_ROBOTS)
    try:
        robots = [da.load_robot(n, carrier=carrier) for n in names]
    except da.DualArmError as exc:
        _fail(str(exc))
        return
    if as_json:
        typer.echo(json.dumps([r.summary() for r in robots] if not name else robots[0].summary(),
                              indent=2))  # fmt: skip
        return
    console = _console()
    overview = Table(title="dualarm robots")
    for col in ("robot", "nv", "groups", "tools", "locked"):
        overview.add_column(col)
    for robot in robots:
        groups = ", ".join(f"{k} {len(v)}" for k, v in robot.groups.items())
        overview.add_row(
            robot.name,
            str(robot.nv),
            groups,
            f"{robot.tool_frames['left']} / {robot.tool_frames['right']}",
            str(len(robot.locked_joints)),
        )
    console.print(overview)
    for robot in robots:
        lim = robot.limits
        table = Table(title=f"{robot.name}: joint limits")
        for col in ("#", "joint", "group", "q range [deg]", "v_max [deg/s]",
                    "a_max [rad/s^2]", "tau_max [N m]", "armature [kg m^2]"):  # fmt: skip
            table.add_column(escape(col), justify="right" if col != "joint" else "left")
        group_of = {i: g for g, idx in robot.groups.items() for i in idx}
        for i, joint in enumerate(robot.joint_names):
            table.add_row(
                str(i),
                joint,
                group_of.get(i, ""),
                f"{np.rad2deg(lim.q_min[i]):.0f} .. {np.rad2deg(lim.q_max[i]):.0f}",
                f"{np.rad2deg(lim.v_max[i]):.0f}",
                f"{lim.a_max[i]:.2f}",
                f"{lim.tau_max[i]:.1f}",
                f"{robot.armature[i]:.3f}",
            )
        console.print(table)


def _parse_joint_target(robot: da.RobotModel, text: str) -> np.ndarray:
    """A named pose or comma-separated joint values [rad]."""
    if text in robot.poses:
        return robot.pose(text)
    try:
        values = np.array([float(x) for x in text.replace(" ", "").split(",") if x], dtype=float)
    except ValueError:
        raise da.ConfigError(
            f"--to must be a named pose ({', '.join(robot.poses)}) or {robot.nv} comma-separated "
            f"joint values [rad], got {text!r}"
        ) from None
    if values.shape != (robot.nv,):
        raise da.ConfigError(f"--to needs {robot.nv} joint values, got {values.size}")
    return values


@app.command()
def plan(
    to: Annotated[
        str, typer.Option(help="Goal: a named pose or comma-separated joint values [rad].")
    ],
    robot: Annotated[str, typer.Option(help="Robot name or description path.")] = "sda10",
    start: Annotated[
        str, typer.Option("--from", help="Start: a named pose or joint values.")
    ] = "home",
    mode: Annotated[str, typer.Option(help="min_accel or fixed_accel.")] = "min_accel",
    accel_scale: Annotated[float, typer.Option(help="Fraction of a_max the plan may use.")] = 0.8,
    duration: Annotated[float | None, typer.Option(help="Duration [s]; default the least.")] = None,
    plot: Annotated[str | None, typer.Option(help="Write a q/v/a plot to this PNG.")] = None,
) -> None:
    """Plan a synchronised three-phase move and print its phases per joint."""
    try:
        rob = da.load_robot(robot)
        q0, q1 = _parse_joint_target(rob, start), _parse_joint_target(rob, to)
        traj = da.plan_synchronized(q0, q1, rob.limits, mode=mode, duration=duration,
                                    accel_scale=accel_scale)  # fmt: skip
    except da.DualArmError as exc:
        _fail(str(exc))
        return
    t1, t2 = traj.switch_times
    table = Table(title=f"{rob.name}: {mode} plan, tm = {traj.duration:.4f} s")
    for col in ("joint", "dq [rad]", "phi [rad/s^2]", "t1 [s]", "t2 [s]", "cruise [rad/s]",
                "|phi|/a_max"):  # fmt: skip
        table.add_column(escape(col), justify="left" if col == "joint" else "right")
    for i, name in enumerate(rob.joint_names):
        table.add_row(
            name,
            f"{q1[i] - q0[i]:+.4f}",
            f"{traj.phi[i]:+.4f}",
            f"{t1[i]:.4f}",
            f"{t2[i]:.4f}",
            f"{traj.cruise_velocity[i]:+.4f}",
            f"{abs(traj.phi[i]) / rob.limits.a_max[i]:.3f}",
        )
    _console().print(table)
    if plot:
        from dualarm.report.figures import plot_trajectory, save

        path = save(plot_trajectory(traj, rob.limits), plot)
        _console().print(f"wrote {path}")


@app.command()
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
    ] = None,  # fmt: skip
    out: Annotated[
        str | None, typer.Option(help="Write timeseries, metrics and scenario here.")
    ] = None,
) -> None:
    """Simulate one scenario with one controller; print the metrics and write the results."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from dualarm.tasks import parse_override

    try:
        overrides = dict(parse_override(text) for text in (set_ or []))
        scn = da.load_scenario(scenario, overrides=overrides)
        console = _console()
        with Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                      TextColumn("{task.percentage:>3.0f}%"), TimeRemainingColumn(),
                      console=console, transient=True) as bar:  # fmt: skip
            job = bar.add_task(f"{scn.name} / {controller}", total=1.0)
            res = da.simulate(scn, controller, seed=seed,
                              progress=lambda k, n: bar.update(job, completed=k / n))  # fmt: skip
    except da.DualArmError as exc:
        _fail(str(exc))
        return
    table = Table(title=f"{scn.name}, {controller}, seed {seed}")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in res.metrics.items():
        table.add_row(key, f"{value:.6g}")
    console.print(table)
    if res.info.get("safety_stop"):
        console.print(f"[yellow]safety condition:[/yellow] {res.info['safety_stop']}")
    if out:
        from pathlib import Path

        folder = Path(out)
        files = res.write(folder)
        (folder / "scenario.json").write_text(json.dumps(scn.to_dict(), indent=2) + "\n")
        console.print(f"wrote {files.timeseries}, {files.metrics}, {folder / 'scenario.json'}")


_SHORT = {
    "tracking_error_mean_rad": "e mean [rad]",
    "tracking_error_max_rad": "e max [rad]",
    "accel_limit_violations": "|a|>a_max",
    "accel_peak_ratio": "peak |a|/a_max",
    "lr_accel_mismatch_rms": "L/R accel",
    "internal_force_max_n": "squeeze max [N]",
    "torque_saturation_fraction": "tau sat",
    "chattering_index": "chatter",
    "object_position_error_final_m": "box err [m]",
}


def _print_frame(console: Console, title: str, frame: Any) -> None:
    """A DataFrame as a rich table (long metric names shortened)."""
    table = Table(title=title)
    for col in frame.columns:
        name = _SHORT.get(str(col), str(col))
        for suffix, unit in (("_pct", " [%]"), ("_rad_s2", " [rad/s^2]"), ("_rad", " [rad]")):
            if name.endswith(suffix):
                name = name[: -len(suffix)] + unit
                break
        table.add_column(escape(name), justify="left" if frame[col].dtype == object else "right")
    for row in frame.itertuples(index=False):
        table.add_row(*[f"{x:.3g}" if isinstance(x, float) else str(x) for x in row])
    console.print(table)


@app.command()
def reproduce(
    quick: Annotated[
        bool, typer.Option(help="20 E4 trials instead of 200 (about 2-4 min).")
    ] = False,
    out: Annotated[str, typer.Option(help="Output folder.")] = "results/reproduce",
    jobs: Annotated[int | None, typer.Option(help="Worker processes (default: CPUs).")] = None,
    trials: Annotated[int | None, typer.Option(help="Number of E4 trials.")] = None,
    seed: Annotated[int, typer.Option(help="Seed of the runs and the E4 trials.")] = 0,
) -> None:
    """Run the paper's experiments E1-E4 and the ablation; print and write every table."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from dualarm.experiments import run_paper_experiments
    from dualarm.report.outputs import write_reproduction

    console = _console()
    try:
        with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                      console=console, transient=True) as bar:  # fmt: skip
            tasks: dict[str, Any] = {}

            def progress(stage: str, done: int, total: int) -> None:
                if stage not in tasks:
                    tasks[stage] = bar.add_task(stage, total=total)
                bar.update(tasks[stage], completed=done)

            rep = run_paper_experiments(quick=quick, trials=trials, jobs=jobs, seed=seed,
                                        progress=progress)  # fmt: skip
        paths = write_reproduction(rep, out)
    except da.DualArmError as exc:
        _fail(str(exc))
        return
    for exp in rep.experiments:
        for name, frame in exp.tables.items():
            if "scenario" in frame.columns:  # one table per scenario keeps it readable
                for scenario, part in frame.groupby("scenario", sort=False):
                    _print_frame(console, f"{exp.name}: {name}, {scenario}",
                                 part.drop(columns="scenario"))  # fmt: skip
            else:
                _print_frame(console, f"{exp.name}: {name}", frame)
        for note in exp.notes:
            console.print(f"[yellow]{exp.name}:[/yellow] {note}")
    console.print(f"wrote {paths['report.html']} and {len(paths) - 1} more files "
                  f"in {rep.wall_time_s:.0f} s")  # fmt: skip


@app.command()
def sweep(
    sweep_file: Annotated[
        str, typer.Argument(help="A sweep TOML file: controllers x grid x seeds.")
    ],
    out: Annotated[str, typer.Option(help="Output folder; a rerun into it resumes the sweep.")],
    backend: Annotated[str, typer.Option(help="local (a process pool) or dask.")] = "local",
    address: Annotated[
        str | None,
        typer.Option(help="Dask scheduler tcp://HOST:PORT (dask only); default: a LocalCluster."),
    ] = None,
    workers: Annotated[int | None, typer.Option(help="Worker processes (default: CPUs).")] = None,
    retry_failed: Annotated[
        bool, typer.Option("--retry-failed", help="Run again the trials that ended in an error.")
    ] = False,
) -> None:
    """Run a sweep (resumable), then print a summary table and write summary.csv and plots."""
    from dualarm.experiments.sweep import sweep_main

    try:
        sweep_main(sweep_file, out, backend=backend, address=address, workers=workers,
                   retry_failed=retry_failed, console=_console())  # fmt: skip
    except da.DualArmError as exc:
        _fail(str(exc))


@app.command()
def render(
    scenario: Annotated[str, typer.Argument(help="A shipped scenario name or a TOML path.")],
    out: Annotated[str, typer.Option(help="The .mp4 file to write.")] = "run.mp4",
    controller: Annotated[str, typer.Option(help="Controller name.")] = "composite",
    seed: Annotated[int, typer.Option(help="Seed of the run.")] = 0,
    fps: Annotated[float, typer.Option(help="Frames per second of simulated time.")] = 30.0,
    width: Annotated[int, typer.Option(help="Frame width [px].")] = 640,
    height: Annotated[int, typer.Option(help="Frame height [px].")] = 480,
    duration: Annotated[float | None, typer.Option(help="Render only this long [s].")] = None,
) -> None:
    """Render a run off-screen with MuJoCo (MUJOCO_GL=egl) to an H.264 video."""
    from dualarm.report.video import render_main

    try:
        info = render_main(scenario, controller=controller, out=out, seed=seed, fps=fps,
                           width=width, height=height, duration_s=duration)  # fmt: skip
    except da.DualArmError as exc:
        _fail(str(exc))
        return
    _console().print(f"wrote {info.path}: {info.n_frames} frames, {info.width}x{info.height}")


@app.command()
def bench(
    quick: Annotated[bool, typer.Option(help="Small counts (seconds; indicative only).")] = False,
    json_out: Annotated[str, typer.Option("--json", help="Write the results here.")] = "bench.json",
) -> None:
    """Benchmarks: controllers, planner, simulation real-time factor, sweep scaling."""
    from dualarm.bench import bench_main

    try:
        bench_main(quick=quick, json_path=json_out, console=_console())
    except da.DualArmError as exc:
        _fail(str(exc))


def main() -> None:
    """Entry point for ``python -m dualarm``."""
    app()
