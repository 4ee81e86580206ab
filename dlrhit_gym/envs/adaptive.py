"""Adaptive scripted control of the adaptation levels (``level=3``): the scripted controller that feels the
contact property it is not told, then takes the settings a table gives for it.

:class:`AdaptivePressPolicy` (FingerPress): after the sensed normal force first crosses ``contact_force`` it
goes on approaching for ``probe_steps`` more steps and estimates the wall's stiffness as the rise of the sensed
force over the further penetration of the encoder-based fingertip (k̂ = ΔF̂_n / Δ((x_touch − x̂) · n), the
finger's own compliance and the contact's in series: what the press will feel), then configures itself from
``table`` at k̂ and presses on as :class:`~dlrhit_gym.envs.scripted.FingerPressPolicy` from where it is.  The
same table indexed by the TRUE k (``info["task_params"]``) is the oracle of ``benchmarks/adaptation.py``.
"""

from __future__ import annotations

import numpy as np

from .scripted import FingerPressPolicy


def settings_for(table, value: float) -> dict:
    """The settings of the last row ``(low, settings)`` of ``table`` (ascending ``low``) with ``low <= value``
    (the first row below all of them)."""
    chosen = table[0][1]
    for low, settings in table:
        if value >= low:
            chosen = settings
    return dict(chosen)


class AdaptivePressPolicy(FingerPressPolicy):
    """FingerPress: estimate the wall's stiffness over the first contact, then press with the settings
    ``table`` gives for it (see the module docstring)."""

    probe_steps = 1  # approach steps after the touch over which the stiffness is estimated

    def __init__(self, env, table=(), probe: dict | None = None):
        self.table = tuple(table)
        self.probe = dict(probe or {})  # the settings of the approach (before the wall is felt)
        super().__init__(env)

    def reset(self):
        super().reset()
        self.configure(self.probe)
        self.touch = None
        self.estimate: float | None = None  # k̂ [N/m], once felt

    def __call__(self, obs):
        if self.estimate is not None or not self.table:
            return super().__call__(obs)
        n = self.get(obs, "surface_normal")
        fn = float(self.get(obs, "normal_force_estimate")[0])
        tip = self.finger(obs, "tip_position")[0]
        xd = self.finger(obs, "command")[0]
        if self.touch is None and fn >= self.contact_force:
            self.touch = (fn, tip.copy(), 0)
        if self.touch is None or self.touch[2] < self.probe_steps:
            if self.touch is not None:
                self.touch = (self.touch[0], self.touch[1], self.touch[2] + 1)
            return self.action(obs, (xd - self.approach_step * n)[None])
        f0, x0, _ = self.touch
        pressed = max(float((x0 - tip) @ n), 1e-5)  # m further into the wall since the touch
        self.estimate = float(np.clip((fn - f0) / pressed, 50.0, 1e6))
        self.configure(settings_for(self.table, self.estimate))
        fs = float(self.get(obs, "target_force")[0])
        k = float(np.asarray(self.stiffness, float))  # the stiffness it requests from now on
        self.contact = tip.copy()
        self.depth = self.touch_depth * max(fs - fn, 0.0) / k  # x_d beyond where the tip is now
        return self.action(obs, (self.contact - self.depth * n)[None])
