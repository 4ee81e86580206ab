"""The compiled 5 kHz tick loop: sensors → observer → impedance law → torque loop → ``mj_step``.

One numba function runs many ticks without returning to Python: it calls MuJoCo's C ``mj_step``
directly (the model and data addresses come from the Python bindings).  Each equation lives in
its own module (:mod:`kinematics`, :mod:`observer`, :mod:`impedance`, :mod:`friction`,
:mod:`sensors`); this file only composes them.
"""

from __future__ import annotations

import ctypes
import os
import threading
from typing import NamedTuple

import llvmlite.binding as llvm
import mujoco
import numpy as np
from numba import njit, types

from .faults import fault_tick
from .force_estimate import force_estimates
from .friction import friction_torque
from .impedance import cartesian_inertia, double_diagonalization, impedance_torque, torque_loop
from .kinematics import (
    finger_fk,
    fold_distal,
    gravity_equilibrium_step,
    link_gravity,
    link_inertia,
    point_jacobian,
)
from .linalg3 import matmul, matTvec
from .observer import ekf_update, finite_difference
from .sensors import quantize


def mujoco_library(files: list[str], version: str) -> str | None:
    """Which of ``files`` (beside the bindings) is MuJoCo's C library: ``libmujoco*.so*`` or
    ``libmujoco*.dylib``, the one of the running ``version`` first (an upgrade in place can leave an older
    one beside it); None if there is none."""
    libs = [f for f in files if f.startswith("libmujoco") and (".so" in f or f.endswith(".dylib"))]
    return min(libs, key=lambda f: (version not in f, f)) if libs else None


def _load_mujoco_library() -> str:
    """Make MuJoCo's C symbols visible to numba (the bindings ship ``libmujoco.so.*``); returns its path."""
    here = os.path.dirname(mujoco.__file__)
    lib = mujoco_library(os.listdir(here), mujoco.__version__)
    if lib is None:
        raise ImportError(f"libmujoco not found beside the mujoco bindings in {here}")
    llvm.load_library_permanently(os.path.join(here, lib))
    return os.path.join(here, lib)


class ProfilerClock:
    """MuJoCo's profiler clock ``mjcb_time``, paused while compiled runs step the physics.

    MuJoCo's Python bindings install a default ``mjcb_time`` (a steady clock); every ``mj_step`` then reads it
    some 20–40 times, a start and an end around each stage, to fill ``MjData.timer`` (the viewer's profiler): on
    the 2-core reference machine 13 % of a one-finger physics step, 1 % of a five-finger one
    (docs/benchmarks.md).  Nothing here reads ``MjData.timer``, so a :class:`Hand` run (and the bare replay that
    referees it) pauses the clock and puts it back after: ``with PROFILER_CLOCK:`` (:meth:`pause`, :meth:`resume`).
    Runs on several threads at once count themselves in: the clock comes back when the last one ends.  Where
    something set a clock meanwhile (``mujoco.set_mjcb_time``), that one stays; where MuJoCo only put its default
    back, the clock of the pause's start returns (a user's own included).  The clock is MuJoCo's, one per process:
    while a Hand runs, no ``MjData`` of the process times its steps (another thread's simulation,
    ``mujoco.viewer``'s profiler), and a Hand's own ``MjData.timer`` counts its runs' steps but not their time."""

    def __init__(self, library: str):
        self._pointer = ctypes.c_void_p.in_dll(ctypes.CDLL(library), "mjcb_time")
        self._lock = threading.Lock()
        self._runs = 0
        self._saved: int | None = None  # the pointer at the pause's start
        self._callback = None  # and the bindings' Python clock then (None: their default or none)

    def pause(self) -> None:
        with self._lock:
            if self._runs == 0:
                self._saved, self._callback = self._pointer.value, mujoco.get_mjcb_time()
                self._pointer.value = None
            self._runs += 1

    def resume(self) -> None:
        with self._lock:
            self._runs -= 1
            if self._runs == 0:
                now = self._pointer.value
                if now is None or (now != self._saved and mujoco.get_mjcb_time() is self._callback):
                    self._pointer.value = self._saved

    def __enter__(self) -> ProfilerClock:
        self.pause()
        return self

    def __exit__(self, *exc) -> None:
        self.resume()

    @property
    def installed(self) -> bool:
        """Whether MuJoCo has a profiler clock now."""
        return self._pointer.value is not None


