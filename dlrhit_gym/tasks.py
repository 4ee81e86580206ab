"""Deprecated since 0.2.0: :mod:`dlrhit_gym.rl.tasks` (this name is that module, with a DeprecationWarning)."""

from ._moved import alias
from .rl import tasks

alias(__name__, tasks)
