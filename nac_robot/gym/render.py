"""Frames of the T-ball world for the Gymnasium environments' ``render_mode="rgb_array"``.

MuJoCo's offscreen renderer needs an OpenGL context; on a headless machine that is EGL or OSMesa,
chosen by the ``MUJOCO_GL`` environment variable before ``mujoco`` is imported. Where no context
can start, :class:`Frames` raises :class:`~nac_robot.errors.RenderError` saying so, never a
crash trace from inside the renderer.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np

from nac_robot.errors import RenderError

CAMERA = "watch"
"""The scene's camera the frames are taken from (the recording's 3D view opens from it too)."""


class Frames:
    """An offscreen renderer of ``model`` at ``width x height`` pixels from :data:`CAMERA`."""

    def __init__(self, model: mujoco.MjModel, width: int = 640, height: int = 480) -> None:
        if int(width) != width or int(height) != height or width < 1 or height < 1:
            raise RenderError(f"frame size must be positive integers, got {width} x {height}")
        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise RenderError(
                f"frame {width} x {height} is larger than the model's offscreen buffer "
                f"{model.vis.global_.offwidth} x {model.vis.global_.offheight}"
            )
        backend = os.environ.get("MUJOCO_GL", "(unset: GLFW, which needs a display)")
        try:
            self._renderer = mujoco.Renderer(model, height=int(height), width=int(width))
        except Exception as exc:  # no GL context: the message says how to get one
            raise RenderError(
                f"MuJoCo's renderer could not start with MUJOCO_GL={backend}: {exc}. On a "
                "machine without a display set MUJOCO_GL=egl (or osmesa) before Python imports "
                "mujoco; render_mode=None needs no renderer"
            ) from exc
        self._camera = (
            CAMERA if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA) >= 0 else -1
        )

    def __call__(self, data: mujoco.MjData) -> np.ndarray:
        """The frame of ``data``'s current state, ``(height, width, 3)`` uint8 RGB."""
        self._renderer.update_scene(data, camera=self._camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        self._renderer.close()
