"""Deprecated since 0.2.0: :mod:`dlrhit_gym.envs.episodes` (this name is that module, with a DeprecationWarning)."""

from ._moved import alias
from .envs import episodes

alias(__name__, episodes)
