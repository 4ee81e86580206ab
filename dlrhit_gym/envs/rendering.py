"""Rendering of an env's scene: offscreen frames (``render_mode="rgb_array"``, headless with
``MUJOCO_GL=egl``) or MuJoCo's passive viewer (``"human"``; without a display it warns once and renders
nothing, as Gymnasium's headless checks expect), with the task's goal markers."""

from __future__ import annotations

import importlib
import os
import sys
import warnings

import gymnasium as gym
import mujoco
import numpy as np


class SceneRenderer:
    """Frames of ``model``/``data`` for one render mode; ``camera``: None (the task's ``framing``, a dict of
    free-camera settings lookat, distance, azimuth, elevation), a camera name of the model, or a dict that
    updates the framing."""

    def __init__(self, model, data, mode: str | None, width: int, height: int, camera, framing: dict):
        self.model, self.data, self.mode = model, data, mode
        self.width, self.height = int(width), int(height)
        self._camera_arg, self._framing = camera, dict(framing)
        self._renderer = None
        self._viewer = None
        self._no_viewer = False  # "human" without a display: warned once, renders nothing

    def camera(self):
        """The camera id (a named camera) or the free :class:`mujoco.MjvCamera` to render with."""
        cam = self._camera_arg
        if isinstance(cam, str):
            cid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, cam)
            if cid < 0:
                names = [self.model.camera(i).name for i in range(self.model.ncam)]
                raise ValueError(f"camera must be one of {names} or a dict of free-camera settings, got {cam!r}")
            return cid
        cfg = dict(self._framing)
        if isinstance(cam, dict):
            cfg.update(cam)
        elif cam is not None:
            raise ValueError(f"camera must be None, a camera name or a dict, got {cam!r}")
        c = mujoco.MjvCamera()
        c.type = mujoco.mjtCamera.mjCAMERA_FREE
        c.lookat[:] = cfg["lookat"]
        c.distance, c.azimuth, c.elevation = cfg["distance"], cfg["azimuth"], cfg["elevation"]
        return c

    def render(self, markers) -> np.ndarray | None:
        """An RGB frame (``"rgb_array"``) or None after updating the viewer (``"human"``); ``markers``:
        (position [m], rgba) pairs drawn as small spheres."""
        if self.mode == "rgb_array":
            if self._renderer is None:
                vis = self.model.vis.global_
                vis.offwidth, vis.offheight = max(vis.offwidth, self.width), max(vis.offheight, self.height)
                self._renderer = mujoco.Renderer(self.model, self.height, self.width)
                self._render_camera = self.camera()
            self._renderer.update_scene(self.data, camera=self._render_camera)
            _add_markers(self._renderer.scene, markers)
            return self._renderer.render()
        if self._viewer is None:
            if self._no_viewer:
                return None
            try:
                _check_display()
                viewer = importlib.import_module("mujoco.viewer")
                self._viewer = viewer.launch_passive(self.model, self.data)
            except Exception as e:  # no display, no GLFW, macOS without mjpython, ...
                self._no_viewer = True
                gym.logger.warn(
                    f"render_mode='human' needs an interactive display for mujoco.viewer ({type(e).__name__}: {e}); "
                    "rendering nothing. Use render_mode='rgb_array' (offscreen, e.g. MUJOCO_GL=egl) instead"
                )
                return None
            cam = self.camera()
            if isinstance(cam, mujoco.MjvCamera):
                with self._viewer.lock():
                    v = self._viewer.cam
                    v.lookat[:], v.distance, v.azimuth, v.elevation = (
                        cam.lookat,
                        cam.distance,
                        cam.azimuth,
                        cam.elevation,
                    )
        with self._viewer.lock():
            self._viewer.user_scn.ngeom = 0
            _add_markers(self._viewer.user_scn, markers)
        self._viewer.sync()
        return None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None


def _add_markers(scene: mujoco.MjvScene, markers, radius: float = 0.004) -> None:
    """Small spheres (visual only) at ``markers``' positions."""
    for pos, rgba in markers:
        if scene.ngeom >= scene.maxgeom:
            return
        mujoco.mjv_initGeom(
            scene.geoms[scene.ngeom],
            mujoco.mjtGeom.mjGEOM_SPHERE,
            np.full(3, radius),
            np.asarray(pos, float),
            np.eye(3).ravel(),
            np.asarray(rgba, np.float32),
        )
        scene.ngeom += 1


def _check_display() -> None:
    """Raise RuntimeError unless an interactive window can open (mujoco.viewer would kill the process)."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RuntimeError("no DISPLAY or WAYLAND_DISPLAY is set")
    import glfw

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if not glfw.init():
            raise RuntimeError("GLFW could not be initialised")
