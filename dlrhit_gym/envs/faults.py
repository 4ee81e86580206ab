"""Sensor faults in the envs: ``gym.make(id, sensor_faults="stuck")`` (or a list of kinds) injects, per episode,
one fault of a kind drawn from the list into one sensor drawn from the task's motors, at a time drawn inside the
episode, and runs the hand's fault monitor (:mod:`dlrhit_gym.sim.faults`).  A flagged reading ends the episode:
``truncated=True`` and ``info["fault"]``.  The draws come from a generator seeded by the episode's own hand seed
(itself drawn from the env's seeded generator): the same seed draws the same fault, and an episode with faults
is the episode without them, bit for bit, up to the fault's tick.

``env.reset(options={"sensor_fault": spec})`` sets the episode's fault instead: a
:class:`~dlrhit_gym.sim.faults.SensorFault` or a dict of its fields (its ``time`` counted from the episode's
start; the fields left None are drawn), or None for an episode without a fault (the monitor still runs).
"""

from __future__ import annotations

import numpy as np

from ..sim.faults import KINDS, FaultReport, SensorFault, sensor_names

FAULT_MODEL: dict[str, tuple[float, float]] = {
    "time": (0.1, 0.9),  # the fault's time, uniform, as a share of the episode
    "spike": (0.5, 30.0),  # N·m, |magnitude| of a spike, log-uniform (from under the torque limits to twice
    # the sensor range: the range check sees some, the residual some, others stay unseen)
    "spike_ticks": (1, 5),  # its duration in control ticks, uniform integer
    "offset": (0.01, 1.0),  # N·m, |magnitude| of an offset step, log-uniform (straddles the residual's band)
    "encoder": (1.0, 1e4),  # counts of params.sensors.encoder_resolution, |jump|, log-uniform
}
"""The faults ``sensor_faults`` draws [E] (no fault statistics of the hand are published): ranges that straddle
the monitor's thresholds, so that the benchmark shows both sides.  Signs are drawn ±1 with equal odds."""
SEED_SALT = 43
"""Mixed into the episode's hand seed for the fault draw (the issue that asked for faults)."""


def check_sensor_faults(value) -> tuple[str, ...] | None:
    """The kinds of ``sensor_faults``: None (off), one kind or a non-empty list of kinds (ValueError otherwise)."""
    if value is None:
        return None
    kinds = (value,) if isinstance(value, str) else value
    try:
        kinds = tuple(kinds)
    except TypeError:
        kinds = ()
    if not kinds or not all(isinstance(k, str) and k in KINDS for k in kinds):
        raise ValueError(f"sensor_faults must be None, one of {KINDS} or a list of them, got {value!r}")
    return kinds


class FaultSchedule:
    """The fault of each episode of one env (``kinds``: :func:`check_sensor_faults`)."""

    def __init__(self, kinds: tuple[str, ...]):
        self.kinds = kinds
        self.fault: SensorFault | None = None  # this episode's, times since reset of the hand
        self.start = 0.0  # the hand's time at the episode's start

    def reset(self, hand, hand_seed: int, options: dict | None, seconds: float) -> None:
        """Draw (or take from ``options["sensor_fault"]``) this episode's fault and schedule it on ``hand``."""
        spec, timed = (options or {}).get("sensor_fault", "draw"), True
        if isinstance(spec, dict):
            if "kind" not in spec:
                raise ValueError(f"options['sensor_fault'] needs a 'kind' (one of {KINDS}), got {spec!r}")
            spec, timed = SensorFault(**{"time": 0.0, **spec}), "time" in spec
        if spec is not None and not isinstance(spec, (SensorFault, str)) or isinstance(spec, str) and spec != "draw":
            raise ValueError(
                f"options['sensor_fault'] must be a SensorFault, a dict of its fields or None, got {spec!r}"
            )
        self.start = hand.time
        self.fault = None
        if spec is not None:
            rng = np.random.default_rng([hand_seed, SEED_SALT])
            self.fault = self.draw(rng, hand, seconds, None if spec == "draw" else spec, timed)
        hand.inject_sensor_fault(self.fault)

    def draw(self, rng: np.random.Generator, hand, seconds: float, spec: SensorFault | None, timed: bool = True):
        """A :class:`SensorFault` of :data:`FAULT_MODEL` (every number drawn, in one order); the fields ``spec``
        gives win (its time where ``timed``)."""
        names = sensor_names(hand.fingers)
        kind = self.kinds[int(rng.integers(len(self.kinds)))]
        sensor = names[int(rng.integers(len(names)))]
        time = round(rng.uniform(*FAULT_MODEL["time"]) * seconds * hand.control_hz) / hand.control_hz  # on a tick
        share, sign = rng.uniform(), 1.0 if rng.uniform() < 0.5 else -1.0
        ticks = int(rng.integers(FAULT_MODEL["spike_ticks"][0], FAULT_MODEL["spike_ticks"][1] + 1))
        if spec is not None:
            kind, sensor = spec.kind, spec.sensor if spec.sensor is not None else sensor
            time = spec.time if timed else time
        magnitude = None
        if kind in ("spike", "offset", "encoder"):
            lo, hi = FAULT_MODEL[kind]
            magnitude = sign * lo * (hi / lo) ** share
            if kind == "encoder":
                magnitude *= hand.params.sensors.encoder_resolution
            if spec is not None and spec.magnitude is not None:
                magnitude = spec.magnitude
        duration = ticks / hand.control_hz if kind == "spike" else None
        if spec is not None and spec.duration is not None:
            duration = spec.duration
        if sensor not in names:
            raise ValueError(f"fault sensor must be one of {names}, got {sensor!r}")
        return SensorFault(kind, self.start + time, sensor, magnitude, duration)

    def info(self) -> dict:
        """``info["injected_fault"]``: this episode's fault (time from the episode's start) or None."""
        if self.fault is None:
            return {"injected_fault": None}
        return {"injected_fault": {**self.fault.as_dict(), "time": self.fault.time - self.start}}

    def detected(self, report: FaultReport) -> dict:
        """``info["fault"]`` of a flagged reading: the fault's sensor and kind (the injected one; None and
        ``false_alarm`` where none had begun), the check, the flagged sensor, times from the episode's start."""
        f = self.fault
        began = f is not None and report.time >= f.time - 1e-12
        return {
            "sensor": f.sensor if began else report.sensor,
            "kind": f.kind if began else None,
            "check": report.check,
            "flagged_sensor": report.sensor,
            "time": report.time - self.start,
            "fault_time": (f.time - self.start) if f is not None else None,
            "delay": (report.time - f.time) if began else None,
            "false_alarm": not began,
            "value": report.value,
            "threshold": report.threshold,
        }
