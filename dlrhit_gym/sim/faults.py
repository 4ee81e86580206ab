"""Sensor faults and the monitor that detects them, inside the 5 kHz loop.

**Injection.**  One fault at a time, on one motor's sensor, from a tick on (:class:`SensorFault`):

=========  ====================================================================================================
kind       what the controller then reads
=========  ====================================================================================================
stuck      the joint-torque sensor holds its last healthy reading
dropout    the joint-torque sensor reads 0
spike      the joint-torque sensor reads ``magnitude`` [N·m] more for ``duration`` [s] (at least one tick)
offset     the joint-torque sensor reads ``magnitude`` [N·m] more from then on (an offset step)
encoder    the motor encoder reads ``magnitude`` [rad] more from then on (counts slipped: a jump)
=========  ====================================================================================================

**The monitor** (``Hand(fault_monitor=True)``) checks every reading of every motor at the tick it arrives,
before the controller uses it; a flagged reading never reaches the motors.  Its four checks, each threshold
derived from ``params`` in :func:`monitor_limits` (no threshold is fitted to a run):

* ``range``: ``|τ_s| > τ_range``, beyond what the plant can make.  A motor that sweeps its whole travel Θ
  (the joint ranges through L, plus the spring's deflection 2 τ_lim / K) at its torque limit from rest gains
  at most ``½ B ω² = τ_lim Θ``: ``ω_max = √(2 τ_lim Θ / B)`` [E] (no resonant pumping beyond one sweep; the
  hand's motor speed is not published).  Stopped by a spring against a locked link it loads it to
  ``ω_max √(B K_max)``: ``τ_range = τ_lim + ω_max √(B K_max)``, K_max the stiffness envelope's top.
* ``encoder_step``: a rate limit on the encoder, ``|θ_k − 2 θ_{k−1} + θ_{k−2}| > a_max dt² + 2 r``: the motor
  accelerates at most ``a_max = (τ_lim + τ_range + c_max) / B`` (motor, spring and friction torques at their
  bounds), and each reading is within half a count ``r`` of the truth (four readings' errors: 2 r).
* ``flatline``: the torque reading repeats exactly for ``N`` ticks.  A noisy sensor (σ > 0) digitised with a
  step ``q = 2 τ_range / 2^adc_bits`` repeats a reading with probability ``P ≈ q / (2 √π σ_min)`` (two
  independent readings whose difference, of deviation √2 σ, falls within one step); ``N = ⌈ln p / ln P⌉`` for
  the false-alarm probability ``p``.  Off without noise (``sensor_noise=False``): there a repeat is no sign.
* ``residual``: the torque sensor against the encoder through the motor's model ``B θ̈ = τ_m − τ − f(θ̇)``.
  There are no link encoders, so the spring deflection θ − L q is not measured; the torque it makes is, twice:
  by the sensor and by the motor's acceleration under the known command τ_m.  A disturbance observer
  (state θ̂, θ̂̇, d̂; triple pole at ``residual_bandwidth``; input τ_m − τ_s − f̂(θ̂̇); corrected by the encoder)
  estimates ``d = (τ_s − τ) + (f̂ − f)``: the sensor's error plus the friction model's.  A healthy plant has
  ``|τ_s − τ| ≤ e |τ| + o`` (gain error e, offset o) and ``|f̂ − f| ≤ c_plant + c_model + Δb |θ̇|``; the
  observer's impulse response h from d to d̂ sums to H₁ = Σ|h| (1: it is non-negative) and, against a peak that
  decays by λ per tick (at a tenth of the poles' rate), to H_λ = Σ |h_s| λ^(−s) (about 0.9⁻³); so
  ``|d̂| ≤ H₁ (o + c_plant + c_model) + H_λ (e′ peak|τ_s| + Δb peak|θ̂̇|) + z σ_d``, with ``e′ = e / (1 − e)``
  (the bound in the reading), σ_d the deviation that torque noise and quantization leave in d̂ (from the same
  filter), z the normal quantile of ``p``.

What stays undetected by design: a torque error within the residual's band that keeps the sensor moving (a
small offset, a stuck or dropped reading near the true torque when the sensor has no noise), a spike below
the range that is too short for the residual, an encoder jump under ``a_max dt² + 2 r``.

**The force bound** (:func:`force_deviation_bound`).  A fault acts on the plant only through the motor
torques, which stay within ±τ_lim whatever the readings: between the fault and its detection each motor's
torque differs from the healthy run's by at most U = 2 τ_lim + 2 c_max (friction included).  With the link
held (the contact) the motor and its spring are an oscillator of ω = √(K_max / B), and a bounded input U moves
its spring torque by at most ``U ∫₀^{ωΔ} |sin s| ds`` (``U (1 − cos ωΔ)`` within half a period) after Δ
seconds.  The links pass a joint-torque change δτ to the fingertip as ``δF = J_q⁻ᵀ Lᵀ δτ`` (quasi-static)
and a contact answers a torque step by at most twice its static force (an undamped second-order step):
``|δF| ≤ 2 ‖J_q⁻ᵀ Lᵀ‖₂ ‖δτ‖₂`` at the finger's posture.  A fault flagged at its own tick (Δ = 0) leaves
the force exactly as the healthy run's.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from .friction import friction_torque
from .params import COUPLING, DISTAL_MAP

KINDS = ("stuck", "dropout", "spike", "offset", "encoder")
"""The fault kinds (:class:`SensorFault`)."""
CHECKS = ("range", "encoder_step", "flatline", "residual")
"""The monitor's checks, in the order it runs them."""
NO_FAULT, STUCK, DROPOUT, SPIKE, OFFSET, ENCODER = range(6)
RANGE, ENCODER_STEP, FLATLINE, RESIDUAL = range(4)
L_RANGE, L_ENCODER, L_R0, L_GAIN, L_VISCOUS, L_DECAY, L_SPEED_MARGIN = range(7)  # entries of Faults.limits


