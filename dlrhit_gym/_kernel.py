"""The compiled 5 kHz tick loop: sensors → observer → impedance law → torque loop → ``mj_step``.

One numba function runs many ticks without returning to Python: it calls MuJoCo's C ``mj_step``
directly (the model and data addresses come from the Python bindings).  Each equation lives in
its own module (:mod:`kinematics`, :mod:`observer`, :mod:`impedance`, :mod:`friction`,
:mod:`sensors`); this file only composes them.
"""

from __future__ import annotations

import os
from typing import NamedTuple

import llvmlite.binding as llvm
import mujoco
import numpy as np
from numba import njit, types

from .friction import friction_torque
from .impedance import cartesian_inertia, double_diagonalization, impedance_torque, torque_loop
from .kinematics import finger_fk, fold_distal, gravity_equilibrium_step, link_dynamics, point_jacobian
from .linalg3 import matmul, matTvec
from .observer import ekf_update, finite_difference
from .sensors import quantize


def mujoco_library(files: list[str], version: str) -> str | None:
    """Which of ``files`` (beside the bindings) is MuJoCo's C library: ``libmujoco*.so*`` or
    ``libmujoco*.dylib``, the one of the running ``version`` first (an upgrade in place can leave an older
    one beside it); None if there is none."""
    libs = [f for f in files if f.startswith("libmujoco") and (".so" in f or f.endswith(".dylib"))]
    return min(libs, key=lambda f: (version not in f, f)) if libs else None


def _load_mujoco_library() -> None:
    """Make MuJoCo's C symbols visible to numba (the bindings ship ``libmujoco.so.*``)."""
    here = os.path.dirname(mujoco.__file__)
    lib = mujoco_library(os.listdir(here), mujoco.__version__)
    if lib is None:
        raise ImportError(f"libmujoco not found beside the mujoco bindings in {here}")
    llvm.load_library_permanently(os.path.join(here, lib))


_load_mujoco_library()
mj_step = types.ExternalFunction("mj_step", types.void(types.int64, types.int64))

MODE_IMPEDANCE, MODE_JOINT_POSITION, MODE_MOTOR_TORQUE = 0, 1, 2
STATUS_OK, STATUS_UNSTABLE = 0, 1
VELOCITY_LIMIT = 1e3  # rad/s or m/s: beyond this on any dof the simulation is declared unstable (a free
# object falls at most g · 3.6 s ≈ 35 m/s in the longest episode; a hand joint never legitimately nears it)


class Plant(NamedTuple):
    """The MuJoCo side: model and data addresses (for ``mj_step``), views of ``MjData`` arrays, where each
    finger lives (:class:`~dlrhit_gym.model.HandIndex`), the true spring stiffnesses and the torque limits."""

    model_address: int
    data_address: int
    n_sub: int  # physics steps per control tick
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    xfrc_applied: np.ndarray
    site_xpos: np.ndarray
    xipos: np.ndarray
    motor_qpos: np.ndarray  # (n,3)
    link_qpos: np.ndarray  # (n,4)
    motor_dof: np.ndarray  # (n,3)
    actuator: np.ndarray  # (n,3)
    tip_site: np.ndarray  # (n,)
    distal_body: np.ndarray  # (n,)
    spring_stiffness: np.ndarray  # (3n,) the plant's K (the torque sensors measure these springs)
    ctrl_lo: np.ndarray  # (3n,)
    ctrl_hi: np.ndarray  # (3n,)


class Constants(NamedTuple):
    """What the controller knows and how it is tuned, fixed over one ``run``."""

    dt: float  # s, one control tick
    L: np.ndarray  # coupling (3)
    L_inv: np.ndarray
    compliance: np.ndarray  # (n,3,3) (LᵀKL)⁻¹ of the controller's springs
    b_motor: np.ndarray  # (3n,) B
    b_scaled: np.ndarray  # (3n,) B_θ of the torque loop (7)–(9)
    singularity_damping: float  # ε̄ of Λ = (J M̄⁻¹ Jᵀ + ε̄ I)⁻¹
    encoder_resolution: float  # rad per count (0: no quantization)
    use_ekf: bool
    q_proc: np.ndarray  # (5,) EKF process noise
    r_meas: np.ndarray  # (2,) EKF measurement noise
    sign_band: float  # rad/s, the smoothed sign (36)
    fric_fixed: np.ndarray  # (3n,2) b, c of the compensation without the EKF
    friction_on: bool
    alpha: float  # first-order command filter gain per tick
    max_step: float  # m per tick, the rate limit on x_d


