"""Shared base of the DLR/HIT Hand II environments: construction, reset and step, the task hooks, the action
mapping; the observation, ``info`` and frames it reports are assembled in :mod:`dlrhit_gym.envs.readout`.

One env step holds the policy's command for ``1 / policy_hz`` seconds while :class:`~dlrhit_gym.Hand` runs
the paper's 5 kHz loop (sensors → EKF → Cartesian impedance law (22) → torque loop (7)–(9) → ``mj_step``)
on that command.  The task subclasses only say where the hand starts, what the goal is, and how the
result is scored; they never touch the controller.

Action of one finger (``control="impedance"``), all components in [−1, 1], fingers concatenated in model
order (thumb, index, middle, ring, little — only the task's fingers)::

    [ x_d (3) | stiffness (3, "variable_kp" and "variable") | damping ratio (3, "variable" only) ]

========================  ====  ============================================================================
component                 size  meaning of a ∈ [−1, 1]
========================  ====  ============================================================================
x_d, ``target_mode``      3     "delta": x_d ← x_d + a · ``max_target_step`` (default 5 mm per step);
                                "absolute": x_d = lo + (a + 1)/2 · (hi − lo) in the task's reachable box.
                                Either way x_d is clipped to the box (world frame, m).
stiffness K_x             3     diagonal of K_x (world axes), log scale: K = K_min · (K_max/K_min)^((a+1)/2),
                                default [K_min, K_max] = [50, 2000] N/m.  "fixed": ``stiffness`` kwarg.
damping ratio ξ           3     ξ = ξ_min + (a + 1)/2 · (ξ_max − ξ_min), default [0.3, 1.5] (double
                                diagonalization).  Otherwise the ``damping_ratio`` kwarg (0.7).
========================  ====  ============================================================================

Jumps in x_d and K_x never jump the torque: the Hand filters both inside the 5 kHz loop (first order,
``params.controller.target_time_constant``) and rate-limits x_d (``max_target_rate``).

``control="joint_position"``: 3 per finger, motor-position targets θ_d = L q_d with q_d = (abduction,
flexion, middle): "absolute" maps a onto the joint limits, "delta" moves q_d by a · ``max_joint_step``
rad; PD gains ``joint_kp``, ``joint_kd`` on the motors with gravity compensation and the same torque loop.
``control="motor_torque"``: 3 per finger, τ_m = a · (motor torque limit), straight to the motors.

Observation of one finger (what the real hand senses, plus its own command), then the task's extras:

==================  ====  =====================================================================  ========
component           size  meaning                                                                unit
==================  ====  =====================================================================  ========
motor_position      3     encoder readings θ (motor coordinates middle, a, b)                    rad
motor_velocity      3     the observer's θ̇ (EKF (31)–(37) or finite differences)                 rad/s
joint_torque        3     torque-sensor readings τ_s = K (θ − L q) + noise                        N·m
tip_position        3     fingertip x(q̄(θ)) from the encoders (the controller's estimate)        m
tip_force           3     contact force on the fingertip estimated from τ_s (quasi-static)       N
command             9|3   impedance: x_d (3, m), K_x diagonal (3, log-normalised as the action:
                          −1 ↔ K_min, +1 ↔ K_max), ξ (3); joint_position: θ_d (3, rad);
                          motor_torque: τ_m command (3, N·m)
==================  ====  =====================================================================  ========

``privileged=True`` appends, per finger, the TRUE fingertip position (3, m) and TRUE contact force (3, N),
then the task's privileged extras (surface pose, object state).  ``env.unwrapped.observation_layout``
maps every component name (``"index/joint_torque"``, ``"goal"``, ...) to its slice.  The observation is a
float64 Box with generous physical bounds (±1 m, ±100 N, ±1000 rad/s, ...); values are clipped to them,
which only ever acts on a state about to be declared unstable.  The contact tasks sample the TRUE contact
force at 250 Hz inside each step (``force_sample_hz``, in the compiled loop) for their peak-force and
force-band checks.

Domain randomisation (``randomize=True``) draws per episode the plant's transmission stiffness, motor
Coulomb and viscous friction, link masses and inertias, torque-sensor noise and contact friction within
:data:`RANDOMIZATION`, and each torque sensor's gain error and offset and the sensing-to-actuation latency
(0 or 1 tick) within :data:`SENSOR_RANDOMIZATION` (all ranges are estimates); the controller keeps its
nominal model, as on a robot.

``info`` on every step: ``tip_pos`` (TRUE, (n,3) m), ``tip_force`` (TRUE contact force, (n,3) N), ``x_d``
((n,3) m, commanded), ``stiffness`` ((n,3) diagonal N/m), ``damping_ratio`` ((n,3)), ``is_success``, the
terms of the reward as ``reward_<term>`` (they add up to the reward) and the task's metrics;
``sim_unstable`` (the reason) when the simulation diverged.

A diverging simulation (:class:`~dlrhit_gym.sim.hand.SimulationUnstable`) ends the episode with
``truncated=True``, ``info["sim_unstable"]``, the last finite observation and the last reward; call
``reset()``.
"""

