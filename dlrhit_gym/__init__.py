"""dlrhit-gym: the elastic-joint DLR/HIT Hand II in MuJoCo with the paper's Cartesian impedance controller."""

import os
import sys
from importlib.metadata import PackageNotFoundError, version

if sys.platform.startswith("linux") and not os.environ.get("DISPLAY") and "MUJOCO_GL" not in os.environ:
    os.environ["MUJOCO_GL"] = "egl"  # headless: offscreen rendering without a display (before mujoco loads)

from . import envs  # noqa: F401  (registers the Gymnasium tasks)
from .sim.friction import FrictionParams
from .sim.hand import Hand
from .sim.params import FINGERS, HandParams

__all__ = ["FINGERS", "FrictionParams", "Hand", "HandParams"]

try:
    __version__ = version("dlrhit-gym")  # one source: pyproject.toml's version, as installed
except PackageNotFoundError:  # the sources on sys.path without an install
    __version__ = "0+unknown"
