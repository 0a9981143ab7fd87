"""Off-screen rendering of a MuJoCo plant: ``mujoco.Renderer``, or EGL on a headless Linux.

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when ``mujoco`` is first imported: set
``MUJOCO_GL=egl`` (GPU or Mesa EGL) or ``MUJOCO_GL=osmesa`` (software) before that on a
headless machine. If ``MUJOCO_GL`` is not set and a Linux machine has no display, frames are
rendered through an EGL context created here (the same calls as ``mujoco.Renderer``), since
MuJoCo's default, GLFW, needs a display.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError
from dualarm.sim.plant import Plant

__all__ = ["check_size", "render_frame", "renderer", "set_shadows"]

MIN_SIZE_PX = 16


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
            from mujoco.egl import GLContext  # noqa: PLC0415 - only without a display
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
def renderer(model: mujoco.MjModel, width: int, height: int) -> Iterator[Any]:
    """An off-screen renderer of ``model``: ``mujoco.Renderer``, or EGL on a headless Linux."""
    check_size(width, height)
    _fit_offscreen_buffer(model, width, height)
    if os.environ.get("MUJOCO_GL") is None and _headless_linux():
        out: Any = _EGLRenderer(model, height, width)
    else:
        try:
            out = mujoco.Renderer(model, height, width)
        except Exception as exc:  # MuJoCo raises FatalError, ImportError or RuntimeError here
            raise ConfigError(
                f"off-screen rendering failed (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}): "
                f"{exc}. On a headless machine set MUJOCO_GL=egl (or osmesa) before mujoco is "
                "first imported, e.g. MUJOCO_GL=egl dualarm render ..."
            ) from exc
    try:
        yield out
    finally:
        out.close()


def check_size(width: int, height: int) -> None:
    """Raise ConfigError unless width and height [px] are even integers >= 16 (H.264 4:2:0)."""
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ConfigError(f"{name} must be an integer number of pixels, got {value!r}")
        if value < MIN_SIZE_PX or value % 2:
            raise ConfigError(
                f"{name} = {value} px: must be an even number >= {MIN_SIZE_PX} (H.264 with "
                "4:2:0 chroma needs even frame sizes)"
            )


def set_shadows(scene: mujoco.MjvScene, shadows: bool) -> None:
    """Turn the scene's shadows on or off."""
    scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(bool(shadows))


def render_frame(
    plant: Plant,
    camera: mujoco.MjvCamera,
    width: int = 640,
    height: int = 480,
    shadows: bool = False,
) -> NDArray[np.uint8]:
    """One RGB image of the plant's current state, shape (height, width, 3).

    Opens and closes a renderer on each call (use :func:`dualarm.report.video.render_video`
    for a sequence). Grows ``plant.model``'s off-screen framebuffer if the frame is larger (a
    visual setting only).
    ``shadows``: as in :func:`dualarm.report.video.render_video`.

    Raises:
        ConfigError: bad size, or no OpenGL context (the message says which MUJOCO_GL to set).
    """
    with renderer(plant.model, width, height) as frames:
        frames.update_scene(plant.data, camera)
        set_shadows(frames.scene, shadows)
        return np.asarray(frames.render(), dtype=np.uint8).copy()
