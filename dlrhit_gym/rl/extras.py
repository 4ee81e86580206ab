"""The optional dependencies: a clear error naming the extra to install where one is missing, and torch's
thread count.  A leaf: it imports nothing of the package."""

from __future__ import annotations

import importlib
from types import ModuleType


class MissingDependency(ModuleNotFoundError):
    """An optional dependency of dlrhit-gym is not installed; the message names the extra to install."""


def require(module: str, extra: str, purpose: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingDependency` naming ``pip install 'dlrhit-gym[extra]'``."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        missing = e.name or module
        raise MissingDependency(
            f"{purpose} needs {missing}, part of the optional extra '{extra}' of dlrhit-gym: "
            f"pip install 'dlrhit-gym[{extra}]'",
            name=missing,
        ) from None


def require_sb3(purpose: str) -> None:
    """Stable-Baselines3 and torch (the ``rl`` extra), or :class:`MissingDependency`."""
    require("torch", "rl", purpose)
    require("stable_baselines3", "rl", purpose)


def set_threads(threads: int | None) -> None:
    """``torch.set_num_threads(threads)`` (``None``: leave torch's default, one thread per core).

    The networks here are small (2 × 128 or 2 × 256 units): torch's intra-op threads gain nothing and, on
    a loaded machine, compete with the environments — SAC on FingerReach with both of two cores busy
    elsewhere ran 101 steps/s with one thread and 33 with torch's default (two)."""
    if threads is None:
        return
    if int(threads) < 1:
        raise ValueError(f"threads must be >= 1, got {threads}")
    import torch

    torch.set_num_threads(int(threads))
