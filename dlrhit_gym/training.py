"""Deprecated since 0.2.0: :mod:`dlrhit_gym.rl.training` (this name is that module, with a DeprecationWarning)."""

from ._moved import alias
from .rl import training

alias(__name__, training)
