"""dlrhit-gym: the elastic-joint DLR/HIT Hand II in MuJoCo with the paper's Cartesian impedance controller."""

import os
import sys

if sys.platform.startswith("linux") and not os.environ.get("DISPLAY") and "MUJOCO_GL" not in os.environ:
    os.environ["MUJOCO_GL"] = "egl"  # headless: offscreen rendering without a display (before mujoco loads)

from . import (
    _numba_cache,  # noqa: F401  (first: compiled kernels cache in a user dir, not in the install)
    envs,  # noqa: F401  (registers the Gymnasium tasks)
)
from .friction import FrictionParams
from .hand import Hand
from .params import FINGERS, HandParams

__all__ = ["FINGERS", "FrictionParams", "Hand", "HandParams"]
__version__ = "0.1.0"
