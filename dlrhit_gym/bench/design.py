"""The gain benchmark's design: the factors of one run (:class:`RunConfig`), what it measures, and the
sweep (:func:`design`): the K × ξ grid, one factor at a time around it, and the stability grid of
:mod:`dlrhit_gym.sim.stability`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

from ..sim import stability

# the full grid is the stability map's (dlrhit_gym.sim.stability): the sweep measures what the library warns about
STIFFNESS_FULL = stability.STIFFNESS  # K_x, N/m
DAMPING_FULL = stability.DAMPING_RATIO  # ξ
INERTIA_SCALES = stability.INERTIA_SCALE  # B_θ / B
CONTROL_RATES = stability.CONTROL_HZ  # Hz
NOISE_LEVELS = (0.0, 1.0, 3.0)  # × the nominal encoder resolution and torque-sensor noise; 0 = perfect
SEEDS_FULL = (0, 1, 2)

STIFFNESS_QUICK = (200.0, 500.0, 1500.0)
DAMPING_QUICK = (0.3, 0.7, 1.5)
INERTIA_QUICK = (1.0, 0.2, 0.1)
RATES_QUICK = (5000.0, 1000.0, 500.0)
LATENCY = 1  # ticks of the latency group: the stability grid again with this latency ...
LATENCY_RATES = (5000.0, 2500.0)  # ... at these rates (full sweep; the quick one: 5 kHz)
SEEDS_QUICK = (0,)


@dataclass(frozen=True)
class RunConfig:
    """One setting of every factor of the benchmark (one run)."""

    stiffness: float  # K_x, N/m, every axis
    damping_ratio: float  # ξ
    inertia_scale: float = 0.2  # B_θ / B of the torque loop (7)–(9)
    friction_compensation: bool = True
    observer: str = "ekf"
    sensor_noise: float = 1.0  # × nominal encoder resolution and torque noise; 0: perfect sensors
    control_hz: float = 5000.0
    latency_ticks: int = 0  # control ticks from sensing to actuation (params.sensors.latency_ticks)
    seed: int = 0


NOMINAL = RunConfig(stiffness=500.0, damping_ratio=0.7)
"""The library's defaults (:class:`~dlrhit_gym.sim.params.ControllerParams`): the centre of the sweep."""

FACTORS = tuple(f.name for f in dataclasses.fields(RunConfig))
METRICS = (
    "settling_time_s",
    "rise_time_s",
    "overshoot",
    "step_error_mm",
    "static_error_mm",
    "peak_force_n",
    "steady_force_n",
    "predicted_force_n",
    "steady_force_error_n",
    "peak_motor_torque_nm",
    "torque_saturated",
    "hold_velocity_rms",
    "hold_tip_p2p_mm",
    "unstable",
    "unstable_reason",
)
COLUMNS = FACTORS + METRICS + ("groups",)


def design(quick: bool = False, seeds: Sequence[int] | None = None) -> tuple[list[RunConfig], dict[RunConfig, str]]:
    """The runs of the sweep (deduplicated, in a fixed order) and the groups each belongs to.

    * ``grid``: K × ξ at nominal settings, every seed;
    * ``oat``: at every K with nominal ξ, one factor varied (B_θ/B, compensation off, FD observer, sensor
      noise, control rate), every seed;
    * ``stability``: K × ξ × B_θ/B × control rate, first seed;
    * ``latency``: K × ξ × B_θ/B at :data:`LATENCY_RATES` with :data:`LATENCY` ticks of sensing-to-actuation
      latency, first seed (what one tick does to the stability map).
    """
    ks = STIFFNESS_QUICK if quick else STIFFNESS_FULL
    xis = DAMPING_QUICK if quick else DAMPING_FULL
    rs = INERTIA_QUICK if quick else INERTIA_SCALES
    hzs = RATES_QUICK if quick else CONTROL_RATES
    seeds = tuple(seeds) if seeds is not None else (SEEDS_QUICK if quick else SEEDS_FULL)
    groups: dict[RunConfig, list[str]] = {}

    def add(cfg: RunConfig, group: str) -> None:
        g = groups.setdefault(cfg, [])
        if group not in g:
            g.append(group)

    base = dataclasses.replace(NOMINAL)
    for seed in seeds:
        for k in ks:
            for xi in xis:
                add(dataclasses.replace(base, stiffness=k, damping_ratio=xi, seed=seed), "grid")
    for seed in seeds:
        for k in ks:
            c = dataclasses.replace(base, stiffness=k, seed=seed)
            variants = [dataclasses.replace(c, inertia_scale=r) for r in rs if r != base.inertia_scale]
            variants += [dataclasses.replace(c, friction_compensation=False), dataclasses.replace(c, observer="fd")]
            variants += [dataclasses.replace(c, sensor_noise=s) for s in NOISE_LEVELS if s != base.sensor_noise]
            variants += [dataclasses.replace(c, control_hz=h) for h in hzs if h != base.control_hz]
            for v in variants:
                add(v, "oat")
    for r in rs:
        for hz in hzs:
            for k in ks:
                for xi in xis:
                    add(
                        dataclasses.replace(
                            base, stiffness=k, damping_ratio=xi, inertia_scale=r, control_hz=hz, seed=seeds[0]
                        ),
                        "stability",
                    )
    for r in rs:
        for hz in LATENCY_RATES[:1] if quick else LATENCY_RATES:
            for k in ks:
                for xi in xis:
                    cfg = dataclasses.replace(
                        base, stiffness=k, damping_ratio=xi, inertia_scale=r, control_hz=hz, latency_ticks=LATENCY
                    )
                    add(dataclasses.replace(cfg, seed=seeds[0]), "latency")
    return list(groups), {c: " ".join(g) for c, g in groups.items()}
