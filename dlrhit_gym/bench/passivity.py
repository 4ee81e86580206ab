"""Energy audit of the impedance controller (``dlrhit-gym bench passivity``, issue 43 part 1).

Per control tick it evaluates the storage function of the paper's (24) on the TRUE plant state

    V = ½ q̇ᵀ M(q) q̇                link kinetic energy (MuJoCo's mass matrix, link block)
      + ½ θ̇ᵀ B_θ θ̇                 motor kinetic energy as the torque loop (7)–(9) shapes it (B_θ = ratio · B)
      + ½ Σ k (θ − L q)²            the harmonic-drive springs, the differential base's two included
      + V_g(q) − V_ḡ(θ)             gravity and its compensation ḡ(θ) (below)
      + ½ eᵀ K_x e,  e = x_d − x(q̄(θ))   the Cartesian spring of (24) on motor positions

**Gravity belongs in V.**  The controller adds ḡ(θ) = L⁻ᵀ Sᵀ g(S q̄(θ)), q̄(θ) the link posture in static
equilibrium with the motors.  ḡ is the gradient of V_ḡ(θ) = V_g(S q̄) + ½ (θ − L q̄)ᵀ K (θ − L q̄) (the bracket
of the chain rule vanishes at the equilibrium), so V_g(q) − V_ḡ(θ) is the potential that makes (24) a storage
function with gravity on; leaving it out would book the links' fall and its compensation as controller energy.

The port power: the applied fingertip force and every MuJoCo contact force times the velocity of its point (the
generalised force ``Jᵀ f`` of the step's start times the velocity the step ends with, as MuJoCo integrates).

The energy the controller adds, ``E_added = ΔV − W_ext``, is split exactly per tick: when the in-loop filters
move K_x and x_d (the state does not move), V jumps by ``W_K = ½ eᵀ ΔK_x e`` (at the old x_d) plus ``W_xd``
(the rest of the jump, ≈ ∫ eᵀ K_x ẋ_d dt).  ξ does not enter V: a change of ξ changes only the damping D_x,
whose dissipation is reported.  In continuous time and without latency the rest of the balance is

    E_added − W_K − W_xd = −D_damp − D_fric − D_link,

with ``D_damp = ∫ ẋᵀ D_x ẋ`` (the damping design at the true velocity ẋ = J_θ θ̇), ``D_fric`` what the motors'
friction takes from the shaped motors, ``(B_θ/B) ∫ θ̇ᵀ (τ_f − τ̂_f)`` (negative where the compensation τ̂_f
overshoots) and ``D_link`` the link bearings.  ``made = E_added − W_K − W_xd + D_damp + D_fric + D_link`` is
what latency, sampling and the observer create beyond that passive balance: the energy that is *made*.

    python benchmarks/passivity.py [--quick] [--out DIR] [--no-envs]
    dlrhit-gym bench passivity [--quick] [--out DIR] [--no-envs]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import itertools
import math
import sys
import time
import warnings
from pathlib import Path

import mujoco
import numpy as np

from ..paper.experiments import markdown_table
from ..sim.friction import friction_torque
from ..sim.hand import Hand
from ..sim.kinematics import L_INV, finger_fk, fold_distal, gravity_equilibrium_step, joint_compliance, point_jacobian
from ..sim.params import COUPLING, HandParams
from ..sim.stability import StabilityWarning

SCENARIOS = ("free", "wall", "push_release", "stiffen")
"""free: a 4 mm step of x_d in free space; wall: x_d 3 mm beyond the wall; push_release: a 1 N tip force
for 0.15 s, then let go; stiffen: pressing the wall at 50 N/m, then K_x raised to the run's K."""
STIFFNESS_RANGE = (50.0, 2000.0)  # N/m, the envs' action range of K_x
DAMPING_RANGE = (0.3, 1.5)  # the envs' range of ξ
LATENCIES = (0, 1, 2)
GRID_STIFFNESS = (50.0, 200.0, 500.0, 1000.0, 2000.0)
GRID_DAMPING = (0.3, 0.7, 1.5)
TERMS = ("dV", "W_ext", "E_added", "W_K", "W_xd", "D_damp", "D_fric", "D_link", "made")
STEP, PENETRATION, PUSH, SOFT = 0.004, 0.003, 1.0, 50.0  # m, m, N, N/m


