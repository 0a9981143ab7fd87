"""Videos of a simulated run: the closed loop of :func:`dualarm.simulate`, filmed off-screen.

``render_video`` builds the run with ``prepare_run``, as ``simulate`` does, and runs the same
loop (:func:`dualarm.sim.run_closed_loop`, with the scenario's settle phase); every 1/fps s of
simulated time after t = 0 it renders one frame from a fixed free camera in front of the robot,
slightly to its left, that sees both arms and the whole box path. Drawn on top of the physics:

- the reference box pose as a green wireframe ghost (the box pose the joint reference puts
  between the two tool frames: forward kinematics of ``q_ref(t)`` and the left grasp);
- the whole reference box path as a thin blue line.

Rendering is off-screen with ``mujoco.Renderer``. MuJoCo picks its OpenGL backend from
``MUJOCO_GL`` when ``mujoco`` is first imported: set ``MUJOCO_GL=egl`` (GPU or Mesa EGL) or
``MUJOCO_GL=osmesa`` (software) before that on a headless machine. If ``MUJOCO_GL`` is not set
and a Linux machine has no display, frames are rendered through an EGL context created here
(the same calls as ``mujoco.Renderer``), since MuJoCo's default, GLFW, needs a display.

Encoding needs the optional ``video`` extra (imageio and imageio-ffmpeg): H.264 in an .mp4.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import mujoco
import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError

if TYPE_CHECKING:
    from dualarm.planning.base import TrajectoryBase
    from dualarm.sim.plant import Plant
    from dualarm.tasks.handling import HandlingTask
    from dualarm.tasks.scenario import Scenario

__all__ = ["VideoInfo", "render_frame", "render_video", "task_camera"]

INSTALL_HINT = 'pip install "dualarm[video]"'
GHOST_RGBA = (0.1, 0.9, 0.2, 1.0)
GHOST_SCALE = 1.02  # edges drawn just outside the box, so that they stay visible
PATH_RGBA = (0.2, 0.6, 1.0, 1.0)
PATH_POINTS = 120  # segments of the drawn reference box path
_MIN_SIZE_PX = 16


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


# --------------------------------------------------------------------------- rendering


def _headless_linux() -> bool:
    return sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    )


class _EGLRenderer:
    """The calls of ``mujoco.Renderer`` (RGB only) on an EGL context created here.

    Used when ``MUJOCO_GL`` is unset on a Linux machine without a display, where MuJoCo's
    import-time default (GLFW) cannot open a context.
    """

    def __init__(self, model: mujoco.MjModel, height: int, width: int) -> None:
        try:
            from mujoco.egl import GLContext
        except Exception as exc:  # ImportError, or a missing libEGL
            raise ConfigError(
                "no OpenGL context for off-screen rendering: MUJOCO_GL is unset, there is no "
                f"display, and EGL is not available ({exc}); set MUJOCO_GL=osmesa (software "
                "rendering) before importing dualarm"
            ) from exc
        self._gl = GLContext(width, height)
        self._gl.make_current()
        self._open = True
        self._model = model
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._scene = mujoco.MjvScene(model, maxgeom=10000)
        self._option = mujoco.MjvOption()
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._context)
        self._pixels = np.empty((height, width, 3), dtype=np.uint8)

    @property
    def scene(self) -> mujoco.MjvScene:
        """The abstract scene (add user geoms after :meth:`update_scene`)."""
        return self._scene

    def update_scene(self, data: mujoco.MjData, camera: mujoco.MjvCamera) -> None:
        """Rebuild the scene from ``data`` seen by ``camera``."""
        mujoco.mjv_updateScene(
            self._model,
            data,
            self._option,
            None,
            camera,
            mujoco.mjtCatBit.mjCAT_ALL.value,
            self._scene,
        )

    def render(self) -> NDArray[np.uint8]:
        """The scene as an RGB image, shape (height, width, 3), top row first."""
        self._gl.make_current()
        mujoco.mjr_render(self._rect, self._scene, self._context)
        mujoco.mjr_readPixels(self._pixels, None, self._rect, self._context)
        return np.flipud(self._pixels).copy()

    def close(self) -> None:
        """Free the GL resources."""
        if self._open:
            self._open = False
            self._gl.make_current()
            self._context.free()
            self._gl.free()


def _fit_offscreen_buffer(model: mujoco.MjModel, width: int, height: int) -> None:
    """Grow the model's off-screen framebuffer to the frame size (visual setting only)."""
    glob = model.vis.global_
    glob.offwidth = max(int(glob.offwidth), width)
    glob.offheight = max(int(glob.offheight), height)


