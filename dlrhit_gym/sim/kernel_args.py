"""The compiled loop's named tuples (:mod:`dlrhit_gym.sim._kernel`) built from a :class:`~dlrhit_gym.Hand`: the
plant (views of MjData, indices, springs, limits), the controller's constants (from ``params``) and its state
arrays (updated in place by the kernel).  Each builder takes the ``Hand`` itself and reads its arrays; this
module does not import :mod:`dlrhit_gym.sim.hand`, which imports it (no import circle, not even for types)."""

from __future__ import annotations

import numpy as np

from . import _kernel
from .kinematics import L_INV
from .params import COUPLING


def _joint_space_inertia(b_scaled: np.ndarray) -> np.ndarray:
    """Lᵀ diag(B_θ) L (n,3,3) of every finger from the motors' scaled inertias (3n,): the motor part of M̄."""
    L = COUPLING
    out = np.zeros((b_scaled.size // 3, 3, 3))
    for f in range(out.shape[0]):
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for k in range(3):  # the kernel's former summation order: bit-identical
                    acc += L[k, a] * b_scaled[3 * f + k] * L[k, b]
                out[f, a, b] = acc
    return out


def plant(hand) -> _kernel.Plant:
    """The plant as the kernel takes it: views of MjData, indices, the springs and torque limits now."""
    m, d, ix = hand.model, hand.data, hand.index
    lo, hi = m.actuator_ctrlrange[ix.actuator.ravel()].T
    return _kernel.Plant(
        m._address,
        d._address,
        hand.n_sub,
        d.qpos,
        d.qvel,
        d.ctrl,
        d.xfrc_applied,
        d.site_xpos,
        d.xipos,
        d.sensordata,
        ix.motor_qpos,
        ix.link_qpos,
        ix.motor_dof,
        ix.actuator,
        ix.tip_site,
        ix.distal_body,
        ix.tip_force_adr,
        np.ascontiguousarray(m.tendon_stiffness[ix.tendon].ravel()),
        hand._torque_gain,
        hand._torque_offset,
        np.ascontiguousarray(lo),
        np.ascontiguousarray(hi),
        d.warning.number,
    )


def constants(hand) -> _kernel.Constants:
    """What the controller knows and how it is tuned (from ``params``)."""
    s, o, c = hand._sensor_model, hand.params.observer, hand.params.controller  # the nominal sensor model
    res = 0.0 if s.perfect else s.encoder_resolution
    r_meas = np.array([max(res * res / 12.0, 1e-14), max((0.0 if s.perfect else s.torque_noise) ** 2, 1e-10)])
    q_proc = np.array([0.0, o.velocity_process, o.torque_process, o.viscous_process, o.coulomb_process])
    tc = c.target_time_constant
    alpha = 1.0 if tc <= 0 else hand.dt / (tc + hand.dt)
    b_scaled = c.inertia_scale * hand._b_motor
    return _kernel.Constants(
        hand.dt,
        COUPLING,
        L_INV,
        hand._compliance,
        hand._b_motor,
        b_scaled,
        _joint_space_inertia(b_scaled),
        c.singularity_damping,
        res,
        hand.observer == "ekf",
        q_proc,
        r_meas,
        o.sign_band,
        hand._fric_fixed,
        hand.friction_compensation,
        alpha,
        c.max_target_rate * hand.dt,
        damping_every(hand.control_hz, c.damping_design_hz),
        hand.params.geometry.distal_length,
        hand.params.geometry.tip_radius,
    )


def damping_every(control_hz: float, hz) -> int:
    """Ticks between two damping designs at ``params.controller.damping_design_hz`` (at least every tick)."""
    if not isinstance(hz, (int, float)) or not np.isfinite(hz) or hz <= 0:
        raise ValueError(f"params.controller.damping_design_hz must be a positive number of Hz, got {hz!r}")
    return max(1, int(round(control_hz / hz)))


def state(hand) -> _kernel.State:
    """The controller's state arrays (updated in place by the kernel)."""
    return _kernel.State(
        hand._ekf_x,
        hand._ekf_P,
        hand._theta_prev,
        hand._xd,
        hand._Kx,
        hand._xi,
        hand._qbar,
        hand._gq,
        hand._eig_warm,
        hand._vel_est,
        hand._tau_m_last,
        hand._tau_s,
        hand._x_theta,
        hand._D,
        hand._design_countdown,
        hand._command_queue,
        hand._queue_head,
        hand._ramp_tick,
        hand._tip_force_estimate,
    )
