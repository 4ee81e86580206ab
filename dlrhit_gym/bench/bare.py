"""Bare physics over a recorded trajectory: the referee of the throughput benchmarks.

A run of the Hand recorded by :meth:`~dlrhit_gym.Hand.recording` (its start state and per-tick motor
torques) is replayed with nothing but MuJoCo: from a copy of the start state, each tick writes the recorded
torques into ``ctrl`` and calls the C ``mj_step`` from compiled code, so the replay goes through the same
states, contacts and solver iterations as the run, without the controller and without Python's per-call cost.
Scheduled inputs (an env's pushes, a moved support) are set before a run and so are part of its start state.

The Hand's runs pause MuJoCo's profiler clock (:class:`~dlrhit_gym.sim._kernel.ProfilerClock`), and so does the
referee: the ratio compares the same MuJoCo work.  Beside it :func:`paired_cost` times the replay with the clock
as the Python bindings install it, which is what a user's own ``mujoco.mj_step`` pays.
"""

from __future__ import annotations

import statistics
import time
from contextlib import nullcontext
from typing import NamedTuple

import mujoco
import numpy as np
from numba import njit

from ..sim._kernel import PROFILER_CLOCK, mj_step
from ..sim.hand import RunRecord


@njit(cache=True, nogil=True)
def _replay(model_address, data_address, n_sub, ctrl, actuator, torques):
    for t in range(torques.shape[0]):
        for i in range(actuator.shape[0]):
            ctrl[actuator[i]] = torques[t, i]
        for _ in range(n_sub):
            mj_step(model_address, data_address)


class BareReplay:
    """Times the bare replay of recorded runs of one Hand's model."""

    def __init__(self, model: mujoco.MjModel, actuator: np.ndarray, n_sub: int):
        self.model = model
        self.data = mujoco.MjData(model)
        self.actuator = np.ascontiguousarray(np.asarray(actuator).ravel(), dtype=np.int64)
        self.n_sub = int(n_sub)
        empty = np.zeros((0, self.actuator.size))  # load the compiled replay before anything is timed
        _replay(model._address, self.data._address, self.n_sub, self.data.ctrl, self.actuator, empty)

    def torques(self, record: RunRecord) -> np.ndarray:
        """The run's motor torques per tick, (T, number of actuators), in the order of ``actuator``."""
        tau = record.trace.motor_torque
        return np.ascontiguousarray(tau.reshape(tau.shape[0], -1))

    def seconds(self, record: RunRecord, torques: np.ndarray | None = None, profiler_clock: bool = False) -> float:
        """Wall seconds of the bare replay of ``record`` (``torques``: :meth:`torques` precomputed).  MuJoCo's
        profiler clock is paused as in the Hand's runs (the same MuJoCo work on both sides), or with
        ``profiler_clock`` left as the bindings installed it (what a user's own ``mujoco.mj_step`` pays)."""
        tau = self.torques(record) if torques is None else torques
        mujoco.mj_copyData(self.data, self.model, record.start)
        with nullcontext() if profiler_clock else PROFILER_CLOCK:
            t0 = time.perf_counter()
            _replay(self.model._address, self.data._address, self.n_sub, self.data.ctrl, self.actuator, tau)
            return time.perf_counter() - t0

    def final_qpos(self) -> np.ndarray:
        """The replay's last state (a check that it followed the run)."""
        return self.data.qpos.copy()


class PairedCost(NamedTuple):
    """Seconds per unit (tick, env step) of the full runs and of their bare replay, each the best of the
    repeats, and the median ratio over the repeats; the same for the bare replay with MuJoCo's profiler clock
    as the bindings install it (``*_clock``: what bare ``mujoco.mj_step`` costs a user)."""

    full: float
    bare: float
    ratio: float
    bare_clock: float
    ratio_clock: float


def paired_cost(hand, records, advance, restart, repeats: int, units: int) -> PairedCost:
    """The recorded runs of ``hand`` (a :class:`~dlrhit_gym.Hand`) made again (``restart()`` resets to the
    recorded start, ``advance(k)`` makes run ``k``), each followed by its bare replay, without and with the
    profiler clock (the order of the two flips from run to run).  Raises if the replay did not land on the
    run's final state (the comparison would be unfair)."""
    bare = BareReplay(hand.model, hand.index.actuator, hand.n_sub)
    torques = [bare.torques(r) for r in records]
    full, replay, clocked = [], [], []
    for _ in range(repeats):
        restart()
        f, bare_seconds = 0.0, {False: 0.0, True: 0.0}  # by profiler_clock
        for k, (record, tau) in enumerate(zip(records, torques, strict=True)):
            t0 = time.perf_counter()
            advance(k)
            f += time.perf_counter() - t0
            for clock in (False, True) if k % 2 == 0 else (True, False):
                bare_seconds[clock] += bare.seconds(record, tau, profiler_clock=clock)
        full.append(f)
        replay.append(bare_seconds[False])
        clocked.append(bare_seconds[True])
    if not np.array_equal(hand.data.qpos, bare.final_qpos()):
        raise RuntimeError("the bare replay left the recorded trajectory: the comparison would be unfair")
    return PairedCost(
        min(full) / units,
        min(replay) / units,
        statistics.median(x / y for x, y in zip(full, replay, strict=True)),
        min(clocked) / units,
        statistics.median(x / y for x, y in zip(full, clocked, strict=True)),
    )