@contextmanager
def _renderer(model: mujoco.MjModel, width: int, height: int) -> Iterator[Any]:
    """An off-screen renderer of ``model``: ``mujoco.Renderer``, or EGL on a headless Linux."""
    _check_size(width, height)
    _fit_offscreen_buffer(model, width, height)
    if os.environ.get("MUJOCO_GL") is None and _headless_linux():
        renderer: Any = _EGLRenderer(model, height, width)
    else:
        try:
            renderer = mujoco.Renderer(model, height, width)
        except Exception as exc:  # MuJoCo raises FatalError, ImportError or RuntimeError here
            raise ConfigError(
                f"off-screen rendering failed (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}): "
                f"{exc}. On a headless machine set MUJOCO_GL=egl (or osmesa) before mujoco is "
                "first imported, e.g. MUJOCO_GL=egl dualarm render ..."
            ) from exc
    try:
        yield renderer
    finally:
        renderer.close()


def task_camera(
    task: HandlingTask,
    distance_m: float = 2.1,
    azimuth_deg: float = 205.0,
    elevation_deg: float = -20.0,
) -> mujoco.MjvCamera:
    """A free camera on the middle of the box's path, in front of the robot, a little to its left.

    Args:
        task: the handling task (its box waypoints give the point looked at).
        distance_m: camera distance from that point [m].
        azimuth_deg: MuJoCo azimuth [deg]; 180 looks along -x (from the robot's front).
        elevation_deg: MuJoCo elevation [deg]; negative looks down.
    """
    positions = np.asarray(task.box_waypoints)[:, :3, 3]
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    lookat = 0.5 * (positions.min(axis=0) + positions.max(axis=0))
    lookat[2] -= 0.1
    cam.lookat[:] = lookat
    cam.distance = float(distance_m)
    cam.azimuth = float(azimuth_deg)
    cam.elevation = float(elevation_deg)
    return cam


def _set_shadows(scene: mujoco.MjvScene, shadows: bool) -> None:
    scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(bool(shadows))


def render_frame(
    plant: Plant,
    camera: mujoco.MjvCamera,
    width: int = 640,
    height: int = 480,
    shadows: bool = False,
) -> NDArray[np.uint8]:
    """One RGB image of the plant's current state, shape (height, width, 3).

    Opens and closes a renderer on each call (use :func:`render_video` for a sequence). Grows
    ``plant.model``'s off-screen framebuffer if the frame is larger (a visual setting only).
    ``shadows`` as in :func:`render_video`.

    Raises:
        ConfigError: bad size, or no OpenGL context (the message says which MUJOCO_GL to set).
    """
    with _renderer(plant.model, width, height) as renderer:
        renderer.update_scene(plant.data, camera)
        _set_shadows(renderer.scene, shadows)
        return np.asarray(renderer.render(), dtype=np.uint8).copy()


# --------------------------------------------------------------------------- overlays


