"""The compiled 5 kHz tick loop: sensors → observer → impedance law → torque loop → ``mj_step``.

One numba function runs many ticks without returning to Python: it calls MuJoCo's C ``mj_step``
directly (the model and data addresses come from the Python bindings).  Each equation lives in
its own module (:mod:`kinematics`, :mod:`observer`, :mod:`impedance`, :mod:`friction`,
:mod:`sensors`); this file only composes them.
"""

from __future__ import annotations

import os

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


@njit(cache=True)
def run_ticks(
    n_ticks,
    n_sub,
    dt,
    mp,
    dp,
    qpos,
    qvel,
    ctrl,
    xfrc,
    site_xpos,
    xipos,
    motor_qpos,
    link_qpos,
    motor_dof,
    actuator,
    tip_site,
    distal_body,
    base_pos,
    base_rot,
    off,
    axes,
    com,
    mass,
    inertia,
    tip,
    gravity,
    L,
    L_inv,
    compliance,
    b_motor,
    b_scaled,
    ctrl_lo,
    ctrl_hi,
    eps,
    k_plant,
    enc_res,
    noise,
    use_ekf,
    ekf_x,
    ekf_P,
    q_proc,
    r_meas,
    band,
    theta_prev,
    fric_fixed,
    friction_on,
    mode,
    xd_cmd,
    K_cmd,
    xi_cmd,
    xd,
    Kx,
    xi,
    alpha,
    max_step,
    qbar,
    gq,
    eig_warm,
    pos_cmd,
    kp,
    kd,
    torque_cmd,
    ext_force,
    ext_on,
    vel_est,
    tau_m_last,
    tau_s_meas,
    x_theta,
    log_every,
    log_motor,
    log_finger,
):
    """Advance ``n_ticks`` control ticks of ``n_sub`` physics steps each; returns (status, ticks done).

    Arrays are per finger ``(n, ...)`` or per motor ``(3n, ...)`` (motor ``3 f + m``); state arrays
    (EKF, filters, q̄ and g(S q̄) warm starts, last torques) are updated in place so consecutive calls continue.
    """
    n = motor_qpos.shape[0]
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
                th = qpos[motor_qpos[f, m]]
                lq = 0.0
                for c in range(3):
                    lq += L[m, c] * qpos[link_qpos[f, c]]
                tau_s_meas[i] = k_plant[i] * (th - lq) + noise[t, i]
                theta_meas[i] = quantize(th, enc_res)
                tau_drive[i] = tau_m_last[i] - tau_s_meas[i]
        # --- observer (31)–(37) or finite differences
        if use_ekf:
            ekf_update(ekf_x, ekf_P, theta_meas, tau_drive, b_motor, dt, q_proc, r_meas, band)
            for i in range(nm):
                vel_est[i] = ekf_x[i, 1]
        else:
            finite_difference(theta_meas, theta_prev, dt, vel_est)
        theta_prev[:] = theta_meas
        for i in range(nm):
            if friction_on:
                if use_ekf:
                    b, c = ekf_x[i, 3], ekf_x[i, 4]
                else:
                    b, c = fric_fixed[i, 0], fric_fixed[i, 1]
                fric[i] = friction_torque(vel_est[i], b, c, band)
            else:
                fric[i] = 0.0
        # --- command filters: first order on x_d (rate limited), K_x and ξ
        for f in range(n):
            for k in range(3):
                step = alpha * (xd_cmd[f, k] - xd[f, k])
                xd[f, k] += min(max(step, -max_step), max_step)
                xi[f, k] += alpha * (xi_cmd[f, k] - xi[f, k])
                for j in range(3):
                    Kx[f, k, j] += alpha * (K_cmd[f, k, j] - Kx[f, k, j])
        # --- controller per finger
        for f in range(n):
            th3 = theta_meas[3 * f : 3 * f + 3]
            v3 = vel_est[3 * f : 3 * f + 3]
            if mode == MODE_MOTOR_TORQUE:
                for m in range(3):
                    tm[m] = torque_cmd[f, m]
            else:
                # q̄(θ): one warm-started fixed-point step per tick, then kinematics and statics there
                gravity_equilibrium_step(th3, gq[f], compliance[f], L_inv, qbar[f])
                fold_distal(qbar[f], q4)
                finger_fk(q4, base_pos[f], base_rot[f], off[f], axes[f], com[f], tip[f], R, P, A, C, x)
                link_dynamics(mass[f], inertia[f], gravity, R, A, P, C, Jc, IA, gq[f], M4, mode == MODE_IMPEDANCE)
                g3[0], g3[1], g3[2] = gq[f, 0], gq[f, 1], gq[f, 2] + gq[f, 3]
                matTvec(L_inv, g3, g_bar)  # ḡ(θ) = L⁻ᵀ Sᵀ g(S q̄) in motor coordinates
                x_theta[f] = x
                if mode == MODE_IMPEDANCE:
                    point_jacobian(x, 2, A, P, J4)
                    for r in range(3):  # J3 = J4 S
                        J3[r, 0], J3[r, 1], J3[r, 2] = J4[r, 0], J4[r, 1], J4[r, 2] + J4[r, 3]
                    matmul(J3, L_inv, Jth)  # J_x(θ) = ∂x/∂θ
                    # M̄ = Sᵀ M S + Lᵀ B_θ L: link inertia plus the scaled motor inertia, joint coordinates
                    for a in range(3):
                        for bb in range(3):
                            acc = 0.0
                            for k in range(3):
                                acc += L[k, a] * b_scaled[3 * f + k] * L[k, bb]
                            M3[a, bb] = acc
                    for a in range(4):
                        for bb in range(4):
                            M3[min(a, 2), min(bb, 2)] += M4[a, bb]
                    cartesian_inertia(J3, M3, eps, Lam, work)
                    double_diagonalization(Lam, Kx[f], xi[f], D, work, eig_warm[f])
                    impedance_torque(Jth, x, xd[f], Kx[f], D, v3, g_bar, u)
                else:  # MODE_JOINT_POSITION: PD on motor positions with gravity compensation
                    for m in range(3):
                        u[m] = kp[f, m] * (pos_cmd[f, m] - th3[m]) - kd[f, m] * v3[m] + g_bar[m]
                torque_loop(
                    u,
                    tau_s_meas[3 * f : 3 * f + 3],
                    b_motor[3 * f : 3 * f + 3],
                    b_scaled[3 * f : 3 * f + 3],
                    fric[3 * f : 3 * f + 3],
                    tm,
                )
            for m in range(3):
                i = 3 * f + m
                val = min(max(tm[m], ctrl_lo[i]), ctrl_hi[i])
                tau_m_last[i] = val
                ctrl[actuator[f, m]] = val
        # --- external force at the fingertip pads (moment arm from the last forward pass)
        if ext_on:
            for f in range(n):
                b = distal_body[f]
                s = tip_site[f]
                F = ext_force[f]
                r = site_xpos[s] - xipos[b]
                xfrc[b, 0] = F[0]
                xfrc[b, 1] = F[1]
                xfrc[b, 2] = F[2]
                xfrc[b, 3] = r[1] * F[2] - r[2] * F[1]
                xfrc[b, 4] = r[2] * F[0] - r[0] * F[2]
                xfrc[b, 5] = r[0] * F[1] - r[1] * F[0]
        # --- record the tick: sensor values, commands and the true state they were computed from
        if log_every > 0 and t % log_every == 0 and n_log < log_motor.shape[0]:
            for f in range(n):
                for m in range(3):
                    i = 3 * f + m
                    log_motor[n_log, i, 0] = qvel[motor_dof[f, m]]
                    log_motor[n_log, i, 1] = vel_est[i]
                    log_motor[n_log, i, 2] = ekf_x[i, 3] if use_ekf else fric_fixed[i, 0]
                    log_motor[n_log, i, 3] = ekf_x[i, 4] if use_ekf else fric_fixed[i, 1]
                    log_motor[n_log, i, 4] = tau_m_last[i]
                    log_motor[n_log, i, 5] = tau_s_meas[i]
                    log_motor[n_log, i, 6] = theta_meas[i]
                for k in range(4):  # true fingertip from the true link joints (site_xpos lags a step)
                    q4[k] = qpos[link_qpos[f, k]]
                finger_fk(q4, base_pos[f], base_rot[f], off[f], axes[f], com[f], tip[f], R, P, A, C, x)
                for k in range(3):
                    log_finger[n_log, f, 0, k] = x[k]
                    log_finger[n_log, f, 1, k] = x_theta[f, k]
                    log_finger[n_log, f, 2, k] = xd[f, k]
            n_log += 1
        for _ in range(n_sub):
            mj_step(mp, dp)
        # --- instability: a non-finite or runaway velocity on any dof (hand or free object) ends the run
        for v in qvel:
            if not np.isfinite(v) or abs(v) > VELOCITY_LIMIT:
                return STATUS_UNSTABLE, t + 1
    return STATUS_OK, n_ticks
