"""Motor friction: least-squares identification (30) and the smoothed compensation model (28), (36).

Motor model, one motor (29): ``B θ̈ + β θ̇ + α sign(θ̇) = τ`` with ``τ`` the *net* drive torque on the motor
(motor torque minus the transmission spring torque), ``B`` the motor inertia, ``β`` the viscous and ``α``
the Coulomb coefficient of the friction model (28) ``τ_f = α sign(θ̇) + β θ̇``.

The scalar functions :func:`smoothed_sign`, :func:`smoothed_sign_slope` and :func:`friction_torque` are
``numba.njit(cache=True)`` so that the compiled control kernel can call them.
"""

from __future__ import annotations

import json
import math
import numbers
from dataclasses import asdict, dataclass
from pathlib import Path

import numba
import numpy as np

__all__ = [
    "DEFAULT_WINDOW_S",
    "FrictionParams",
    "friction_torque",
    "identify",
    "load_friction_params",
    "save_friction_params",
    "smoothed_sign",
    "smoothed_sign_slope",
]

#: Default integration window of :func:`identify` (boxcar), in seconds: 250 steps at the hand's 200 µs cycle.
DEFAULT_WINDOW_S: float = 0.05


@dataclass(frozen=True)
class FrictionParams:
    """Motor inertia and friction coefficients of the model (28)/(29), one motor.

    Attributes:
        inertia: motor (rotor, reflected) inertia ``B`` [kg·m²].
        viscous: viscous coefficient ``β`` [N·m·s/rad].
        coulomb: Coulomb coefficient ``α`` [N·m]; friction (28) is ``α sign(θ̇) + β θ̇``.
    """

    inertia: float
    viscous: float
    coulomb: float

    def __post_init__(self) -> None:
        for name in ("inertia", "viscous", "coulomb"):
            object.__setattr__(self, name, float(getattr(self, name)))


