"""Every physical number of the simulated DLR/HIT Hand II, in one place.

Each value carries its provenance in a comment:

* ``[S]`` stated by a primary source (Liu et al., IROS 2008; the public DH/dynamics sheet
  "DHparamters-dynamics-HIThandII.pdf"; the seed paper, "Cartesian Impedance Control on Five-Finger
  Dexterous Robot Hand DLR-HIT II"),
* ``[M]`` taken from a public model file,
* ``[E]`` an **estimate** (no published number; swept by the gain benchmarks).

Each :class:`~dlrhit_gym.Hand` builds its model from these numbers (:mod:`dlrhit_gym.sim.mjcf`), so every one
of them can be overridden per instance with ``dataclasses.replace`` and reaches the plant; ``assets/`` holds
the model of the default numbers for viewers, and a test checks that it matches.

Frames.  Hand base frame: ``z`` along the fingers, ``+y`` toward the thumb, ``+x`` the palmar side.
Each finger module frame ``F`` (DH frame 0): ``x_F`` along the straight finger, ``z_F`` the abduction
axis; flexion turns about ``-y_F`` and moves the fingertip toward ``z_F`` (the palm side).
Link bodies: ``x`` along the link, ``z`` the flexion axis, ``y`` toward the pad.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FINGERS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little")
"""Finger names in model order."""


@dataclass(frozen=True)
class FingerGeometry:
    """Kinematics and CAD inertia of one finger module (all five modules are identical) [S]."""

    proximal_length: float = 0.055  # m, DH row 2 a [S]
    medial_length: float = 0.025  # m, DH row 3 a [S]
    distal_length: float = 0.025  # m, DH row 4 d [S]
    # Fingertip pad point in the distal link frame: 25 mm along the link, 7 mm toward the pad [M]
    tip_offset: tuple[float, float, float] = (0.025, 0.007, 0.0)
    # Joint limits, rad: DH sheet [S]; distal follows middle
    abduction_range: tuple[float, float] = (np.deg2rad(-15.0), np.deg2rad(15.0))
    flexion_range: tuple[float, float] = (np.deg2rad(5.0), np.deg2rad(85.0))
    middle_range: tuple[float, float] = (np.deg2rad(5.0), np.deg2rad(65.0))
    # CAD link inertia [S]: mass kg, COM m in the link frame, principal inertia kg·m² at the COM.
    # Mapping the sheet's DH link axes onto this model's link frames (x along the link, smallest
    # principal moment about the long axis) is an assumption [E].
    proximal_mass: float = 0.04437
    proximal_com: tuple[float, float, float] = (0.03016, -0.00101, 0.00051)
    proximal_inertia: tuple[float, float, float] = (4.44e-6, 8.71e-6, 10.12e-6)
    medial_mass: float = 0.02711
    medial_com: tuple[float, float, float] = (0.00573, -0.00162, -0.00116)
    medial_inertia: tuple[float, float, float] = (2.16e-6, 3.31e-6, 3.47e-6)
    distal_mass: float = 0.01818
    distal_com: tuple[float, float, float] = (0.00610, -0.00177, 0.00083)
    distal_inertia: tuple[float, float, float] = (0.74e-6, 1.85e-6, 1.93e-6)
    # Collision capsule radii, m [E] (a finger module is about 20 mm wide)
    link_radius: float = 0.009
    tip_radius: float = 0.007  # puts the pad point of `tip_offset` on the distal capsule's surface


def _splay(deg: float) -> tuple[tuple[float, ...], ...]:
    """Finger frame of a long finger: splay about the hand x axis, fanning away from the middle finger.

    The sign convention of the sheet's splay angles (index +5°, little −10°) is an assumption [E]:
    positive splay turns the finger toward +y (the thumb side).
    """
    a = np.deg2rad(deg)
    # base orientation: x_F -> hand z, y_F -> -hand y, z_F -> hand x (abduction about the palm normal)
    r0 = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(a), np.sin(a)], [0.0, -np.sin(a), np.cos(a)]])  # R_x(-a)
    return tuple(tuple(row) for row in (rx @ r0))


@dataclass(frozen=True)
class HandLayout:
    """Finger base poses in the hand base frame [S] (DH sheet; positions in m)."""

    base_position: dict[str, tuple[float, float, float]] = field(
        default_factory=lambda: {
            "thumb": (0.06257, 0.04454, 0.08004),
            "index": (-0.00253, 0.03680, 0.10874),
            "middle": (-0.00370, 0.01000, 0.11904),
            "ring": (-0.00253, -0.01680, 0.11404),
            "little": (0.00097, -0.04340, 0.09504),
        }
    )
    base_rotation: dict[str, tuple[tuple[float, ...], ...]] = field(
        default_factory=lambda: {
            # thumb rotation matrix as published [S]; read as the finger frame F in hand coordinates
            "thumb": (
                (0.429051, -0.571047, -0.699872),
                (0.187173, 0.814200, -0.549586),
                (0.883675, 0.104803, 0.456218),
            ),
            "index": _splay(5.0),
            "middle": _splay(0.0),
            "ring": _splay(-5.0),
            "little": _splay(-10.0),
        }
    )
    # Where the hand base sits in the world: palm facing down (-z world), fingers along +x world [E]
    world_position: tuple[float, float, float] = (0.0, 0.0, 0.20)
    world_quat: tuple[float, float, float, float] = (np.sqrt(0.5), 0.0, np.sqrt(0.5), 0.0)
    palm_mass: float = 0.5  # kg [E]: no palm mass is published (hand total about 1.5 kg [S])
    palm_half_size: tuple[float, float, float] = (0.015, 0.05, 0.0575)  # m, 30 x 100 x 115 mm hull [M]


@dataclass(frozen=True)
class DriveParams:
    """Elastic differential transmission and motors, per motor coordinate [E] (none is published).

    Motor coordinates are ordered ``(middle, base_a, base_b)``: the coupling matrix (3) reads
    ``θ = L q`` with ``q = (abduction, flexion, middle)`` and
    ``L = [[0, 0, 1], [-1, 1, 0], [1, 1, 0]]`` — the paper's matrix with its joint columns in the
    kinematic order (the paper lists them middle, flexion, abduction).
    """

    stiffness: tuple[float, float, float] = (30.0, 30.0, 30.0)  # N·m/rad, K [E] (range 10–100)
    inertia: tuple[float, float, float] = (4e-3, 4e-3, 4e-3)  # kg·m², reflected B = N²J [E] (1e-3–2e-2)
    viscous: tuple[float, float, float] = (3e-3, 3e-3, 3e-3)  # N·m·s/rad, β [E] (1e-3–1e-2)
    coulomb: tuple[float, float, float] = (0.04, 0.04, 0.04)  # N·m, α [E] (0.02–0.1)
    torque_limit: tuple[float, float, float] = (0.6, 1.2, 1.2)  # N·m, motor-side limit [M, guess]
    link_damping: float = 2e-4  # N·m·s/rad on each link joint (bearing losses) [E]
    rotor_mass: float = 1e-3  # kg, MuJoCo rotor body; its inertia is carried by `armature` = B


COUPLING = np.array([[0.0, 0.0, 1.0], [-1.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
"""L of (3) with joint columns (abduction, flexion, middle) and motor rows (middle, base_a, base_b)."""

DISTAL_MAP = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
"""S: the 3 independent joint coordinates onto the 4 joints (distal = middle, 1:1 coupling [S])."""


@dataclass(frozen=True)
class SensorParams:
    """Motor encoders and joint torque sensors."""

    encoder_resolution: float = 2.0e-5  # rad per count on the link side of the gear [E]
    torque_noise: float = 2.0e-3  # N·m standard deviation of the joint torque sensor [E]
    perfect: bool = False  # True: no quantization and no noise (offset and gain error stay)
    # sensing-to-actuation latency in control ticks: the motor torque computed from the readings of tick k
    # acts from tick k + latency_ticks on.  0: the paper's loop reads, computes and actuates within one 200 µs
    # cycle; the bus timing of the hand is not published [E]
    latency_ticks: int = 0
    torque_offset: float = 0.0  # N·m, bias of every joint torque sensor (reads τ + offset) [E]
    torque_gain_error: float = 0.0  # relative gain error of every joint torque sensor (reads (1 + e) τ) [E]

    def __post_init__(self):
        lat = self.latency_ticks
        if isinstance(lat, bool) or not isinstance(lat, (int, np.integer)) or lat < 0:
            raise ValueError(f"sensors.latency_ticks must be an integer >= 0, got {self.latency_ticks!r}")
        for name in ("torque_offset", "torque_gain_error"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not np.isfinite(v) or (name == "torque_gain_error" and v <= -1):
                raise ValueError(f"sensors.{name} must be a finite number (gain error > -1), got {v!r}")


@dataclass(frozen=True)
class ObserverParams:
    """EKF (31)–(37) tuning [E]: per-motor state (θ, θ̇, τ, b, c); process-noise intensities.

    Tuned on the excitation run of ``dlrhit-gym reproduce`` (velocity RMSE about 0.27× that of finite
    differences, friction estimates converging from priors 50 % off within about 2 s).
    """

    velocity_process: float = 0.03  # (rad/s)²/s, model error on θ̇
    torque_process: float = 3.0  # (N·m)²/s, random walk of the joint torque τ (what the torque sensor measures)
    viscous_process: float = 1e-7  # (N·m·s/rad)²/s, random walk of b
    coulomb_process: float = 1e-4  # (N·m)²/s, random walk of c
    sign_band: float = 0.05  # rad/s, "limit" of the smoothed sign (36)


@dataclass(frozen=True)
class ControllerParams:
    """Defaults of the impedance controller [E] (the paper's experiments: 100–1000 N/m, ξ ≈ 0.7)."""

    control_hz: float = 5000.0  # [S] 200 µs cycle
    stiffness: float = 500.0  # N/m, Cartesian K_x, each axis
    damping_ratio: float = 0.7  # ξ of the double-diagonalization design [S]
    inertia_scale: float = 0.2  # B_θ / B of the torque loop (7)–(9)
    singularity_damping: float = 1e-3  # relative damped-least-squares term regularizing Λ near a stretched finger
    target_time_constant: float = 0.005  # s, first-order filter on x_d and K_x inside the 5 kHz loop
    max_target_rate: float = 0.5  # m/s, rate limit on the filtered x_d
    # How often the damping design (M(q̄), Λ (15), double diagonalization) is recomputed; D_x is held in
    # between.  A choice of this package, not the paper's (which does not say): Λ changes with the posture
    # and K_x through a 5 ms filter, both slow against 1 ms, and any symmetric positive definite D_x keeps
    # the passivity argument of the stability proof.  control_hz recomputes it every tick.
    damping_design_hz: float = 1000.0


@dataclass(frozen=True)
class ScenePosture:
    """Reset posture and scene placement [E] (chosen, not published)."""

    # Mid-range posture (abduction, flexion, middle) [rad]: every fingertip can move several mm in any
    # direction from here.  The thumb is held nearly open and abducted away from the palm, where it
    # keeps about 10 mm of clearance from the other fingers.
    reset: dict[str, tuple[float, float, float]] = field(
        default_factory=lambda: {
            f: tuple(np.deg2rad((-10.0, 10.0, 10.0) if f == "thumb" else (0.0, 30.0, 25.0))) for f in FINGERS
        }
    )
    wall_distance: float = 0.011  # m, the paper's Fig. 3 contact offset Δx [S]
    table_gap: float = 0.03  # m between the lowest fingertip at reset and the table top


@dataclass(frozen=True)
class ContactSpec:
    """MuJoCo parameters of one kind of contact, used whole (no mixing between two geoms)."""

    solref: tuple[float, float]  # (time constant s, damping ratio)
    solimp: tuple[float, float, float, float, float]  # (d0, d_width, width m, midpoint, power)
    friction: tuple[float, float, float]  # (sliding, torsional m, rolling m)
    condim: int  # 3: point contact with friction; 4: + torsional (soft finger)


RIGID_CONTACT = ContactSpec((0.003, 1.0), (0.925, 0.97, 0.001, 0.5, 2.0), (1.0, 0.005, 0.0001), 3)
"""Two rigid bodies in contact [E]: about 60 kN/m at the fingertip (see :class:`ContactParams`)."""


@dataclass(frozen=True)
class ContactParams:
    """Every contact the scenes make [E] (no contact data of the hand is published).

    MuJoCo would mix the parameters of two touching geoms (``solref``/``solimp`` averaged, friction the
    larger), and 4.1 removed ``solmix``, its weight.  Here each kind of geom has a ``priority`` and the
    geom of higher priority sets all of a contact's parameters, on every MuJoCo version:
    finger (0) < wall or table (1) < object (2).  :func:`dlrhit_gym.sim.model.apply_contacts` writes them into
    each Hand's model (so overrides reach the plant); :mod:`dlrhit_gym.sim.mjcf` writes them into ``assets/``.

    Rigid bodies (aluminium links, the steel wall of Fig. 3, the table) meet through :data:`RIGID_CONTACT`:
    solref 0.003 s with solimp 0.925–0.97 is about 60 kN/m at the fingertip, 0.034 mm of penetration
    at 2 N (a test measures it), 15 physics steps of time constant (MuJoCo advises ≥ 2).  A near-hard solimp (d → 0.999)
    is no stiffer in effect but leaves the constraint undamped: a fingertip sliding on it chatters at any
    physics step size, lifting off 5 % of the time even at μ = 0.05.  With true Coulomb friction on a rigid
    table the elastic finger still chatters when dragged at 2 N above μ ≈ 0.25 (friction-induced vibration:
    scripted wipes succeed 100 % at μ = 0.15, 80 % at 0.2, 0 % at 0.3); FingerSlide's table is a smooth one.
    """

    finger: ContactSpec = RIGID_CONTACT  # finger–finger and finger–palm
    wall: ContactSpec = RIGID_CONTACT  # anything against the wall (Fig. 3, FingerPress)
    table: ContactSpec = RIGID_CONTACT  # anything against the table (FingerSlide, the objects' support)
    # grasped objects against fingers and table: stiff soft-finger contacts with torsional friction; near-hard
    # (they are held, not slid: HandGrasp's scripted pinch holds in 100 % of episodes) [E]
    object: ContactSpec = ContactSpec((0.004, 1.0), (0.99, 0.999, 0.001, 0.5, 2.0), (1.0, 0.005, 0.0001), 4)


CONTACT_PRIORITY = {"finger": 0, "wall": 1, "table": 1, "object": 2}
"""MuJoCo ``priority`` of each kind of geom in :class:`ContactParams`."""


@dataclass(frozen=True)
class SurfaceMount:
    """A surface on a spring: the plate of the "wall" or "table" scene on a slide joint along its normal, for
    the adaptation levels (FingerPress and FingerSlide, ``level=3``), a test rig chosen here [E] (a plate on
    a linear guide with a coil spring, a compliant surface).  Without a mount (``HandParams.mount`` None) the
    surface is rigid and the scenes are those of ``assets/``.  The task draws the spring's stiffness per episode
    (:meth:`~dlrhit_gym.Hand.set_surface_stiffness`) within :attr:`safe_stiffness`."""

    mass: float = 0.02  # kg of the moving plate (its weight compensated: gravcomp) [E]
    damping_ratio: float = 0.3  # of the plate alone on its spring: damping 2 ζ √(k m) [E]
    travel: float = 0.04  # m, the plate's stop behind its rest (a joint limit) [E]
    stiffness: float = 1000.0  # N/m until the task sets one [E]
    # N/m where the plate is resolved and held: √(k/m) · 0.2 ms ≤ 0.32 at the top (the explicit spring of the
    # 5 kHz physics step stays accurate); at the bottom the 8 N force limit of FingerPress deflects it 40 mm,
    # its travel [E]
    safe_stiffness: tuple[float, float] = (200.0, 50_000.0)


@dataclass(frozen=True)
class RollerParams:
    """The roller of the "roller" scene (``DLRHit/HandTurn-v0``) at its defaults [E] (a test fixture chosen
    here, no published rig): a solid cylinder on a hinge along world y under the index, middle and ring
    fingertips, with Coulomb and viscous friction on the hinge.  The task re-sizes it and re-draws its
    friction at every reset."""

    radius: float = 0.025  # m
    half_length: float = 0.05  # m along the axis (world y): spans the index, middle and ring fingertips
    centre: tuple[float, float, float] = (0.15, 0.01, 0.095)  # m, world: its top 12 cm up, under the curled tips
    mass: float = 0.1  # kg (inertia about the axis m r² / 2)
    armature: float = 0.0  # kg·m² added on the hinge
    viscous: float = 1e-4  # N·m·s/rad on the hinge
    coulomb: float = 2e-3  # N·m on the hinge (0.08 N at the rim of 25 mm)


@dataclass(frozen=True)
class FaultMonitorParams:
    """What the sensor-fault monitor assumes (:mod:`dlrhit_gym.sim.faults` derives every threshold from these
    and the numbers above; its docstring gives each derivation).  The envelope of a healthy plant is that of the
    envs' domain randomisation (a test checks that it covers ``RANDOMIZATION`` and ``SENSOR_RANDOMIZATION``)."""

    false_alarm: float = 1e-9  # probability per check, sensor and tick that noise alone trips a check (a choice)
    residual_bandwidth: float = 200.0  # rad/s, triple pole of the torque-consistency observer (a choice: 5 ms
    # against the encoder's quantization noise, which grows with the bandwidth cubed)
    friction_uncertainty: float = 0.5  # the plant's motor friction within ±50 % of its nominal value [E]
    stiffness_uncertainty: float = 0.2  # the plant's transmission stiffness within ±20 % of its nominal value [E]
    torque_gain_error: float = 0.03  # |gain error| of a healthy torque sensor [E]
    torque_offset: float = 0.005  # N·m, |offset| of a healthy torque sensor [E]
    noise_factor: tuple[float, float] = (0.5, 2.0)  # torque-sensor noise within these factors of its nominal [E]
    adc_bits: int = 16  # the torque sensor's ADC over its range (the length of a flat run) [E]


@dataclass(frozen=True)
class HandParams:
    """All parameters of one simulated hand; override with ``dataclasses.replace``."""

    geometry: FingerGeometry = field(default_factory=FingerGeometry)
    layout: HandLayout = field(default_factory=HandLayout)
    drive: DriveParams = field(default_factory=DriveParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    observer: ObserverParams = field(default_factory=ObserverParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    posture: ScenePosture = field(default_factory=ScenePosture)
    contact: ContactParams = field(default_factory=ContactParams)
    roller: RollerParams = field(default_factory=RollerParams)
    mount: SurfaceMount | None = None  # a spring-mounted surface (the adaptation levels); None: rigid
    fault_monitor: FaultMonitorParams = field(default_factory=FaultMonitorParams)