class Command(NamedTuple):
    """The commands of the current mode (arrays (n,3) unless noted) and an external fingertip force."""

    mode: int  # MODE_*
    xd: np.ndarray  # impedance: x_d [m]
    K: np.ndarray  # (n,3,3) K_x [N/m]
    xi: np.ndarray  # ξ
    position: np.ndarray  # joint position: θ_d [rad]
    kp: np.ndarray
    kd: np.ndarray
    torque: np.ndarray  # motor torque: τ_m [N·m]
    ext_force: np.ndarray  # [N] at the fingertip pads
    ext_on: bool


class State(NamedTuple):
    """The controller's state, updated in place so that consecutive runs continue."""

    ekf_x: np.ndarray  # (3n,5) θ, θ̇, τ, b, c
    ekf_P: np.ndarray  # (3n,5,5)
    theta_prev: np.ndarray  # (3n,) last encoder readings
    xd: np.ndarray  # (n,3) filtered x_d
    Kx: np.ndarray  # (n,3,3) filtered K_x
    xi: np.ndarray  # (n,3) filtered ξ
    qbar: np.ndarray  # (n,3) q̄(θ), warm start
    gq: np.ndarray  # (n,4) g(S q̄), warm start
    eig_warm: np.ndarray  # (n,3,3) damping-design eigenvectors, warm start
    vel_est: np.ndarray  # (3n,) observer velocities
    tau_m_last: np.ndarray  # (3n,) last motor torques
    tau_s: np.ndarray  # (3n,) last torque-sensor readings
    x_theta: np.ndarray  # (n,3) x(q̄(θ))


MOTOR_LOG = (
    "velocity",
    "velocity_estimate",
    "viscous_estimate",
    "coulomb_estimate",
    "motor_torque",
    "joint_torque",
    "encoder",
)
"""Columns of :attr:`Log.motor`, per motor and tick."""
FINGER_LOG = ("tip", "tip_theta", "target")
"""Rows of :attr:`Log.finger`, per finger and tick (each a 3-vector)."""
LOG_VELOCITY, LOG_VELOCITY_ESTIMATE, LOG_VISCOUS, LOG_COULOMB, LOG_MOTOR_TORQUE, LOG_JOINT_TORQUE, LOG_ENCODER = range(
    7
)
LOG_TIP, LOG_TIP_THETA, LOG_TARGET = range(3)


class Log(NamedTuple):
    """Per-tick record (``every`` > 0: one row per tick; 0: none)."""

    every: int
    motor: np.ndarray  # (T, 3n, len(MOTOR_LOG))
    finger: np.ndarray  # (T, n, len(FINGER_LOG), 3)


