"""Deprecated since 0.2.0: :mod:`dlrhit_gym.rl.evaluation` (this name is that module, with a DeprecationWarning)."""

from ._moved import alias
from .rl import evaluation

alias(__name__, evaluation)