class SensorFaultDetected(RuntimeError):
    """The fault monitor flagged a reading; the run stopped at that tick (reset the hand).  ``report``: the
    :class:`FaultReport`."""

    def __init__(self, report: FaultReport):
        super().__init__(f"sensor fault: {report.check} on {report.sensor} at t = {report.time:.4f} s")
        self.report = report


@dataclass(frozen=True)
class FaultReport:
    """What the monitor flagged: the check, the motor's sensor (``<finger>_<motor>``), when [s since reset],
    the value it saw and the threshold it crossed (N·m; rad for ``encoder_step``; ticks for ``flatline``)."""

    check: str
    sensor: str
    time: float
    value: float
    threshold: float


@dataclass(frozen=True)
class SensorFault:
    """One fault: ``kind`` (:data:`KINDS`) on the sensor of motor ``sensor`` (``"<finger>_<motor>"``, e.g.
    ``"index_a"``; None: drawn by the env) from ``time`` [s since reset] on; ``magnitude`` [N·m; rad for
    "encoder"] of "spike", "offset" and "encoder" (None: drawn by the env); ``duration`` [s] of a spike (None:
    drawn by the env; at least one tick)."""

    kind: str
    time: float
    sensor: str | None = None
    magnitude: float | None = None
    duration: float | None = None

    def __post_init__(self):
        if not isinstance(self.kind, str) or self.kind not in KINDS:
            raise ValueError(f"fault kind must be one of {KINDS}, got {self.kind!r}")
        for name in ("time", "magnitude", "duration"):
            v = getattr(self, name)
            if v is None and name != "time":
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(v):
                raise ValueError(f"fault {name} must be a finite number, got {v!r}")
            if name != "magnitude" and v < 0:
                raise ValueError(f"fault {name} must be >= 0 [s], got {v!r}")

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("kind", "sensor", "time", "magnitude", "duration")}


