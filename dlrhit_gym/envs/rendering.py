"""Rendering of an env's scene: offscreen frames (``render_mode="rgb_array"``, headless with
``MUJOCO_GL=egl``) or MuJoCo's passive viewer (``"human"``; without a display it warns once and renders
nothing, as Gymnasium's headless checks expect), with the task's goal markers and, with ``show_command``,
the impedance command and the contact forces (:func:`command_overlay`):

=======================  =========================================================================
x_d                      translucent orange sphere at the virtual equilibrium the policy sets, joined
                         to the fingertip by a thin line (the virtual spring)
stiffness K_x            translucent blue ellipsoid around x_d, semi-axes K_x / ``STIFFNESS_SCALE``
                         (500 N/m → 1 cm), along the world axes of the diagonal K_x
true contact force       wide translucent green arrow from the fingertip's centre, ``FORCE_SCALE`` long
                         per newton (1.5 cm/N)
sensed contact force     thin red arrow beside it: the estimate from the joint torque sensors
=======================  =========================================================================
"""

from __future__ import annotations

import importlib
import os
import sys
import warnings
from dataclasses import dataclass

import gymnasium as gym
import mujoco
import numpy as np

STIFFNESS_SCALE = 5e4  # N/m per metre of the stiffness ellipsoid's semi-axis
FORCE_SCALE = 0.015  # m of arrow per newton
MIN_ARROW = 0.05  # N: shorter force arrows are not drawn
X_D_RGBA, SPRING_RGBA, STIFFNESS_RGBA = (1.0, 0.55, 0.1, 0.55), (1.0, 0.55, 0.1, 0.9), (0.2, 0.45, 1.0, 0.22)
TRUE_FORCE_RGBA, SENSED_FORCE_RGBA = (0.1, 0.85, 0.2, 0.6), (0.9, 0.15, 0.1, 1.0)


@dataclass(frozen=True)
class Shape:
    """A visual-only geom of a frame: a sphere or ellipsoid (``kind``) at ``pos`` with semi-axes ``size``, or a
    line or arrow from ``pos`` to ``to`` of width ``size``."""

    kind: int  # mujoco.mjtGeom
    pos: np.ndarray
    rgba: tuple[float, float, float, float]
    size: float | np.ndarray = 0.004
    to: np.ndarray | None = None


def command_overlay(tips, x_d, stiffness, true_force, sensed_force) -> list[Shape]:
    """The shapes that show each finger's command and contact force (the module's table); every argument (n,3)
    in the world frame, ``x_d`` and ``stiffness`` None where the control has no impedance command."""
    g = mujoco.mjtGeom
    shapes = []
    for f, tip in enumerate(np.asarray(tips, float)):
        if x_d is not None:
            shapes.append(Shape(g.mjGEOM_SPHERE, x_d[f], X_D_RGBA, 0.0035))
            shapes.append(Shape(g.mjGEOM_LINE, tip, SPRING_RGBA, 2.0, x_d[f]))
            shapes.append(Shape(g.mjGEOM_ELLIPSOID, x_d[f], STIFFNESS_RGBA, np.asarray(stiffness[f]) / STIFFNESS_SCALE))
        arrows = ((true_force[f], TRUE_FORCE_RGBA, 0.004), (sensed_force[f], SENSED_FORCE_RGBA, 0.0015))
        for force, rgba, width in arrows:
            if np.linalg.norm(force) > MIN_ARROW:
                shapes.append(Shape(g.mjGEOM_ARROW, tip, rgba, width, tip + FORCE_SCALE * np.asarray(force)))
    return shapes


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

    def render(self, markers, shapes: list[Shape] = ()) -> np.ndarray | None:
        """An RGB frame (``"rgb_array"``) or None after updating the viewer (``"human"``); ``markers``:
        (position [m], rgba) pairs drawn as small spheres; ``shapes`` drawn as they say."""
        if self.mode == "rgb_array":
            if self._renderer is None:
                vis = self.model.vis.global_
                vis.offwidth, vis.offheight = max(vis.offwidth, self.width), max(vis.offheight, self.height)
                self._renderer = mujoco.Renderer(self.model, self.height, self.width)
                self._render_camera = self.camera()
            self._renderer.update_scene(self.data, camera=self._render_camera)
            _add_markers(self._renderer.scene, markers, shapes)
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
            _add_markers(self._viewer.user_scn, markers, shapes)
        self._viewer.sync()
        return None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None


def _add_markers(scene: mujoco.MjvScene, markers, shapes=(), radius: float = 0.004) -> None:
    """Small spheres (visual only) at ``markers``' positions, then ``shapes``."""
    for shape in [Shape(mujoco.mjtGeom.mjGEOM_SPHERE, pos, rgba, radius) for pos, rgba in markers] + list(shapes):
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        size = np.broadcast_to(np.asarray(shape.size, float), (3,))
        mujoco.mjv_initGeom(
            geom, shape.kind, size, np.asarray(shape.pos, float), np.eye(3).ravel(), np.asarray(shape.rgba, np.float32)
        )
        if shape.to is not None:
            width = float(np.ravel(shape.size)[0])
            mujoco.mjv_connector(geom, shape.kind, width, np.asarray(shape.pos, float), np.asarray(shape.to, float))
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
