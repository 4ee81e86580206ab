"""The observation layout of the envs, built once from named parts: the per-finger components (what the hand
senses, then its own command), the task's named components, then the privileged ones; each component's slice
of the flat observation and its bounds."""

from __future__ import annotations

import numpy as np

from .controls import POSITION_BOUND

FORCE_BOUND = 100.0  # N: ten times the hand's fingertip force
FINGER_OBS_BOUNDS: dict[str, tuple[float, float]] = {
    "motor_position": (-10.0, 10.0),  # rad (motor coordinates span about ±2.6 rad)
    "motor_velocity": (-1e3, 1e3),  # rad/s: the Hand declares the simulation unstable beyond 1000 rad/s
    "joint_torque": (-50.0, 50.0),  # N·m (motor torque limits 0.6–1.2 N·m)
    "tip_position": (-POSITION_BOUND, POSITION_BOUND),
    "tip_force": (-FORCE_BOUND, FORCE_BOUND),
}
TRUE_FINGER_BOUNDS = {"tip_position": POSITION_BOUND, "tip_force": FORCE_BOUND}  # privileged, ± these


def observation_layout(
    fingers: tuple[str, ...], command_bounds, task: dict[str, tuple], privileged: dict[str, tuple] | None
) -> tuple[dict[str, slice], np.ndarray, np.ndarray]:
    """``{name: slice}`` of every component and the low and high bounds of the flat observation: per finger
    :data:`FINGER_OBS_BOUNDS` and its ``command`` (``command_bounds``: (low, high) per component), then the
    task's components (name → (value, low, high)), then with ``privileged`` (not None) the true fingertip
    position and force per finger and the task's privileged components."""
    cmd_lo, cmd_hi = zip(*command_bounds, strict=True)
    finger_parts = [*FINGER_OBS_BOUNDS.items(), ("command", (cmd_lo, cmd_hi))]
    parts = [
        (f"{f}/{c}", lo, hi, 3 if c != "command" else len(cmd_lo)) for f in fingers for c, (lo, hi) in finger_parts
    ]
    parts += [(k, lo, hi, int(np.size(v))) for k, (v, lo, hi) in task.items()]
    if privileged is not None:
        parts += [(f"{f}/true_{c}", -b, b, 3) for f in fingers for c, b in TRUE_FINGER_BOUNDS.items()]
        parts += [(k, lo, hi, int(np.size(v))) for k, (v, lo, hi) in privileged.items()]
    layout: dict[str, slice] = {}
    lows, highs, pos = [], [], 0
    for name, lo, hi, size in parts:
        layout[name] = slice(pos, pos + size)
        lows.append(np.broadcast_to(np.asarray(lo, float), (size,)))
        highs.append(np.broadcast_to(np.asarray(hi, float), (size,)))
        pos += size
    return layout, np.concatenate(lows), np.concatenate(highs)