PROFILER_CLOCK = ProfilerClock(_load_mujoco_library())
mj_step = types.ExternalFunction("mj_step", types.void(types.int64, types.int64))
mj_forward = types.ExternalFunction("mj_forward", types.void(types.int64, types.int64))

MODE_IMPEDANCE, MODE_JOINT_POSITION, MODE_MOTOR_TORQUE = 0, 1, 2
STATUS_OK, STATUS_UNSTABLE, STATUS_MUJOCO_WARNING, STATUS_SENSOR_FAULT = 0, 1, 2, 3
BAD_WARNINGS = np.array([int(getattr(mujoco.mjtWarning, f"mjWARN_BAD{x}")) for x in ("QACC", "QVEL", "QPOS")])
"""MuJoCo's warnings that it raises when it resets a diverged state (bad qacc, qvel, qpos)."""
VELOCITY_LIMIT = 1e3  # rad/s or m/s: beyond this on any dof the simulation is declared unstable (a free
# object falls at most g · 3.6 s ≈ 35 m/s in the longest episode; a hand joint never legitimately nears it)


class Plant(NamedTuple):
    """The MuJoCo side: model and data addresses (for ``mj_step``), views of ``MjData`` arrays, where each
    finger lives (:class:`~dlrhit_gym.sim.model.HandIndex`), the true spring stiffnesses and the torque limits."""

    model_address: int
    data_address: int
    n_sub: int  # physics steps per control tick
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    xfrc_applied: np.ndarray
    site_xpos: np.ndarray
    xipos: np.ndarray
    sensordata: np.ndarray
    motor_qpos: np.ndarray  # (n,3)
    link_qpos: np.ndarray  # (n,4)
    motor_dof: np.ndarray  # (n,3)
    actuator: np.ndarray  # (n,3)
    tip_site: np.ndarray  # (n,)
    distal_body: np.ndarray  # (n,)
    tip_force_adr: np.ndarray  # (n,) sensordata address of each fingertip's contact sensor (net force)
    spring_stiffness: np.ndarray  # (3n,) the plant's K (the torque sensors measure these springs)
    torque_gain: np.ndarray  # (3n,) 1 + gain error of each torque sensor
    torque_offset: np.ndarray  # (3n,) N·m, bias of each torque sensor
    ctrl_lo: np.ndarray  # (3n,)
    ctrl_hi: np.ndarray  # (3n,)
    warning_number: np.ndarray  # (mjNWARNING,) int32, a view of MjData.warning.number: MuJoCo's warning counts


class Constants(NamedTuple):
    """What the controller knows and how it is tuned, fixed over one ``run``."""

    dt: float  # s, one control tick
    L: np.ndarray  # coupling (3)
    L_inv: np.ndarray
    compliance: np.ndarray  # (n,3,3) (LᵀKL)⁻¹ of the controller's springs
    b_motor: np.ndarray  # (3n,) B
    b_scaled: np.ndarray  # (3n,) B_θ of the torque loop (7)–(9)
    motor_inertia: np.ndarray  # (n,3,3) Lᵀ B_θ L: the scaled motor inertia in joint coordinates (part of M̄)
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
    damping_every: int  # ticks between two damping designs (M, Λ, double diagonalization); D_x held between
    tip_length: float  # m, the fingertip capsule of the sensed force estimate (:mod:`~dlrhit_gym.sim.force_estimate`)
    tip_radius: float  # m


