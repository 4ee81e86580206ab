"""Shared fixtures: small, physically meaningful set-ups of the simulated hand."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
