"""The platform fingerprint: what a bit-identical rerun must match, and that a change of kernels shows in it."""

from __future__ import annotations

import importlib.metadata as md

from dlrhit_gym.fingerprint import KERNEL_ENV, differences, fingerprint, same_platform


def test_the_fingerprint_names_versions_cpu_and_numpy_dispatch():
    fp = fingerprint()
    assert fp["versions"] == {n: md.version(n) for n in ("mujoco", "numpy", "numba")}
    assert fp["cpu"]["machine"] and "model" in fp["cpu"]
    from numpy._core import _multiarray_umath as umath

    active = set(fp["numpy_dispatch"].split())
    assert active <= set(umath.__cpu_dispatch__)  # targets numpy was built with ...
    assert all(umath.__cpu_features__[f] for f in active)  # ... that this CPU runs
    assert same_platform(fp, fingerprint())


def test_a_kernel_variable_makes_another_platform(monkeypatch):
    here = fingerprint()
    for name in ("OPENBLAS_CORETYPE", "ATEN_CPU_CAPABILITY", "NPY_DISABLE_CPU_FEATURES"):
        assert name in KERNEL_ENV
        monkeypatch.setenv(name, "Sandybridge")
        there = fingerprint()
        assert not same_platform(here, there) and name in differences(here, there)
        monkeypatch.delenv(name)
    assert same_platform(here, fingerprint())


def test_a_recording_without_a_platform_is_never_the_same():
    assert not same_platform(None, fingerprint())
    assert "names no platform" in differences(None, fingerprint())