def _controller_gains(hand: Hand) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The gains acting now inside the 5 kHz loop (after its first-order filters): K_x (n,3,3), x_d (n,3) and
    the damping design D_x (n,3,3).  The Hand shows only the commands (``motor_side_stiffness``, ``target``),
    so these are read from its state arrays, in this one place."""
    return hand._Kx, hand._xd, hand._D


class EnergyMeter:
    """Per-tick energy accounting of a :class:`~dlrhit_gym.Hand` (every finger).  Drive the hand through
    :meth:`run` (or :meth:`wrap` an env's hand); ``totals`` holds the integrals [J] of :data:`TERMS` since the
    meter was made, ``history`` V and E_added per tick (with ``keep_history``)."""

    def __init__(self, hand: Hand, keep_history: bool = False):
        self.hand = hand
        m, ix = hand.model, hand.index
        self.h = hand.dt
        self._lmask = ix.link_dof.ravel()
        self._mdof = ix.motor_dof.ravel()
        self._b_theta = hand.params.controller.inertia_scale * np.array([fp.inertia for fp in hand.friction_params])
        self._b_ratio = self._b_theta / np.array([fp.inertia for fp in hand.friction_params])
        self._k_plant = np.asarray(m.tendon_stiffness[ix.tendon], float)  # (n,3)
        self._k_ctrl = np.asarray(hand.params.drive.stiffness, float)
        self._compliance = np.array([joint_compliance(self._k_ctrl)] * hand.n)
        self._damp_motor = m.dof_damping[self._mdof]
        self._damp_link = m.dof_damping[self._lmask]
        self._ch = hand.chains.compiled()
        self._qbar = np.array([L_INV @ th for th in hand.motor_positions()])
        self._M = np.zeros((m.nv, m.nv))
        self._jp, self._jq = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        self._work = (np.empty((3, 3, 3)), np.empty((3, 3)), np.empty((4, 3)), np.empty((3, 3)), np.empty(3))
        self.totals = dict.fromkeys(TERMS, 0.0)
        self.totals["sat_ticks"] = 0  # ticks with a motor torque at its limit (the torque loop's shaping broken)
        self._act = ix.actuator.ravel()
        self._ctrl_hi = np.abs(m.actuator_ctrlrange[self._act]).min(axis=1) * (1 - 1e-9)
        self.keep_history = keep_history
        self.history: list[tuple[float, float, float]] = []
        self.force = np.zeros((hand.n, 3))  # the applied fingertip force of the coming ticks
        self._start()

    # ---------------------------------------------------------------- storage function
    def _fk(self, f: int, q4: np.ndarray):
        R, P, A, C, x = self._work
        finger_fk(q4, self._ch, f, R, P, A, C, x)
        return P, A, C, x

    def _gravity_potential(self, f: int, C: np.ndarray) -> float:
        return -float(self._ch.mass[f] @ (C @ self._ch.gravity))

    def _qbar_of(self, f: int, theta: np.ndarray) -> np.ndarray:
        """q̄(θ) of finger f, the fixed point iterated to 1e-13 rad from the last tick's (warm start)."""
        q4, g = np.empty(4), np.empty((self.hand.n, 4))
        for _ in range(20):
            old = self._qbar[f].copy()
            fold_distal(self._qbar, f, q4)
            P, A, C, _ = self._fk(f, q4)
            g[f] = self._holding(f, P, A, C)
            gravity_equilibrium_step(theta, g, self._compliance, L_INV, self._qbar, f)
            if np.max(np.abs(self._qbar[f] - old)) < 1e-13:
                break
        return self._qbar[f]

    def _holding(self, f: int, P, A, C) -> np.ndarray:
        """g(q) (4,) = −Σ m J_cᵀ g of the chains (the controller's gravity model)."""
        Jc = np.empty((3, 3, 4))
        for link in range(3):
            point_jacobian(C[link, 0], C[link, 1], C[link, 2], link, A, P, Jc, link)
        return -np.einsum("l,lij,i->j", self._ch.mass[f], Jc, self._ch.gravity)

    def storage(self) -> tuple[float, np.ndarray, np.ndarray]:
        """V of the current state with the filtered gains, x(q̄(θ)) (n,3) and J_θ (n,3,3) at q̄."""
        hand, m, d, ix = self.hand, self.hand.model, self.hand.data, self.hand.index
        mujoco.mj_fullM(m, d, self._M)
        ql = d.qvel[self._lmask]
        v = 0.5 * ql @ self._M[np.ix_(self._lmask, self._lmask)] @ ql
        thd = d.qvel[self._mdof]
        v += 0.5 * float(thd @ (self._b_theta * thd))
        K, xd, _ = _controller_gains(hand)
        xs, Js = np.empty((hand.n, 3)), np.empty((hand.n, 3, 3))
        for f in range(hand.n):
            q4 = d.qpos[ix.link_qpos[f]].copy()
            th = d.qpos[ix.motor_qpos[f]].copy()
            defl = th - COUPLING @ q4[:3]
            v += 0.5 * float(defl @ (self._k_plant[f] * defl))
            v += self._gravity_potential(f, self._fk(f, q4)[2])
            qb = self._qbar_of(f, np.concatenate([np.zeros(3 * f), th]))
            q4b = np.array([qb[0], qb[1], qb[2], qb[2]])
            P, A, C, x = self._fk(f, q4b)
            dbar = th - COUPLING @ qb
            v -= self._gravity_potential(f, C) + 0.5 * float(dbar @ (self._k_ctrl * dbar))
            J = np.empty((1, 3, 4))
            point_jacobian(x[0], x[1], x[2], 2, A, P, J, 0)
            Js[f] = np.column_stack([J[0, :, 0], J[0, :, 1], J[0, :, 2] + J[0, :, 3]]) @ L_INV
            xs[f] = x
            e = xd[f] - x
            v += 0.5 * float(e @ K[f] @ e)
        return float(v), xs, Js

    # ---------------------------------------------------------------- port forces
    def _port_force(self) -> np.ndarray:
        """The generalised force (nv,) of the contacts and the applied tip force at the current state."""
        m, d, hand = self.hand.model, self.hand.data, self.hand
        Q = np.zeros(m.nv)
        f6 = np.zeros(6)
        for k in range(d.ncon):
            c = d.contact[k]
            if c.efc_address < 0:
                continue
            mujoco.mj_contactForce(m, d, k, f6)
            fw = c.frame.reshape(3, 3).T @ f6[:3]  # geom1's force on geom2
            for geom, sign in ((c.geom2, 1.0), (c.geom1, -1.0)):
                body = m.geom_bodyid[geom]
                if body == 0:
                    continue
                mujoco.mj_jac(m, d, self._jp, self._jq, c.pos, body)
                Q += sign * (self._jp.T @ fw)
        for f in range(hand.n):
            if np.any(self.force[f]):
                mujoco.mj_jacSite(m, d, self._jp, self._jq, hand.index.tip_site[f])
                Q += self._jp.T @ self.force[f]
        return Q

    def _motor_friction(self) -> np.ndarray:
        """The motors' dry friction (generalised force on each motor dof) at the current state: MuJoCo's
        frictionloss rows, the only constraints on the rotor joints."""
        return self.hand.data.qfrc_constraint[self._mdof].copy()

    # ---------------------------------------------------------------- ticks
    def _start(self) -> None:
        K, xd, _ = _controller_gains(self.hand)
        self._V, self._x, _ = self.storage()
        self._K, self._xd = K.copy(), xd.copy()
        self._Q, self._fl = self._port_force(), self._motor_friction()
        self._V0 = self._V
        if self.keep_history:
            self.history.append((self.hand.time, self._V, 0.0))

    def tick(self, run=None) -> None:
        """One control tick (``run``: the call that advances it, default ``hand.run(dt)`` or with
        :attr:`force` ``apply_tip_force``), then the books."""
        hand, d, h, t = self.hand, self.hand.data, self.h, self.totals
        if run is not None:
            run()
        elif np.any(self.force):
            hand.apply_tip_force(self.force, h)
        else:
            hand.run(h)
        K, xd, D = _controller_gains(hand)
        e_old, e_new = self._xd - self._x, xd - self._x  # the gains' jump at the tick's start (state fixed)
        jump_K = 0.5 * float(np.einsum("fi,fij,fj->", e_old, K - self._K, e_old))
        jump_xd = 0.5 * float(np.einsum("fi,fij,fj->", e_new, K, e_new) - np.einsum("fi,fij,fj->", e_old, K, e_old))
        v_next = d.qvel
        w_ext = h * float(self._Q @ v_next)
        thd = v_next[self._mdof]
        V, x, J = self.storage()
        vx = np.einsum("fij,fj->fi", J, thd.reshape(-1, 3))
        d_damp = h * float(np.einsum("fi,fij,fj->", vx, D, vx))
        tau_f = self._damp_motor * thd - self._fl  # friction opposing the motion (viscous implicit, dry)
        tau_hat = np.zeros_like(thd)
        if hand.friction_compensation:
            band = hand.params.observer.sign_band
            fr, ve = hand.friction_estimate().reshape(-1, 2), hand.velocity_estimate().ravel()
            tau_hat = np.array([friction_torque(ve[i], fr[i, 0], fr[i, 1], band) for i in range(ve.size)])
        d_fric = h * float(thd @ (self._b_ratio * (tau_f - tau_hat)))
        ql = v_next[self._lmask]
        d_link = h * float(ql @ (self._damp_link * ql))
        dV = V - self._V
        t["dV"] += dV
        t["W_ext"] += w_ext
        t["E_added"] += dV - w_ext
        t["W_K"] += jump_K
        t["W_xd"] += jump_xd
        t["D_damp"] += d_damp
        t["D_fric"] += d_fric
        t["D_link"] += d_link
        t["sat_ticks"] += int(np.any(np.abs(d.ctrl[self._act]) >= self._ctrl_hi))
        t["made"] += dV - w_ext - jump_K - jump_xd + d_damp + d_fric + d_link
        self._V, self._x, self._K, self._xd = V, x, K.copy(), xd.copy()
        self._Q, self._fl = self._port_force(), self._motor_friction()
        if self.keep_history:
            self.history.append((hand.time, V, t["E_added"]))

    def run(self, duration: float, force=None) -> None:
        """Advance ``duration`` s tick by tick (with ``force`` (n,3) [N] at the fingertip pads)."""
        self.force = np.zeros((self.hand.n, 3)) if force is None else np.asarray(force, float).reshape(self.hand.n, 3)
        for _ in range(int(round(duration / self.h))):
            self.tick()
        self.force = np.zeros((self.hand.n, 3))

    def wrap(self) -> None:
        """Route the hand's own ``run`` and ``run_sampled`` (an env's steps) through the meter, tick by tick.
        ``run_sampled`` runs each sample's last tick with the original call, so its samples are those of the
        state after that tick (the original's intermediate samples hold the tick's physics-step forces)."""
        hand = self.hand
        run, run_sampled = hand.run, hand.run_sampled
        ticks = hand._ticks

        def metered_run(duration, record=False):
            for _ in range(ticks(duration)):
                self.tick(lambda: run(self.h))

        def metered_sampled(duration, n_samples, normals=None):
            n = ticks(duration)
            if not isinstance(n_samples, (int, np.integer)) or n_samples < 1 or n % n_samples:
                return run_sampled(duration, n_samples, normals)  # its own error
            parts = []
            for k in range(n):
                if (k + 1) % (n // n_samples):
                    self.tick(lambda: run(self.h))
                else:
                    self.tick(lambda: parts.append(run_sampled(self.h, 1, normals)))
            return type(parts[0])(*(np.concatenate(field) for field in zip(*parts, strict=True)))

        hand.run, hand.run_sampled = metered_run, metered_sampled


# -------------------------------------------------------------------- the grid
def _reject(name: str, value, accepted) -> None:
    raise ValueError(f"{name} must be {accepted}, got {value!r}")


def audit_run(
    scenario: str = "free",
    stiffness: float = 500.0,
    damping_ratio: float = 0.7,
    latency: int = 0,
    friction_compensation: bool = True,
    seed: int = 0,
    keep_history: bool = False,
) -> dict:
    """One audited run of the index finger: ``scenario`` of :data:`SCENARIOS` at constant gains (``stiffen``:
    K_x from 50 N/m to ``stiffness``); returns the totals of :data:`TERMS` [J] and the settings."""
    if scenario not in SCENARIOS:
        _reject("scenario", scenario, f"one of {SCENARIOS}")
    lo, hi = STIFFNESS_RANGE
    if isinstance(stiffness, bool) or not isinstance(stiffness, (int, float)) or not lo <= stiffness <= hi:
        _reject("stiffness", stiffness, f"a number of N/m in [{lo:g}, {hi:g}]")
    lo, hi = DAMPING_RANGE
    if isinstance(damping_ratio, bool) or not isinstance(damping_ratio, (int, float)) or not lo <= damping_ratio <= hi:
        _reject("damping_ratio", damping_ratio, f"a number in [{lo:g}, {hi:g}]")
    if isinstance(latency, bool) or not isinstance(latency, (int, np.integer)) or latency < 0:
        _reject("latency", latency, f"an integer number of ticks >= 0 (the grid: {LATENCIES})")
    base = HandParams()
    params = dataclasses.replace(base, sensors=dataclasses.replace(base.sensors, latency_ticks=int(latency)))
    scene = "wall" if scenario in ("wall", "stiffen") else "free"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StabilityWarning)  # the grid covers the whole action range on purpose
        hand = Hand(
            scene=scene, fingers=("index",), seed=seed, friction_compensation=friction_compensation, params=params
        )
        k0 = SOFT if scenario == "stiffen" else float(stiffness)
        hand.set_target(hand.target, stiffness=[[k0] * 3], damping_ratio=damping_ratio, check_stability=False)
        hand.run(0.1)  # the filters reach the gains before the books open
        meter = EnergyMeter(hand, keep_history)
        x0 = hand.target
        if scenario == "free":
            hand.set_target(x0 + [[0.0, 0.0, -STEP]])
            meter.run(0.3)
        elif scenario == "push_release":
            meter.run(0.15, force=[[PUSH / math.sqrt(2), 0.0, PUSH / math.sqrt(2)]])
            meter.run(0.2)
        else:
            n = hand.surface.normal
            gap = float(n @ (x0[0] - hand.surface.point))
            hand.set_target(x0 - n * (gap + PENETRATION))
            meter.run(0.25)
            if scenario == "stiffen":
                hand.set_target(hand.target, stiffness=[[float(stiffness)] * 3], check_stability=False)
                meter.run(0.1)
    row = {
        "scenario": scenario,
        "stiffness": float(stiffness),
        "damping_ratio": float(damping_ratio),
        "latency": int(latency),
        "friction_compensation": bool(friction_compensation),
        **meter.totals,
    }
    if keep_history:
        row["history"] = np.array(meter.history)
    return row


def grid(quick: bool = False) -> list[dict]:
    """The settings of the audit: the K × ξ grid of every scenario (latency 0, compensation on), then latency
    × compensation at every K (ξ 0.7); ``quick``: K {50, 2000}, ξ 0.7, latency {0, 2}, free and stiffen."""
    if quick:
        ks, xis, lats, scen, fcs = (50.0, 2000.0), (0.7,), (0, 2), ("free", "stiffen"), (True,)
    else:
        ks, xis, lats, scen, fcs = GRID_STIFFNESS, GRID_DAMPING, LATENCIES, SCENARIOS, (True, False)
    out, seen = [], set()
    blocks = (
        itertools.product(scen, ks, xis, (0,), (True,)),
        itertools.product(scen, ks, (0.7,), lats, fcs),
    )
    for s, k, xi, lat, fc in itertools.chain(*blocks):
        if (s, k, xi, lat, fc) not in seen:
            seen.add((s, k, xi, lat, fc))
            out.append(
                {"scenario": s, "stiffness": k, "damping_ratio": xi, "latency": lat, "friction_compensation": fc}
            )
    return out


# -------------------------------------------------------------------- the envs' own actions
def env_episode(impedance_mode: str = "variable", actor: str = "random", seed: int = 0, steps: int | None = None):
    """Energy books of one FingerPress episode under random actions (or ``actor="baseline"``, the shipped
    agent, in its own mode); ``steps`` limits the episode."""
    import gymnasium as gym

    import dlrhit_gym.envs  # noqa: F401

    from ..rl.policies import make_actor, policy_file
    from ..rl.tasks import task_env_kwargs, task_level

    kwargs = {"impedance_mode": impedance_mode} if actor == "random" else task_env_kwargs("FingerPress", None)
    env = gym.make("DLRHit/FingerPress-v0", **kwargs)
    obs, _ = env.reset(seed=seed)
    act = None
    if actor == "baseline":  # the shipped agent, in the env settings of its task (as `dlrhit-gym evaluate`)
        path = policy_file("FingerPress", baseline=True, level=task_level("FingerPress", kwargs))
        act = make_actor("FingerPress", env, path, kwargs)
        act.reset()
    env.action_space.seed(seed)
    meter = EnergyMeter(env.unwrapped.hand)
    meter.wrap()
    n, done = 0, False
    while not done and (steps is None or n < steps):
        a = env.action_space.sample() if act is None else act(obs)
        obs, _, term, trunc, _ = env.step(a)
        done, n = term or trunc, n + 1
    env.close()
    mode = impedance_mode if actor == "random" else env.unwrapped.impedance_mode
    return {"actor": actor, "impedance_mode": mode, "steps": n, **meter.totals}


# -------------------------------------------------------------------- output
def _fmt(v: float) -> str:
    return f"{v * 1e3:+.3f}"


def where_energy_is_made(rows: list[dict]) -> list[str]:
    """One line per factor: the largest positive E_added and ``made`` [mJ] and the settings that give them."""
    lines = []
    for term in ("E_added", "made", "W_K", "W_xd"):
        worst = max(rows, key=lambda r: r[term])
        lines.append(
            f"- largest {term}: {_fmt(worst[term])} mJ in {worst['scenario']}, K {worst['stiffness']:g} N/m,"
            f" ξ {worst['damping_ratio']:g}, latency {worst['latency']}, compensation"
            f" {'on' if worst['friction_compensation'] else 'off'}"
        )
    for key, values in (("latency", LATENCIES), ("friction_compensation", (True, False))):
        for val in values:
            sub = [r for r in rows if r[key] == val and r["damping_ratio"] == 0.7]
            if sub:
                pos = sum(r["made"] > 0 for r in sub)
                lines.append(
                    f"- {key} {val}: made > 0 in {pos}/{len(sub)} runs, largest {_fmt(max(r['made'] for r in sub))} mJ"
                )
    sat = [r for r in rows if r["sat_ticks"] > 0]
    if sat:
        lines.append(
            f"- torque saturation: {len(sat)}/{len(rows)} runs hit a motor limit (there the torque loop's shaping,"
            f" and so the storage's B_θ, does not hold); largest made among them"
            f" {_fmt(max(r['made'] for r in sat))} mJ,"
            f" among the others {_fmt(max((r['made'] for r in rows if r['sat_ticks'] == 0), default=0.0))} mJ"
        )
    return lines


def _plot(rows: list[dict], out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(SCENARIOS), figsize=(4 * len(SCENARIOS), 3.4), sharey=False)
    for ax, s in zip(axes, SCENARIOS, strict=True):
        for lat, marker in zip(LATENCIES, "os^", strict=True):
            for fc, style in ((True, "-"), (False, ":")):
                sub = sorted(
                    (
                        r
                        for r in rows
                        if r["scenario"] == s
                        and r["latency"] == lat
                        and r["friction_compensation"] == fc
                        and r["damping_ratio"] == 0.7
                    ),
                    key=lambda r: r["stiffness"],
                )
                if sub:
                    ax.plot(
                        [r["stiffness"] for r in sub],
                        [r["made"] * 1e3 for r in sub],
                        style,
                        marker=marker,
                        label=f"latency {lat}, comp. {'on' if fc else 'off'}",
                    )
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xscale("log")
        ax.set_title(s)
        ax.set_xlabel("K_x [N/m]")
    axes[0].set_ylabel("energy made [mJ] (ξ 0.7)")
    axes[-1].legend(fontsize=7)
    fig.tight_layout()
    path = out / "passivity.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_results(rows: list[dict], env_rows: list[dict], out: Path, command: str, wall_s: float) -> str:
    out.mkdir(parents=True, exist_ok=True)
    keys = ["scenario", "stiffness", "damping_ratio", "latency", "friction_compensation", *TERMS, "sat_ticks"]
    with open(out / "passivity.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    if env_rows:
        with open(out / "envs.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=["actor", "impedance_mode", "steps", *TERMS, "sat_ticks"])
            w.writeheader()
            w.writerows(env_rows)
    if rows:
        _plot(rows, out)
    head = ("scenario", "K [N/m]", "ξ", "latency", "comp.", *(f"{t} [mJ]" for t in TERMS), "saturated ticks")
    table = [
        (r["scenario"], f"{r['stiffness']:g}", f"{r['damping_ratio']:g}", str(r["latency"]),
         "on" if r["friction_compensation"] else "off", *(_fmt(r[t]) for t in TERMS), str(r["sat_ticks"]))
        for r in rows
        if r["damping_ratio"] == 0.7 and r["stiffness"] in (50.0, 500.0, 2000.0)
    ]  # fmt: skip
    text = [
        "# Energy audit (dlrhit-gym bench passivity)",
        "",
        f"`{command}`: {len(rows)} runs, {wall_s:.0f} s.  Terms in mJ (definitions: dlrhit_gym/bench/passivity.py);",
        "E_added = dV − W_ext; made = E_added − W_K − W_xd + D_damp + D_fric + D_link (0 for the ideal passive loop).",
        "",
        "## Where energy is made",
        "",
        *where_energy_is_made(rows),
        "",
        "## Runs (ξ 0.7, K 50 / 500 / 2000; every run in passivity.csv)",
        "",
        markdown_table(head, table),
    ]
    if env_rows:
        text += [
            "",
            "## The envs' own actions (FingerPress, one episode each)",
            "",
            markdown_table(
                ("actor", "impedance_mode", "steps", *(f"{t} [mJ]" for t in TERMS), "saturated ticks"),
                [
                    (r["actor"], r["impedance_mode"], str(r["steps"]), *(_fmt(r[t]) for t in TERMS))
                    + (str(r["sat_ticks"]),)
                    for r in env_rows
                ],
            ),
        ]
    md = "\n".join(text) + "\n"
    (out / "table.md").write_text(md)
    (out / "command.txt").write_text(command + "\n")
    return md


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="dlrhit-gym bench passivity",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawTextHelpFormatter,
    )
    ap.add_argument("--quick", action="store_true", help="a small subset (tests, CI)")
    ap.add_argument("--out", type=Path, default=Path("out/passivity"), help="output directory (default: out/passivity)")
    ap.add_argument("--no-envs", action="store_true", help="skip the envs' own actions")
    ap.add_argument("--env-steps", type=int, default=None, help="limit each env episode to this many steps")
    return ap


def main(argv: list[str] | None = None) -> int:
    """``dlrhit-gym bench passivity``: run the grid (and the envs' episodes), write CSV, PNG and table.md."""
    args = _parser().parse_args(argv)
    t0 = time.perf_counter()
    rows = [audit_run(**cfg) for cfg in grid(args.quick)]
    env_rows = []
    if not args.no_envs:
        steps = args.env_steps if args.env_steps is not None else (5 if args.quick else None)
        for mode in ("variable", "variable_kp"):
            env_rows.append(env_episode(mode, "random", 0, steps))
        if not args.quick:
            env_rows.append(env_episode(actor="baseline", steps=steps))
    cmd = " ".join(["python"] + sys.argv) if argv is None else " ".join(["dlrhit-gym", "bench", "passivity", *argv])
    md = write_results(rows, env_rows, args.out, cmd, time.perf_counter() - t0)
    print(md)
    return 0
