"""What :class:`~dlrhit_gym.sim.hand.Hand` tells: the TRUE state of the simulation (fingertips, contact forces,
joints), what its sensors read at the last tick (encoders, torque sensors, the observer's estimates) and the
contact force estimated from them.  A mixin of ``Hand``: it reads, it never advances the simulation."""

from __future__ import annotations

import numpy as np

from . import _kernel
from .arrays import as_float_array
from .force_estimate import force_estimates, sampled_force_estimates
from .kinematics import L_INV
from .records import ContactSamples


class HandReadings:
    """The measurements of :class:`~dlrhit_gym.sim.hand.Hand`, TRUE and sensed."""

    def tip_position(self) -> np.ndarray:
        """TRUE link-side fingertip pad positions (n,3), world frame [m]."""
        return self.data.site_xpos[self.index.tip_site].copy()

    def tip_force(self) -> np.ndarray:
        """TRUE net contact force on each fingertip (n,3), world frame [N] (acting on the finger): MuJoCo's
        contact sensor ``<f>_tip_force`` (reduce="netforce"), which reports the finger's force on its partners."""
        return -self._sensordata[self._tip_force_rows]

    @property
    def time(self) -> float:
        return float(self.data.time)

    def motor_positions(self) -> np.ndarray:
        """TRUE motor positions θ (n,3) [rad] (link side of the gear)."""
        return self.data.qpos[self.index.motor_qpos].copy()

    def joint_positions(self) -> np.ndarray:
        """TRUE link joint positions (n,4): abduction, flexion, middle, distal [rad]."""
        return self.data.qpos[self.index.link_qpos].copy()

    def encoder_positions(self) -> np.ndarray:
        """Encoder readings of the motor positions (n,3) at the last tick [rad]."""
        return self._theta_prev.reshape(self.n, 3).copy()

    def joint_torques(self) -> np.ndarray:
        """Torque-sensor readings τ_s = K (θ − L q) (n,3) at the last tick [N·m], motor coordinates."""
        return self._tau_s.reshape(self.n, 3).copy()

    def velocity_estimate(self) -> np.ndarray:
        """The observer's motor velocities (n,3) [rad/s]."""
        return self._vel_est.reshape(self.n, 3).copy()

    def friction_estimate(self) -> np.ndarray:
        """The friction the compensation uses (n,3,2): viscous b [N·m·s/rad] and Coulomb c [N·m]."""
        if self.observer == "ekf":
            return self._ekf_x[:, 3:5].reshape(self.n, 3, 2).copy()
        return self._fric_fixed.reshape(self.n, 3, 2).copy()

    def readings(self) -> np.ndarray:
        """Per finger (n,15) what the sensors read and the controller derives from them at the last tick: encoders
        θ (3), the observer's θ̇ (3), torque sensors τ_s (3), x(q̄(θ)) (3) and the estimated contact force at the
        pad point (3): :meth:`encoder_positions`, :meth:`velocity_estimate`, :meth:`joint_torques`,
        :meth:`controller_tip_position`, :meth:`estimated_tip_force`, in one array."""
        n = self.n
        parts = (self._theta_prev, self._vel_est, self._tau_s, self._x_theta, self._tip_force_estimate)
        return np.concatenate([p.reshape(n, 3) for p in parts], axis=1)

    def controller_tip_position(self) -> np.ndarray:
        """The controller's fingertip x(q̄(θ)) (n,3) from the encoders at the last tick [m]."""
        return self._x_theta.copy()

    def estimated_tip_force(self, normals=None) -> np.ndarray:
        """Contact force on each fingertip (n,3) [N] estimated from sensors alone (quasi-static): the links
        balance ``Lᵀ τ_s + J_qᵀ F = g``, so ``F = J_θ(q̄)⁻ᵀ (ḡ(θ) − τ_s)`` (see :mod:`dlrhit_gym.sim.force_estimate`).

        ``normals`` (n,3): for a finger with a non-zero row the force is taken to act where a surface of
        that unit normal touches the fingertip capsule, instead of at the pad point (under friction the
        moment arm matters).
        """
        if normals is None:  # at the pad point: the kernel estimated it from its last readings
            return self._tip_force_estimate.copy()
        return self._force_estimate(self._theta_prev, self._tau_s, normals)

    def sampled_force_estimates(self, samples: ContactSamples, normals=None) -> np.ndarray:
        """The estimate of :meth:`estimated_tip_force` (S,n,3) [N] at each tick of ``samples``
        (:meth:`run_sampled`), from the encoder and torque-sensor readings of that tick."""
        enc = np.ascontiguousarray(samples.encoder.reshape(samples.encoder.shape[0], -1))
        tau = np.ascontiguousarray(samples.joint_torque.reshape(enc.shape))
        args = (enc, tau, *self._estimate_constants(normals), np.empty((enc.shape[0], self.n, 3)))
        if self._sampled_force_estimates is None:  # every env step: skip numba's type dispatch as for the kernel
            self._sampled_force_estimates = _kernel.entry_point(args, sampled_force_estimates)
        return self._sampled_force_estimates(*args)

    def _force_estimate(self, theta: np.ndarray, tau_s: np.ndarray, normals) -> np.ndarray:
        args = (theta, tau_s, *self._estimate_constants(normals), np.empty((self.n, 3)))
        if self._force_estimates is None:  # called every env step: skip numba's type dispatch as for the kernel
            self._force_estimates = _kernel.entry_point(args, force_estimates)
        return self._force_estimates(*args)

    def _estimate_constants(self, normals) -> tuple:
        """The arguments of the force estimate after the readings: surface normals, capsule, model."""
        g, n = self.params.geometry, self.n
        nrm = np.zeros((n, 3)) if normals is None else as_float_array(normals, "normals", (n, 3))
        return nrm, g.distal_length, g.tip_radius, self._chains, self._compliance, L_INV