def sensor_names(fingers) -> tuple[str, ...]:
    """The motors' sensor names in motor order: ``<finger>_<motor>``."""
    from .mjcf import MOTORS

    return tuple(f"{f}_{m}" for f in fingers for m in MOTORS)


class Faults(NamedTuple):
    """The kernel's fault injection and monitor (one per hand reset; arrays updated in place)."""

    monitor: bool  # run the checks
    flat_ticks: int  # N of the flatline check (0: off)
    fault: np.ndarray  # (4,) int64: kind code (NO_FAULT…ENCODER), motor, first tick, end tick (spike)
    value: np.ndarray  # (2,) magnitude, the held reading of "stuck"
    tick: np.ndarray  # (1,) int64, ticks since reset
    limits: np.ndarray  # (7,) thresholds and constants (L_*)
    gains: np.ndarray  # (3n,3) the residual observer's correction gains
    model: np.ndarray  # (3n,3) B, b, c of the motors as the monitor models them (the controller's model)
    prev: np.ndarray  # (3n,6) last τ_s, last θ, last Δθ, flat run, decaying peak |τ_s|, decaying peak |θ̂̇|
    obs: np.ndarray  # (3n,3) θ̂, θ̂̇, d̂
    report: np.ndarray  # (5,) check + 1 (0: none), motor, tick, value, threshold


@njit(cache=True, inline="always")
def _flag(fl, check, i, k, value, threshold) -> bool:
    r = fl.report
    r[0], r[1], r[2], r[3], r[4] = check + 1, i, k, value, threshold
    return True


@njit(cache=True, inline="always")  # inlined into the 5 kHz loop
def fault_tick(fl, tau_s, theta, tau_m, dt, band) -> bool:
    """At the sensor stage of a tick: inject the fault into this tick's readings ``tau_s``, ``theta`` (3n,)
    and run the monitor's checks on them; ``tau_m`` (3n,) the motor torques that acted over the last tick.
    True when a check flags a reading (:attr:`Faults.report` says which)."""
    k = fl.tick[0]
    fl.tick[0] = k + 1
    kind, j, prev, lim = fl.fault[0], fl.fault[1], fl.prev, fl.limits
    if kind != NO_FAULT and k >= fl.fault[2]:
        if kind == STUCK:
            if k == fl.fault[2]:
                fl.value[1] = prev[j, 0]  # the last healthy reading
            tau_s[j] = fl.value[1]
        elif kind == DROPOUT:
            tau_s[j] = 0.0
        elif kind == SPIKE:
            if k < fl.fault[3]:
                tau_s[j] += fl.value[0]
        elif kind == OFFSET:
            tau_s[j] += fl.value[0]
        else:
            theta[j] += fl.value[0]
    flagged = False
    for i in range(tau_s.shape[0]):
        tau, th = tau_s[i], theta[i]
        step = th - prev[i, 1]
        if fl.monitor and not flagged:
            B, v, d = fl.model[i, 0], fl.obs[i, 1], fl.obs[i, 2]
            a = (tau_m[i] - prev[i, 0] - friction_torque(v, fl.model[i, 1], fl.model[i, 2], band) + d) / B
            v_p = v + dt * a  # semi-implicit Euler, as MuJoCo steps the motor
            e = th - (fl.obs[i, 0] + dt * v_p)
            fl.obs[i, 0] += dt * v_p + fl.gains[i, 0] * e
            fl.obs[i, 1] = v_p + fl.gains[i, 1] * e
            fl.obs[i, 2] = d + fl.gains[i, 2] * e
            prev[i, 4] = max(abs(tau), lim[L_DECAY] * prev[i, 4])
            prev[i, 5] = max(abs(fl.obs[i, 1]) + lim[L_SPEED_MARGIN], lim[L_DECAY] * prev[i, 5])
            prev[i, 3] = prev[i, 3] + 1.0 if tau == prev[i, 0] else 0.0
            band_d = lim[L_R0] + lim[L_GAIN] * prev[i, 4] + lim[L_VISCOUS] * prev[i, 5]
            if abs(tau) > lim[L_RANGE]:
                flagged = _flag(fl, RANGE, i, k, tau, lim[L_RANGE])
            elif abs(step - prev[i, 2]) > lim[L_ENCODER]:
                flagged = _flag(fl, ENCODER_STEP, i, k, step - prev[i, 2], lim[L_ENCODER])
            elif fl.flat_ticks > 0 and prev[i, 3] >= fl.flat_ticks:
                flagged = _flag(fl, FLATLINE, i, k, prev[i, 3], fl.flat_ticks)
            elif abs(fl.obs[i, 2]) > band_d:
                flagged = _flag(fl, RESIDUAL, i, k, fl.obs[i, 2], band_d)
        prev[i, 0], prev[i, 1], prev[i, 2] = tau, th, step
    return flagged


