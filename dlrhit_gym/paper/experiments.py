"""The paper's experiments on the simulated hand: ``dlrhit-gym reproduce`` and ``dlrhit-gym identify``.

* Fig. 3 — one finger follows a desired trajectory into a rigid wall met at Δx = 0.011 m.
* Fig. 4 — an external force pushes the fingertip away and is released; static error at the true
  fingertip, with and without friction compensation.
* Friction identification (30) from an excitation run, against the plant's true parameters.
* Observer — EKF (31)–(37) velocity against truth and against finite differences; friction estimates.
"""

from __future__ import annotations

import dataclasses
import json
import time
import warnings
from pathlib import Path

import numpy as np

from ..figures import pyplot, save
from ..sim.friction import FrictionParams, identify, save_friction_params
from ..sim.hand import Hand, Trace
from ..sim.kinematics import L_INV, joint_compliance
from ..sim.mjcf import MOTORS
from ..sim.params import DISTAL_MAP
from ..sim.stability import StabilityWarning

PUSH_FORCE = 1.5  # N, Fig. 4 disturbance
STIFFNESS = 500.0  # N/m, Cartesian stiffness of the experiments (the paper's range 100–1000)


def _smooth_step(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile 0 → 1 on s ∈ [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def _concat(traces: list[Trace]) -> Trace:
    return Trace(*(np.concatenate([getattr(t, f.name) for t in traces]) for f in dataclasses.fields(Trace)))


def series_stiffness_force(hand: Hand, f: int, normal: np.ndarray, penetration: float, stiffness: float) -> float:
    """Normal force predicted for an x_d ``penetration`` beyond a rigid surface: the commanded K_x in series
    with the transmission springs seen at the fingertip, ``(K_x⁻¹ + J (LᵀKL)⁻¹ Jᵀ)⁻¹`` (stuck contact)."""
    q4 = hand.joint_positions()[f]
    J = hand.chains.tip_jacobian(f, q4) @ DISTAL_MAP
    compliance = np.eye(3) / stiffness + J @ joint_compliance(hand.params.drive.stiffness) @ J.T
    return float(normal @ np.linalg.solve(compliance, normal) * penetration)


def wall_contact(
    seed: int = 0,
    stiffness: float = STIFFNESS,
    penetration: float = 0.004,
    friction_compensation: bool = True,
    friction_params=None,
) -> dict:
    """Fig. 3: x_d moves toward the wall (met at Δx = 0.011 m), presses ``penetration`` beyond it, retracts.
    ``friction_params``: the controller's motor model (:class:`~dlrhit_gym.Hand`), e.g. identified ones."""
    hand = Hand(
        scene="wall",
        fingers=("index",),
        seed=seed,
        friction_compensation=friction_compensation,
        friction_params=friction_params,
    )
    n, x0 = hand.surface.normal, hand.target[0]
    gap = float(n @ (x0 - hand.surface.point))
    depth = gap + penetration
    hand.set_target(x0[None], stiffness=[[stiffness] * 3])
    traces, forces = [], []
    step = 0.01
    phases = [(1.0, 0.0, 1.0), (1.5, 1.0, 1.0), (1.0, 1.0, 0.0), (0.5, 0.0, 0.0)]  # (duration, from, to)
    for duration, a, b in phases:
        for k in range(int(round(duration / step))):
            s = a + (b - a) * _smooth_step(np.array((k + 1) * step / duration))
            hand.set_target((x0 - n * depth * s)[None])
            traces.append(hand.run(step, record=True))
            forces.append(np.repeat(hand.tip_force()[None], len(traces[-1].time), axis=0))
        if b == 1.0 and a == 1.0:
            predicted = series_stiffness_force(hand, 0, n, penetration, stiffness)
            steady = float(n @ hand.tip_force()[0])
            d = hand.data
            sink = -float(np.min(d.contact.dist[: d.ncon])) if d.ncon else 0.0  # into the wall (MuJoCo's distance)
    tr = _concat(traces)
    force = np.concatenate(forces)[:, 0] @ n
    pos = (tr.tip[:, 0] - hand.surface.point) @ n
    target = (tr.target[:, 0] - hand.surface.point) @ n
    contact = np.flatnonzero(force > 0.05)
    return {
        "time": tr.time,
        "tip_normal": pos,
        "target_normal": target,
        "force_normal": force,
        "gap_m": gap,
        "penetration_m": penetration,
        "stiffness": stiffness,
        "contact_time_s": float(tr.time[contact[0]]) if contact.size else None,
        "steady_force_n": steady,
        "wall_penetration_m": sink,
        "predicted_force_n": predicted,
        "commanded_force_n": stiffness * penetration,
        "peak_force_n": float(force.max()),
    }


def push_and_release(
    seed: int = 0,
    friction_compensation: bool = True,
    observer: str = "ekf",
    force: float = PUSH_FORCE,
    hold: float = 0.5,
    settle: float = 1.5,
    friction_params=None,
) -> dict:
    """Fig. 4: push the fingertip with ``force`` along ±x, ±y, ±z for ``hold`` s, release, wait ``settle`` s.

    Returns the static error |x − x_d| per axis at the true fingertip after each release (mean of the
    last 0.1 s), its maximum over the six pushes, and the trace of the first push.  ``friction_params``:
    the controller's motor model (:class:`~dlrhit_gym.Hand`), e.g. identified ones.
    """
    hand = Hand(
        scene="free",
        fingers=("index",),
        seed=seed,
        friction_compensation=friction_compensation,
        observer=observer,
        friction_params=friction_params,
    )
    hand.set_target(hand.target, stiffness=[[STIFFNESS] * 3])
    hand.run(0.2)
    x_d = hand.target[0]
    errors, first = [], None
    for axis in range(3):
        for sign in (1.0, -1.0):
            f = np.zeros(3)
            f[axis] = sign * force
            pushed = hand.apply_tip_force(f[None], hold, record=True)
            released = hand.run(settle, record=True)
            tail = released.tip[-int(0.1 * hand.control_hz) :, 0]
            errors.append(np.abs(tail.mean(axis=0) - x_d))
            if first is None:
                first = (_concat([pushed, released]), f)
    errors = np.array(errors)
    tr, f = first
    return {
        "static_error_mm": errors * 1e3,
        "max_static_error_mm": errors.max(axis=0) * 1e3,
        "time": tr.time - tr.time[0],
        "error_mm": (tr.tip[:, 0] - x_d) * 1e3,
        "push": f,
        "hold_s": hold,
    }


def press_into_wall(hand: Hand, stiffness: float, penetration: float, settle: float = 0.5) -> np.ndarray:
    """Move x_d of finger 0 from its rest point to ``penetration`` beyond the wall in 0.5 s, with K_x =
    ``stiffness`` on every axis, then hold for ``settle`` s; returns the wall normal (toward the finger)."""
    n, x0 = hand.surface.normal, hand.target[0]
    gap = float(n @ (x0 - hand.surface.point))
    hand.set_target(x0[None], stiffness=[[stiffness] * 3])
    for s in np.linspace(0, 1, 50):
        hand.set_target((x0 - n * (gap + penetration) * s)[None])
        hand.run(0.01)
    hand.run(settle)
    return n


FELT_STIFFNESS = (50.0, 100.0, 200.0, 300.0, 500.0, 1000.0, 1500.0, 2000.0)
"""K_x [N/m] of the felt-stiffness sweep (the action space's range)."""


def pad_point_and_normal(hand: Hand, f: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The pad point (tip site) of finger ``f`` and the outward normal of the fingertip capsule there (world)."""
    m, d = hand.model, hand.data
    site = hand.index.tip_site[f]
    body = m.site_bodyid[site]
    R, origin, pad = d.xmat[body].reshape(3, 3), d.xpos[body], d.site_xpos[site].copy()
    along = np.clip(R[:, 0] @ (pad - origin), 0.0, hand.params.geometry.distal_length)  # capsule axis: local x
    out = pad - (origin + along * R[:, 0])
    return pad, out / np.linalg.norm(out)


def felt_stiffness(
    stiffnesses=FELT_STIFFNESS,
    seed: int = 0,
    penetration: float = 0.006,
    max_force: float = 6.0,
    params=None,
    perfect_sensors=None,
) -> dict:
    """Against a rigid wall with x_d ``penetration`` beyond it (less where K_x times that would exceed
    ``max_force``: near 10 N the middle motor saturates): the stiffness the fingertip feels,
    F_n / ((x_tip − x_d)·n), over the commanded K_x, without ("plain") and with ``stiffness_compensation``,
    and the series-spring model of the plain one, n·(K_x⁻¹ + J C Jᵀ)⁻¹·n / K_x at the final posture.

    The felt stiffness is that of the pad point x_tip, so the wall is turned to face the pad where it
    touches: a first compensated press into the Fig. 3 wall finds the contact posture, and the wall is put
    through the pad point there, normal to the capsule.  (On the Fig. 3 wall itself the finger rolls about
    15° on the way, the contact lands 1.8 mm from the pad point, and the lever of that offset lowers F_n by
    about 5 %.)  6 mm of x_d beyond the wall presses with 1.8 N at 300 N/m: the motors' Coulomb friction,
    which holds up to about ±0.15 N at rest, then moves the ratio by a few per cent, not by 15 %."""
    out = {"stiffness": list(stiffnesses), "plain": [], "compensated": [], "series": []}

    def press(K, depth, compensation, wall=None):
        with warnings.catch_warnings():  # the sweep crosses the benchmarked region on purpose
            warnings.simplefilter("ignore", StabilityWarning)
            hand = Hand(
                scene="wall",
                fingers=("index",),
                seed=seed,
                params=params,
                perfect_sensors=perfect_sensors,
                stiffness_compensation=compensation,
            )
            if wall is not None:
                hand.set_surface(*wall)
            return hand, press_into_wall(hand, K, depth)

    for K in stiffnesses:
        depth = min(penetration, max_force / K)
        pad, normal = pad_point_and_normal(press(K, depth, True)[0])
        for key, compensation in (("plain", False), ("compensated", True)):
            hand, n = press(K, depth, compensation, (pad, -normal))
            felt_depth = float((hand.tip_position()[0] - hand.target[0]) @ n)
            out[key].append(float(hand.tip_force()[0] @ n) / (K * felt_depth))
        J = hand.chains.tip_jacobian(0, DISTAL_MAP @ L_INV @ hand.encoder_positions()[0]) @ DISTAL_MAP
        S = J @ joint_compliance(hand.params.drive.stiffness) @ J.T
        out["series"].append(float(n @ np.linalg.inv(np.eye(3) / K + S) @ n) / K)
    return out


def excitation(
    seed: int = 0,
    duration: float = 4.0,
    fingers=("index",),
    observer: str = "ekf",
    friction_params: list[FrictionParams] | None = None,
) -> tuple[Hand, Trace]:
    """Drive every motor along its own multi-sine through the motor-position PD (joint_position mode)."""
    hand = Hand(scene="free", fingers=fingers, seed=seed, observer=observer, friction_params=friction_params)
    theta0 = hand.motor_positions()
    t = np.arange(0.0, duration, 0.002)
    rng = np.random.default_rng(seed)
    # amplitudes keep the links inside their limits (abduction = (θ_b − θ_a)/2 stays within ±15°)
    amp = np.array([0.25, 0.15, 0.15])
    freqs = np.array([1.3, 2.9, 4.7, 7.1])
    phases = rng.uniform(0, 2 * np.pi, size=(len(fingers), 3, freqs.size))
    traces = []
    for k, tk in enumerate(t):
        ramp = min(1.0, tk / 0.3)
        wave = np.sin(2 * np.pi * freqs * tk + phases).sum(axis=-1) / freqs.size
        hand.set_motor_position_target(
            theta0 + ramp * amp * wave, kp=[[3.0] * 3] * len(fingers), kd=[[0.03] * 3] * len(fingers)
        )
        traces.append(hand.run(t[1] if k == 0 else t[k] - t[k - 1], record=True))
    return hand, _concat(traces)


def identify_motors(hand: Hand, trace: Trace, use_true_velocity: bool = False) -> list[FrictionParams]:
    """Identify (30) for every motor of a trace: net drive torque τ_m − τ_s from the command and the torque
    sensor, velocity from central differences of the encoder (or the true velocity, to show the method's
    own accuracy)."""
    dt = hand.dt
    res = 0.0 if hand.params.sensors.perfect else hand.params.sensors.encoder_resolution
    out = []
    for f in range(hand.n):
        for m in range(3):
            tau = trace.motor_torque[:, f, m] - trace.joint_torque[:, f, m]
            if use_true_velocity:
                out.append(identify(trace.velocity[:, f, m], tau, dt))
            else:
                theta = trace.encoder[:, f, m]
                v = (theta[2:] - theta[:-2]) / (2 * dt)
                out.append(identify(v, tau[1:-1], dt, velocity_noise_var=res**2 / (24 * dt**2)))
    return out


def true_friction(hand: Hand) -> list[FrictionParams]:
    """The plant's friction parameters (what identification should recover), per motor."""
    m, ix = hand.model, hand.index
    return [FrictionParams(m.dof_armature[d], m.dof_damping[d], m.dof_frictionloss[d]) for d in ix.motor_dof.ravel()]


def observer_comparison(seed: int = 0, duration: float = 4.0) -> dict:
    """EKF velocity against the truth and against finite differences of the encoder (RMSE), and the EKF's
    friction estimates converging from priors 50 % off."""
    probe = Hand(scene="free", fingers=("index",))
    wrong = [dataclasses.replace(p, viscous=0.5 * p.viscous, coulomb=0.5 * p.coulomb) for p in true_friction(probe)]
    hand, tr = excitation(seed=seed, duration=duration, friction_params=wrong)
    fd = np.diff(tr.encoder, axis=0) / hand.dt
    v = tr.velocity
    skip = int(0.5 * hand.control_hz)  # after the EKF's start-up transient
    rmse_ekf = np.sqrt(np.mean((tr.velocity_estimate[skip:] - v[skip:]) ** 2))
    rmse_fd = np.sqrt(np.mean((fd[skip - 1 :] - v[skip:]) ** 2))
    truth = true_friction(hand)
    return {
        "time": tr.time,
        "velocity": v[:, 0],
        "velocity_ekf": tr.velocity_estimate[:, 0],
        "velocity_fd": np.vstack([fd[:1], fd])[:, 0],
        "viscous_ekf": tr.viscous_estimate[:, 0],
        "coulomb_ekf": tr.coulomb_estimate[:, 0],
        "rmse_ekf": float(rmse_ekf),
        "rmse_fd": float(rmse_fd),
        "true_viscous": [p.viscous for p in truth],
        "true_coulomb": [p.coulomb for p in truth],
        "final_viscous": tr.viscous_estimate[-1, 0].tolist(),
        "final_coulomb": tr.coulomb_estimate[-1, 0].tolist(),
    }


def _table(rows: list[tuple[str, str, str]]) -> str:
    w = [max(len(r[i]) for r in rows) for i in range(3)]
    lines = [" | ".join(c.ljust(w[i]) for i, c in enumerate(r)) for r in rows]
    lines.insert(1, "-+-".join("-" * x for x in w))
    return "\n".join(lines)


def markdown_table(header: tuple[str, ...], rows: list[tuple[str, ...]], align: str | None = None) -> str:
    """An aligned markdown table (pipes between the columns); ``align`` has one ``l`` or ``r`` per column."""
    align = align or "l" * len(header)
    widths = [max(len(str(r[i])) for r in (header, *rows)) for i in range(len(header))]
    columns = list(zip(widths, align, strict=True))

    def line(cells) -> str:
        padded = (str(c).rjust(w) if a == "r" else str(c).ljust(w) for c, (w, a) in zip(cells, columns, strict=True))
        return "| " + " | ".join(padded) + " |"

    rule = "|" + "|".join("-" * (w + 1) + (":" if a == "r" else "-") for w, a in columns) + "|"
    return "\n".join([line(header), rule, *(line(r) for r in rows)])


def _plots(out: Path, wall: dict, push: dict, push_off: dict, ident: dict, obs: dict, felt: dict) -> list[str]:
    plt = pyplot()

    files = []
    fig, ax = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    ax[0].plot(wall["time"], wall["target_normal"] * 1e3, "r", label="x_d (virtual equilibrium)")
    ax[0].plot(wall["time"], wall["tip_normal"] * 1e3, "k", label="fingertip (true)")
    ax[0].axhline(0.0, color="0.5", ls=":", label="wall surface")
    ax[0].set_ylabel("distance from wall [mm]")
    ax[0].legend(fontsize=8)
    ax[0].set_title(
        f"Fig. 3 — tracking into a rigid wall at Δx = {wall['gap_m'] * 1e3:.1f} mm, K = {wall['stiffness']:.0f} N/m"
    )
    ax[1].plot(wall["time"], wall["force_normal"], "k", label="contact force (true)")
    ax[1].axhline(wall["predicted_force_n"], color="b", ls="--", label="K_x in series with the joint springs")
    ax[1].axhline(wall["commanded_force_n"], color="r", ls=":", label="K_x · penetration")
    ax[1].set_xlabel("time [s]")
    ax[1].set_ylabel("normal force [N]")
    ax[1].legend(fontsize=8)
    save(fig, out, "fig3_wall_contact.png", files, dpi=120)

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for k, lab in enumerate("xyz"):
        ax[0].plot(push["time"], push["error_mm"][:, k], label=f"{lab} (compensation on)")
        ax[0].plot(push_off["time"], push_off["error_mm"][:, k], ls="--", label=f"{lab} (off)")
    ax[0].axvline(push["hold_s"], color="0.5", ls=":")
    ax[0].set_xlabel("time [s] (force released at the dotted line)")
    ax[0].set_ylabel("x − x_d at the true fingertip [mm]")
    ax[0].set_title(f"Fig. 4 — push {np.abs(push['push']).max():.1f} N along x, release")
    ax[0].legend(fontsize=7)
    idx = np.arange(3)
    ax[1].bar(idx - 0.2, push["max_static_error_mm"], 0.4, label="friction compensation on")
    ax[1].bar(idx + 0.2, push_off["max_static_error_mm"], 0.4, label="off")
    ax[1].axhline(0.2, color="r", ls=":", label="paper: < 0.2 mm")
    ax[1].set_xticks(idx, ["x", "y", "z"])
    ax[1].set_ylabel("max static error over 6 pushes [mm]")
    ax[1].legend(fontsize=8)
    save(fig, out, "fig4_push_release.png", files, dpi=120)

    fig, ax = plt.subplots(1, 3, figsize=(11, 3.5))
    for k, (key, lab) in enumerate((("inertia", "B [kg·m²]"), ("viscous", "β [N·m·s/rad]"), ("coulomb", "α [N·m]"))):
        true = [p[key] for p in ident["true"]]
        ax[k].bar(np.arange(len(true)) - 0.2, true, 0.4, label="true")
        ax[k].bar(np.arange(len(true)) + 0.2, [p[key] for p in ident["identified"]], 0.4, label="identified")
        ax[k].set_xticks(range(len(true)), ident["motors"], rotation=30, fontsize=7)
        ax[k].set_title(lab)
    ax[0].legend(fontsize=8)
    fig.suptitle("Friction identification (30) from encoder differences and torque sensors")
    save(fig, out, "friction_identification.png", files, dpi=120)

    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    sel = slice(int(1.0 / (obs["time"][1] - obs["time"][0])), int(1.2 / (obs["time"][1] - obs["time"][0])))
    t = obs["time"]
    ax[0].plot(t[sel], obs["velocity_fd"][sel, 0], color="0.7", label=f"finite differences (RMSE {obs['rmse_fd']:.3f})")
    ax[0].plot(t[sel], obs["velocity_ekf"][sel, 0], "b", label=f"EKF (RMSE {obs['rmse_ekf']:.3f})")
    ax[0].plot(t[sel], obs["velocity"][sel, 0], "k--", label="true")
    ax[0].set_ylabel("motor velocity [rad/s]")
    ax[0].legend(fontsize=8)
    ax[0].set_title("Observer: EKF (31)–(37) against finite differences of the quantized encoder")
    for m in range(3):
        ax[1].plot(t, obs["viscous_ekf"][:, m], label=f"motor {MOTORS[m]}")
        ax[2].plot(t, obs["coulomb_ekf"][:, m])
    ax[1].axhline(obs["true_viscous"][0], color="k", ls="--", label="true")
    ax[2].axhline(obs["true_coulomb"][0], color="k", ls="--")
    ax[1].set_ylabel("b̂ [N·m·s/rad]")
    ax[2].set_ylabel("ĉ [N·m]")
    ax[2].set_xlabel("time [s]")
    ax[1].legend(fontsize=7, ncol=4)
    save(fig, out, "observer.png", files, dpi=120)

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogx(felt["stiffness"], felt["plain"], "o-", label="the paper's law (springs in series)")
    ax.semilogx(felt["stiffness"], felt["compensated"], "s-", label="stiffness_compensation=True")
    ax.semilogx(felt["stiffness"], felt["series"], "k:", label="series-spring model of the paper's law")
    ax.axhline(1.0, color="k", ls="--", lw=0.8)
    ax.axhspan(0.95, 1.05, color="g", alpha=0.1)
    ax.set_xlabel("commanded K_x [N/m]")
    ax.set_ylabel("felt / commanded stiffness")
    ax.set_title(
        "Felt stiffness, rigid wall facing the pad, x_d 6 mm beyond (at most 6 N)\n"
        "below 200 N/m the motors' friction decides",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    save(fig, out, "felt_stiffness.png", files, dpi=120)
    return files


def run_identification(fingers=("index",), duration: float = 4.0, seed: int = 0) -> dict:
    """Excite, identify every motor from sensor data, and compare with the plant's true parameters."""
    hand, tr = excitation(seed=seed, duration=duration, fingers=fingers, observer="fd")
    ident = identify_motors(hand, tr)
    truth = true_friction(hand)
    motors = [f"{f}_{m}" for f in hand.fingers for m in MOTORS]
    rel = {
        k: [abs(getattr(i, k) / getattr(t, k) - 1) for i, t in zip(ident, truth, strict=True)]
        for k in ("inertia", "viscous", "coulomb")
    }
    return {
        "motors": motors,
        "identified": [dataclasses.asdict(p) for p in ident],
        "true": [dataclasses.asdict(p) for p in truth],
        "max_relative_error": {k: max(v) for k, v in rel.items()},
    }


def identify_cli(fingers, duration: float = 4.0, seed: int = 0, as_json: bool = False, out=None) -> dict:
    """``dlrhit-gym identify``: print identified against true friction parameters per motor; with ``out`` also
    write the identified ones where ``Hand(friction_params=out)`` and the envs' ``friction_params`` read them."""
    res = run_identification(tuple(fingers), duration, seed)
    header = ("motor", "B id [kg·m²]", "B true", "β id [N·m·s/rad]", "β true", "α id [N·m]", "α true")
    rows = [
        (name, *(f"{x[k]:.4g}" for k in ("inertia", "viscous", "coulomb") for x in (i, t)))
        for name, i, t in zip(res["motors"], res["identified"], res["true"], strict=True)
    ]
    print(markdown_table(header, rows, align="l" + "r" * (len(header) - 1)))
    err = res["max_relative_error"]
    print(f"max relative error: B {err['inertia']:.1%}, β {err['viscous']:.1%}, α {err['coulomb']:.1%}")
    if out is not None:
        motors = {name: FrictionParams(**p) for name, p in zip(res["motors"], res["identified"], strict=True)}
        path = save_friction_params(
            out, motors, duration_s=duration, seed=seed, true=dict(zip(res["motors"], res["true"], strict=True))
        )
        print(f"identified parameters in {path}")
    if as_json:
        print(json.dumps(res))
    return res


def reproduce(out: Path, seed: int = 0) -> dict:
    """``dlrhit-gym reproduce``: all experiments; PNG figures, ``summary.json`` and a printed table in ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    wall = wall_contact(seed=seed)
    push = push_and_release(seed=seed, friction_compensation=True)
    push_off = push_and_release(seed=seed, friction_compensation=False)
    push_fd = push_and_release(seed=seed, friction_compensation=True, observer="fd")
    ident = run_identification(seed=seed)
    identified = [FrictionParams(**p) for p in ident["identified"]]
    wall_id = wall_contact(seed=seed, friction_params=identified)
    push_id = push_and_release(seed=seed, friction_compensation=True, friction_params=identified)
    obs = observer_comparison(seed=seed)
    felt = felt_stiffness(seed=seed)
    files = _plots(out, wall, push, push_off, ident, obs, felt)
    summary = {
        "fig3_wall": {
            k: wall[k]
            for k in (
                "gap_m",
                "penetration_m",
                "stiffness",
                "contact_time_s",
                "steady_force_n",
                "wall_penetration_m",
                "predicted_force_n",
                "commanded_force_n",
                "peak_force_n",
            )
        },
        "felt_stiffness": felt,
        "identified_in_the_loop": {
            "steady_force_n": wall_id["steady_force_n"],
            "max_static_error_mm": push_id["max_static_error_mm"].tolist(),
        },
        "fig4_static_error_mm": {
            "friction_compensation_ekf": push["max_static_error_mm"].tolist(),
            "friction_compensation_fd": push_fd["max_static_error_mm"].tolist(),
            "no_compensation": push_off["max_static_error_mm"].tolist(),
            "paper_bound_mm": 0.2,
        },
        "friction_identification": ident,
        "observer": {
            k: obs[k] for k in ("rmse_ekf", "rmse_fd", "true_viscous", "true_coulomb", "final_viscous", "final_coulomb")
        },
        "figures": files,
        "wall_time_s": time.perf_counter() - t0,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    e = ident["max_relative_error"]
    fmt = "{:.3f} / {:.3f} / {:.3f}".format
    rows = [
        ("experiment", "measured", "reference"),
        (
            "Fig. 3 contact at Δx",
            f"{wall['gap_m'] * 1e3:.1f} mm (touch at t = {wall['contact_time_s']:.2f} s)",
            "0.011 m",
        ),
        (
            "Fig. 3 steady force",
            f"{wall['steady_force_n']:.2f} N",
            f"{wall['predicted_force_n']:.2f} N series model, {wall['commanded_force_n']:.2f} N = K·p",
        ),
        (
            "Fig. 3 fingertip sunk into the wall",
            f"{wall['wall_penetration_m'] * 1e3:.3f} mm at {wall['steady_force_n']:.2f} N",
            "< 0.05 mm at 2 N (rigid)",
        ),
        ("Fig. 4 static error x/y/z, EKF + comp.", fmt(*push["max_static_error_mm"]) + " mm", "< 0.2 mm (paper)"),
        (
            "the same, identified B, β, α",
            fmt(*push_id["max_static_error_mm"]) + " mm",
            "the row above (true parameters)",
        ),
        ("Fig. 3 steady force, identified B, β, α", f"{wall_id['steady_force_n']:.2f} N", "the true-parameter force"),
        ("Fig. 4 static error x/y/z, FD + comp.", fmt(*push_fd["max_static_error_mm"]) + " mm", "< 0.2 mm (paper)"),
        ("Fig. 4 static error x/y/z, no comp.", fmt(*push_off["max_static_error_mm"]) + " mm", "-"),
        ("identification max rel. error B/β/α", f"{e['inertia']:.1%} / {e['viscous']:.1%} / {e['coulomb']:.1%}", "-"),
        ("velocity RMSE EKF / FD", f"{obs['rmse_ekf']:.4f} / {obs['rmse_fd']:.4f} rad/s", "EKF well below FD"),
        (
            "felt/commanded K at 300, 1000 N/m",
            "{:.2f}, {:.2f}; compensated {:.2f}, {:.2f}".format(
                *(felt[k][felt["stiffness"].index(K)] for k in ("plain", "compensated") for K in (300.0, 1000.0))
            ),
            "1 (compensated)",
        ),
    ]
    print(_table(rows))
    print(f"figures and summary.json in {out.resolve()} ({summary['wall_time_s']:.0f} s)")
    return summary
