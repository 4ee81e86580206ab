"""Controller-gain benchmark: step response, push-and-release, wall impact and the stability map.

One finger (the index) in the wall scene is the unit.  Each run takes one setting of the factors

    K_x (stiffness), ξ (damping_ratio), B_θ/B (inertia_scale), friction compensation on/off,
    observer ekf/fd, sensor noise (0 = perfect, 1 = nominal, 3 = 3× nominal), control rate

and measures, at the TRUE fingertip (see :func:`measure` for the protocol):

    settling_time_s, rise_time_s, overshoot,      a 3 mm step of x_d in free space, away from the wall
    step_error_mm
    static_error_mm                               push-and-release (the protocol of Fig. 4)
    peak_force_n, steady_force_error_n            x_d driven into the wall at constant speed (Fig. 3)
    peak_motor_torque_nm, torque_saturated        over the whole run
    hold_velocity_rms, hold_tip_p2p_mm            motion left at the end of the holds (worst phase)
    unstable, unstable_reason                     diverged (SimulationUnstable) or a sustained oscillation

The sweep: the full K × ξ grid at nominal settings (several seeds), one factor at a time around it at
every K, and a stability grid K × ξ × B_θ/B × control rate.  Runs are independent and seeded, so the
local process pool (``--workers``) and a Ray cluster (``--ray ADDRESS``) give the numbers of a serial
run.  Writes ``gains.csv`` (one row per run), ``stability.csv``, heat maps, step responses, a one-factor
figure, ``report.md`` and ``meta.json`` (the exact command and its wall time) into ``--out``.

    python benchmarks/gains.py [--quick] [--out DIR] [--workers N] [--ray ADDRESS]
    dlrhit-gym bench gains [--quick] [--out DIR] [--workers N] [--ray ADDRESS]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import os
import platform
import sys
import time
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dlrhit_gym.experiments import PUSH_FORCE, series_stiffness_force
from dlrhit_gym.hand import Hand, SimulationUnstable, Trace
from dlrhit_gym.params import HandParams
from dlrhit_gym.stability import StabilityWarning

# ---------------------------------------------------------------------------------------------- the design

STIFFNESS_FULL = (100.0, 150.0, 200.0, 300.0, 500.0, 700.0, 1000.0, 1500.0, 2000.0)  # N/m
DAMPING_FULL = (0.3, 0.5, 0.7, 1.0, 1.5)
INERTIA_SCALES = (1.0, 0.5, 0.2, 0.1)  # B_θ / B
CONTROL_RATES = (5000.0, 2500.0, 1000.0, 500.0)  # Hz
NOISE_LEVELS = (0.0, 1.0, 3.0)  # × the nominal encoder resolution and torque-sensor noise; 0 = perfect
SEEDS_FULL = (0, 1, 2)

STIFFNESS_QUICK = (200.0, 500.0, 1500.0)
DAMPING_QUICK = (0.3, 0.7, 1.5)
INERTIA_QUICK = (1.0, 0.2, 0.1)
RATES_QUICK = (5000.0, 1000.0, 500.0)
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
    seed: int = 0


NOMINAL = RunConfig(stiffness=500.0, damping_ratio=0.7)
"""The library's defaults (:class:`~dlrhit_gym.params.ControllerParams`): the centre of the sweep."""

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
        sensors = dataclasses.replace(s, perfect=True)
    else:
        sensors = dataclasses.replace(
            s,
            encoder_resolution=s.encoder_resolution * cfg.sensor_noise,
            torque_noise=s.torque_noise * cfg.sensor_noise,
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
    * push: the Fig. 4 protocol of :func:`dlrhit_gym.experiments.push_and_release` — a force along ±x, ±y,
      ±z for 0.5 s, released, 1.5 s to settle — with 1.5 N, or K_x · 3 mm if that is less (soft settings are
      not pushed into the joint limits).  ``static_error_mm``: the worst of the six |x − x_d| (3-D).
    * wall: x_d moves along −n at 0.05 m/s to 4 mm beyond the wall (met 11 mm away, Fig. 3) and holds 1 s.
      ``peak_force_n``: largest normal contact force (sampled every control tick around the impact);
      ``steady_force_error_n``: mean force over the last 0.1 s minus
      :func:`~dlrhit_gym.experiments.series_stiffness_force` (K_x in series with the joint springs).

    ``peak_motor_torque_nm`` is the largest |τ_m| of any motor over all phases (``torque_saturated``: it hit
    a motor's limit).  A phase that diverges (:class:`~dlrhit_gym.hand.SimulationUnstable`) or any hold that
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


# ---------------------------------------------------------------------------------------------- the sweep


def design(quick: bool = False, seeds: Sequence[int] | None = None) -> tuple[list[RunConfig], dict[RunConfig, str]]:
    """The runs of the sweep (deduplicated, in a fixed order) and the groups each belongs to.

    * ``grid``: K × ξ at nominal settings, every seed;
    * ``oat``: at every K with nominal ξ, one factor varied (B_θ/B, compensation off, FD observer, sensor
      noise, control rate), every seed;
    * ``stability``: K × ξ × B_θ/B × control rate, first seed.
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
    return list(groups), {c: " ".join(g) for c, g in groups.items()}


def warm_up() -> None:
    """Compile (or load from numba's cache) the tick kernel once, before worker processes start."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StabilityWarning)
        Hand(scene="wall", fingers=("index",), seed=0).run(0.001)


def _worker_init() -> None:
    warnings.simplefilter("ignore", StabilityWarning)
    warm_up()


def _progress(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(
        total=total, desc="gains", unit="run", disable=not enabled, mininterval=0.5 if sys.stderr.isatty() else 15.0
    )


def run_local(
    configs: Sequence[RunConfig], workers: int = 1, protocol: Protocol = PROTOCOL, progress: bool = True
) -> list[dict]:
    """Every run, in the order of ``configs``: serially in this process (``workers`` ≤ 1) or over a pool
    of ``workers`` spawned processes."""
    results: list[dict] = []
    with _progress(len(configs), progress) as bar:
        if workers <= 1 or len(configs) <= 1:
            for c in configs:
                results.append(measure(c, protocol))
                bar.update()
            return results
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        warm_up()  # the workers load the cached kernel instead of each compiling it
        with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"), initializer=_worker_init) as ex:
            for row in ex.map(measure, configs, [protocol] * len(configs), chunksize=2):
                results.append(row)
                bar.update()
    return results


def run_ray(
    configs: Sequence[RunConfig],
    address: str,
    workers: int | None = None,
    protocol: Protocol = PROTOCOL,
    progress: bool = True,
) -> list[dict]:
    """The same runs as tasks on a Ray cluster at ``address`` (``"auto"``, ``"ray://host:10001"``, …), or on
    a Ray instance started here for the sweep with ``address="local"`` (``workers`` CPUs).  Every node needs
    dlrhit-gym installed (``pip install 'dlrhit-gym[ray]'``).  Results come back in the order of ``configs``."""
    try:
        import ray
    except ImportError:
        raise RuntimeError(
            "--ray needs Ray, an optional extra of dlrhit-gym: pip install 'dlrhit-gym[ray]' (or pip install ray)"
        ) from None
    started = not ray.is_initialized()
    if started:
        kwargs = {"include_dashboard": False, "log_to_driver": False}
        if address == "local":
            ray.init(num_cpus=workers or os.cpu_count() or 1, **kwargs)
        else:
            ray.init(address=address, **kwargs)
    try:
        task = ray.remote(num_cpus=1)(_ray_measure)
        pending = {task.remote(c, protocol): i for i, c in enumerate(configs)}
        results: list[dict | None] = [None] * len(configs)
        with _progress(len(configs), progress) as bar:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    results[pending.pop(ref)] = ray.get(ref)
                    bar.update()
        return results  # type: ignore[return-value]
    finally:
        if started:
            ray.shutdown()


def _ray_measure(cfg: RunConfig, protocol: Protocol) -> dict:
    warnings.simplefilter("ignore", StabilityWarning)
    return measure(cfg, protocol)


# ---------------------------------------------------------------------------------------------- output


def _fmt(v) -> str:
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return "" if math.isnan(v) else ("inf" if math.isinf(v) else f"{v:.6g}")
    return str(v)


def write_csv(rows: Iterable[dict], path: Path, columns: Sequence[str] = COLUMNS) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for r in rows:
            w.writerow([_fmt(r.get(c, "")) for c in columns])


def read_csv(path: Path) -> list[dict]:
    """Rows of a ``gains.csv`` with numbers, booleans and NaN restored."""
    ints = {"friction_compensation", "unstable", "torque_saturated", "seed"}
    text = {"observer", "unstable_reason", "groups"}
    out = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            row: dict = {}
            for k, v in r.items():
                if k in text:
                    row[k] = v
                elif k in ints:
                    row[k] = int(v) if k == "seed" else bool(int(v))
                else:
                    row[k] = float(v) if v != "" else math.nan
            out.append(row)
    return out


def _key(r: dict, drop=("seed",)) -> tuple:
    return tuple(r[f] for f in FACTORS if f not in drop)


def aggregate(rows: Sequence[dict]) -> dict[tuple, dict]:
    """Mean of every numeric metric over seeds (NaN-aware), ``unstable`` if any seed was, per setting."""
    by: dict[tuple, list[dict]] = {}
    for r in rows:
        by.setdefault(_key(r), []).append(r)
    out = {}
    for k, rs in by.items():
        a = {f: rs[0][f] for f in FACTORS if f != "seed"}
        for m in METRICS:
            if m in ("unstable", "torque_saturated"):
                a[m] = any(r[m] for r in rs)
            elif m == "unstable_reason":
                a[m] = next((r[m] for r in rs if r[m]), "")
            else:
                vals = [r[m] for r in rs if not math.isnan(r[m])]
                a[m] = float(np.mean(vals)) if vals else math.nan
        a["n_seeds"] = len(rs)
        out[k] = a
    return out


def stability_map(rows: Sequence[dict]) -> dict[tuple[float, float], tuple[str, ...]]:
    """The measured stability map: for each (B_θ/B, control rate) one string per ξ (ascending) with one
    character per K_x (ascending), ``x`` unstable (any seed) and ``.`` stable — over the K_x and ξ of the
    ``stability`` group, at nominal compensation, observer and sensor noise.  The format of
    :data:`dlrhit_gym.stability.UNSTABLE`."""
    sel = [r for r in rows if "stability" in r.get("groups", "")]
    ks = sorted({r["stiffness"] for r in sel})
    xis = sorted({r["damping_ratio"] for r in sel})
    bad: dict[tuple, bool] = {}
    for r in rows:
        if r["friction_compensation"] != NOMINAL.friction_compensation or r["observer"] != NOMINAL.observer:
            continue
        if r["sensor_noise"] != NOMINAL.sensor_noise:
            continue
        key = (r["inertia_scale"], r["control_hz"], r["damping_ratio"], r["stiffness"])
        bad[key] = bad.get(key, False) or bool(r["unstable"])
    out = {}
    for rr, hz in sorted({(r["inertia_scale"], r["control_hz"]) for r in sel}, key=lambda p: (-p[0], -p[1])):
        out[(rr, hz)] = tuple("".join("x" if bad.get((rr, hz, xi, k), False) else "." for k in ks) for xi in xis)
    return out


def unstable_literal(stab: dict[tuple[float, float], tuple[str, ...]]) -> str:
    """:func:`stability_map` as the Python literal :data:`dlrhit_gym.stability.UNSTABLE`."""
    lines = ["UNSTABLE = {"]
    for (r, hz), grid in stab.items():
        lines.append(f"    ({r!r}, {hz!r}): (")
        lines += [f'        "{row}",' for row in grid]
        lines.append("    ),")
    lines.append("}")
    return "\n".join(lines)


def _nominal_like(a: dict, **changes) -> bool:
    want = dataclasses.replace(NOMINAL, **changes) if changes else NOMINAL
    return all(a[f] == getattr(want, f) for f in FACTORS if f not in ("seed", "stiffness", "damping_ratio"))


def _md_table(headers: Sequence[str], rows: Sequence[Sequence]) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _num(v: float, fmt: str = ".3g") -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def _plots(out: Path, rows: Sequence[dict], agg: dict[tuple, dict], protocol: Protocol) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files: list[str] = []
    rs_all = sorted({a["inertia_scale"] for a in agg.values()})
    hz_min = min(a["control_hz"] for a in agg.values())
    nominal = [a for a in agg.values() if _nominal_like(a)]
    ks = sorted({a["stiffness"] for a in nominal})
    xis = sorted({a["damping_ratio"] for a in nominal})
    cell = {(a["stiffness"], a["damping_ratio"]): a for a in nominal}

    if nominal:
        # --- heat maps over K × ξ at nominal settings
        panels = [
            ("settling_time_s", "2 % settling time [s]", ".3f"),
            ("rise_time_s", "10–90 % rise time [s]", ".3f"),
            ("overshoot", "overshoot [%]", ".1f"),
            ("step_error_mm", "step: final error [mm]", ".3f"),
            ("static_error_mm", "static error after release [mm]", ".3f"),
            ("peak_force_n", "peak impact force [N]", ".2f"),
            ("steady_force_error_n", "steady force error [N]", "+.2f"),
            ("peak_motor_torque_nm", "peak motor torque [N·m]", ".2f"),
        ]
        fig, axes = plt.subplots(2, 4, figsize=(19, 7.5))
        for ax, (m, title, fmt) in zip(axes.ravel(), panels, strict=True):
            z = np.array([[cell[(k, x)][m] if (k, x) in cell else math.nan for k in ks] for x in xis])
            if m == "overshoot":
                z = z * 100
            im = ax.imshow(
                z, origin="lower", aspect="auto", cmap="RdBu_r" if m == "steady_force_error_n" else "viridis"
            )
            if m == "steady_force_error_n" and np.isfinite(z).any():
                v = np.nanmax(np.abs(z))
                im.set_clim(-v, v)
            for i, x in enumerate(xis):
                for j, k in enumerate(ks):
                    a = cell.get((k, x))
                    label = "U" if a and a["unstable"] else _num(z[i, j], fmt)
                    ax.text(j, i, label, ha="center", va="center", fontsize=7, color="w")
            ax.set_xticks(range(len(ks)), [f"{k:g}" for k in ks], fontsize=8)
            ax.set_yticks(range(len(xis)), [f"{x:g}" for x in xis])
            ax.set_xlabel("K_x [N/m]")
            ax.set_ylabel("ξ")
            ax.set_title(title, fontsize=10)
            fig.colorbar(im, ax=ax, shrink=0.85)
        fig.suptitle(
            f"Index finger, nominal settings (B_θ/B = {NOMINAL.inertia_scale:g}, {NOMINAL.control_hz:g} Hz, EKF, "
            "friction compensation, nominal sensor noise); mean over seeds; U = unstable",
            fontsize=10,
        )
        fig.tight_layout()
        files.append("heatmaps.png")
        fig.savefig(out / files[-1], dpi=110)
        plt.close(fig)

    stab = stability_map(rows)
    if stab:
        # --- stability map: K × control rate per B_θ/B, colour = number of ξ values unstable
        rs = sorted({r for r, _ in stab}, reverse=True)
        hzs = sorted({h for _, h in stab}, reverse=True)
        sks = sorted({r["stiffness"] for r in rows if "stability" in r["groups"]})
        sxis = sorted({r["damping_ratio"] for r in rows if "stability" in r["groups"]})
        fig, axes = plt.subplots(1, len(rs), figsize=(4.2 * len(rs), 3.8), squeeze=False)
        for ax, r in zip(axes[0], rs, strict=True):
            z = np.array(
                [[sum(stab[(r, h)][i][j] == "x" for i in range(len(sxis))) for j in range(len(sks))] for h in hzs]
            )
            ax.imshow(z, origin="upper", aspect="auto", cmap="Reds", vmin=0, vmax=len(sxis))
            for i in range(len(hzs)):
                for j in range(len(sks)):
                    ax.text(j, i, str(z[i, j]) if z[i, j] else "·", ha="center", va="center", fontsize=8)
            ax.set_xticks(range(len(sks)), [f"{k:g}" for k in sks], fontsize=7, rotation=45)
            ax.set_yticks(range(len(hzs)), [f"{h:g}" for h in hzs])
            ax.set_xlabel("K_x [N/m]")
            ax.set_ylabel("control rate [Hz]")
            ax.set_title(f"B_θ/B = {r:g}", fontsize=10)
        fig.suptitle(
            f"Stability map: number of the {len(sxis)} damping ratios ξ ∈ {sxis} that go unstable", fontsize=10
        )
        fig.tight_layout()
        files.append("stability_map.png")
        fig.savefig(out / files[-1], dpi=110)
        plt.close(fig)

    if nominal:
        # --- step responses
        kmid = min(ks, key=lambda k: abs(k - NOMINAL.stiffness))
        sets = [
            (
                f"damping ratio (K = {kmid:g} N/m)",
                [dataclasses.replace(NOMINAL, stiffness=kmid, damping_ratio=x) for x in xis],
            ),
            ("stiffness (ξ = 0.7)", [dataclasses.replace(NOMINAL, stiffness=k) for k in (ks[0], kmid, ks[-1])]),
            (
                f"B_θ/B and rate (K = {kmid:g}, ξ = 0.7)",
                [dataclasses.replace(NOMINAL, stiffness=kmid, inertia_scale=r) for r in rs_all]
                + [dataclasses.replace(NOMINAL, stiffness=kmid, inertia_scale=rs_all[0], control_hz=hz_min)],
            ),
        ]
        fig, axes = plt.subplots(1, 3, figsize=(15, 4))
        for ax, (title, cfgs) in zip(axes, sets, strict=True):
            for c in cfgs:
                res = step_trace(c, protocol)
                label = f"K={c.stiffness:g}, ξ={c.damping_ratio:g}, B_θ/B={c.inertia_scale:g}, {c.control_hz:g} Hz"
                if res is None:
                    ax.plot([], [], label=label + " (diverged)")
                    continue
                t, p = res
                ax.plot(t, p, lw=1, label=label)
            ax.axhline(protocol.step * 1e3, color="k", ls=":", lw=0.8)
            for s in (1 - protocol.settle_band, 1 + protocol.settle_band):
                ax.axhline(protocol.step * 1e3 * s, color="0.6", ls="--", lw=0.6)
            ax.set_xlim(0, 0.6)
            ax.set_ylim(-0.5, protocol.step * 1e3 * 1.8)
            ax.set_xlabel("time after the x_d step [s]")
            ax.set_ylabel("true fingertip along the step [mm]")
            ax.set_title("step response: " + title, fontsize=10)
            ax.legend(fontsize=6)
        fig.tight_layout()
        files.append("step_responses.png")
        fig.savefig(out / files[-1], dpi=110)
        plt.close(fig)

    variants = [v for v in _variants(agg) if v[1]]
    if variants:
        colors = [plt.get_cmap("tab10")(i) for i in range(10)] + ["k", "0.5"]
        unstable_rows = [label for label, sel in variants if any(a["unstable"] for a in sel)]
        # --- one factor at a time, against K
        fig, axes = plt.subplots(2, 2, figsize=(12, 8))
        for ax, (m, title) in zip(
            axes.ravel(),
            [
                ("settling_time_s", "2 % settling time [s]"),
                ("static_error_mm", "static error after release [mm]"),
                ("peak_force_n", "peak impact force [N]"),
                ("steady_force_error_n", "steady force error [N]"),
            ],
            strict=True,
        ):
            for n_var, (label, sel) in enumerate(variants):
                pts = sorted((a["stiffness"], a[m], a["unstable"]) for a in sel)
                kk = [p[0] for p in pts]
                vv = [math.nan if p[2] else p[1] for p in pts]
                style = "--" if label.endswith("Hz") else ("-." if "sensor" in label else "-")
                ax.plot(kk, vv, style, marker="o", ms=3, lw=1, color=colors[n_var % len(colors)], label=label)
                bad = [p[0] for p in pts if p[2]]
                if bad:  # unstable settings: a row of crosses per variant along the bottom edge
                    y = [0.03 + 0.04 * unstable_rows.index(label)] * len(bad)
                    ax.plot(bad, y, "x", color=colors[n_var % len(colors)], ms=6, transform=ax.get_xaxis_transform())
            ax.set_xscale("log")
            ax.set_xlabel("K_x [N/m]")
            ax.set_title(title, fontsize=10)
            if m in ("settling_time_s", "static_error_mm"):
                ax.set_yscale("log")
        axes[0, 0].legend(fontsize=7, ncol=2)
        fig.suptitle(
            "One factor at a time around the nominal settings (ξ = 0.7, mean over seeds); × at the bottom = unstable",
            fontsize=10,
        )
        fig.tight_layout()
        files.append("one_factor.png")
        fig.savefig(out / files[-1], dpi=110)
        plt.close(fig)
    return files


def _variants(agg: dict[tuple, dict]) -> list[tuple[str, list[dict]]]:
    """(label, settings at every K) of the nominal line and of each one-factor variation (ξ nominal)."""
    vals = list(agg.values())
    xi = NOMINAL.damping_ratio
    out = [("nominal", [a for a in vals if a["damping_ratio"] == xi and _nominal_like(a)])]
    changes: list[tuple[str, dict]] = []
    for r in sorted({a["inertia_scale"] for a in vals}, reverse=True):
        if r != NOMINAL.inertia_scale:
            changes.append((f"B_θ/B = {r:g}", {"inertia_scale": r}))
    changes += [("friction comp. off", {"friction_compensation": False}), ("FD observer", {"observer": "fd"})]
    for s in NOISE_LEVELS:
        if s != NOMINAL.sensor_noise:
            changes.append(("perfect sensors" if s == 0 else f"sensor noise ×{s:g}", {"sensor_noise": s}))
    for h in sorted({a["control_hz"] for a in vals}, reverse=True):
        if h != NOMINAL.control_hz:
            changes.append((f"{h:g} Hz", {"control_hz": h}))
    for label, ch in changes:
        sel = [a for a in vals if a["damping_ratio"] == xi and _nominal_like(a, **ch)]
        if sel:
            out.append((label, sel))
    return out


def _recommendations(agg: dict[tuple, dict], stab: dict, protocol: Protocol) -> list[str]:
    """Automatic picks among the stable nominal settings (the hand-written advice is in results/gains/README.md)."""
    nominal = [a for a in agg.values() if _nominal_like(a) and not a["unstable"]]

    def desc(a: dict) -> str:
        return (
            f"K = {a['stiffness']:g} N/m, ξ = {a['damping_ratio']:g} (settling {_num(a['settling_time_s'], '.3f')} s, "
            f"overshoot {_num(a['overshoot'] * 100, '.1f')} %, step error {a['step_error_mm']:.3f} mm, static error "
            f"{a['static_error_mm']:.3f} mm, peak impact {a['peak_force_n']:.2f} N)"
        )

    lines = []
    band_mm = protocol.settle_band * protocol.step * 1e3
    ok = [
        a
        for a in nominal
        if not math.isnan(a["settling_time_s"]) and a["overshoot"] <= 0.02 and a["step_error_mm"] <= band_mm
    ]
    if ok:
        lines.append(
            f"- fastest into the 2 % band around the target (overshoot ≤ 2 %, final error ≤ {band_mm:.2g} mm): "
            + desc(min(ok, key=lambda a: a["settling_time_s"]))
        )
    if nominal:
        lines.append("- smallest static error after release: " + desc(min(nominal, key=lambda a: a["static_error_mm"])))
    small = [a for a in nominal if a["static_error_mm"] < 0.2]
    if small:
        lines.append(
            "- gentlest impact with a static error below the paper's 0.2 mm: "
            + desc(min(small, key=lambda a: a["peak_force_n"]))
        )
    for (r, hz), grid in sorted(stab.items(), key=lambda kv: (-kv[0][0], -kv[0][1])):
        n_bad = sum(row.count("x") for row in grid)
        if n_bad:
            lines.append(f"- B_θ/B = {r:g} at {hz:g} Hz: {n_bad} of {sum(len(row) for row in grid)} (K, ξ) unstable")
    return lines


def report(out: Path, rows: Sequence[dict], meta: dict, protocol: Protocol = PROTOCOL, plots: bool = True) -> str:
    """Write ``stability.csv``, the figures and ``report.md`` for the rows of a sweep; returns the markdown."""
    agg = aggregate(rows)
    stab = stability_map(rows)
    with open(out / "stability.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["inertia_scale", "control_hz", "damping_ratio", "stiffness", "unstable"])
        sks = sorted({r["stiffness"] for r in rows if "stability" in r["groups"]})
        sxis = sorted({r["damping_ratio"] for r in rows if "stability" in r["groups"]})
        for (r, hz), grid in sorted(stab.items(), key=lambda kv: (-kv[0][0], -kv[0][1])):
            for i, xi in enumerate(sxis):
                for j, k in enumerate(sks):
                    w.writerow([f"{r:g}", f"{hz:g}", f"{xi:g}", f"{k:g}", int(grid[i][j] == "x")])
    files = _plots(out, rows, agg, protocol) if plots else []
    nominal = sorted((a for a in agg.values() if _nominal_like(a)), key=lambda a: (a["stiffness"], a["damping_ratio"]))
    head = [
        "K_x [N/m]", "ξ", "settling [s]", "rise [s]", "overshoot", "step error [mm]", "static error [mm]",
        "peak force [N]", "steady force error [N]", "peak τ_m [N·m]", "unstable",
    ]  # fmt: skip

    def cells(a: dict) -> list[str]:
        return [
            f"{a['stiffness']:g}",
            f"{a['damping_ratio']:g}",
            _num(a["settling_time_s"], ".3f"),
            _num(a["rise_time_s"], ".3f"),
            _num(a["overshoot"] * 100, ".1f") + ("" if math.isnan(a["overshoot"]) else " %"),
            _num(a["step_error_mm"], ".3f"),
            _num(a["static_error_mm"], ".3f"),
            _num(a["peak_force_n"], ".2f"),
            _num(a["steady_force_error_n"], "+.2f"),
            _num(a["peak_motor_torque_nm"], ".2f") + (" (sat.)" if a["torque_saturated"] else ""),
            "**yes**" if a["unstable"] else "no",
        ]

    md = [
        "# Controller-gain benchmark (generated)",
        "",
        f"`{meta.get('command', '?')}` — {len(rows)} runs in {meta.get('sweep_time_s', math.nan):.0f} s with "
        f"{meta.get('workers', '?')} {'Ray' if meta.get('ray') else 'local'} worker(s) on {meta.get('machine', '?')}.",
        "",
        f"Protocol: {json.dumps(dataclasses.asdict(protocol))}",
        "",
        "## Nominal settings, K × ξ grid (mean over seeds)",
        "",
        f"B_θ/B = {NOMINAL.inertia_scale:g}, {NOMINAL.control_hz:g} Hz, EKF, friction compensation on, nominal sensor "
        "noise.",
        "",
        _md_table(head, [cells(a) for a in nominal]),
        "",
        "## One factor at a time (ξ = 0.7, mean over seeds)",
        "",
    ]
    oat_rows = []
    for label, sel in _variants(agg):
        for a in sorted(sel, key=lambda a: a["stiffness"]):
            oat_rows.append([label] + cells(a)[:1] + cells(a)[2:])
    md += [_md_table(["variant"] + head[:1] + head[2:], oat_rows), ""]
    md += ["## Stability map", "", "Rows ξ, columns K_x; `x` unstable, `.` stable (seed 0).", ""]
    sks = sorted({r["stiffness"] for r in rows if "stability" in r["groups"]})
    sxis = sorted({r["damping_ratio"] for r in rows if "stability" in r["groups"]})
    md.append("```")
    md.append("K_x [N/m]:        " + " ".join(f"{k:g}" for k in sks))
    for (r, hz), grid in sorted(stab.items(), key=lambda kv: (-kv[0][0], -kv[0][1])):
        md.append(f"B_θ/B = {r:g}, {hz:g} Hz")
        md += [f"  ξ = {xi:<4g}  {row}" for xi, row in zip(sxis, grid, strict=True)]
    md.append("```")
    md += ["", "The same map as `dlrhit_gym/stability.py` holds it:", "", "```python", unstable_literal(stab), "```"]
    reasons = sorted({a["unstable_reason"].split(":")[0] for a in agg.values() if a["unstable"]})
    if reasons:
        md += ["", "Kinds of instability seen: " + "; ".join(reasons) + "."]
    stable = [r for r in rows if not r["unstable"]]
    unstable = [r for r in rows if r["unstable"] and not math.isnan(r.get("hold_velocity_rms", math.nan))]
    if stable and "hold_velocity_rms" in rows[0]:
        v = max(r["hold_velocity_rms"] for r in stable)
        p = max(r["hold_tip_p2p_mm"] for r in stable)
        line = (
            f"Margin of the oscillation criterion (thresholds {protocol.oscillation_velocity:g} rad/s motor velocity "
            f"RMS, {protocol.oscillation_tip * 1e3:g} mm fingertip peak-to-peak over the last "
            f"{protocol.oscillation_window:g} s of each hold): the stable runs reach at most {v:.3g} rad/s and "
            f"{p:.3g} mm"
        )
        if unstable:
            vu = min(r["hold_velocity_rms"] for r in unstable)
            pu = min(r["hold_tip_p2p_mm"] for r in unstable)
            line += f", the unstable ones at least {vu:.3g} rad/s and {pu:.3g} mm"
        md += ["", line + "."]
    md += ["", "## Picks from this sweep", ""] + _recommendations(agg, stab, protocol)
    md += ["", "Figures: " + ", ".join(f"[{f}]({f})" for f in files), ""]
    text = "\n".join(md)
    (out / "report.md").write_text(text)
    return text


# ---------------------------------------------------------------------------------------------- command line


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="dlrhit-gym bench gains",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawTextHelpFormatter,
    )
    ap.add_argument("--quick", action="store_true", help="a coarse subset of the sweep (a few minutes on 2 cores)")
    ap.add_argument("--out", type=Path, default=Path("out/gains"), help="output directory (default: out/gains)")
    ap.add_argument(
        "--workers", type=int, default=None, help="local worker processes (default: all CPUs); 1 = serial in-process"
    )
    ap.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="run on a Ray cluster (e.g. auto, ray://head:10001); 'local' starts Ray on this machine "
        "(needs the optional extra: pip install 'dlrhit-gym[ray]')",
    )
    ap.add_argument("--seeds", type=int, nargs="+", default=None, help="seeds of the grid and one-factor runs")
    ap.add_argument("--limit", type=int, default=None, help=argparse.SUPPRESS)  # first N runs only (tests)
    ap.add_argument("--no-plots", action="store_true", help="CSV and report only")
    ap.add_argument(
        "--replot",
        action="store_true",
        help="no runs: rewrite report and figures from the gains.csv (and meta.json) a sweep wrote into --out",
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap


def main(argv: list[str] | None = None) -> int:
    """``dlrhit-gym bench gains``: run the sweep, write CSV, figures and report into ``--out``; returns 0."""
    ap = _parser()
    args = ap.parse_args(argv)
    if args.replot:
        csv_path = args.out / "gains.csv"
        if not csv_path.is_file():
            ap.error(
                f"--replot: no gains.csv in {args.out}: pass --out DIR of a finished sweep, or run the sweep into it "
                f"first (dlrhit-gym bench gains --quick --out {args.out})"
            )
        try:
            rows = read_csv(csv_path)
        except (ValueError, KeyError) as e:
            ap.error(f"--replot: {csv_path} is not a gains.csv of this benchmark ({type(e).__name__}: {e})")
        if not rows or not set(COLUMNS) <= set(rows[0]):
            ap.error(f"--replot: {csv_path} has no runs, or not the columns of this benchmark")
        meta_path = args.out / "meta.json"
        meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
        print(report(args.out, rows, meta, plots=not args.no_plots).split("## One factor")[0])
        return 0
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    workers = max(1, args.workers if args.workers is not None else cpus)
    configs, groups = design(args.quick, args.seeds)
    if args.limit is not None:
        configs = configs[: args.limit]
    args.out.mkdir(parents=True, exist_ok=True)
    print(
        f"gains: {len(configs)} runs on {'Ray at ' + args.ray if args.ray else f'{workers} local worker(s)'}"
        f" → {args.out}",
        flush=True,
    )
    t0 = time.perf_counter()
    if args.ray:
        try:
            rows = run_ray(configs, args.ray, workers if args.ray == "local" else None, progress=not args.no_progress)
        except RuntimeError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    else:
        rows = run_local(configs, workers, progress=not args.no_progress)
    sweep_s = time.perf_counter() - t0
    for r, c in zip(rows, configs, strict=True):
        r["groups"] = groups[c]
    write_csv(rows, args.out / "gains.csv")
    cmd = " ".join(["python"] + sys.argv) if argv is None else " ".join(["dlrhit-gym", "bench", "gains", *argv])
    meta = {
        "command": cmd,
        "argv": list(sys.argv[1:] if argv is None else argv),
        "runs": len(rows),
        "workers": workers if not args.ray or args.ray == "local" else "cluster",
        "ray": args.ray,
        "machine": f"{platform.machine()} {os.cpu_count()} CPUs, Python {platform.python_version()}",
        "sweep_time_s": sweep_s,
    }
    text = report(args.out, rows, meta, plots=not args.no_plots)
    meta["wall_time_s"] = time.perf_counter() - t0
    (args.out / "meta.json").write_text(json.dumps(meta, indent=2))
    n_bad = sum(r["unstable"] for r in rows)
    print(text.split("## One factor")[0])
    print(f"{len(rows)} runs ({n_bad} unstable) in {meta['wall_time_s']:.0f} s; results in {args.out.resolve()}")
    return 0


if __name__ == "__main__":
    # as a script: import the package's copy so that worker processes unpickle functions by package path
    from dlrhit_gym.benchmarks.gains import main as _main

    raise SystemExit(_main())