def save_friction_params(path, motors: dict[str, FrictionParams], **meta) -> Path:
    """Write identified parameters as JSON: ``{"motors": {"<finger>_<motor>": {inertia, viscous, coulomb}},
    ...meta}`` (what ``dlrhit-gym identify --out`` writes and :func:`load_friction_params` reads)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {"motors": {name: asdict(fp) for name, fp in motors.items()}, **meta}
    path.write_text(json.dumps(data, indent=2) + "\n")
    return path


def load_friction_params(path, names: list[str]) -> list[FrictionParams]:
    """The parameters of the motors ``names`` (e.g. ``["index_middle", "index_a", "index_b"]``) from a file of
    :func:`save_friction_params`; a ValueError names a motor the file lacks."""
    try:
        motors = json.loads(Path(path).read_text())["motors"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ValueError(f"friction_params: cannot read identified parameters from {path!s}: {e}") from None
    missing = [n for n in names if n not in motors]
    if missing:
        raise ValueError(f"friction_params: {path!s} has no parameters for {missing} (it has {sorted(motors)})")
    return [FrictionParams(**motors[n]) for n in names]


# --- smoothed sign (36) and friction torque (28) ---


@numba.njit(cache=True)
def smoothed_sign(v: float, limit: float) -> float:
    """Smoothed sign of (36): ``v / limit`` for ``|v| < limit``, ``sign(v)`` otherwise.

    Continuous, odd, saturating at ±1. ``limit <= 0`` disables the smoothing (exact sign, 0 at 0).
    NaN in gives NaN out.
    """
    if limit <= 0.0:
        if v > 0.0:
            return 1.0
        if v < 0.0:
            return -1.0
        return v * 0.0  # 0.0 (keeps NaN)
    if v >= limit:
        return 1.0
    if v <= -limit:
        return -1.0
    return v / limit


@numba.njit(cache=True)
def smoothed_sign_slope(v: float, limit: float) -> float:
    """Derivative d s/d v of :func:`smoothed_sign` (the α of (36) in the EKF Jacobian (35)).

    ``1 / limit`` for ``|v| < limit``, ``0`` for ``|v| >= limit`` (at the kinks the outer value is taken);
    0 when ``limit <= 0``. NaN in gives NaN out.
    """
    if v != v:
        return v
    if limit <= 0.0:
        return 0.0
    if -limit < v < limit:
        return 1.0 / limit
    return 0.0


@numba.njit(cache=True)
def friction_torque(velocity: float, viscous: float, coulomb: float, limit: float) -> float:
    """Friction torque (28) with the smoothed sign: ``coulomb · s(velocity) + viscous · velocity`` [N·m].

    ``s`` is :func:`smoothed_sign` with band ``limit`` [rad/s], so compensation does not chatter at rest;
    the 5 kHz loop adds it to the motor torque with the observer's estimates (b̂, ĉ).
    """
    return coulomb * smoothed_sign(velocity, limit) + viscous * velocity


# --- identification (30) ---


def _as_1d(name: str, x: object) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: must be a 1-D array of real numbers") from exc
    if arr.ndim != 1:
        raise ValueError(f"{name}: must be 1-D, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains non-finite values")
    return arr


def _positive_real(name: str, x: object, *, allow_zero: bool = False) -> float:
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        raise ValueError(f"{name}: must be a real number, got {x!r}")
    value = float(x)
    if not math.isfinite(value) or value < 0.0 or (value == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name}: must be finite and {bound}, got {x!r}")
    return value


_WEIGHTINGS = ("boxcar", "hann")


def _max_window(steps: int, weighting: str) -> int:
    """Longest window (in steps) that still leaves 3 least-squares rows."""
    if weighting == "boxcar":
        return steps // 3
    return steps // 2  # hann: windows overlap by half, rows = (steps - window) // (window // 2) + 1


def _regressor(
    v: np.ndarray, tau: np.ndarray, dt: float, window: int, weighting: str, noise_var: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """Rows ``[kinetic, viscous, coulomb]``, right-hand side and E[noise²] of the kinetic column (summed)."""
    v2 = v * v
    power = tau * v
    if weighting == "boxcar":
        rows = (v.size - 1) // window
        used = rows * window

        def trapezoid_sum(f: np.ndarray) -> np.ndarray:
            return (0.5 * dt * (f[1 : used + 1] + f[:used])).reshape(rows, window).sum(axis=1)

        ends = v2[: used + 1 : window]
        kin = 0.5 * (ends[1:] - ends[:-1])  # telescoped sum of the per-step entries ½(θ̇²ₖ₊₁ − θ̇²ₖ)
        vis = trapezoid_sum(v2) - noise_var * dt * window
        cou = trapezoid_sum(np.abs(v))
        rhs = trapezoid_sum(power)
        # θ̇_e n_e − θ̇_s n_s + ½(n_e² − n_s²), independent ends: E = σ²(θ̇_e² + θ̇_s²) + σ⁴, θ̇² = E[meas²] − σ²
        kin_noise = float(np.sum(noise_var * (ends[1:] + ends[:-1]) - noise_var**2))
        return np.column_stack((kin, vis, cou)), rhs, kin_noise
    # hann: weight w = sin²(π t / T) on [0, T]; ∫w B θ̇θ̈ dt = −½ B ∫ẇ θ̇² dt (w vanishes at both ends)
    phase = np.pi * np.arange(window + 1) / window
    w = np.sin(phase) ** 2
    w_dot = np.sin(2.0 * phase) * (np.pi / (window * dt))
    stride = window // 2

    def windows(f: np.ndarray) -> np.ndarray:
        return np.lib.stride_tricks.sliding_window_view(f, window + 1)[::stride]

    kin = -0.5 * dt * (windows(v2) @ w_dot)
    vis = dt * (windows(v2) @ w) - noise_var * dt * float(np.sum(w))
    cou = dt * (np.abs(windows(v)) @ w)
    rhs = dt * (windows(power) @ w)
    return np.column_stack((kin, vis, cou)), rhs, 0.0


def identify(
    velocity: np.ndarray,
    torque: np.ndarray,
    dt: float,
    window: int | None = None,
    *,
    weighting: str = "boxcar",
    velocity_noise_var: float = 0.0,
) -> FrictionParams:
    """Identify ``B, β, α`` of one motor by least squares on the integrated power balance (30).

    Multiplying (29) by θ̇ gives (30) ``B θ̇θ̈ + β θ̇² + α|θ̇| = θ̇τ``, linear in ``[B, β, α]``. The paper
    integrates it over one step ``t_s`` with the trapezoid rule, giving the row (``k = 0 … N−2``)::

        [½(θ̇²ₖ₊₁ − θ̇²ₖ),  (t_s/2)(θ̇²ₖ₊₁ + θ̇²ₖ),  (t_s/2)(|θ̇ₖ₊₁| + |θ̇ₖ|)] · [B, β, α]ᵀ
            = (t_s/2)(τₖ₊₁θ̇ₖ₊₁ + τₖθ̇ₖ)

    Windowing (``weighting="boxcar"``, the default): per-step rows are useless with a measured, noisy
    velocity — the energy entry ``½(θ̇²ₖ₊₁ − θ̇²ₖ)`` is a tiny difference of two noisy squares (noise
    ≈ |θ̇|σ against a signal ≈ |θ̇θ̈| t_s), an errors-in-variables regressor that makes least squares shrink
    ``B`` towards 0 (by the factor ≈ 1 / (1 + 2σ² / (θ̈ T)²) for a window of duration ``T``). So
    ``window`` consecutive rows are summed, i.e. (30) is integrated over ``T = window · t_s``: the energy
    column telescopes to ``½(θ̇²_end − θ̇²_start)``, whose signal grows with ``T`` while its noise does not,
    and the other columns average their noise. Windows do not overlap; trailing steps that do not fill a
    window are dropped. ``window=1`` is the paper's per-step form.

    ``weighting="hann"`` (an extension, not in the paper): (30) is multiplied by ``w = sin²(πt/T)`` before
    integrating over each window (windows overlap by half). As ``w`` vanishes at both ends, the energy term
    integrates by parts to ``−½ B ∫ ẇ θ̇² dt``: an average over the whole window instead of two end
    samples, which cuts the velocity-noise error of all three estimates by roughly an order of magnitude.

    Default window: ``round(DEFAULT_WINDOW_S / dt)`` steps (50 ms; 100 ms for ``"hann"``, whose effective
    length is about half), shortened where needed to leave 3 rows. Long enough that the velocity change
    per window (θ̈T, tens of rad/s² × 50 ms) dwarfs typical velocity noise, short against the excitation
    periods (≳ 100 ms) so the columns stay distinct and a record of seconds still gives ~100 rows.

    Noise bias, with ``θ̇_meas = θ̇ + n``, ``E[n²] = σ²`` (pass σ² as ``velocity_noise_var`` to correct; the
    default 0 corrects nothing):

    - ``θ̇²_meas`` has mean bias σ² for any autocorrelation of ``n``: the viscous column's bias
      (``σ² ∫w dt``) is subtracted. The energy column's mean bias cancels (difference / ``∫ẇ = 0``).
    - boxcar only: the energy column's noise variance ``σ²(θ̇²_end + θ̇²_start) + σ⁴`` (Gaussian noise,
      independent at the two ends of a window) is removed from the normal equations (bias-compensated
      least squares), undoing the shrinkage of ``B`` above. For ``"hann"`` that shrinkage is negligible.
    - Not corrected: the bias of ``|θ̇_meas|``, which depends on the unknown true speed (≈ σ√(2/π) at rest,
      vanishing for ``|θ̇| ≫ σ``); it lowers ``α`` when much of the record is spent below a few σ.

    Args:
        velocity: motor velocity θ̇ [rad/s], 1-D, sampled every ``dt``.
        torque: net drive torque τ [N·m] on the motor at the same samples (motor minus spring torque).
        dt: sample period ``t_s`` [s], > 0.
        window: integration steps per window (int; ≥ 1 boxcar, ≥ 4 hann; at most ``(len − 1) // 3``
            boxcar, ``(len − 1) // 2`` hann); ``None`` picks the default above.
        weighting: ``"boxcar"`` (the paper's rows, summed) or ``"hann"``.
        velocity_noise_var: known variance σ² of the velocity noise [(rad/s)²], ≥ 0; e.g. from a
            stand-still record, or ``2 q² / (12 t_s²)`` for a backward-differenced encoder of quantum ``q``.

    Returns:
        The least-squares :class:`FrictionParams` (not clipped: poor data can give non-physical values).

    Raises:
        ValueError: naming the offending argument, for non-1-D, non-finite, too short or mismatched
            arrays, ``dt <= 0``, a bad ``window``, ``weighting`` or ``velocity_noise_var``, a velocity
            record that does not excite all three columns, or a window too short for the given noise.
    """
    v = _as_1d("velocity", velocity)
    tau = _as_1d("torque", torque)
    if tau.shape != v.shape:
        raise ValueError(f"torque: length {tau.size} does not match velocity length {v.size}")
    if weighting not in _WEIGHTINGS:
        raise ValueError(f"weighting: must be one of {_WEIGHTINGS}, got {weighting!r}")
    min_window = 1 if weighting == "boxcar" else 4
    steps = v.size - 1
    if _max_window(steps, weighting) < min_window:
        need = 3 * min_window + 1 if weighting == "boxcar" else 2 * min_window + 1
        raise ValueError(f"velocity: need at least {need} samples for weighting={weighting!r}, got {v.size}")
    dt = _positive_real("dt", dt)
    noise_var = _positive_real("velocity_noise_var", velocity_noise_var, allow_zero=True)
    max_window = _max_window(steps, weighting)
    if window is None:
        default_s = DEFAULT_WINDOW_S if weighting == "boxcar" else 2.0 * DEFAULT_WINDOW_S
        window = int(min(max(min_window, round(default_s / dt)), max_window))
    elif isinstance(window, bool) or not isinstance(window, numbers.Integral):
        raise ValueError(f"window: must be an int or None, got {window!r}")
    window = int(window)
    if not min_window <= window <= max_window:
        raise ValueError(
            f"window: must be in [{min_window}, {max_window}] for {v.size} samples and "
            f"weighting={weighting!r} (at least 3 rows), got {window}"
        )

    a, rhs, kin_noise = _regressor(v, tau, dt, window, weighting, noise_var)
    scale = np.linalg.norm(a, axis=0)
    if not np.all(scale > 0.0):
        raise ValueError("velocity: does not excite all regressor columns (constant speed or at rest?)")
    a_s = a / scale
    if kin_noise == 0.0:
        sol, _, rank, _ = np.linalg.lstsq(a_s, rhs, rcond=None)
    else:
        gram = a_s.T @ a_s
        gram[0, 0] -= kin_noise / scale[0] ** 2
        if np.linalg.eigvalsh(gram)[0] <= 1e-3 * np.trace(gram):
            raise ValueError("window: too short for this velocity_noise_var (the energy column is mostly noise)")
        sol, _, rank, _ = np.linalg.lstsq(gram, a_s.T @ rhs, rcond=None)
    if rank < 3:
        raise ValueError("velocity: regressor is rank deficient; the record does not identify B, β and α")
    inertia, viscous, coulomb = sol / scale
    return FrictionParams(inertia=float(inertia), viscous=float(viscous), coulomb=float(coulomb))
