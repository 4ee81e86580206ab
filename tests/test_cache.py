"""Nothing is written into the install: numba's compiled kernels go to a per-user cache directory (or to
``NUMBA_CACHE_DIR`` / ``DLRHIT_GYM_CACHE_DIR`` where set), never to ``__pycache__`` beside the sources.
(CI checks the same on a real ``pip install .``: no file under site-packages/dlrhit_gym outside the wheel's
RECORD after ``reset`` and ``reproduce``.)"""

from __future__ import annotations

import importlib
import os
import pkgutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import dlrhit_gym
from dlrhit_gym.cli import main
from dlrhit_gym.sim import _numba_cache

PACKAGE = Path(dlrhit_gym.__file__).resolve().parent
OPTIONAL = {
    "stable_baselines3",
    "torch",
    "minari",
    "ray",
    "imageio",
    "tensorboard",
    "jax",
    "sbx",
}  # the extras' packages


def _cached_dispatchers():
    """Every ``@njit(cache=True)`` function of the package, imported as a user's run imports them."""
    found = []
    for info in pkgutil.walk_packages(dlrhit_gym.__path__, "dlrhit_gym."):
        try:
            with warnings.catch_warnings():  # the deprecated 0.1.0 paths are the new modules again
                warnings.simplefilter("ignore", DeprecationWarning)
                module = importlib.import_module(info.name)
        except ModuleNotFoundError as e:  # a module of an optional extra (SB3's callbacks, ...): no kernels
            if e.name.split(".")[0] not in OPTIONAL:
                raise
            continue
        for value in vars(module).values():
            cache = getattr(value, "_cache", None)
            if getattr(value, "py_func", None) is not None and hasattr(cache, "_cache_path"):
                found.append((f"{info.name}.{value.__name__}", Path(cache._cache_path)))
    return found


def test_no_compiled_kernel_is_cached_beside_the_sources():
    dispatchers = _cached_dispatchers()
    assert len(dispatchers) >= 20  # the kernel, the controller, observer, friction, kinematics, ...
    outside = [(name, path) for name, path in dispatchers if path.resolve().is_relative_to(PACKAGE)]
    assert not outside, outside
    roots = [r.resolve() for r in _numba_cache.cache_roots()]
    for name, path in dispatchers:
        assert any(path.resolve().is_relative_to(r) for r in roots), (name, path, roots)


def _cache_path_in_subprocess(env: dict) -> Path:
    code = "import dlrhit_gym.sim._kernel as k; print(k.run_ticks._cache._cache_path)"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return Path(out.stdout.strip().splitlines()[-1])


def test_the_cache_directory_follows_the_users_settings(tmp_path):
    base = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "DLRHIT_GYM_CACHE_DIR")}
    xdg = _cache_path_in_subprocess({**base, "XDG_CACHE_HOME": str(tmp_path / "xdg")})
    if sys.platform.startswith("linux"):
        assert xdg.is_relative_to(tmp_path / "xdg" / "dlrhit-gym" / "numba")  # the platform's user cache dir
    own = _cache_path_in_subprocess({**base, "DLRHIT_GYM_CACHE_DIR": str(tmp_path / "own")})
    assert own.is_relative_to(tmp_path / "own" / "numba")
    numba_dir = {**base, "NUMBA_CACHE_DIR": str(tmp_path / "nb"), "DLRHIT_GYM_CACHE_DIR": str(tmp_path / "own")}
    assert _cache_path_in_subprocess(numba_dir).is_relative_to(tmp_path / "nb")  # numba's own setting wins


def test_an_unwritable_cache_dir_falls_back_to_the_temporary_directory(tmp_path, monkeypatch):
    if os.geteuid() == 0:
        blocked = tmp_path / "file"  # root writes anywhere: a path under a regular file is unwritable to all
        blocked.write_text("")
        monkeypatch.setenv("DLRHIT_GYM_CACHE_DIR", str(blocked / "cache"))
    else:
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        monkeypatch.setenv("DLRHIT_GYM_CACHE_DIR", str(ro / "cache"))
    from dlrhit_gym.sim import _kernel

    locator = _numba_cache.PackageCacheLocator.from_function(_kernel.run_ticks.py_func, _kernel.__file__)
    assert locator is not None
    assert Path(locator.get_cache_path()).is_relative_to(_numba_cache.numba_cache_dirs()[1])


def test_cache_command_shows_and_clears_the_cache(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("DLRHIT_GYM_CACHE_DIR", str(tmp_path))
    assert main(["cache"]) == 0
    assert "no compiled kernels cached yet" in capsys.readouterr().out
    sub = _numba_cache.caching._CacheLocator.get_suitable_cache_subpath(str(PACKAGE / "_kernel.py"))
    folder = tmp_path / "numba" / sub
    folder.mkdir(parents=True)
    (folder / "_kernel.run_ticks-1.py311.nbi").write_bytes(b"")
    assert main(["cache"]) == 0
    assert str(folder) in capsys.readouterr().out
    assert main(["cache", "--clear"]) == 0
    assert "removed 1 cached kernel files" in capsys.readouterr().out and not folder.exists()


@pytest.mark.skipif(not hasattr(os, "geteuid"), reason="POSIX")
def test_the_package_imports_from_a_read_only_install(tmp_path):
    """A copy of the package that nobody may write into (as a system site-packages) imports, makes and steps
    an env; its __pycache__ gains no numba file."""
    import shutil

    site = tmp_path / "site"
    shutil.copytree(PACKAGE, site / "dlrhit_gym", ignore=shutil.ignore_patterns("__pycache__"))
    for p in [site, *site.rglob("*")]:
        p.chmod(0o555 if p.is_dir() else 0o444)
    code = (
        "import gymnasium as gym, dlrhit_gym; e = gym.make('DLRHit/FingerReach-v0'); e.reset(seed=0);"
        "e.step(e.action_space.sample()); print(dlrhit_gym.__file__)"
    )
    env = {**os.environ, "PYTHONPATH": str(site), "DLRHIT_GYM_CACHE_DIR": str(tmp_path / "cache")}
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.pop("NUMBA_CACHE_DIR", None)
    try:
        run = {"env": env, "cwd": tmp_path, "capture_output": True, "text": True, "timeout": 300}
        out = subprocess.run([sys.executable, "-c", code], **run)  # cwd: not the checkout, which -c puts first
        assert out.returncode == 0, out.stderr[-2000:]
        assert out.stdout.strip().startswith(str(site))
        assert not [p for p in site.rglob("*") if p.suffix in (".nbi", ".nbc")]
        assert list((tmp_path / "cache").rglob("*.nbi"))
    finally:
        for p in [site, *site.rglob("*")]:
            p.chmod(0o755 if p.is_dir() else 0o644)
