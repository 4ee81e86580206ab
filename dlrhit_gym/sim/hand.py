"""``Hand``: the simulated DLR/HIT Hand II under the paper's controller — the public API.  This module builds,
resets and runs it; what it is told is :mod:`.hand_commands`, what it tells is :mod:`.hand_readings` (mixins).

>>> hand = Hand(scene="wall", fingers=("index",), seed=0)
>>> hand.reset()
>>> hand.set_target(hand.target + [0.0, 0.0, -0.005], stiffness=[[500, 500, 500]])
>>> hand.run(0.5)
>>> hand.tip_position(), hand.tip_force()

Each control tick (default 5 kHz) runs, compiled and without Python: encoder quantization and
torque-sensor noise → EKF velocity/friction observer (31)–(37) → Cartesian impedance law (22) on
motor positions with gravity compensation ḡ(θ) and double-diagonalization damping → torque loop
(7)–(9) with friction compensation → ``mj_step`` (see :mod:`dlrhit_gym.sim._kernel`).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Iterator
from contextlib import contextmanager

import mujoco
import numpy as np

from . import _kernel, faults, kernel_args, stability
from .arrays import all_finite, as_float_array, diagonal_matrices, norm  # noqa: F401  (0.1.0 had them here)
from .friction import FrictionParams, load_friction_params
from .hand_commands import MAX_SPRING_SHARE, HandCommands  # noqa: F401  (MAX_SPRING_SHARE: as in 0.1.0)
from .hand_readings import HandReadings
from .kinematics import FingerChains, joint_compliance
from .mjcf import MOTORS, SCENES, SURFACE_SCENES, TIMESTEP
from .model import HandIndex, load_model, validate_fingers
from .observer import ekf_initial_state
from .params import COUPLING, DISTAL_MAP, FINGERS, HandParams
from .records import ContactSamples, RunRecord, SimulationUnstable, Surface, Trace
from .sensors import TorqueNoise

OBSERVERS = ("ekf", "fd")
PHYSICS_HZ = round(1.0 / TIMESTEP)


class Hand(HandCommands, HandReadings):
    """The DLR/HIT Hand II with elastic differential transmissions under Cartesian impedance control.

    Parameters
    ----------
    scene : "free" | "wall" | "table" | "roller"
    fingers : subset of ("thumb", "index", "middle", "ring", "little"); only these are simulated.
    seed : seeds sensor noise (``reset(seed=...)`` re-seeds).
    friction_compensation : add the observer's friction estimate to the motor torque.
    observer : "ekf" (the paper's EKF) or "fd" (finite differences of the encoder, for comparison).
    control_hz : controller rate; must divide the 5 kHz physics rate.
    params : :class:`~dlrhit_gym.sim.params.HandParams` (every physical number; override per instance).
    perfect_sensors : no encoder quantization and no torque noise.
    friction_params : the motor model the controller believes in — inertia B (torque loop (7)–(9), EKF,
        damping design) and friction β, α (compensation without the EKF, the EKF's prior): a list of
        :class:`~dlrhit_gym.sim.friction.FrictionParams`, 3 per finger in model order, or the path of a file that
        ``dlrhit-gym identify --out`` wrote; default: the nominal values of ``params.drive``.
    stiffness_compensation : (beyond the paper) command the motor-side stiffness
        K′ = (K_x⁻¹ − J C Jᵀ)⁻¹, C = (LᵀKL)⁻¹ the joint springs' compliance, so that the fingertip feels K_x
        instead of K_x in series with the springs; see :meth:`set_target`.
    fault_monitor : check every sensor reading in the loop (:mod:`~dlrhit_gym.sim.faults`: range, encoder rate,
        flatline, torque–encoder consistency); a flagged reading stops the run at its tick and raises
        :class:`~dlrhit_gym.sim.faults.SensorFaultDetected` (:attr:`sensor_fault` holds the report; reset after).
        :meth:`inject_sensor_fault` schedules a fault (with or without the monitor).
    """

    def __init__(
        self,
        scene: str = "free",
        fingers=FINGERS,
        seed: int | None = None,
        friction_compensation: bool = True,
        observer: str = "ekf",
        control_hz: float | None = None,
        params: HandParams | None = None,
        perfect_sensors: bool | None = None,
        friction_params: list[FrictionParams] | str | os.PathLike | None = None,
        stiffness_compensation: bool = False,
        fault_monitor: bool = False,
    ):
        if scene not in SCENES:
            raise ValueError(f"scene must be one of {SCENES}, got {scene!r}")
        if observer not in OBSERVERS:
            raise ValueError(f"observer must be one of {OBSERVERS}, got {observer!r}")
        params = params or HandParams()
        if perfect_sensors is not None:
            params = dataclasses.replace(params, sensors=dataclasses.replace(params.sensors, perfect=perfect_sensors))
        control_hz = float(params.controller.control_hz if control_hz is None else control_hz)
        n_sub = PHYSICS_HZ / control_hz if control_hz > 0 else 0.0
        if control_hz <= 0 or abs(n_sub - round(n_sub)) > 1e-9:
            valid = [PHYSICS_HZ // k for k in (1, 2, 4, 5, 10, 20) if PHYSICS_HZ % k == 0]
            raise ValueError(f"control_hz must divide the physics rate {PHYSICS_HZ} Hz, e.g. {valid}; got {control_hz}")
        c0 = params.controller  # warn (StabilityWarning) for gains outside the benchmarked stable region
        stability.warn_if_unstable(c0.stiffness, c0.damping_ratio, c0.inertia_scale, control_hz)
        self.scene = scene
        self.fingers = validate_fingers(fingers)
        self.params = params
        self._sensor_model = params.sensors  # what the controller assumes (an env's randomisation leaves it)
        self.observer = observer
        self.friction_compensation = bool(friction_compensation)
        self.stiffness_compensation = bool(stiffness_compensation)
        self.fault_monitor = bool(fault_monitor)
        self.control_hz = control_hz
        self.n_sub = int(round(n_sub))
        self.dt = 1.0 / control_hz
        kernel_args.damping_every(control_hz, params.controller.damping_design_hz)  # a bad value fails here
        self.model = load_model(scene, self.fingers, params)
        self.data = mujoco.MjData(self.model)
        self.index = HandIndex.build(self.model, self.fingers)
        self.chains = FingerChains.from_model(self.model, self.index)
        n = len(self.fingers)
        self.n = n
        d = params.drive
        self._k_ctrl = np.tile(np.asarray(d.stiffness, float), n)
        self._compliance = np.array([joint_compliance(d.stiffness)] * n)
        if friction_params is None:
            friction_params = [FrictionParams(d.inertia[m], d.viscous[m], d.coulomb[m]) for m in range(3)] * n
        elif isinstance(friction_params, (str, os.PathLike)):
            friction_params = load_friction_params(friction_params, [f"{f}_{m}" for f in self.fingers for m in MOTORS])
        friction_params = list(friction_params)
        if len(friction_params) != 3 * n or not all(isinstance(fp, FrictionParams) for fp in friction_params):
            raise ValueError(
                f"friction_params must be {3 * n} FrictionParams (3 per finger) or the path of a file of "
                f"`dlrhit-gym identify --out`, got {friction_params!r}"
            )
        if not all(fp.inertia > 0 and np.isfinite([fp.viscous, fp.coulomb]).all() for fp in friction_params):
            raise ValueError(f"friction_params need inertia > 0 and finite friction, got {friction_params!r}")
        self.friction_params = tuple(friction_params)
        self._b_motor = np.array([fp.inertia for fp in friction_params], float)
        self._fric_fixed = np.array([[fp.viscous, fp.coulomb] for fp in friction_params], float)
        self._sensordata = self.data.sensordata  # a view of MjData (its arrays never move)
        self._tip_force_rows = self.index.tip_force_adr[:, None] + np.arange(3)
        self._surface_mocap = self.model.body("surface").mocapid[0] if scene in SURFACE_SCENES else -1
        self._mount = self.model.joint("surface_spring").id if params.mount and scene in SURFACE_SCENES else -1
        self._noise = TorqueNoise(np.random.default_rng(seed), 3 * len(self.fingers))
        self._seed = seed
        self._records: list[RunRecord] | None = None
        # the compiled functions for this hand's argument types
        self._run_ticks = self._force_estimates = self._sampled_force_estimates = None
        n_motors = 3 * len(self.fingers)
        self._no_log = _kernel.Log(0, np.zeros((0, n_motors, len(_kernel.MOTOR_LOG))), np.zeros((0, 1, 3, 3)))
        self._no_samples = self._samples_buffer(0, 0, None)
        self._no_contact = self._contact_samples(self._no_samples)  # what a run without samples returns
        self.surface: Surface | None = None
        self._torque_sensor_errors: tuple[np.ndarray, np.ndarray] | None = None
        self.reset(seed)

    # ------------------------------------------------------------------ reset and state
    def reset(self, seed: int | None = None, posture: np.ndarray | None = None) -> None:
        """Rest at the mid-range posture (or ``posture`` (n,3): abduction, flexion, middle [rad]).

        The motors are placed where the springs hold the links against gravity, the controller's
        target is the current fingertip position and the surface (if any) is placed at the fingertips.
        """
        if seed is not None:
            self._noise = TorqueNoise(np.random.default_rng(seed), 3 * self.n)
        m, d, ix, n = self.model, self.data, self.index, self.n
        ps = self.params.posture
        if posture is None:
            q3 = np.array([ps.reset[f] for f in self.fingers])
        else:
            q3 = as_float_array(posture, "posture", (n, 3))
        mujoco.mj_resetData(m, d)
        k_plant = m.tendon_stiffness[ix.tendon]
        theta = np.empty((n, 3))
        for f in range(n):
            q4 = DISTAL_MAP @ q3[f]
            d.qpos[ix.link_qpos[f]] = q4
            g3 = DISTAL_MAP.T @ self.chains.holding_torque(f, q4)
            # statics: Lᵀ K (θ − L q) = Sᵀ g(q)
            theta[f] = COUPLING @ q3[f] + np.linalg.solve(COUPLING.T, g3) / k_plant[f]
            d.qpos[ix.motor_qpos[f]] = theta[f]
        mujoco.mj_forward(m, d)
        th = theta.ravel()
        fr = self._fric_fixed
        s = self.params.sensors  # the plant's sensors (an env's randomisation may change them)
        gain_error, offset = self._torque_sensor_errors or (s.torque_gain_error, s.torque_offset)
        self._torque_gain = np.broadcast_to(1.0 + np.asarray(gain_error, float), (n, 3)).ravel().copy()
        self._torque_offset = np.broadcast_to(np.asarray(offset, float), (n, 3)).ravel().copy()
        spring = k_plant.ravel() * (th - (q3 @ COUPLING.T).ravel())  # the torques that hold the rest posture
        # the sensors read the plant's springs, with their gain and offset errors (no noise at rest)
        self._tau_s = self._torque_gain * spring + self._torque_offset
        self._ekf_x, self._ekf_P = ekf_initial_state(th, self._tau_s, fr[:, 0], fr[:, 1])
        self._theta_prev = th.copy()
        self._vel_est = np.zeros(3 * n)
        self._tau_m_last = self._tau_s.copy()
        self._command_queue = np.tile(spring, (s.latency_ticks, 1))  # in flight at reset: the holding torques
        self._queue_head = np.zeros(1, dtype=np.int64)
        self._qbar = np.array([self.chains.equilibrium(f, theta[f], self._k_ctrl[3 * f : 3 * f + 3]) for f in range(n)])
        self._gq = np.array([self.chains.holding_torque(f, DISTAL_MAP @ self._qbar[f]) for f in range(n)])
        self._x_theta = np.array([self.chains.tip_position(f, DISTAL_MAP @ self._qbar[f]) for f in range(n)])
        c = self.params.controller
        self._xd_cmd = self._x_theta.copy()
        self._xd = self._x_theta.copy()
        self._xd_from = self._x_theta.copy()
        self._ramp_ticks = 0
        self._ramp_tick = np.zeros(1, dtype=np.int64)
        self._K_felt = np.tile(np.eye(3) * c.stiffness, (n, 1, 1))
        self._K_cmd = self._motor_side_stiffness(self._K_felt)
        self._Kx = self._K_cmd.copy()
        self._xi_cmd = np.full((n, 3), c.damping_ratio)
        self._xi = self._xi_cmd.copy()
        self._eig_warm = np.tile(np.eye(3), (n, 1, 1))  # damping-design eigenvectors, warm start
        self._D = np.zeros((n, 3, 3))  # designed at the first tick
        self._design_countdown = np.zeros(1, dtype=np.int64)
        self._mode = _kernel.MODE_IMPEDANCE
        self._pos_cmd = theta.copy()
        self._kp = np.zeros((n, 3))
        self._kd = np.zeros((n, 3))
        self._torque_cmd = np.zeros((n, 3))
        self._ext_force = np.zeros((n, 3))
        self._ext_on = False
        self.unstable_reason: str | None = None
        self._chains = self.chains.compiled()
        self._tip_force_estimate = self._force_estimate(th, self._tau_s, None)  # the kernel's after each run
        # the kernel's named tuples: the plant's springs as they are at reset, the state arrays of this reset
        self._plant, self._state = kernel_args.plant(self), kernel_args.state(self)
        self._constants = None  # built at the next run from the params then (a new params object rebuilds it)
        self.sensor_fault: faults.FaultReport | None = None  # what the monitor flagged (None: nothing)
        self.injected_fault: faults.SensorFault | None = None
        self._faults = faults.kernel_faults(self, self.fault_monitor)
        if self.scene in SURFACE_SCENES:
            self._place_default_surface()

    def _place_default_surface(self) -> None:
        ps = self.params.posture
        tips = self.tip_position()
        if self.scene == "wall":
            # facing the pad of the first finger (index for the paper's single-finger experiments)
            f = self.fingers.index("index") if "index" in self.fingers else 0
            pad = self.data.xmat[self.index.distal_body[f]].reshape(3, 3)[:, 1]
            self.set_surface(tips[f] + ps.wall_distance * pad, -pad)
        else:
            low = tips[:, 2].min() - self.params.geometry.tip_radius
            self.set_surface([tips[:, 0].mean(), tips[:, 1].mean(), low - ps.table_gap], [0.0, 0.0, 1.0])

    def set_torque_sensor_errors(self, gain_error=None, offset=None) -> None:
        """Per-sensor calibration errors of the joint torque sensors, (n,3) each (motor order), from the next
        :meth:`reset` on: a sensor reads (1 + gain_error) τ + offset [N·m] (plus noise).  Both None: every
        sensor has ``params.sensors.torque_gain_error`` and ``torque_offset`` again.  The controller is not
        told: it takes the readings as the joint torques (as a real one would)."""
        if gain_error is None and offset is None:
            self._torque_sensor_errors = None
            return
        s, shape = self.params.sensors, (self.n, 3)
        gain = as_float_array(s.torque_gain_error if gain_error is None else gain_error, "gain_error", shape, True)
        off = as_float_array(s.torque_offset if offset is None else offset, "offset", shape, True)
        if np.any(gain <= -1.0):
            raise ValueError(f"gain_error must be > -1 (a sensor reading (1 + gain_error) τ), got {gain!r}")
        self._torque_sensor_errors = (gain, off)

    def set_surface_stiffness(self, stiffness: float) -> None:
        """The stiffness [N/m] of the spring under a mounted surface (``params.mount``, a
        :class:`~dlrhit_gym.sim.params.SurfaceMount`), its damping 2 ζ √(k m) with the mount's ζ and plate mass;
        from now on.  ValueError without a mount or outside the mount's ``safe_stiffness``."""
        mount = self.params.mount
        if self._mount < 0 or mount is None:
            raise ValueError("this hand's surface has no spring: build it with params.mount (a SurfaceMount)")
        lo, hi = mount.safe_stiffness
        k = float(stiffness)
        if not lo <= k <= hi:
            raise ValueError(f"surface stiffness must lie in the mount's safe range [{lo:g}, {hi:g}] N/m, got {k!r}")
        self.model.jnt_stiffness[self._mount] = k
        self.model.dof_damping[self.model.jnt_dofadr[self._mount]] = 2.0 * mount.damping_ratio * np.sqrt(k * mount.mass)

    def surface_deflection(self) -> float:
        """How far the mounted surface is pushed in along its normal from its rest [m] (0 without a mount)."""
        return -float(self.data.qpos[self.model.jnt_qposadr[self._mount]]) if self._mount >= 0 else 0.0

    def set_surface(self, point, normal) -> None:
        """Move the scene's surface so that it passes through ``point`` with unit ``normal`` (world)."""
        if self._surface_mocap < 0:
            raise ValueError(f"scene {self.scene!r} has no surface; use scene 'wall' or 'table'")
        point = as_float_array(point, "point", (3,))
        normal = as_float_array(normal, "normal", (3,))
        if np.linalg.norm(normal) < 1e-9:
            raise ValueError("normal must be a non-zero vector")
        normal = normal / np.linalg.norm(normal)
        quat = np.empty(4)
        mujoco.mju_quatZ2Vec(quat, normal)
        self.data.mocap_pos[self._surface_mocap] = point
        self.data.mocap_quat[self._surface_mocap] = quat
        mujoco.mj_forward(self.model, self.data)
        self.surface = Surface(point.copy(), normal.copy())

    def inject_sensor_fault(self, fault: faults.SensorFault | None) -> None:
        """Schedule ``fault`` (a :class:`~dlrhit_gym.sim.faults.SensorFault` with its sensor and magnitude; None:
        clear) in this episode, replacing any other; :meth:`reset` clears it."""
        if fault is not None and not isinstance(fault, faults.SensorFault):
            raise ValueError(f"fault must be a SensorFault or None, got {fault!r}")
        code = np.zeros(4, dtype=np.int64) if fault is None else faults.fault_code(self, fault)
        self._faults.fault[:] = code
        self._faults.value[:] = (0.0 if fault is None else fault.magnitude or 0.0), 0.0
        self.injected_fault = fault

    # ------------------------------------------------------------------ simulation
    def run(self, duration: float, record: bool = False) -> Trace | None:
        """Advance ``duration`` simulated seconds; with ``record`` return a per-tick :class:`Trace`.

        Raises :class:`SimulationUnstable` if the simulation diverges (reset the hand afterwards).
        """
        return self._advance(duration, record, 0)[0]

    def run_sampled(self, duration: float, n_samples: int, normals=None) -> ContactSamples:
        """Advance ``duration`` like :meth:`run`, sampling the TRUE fingertip contact forces and pad positions
        at ``n_samples`` evenly spaced ticks, the last at the end.  The samples are taken inside the compiled
        loop (no return to Python between them) from MuJoCo's contact sensors: the force that acted during
        the tick's physics step; the last is the final state's (:meth:`tip_force`, :meth:`tip_position`).
        Beside them, at the same ticks, the sensor readings and the force estimated from them
        (:meth:`estimated_tip_force` with ``normals``).  ``n_samples`` must divide the number of ticks."""
        n_ticks = self._ticks(duration)
        if not isinstance(n_samples, (int, np.integer)) or n_samples < 1 or n_ticks % n_samples:
            raise ValueError(f"n_samples must be a positive divisor of the {n_ticks} ticks, got {n_samples!r}")
        return self._advance(duration, False, n_ticks // n_samples, normals)[1]

    def _samples_buffer(self, every: int, n_samples: int, normals) -> _kernel.Samples:
        n = self.n
        nrm = np.zeros((n, 3)) if normals is None else as_float_array(normals, "normals", (n, 3))
        block = np.zeros((4, n_samples, n, 3))  # force, tip, tip_theta, force_estimate
        sensed = np.zeros((2, n_samples, 3 * n))  # encoder, joint_torque
        return _kernel.Samples(every, nrm, block[0], block[1], block[2], sensed[0], sensed[1], block[3])

    def _contact_samples(self, samples: _kernel.Samples) -> ContactSamples:
        S = samples.force.shape[0]
        return ContactSamples(
            samples.force,
            samples.tip,
            samples.tip_theta,
            samples.encoder.reshape(S, self.n, 3),
            samples.joint_torque.reshape(S, self.n, 3),
            samples.force_estimate,
        )

    def _ticks(self, duration) -> int:
        try:
            duration = float(duration)
        except (TypeError, ValueError):
            raise ValueError(f"duration must be a number of seconds, got {duration!r}") from None
        if not math.isfinite(duration) or duration < 0:
            raise ValueError(f"duration must be finite and >= 0, got {duration}")
        return int(round(duration * self.control_hz))

    @contextmanager
    def recording(self) -> Iterator[list[RunRecord]]:
        """Within the block every run (also those an env makes) appends a :class:`RunRecord` — the state it
        started from and its per-tick :class:`Trace` — to the yielded list; e.g. to replay an env's steps."""
        records: list[RunRecord] = []
        self._records = records
        try:
            yield records
        finally:
            self._records = None

    def _advance(self, duration, record: bool, sample_every: int, normals=None) -> tuple[Trace | None, ContactSamples]:
        if self.unstable_reason is not None:
            raise SimulationUnstable(f"simulation is unstable ({self.unstable_reason}); call reset()")
        if self.sensor_fault is not None:
            raise faults.SensorFaultDetected(self.sensor_fault)
        start = None
        if self._records is not None:
            start = mujoco.MjData(self.model)
            mujoco.mj_copyData(start, self.model, self.data)
        keep = record or start is not None
        n_ticks = self._ticks(duration)
        samples = self._no_samples
        if sample_every > 0:
            samples = self._samples_buffer(sample_every, n_ticks // sample_every, normals)
        if n_ticks == 0:
            return None, self._contact_samples(samples)
        d, s = self.data, self.params.sensors
        noise = self._noise.take(n_ticks, 0.0 if s.perfect else s.torque_noise)
        n_log = n_ticks if keep else 0
        if self._constants is None or self._constants_for is not self.params:
            self._constants, self._constants_for = kernel_args.constants(self), self.params
        cmd = _kernel.Command(
            self._mode,
            self._xd_cmd,
            self._xd_from,
            self._ramp_ticks,
            self._K_cmd,
            self._xi_cmd,
            self._pos_cmd,
            self._kp,
            self._kd,
            self._torque_cmd,
            self._ext_force,
            self._ext_on,
        )
        log = self._no_log
        if keep:
            log = _kernel.Log(
                1,
                np.zeros((n_log, 3 * self.n, len(_kernel.MOTOR_LOG))),
                np.zeros((n_log, self.n, len(_kernel.FINGER_LOG), 3)),
            )
        t0 = d.time
        args = (
            n_ticks,
            noise,
            self._plant,
            self._chains,
            self._constants,
            cmd,
            self._state,
            log,
            samples,
            self._faults,
        )
        if self._run_ticks is None:  # every argument keeps its type (C-contiguous float64/int64 arrays)
            self._run_ticks = _kernel.entry_point(args)
        with _kernel.PROFILER_CLOCK:  # paused: MuJoCo's profiler clock costs up to 13 % of an mj_step
            status, done = self._run_ticks(*args)  # ends with mj_forward: the data describe the final state
        if status == _kernel.STATUS_SENSOR_FAULT:
            self.sensor_fault = faults.read_report(self, self._faults)
            raise faults.SensorFaultDetected(self.sensor_fault)
        if status:  # not STATUS_OK
            if status == _kernel.STATUS_UNSTABLE:
                self.unstable_reason = f"a velocity above {_kernel.VELOCITY_LIMIT:g} rad/s (m/s) or not finite"
            else:
                self.unstable_reason = "MuJoCo reported bad qpos/qvel/qacc and reset the state"
            raise SimulationUnstable(self.unstable_reason)
        contact = self._contact_samples(samples) if sample_every > 0 else self._no_contact
        if not keep:
            return None, contact
        motor = log.motor[:done].reshape(done, self.n, 3, len(_kernel.MOTOR_LOG))
        finger = log.finger[:done]
        trace = Trace(
            time=t0 + self.dt * np.arange(done),
            **{name: finger[:, :, k] for k, name in enumerate(_kernel.FINGER_LOG)},
            **{name: motor[..., k] for k, name in enumerate(_kernel.MOTOR_LOG)},
        )
        if start is not None:
            self._records.append(RunRecord(start, trace))
        return (trace if record else None), contact

    def apply_tip_force(self, force, duration: float, record: bool = False) -> Trace | None:
        """Advance ``duration`` seconds with an external force (n,3) [N] at the fingertip pads."""
        self._ext_force = as_float_array(force, "force", (self.n, 3))
        self._ext_on = bool(np.any(self._ext_force))
        try:
            return self.run(duration, record=record)
        finally:
            self._ext_force = np.zeros((self.n, 3))
            self._ext_on = False
            self.data.xfrc_applied[self.index.distal_body] = 0.0