from __future__ import annotations

import dataclasses
import inspect

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..sim.arrays import all_finite
from ..sim.faults import SensorFaultDetected
from ..sim.hand import ContactSamples, Hand, SimulationUnstable
from ..sim.params import DISTAL_MAP, HandParams
from ..sim.workspace import CollisionCheck, fingertip_box, joint_limits
from .arguments import (
    arguments_table,
    check_choice,
    check_level,
    levels_table,
    positive,
    task_value,
    value_range,
    with_sensor_noise,
)
from .controls import CONTROLS, ImpedanceActionMap, make_control
from .faults import FaultSchedule, check_sensor_faults
from .observations import observation_layout
from .randomization import ModelRandomizer
from .readout import EnvReadout
from .rendering import SceneRenderer

IMPEDANCE_MODES = ("fixed", "variable_kp", "variable")
TARGET_MODES = ("delta", "absolute")
TARGET_INTERPOLATIONS = ("step", "linear")
POLICY_HZ = 25.0  # env steps per simulated second by default
RENDER_MODES = ("human", "rgb_array")


class DLRHitEnv(EnvReadout, gym.Env):
    """Base class; see the module docstring for the action and observation layout common to all tasks.

    Parameters (``gym.make`` kwargs, common to all tasks)
    ----------------------------------------------------
    control : "impedance" (default) | "joint_position" | "motor_torque"
    impedance_mode : "fixed" (x_d only) | "variable_kp" (+ stiffness) | "variable" (+ damping ratio)
    target_mode : "delta" (default) | "absolute"
    target_interpolation : "step" (x_d jumps to each action's target) | "linear" (x_d moves there linearly
        over the env step, as robosuite's linear interpolator; :meth:`Hand.set_target` ``ramp``); default:
        the task's (``default_target_interpolation``: "linear" for FingerSlide, "step" otherwise).
    policy_hz : env steps per simulated second (default 25); must divide ``control_hz``.
    control_hz : controller rate (default ``params.controller.control_hz``, 5000 Hz, the paper's 200 µs
        cycle); must divide 5000.
    friction_compensation, observer : passed to :class:`~dlrhit_gym.Hand` ("ekf" | "fd").
    stiffness_compensation : (beyond the paper) the fingertip feels the commanded K_x instead of K_x in series
        with the joint springs (:class:`~dlrhit_gym.Hand`); default False.
    friction_params : the controller's motor model B, β, α (:class:`~dlrhit_gym.Hand`), e.g. the file
        ``dlrhit-gym identify --out FILE.json`` wrote; default: the nominal values.
    sensor_noise : True (nominal), False (perfect sensors: no quantization, no noise) or a factor on the
        torque-sensor noise.
    randomize : domain randomisation per episode (see :data:`RANDOMIZATION`).
    privileged : append true fingertip positions, contact forces and task state to the observation.
    stiffness : K_x [N/m] of "fixed" mode and the initial K of the variable modes (scalar or (3,)).
    damping_ratio : ξ when it is not part of the action (default ``params.controller.damping_ratio``, 0.7).
    stiffness_range, damping_range : [K_min, K_max] N/m and [ξ_min, ξ_max] of the action mapping.
    max_target_step : largest x_d move per step in "delta" mode [m] (default 0.005).
    max_joint_step : largest joint-target move per step in joint-position "delta" mode [rad] (0.05).
    joint_kp, joint_kd : PD gains of ``control="joint_position"`` [N·m/rad], [N·m·s/rad].
    params : :class:`~dlrhit_gym.HandParams` of the simulated hand (default nominal).
    render_mode : None | "rgb_array" | "human"; width, height : image size; camera : None (the task's
        framing), a camera name of the model ("task_view", "hand_view"), or a dict of free-camera settings
        (lookat, distance, azimuth, elevation).
    show_command : draw the impedance command into rendered frames: x_d joined to the fingertip, K_x as an
        ellipsoid around it, and the true and sensed contact forces as arrows (:mod:`.rendering`); default False.
    sensor_faults : None (default) | a fault kind | a list of kinds ("stuck", "dropout", "spike", "offset",
        "encoder"): one fault per episode and the hand's fault monitor, which ends the episode (``truncated``,
        ``info["fault"]``) when it flags a reading (:mod:`dlrhit_gym.envs.faults`).
    level : the task's level of difficulty, 0 (the task as stated, the default) to the class's ``max_level``;
        each level is a set of the task's constants (its Levels table); keyword arguments beside it win.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 25}

    parameters: dict[str, str] = {}
    """The task's constants a user may set per instance (``gym.make`` keyword arguments): name → meaning
    [unit]; their defaults are the class attributes of the same name (an Arguments table is appended to
    each task's docstring)."""

    levels: tuple[dict[str, object], ...] = ({},)
    """The task's levels of difficulty, ``gym.make(id, level=L)``: level L sets the task constants of
    ``levels[L]`` (names of :attr:`parameters`); level 0 is the task as its class states it."""
    max_level: int = 0
    """The hardest level: ``len(levels) - 1``."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        unknown = {name for overrides in cls.levels for name in overrides} - set(cls.parameters)
        if cls.levels[0] or unknown:
            raise TypeError(f"{cls.__name__}.levels: level 0 must be {{}}, levels set only parameters: {unknown}")
        cls.max_level = len(cls.levels) - 1
        if cls.parameters and cls.__doc__ and "Arguments" not in cls.__doc__:
            cls.__doc__ = cls.__doc__.rstrip() + "\n" + arguments_table(cls) + "\n"
        if cls.max_level and cls.__doc__ and "Levels" not in cls.__doc__:
            cls.__doc__ = cls.__doc__.rstrip() + "\n" + levels_table(cls) + "\n"

    # --- task description (subclasses override)
    scene: str = "free"
    task_fingers: tuple[str, ...] = ("index",)
    episode_seconds: float = 2.0
    default_stiffness: float = 500.0
    force_sample_hz: float = 0.0  # > 0: sample true contact forces this often within a step (peak checks)
    default_target_interpolation: str = "step"  # of target_interpolation (TARGET_INTERPOLATIONS)
    camera_config: dict = {"lookat": (0.14, 0.03, 0.13), "distance": 0.3, "azimuth": 120.0, "elevation": -20.0}
    tally_components: tuple[str, ...] = ()
    """Observation components that tally the episode towards success (a hold time, a peak force), each
    bounded by construction.  A policy that seldom completes a tally leaves its running statistics nearly
    constant, and a completed one would then be standardised far out of range: ``dlrhit-gym train`` scales
    these by their bounds instead (:mod:`dlrhit_gym.rl.normalization`)."""

    @classmethod
    def accepted_arguments(cls) -> list[str]:
        """The keyword arguments of the task: the common ones of :class:`DLRHitEnv`, those of the task's own
        ``__init__`` (HandReach's ``reward_type``) and its constants (:attr:`parameters`)."""
        named = {
            name
            for c in cls.__mro__
            if issubclass(c, DLRHitEnv) and "__init__" in vars(c)
            for name, p in inspect.signature(c.__init__).parameters.items()
            if name != "self" and p.kind is not inspect.Parameter.VAR_KEYWORD
        }
        return sorted(named | set(cls.parameters))

    def __init__(
        self,
        control: str = "impedance",
        impedance_mode: str = "fixed",
        target_mode: str = "delta",
        target_interpolation: str | None = None,
        policy_hz: float = POLICY_HZ,
        control_hz: float | None = None,
        friction_compensation: bool = True,
        observer: str = "ekf",
        stiffness_compensation: bool = False,
        friction_params=None,
        sensor_noise: bool | float = True,
        randomize: bool = False,
        privileged: bool = False,
        stiffness=None,
        damping_ratio: float | None = None,
        stiffness_range=(50.0, 2000.0),
        damping_range=(0.3, 1.5),
        max_target_step: float = 0.005,
        max_joint_step: float = 0.05,
        joint_kp: float = 5.0,
        joint_kd: float = 0.1,
        params: HandParams | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera=None,
        show_command: bool = False,
        sensor_faults=None,
        level: int = 0,
        **task_kwargs,
    ):
        self.level = check_level(type(self), level)
        # the task's own constants (its Arguments table): the level's, the keyword arguments over them
        for name, value in {**self.levels[self.level], **task_kwargs}.items():
            if name not in self.parameters:  # Python's TypeError: wrappers (TorchRL's GymEnv) probe for it
                raise TypeError(
                    f"{type(self).__name__}.__init__() got an unexpected keyword argument {name!r}; "
                    f"it accepts {self.accepted_arguments()}"
                )
            setattr(self, name, task_value(name, value, getattr(type(self), name)))
        check_choice("control", control, CONTROLS)
        check_choice("impedance_mode", impedance_mode, IMPEDANCE_MODES)
        check_choice("target_mode", target_mode, TARGET_MODES)
        if target_interpolation is None:
            target_interpolation = self.default_target_interpolation
        check_choice("target_interpolation", target_interpolation, TARGET_INTERPOLATIONS)
        self.target_interpolation = target_interpolation
        if render_mode is not None:
            check_choice("render_mode", render_mode, RENDER_MODES)
        check_choice("observer", observer, ("ekf", "fd"))
        if params is not None and not isinstance(params, HandParams):
            raise ValueError(f"params must be a HandParams, got {type(params).__name__}")
        self.control = control
        self.impedance_mode = impedance_mode
        self.target_mode = target_mode
        self.policy_hz = positive("policy_hz", policy_hz)
        params = params or HandParams()
        control_hz = positive("control_hz", params.controller.control_hz if control_hz is None else control_hz)
        ticks = control_hz / self.policy_hz
        if abs(ticks - round(ticks)) > 1e-9:
            raise ValueError(f"policy_hz must divide control_hz={control_hz:g}, got {policy_hz}")
        self.ticks_per_step = int(round(ticks))
        self.dt = 1.0 / self.policy_hz
        self.randomize = bool(randomize)
        self.privileged = bool(privileged)
        self.stiffness_range = value_range("stiffness_range", stiffness_range)
        self.damping_range = value_range("damping_range", damping_range)
        self.max_target_step = positive("max_target_step", max_target_step)
        self.max_joint_step = positive("max_joint_step", max_joint_step)
        self.joint_kp = positive("joint_kp", joint_kp)
        self.joint_kd = positive("joint_kd", joint_kd)
        k0 = self.default_stiffness if stiffness is None else stiffness
        try:
            k0 = np.broadcast_to(np.asarray(k0, dtype=float), (3,)).copy()
        except (TypeError, ValueError):
            raise ValueError(f"stiffness must be a positive number or 3 numbers [N/m], got {stiffness!r}") from None
        if not np.all(np.isfinite(k0)) or np.any(k0 <= 0):
            raise ValueError(f"stiffness must be positive and finite [N/m], got {stiffness!r}")
        self.fixed_stiffness = k0
        self.fixed_damping_ratio = positive(
            "damping_ratio", params.controller.damping_ratio if damping_ratio is None else damping_ratio
        )

        params = with_sensor_noise(params, sensor_noise)
        params = self._plant_params(params)  # a task's own plant (a spring-mounted surface), checked there
        kinds = check_sensor_faults(sensor_faults)
        self._fault_schedule = None if kinds is None else FaultSchedule(kinds)
        self._nominal_params = params
        self.hand = Hand(
            scene=self.scene,
            fingers=self.task_fingers,
            seed=None,
            friction_compensation=friction_compensation,
            observer=observer,
            control_hz=control_hz,
            params=params,
            stiffness_compensation=bool(stiffness_compensation),
            friction_params=friction_params,
            fault_monitor=kinds is not None,
        )
        self.fingers = self.hand.fingers
        self.n = self.hand.n
        self.model, self.data = self.hand.model, self.hand.data
        self.box_lo, self.box_hi = self.target_box()
        self.action_map = ImpedanceActionMap(
            target_mode, self.max_target_step, self.box_lo, self.box_hi, self.stiffness_range, self.damping_range
        )
        self.q_lo, self.q_hi = joint_limits(params)
        self.torque_limit = np.asarray(params.drive.torque_limit, float)
        self._tip_length = params.geometry.distal_length
        self._tip_radius = params.geometry.tip_radius
        self._setup()  # may adjust the task's nominal model (e.g. contact friction) before the snapshot
        self._randomizer = ModelRandomizer(self.model, self.hand.index)  # the nominal model: after _setup
        self._collision_check = CollisionCheck(self.hand)

        # --- action space (envs/controls.py)
        self.controller = make_control(self)
        self.action_per_finger = self.controller.size
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.action_per_finger * self.n,), dtype=np.float32)

        # --- observation layout: the base's per-finger parts, then the task's named parts of one dry reset
        self._force_sampling(control_hz)
        # where the samples' force estimates take the force to act (a task's surface sets a row at reset), and the
        # sensed force there in the state now (the last sample's), as the task's observation reads it
        self._sample_normals = np.zeros((self.n, 3))
        self._reset_episode(np.random.default_rng(0), None)
        task = self._task_observation()
        privileged = self._task_privileged_observation() if self.privileged else None
        self.observation_layout, self.obs_low, self.obs_high = observation_layout(
            self.fingers, self.controller.command_bounds, task, privileged
        )
        self._task_names, self._privileged_names = tuple(task), tuple(privileged or ())
        self.obs_size = self.obs_low.size
        self.observation_space = self._make_observation_space()
        self._needs_reset = True

        # --- rendering
        self.metadata = {**type(self).metadata, "render_fps": self.policy_hz}
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        if not isinstance(show_command, bool | np.bool_):
            raise ValueError(f"show_command must be True or False, got {show_command!r}")
        self.show_command = bool(show_command)
        self._renderer = SceneRenderer(
            self.model, self.data, render_mode, self.width, self.height, camera, self.camera_config
        )
        self._unstable: str | None = None
        self._fault: dict | None = None  # info["fault"] of the episode's flagged reading
        self._needs_reset = True
        self._last_obs = np.zeros(self.obs_size)
        self._last_reward = 0.0
        self._last_task_info: dict = {}
        self._steps = 0

    def _force_sampling(self, control_hz: float) -> None:
        """How often within a step the compiled loop samples the TRUE contact forces (``force_sample_hz``):
        ``_n_samples`` evenly spaced ticks per step (0: none), ``_sample_dt`` apart."""
        self._step_dt = self.ticks_per_step / control_hz
        self._n_samples = 0
        if self.force_sample_hz > 0:
            want = max(1, int(round(self.force_sample_hz / self.policy_hz)))
            self._n_samples = max(
                k for k in range(1, self.ticks_per_step + 1) if self.ticks_per_step % k == 0 and k <= want
            )
        self._sample_dt = self._step_dt / max(self._n_samples, 1)

    # ------------------------------------------------------------------ task hooks
    def target_box(self) -> tuple[np.ndarray, np.ndarray]:
        """The box (lo, hi), each (n,3) [m], that x_d stays in (and that "absolute" mode spans)."""
        return fingertip_box(self.hand)

    def _plant_params(self, params: HandParams) -> HandParams:
        """The plant's parameters of this task, before the Hand is built (default: ``params``)."""
        return params

    def _setup(self) -> None:
        """Once, after the Hand exists (e.g. look up object ids)."""

    def _task_observation(self) -> dict[str, tuple]:
        """The task's observation extras, in order: name → (value, low, high), value a number or an array
        (declared once: the base builds the layout, the Box and the flat vector from it)."""
        return {}

    def _task_privileged_observation(self) -> dict[str, tuple]:
        """The task's extras of ``privileged=True`` (true state), as :meth:`_task_observation`."""
        return {}

    def _reset_posture(self, rng: np.random.Generator) -> np.ndarray | None:
        """Initial joint posture (n,3) or None for the Hand's default."""
        return None

    def _reset_task(self, rng: np.random.Generator, options: dict | None) -> None:
        """Place surface/objects and draw the goal (the hand is already reset)."""

    def _before_step(self) -> None:
        """Scheduled events (support drop, pushes) just before the simulation advances."""

    def _on_samples(self, samples: ContactSamples) -> None:
        """After the simulation of a step: the TRUE fingertip contact forces and pad positions sampled in it,
        each (S, n, 3), oldest first, and the sensed force estimated at the same ticks, where a surface of
        normal ``_sample_normals[f]`` touches finger f (a zero row: at the pad point) (tasks with
        ``force_sample_hz`` > 0)."""

    @staticmethod
    def reward_from_terms(terms: dict[str, float]) -> tuple[float, dict[str, float]]:
        """The reward as the sum of its named ``terms`` (in order) and the terms as ``info`` entries
        ``reward_<name>``, so that a user sees what each part of the reward contributed."""
        total = 0.0
        for value in terms.values():
            total += value
        return total, {f"reward_{k}": float(v) for k, v in terms.items()}

    def _track(self) -> None:
        """After the reset and after every step, before :meth:`_evaluate`: update what the task accumulates
        over the episode (counters, streaks).  :meth:`_evaluate` only reads the state."""

    def _evaluate(self) -> tuple[float, bool, dict]:
        """(reward, terminated, info with at least ``is_success``) after a step or reset; free of side
        effects (what accumulates belongs in :meth:`_track`)."""
        return 0.0, False, {"is_success": False}

    # ------------------------------------------------------------------ helpers for tasks
    def tips_at(self, q: np.ndarray) -> np.ndarray:
        """Model fingertip positions (n,3) at joint postures ``q`` (n,3) (forward kinematics)."""
        return np.array([self.hand.chains.tip_position(f, DISTAL_MAP @ q[f]) for f in range(self.n)])

    def force_estimates(self, normals=None) -> np.ndarray:
        """Contact forces (n,3) [N] on the fingertips estimated from the sensors alone
        (:meth:`Hand.estimated_tip_force`, with its ``normals``)."""
        return self.hand.estimated_tip_force(normals)

    def sample_posture(self, rng: np.random.Generator, margin: float = 0.1) -> np.ndarray:
        """Joint postures (n,3) drawn uniformly inside the limits shrunk by ``margin`` of each range."""
        span = self.q_hi - self.q_lo
        return rng.uniform(self.q_lo + margin * span, self.q_hi - margin * span, size=(self.n, 3))

    def posture_collides(self, q: np.ndarray, clearance: float = 0.002) -> bool:
        """Whether postures ``q`` (n,3) come within ``clearance`` [m] of the hand or scene (``CollisionCheck``)."""
        return self._collision_check(q, clearance)

    # ------------------------------------------------------------------ spaces and randomisation
    def _make_observation_space(self) -> spaces.Space:
        return spaces.Box(self.obs_low, self.obs_high, dtype=np.float64)

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._reset_episode(self.np_random, options)
        obs = self._get_obs()
        self._track()
        reward, _, info = self._evaluate()
        self._last_obs, self._last_reward, self._last_task_info = _copy_obs(obs), reward, info
        if self.render_mode == "human":
            self.render()
        return obs, self._info(info)

    def _reset_episode(self, rng: np.random.Generator, options: dict | None) -> None:
        """Everything of a reset but the observation and the score: model, hand, command, task."""
        self._randomizer.restore()
        params = self._nominal_params
        self.randomization = {}
        self.hand.set_torque_sensor_errors()  # those of params.sensors, unless drawn below
        if self.randomize:
            r = self.randomization = self._randomizer.randomize(rng)
            s = params.sensors
            sensors = dataclasses.replace(
                s,
                torque_noise=s.torque_noise * r["torque_noise"][0],
                latency_ticks=s.latency_ticks + int(r["latency_ticks"][0]),
            )
            params = dataclasses.replace(params, sensors=sensors)
            self.hand.set_torque_sensor_errors(
                s.torque_gain_error + r["torque_gain_error"], s.torque_offset + r["torque_offset"]
            )
        self.hand.params = params
        hand_seed = int(rng.integers(2**63 - 1))
        self.hand.reset(seed=hand_seed, posture=self._reset_posture(rng))
        self._unstable = self._fault = None
        self._needs_reset = False
        self._steps = 0
        # initial command: hold where the hand rests, with the fixed (or initial) stiffness
        k = np.tile(self.fixed_stiffness, (self.n, 1))
        xi = np.full((self.n, 3), self.fixed_damping_ratio)
        self.hand.set_target(self.hand.target, stiffness=k, damping_ratio=xi)
        self._reset_task(rng, options)
        self.controller.reset(self.hand.target, k, xi)
        self._forces = self.true_tip_forces()
        self._sensed_surface_force = self.hand.estimated_tip_force(self._sample_normals)
        if self._fault_schedule is not None:
            self._fault_schedule.reset(self.hand, hand_seed, options, self.episode_seconds)
        elif options and "sensor_fault" in options:
            raise ValueError("options['sensor_fault'] needs an env made with sensor_faults=... (the monitor)")

    def step(self, action):
        if self._needs_reset:
            raise gym.error.ResetNeeded("Cannot call env.step() before calling env.reset()")
        a = self._check_action(action)
        if self._unstable is not None:
            info = self._info({**self._last_task_info, "is_success": False}, finite=False)
            info.update({"sim_unstable": self._unstable} if self._fault is None else {"fault": self._fault})
            return _copy_obs(self._last_obs), self._last_reward, False, True, info
        self._apply_action(a)
        self._before_step()
        try:
            if self._n_samples > 0:
                samples = self.hand.run_sampled(self._step_dt, self._n_samples, self._sample_normals)
                self._sensed_surface_force = samples.force_estimate[-1]
                self._on_samples(samples)
            else:
                self.hand.run(self._step_dt)
            self._forces = self.true_tip_forces()
            obs = self._get_obs()
        except SimulationUnstable as e:
            self._unstable = e.reason
            info = self._info({**self._last_task_info, "is_success": False}, finite=False)
            info["sim_unstable"] = e.reason
            return _copy_obs(self._last_obs), self._last_reward, False, True, info
        except SensorFaultDetected as e:  # the monitor stopped the step at the flagged tick
            self._unstable, self._fault = "sensor fault", self._fault_schedule.detected(e.report)
            self._forces = self.true_tip_forces()
            info = self._info({**self._last_task_info, "is_success": False}, finite=False)
            info["fault"] = self._fault
            return _copy_obs(self._last_obs), self._last_reward, False, True, info
        self._steps += 1
        self._track()
        reward, terminated, info = self._evaluate()
        self._last_obs, self._last_reward, self._last_task_info = _copy_obs(obs), reward, info
        if self.render_mode == "human":
            self.render()
        return obs, reward, bool(terminated), False, self._info(info)

    def _check_action(self, action) -> np.ndarray:
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(
                f"action must be a numeric array of shape {self.action_space.shape}, got {action!r}"
            ) from None
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not all_finite(a):
            raise ValueError(f"action must be finite (no NaN or inf), got {a}")
        return np.minimum(np.maximum(a, -1.0), 1.0)

    # ------------------------------------------------------------------ actions (the mapping: controls.py)
    def stiffness_from_action(self, a: np.ndarray) -> np.ndarray:
        """K [N/m] of action components ``a`` ∈ [−1, 1] (:class:`~dlrhit_gym.envs.controls.ImpedanceActionMap`)."""
        return self.action_map.stiffness_from_action(a)

    def stiffness_to_action(self, k) -> np.ndarray:
        """Inverse of :meth:`stiffness_from_action` (values outside the range map outside [−1, 1])."""
        return self.action_map.stiffness_to_action(k)

    def damping_from_action(self, a: np.ndarray) -> np.ndarray:
        """ξ of action components ``a`` ∈ [−1, 1] (linear onto ``damping_range``)."""
        return self.action_map.damping_from_action(a)

    def damping_to_action(self, xi) -> np.ndarray:
        """Inverse of :meth:`damping_from_action`."""
        return self.action_map.damping_to_action(xi)

    def target_from_action(self, a: np.ndarray, x_d: np.ndarray | None = None) -> np.ndarray:
        """x_d (n,3) that the target components ``a`` (n,3) command from ``x_d`` (default: the current one)."""
        return self.action_map.target_from_action(a, self.controller.x_d if x_d is None else x_d)

    def target_to_action(self, x_d, current: np.ndarray | None = None) -> np.ndarray:
        """Target components (n,3) in [−1, 1] that move x_d toward ``x_d`` (n,3) as far as one step allows."""
        return self.action_map.target_to_action(x_d, self.controller.x_d if current is None else current)

    def _apply_action(self, a: np.ndarray) -> None:
        self.controller.apply(a.reshape(self.n, self.action_per_finger))

    # observations, info and rendering: EnvReadout (envs/readout.py)
    def close(self):
        self._renderer.close()


def _copy_obs(obs):
    return {k: v.copy() for k, v in obs.items()} if isinstance(obs, dict) else obs.copy()
