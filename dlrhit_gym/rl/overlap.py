"""Acting and learning overlapped (``dlrhit-gym train --overlap``): while XLA runs SBX's update t, the env steps
with the policy of update t − 1, one step behind in lockstep, so that a seed still gives one trajectory bit for
bit.

SB3's off-policy loop alternates ``collect_rollouts`` (the env steps, the transition enters the buffer) and
``train`` (a batch is sampled, the networks are updated).  Here ``train`` samples its batch on the main thread,
as SB3 does, and dispatches the jitted update without waiting for it (JAX's asynchronous dispatch: XLA runs it
on its own thread, without the GIL) on CPU device 0; the env's compiled kernel then steps (releasing the GIL
too) with actions of a copy of the actor on CPU device 1 (:func:`~dlrhit_gym.rl.backends.configure_xla` asks
for two): XLA runs a device's computations in order, so acting on the learner's device would wait for the
update.  The next ``train`` first waits for the update, installs its result and copies the new actor to device 1.
No Python thread is added.  Every batch is drawn at the same point of the same sequence as in a serial run, and
each update sees the same inputs, so a run is deterministic; it differs from a serial run of the same seed only
in acting one update behind.  The last update of a run completes before ``learn`` returns (the final evaluation
and checkpoint see it); evaluations and checkpoints during the run see the networks the env acts with.
"""

from __future__ import annotations

import jax

# The states each SBX algorithm's jitted ``_train`` takes last (before its PRNG key) and returns first, in order,
# and how many loss values follow them.
STATES = {
    "SAC": (("policy", "qf_state"), ("policy", "actor_state"), (None, "ent_coef_state")),
    "CrossQ": (("policy", "qf_state"), ("policy", "actor_state"), (None, "ent_coef_state")),
    "TQC": (
        ("policy", "qf1_state"),
        ("policy", "qf2_state"),
        ("policy", "actor_state"),
        (None, "ent_coef_state"),
    ),
}
LOSSES = {"SAC": 4, "CrossQ": 4, "TQC": 5}


class Deferred:
    """A loss value of an update still running: ``item()`` is NaN (the real value is logged when it ends)."""

    def item(self) -> float:
        return float("nan")


class OverlapMixin:
    """Overlapped ``train`` for an SBX off-policy class (see the module); mixed in by :func:`overlapped`."""

    _base_name: str

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_pending", "_acting"]

    def train(self, gradient_steps: int, batch_size: int) -> None:
        self.finish_update()
        super().train(gradient_steps, batch_size)  # dispatches the update: see _train
        if self.num_timesteps >= getattr(self, "_total_timesteps", float("inf")):
            self.finish_update()  # the run's last update: done before the final evaluation and save
        else:
            self.policy.actor_state = self._acting  # the env acts with update t - 1 meanwhile

    def _train(self, *args):
        """In place of SBX's jitted update: dispatch it, without waiting, and return the inputs' states and
        key (what the env acts with until :meth:`finish_update`) with :class:`Deferred` losses."""
        self._pending = super()._train(*args)
        n = len(STATES[self._base_name]) + 1  # the states and the key
        return (*args[-n:], tuple(Deferred() for _ in range(LOSSES[self._base_name])))

    def finish_update(self) -> None:
        """Wait for the update in flight (if any), install its networks and key, log its losses, and copy the
        actor (and the policy's noise key) to the acting device."""
        pending = getattr(self, "_pending", None)
        if pending is not None:
            self._pending = None
            *states, key, losses = jax.block_until_ready(pending)
            for (owner, name), value in zip(STATES[self._base_name], states, strict=True):
                setattr(self.policy if owner == "policy" else self, name, value)
            self.key = key
            names = ("actor_loss", "critic_loss") if self._base_name != "TQC" else ("critic_loss", None, "actor_loss")
            for name, value in zip(names, losses, strict=False):
                if name is not None:
                    self.logger.record(f"train/{name}", float(value))
        devices = jax.devices("cpu")
        device = devices[1] if len(devices) > 1 else devices[0]  # one device: correct, but acting waits
        self._acting = jax.block_until_ready(jax.device_put(self.policy.actor_state, device))
        self.policy.key = jax.block_until_ready(jax.device_put(self.policy.key, device))

    def learn(self, *args, **kwargs):
        try:
            return super().learn(*args, **kwargs)
        finally:
            self.finish_update()
            self.policy.actor_state = jax.device_put(self.policy.actor_state, jax.devices("cpu")[0])


def overlapped(cls):
    """``cls`` (SBX's SAC, TQC or CrossQ) with acting and learning overlapped."""
    if cls.__name__ not in STATES:
        raise ValueError(f"--overlap runs SBX's {tuple(STATES)}, not {cls.__name__}")
    return type(f"Overlapped{cls.__name__}", (OverlapMixin, cls), {"_base_name": cls.__name__})
