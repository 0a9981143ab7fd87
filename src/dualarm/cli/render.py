"""``dualarm render``: a run filmed off-screen to an H.264 video, with a progress bar."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from dualarm._io import output_dir
from dualarm.cli._output import console, fail, fraction_bar
from dualarm.errors import DualArmError
from dualarm.report.video import render_video

__all__ = ["render"]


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
    terminal = console()
    try:
        output_dir(Path(out).expanduser().parent, "folder of --out")
        with fraction_bar(terminal, f"render {scenario} / {controller}") as update:
            info = render_video(
                scenario,
                controller,
                out,
                seed=seed,
                fps=fps,
                width=width,
                height=height,
                duration_s=duration,
                progress=update,
            )
    except DualArmError as exc:
        fail(str(exc))
        return
    terminal.print(
        f"wrote {info.path}: {info.n_frames} frames, {info.width}x{info.height}", highlight=False
    )
