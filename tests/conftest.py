"""Shared fixtures: small, physically meaningful set-ups of the simulated hand."""

from __future__ import annotations

import importlib.util
import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

HAS_RL = all(importlib.util.find_spec(m) is not None for m in ("stable_baselines3", "torch"))


def pytest_collection_modifyitems(config, items):
    """Tests marked ``rl`` need the rl extra: without it (``pip install -e '.[test]'``) they skip."""
    if HAS_RL:
        return
    skip = pytest.mark.skip(reason="needs the rl extra: pip install -e '.[test,rl]'")
    for item in items:
        if "rl" in item.keywords:
            item.add_marker(skip)