class Command(NamedTuple):
    """The commands of the current mode (arrays (n,3) unless noted) and an external fingertip force."""

    mode: int  # MODE_*
    xd: np.ndarray  # impedance: x_d [m]
    xd_from: np.ndarray  # impedance: where a ramp to x_d starts [m]
    ramp_ticks: int  # ticks of the linear ramp from xd_from to xd (0: a step to xd)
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
    D: np.ndarray  # (n,3,3) D_x of the last damping design
    design_countdown: np.ndarray  # (1,) int64, ticks until the next damping design (0: at the next tick)
    command_queue: np.ndarray  # (latency, 3n) motor torques computed but not yet acting (a ring)
    queue_head: np.ndarray  # (1,) int64, the ring's oldest entry: the torque that acts this tick
    ramp_tick: np.ndarray  # (1,) int64, ticks of the current x_d ramp done
    force_estimate: np.ndarray  # (n,3) N, the sensed fingertip force of the last readings (at the pad point)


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


class Samples(NamedTuple):
    """TRUE fingertip contact forces and pad positions, sampled every ``every`` ticks (0: never) at the end of
    the tick: the net force of MuJoCo's contact sensor (the force that acted during the tick's last physics
    step, on the finger) and the pad site; the sample at the end of the run is the final state's (after the
    closing ``mj_forward``).  Beside them the sensor side of the same tick: the readings the controller used,
    its fingertip x(q̄(θ)) and the fingertip force estimated from those readings
    (:func:`~dlrhit_gym.sim.force_estimate.force_estimates` at ``normals``)."""

    every: int
    normals: np.ndarray  # (n,3) the surface normals of the force estimate (a zero row: at the pad point)
    force: np.ndarray  # (S, n, 3) [N], world frame
    tip: np.ndarray  # (S, n, 3) [m]
    tip_theta: np.ndarray  # (S, n, 3) [m] x(q̄(θ)) from the encoders
    encoder: np.ndarray  # (S, 3n) [rad]
    joint_torque: np.ndarray  # (S, 3n) [N·m] torque-sensor readings τ_s
    force_estimate: np.ndarray  # (S, n, 3) [N] the fingertip force estimated from these readings


@njit(cache=True, inline="always")
def _sample(samples, k, plant, st, ch, const):
    """Sample ``k`` of :class:`Samples`: each fingertip's contact sensor (the finger's force on its partners,
    negated: the force on the finger) and pad site, as the data hold them now, and the controller's
    readings, x(q̄(θ)) and force estimate of this tick."""
    if k < samples.force.shape[0]:
        for f in range(plant.tip_site.shape[0]):
            adr, site = plant.tip_force_adr[f], plant.tip_site[f]
            for j in range(3):
                samples.force[k, f, j] = -plant.sensordata[adr + j]
                samples.tip[k, f, j] = plant.site_xpos[site, j]
                samples.tip_theta[k, f, j] = st.x_theta[f, j]
        for i in range(st.theta_prev.shape[0]):
            samples.encoder[k, i] = st.theta_prev[i]
            samples.joint_torque[k, i] = st.tau_s[i]
        force_estimates(
            st.theta_prev,
            st.tau_s,
            samples.normals,
            const.tip_length,
            const.tip_radius,
            ch,
            const.compliance,
            const.L_inv,
            samples.force_estimate[k],
        )