# ---------------------------------------------------------------------------------------------- thresholds
def _normal_quantile(p: float) -> float:
    """z with P(|N(0,1)| > z) = p (bisection on erfc)."""
    lo, hi = 0.0, 40.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if math.erfc(mid / math.sqrt(2.0)) > p else (lo, mid)
    return hi


def observer_gains(inertia: float, bandwidth: float, dt: float) -> np.ndarray:
    """Correction gains (3,) of the residual observer of :func:`fault_tick` (a current estimator of θ, θ̇, d
    corrected by the encoder), every pole at ``exp(−bandwidth dt)`` (Ackermann's formula)."""
    A = np.array([[1.0, dt, dt * dt / inertia], [0.0, 1.0, dt / inertia], [0.0, 0.0, 1.0]])
    C = np.array([1.0, 0.0, 0.0])
    p = math.exp(-bandwidth * dt)
    I3 = np.eye(3)
    phi = (A - p * I3) @ (A - p * I3) @ (A - p * I3)
    O = np.array([C, C @ A, C @ A @ A])
    Lp = phi @ np.linalg.solve(O, np.array([0.0, 0.0, 1.0]))
    return np.linalg.solve(A, Lp)  # the predictor's gain L_p = A L_c


@functools.lru_cache(maxsize=16)
def _responses(inertia: float, bandwidth: float, dt: float, ticks: int) -> dict[str, np.ndarray]:
    return residual_responses(inertia, observer_gains(inertia, bandwidth, dt), dt, ticks)


def residual_responses(inertia: float, gains: np.ndarray, dt: float, ticks: int) -> dict[str, np.ndarray]:
    """Impulse responses (ticks,) of the residual d̂ of :func:`fault_tick`'s observer (frictionless, linear):
    to a true disturbance torque d acting over one tick ("d"), to a torque-sensor error over one tick ("tau":
    the observer's input), and to an encoder error at one reading ("theta")."""
    out = {}
    for source in ("d", "tau", "theta"):
        th = v = 0.0  # the plant
        x = np.zeros(3)  # θ̂, θ̂̇, d̂
        h = np.empty(ticks)
        for k in range(ticks):
            dist = 1.0 if (source == "d" and k == 0) else 0.0
            v += dt * dist / inertia
            th += dt * v
            u = -1.0 if (source == "tau" and k == 0) else 0.0  # the sensor read 1 N·m too much
            a = (u + x[2]) / inertia
            v_p = x[1] + dt * a
            e = th + (1.0 if (source == "theta" and k == 0) else 0.0) - (x[0] + dt * v_p)
            x = np.array([x[0] + dt * v_p + gains[0] * e, v_p + gains[1] * e, x[2] + gains[2] * e])
            h[k] = x[2]
        out[source] = h
    return out


