"""What :class:`~dlrhit_gym.sim.hand.Hand` is told: the impedance command (x_d, K_x, ξ, the ramp, the
stiffness compensation), the joint-position and the motor-torque modes.  A mixin of ``Hand``: it sets the
command arrays that :meth:`Hand.run <dlrhit_gym.sim.hand.Hand.run>` hands to the compiled loop, and never
runs the simulation itself."""

from __future__ import annotations

import math
import warnings

import numpy as np

from . import _kernel, stability
from .arrays import as_float_array, diagonal_matrices
from .params import DISTAL_MAP

MAX_SPRING_SHARE = 0.8  # stiffness compensation: the largest share of the fingertip compliance left to the springs


class HandCommands:
    """The commands of :class:`~dlrhit_gym.sim.hand.Hand` (see there for the attributes they set)."""

    @property
    def target(self) -> np.ndarray:
        """The commanded virtual equilibrium x_d (n,3), world frame [m]."""
        return self._xd_cmd.copy()

    @property
    def stiffness(self) -> np.ndarray:
        """The commanded Cartesian stiffness K_x (n,3,3) [N/m] (what the fingertip should feel)."""
        return self._K_felt.copy()

    @property
    def motor_side_stiffness(self) -> np.ndarray:
        """The stiffness (n,3,3) [N/m] the impedance law (22) applies to x(θ): K_x, or with
        ``stiffness_compensation`` the K′ of :meth:`set_target`."""
        return self._K_cmd.copy()

    @property
    def damping_ratio(self) -> np.ndarray:
        """The commanded damping ratios ξ (n,3)."""
        return self._xi_cmd.copy()

    def set_target(
        self, x_d, stiffness=None, damping_ratio=None, ramp: float = 0.0, check_stability: bool = True
    ) -> None:
        """Impedance mode: virtual equilibrium ``x_d`` (n,3) [m], ``stiffness`` (n,3) diagonal or (n,3,3)
        SPD [N/m], ``damping_ratio`` scalar, (n,) or (n,3).  Changes pass the in-loop first-order filter.
        ``ramp`` > 0 [s]: x_d moves there linearly over that time, from where the last command (or its
        ramp) had brought it, instead of in one step (as robosuite's linear interpolator does).
        ``check_stability``: warn (:class:`~dlrhit_gym.sim.stability.StabilityWarning`) where new gains leave the
        benchmarked stable region (the envs, whose policies explore the whole gain box, do not: a diverging
        episode is truncated there).

        With ``stiffness_compensation`` every call (every command) recomputes the motor-side stiffness
        K′ = (K_x⁻¹ − J C Jᵀ)⁻¹ at the posture q̄(θ) of that moment and holds it until the next call: a
        constant SPD stiffness keeps the impedance law a conservative spring, so the loop stays passive
        between commands (a K′ that followed the posture every tick would not derive from a potential).
        """
        n = self.n
        xd = as_float_array(x_d, "x_d", (n, 3))
        K = xi = None
        if stiffness is not None:
            k = np.asarray(stiffness, dtype=float)
            if k.shape in ((3,), (n, 3)) or k.ndim == 0:  # diagonal: SPD exactly where every entry is > 0
                diagonal = as_float_array(k, "stiffness", (n, 3), broadcast=True)
                if not np.all(diagonal > 0):
                    raise ValueError("stiffness must be symmetric positive definite (diagonal entries > 0)")
                K = diagonal_matrices(diagonal)
            else:
                K = as_float_array(k, "stiffness", (n, 3, 3))
                if not np.allclose(K, np.swapaxes(K, 1, 2)) or np.any(np.linalg.eigvalsh(K) <= 0):
                    raise ValueError("stiffness must be symmetric positive definite (diagonal entries > 0)")
        if damping_ratio is not None:
            xi = np.asarray(damping_ratio, dtype=float)
            if xi.ndim == 1 and xi.shape == (n,):
                xi = xi[:, None]
            xi = as_float_array(xi, "damping_ratio", (n, 3), broadcast=True)
            if np.any(xi <= 0):
                raise ValueError(f"damping_ratio must be > 0, got {xi}")
        if not isinstance(ramp, (int, float)) or not math.isfinite(ramp) or ramp < 0:
            raise ValueError(f"ramp must be a duration >= 0 [s], got {ramp!r}")
        self._command_impedance(xd, K, xi, int(round(ramp * self.control_hz)))
        if check_stability and (K is not None or xi is not None):
            stability.warn_if_unstable(self._K_cmd, self._xi_cmd, self.params.controller.inertia_scale, self.control_hz)

    def _command_impedance(
        self, x_d: np.ndarray, K: np.ndarray | None = None, xi: np.ndarray | None = None, ramp_ticks: int = 0
    ) -> None:
        """:meth:`set_target`'s command without its checks and conversions, for callers that made the arrays as
        it would (the envs' controls, every step): ``x_d`` (n,3) finite, ``K`` (n,3,3) SPD or None (keep),
        ``xi`` (n,3) > 0 or None (keep), all C-contiguous float64 and not written to afterwards; ``ramp_ticks``
        control ticks of the linear ramp (0: a step).  Internal: arrays of another dtype, shape or layout reach
        the compiled loop unchecked (wrong physics, or a crash)."""
        if K is not None:
            self._K_felt = K
        if xi is not None:
            self._xi_cmd = xi
        if self.stiffness_compensation or K is not None:
            self._K_cmd = self._motor_side_stiffness(self._K_felt, stacklevel=4)  # the caller of set_target
        if self._ramp_ticks > 0:  # start from where the running ramp is now
            s = self._ramp_tick[0] / self._ramp_ticks
            self._xd_from = self._xd_from + s * (self._xd_cmd - self._xd_from)
        else:
            self._xd_from = self._xd_cmd
        self._ramp_ticks = ramp_ticks
        self._ramp_tick[0] = 0
        self._xd_cmd = x_d
        self._mode = _kernel.MODE_IMPEDANCE

    def _motor_side_stiffness(self, K: np.ndarray, stacklevel: int = 3) -> np.ndarray:
        """K (n,3,3) itself, or with ``stiffness_compensation`` K′ = (K⁻¹ − S)⁻¹ with S = J C Jᵀ the
        Cartesian compliance of the joint springs at the controller's posture q̄(θ) (J = ∂x/∂q).

        K′ exists while ρ = λ_max(K^½ S K^½) < 1; K is scaled down to ρ = :data:`MAX_SPRING_SHARE` (K′ at most
        1/(1 − ρ) = 5 × K) with a :class:`~dlrhit_gym.sim.stability.StabilityWarning` beyond."""
        if not self.stiffness_compensation:
            return K.copy()
        out = np.empty_like(K)
        for f in range(self.n):
            J = self.chains.tip_jacobian(f, DISTAL_MAP @ self._qbar[f]) @ DISTAL_MAP
            S = J @ self._compliance[f] @ J.T
            w, V = np.linalg.eigh(K[f])
            root = (V * np.sqrt(w)) @ V.T
            rho = float(np.linalg.eigvalsh(root @ S @ root).max())
            Kf = K[f]
            if rho > MAX_SPRING_SHARE:
                Kf = K[f] * (MAX_SPRING_SHARE / rho)
                limit = 1.0 / float(np.linalg.eigvalsh(S).max())
                warnings.warn(
                    f"{self.fingers[f]}: stiffness_compensation cannot make the fingertip feel this stiffness at this"
                    f" posture (the joint springs alone give {limit:.0f} N/m along their softest direction);"
                    f" scaled to {MAX_SPRING_SHARE / rho:.2f} of the command",
                    stability.StabilityWarning,
                    stacklevel=stacklevel,
                )
            Kp = np.linalg.inv(np.linalg.inv(Kf) - S)
            out[f] = 0.5 * (Kp + Kp.T)
        return out

    def set_motor_position_target(self, theta_d, kp, kd) -> None:
        """Joint-position mode: PD on motor positions (n,3) [rad] with gains [N·m/rad], [N·m·s/rad],
        gravity compensation and the same torque loop — for comparisons with impedance control."""
        n = self.n
        self._pos_cmd = as_float_array(theta_d, "theta_d", (n, 3))
        self._kp = as_float_array(kp, "kp", (n, 3), broadcast=True)
        self._kd = as_float_array(kd, "kd", (n, 3), broadcast=True)
        self._mode = _kernel.MODE_JOINT_POSITION

    def set_motor_torque(self, torque) -> None:
        """Motor-torque mode: τ_m (n,3) [N·m] straight to the motors (clipped to their limits)."""
        self._torque_cmd = as_float_array(torque, "torque", (self.n, 3))
        self._mode = _kernel.MODE_MOTOR_TORQUE