@njit(cache=True, nogil=True)  # releases the GIL: hands in threads step in parallel (envs.vector)
def run_ticks(n_ticks, noise, plant, ch, const, cmd, st, log, samples, faults):
    """Advance ``n_ticks`` control ticks of ``plant.n_sub`` physics steps each, then ``mj_forward`` the final
    state; returns (status, ticks done): STATUS_UNSTABLE at a runaway velocity, STATUS_MUJOCO_WARNING when MuJoCo
    reset a diverged state during the run (one of :data:`BAD_WARNINGS`), STATUS_SENSOR_FAULT when the fault
    monitor flagged a reading (``faults``: :class:`~dlrhit_gym.sim.faults.Faults`; the tick is not simulated).

    ``noise`` (n_ticks, 3n): torque-sensor noise; ``plant`` :class:`Plant`, ``ch`` the controller's
    :class:`~dlrhit_gym.sim.kinematics.ChainArrays`, ``const`` :class:`Constants`, ``cmd`` :class:`Command`,
    ``st`` :class:`State` (updated in place), ``log`` :class:`Log`, ``samples`` :class:`Samples`.  Arrays
    are per finger ``(n, ...)`` or per motor ``(3n, ...)`` (motor ``3 f + m``).
    """
    # every field bound once: a field read inside the loop would be reference-counted at each use
    cmd_K = cmd.K
    cmd_ext_force = cmd.ext_force
    cmd_ext_on = cmd.ext_on
    cmd_kd = cmd.kd
    cmd_kp = cmd.kp
    cmd_mode = cmd.mode
    cmd_position = cmd.position
    cmd_torque = cmd.torque
    cmd_xd = cmd.xd
    cmd_xd_from = cmd.xd_from
    cmd_ramp_ticks = cmd.ramp_ticks
    cmd_xi = cmd.xi
    const_L = const.L
    const_L_inv = const.L_inv
    const_alpha = const.alpha
    const_b_motor = const.b_motor
    const_b_scaled = const.b_scaled
    const_compliance = const.compliance
    const_damping_every = const.damping_every
    const_dt = const.dt
    const_encoder_resolution = const.encoder_resolution
    const_fric_fixed = const.fric_fixed
    const_friction_on = const.friction_on
    const_max_step = const.max_step
    const_motor_inertia = const.motor_inertia
    const_q_proc = const.q_proc
    const_r_meas = const.r_meas
    const_sign_band = const.sign_band
    const_singularity_damping = const.singularity_damping
    const_use_ekf = const.use_ekf
    log_every = log.every
    log_finger = log.finger
    log_motor = log.motor
    plant_actuator = plant.actuator
    plant_ctrl = plant.ctrl
    plant_ctrl_hi = plant.ctrl_hi
    plant_ctrl_lo = plant.ctrl_lo
    plant_data_address = plant.data_address
    plant_distal_body = plant.distal_body
    plant_link_qpos = plant.link_qpos
    plant_model_address = plant.model_address
    plant_motor_dof = plant.motor_dof
    plant_motor_qpos = plant.motor_qpos
    plant_n_sub = plant.n_sub
    plant_qpos = plant.qpos
    plant_qvel = plant.qvel
    plant_site_xpos = plant.site_xpos
    plant_spring_stiffness = plant.spring_stiffness
    plant_torque_gain = plant.torque_gain
    plant_torque_offset = plant.torque_offset
    plant_tip_site = plant.tip_site
    plant_xfrc_applied = plant.xfrc_applied
    plant_xipos = plant.xipos
    samples_every = samples.every
    st_D = st.D
    st_command_queue = st.command_queue
    st_queue_head = st.queue_head
    st_ramp_tick = st.ramp_tick
    st_Kx = st.Kx
    st_design_countdown = st.design_countdown
    st_eig_warm = st.eig_warm
    st_ekf_P = st.ekf_P
    st_ekf_x = st.ekf_x
    st_gq = st.gq
    st_qbar = st.qbar
    st_tau_m_last = st.tau_m_last
    st_tau_s = st.tau_s
    st_theta_prev = st.theta_prev
    st_vel_est = st.vel_est
    st_x_theta = st.x_theta
    st_xd = st.xd
    st_xi = st.xi
    ch_mass, ch_inertia, ch_gravity = ch.mass, ch.inertia, ch.gravity
    faults_on = faults.monitor or faults.fault[0] != 0
    n = plant_motor_qpos.shape[0]
    nm = 3 * n
    latency = st_command_queue.shape[0]
    theta_meas = np.empty(nm)
    fric = np.empty(nm)
    u = np.empty(3)
    tm = np.empty(3)
    R = np.empty((3, 3, 3))
    P = np.empty((3, 3))
    A = np.empty((4, 3))
    C = np.empty((3, 3))
    x = np.empty(3)
    J4 = np.empty((1, 3, 4))
    Jc = np.empty((3, 3, 4))
    work = np.empty((7, 3, 3))
    IA = np.empty((3, 4, 3))
    J3 = np.empty((3, 3))
    Jth = np.empty((3, 3))
    q4 = np.empty(4)
    g3 = np.empty(3)
    g_bar = np.empty(3)
    M4 = np.empty((4, 4))
    M3 = np.empty((3, 3))
    Lam = np.empty((3, 3))
    n_log = 0
    warnings_before = 0
    for w in BAD_WARNINGS:
        warnings_before += plant.warning_number[w]
    for t in range(n_ticks):
        # --- sensors: encoders (quantized) and joint torque sensors (1 + e) K (θ − L q) + offset + noise
        for f in range(n):
            for m in range(3):
                i = 3 * f + m
                th = plant_qpos[plant_motor_qpos[f, m]]
                lq = 0.0
                for c in range(3):
                    lq += const_L[m, c] * plant_qpos[plant_link_qpos[f, c]]
                st_tau_s[i] = plant_torque_gain[i] * (plant_spring_stiffness[i] * (th - lq)) + plant_torque_offset[i]
                st_tau_s[i] += noise[t, i]
                theta_meas[i] = quantize(th, const_encoder_resolution)
        if faults_on and fault_tick(faults, st_tau_s, theta_meas, st_tau_m_last, const_dt, const_sign_band):
            mj_forward(plant_model_address, plant_data_address)
            return STATUS_SENSOR_FAULT, t
        # --- observer (31)–(37) or finite differences
        if const_use_ekf:
            ekf_update(
                st_ekf_x,
                st_ekf_P,
                theta_meas,
                st_tau_s,
                st_tau_m_last,  # the command of the last tick: the input over [k−1, k]
                const_b_motor,
                const_dt,
                const_q_proc,
                const_r_meas,
                const_sign_band,
            )
            for i in range(nm):
                st_vel_est[i] = st_ekf_x[i, 1]
        else:
            finite_difference(theta_meas, st_theta_prev, const_dt, st_vel_est)
        for i in range(nm):
            st_theta_prev[i] = theta_meas[i]
        for i in range(nm):
            if const_friction_on:
                if const_use_ekf:
                    b, c = st_ekf_x[i, 3], st_ekf_x[i, 4]
                else:
                    b, c = const_fric_fixed[i, 0], const_fric_fixed[i, 1]
                fric[i] = friction_torque(st_vel_est[i], b, c, const_sign_band)
            else:
                fric[i] = 0.0
        # --- command filters: first order on x_d (rate limited; after the ramp, if one), K_x and ξ
        ramp = 1.0
        if cmd_ramp_ticks > 0:
            st_ramp_tick[0] = min(st_ramp_tick[0] + 1, cmd_ramp_ticks)
            ramp = st_ramp_tick[0] / cmd_ramp_ticks
        for f in range(n):
            for k in range(3):
                goal = (
                    cmd_xd[f, k]
                    if cmd_ramp_ticks == 0
                    else cmd_xd_from[f, k] + ramp * (cmd_xd[f, k] - cmd_xd_from[f, k])
                )
                step = const_alpha * (goal - st_xd[f, k])
                st_xd[f, k] += min(max(step, -const_max_step), const_max_step)
                st_xi[f, k] += const_alpha * (cmd_xi[f, k] - st_xi[f, k])
                for j in range(3):
                    st_Kx[f, k, j] += const_alpha * (cmd_K[f, k, j] - st_Kx[f, k, j])
        # --- the damping design (M(q̄), Λ, D_x) runs every const_damping_every ticks of impedance control
        design = False
        if cmd_mode == MODE_IMPEDANCE:
            design = st_design_countdown[0] <= 0
            st_design_countdown[0] = const_damping_every - 1 if design else st_design_countdown[0] - 1
        else:
            st_design_countdown[0] = 0  # the first impedance tick after another mode designs afresh
        # --- controller per finger; with latency the torques join the queue and its oldest ones act
        head = st_queue_head[0]
        for f in range(n):  # whole arrays and the finger's index (a view handed to a call costs an atomic)
            if cmd_mode == MODE_MOTOR_TORQUE:
                for m in range(3):
                    tm[m] = cmd_torque[f, m]
            else:
                # q̄(θ): one warm-started fixed-point step per tick, then kinematics and statics there
                gravity_equilibrium_step(theta_meas, st_gq, const_compliance, const_L_inv, st_qbar, f)
                fold_distal(st_qbar, f, q4)
                finger_fk(q4, ch, f, R, P, A, C, x)
                link_gravity(ch_mass, ch_gravity, f, A, P, C, Jc, st_gq)
                g3[0], g3[1], g3[2] = st_gq[f, 0], st_gq[f, 1], st_gq[f, 2] + st_gq[f, 3]
                matTvec(const_L_inv, g3, g_bar)  # ḡ(θ) = L⁻ᵀ Sᵀ g(S q̄) in motor coordinates
                for k in range(3):
                    st_x_theta[f, k] = x[k]
                if cmd_mode == MODE_IMPEDANCE:
                    point_jacobian(x[0], x[1], x[2], 2, A, P, J4, 0)
                    for r in range(3):  # J3 = J4 S
                        J3[r, 0], J3[r, 1], J3[r, 2] = J4[0, r, 0], J4[0, r, 1], J4[0, r, 2] + J4[0, r, 3]
                    matmul(J3, const_L_inv, Jth)  # J_x(θ) = ∂x/∂θ
                    if design:
                        link_inertia(ch_mass, ch_inertia, f, R, A, Jc, IA, M4)
                        # M̄ = Sᵀ M S + Lᵀ B_θ L: link inertia plus the scaled motor inertia, joint coordinates
                        for a in range(3):
                            for bb in range(3):
                                M3[a, bb] = const_motor_inertia[f, a, bb]
                        for a in range(4):
                            for bb in range(4):
                                M3[min(a, 2), min(bb, 2)] += M4[a, bb]
                        cartesian_inertia(J3, M3, const_singularity_damping, Lam, work)
                        double_diagonalization(Lam, st_Kx[f], st_xi[f], st_D[f], work, st_eig_warm[f])
                    impedance_torque(Jth, x, st_xd, st_Kx, st_D, f, st_vel_est, g_bar, u)
                else:  # MODE_JOINT_POSITION: PD on motor positions with gravity compensation
                    for m in range(3):
                        th, v = theta_meas[3 * f + m], st_vel_est[3 * f + m]
                        u[m] = cmd_kp[f, m] * (cmd_position[f, m] - th) - cmd_kd[f, m] * v + g_bar[m]
                torque_loop(u, f, st_tau_s, const_b_motor, const_b_scaled, fric, tm)
            for m in range(3):
                i = 3 * f + m
                val = min(max(tm[m], plant_ctrl_lo[i]), plant_ctrl_hi[i])
                if latency > 0:
                    val, st_command_queue[head, i] = st_command_queue[head, i], val
                st_tau_m_last[i] = val  # the torque acting over this tick: the EKF's known input at the next
                plant_ctrl[plant_actuator[f, m]] = val
        if latency > 0:
            st_queue_head[0] = (head + 1) % latency
        # --- external force at the fingertip pads (moment arm from the last forward pass)
        if cmd_ext_on:
            for f in range(n):
                b = plant_distal_body[f]
                s = plant_tip_site[f]
                F0, F1, F2 = cmd_ext_force[f, 0], cmd_ext_force[f, 1], cmd_ext_force[f, 2]
                r0 = plant_site_xpos[s, 0] - plant_xipos[b, 0]
                r1 = plant_site_xpos[s, 1] - plant_xipos[b, 1]
                r2 = plant_site_xpos[s, 2] - plant_xipos[b, 2]
                plant_xfrc_applied[b, 0] = F0
                plant_xfrc_applied[b, 1] = F1
                plant_xfrc_applied[b, 2] = F2
                plant_xfrc_applied[b, 3] = r1 * F2 - r2 * F1
                plant_xfrc_applied[b, 4] = r2 * F0 - r0 * F2
                plant_xfrc_applied[b, 5] = r0 * F1 - r1 * F0
        # --- record the tick: sensor values, commands and the true state they were computed from
        if log_every > 0 and t % log_every == 0 and n_log < log_motor.shape[0]:
            for f in range(n):
                for m in range(3):
                    i = 3 * f + m
                    log_motor[n_log, i, LOG_VELOCITY] = plant_qvel[plant_motor_dof[f, m]]
                    log_motor[n_log, i, LOG_VELOCITY_ESTIMATE] = st_vel_est[i]
                    log_motor[n_log, i, LOG_VISCOUS] = st_ekf_x[i, 3] if const_use_ekf else const_fric_fixed[i, 0]
                    log_motor[n_log, i, LOG_COULOMB] = st_ekf_x[i, 4] if const_use_ekf else const_fric_fixed[i, 1]
                    log_motor[n_log, i, LOG_MOTOR_TORQUE] = st_tau_m_last[i]
                    log_motor[n_log, i, LOG_JOINT_TORQUE] = st_tau_s[i]
                    log_motor[n_log, i, LOG_ENCODER] = theta_meas[i]
                for k in range(4):  # true fingertip from the true link joints (site_xpos lags a step)
                    q4[k] = plant_qpos[plant_link_qpos[f, k]]
                finger_fk(q4, ch, f, R, P, A, C, x)
                for k in range(3):
                    log_finger[n_log, f, LOG_TIP, k] = x[k]
                    log_finger[n_log, f, LOG_TIP_THETA, k] = st_x_theta[f, k]
                    log_finger[n_log, f, LOG_TARGET, k] = st_xd[f, k]
            n_log += 1
        for _ in range(plant_n_sub):
            mj_step(plant_model_address, plant_data_address)
        if samples_every > 0 and (t + 1) % samples_every == 0 and t + 1 < n_ticks:  # the last: after mj_forward
            _sample(samples, (t + 1) // samples_every - 1, plant, st, ch, const)
        # --- instability: a non-finite or runaway velocity on any dof (hand or free object) ends the run
        for k in range(plant_qvel.shape[0]):
            v = plant_qvel[k]
            if not np.isfinite(v) or abs(v) > VELOCITY_LIMIT:
                mj_forward(plant_model_address, plant_data_address)
                return STATUS_UNSTABLE, t + 1
    mj_forward(plant_model_address, plant_data_address)  # positions, sensors and contacts of the final state
    if samples_every > 0 and n_ticks % samples_every == 0:
        _sample(samples, n_ticks // samples_every - 1, plant, st, ch, const)
    if n_ticks > 0:  # the sensed force of the last readings, which an observation shows (Hand.estimated_tip_force)
        force_estimates(
            st_theta_prev,
            st_tau_s,
            np.zeros((n, 3)),
            const.tip_length,
            const.tip_radius,
            ch,
            const_compliance,
            const_L_inv,
            st.force_estimate,
        )
    warnings_after = 0
    for w in BAD_WARNINGS:
        warnings_after += plant.warning_number[w]
    return (STATUS_OK if warnings_after == warnings_before else STATUS_MUJOCO_WARNING), n_ticks


def entry_point(args: tuple, function=None):
    """The compiled ``function`` (default :func:`run_ticks`) for the numba types of ``args`` (compiled or loaded
    from the cache if needed), to be called without numba's per-call type dispatch (about 12 µs of Python per
    call for the kernel's named tuples).  Later calls must pass arguments of the same types: C-contiguous
    arrays of the same dtypes and dimensions."""
    function = run_ticks if function is None else function
    sig = tuple(function.typeof_pyval(a) for a in args)
    if sig not in function.overloads:
        function.compile(sig)
    return function.overloads[sig].entry_point