def monitor_limits(hand) -> dict[str, float | np.ndarray]:
    """Every threshold of the monitor for ``hand`` (its params, its controller's motor model, its rate), with
    the intermediate numbers of their derivation (see the module docstring): ω_max, τ_range, a_max, the
    encoder step, the flatline length, the residual's terms and the observer's gains."""
    p, fm, dt = hand.params, hand.params.fault_monitor, hand.dt
    d, s, g = p.drive, hand._sensor_model, p.geometry
    n = hand.n
    tau_lim = np.asarray(d.torque_limit, float)
    B = np.asarray(d.inertia, float)
    K_max = np.asarray(d.stiffness, float) * (1.0 + fm.stiffness_uncertainty)
    K_min = np.asarray(d.stiffness, float) * (1.0 - fm.stiffness_uncertainty)
    c_plant = np.asarray(d.coulomb, float) * (1.0 + fm.friction_uncertainty)
    spans = np.array([r[1] - r[0] for r in (g.abduction_range, g.flexion_range, g.middle_range)])
    travel = np.abs(COUPLING) @ spans + 2.0 * tau_lim / K_min
    omega_max = float(np.max(np.sqrt(2.0 * tau_lim * travel / B)))
    tau_range = float(np.max(tau_lim + omega_max * np.sqrt(B * K_max)))
    a_max = float(np.max((tau_lim + tau_range + c_plant) / B))
    res = 0.0 if s.perfect else s.encoder_resolution
    encoder_step = a_max * dt * dt + 2.0 * res
    sigma_min = 0.0 if s.perfect else s.torque_noise * fm.noise_factor[0]
    sigma_max = 0.0 if s.perfect else s.torque_noise * fm.noise_factor[1]
    flat_ticks, repeat = 0, 1.0
    if sigma_min > 0:
        repeat = (2.0 * tau_range / 2**fm.adc_bits) / (2.0 * math.sqrt(math.pi) * sigma_min)
        flat_ticks = math.ceil(math.log(fm.false_alarm) / math.log(repeat)) if repeat < 1.0 else 0
    z = _normal_quantile(fm.false_alarm)
    model = np.column_stack([hand._b_motor, hand._fric_fixed])
    gains = np.array([observer_gains(b, fm.residual_bandwidth, dt) for b in hand._b_motor])
    ticks = int(math.ceil(60.0 / (fm.residual_bandwidth * dt)))  # 60 time constants: the tails are < 1e-20
    decay = math.exp(-0.1 * fm.residual_bandwidth * dt)  # the peaks' decay λ per tick: a tenth of the poles' rate
    worst = int(np.argmin(hand._b_motor))
    h = _responses(float(hand._b_motor[worst]), fm.residual_bandwidth, dt, ticks)
    H1 = float(np.sum(np.abs(h["d"])))
    Hl = float(np.sum(np.abs(h["d"]) * decay ** -np.arange(ticks)))
    sigma_d = math.sqrt(sigma_max**2 * np.sum(h["tau"] ** 2) + res**2 / 12.0 * np.sum(h["theta"] ** 2))
    e = abs(s.torque_gain_error) + fm.torque_gain_error
    offset = abs(s.torque_offset) + fm.torque_offset
    c_model = float(np.max(hand._fric_fixed[:, 1]))
    b_nom = np.tile(np.asarray(d.viscous, float), n)
    delta_b = float(np.max(np.abs(b_nom - hand._fric_fixed[:, 0]) + fm.friction_uncertainty * b_nom))
    r0 = H1 * (offset + float(np.max(c_plant)) + c_model) + z * sigma_d
    limits = np.array([tau_range, encoder_step, r0, Hl * e / (1.0 - e), Hl * delta_b, decay, res / dt])
    return {
        "omega_max": omega_max,
        "tau_range": tau_range,
        "a_max": a_max,
        "encoder_step": encoder_step,
        "repeat_probability": repeat,
        "flat_ticks": flat_ticks,
        "z": z,
        "H1": H1,
        "H_decay": Hl,
        "sigma_residual": sigma_d,
        "residual_floor": r0,
        "residual_gain": float(limits[L_GAIN]),
        "residual_viscous": float(limits[L_VISCOUS]),
        "limits": limits,
        "gains": gains,
        "model": np.ascontiguousarray(model),
    }


