"""Deprecated since 0.2.0: :mod:`dlrhit_gym.rl.normalization` (this name is that module, with a DeprecationWarning)."""

from ._moved import alias
from .rl import normalization

alias(__name__, normalization)
