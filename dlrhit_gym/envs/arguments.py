"""Checks of the envs' keyword arguments (a ValueError naming the argument and what it accepts) and the
Arguments table of each task's docstring."""

from __future__ import annotations

import dataclasses
import math

import numpy as np


def _fmt_default(value) -> str:
    if isinstance(value, tuple):
        return "(" + ", ".join(f"{float(x):.6g}" for x in value) + ")"
    return f"{float(value):.6g}"


def task_value(name: str, value, default):
    """``value`` of a task argument, checked against the kind of its ``default`` (a number or a range)."""
    try:
        v = tuple(float(x) for x in value) if isinstance(default, tuple) else float(value)
    except (TypeError, ValueError):
        kind = f"{len(default)} numbers" if isinstance(default, tuple) else "a number"
        raise ValueError(f"{name} must be {kind} (default {default!r}), got {value!r}") from None
    if isinstance(v, tuple):
        if len(v) != len(default) or not all(map(math.isfinite, v)) or list(v) != sorted(v):
            raise ValueError(
                f"{name} must be {len(default)} finite numbers, low to high (default {default!r}), got {value!r}"
            )
        return v
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number (default {default!r}), got {value!r}")
    return v


def check_choice(name: str, value, choices) -> None:
    """ValueError listing the valid choices when ``value`` is not one of them."""
    if isinstance(value, str) and value in choices:
        return
    raise ValueError(f"{name} must be one of {tuple(choices)}, got {value!r}")


def positive(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return v


def value_range(name: str, value) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (low, high), got {value!r}") from None
    if not (0 < lo < hi < math.inf):
        raise ValueError(f"{name} must satisfy 0 < low < high < inf, got {value!r}")
    return lo, hi


def arguments_table(cls) -> str:
    """The reStructuredText Arguments table of a task class: its ``parameters`` with their defaults."""
    rows = [(f"``{k}``", _fmt_default(getattr(cls, k)), v) for k, v in cls.parameters.items()]
    w = [max(len(r[i]) for r in [*rows, ("argument", "default", "")]) for i in range(2)]
    rule = f"    {'=' * w[0]}  {'=' * w[1]}  {'=' * 60}"
    lines = ["", "    Arguments (``gym.make`` keyword arguments; the common ones: :class:`DLRHitEnv`)", "", rule]
    lines.append(f"    {'argument':<{w[0]}}  {'default':<{w[1]}}  meaning")
    lines.append(rule)
    lines += [f"    {a:<{w[0]}}  {d:<{w[1]}}  {m}" for a, d, m in rows]
    lines.append(rule)
    return "\n".join(lines)


def check_level(cls, level) -> int:
    """``level`` of task class ``cls``: an integer from 0 to ``cls.max_level`` (ValueError otherwise)."""
    integer = isinstance(level, (int, np.integer)) and not isinstance(level, (bool, np.bool_))
    if not integer or not 0 <= level <= cls.max_level:
        raise ValueError(
            f"level must be an integer from 0 to {cls.__name__}.max_level = {cls.max_level}, got {level!r}"
        )
    return int(level)


def levels_table(cls) -> str:
    """The reStructuredText Levels table of a task class: what each level above 0 sets."""
    rows = [
        (str(k), ", ".join(f"``{n}`` = {_fmt_default(v)}" for n, v in overrides.items()) or "the task as above")
        for k, overrides in enumerate(cls.levels)
    ]
    w = max(len("level"), *(len(r[0]) for r in rows))
    rule = f"    {'=' * w}  {'=' * 90}"
    lines = ["", "    Levels (``gym.make(id, level=L)``; keyword arguments given beside it win)", "", rule]
    lines += [f"    {'level':<{w}}  task constants", rule]
    lines += [f"    {k:<{w}}  {text}" for k, text in rows]
    lines.append(rule)
    return "\n".join(lines)


def with_sensor_noise(params, sensor_noise):
    """``params`` (a :class:`~dlrhit_gym.HandParams`) with the envs' ``sensor_noise`` argument applied: True (the
    nominal sensors), False (perfect: no quantization, no noise) or a factor >= 0 on the torque-sensor noise."""
    if isinstance(sensor_noise, (bool, np.bool_)):
        perfect, noise_scale = not bool(sensor_noise), 1.0
    else:
        noise_scale = float(sensor_noise)
        if not math.isfinite(noise_scale) or noise_scale < 0:
            raise ValueError(f"sensor_noise must be True, False or a factor >= 0, got {sensor_noise!r}")
        perfect = noise_scale == 0.0
    sensors = dataclasses.replace(
        params.sensors,
        perfect=perfect or params.sensors.perfect,
        torque_noise=params.sensors.torque_noise * noise_scale,
    )
    return dataclasses.replace(params, sensors=sensors)