class _Overlay:
    """The reference box as scene user geoms: a wireframe at q_ref(t), and its whole path."""

    def __init__(self, plant: Plant, task: HandlingTask, reference: TrajectoryBase) -> None:
        model = plant.model
        self._model = model
        self._data = mujoco.MjData(model)
        self._qadr = np.array([model.joint(n).qposadr[0] for n in task.robot.joint_names])
        self._tool = task.robot.tool_frames["left"]
        self._box_from_tool = np.linalg.inv(task.grasp_left)
        self._half_size = 0.5 * GHOST_SCALE * np.asarray(task.box.size_m, dtype=float)
        t = np.linspace(0.0, reference.duration, PATH_POINTS + 1)
        q_path = reference.sample(t).q
        self._path = np.array([self.box_pose(q)[:3, 3] for q in q_path])

    def box_pose(self, q_ref: NDArray[np.float64]) -> NDArray[np.float64]:
        """4x4 world pose of the box held at the reference joints ``q_ref``."""
        self._data.qpos[self._qadr] = q_ref
        mujoco.mj_kinematics(self._model, self._data)
        bid = self._model.body(self._tool).id
        tool = np.eye(4)
        tool[:3, :3] = self._data.xmat[bid].reshape(3, 3)
        tool[:3, 3] = self._data.xpos[bid]
        return tool @ self._box_from_tool

    def draw(self, scene: mujoco.MjvScene, q_ref: NDArray[np.float64]) -> None:
        """Append the ghost's edges and the path line to ``scene`` (as far as it has room)."""
        pose = self.box_pose(q_ref)
        corners = pose[:3, 3] + (_CORNERS * self._half_size) @ pose[:3, :3].T
        for i, j in _EDGES:
            _add_line(scene, corners[i], corners[j], GHOST_RGBA, 2.5)
        for a, b in zip(self._path[:-1], self._path[1:]):
            _add_line(scene, a, b, PATH_RGBA, 2.0)


_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
_EDGES = tuple(
    (i, j)
    for i in range(8)
    for j in range(i + 1, 8)
    if np.count_nonzero(_CORNERS[i] != _CORNERS[j]) == 1
)


def _add_line(
    scene: mujoco.MjvScene,
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    rgba: tuple[float, ...],
    width_px: float,
) -> None:
    """Append a line from ``a`` to ``b`` [m] to ``scene`` if it has room and length."""
    if scene.ngeom >= scene.maxgeom or np.linalg.norm(b - a) < 1e-6:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        geom,
        mujoco.mjtGeom.mjGEOM_LINE.value,
        np.zeros(3),
        np.zeros(3),
        np.eye(3).reshape(9),
        np.asarray(rgba, np.float32),
    )
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE.value, width_px, a, b)
    scene.ngeom += 1


# --------------------------------------------------------------------------- the run


class _FilmedPlant:
    """The plant as ``run_closed_loop`` sees it, rendering each due frame after a step.

    Every attribute but :meth:`step` is the plant's own, so the loop runs exactly as in
    ``simulate``. Frame k shows the state at simulated time ``t0 + k / fps``, where t0 is the end
    of the settle phase (the run's t = 0).
    """

    def __init__(
        self,
        plant: Plant,
        t0_s: float,
        fps: float,
        n_frames: int,
        on_frame: Callable[[int, float], None],
    ) -> None:
        self._plant = plant
        self._t0_s = t0_s
        self._fps = fps
        self._n_frames = n_frames
        self._on_frame = on_frame
        self._tol_s = 0.5 * float(plant.model.opt.timestep)
        self.frames_done = 0
        self._capture()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._plant, name)

    def _capture(self) -> None:
        while self.frames_done < self._n_frames:
            t_run = self.frames_done / self._fps
            if self._plant.data.time + self._tol_s < self._t0_s + t_run:
                return
            self._on_frame(self.frames_done, t_run)
            self.frames_done += 1

    def step(self, tau: NDArray[np.float64], n_substeps: int) -> None:
        """The plant's step, then the frames that became due."""
        self._plant.step(tau, n_substeps)
        self._capture()


def _check_size(width: int, height: int) -> None:
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ConfigError(f"{name} must be an integer number of pixels, got {value!r}")
        if value < _MIN_SIZE_PX or value % 2:
            raise ConfigError(
                f"{name} = {value} px: must be an even number >= {_MIN_SIZE_PX} (H.264 with "
                "4:2:0 chroma needs even frame sizes)"
            )