@njit(cache=True, nogil=True)  # releases the GIL: hands in threads step in parallel (envs.vector)
def run_ticks(n_ticks, noise, plant, ch, const, cmd, st, log):
    """Advance ``n_ticks`` control ticks of ``plant.n_sub`` physics steps each; returns (status, ticks done).

    ``noise`` (n_ticks, 3n): torque-sensor noise; ``plant`` :class:`Plant`, ``ch`` the controller's
    :class:`~dlrhit_gym.kinematics.ChainArrays`, ``const`` :class:`Constants`, ``cmd`` :class:`Command`,
    ``st`` :class:`State` (updated in place), ``log`` :class:`Log`.  Arrays are per finger ``(n, ...)`` or
    per motor ``(3n, ...)`` (motor ``3 f + m``).
    """
    n = plant.motor_qpos.shape[0]
    nm = 3 * n
    theta_meas = np.empty(nm)
    tau_drive = np.empty(nm)
    fric = np.empty(nm)
    u = np.empty(3)
    tm = np.empty(3)
    R = np.empty((3, 3, 3))
    P = np.empty((3, 3))
    A = np.empty((4, 3))
    C = np.empty((3, 3))
    x = np.empty(3)
    J4 = np.empty((3, 4))
    Jc = np.empty((3, 3, 4))
    work = np.empty((7, 3, 3))
    IA = np.empty((4, 3))
    J3 = np.empty((3, 3))
    Jth = np.empty((3, 3))
    q4 = np.empty(4)
    g3 = np.empty(3)
    g_bar = np.empty(3)
    M4 = np.empty((4, 4))
    M3 = np.empty((3, 3))
    Lam = np.empty((3, 3))
    D = np.empty((3, 3))
    n_log = 0
    for t in range(n_ticks):
        # --- sensors: encoders (quantized) and joint torque sensors K (θ − L q) + noise
        for f in range(n):
            for m in range(3):
                i = 3 * f + m
                th = plant.qpos[plant.motor_qpos[f, m]]
                lq = 0.0
                for c in range(3):
                    lq += const.L[m, c] * plant.qpos[plant.link_qpos[f, c]]
                st.tau_s[i] = plant.spring_stiffness[i] * (th - lq) + noise[t, i]
                theta_meas[i] = quantize(th, const.encoder_resolution)
                tau_drive[i] = st.tau_m_last[i] - st.tau_s[i]
        # --- observer (31)–(37) or finite differences
        if const.use_ekf:
            ekf_update(
                st.ekf_x,
                st.ekf_P,
                theta_meas,
                tau_drive,
                const.b_motor,
                const.dt,
                const.q_proc,
                const.r_meas,
                const.sign_band,
            )
            for i in range(nm):
                st.vel_est[i] = st.ekf_x[i, 1]
        else:
            finite_difference(theta_meas, st.theta_prev, const.dt, st.vel_est)
        st.theta_prev[:] = theta_meas
        for i in range(nm):
            if const.friction_on:
                if const.use_ekf:
                    b, c = st.ekf_x[i, 3], st.ekf_x[i, 4]
                else:
                    b, c = const.fric_fixed[i, 0], const.fric_fixed[i, 1]
                fric[i] = friction_torque(st.vel_est[i], b, c, const.sign_band)
            else:
                fric[i] = 0.0
        # --- command filters: first order on x_d (rate limited), K_x and ξ
        for f in range(n):
            for k in range(3):
                step = const.alpha * (cmd.xd[f, k] - st.xd[f, k])
                st.xd[f, k] += min(max(step, -const.max_step), const.max_step)
                st.xi[f, k] += const.alpha * (cmd.xi[f, k] - st.xi[f, k])
                for j in range(3):
                    st.Kx[f, k, j] += const.alpha * (cmd.K[f, k, j] - st.Kx[f, k, j])
        # --- controller per finger
        for f in range(n):
            th3 = theta_meas[3 * f : 3 * f + 3]
            v3 = st.vel_est[3 * f : 3 * f + 3]
            if cmd.mode == MODE_MOTOR_TORQUE:
                for m in range(3):
                    tm[m] = cmd.torque[f, m]
            else:
                # q̄(θ): one warm-started fixed-point step per tick, then kinematics and statics there
                gravity_equilibrium_step(th3, st.gq[f], const.compliance[f], const.L_inv, st.qbar[f])
                fold_distal(st.qbar[f], q4)
                finger_fk(
                    q4, ch.base_pos[f], ch.base_rot[f], ch.off[f], ch.axes[f], ch.com[f], ch.tip[f], R, P, A, C, x
                )
                link_dynamics(
                    ch.mass[f], ch.inertia[f], ch.gravity, R, A, P, C, Jc, IA, st.gq[f], M4, cmd.mode == MODE_IMPEDANCE
                )
                g3[0], g3[1], g3[2] = st.gq[f, 0], st.gq[f, 1], st.gq[f, 2] + st.gq[f, 3]
                matTvec(const.L_inv, g3, g_bar)  # ḡ(θ) = L⁻ᵀ Sᵀ g(S q̄) in motor coordinates
                st.x_theta[f] = x
                if cmd.mode == MODE_IMPEDANCE:
                    point_jacobian(x, 2, A, P, J4)
                    for r in range(3):  # J3 = J4 S
                        J3[r, 0], J3[r, 1], J3[r, 2] = J4[r, 0], J4[r, 1], J4[r, 2] + J4[r, 3]
                    matmul(J3, const.L_inv, Jth)  # J_x(θ) = ∂x/∂θ
                    # M̄ = Sᵀ M S + Lᵀ B_θ L: link inertia plus the scaled motor inertia, joint coordinates
                    for a in range(3):
                        for bb in range(3):
                            acc = 0.0
                            for k in range(3):
                                acc += const.L[k, a] * const.b_scaled[3 * f + k] * const.L[k, bb]
                            M3[a, bb] = acc
                    for a in range(4):
                        for bb in range(4):
                            M3[min(a, 2), min(bb, 2)] += M4[a, bb]
                    cartesian_inertia(J3, M3, const.singularity_damping, Lam, work)
                    double_diagonalization(Lam, st.Kx[f], st.xi[f], D, work, st.eig_warm[f])
                    impedance_torque(Jth, x, st.xd[f], st.Kx[f], D, v3, g_bar, u)
                else:  # MODE_JOINT_POSITION: PD on motor positions with gravity compensation
                    for m in range(3):
                        u[m] = cmd.kp[f, m] * (cmd.position[f, m] - th3[m]) - cmd.kd[f, m] * v3[m] + g_bar[m]
                torque_loop(
                    u,
                    st.tau_s[3 * f : 3 * f + 3],
                    const.b_motor[3 * f : 3 * f + 3],
                    const.b_scaled[3 * f : 3 * f + 3],
                    fric[3 * f : 3 * f + 3],
                    tm,
                )
            for m in range(3):
                i = 3 * f + m
                val = min(max(tm[m], plant.ctrl_lo[i]), plant.ctrl_hi[i])
                st.tau_m_last[i] = val
                plant.ctrl[plant.actuator[f, m]] = val
        # --- external force at the fingertip pads (moment arm from the last forward pass)
        if cmd.ext_on:
            for f in range(n):
                b = plant.distal_body[f]
                s = plant.tip_site[f]
                F = cmd.ext_force[f]
                r = plant.site_xpos[s] - plant.xipos[b]
                plant.xfrc_applied[b, 0] = F[0]
                plant.xfrc_applied[b, 1] = F[1]
                plant.xfrc_applied[b, 2] = F[2]
                plant.xfrc_applied[b, 3] = r[1] * F[2] - r[2] * F[1]
                plant.xfrc_applied[b, 4] = r[2] * F[0] - r[0] * F[2]
                plant.xfrc_applied[b, 5] = r[0] * F[1] - r[1] * F[0]
        # --- record the tick: sensor values, commands and the true state they were computed from
        if log.every > 0 and t % log.every == 0 and n_log < log.motor.shape[0]:
            for f in range(n):
                for m in range(3):
                    i = 3 * f + m
                    log.motor[n_log, i, LOG_VELOCITY] = plant.qvel[plant.motor_dof[f, m]]
                    log.motor[n_log, i, LOG_VELOCITY_ESTIMATE] = st.vel_est[i]
                    log.motor[n_log, i, LOG_VISCOUS] = st.ekf_x[i, 3] if const.use_ekf else const.fric_fixed[i, 0]
                    log.motor[n_log, i, LOG_COULOMB] = st.ekf_x[i, 4] if const.use_ekf else const.fric_fixed[i, 1]
                    log.motor[n_log, i, LOG_MOTOR_TORQUE] = st.tau_m_last[i]
                    log.motor[n_log, i, LOG_JOINT_TORQUE] = st.tau_s[i]
                    log.motor[n_log, i, LOG_ENCODER] = theta_meas[i]
                for k in range(4):  # true fingertip from the true link joints (site_xpos lags a step)
                    q4[k] = plant.qpos[plant.link_qpos[f, k]]
                finger_fk(
                    q4, ch.base_pos[f], ch.base_rot[f], ch.off[f], ch.axes[f], ch.com[f], ch.tip[f], R, P, A, C, x
                )
                for k in range(3):
                    log.finger[n_log, f, LOG_TIP, k] = x[k]
                    log.finger[n_log, f, LOG_TIP_THETA, k] = st.x_theta[f, k]
                    log.finger[n_log, f, LOG_TARGET, k] = st.xd[f, k]
            n_log += 1
        for _ in range(plant.n_sub):
            mj_step(plant.model_address, plant.data_address)
        # --- instability: a non-finite or runaway velocity on any dof (hand or free object) ends the run
        for v in plant.qvel:
            if not np.isfinite(v) or abs(v) > VELOCITY_LIMIT:
                return STATUS_UNSTABLE, t + 1
    return STATUS_OK, n_ticks
