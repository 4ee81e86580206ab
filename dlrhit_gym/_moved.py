"""The module paths of 0.1.0 that moved into the wings in 0.2.0 (``dlrhit_gym.hand`` → ``dlrhit_gym.sim.hand``,
...): each old path is a small module that calls :func:`alias`, so that it still imports, with a
:class:`DeprecationWarning`, as the very module of the new path (its private names, ``mock.patch`` targets and
the classes that pickles of 0.1.0 name included).  The package itself imports only the new paths."""

from __future__ import annotations

import sys
import warnings
from types import ModuleType


def alias(old: str, module: ModuleType) -> None:
    """Make ``old`` (the importing shim's ``__name__``) the module ``module``, warning its importer."""
    warnings.warn(
        f"{old} moved to {module.__name__} in dlrhit-gym 0.2.0; the old path will be removed",
        DeprecationWarning,
        stacklevel=3,  # the shim's importer (importlib's own frames are skipped)
    )
    sys.modules[old] = module
