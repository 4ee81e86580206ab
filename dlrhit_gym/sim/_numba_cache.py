"""Where numba caches the package's compiled kernels: a per-user cache directory, never the install directory.

numba's own default (``cache=True``) writes ``.nbi``/``.nbc`` files into ``__pycache__`` beside the sources
whenever that is writable, which for a plain ``pip install .`` is ``site-packages/dlrhit_gym``.  Those files
are not in the wheel's RECORD, so ``pip uninstall`` and ``pip install -e .`` leave them behind, and the
left-over folder then shadows an editable install as a namespace package.  Importing this module (the first
thing ``dlrhit_gym/sim/__init__.py`` does, before any ``@njit(cache=True)`` function is defined) puts a locator
in front of numba's in-tree one, for this package's files only:

1. ``NUMBA_CACHE_DIR``, where it is set: numba's own locator, which comes first anyway;
2. ``DLRHIT_GYM_CACHE_DIR``, where it is set, else the platform's user cache directory
   (``$XDG_CACHE_HOME`` or ``~/.cache`` on Linux, ``~/Library/Caches`` on macOS, ``%LOCALAPPDATA%`` on
   Windows), under ``dlrhit-gym/numba``;
3. a per-user folder in the temporary directory, where neither of those is writable.

Each install gets its own subfolder (numba names it by the hashed source folder), and numba invalidates an
entry when the source or the numba version changes.  ``dlrhit-gym cache`` prints the folder,
``dlrhit-gym cache --clear`` removes it.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

from numba.core import caching

CACHE_DIR_VARIABLE = "DLRHIT_GYM_CACHE_DIR"
PACKAGE_DIR = Path(__file__).resolve().parent.parent  # dlrhit_gym/: every wing's sources


def user_cache_dir() -> Path:
    """The package's cache root: ``$DLRHIT_GYM_CACHE_DIR``, else the platform's user cache dir + ``dlrhit-gym``."""
    if os.environ.get(CACHE_DIR_VARIABLE):
        return Path(os.environ[CACHE_DIR_VARIABLE]).expanduser()
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "dlrhit-gym"


def numba_cache_dirs() -> list[Path]:
    """Where the compiled kernels may go, in order of preference (the first writable one is used)."""
    user = getattr(os, "getuid", lambda: "user")()
    return [user_cache_dir() / "numba", Path(tempfile.gettempdir()) / f"dlrhit-gym-{user}" / "numba"]


def _in_package(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().is_relative_to(PACKAGE_DIR)
    except OSError:
        return False


class PackageCacheLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
    """numba cache locator of this package's sources: :func:`numba_cache_dirs`, never beside the sources."""

    def __init__(self, py_func, py_file: str, root: Path):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(root / self.get_suitable_cache_subpath(py_file))

    def get_cache_path(self) -> str:
        return self._cache_path

    @classmethod
    def from_function(cls, py_func, py_file: str):
        if not _in_package(py_file) or not os.path.exists(py_file):
            return None
        for root in numba_cache_dirs():
            locator = cls(py_func, py_file, root)
            try:
                locator.ensure_cache_path()
            except OSError:
                continue
            return locator
        return None


def cache_roots() -> list[Path]:
    """Where numba may have put this package's kernels: ``NUMBA_CACHE_DIR`` if set, and :func:`numba_cache_dirs`."""
    from numba.core import config

    return ([Path(config.CACHE_DIR)] if config.CACHE_DIR else []) + numba_cache_dirs()


def install_cache_dirs() -> list[Path]:
    """The folders that hold this install's compiled kernels (one per source folder, per root; none empty)."""
    subpaths = sorted({caching._CacheLocator.get_suitable_cache_subpath(str(p)) for p in PACKAGE_DIR.rglob("*.py")})
    dirs = [root / sub for root in cache_roots() for sub in subpaths]
    return [d for d in dirs if d.is_dir() and any(d.iterdir())]


def cache_locations() -> list[str]:
    """Lines saying where this install's kernels are cached (for ``dlrhit-gym cache``)."""
    dirs = install_cache_dirs()
    if not dirs:
        return [f"no compiled kernels cached yet; they will go to {cache_roots()[0]}"]
    return [f"{d}  ({sum(1 for _ in d.iterdir())} files)" for d in dirs]


def clear_cache() -> int:
    """Remove this install's compiled kernels; returns how many files were removed."""
    removed = 0
    for d in install_cache_dirs():
        removed += sum(1 for f in d.iterdir() if f.is_file())
        shutil.rmtree(d)
    return removed


def _install() -> None:
    """Put :class:`PackageCacheLocator` right after numba's ``NUMBA_CACHE_DIR`` locator (idempotent)."""
    classes = caching.CacheImpl._locator_classes
    if not any(c.__name__ == PackageCacheLocator.__name__ for c in classes):
        classes.insert(1, PackageCacheLocator)


_install()