def _video_writer(path: Path, width: int, height: int, fps: float) -> Any:
    """A started imageio-ffmpeg frame sink (H.264, yuv420p, no resizing of even sizes)."""
    import imageio_ffmpeg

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
        import imageio  # noqa: F401
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        raise ConfigError(
            f"writing videos needs imageio and imageio-ffmpeg: {INSTALL_HINT}"
        ) from None


def render_video(
    scenario: Scenario | str | Path,
    controller: str,
    out_path: str | Path,
    seed: int = 0,
    fps: float = 30,
    width: int = 640,
    height: int = 480,
    duration_s: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    model: str = "nominal",
    shadows: bool = False,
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
        progress: called as progress(step, n_steps) every 100 control steps.
        model: the controller's dynamics, "nominal" or "fuzzy" (as in ``simulate``).
        shadows: draw shadows. Off by default: with software OpenGL (Mesa llvmpipe, what a
            machine without a GPU has) they make a 640x480 frame ~5x slower (0.36 s instead
            of 0.07 s on a 2-CPU Xeon); on a GPU they are nearly free.

    Raises:
        ConfigError: bad suffix, size, fps or duration; imageio-ffmpeg missing; no OpenGL.
        SimulationDiverged: the physics blew up (the partial video is removed).
    """
    from dualarm.sim.loop import run_closed_loop
    from dualarm.run import prepare_run
    from dualarm.tasks.scenario import Scenario, load_scenario

    out = Path(out_path)
    if out.suffix.lower() != ".mp4":
        raise ConfigError(f"video path must end in .mp4, got {str(out)!r}")
    _check_size(width, height)
    if isinstance(fps, bool) or not (isinstance(fps, (int, float)) and math.isfinite(fps)):
        raise ConfigError(f"fps must be a finite number > 0, got {fps!r}")
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise ConfigError(f"duration_s must be > 0 (or None: the whole run), got {duration_s!r}")
    _check_video_deps()

    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    timing = scn.timing
    if not 0 < fps <= 1.0 / timing.control_dt_s:
        raise ConfigError(
            f"fps must be in (0, {1.0 / timing.control_dt_s:g}] (the control rate), got {fps!r}"
        )
    run = prepare_run(scn, controller, seed, model=model)
    plant, task = run.plant, run.task
    reference = task.trajectory
    duration = reference.duration if duration_s is None else float(duration_s)
    n_frames = max(1, int(round(duration * fps)))
    settle_s = run.settle_s()
    t0_s = int(round(settle_s / timing.control_dt_s)) * timing.control_dt_s
    q_ref = reference.sample(np.arange(n_frames) / fps).q
    camera = task_camera(task)
    overlay = _Overlay(plant, task, reference)

    out.parent.mkdir(parents=True, exist_ok=True)
    with _renderer(plant.model, width, height) as renderer:
        writer = _video_writer(out, width, height, float(fps))
        ok = False
        try:

            def on_frame(k: int, t_run: float) -> None:
                renderer.update_scene(plant.data, camera)
                _set_shadows(renderer.scene, shadows)
                overlay.draw(renderer.scene, q_ref[k])
                writer.send(np.ascontiguousarray(renderer.render()))

            filmed = _FilmedPlant(plant, t0_s, float(fps), n_frames, on_frame)
            run_closed_loop(
                cast("Plant", filmed),
                run.controller,
                reference,
                run.sensor,
                timing.control_dt_s,
                timing.physics_dt_s,
                duration_s=duration_s,
                safety=run.safety,
                box_target=task.box_target,
                scenario=scn.to_dict(),
                seed=seed,
                progress=progress,
                settle_s=settle_s,
            )
            while filmed.frames_done < n_frames:  # the run can end a step short of a frame
                on_frame(filmed.frames_done, filmed.frames_done / fps)
                filmed.frames_done += 1
            ok = True
        finally:
            writer.close()
            if not ok:
                out.unlink(missing_ok=True)
    return VideoInfo(path=out, n_frames=n_frames, width=width, height=height, fps=float(fps))