# ---------------------------------------------------------------------------------------------- the hand's side
def kernel_faults(hand, monitor: bool, fault: SensorFault | None = None) -> Faults:
    """The :class:`Faults` of a fresh reset of ``hand``: the monitor's state at the reset readings, ``fault``
    (None: none) scheduled."""
    nm = 3 * hand.n
    limits, gains, model, flat = np.zeros(7), np.zeros((nm, 3)), np.ones((nm, 3)), 0
    if monitor:
        lim = _cached_limits(hand)
        limits, gains, model, flat = lim["limits"], lim["gains"], lim["model"], lim["flat_ticks"]
    prev = np.zeros((nm, 6))
    prev[:, 0], prev[:, 1] = hand._tau_s, hand._theta_prev
    obs = np.zeros((nm, 3))
    obs[:, 0] = hand._theta_prev
    code = np.zeros(4, dtype=np.int64)
    value = np.zeros(2)
    if fault is not None:
        code[:] = fault_code(hand, fault)
        value[0] = fault.magnitude or 0.0
    tick, report = np.zeros(1, dtype=np.int64), np.zeros(5)
    return Faults(bool(monitor), int(flat), code, value, tick, limits, gains, model, prev, obs, report)


def _cached_limits(hand) -> dict:
    key = (id(hand.params), hand.dt, hand._b_motor.tobytes(), hand._fric_fixed.tobytes(), hand.n)
    cache = hand.__dict__.setdefault("_monitor_limits_cache", {})
    if key not in cache:
        cache.clear()
        cache[key] = (hand.params, monitor_limits(hand))  # the params object kept alive: its id stays its own
    return cache[key][1]


def fault_code(hand, fault: SensorFault) -> np.ndarray:
    """(4,) kind code, motor, first tick, end tick of ``fault`` on ``hand`` (ValueError for an unknown sensor)."""
    names = sensor_names(hand.fingers)
    if fault.sensor not in names:
        raise ValueError(f"fault sensor must be one of {names}, got {fault.sensor!r}")
    if fault.kind in ("spike", "offset", "encoder") and fault.magnitude is None:
        raise ValueError(f"a {fault.kind!r} fault needs a magnitude (N·m; rad for 'encoder')")
    first = int(math.ceil(fault.time * hand.control_hz - 1e-9))
    ticks = max(1, int(round((fault.duration or 0.0) * hand.control_hz)))
    return np.array([KINDS.index(fault.kind) + 1, names.index(fault.sensor), first, first + ticks], dtype=np.int64)


def read_report(hand, faults: Faults) -> FaultReport:
    """The :class:`FaultReport` of a run that the monitor stopped."""
    r = faults.report
    sensor = sensor_names(hand.fingers)[int(r[1])]
    return FaultReport(CHECKS[int(r[0]) - 1], sensor, int(r[2]) * hand.dt, float(r[3]), float(r[4]))


def force_deviation_bound(hand, delay: float) -> np.ndarray:
    """The most the fingertip force (n,) [N] of each finger can differ from the healthy run's ``delay`` seconds
    after a fault began (the module docstring's derivation), at the hand's present posture q̄(θ)."""
    d, fm = hand.params.drive, hand.params.fault_monitor
    B = np.asarray(d.inertia, float)
    U = 2.0 * np.asarray(d.torque_limit, float) + 2.0 * np.asarray(d.coulomb, float) * (1.0 + fm.friction_uncertainty)
    x = np.sqrt(np.asarray(d.stiffness, float) * (1.0 + fm.stiffness_uncertainty) / B) * max(float(delay), 0.0)
    half = np.floor(x / np.pi)
    dtau = U * (2.0 * half + 1.0 - np.cos(x - half * np.pi))  # U ∫₀ˣ |sin s| ds
    out = np.empty(hand.n)
    for f in range(hand.n):
        J = hand.chains.tip_jacobian(f, DISTAL_MAP @ hand._qbar[f]) @ DISTAL_MAP
        gain = np.linalg.norm(np.linalg.solve(J.T, COUPLING.T), 2)
        out[f] = 2.0 * gain * np.linalg.norm(dtau)
    return out
