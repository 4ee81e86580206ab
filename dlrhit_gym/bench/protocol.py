"""One run of the gain benchmark on the index finger in the wall scene (:func:`measure`): a 3 mm step
of x_d, pushes and releases (Fig. 4), x_d driven into the wall (Fig. 3), and the checks for a sustained
oscillation; :class:`Protocol` holds its durations and thresholds.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..paper.experiments import PUSH_FORCE, series_stiffness_force
from ..sim.hand import Hand, SimulationUnstable, Trace
from ..sim.params import HandParams
from ..sim.stability import StabilityWarning
from .design import METRICS, RunConfig


@dataclass(frozen=True)
class Protocol:
    """Durations and thresholds of one run (module defaults are what the committed results used)."""

    pre_hold: float = 0.2  # s at rest before each phase (observer start-up)
    step: float = 0.003  # m, x_d step along the wall normal, away from the wall
    step_window: float = 2.0  # s recorded after the step
    settle_band: float = 0.02  # settling band: 2 % of the step
    push_force: float = PUSH_FORCE  # N (Fig. 4), at most stiffness × push_displacement
    push_displacement: float = 0.003  # m: softer settings are pushed less, so every push moves x by ≤ 3 mm
    push_hold: float = 0.5  # s
    push_settle: float = 1.5  # s after each release; static error = mean of the last tail
    tail: float = 0.1  # s averaged for final values
    approach_speed: float = 0.05  # m/s of x_d toward the wall
    penetration: float = 0.004  # m of x_d beyond the wall (Fig. 3)
    wall_hold: float = 1.0  # s with x_d held beyond the wall
    oscillation_window: float = 0.2  # s at the end of each hold inspected for a sustained oscillation
    oscillation_velocity: float = 0.05  # rad/s RMS of any true motor velocity there
    oscillation_tip: float = 0.2e-3  # m peak-to-peak of the true fingertip there


PROTOCOL = Protocol()


# ---------------------------------------------------------------------------------------------- one run


def make_hand(cfg: RunConfig) -> Hand:
    """The index finger in the wall scene with the gains, rates and sensors of ``cfg``."""
    p = HandParams()
    s = p.sensors
    if cfg.sensor_noise == 0:
        sensors = dataclasses.replace(s, perfect=True, latency_ticks=cfg.latency_ticks)
    else:
        sensors = dataclasses.replace(
            s,
            encoder_resolution=s.encoder_resolution * cfg.sensor_noise,
            torque_noise=s.torque_noise * cfg.sensor_noise,
            latency_ticks=cfg.latency_ticks,
        )
    controller = dataclasses.replace(
        p.controller, stiffness=cfg.stiffness, damping_ratio=cfg.damping_ratio, inertia_scale=cfg.inertia_scale
    )
    params = dataclasses.replace(p, sensors=sensors, controller=controller)
    return Hand(
        scene="wall",
        fingers=("index",),
        seed=cfg.seed,
        friction_compensation=cfg.friction_compensation,
        observer=cfg.observer,
        control_hz=cfg.control_hz,
        params=params,
    )


def _concat(traces: list[Trace]) -> Trace:
    return Trace(*(np.concatenate([getattr(t, f.name) for t in traces]) for f in dataclasses.fields(Trace)))


def _oscillation(trace: Trace, hand: Hand, phase: str, pr: Protocol) -> tuple[str | None, float, float]:
    """A sustained oscillation at the end of a hold (x_d fixed, no push, ≥ 1 s after the last disturbance):
    RMS of any true motor velocity [rad/s] or peak-to-peak of the true fingertip [m] over the last
    ``oscillation_window`` above its threshold.  Returns (reason or None, velocity RMS, peak-to-peak)."""
    w = max(2, int(round(pr.oscillation_window * hand.control_hz)))
    v = trace.velocity[-w:, 0]
    v_rms = float(np.sqrt(np.mean(v**2, axis=0)).max())
    p2p = float(np.ptp(trace.tip[-w:, 0], axis=0).max())
    if v_rms > pr.oscillation_velocity or p2p > pr.oscillation_tip:
        return (
            f"sustained oscillation ({phase}): motor velocity RMS {v_rms:.3g} rad/s, fingertip peak-to-peak "
            f"{p2p * 1e3:.3g} mm over the last {pr.oscillation_window:g} s",
            v_rms,
            p2p,
        )
    return None, v_rms, p2p


def _start(hand: Hand, cfg: RunConfig, pr: Protocol) -> Trace:
    hand.reset()
    hand.set_target(hand.target, stiffness=[[cfg.stiffness] * 3], damping_ratio=cfg.damping_ratio)
    return hand.run(pr.pre_hold, record=True)


def _step_phase(hand: Hand, cfg: RunConfig, pr: Protocol) -> tuple[dict, list[Trace], list[Trace]]:
    """x_d steps ``pr.step`` along the wall normal (free space); 2 % settling and overshoot at the true tip."""
    _start(hand, cfg, pr)
    n = hand.surface.normal
    x_goal = hand.target[0] + pr.step * n
    hand.set_target(x_goal[None])
    tr = hand.run(pr.step_window, record=True)
    t = tr.time - tr.time[0]
    tip = tr.tip[:, 0]
    tail = max(1, int(round(pr.tail * hand.control_hz)))
    final = tip[-tail:].mean(axis=0)
    travel = float((final - tip[0]) @ n)
    out = {"step_error_mm": float(np.linalg.norm(final - x_goal)) * 1e3}
    if travel < 0.5 * pr.step:  # stuck in friction (or running away): no step response to speak of
        out.update(settling_time_s=math.nan, rise_time_s=math.nan, overshoot=math.nan)
    else:
        along = (tip - tip[0]) @ n
        out["overshoot"] = max(0.0, float(along.max()) - travel) / travel
        out["rise_time_s"] = float(t[np.argmax(along >= 0.9 * travel)] - t[np.argmax(along >= 0.1 * travel)])
        outside = np.flatnonzero(np.linalg.norm(tip - final, axis=1) > pr.settle_band * pr.step)
        if outside.size == 0:
            ts = 0.0
        else:
            ts = float(t[outside[-1] + 1]) if outside[-1] + 1 < t.size else math.inf
        # settled only if it stayed inside the band for the last oscillation window at least
        out["settling_time_s"] = ts if ts <= pr.step_window - pr.oscillation_window else math.nan
    return out, [tr], [tr]


def _push_phase(hand: Hand, cfg: RunConfig, pr: Protocol) -> tuple[dict, list[Trace], list[Trace]]:
    """Fig. 4: push along ±x, ±y, ±z, release, static error |x − x_d| (3-D, true tip), worst of six."""
    traces = [_start(hand, cfg, pr)]
    x_d = hand.target[0]
    force = min(pr.push_force, cfg.stiffness * pr.push_displacement)
    tail = max(1, int(round(pr.tail * hand.control_hz)))
    errors, releases = [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            f = np.zeros(3)
            f[axis] = sign * force
            traces.append(hand.apply_tip_force(f[None], pr.push_hold, record=True))
            traces.append(hand.run(pr.push_settle, record=True))
            releases.append(traces[-1])
            errors.append(float(np.linalg.norm(traces[-1].tip[-tail:, 0].mean(axis=0) - x_d)))
    return {"static_error_mm": max(errors) * 1e3}, traces, releases


def _wall_phase(hand: Hand, cfg: RunConfig, pr: Protocol) -> tuple[dict, list[Trace], list[Trace]]:
    """Fig. 3 at constant speed: x_d moves along −n at ``approach_speed`` to ``penetration`` beyond the
    wall and holds.  The contact force is sampled every control tick near and during the impact."""
    traces = [_start(hand, cfg, pr)]
    n, point = hand.surface.normal, hand.surface.point
    x0 = hand.target[0]
    depth = float(n @ (x0 - point)) + pr.penetration
    hz = hand.control_hz
    t_move = int(math.ceil(depth / pr.approach_speed * hz))  # ticks
    t_end = t_move + int(round(pr.wall_hold * hz))
    coarse, fine_window = max(1, int(round(0.002 * hz))), int(round(0.15 * hz))
    tick, first_contact, samples = 0, None, []
    while tick < t_end:
        gap = float(n @ (hand.tip_position()[0] - point))
        near = (
            first_contact is None and gap < 1.5e-3 or first_contact is not None and tick - first_contact < fine_window
        )
        k = 1 if near else min(coarse, t_end - tick)
        s = min(1.0, (tick + k) / t_move)
        hand.set_target((x0 - depth * s * n)[None])
        traces.append(hand.run(k / hz, record=True))
        tick += k
        force = float(n @ hand.tip_force()[0])
        samples.append((tick, force))
        if first_contact is None and force > 0.05:
            first_contact = tick
    ticks, forces = np.array(samples).T
    steady = float(forces[ticks > t_end - pr.tail * hz].mean())
    predicted = series_stiffness_force(hand, 0, n, pr.penetration, cfg.stiffness)
    metrics = {
        "peak_force_n": float(forces.max()),
        "steady_force_n": steady,
        "predicted_force_n": predicted,
        "steady_force_error_n": steady - predicted,
    }
    return metrics, traces, [_concat(traces)]  # its end is the hold at the wall


def measure(cfg: RunConfig, protocol: Protocol = PROTOCOL) -> dict:
    """One run of the benchmark: three phases on one hand, each from rest after ``reset`` and a 0.2 s hold.

    * step: x_d jumps 3 mm along the wall normal, away from the wall (free space), recorded 2 s.
      ``settling_time_s``: from the command until the true tip stays within 2 % of the step (3-D distance)
      of its final position (mean of the last 0.1 s); NaN if it never settles before the last 0.2 s.
      ``overshoot``: largest excursion beyond the final position along the step / the travel.
      ``rise_time_s``: 10 → 90 % of the travel.  ``step_error_mm``: final |x − x_d|.  Settling, rise and
      overshoot are NaN when the tip travels less than half the step (held by static friction).
    * push: the Fig. 4 protocol of :func:`dlrhit_gym.paper.experiments.push_and_release` — a force along ±x, ±y,
      ±z for 0.5 s, released, 1.5 s to settle — with 1.5 N, or K_x · 3 mm if that is less (soft settings are
      not pushed into the joint limits).  ``static_error_mm``: the worst of the six |x − x_d| (3-D).
    * wall: x_d moves along −n at 0.05 m/s to 4 mm beyond the wall (met 11 mm away, Fig. 3) and holds 1 s.
      ``peak_force_n``: largest normal contact force (sampled every control tick around the impact);
      ``steady_force_error_n``: mean force over the last 0.1 s minus
      :func:`~dlrhit_gym.paper.experiments.series_stiffness_force` (K_x in series with the joint springs).

    ``peak_motor_torque_nm`` is the largest |τ_m| of any motor over all phases (``torque_saturated``: it hit
    a motor's limit).  A phase that diverges (:class:`~dlrhit_gym.sim.hand.SimulationUnstable`) or any hold that
    ends in a sustained oscillation (after the step, after each release, at the wall; see
    :func:`_oscillation`) marks the run ``unstable``; the metrics of a diverged phase are NaN.  Deterministic
    in ``cfg`` (the seed drives the sensor noise).
    """
    pr = protocol
    row: dict = dataclasses.asdict(cfg)
    row.update({k: math.nan for k in METRICS})
    reasons: list[str] = []
    peak_torque, saturated, hold_v, hold_p2p = 0.0, False, 0.0, 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StabilityWarning)  # the benchmark asks for unstable gains on purpose
        hand = make_hand(cfg)
        limit = hand.model.actuator_ctrlrange[hand.index.actuator[0], 1]
        for name, phase in (("step", _step_phase), ("push", _push_phase), ("wall", _wall_phase)):
            try:
                metrics, traces, holds = phase(hand, cfg, pr)
            except SimulationUnstable as e:
                reasons.append(f"diverged ({name}): {e.reason}")
                continue
            row.update(metrics)
            tau = np.abs(_concat(traces).motor_torque[:, 0]).max(axis=0)
            peak_torque = max(peak_torque, float(tau.max()))
            saturated |= bool(np.any(tau >= 0.999 * limit))
            for k, hold in enumerate(holds):  # the end of every hold: after the step, each release, at the wall
                where = f"{name}, release {k + 1} of {len(holds)}" if len(holds) > 1 else name
                osc, v_rms, p2p = _oscillation(hold, hand, where, pr)
                hold_v, hold_p2p = max(hold_v, v_rms), max(hold_p2p, p2p)
                if osc:
                    reasons.append(osc)
                    break
    row["peak_motor_torque_nm"] = peak_torque
    row["torque_saturated"] = saturated
    row["hold_velocity_rms"] = hold_v
    row["hold_tip_p2p_mm"] = hold_p2p * 1e3
    row["unstable"] = bool(reasons)
    row["unstable_reason"] = "; ".join(reasons)
    return row


def step_trace(cfg: RunConfig, protocol: Protocol = PROTOCOL) -> tuple[np.ndarray, np.ndarray] | None:
    """Time [s] and displacement along the step direction [mm] of the step phase (None if it diverged)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StabilityWarning)
        hand = make_hand(cfg)
        try:
            _, (tr,), _ = _step_phase(hand, cfg, protocol)
        except SimulationUnstable:
            return None
    n = hand.surface.normal
    return tr.time - tr.time[0], (tr.tip[:, 0] - tr.tip[0, 0]) @ n * 1e3
