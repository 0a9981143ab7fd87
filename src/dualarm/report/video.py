"""Videos of a simulated run: the closed loop of :func:`dualarm.simulate`, filmed off-screen.

``render_video`` builds the run with ``prepare_run``, as ``simulate`` does, and runs the same
loop (:func:`dualarm.sim.run`, with the scenario's settle phase) with one more hook, a
:class:`FrameHook`: every 1/fps s of simulated time after t = 0 it renders one frame from a
fixed free camera in front of the robot, slightly to its left, that sees both arms and the
task's whole path, with the reference drawn on top (:mod:`dualarm.report.overlay`).

Rendering is off-screen (:mod:`dualarm.report.rendering`; set ``MUJOCO_GL=egl`` on a headless
machine). Encoding needs the optional ``video`` extra (imageio and imageio-ffmpeg): H.264 in
an .mp4.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from dualarm._io import output_dir, output_error
from dualarm.errors import ConfigError, OutputError
from dualarm.report.overlay import ReferenceOverlay, task_camera
from dualarm.report.rendering import check_size, render_frame, renderer, set_shadows
from dualarm.run import prepare_run
from dualarm.scenario import Scenario, load_scenario
from dualarm.sim.loop import Episode, Hook, ProgressHook, Step, run

__all__ = ["FrameHook", "VideoInfo", "render_frame", "render_video", "task_camera"]

INSTALL_HINT = 'pip install "dualarm[video]"'


@dataclass(frozen=True)
class VideoInfo:
    """What :func:`render_video` wrote.

    Attributes:
        path: the .mp4 file.
        n_frames: frames written (``round(duration_s * fps)``, at least 1).
        width: frame width [px].
        height: frame height [px].
        fps: frames per second of simulated time [1/s].
    """

    path: Path
    n_frames: int
    width: int
    height: int
    fps: float


@dataclass(frozen=True)
class VideoSettings:
    """How to film a run.

    Attributes:
        fps: frames per second of simulated time [1/s], > 0 and at most the control rate.
        width: frame width [px], even, >= 16.
        height: frame height [px], even, >= 16.
        duration_s: simulated time to film [s] > 0; None: the reference's duration.
        shadows: draw shadows (see :func:`render_video`).
    """

    fps: float = 30.0
    width: int = 640
    height: int = 480
    duration_s: float | None = None
    shadows: bool = False


class FrameHook(Hook):
    """Calls ``on_frame(k, t_run)`` whenever frame k of a film at ``fps`` becomes due.

    Frame k shows the plant at simulated time ``t = k / fps`` of the run (t = 0 is the end of
    the settle phase): it is taken after the first control step that reaches that time.

    Args:
        fps: frames per second of simulated time [1/s].
        n_frames: how many frames to take.
        on_frame: draws and stores one frame of the plant's current state.
    """

    def __init__(self, fps: float, n_frames: int, on_frame: Callable[[int, float], None]) -> None:
        self.fps = float(fps)
        self.n_frames = int(n_frames)
        self.on_frame = on_frame
        self.frames_done = 0
        self._tol_s = 0.0

    def on_reset(self, episode: Episode) -> None:
        """Start counting frames at the end of the settle phase (the plant's time 0)."""
        self._tol_s = 0.5 * episode.timing.physics_dt_s
        self.frames_done = 0
        self._capture(episode)

    def on_step(self, episode: Episode, step: Step) -> None:
        """Take the frames that became due."""
        self._capture(episode)

    def on_end(self, episode: Episode) -> None:
        """The run can end a step short of the last frame: take what is missing."""
        while self.frames_done < self.n_frames:
            self.on_frame(self.frames_done, self.frames_done / self.fps)
            self.frames_done += 1

    def _capture(self, episode: Episode) -> None:
        time_s = episode.plant.data.time
        while self.frames_done < self.n_frames:
            t_run = self.frames_done / self.fps
            if time_s + self._tol_s < t_run:  # the plant's clock is the record time
                return
            self.on_frame(self.frames_done, t_run)
            self.frames_done += 1


def _video_writer(path: Path, width: int, height: int, fps: float) -> Any:
    """A started imageio-ffmpeg frame sink (H.264, yuv420p, no resizing of even sizes)."""
    import imageio_ffmpeg  # noqa: PLC0415 - the optional video extra

    writer = imageio_ffmpeg.write_frames(
        str(path),
        (width, height),
        fps=fps,
        codec="libx264",
        quality=7,
        macro_block_size=2,
        pix_fmt_out="yuv420p",
    )
    writer.send(None)  # start ffmpeg
    return writer


def _check_video_deps() -> None:
    try:
        import imageio  # noqa: F401, PLC0415 - the optional video extra
        import imageio_ffmpeg  # noqa: F401, PLC0415
    except ImportError:
        raise ConfigError(
            f"writing videos needs imageio and imageio-ffmpeg: {INSTALL_HINT}"
        ) from None


def _check_settings(out: Path, settings: VideoSettings, control_dt_s: float) -> None:
    if out.suffix.lower() != ".mp4":
        raise ConfigError(f"video path must end in .mp4, got {str(out)!r}")
    check_size(settings.width, settings.height)
    fps, duration_s = settings.fps, settings.duration_s
    if isinstance(fps, bool) or not (isinstance(fps, (int, float)) and math.isfinite(fps)):
        raise ConfigError(f"fps must be a finite number > 0, got {fps!r}")
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise ConfigError(f"duration_s must be > 0 (or None: the whole run), got {duration_s!r}")
    if not 0 < fps <= 1.0 / control_dt_s:
        raise ConfigError(
            f"fps must be in (0, {1.0 / control_dt_s:g}] (the control rate), got {fps!r}"
        )


def render_video(  # noqa: PLR0913 - the documented keywords of `dualarm render`
    scenario: Scenario | str | Path,
    controller: str,
    out_path: str | Path,
    seed: int = 0,
    fps: float = 30,
    width: int = 640,
    height: int = 480,
    duration_s: float | None = None,
    hooks: Iterable[Hook] = (),
    model: str = "nominal",
    shadows: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> VideoInfo:
    """Simulate a scenario as :func:`dualarm.simulate` does and film it to an .mp4.

    Frame k shows the plant at simulated time t = k / fps of the run (t = 0 is the end of the
    settle phase), for k = 0 .. round(duration_s * fps) - 1, so the video lasts duration_s.

    Args:
        scenario: a :class:`Scenario`, a shipped scenario name or a TOML path.
        controller: a registered controller name (its scenario parameter table applies).
        out_path: the video file; must end in .mp4 (parent folders are created).
        seed: seeds the plant's mass factors and the encoder noise (as in ``simulate``).
        fps: frames per second of simulated time [1/s], > 0 and at most the control rate.
        width: frame width [px], even, >= 16.
        height: frame height [px], even, >= 16.
        duration_s: simulated time to film [s] > 0; default the reference's duration.
        hooks: more loop hooks, run after the frame hook.
        model: the controller's dynamics, "nominal" or "fuzzy" (as in ``simulate``).
        shadows: draw shadows. Off by default: with software OpenGL (Mesa llvmpipe, what a
            machine without a GPU has) they make a 640x480 frame ~5x slower (0.36 s instead
            of 0.07 s on a 2-CPU Xeon); on a GPU they are nearly free.
        progress: called as progress(step, n_steps) every 100 control steps (a
            :class:`~dualarm.sim.loop.ProgressHook`).

    Raises:
        ConfigError: bad suffix, size, fps or duration; imageio-ffmpeg missing; no OpenGL.
        SimulationDiverged: the physics blew up (the partial video is removed).
        OutputError: the video cannot be written: its folder, or the encoder failing part
            way (a full disk); the partial video is removed and an existing file at
            ``out_path`` is left as it was.
    """
    settings = VideoSettings(float(fps), width, height, duration_s, shadows)
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    out = Path(out_path)
    _check_settings(out, settings, scn.timing.control_dt_s)
    _check_video_deps()
    setup = prepare_run(scn, controller, seed, model=model)
    episode = setup.episode
    if duration_s is not None:
        episode = Episode(
            episode.plant,
            episode.controller,
            setup.task,
            episode.sensor,
            episode.timing,
            episode.safety,
            duration_s=duration_s,
        )
    extra = list(hooks) + ([ProgressHook(progress)] if progress is not None else [])
    return _film(episode, setup.seed, out, settings, extra)


def _film(
    episode: Episode, seed: int, out: Path, settings: VideoSettings, hooks: list[Hook]
) -> VideoInfo:
    plant, task = episode.plant, episode.task
    fps = settings.fps
    duration = episode.t_grid[-1]
    n_frames = max(1, int(round(duration * fps)))
    q_ref = task.reference.sample(np.arange(n_frames) / fps).q
    camera = task_camera(task)  # type: ignore[arg-type]
    overlay = ReferenceOverlay(plant, task)  # type: ignore[arg-type]
    folder = output_dir(out.parent, "folder of the video")
    try:  # ffmpeg writes a temp file beside ``out``, moved into place when it is complete
        fd, name = tempfile.mkstemp(dir=folder, prefix=f".{out.name}.", suffix=".mp4")
        os.close(fd)
    except OSError as exc:
        raise output_error(out, exc) from None
    tmp = Path(name)
    with renderer(plant.model, settings.width, settings.height) as frames:
        writer = _video_writer(tmp, settings.width, settings.height, fps)
        ok = False
        try:

            def on_frame(k: int, t_run: float) -> None:
                _draw(frames, plant.data, camera, overlay, q_ref[k], settings.shadows)
                try:
                    writer.send(np.ascontiguousarray(frames.render()))
                except OSError as exc:
                    raise _encoder_failed(out, k, n_frames, exc) from exc

            run(episode, [FrameHook(fps, n_frames, on_frame), *hooks], seed=seed)
            writer.close()
            _check_encoded(tmp, out, n_frames)
            os.replace(tmp, out)
            ok = True
        except OSError as exc:
            if isinstance(exc, OutputError):
                raise
            raise output_error(out, exc) from exc
        finally:
            writer.close()
            if not ok:
                tmp.unlink(missing_ok=True)
    return VideoInfo(
        path=out, n_frames=n_frames, width=settings.width, height=settings.height, fps=fps
    )


def _check_encoded(tmp: Path, out: Path, n_frames: int) -> None:
    """Raise OutputError unless the encoded file ``tmp`` holds all ``n_frames`` frames.

    imageio-ffmpeg does not look at ffmpeg's exit status when the writer closes, so an encoder
    that fails after the last frame (a full disk while writing the MP4 index, a killed
    process) would leave a broken file behind silently; ffmpeg counts the frames of the file
    instead (a stream copy, no decoding).
    """
    import imageio_ffmpeg  # noqa: PLC0415 - the optional video extra

    try:
        found = int(imageio_ffmpeg.count_frames_and_secs(str(tmp))[0])
    except (RuntimeError, OSError) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise OutputError(
            f"cannot write the output file {str(out)!r}: the encoder (ffmpeg) took all "
            f"{n_frames} frames but its file cannot be read back ({first}); no partial video "
            "is left"
        ) from None
    if found != n_frames:
        raise OutputError(
            f"cannot write the output file {str(out)!r}: the encoder (ffmpeg) took {n_frames} "
            f"frames but its file holds {found}; no partial video is left"
        )


def _encoder_failed(out: Path, k: int, n_frames: int, exc: OSError) -> OutputError:
    """The OutputError of the encoder failing at frame ``k``: a full disk, a vanished folder."""
    first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
    return OutputError(
        f"cannot write the output file {str(out)!r}: the encoder (ffmpeg) stopped taking "
        f"frames at frame {k} of {n_frames} ({first}); ffmpeg's own message on stderr says "
        f"why (e.g. no space left on the device); no partial video is left"
    )


def _draw(  # noqa: PLR0913 - one frame's inputs
    frames: Any,
    data: mujoco.MjData,
    camera: mujoco.MjvCamera,
    overlay: ReferenceOverlay,
    q_ref: NDArray[np.float64],
    shadows: bool,
) -> None:
    frames.update_scene(data, camera)
    set_shadows(frames.scene, shadows)
    overlay.draw(frames.scene, q_ref)
