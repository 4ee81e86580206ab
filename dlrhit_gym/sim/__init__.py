"""The simulated hand and its 5 kHz controller: the paper's side, with no Gymnasium and no learning.

- :mod:`.hand` (:class:`~dlrhit_gym.sim.hand.Hand`, with :mod:`.hand_commands` and :mod:`.hand_readings`):
  the public API of the simulated hand;
- :mod:`._kernel` (the compiled tick loop), :mod:`.kernel_args` (its arguments), :mod:`.observer` (EKF),
  :mod:`.impedance` (law (22)), :mod:`.friction`, :mod:`.sensors`, :mod:`.force_estimate`, :mod:`.linalg3`;
- :mod:`.params` (every physical number), :mod:`.mjcf` and :mod:`.model` (the MuJoCo model),
  :mod:`.kinematics`, :mod:`.workspace`, :mod:`.contacts`, :mod:`.stability`, :mod:`.records`;
- :mod:`._numba_cache`: where the compiled kernels are cached.

Nothing here imports from the other wings (``envs``, ``paper``, ``rl``, ``bench``): ``tests/test_layout.py``.
"""

from . import _numba_cache  # noqa: F401  (first: compiled kernels cache in a user dir, not in the install)
