"""Deprecated since 0.2.0: :mod:`dlrhit_gym.sim.hand` (this name is that module, with a DeprecationWarning)."""

from ._moved import alias
from .sim import hand

alias(__name__, hand)
