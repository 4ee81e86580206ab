"""Where the impedance controller's gains are stable: the library's knowledge of the stable region.

The region was *measured*, not derived: ``dlrhit-gym bench gains`` (:mod:`dlrhit_gym.bench`; results,
figures and the exact command in ``benchmarks/results/gains/``) ran the index finger in the wall scene
over the grid K_x × ξ × B_θ/B × control rate below — a 3 mm step of x_d, six pushes and releases, x_d
driven 4 mm into the wall — and called a setting unstable when the simulation diverged
(:class:`~dlrhit_gym.sim.hand.SimulationUnstable`) or any hold with x_d fixed (after the step, after each
release, at the wall; each at least 1 s long) ended in a sustained oscillation: true motor velocity RMS
above 0.05 rad/s or fingertip peak-to-peak above 0.2 mm over its last 0.2 s (the stable runs stay below
a tenth of the velocity threshold; ``report.md`` there gives the margins).

Two instabilities show up.  Mostly the torque loop (7)–(9): its gain ``B B_θ⁻¹ − 1`` grows as B_θ/B
shrinks and a slower control rate leaves it less phase margin against the transmission springs; the
release of a push drives the motors into their torque limits and the loop locks into a limit cycle of
several mm (B_θ/B = 1 never, 0.5 below 5 kHz, 0.2 and 0.1 at 2500 Hz and below).  And, at 5 kHz with
ξ ≤ 0.5, small (0.2–1 mm) limit cycles, mostly a slow (2–8 Hz) hunting after the EKF's Coulomb estimate has
drifted above the true friction: over-compensation.  Nothing diverged (the motor torques are clipped).

The map holds for the nominal drive of :class:`~dlrhit_gym.sim.params.DriveParams` (itself an estimate);
with other transmission stiffness or motor inertia, rerun the benchmark.

:func:`check_gains` answers for any setting: it is flagged when any benchmarked neighbour of it on the
grid (the grid points that bracket it on every axis) was unstable — conservative between grid points —
and when it lies beyond the benchmarked grid in a destabilizing direction (stiffer, lighter B_θ or a
slower rate than benchmarked) where stability is unknown.  Beyond the other ends (K_x below 100 N/m,
B_θ/B above 1, ξ outside 0.3–1.5) the nearest benchmarked value stands in.  :class:`~dlrhit_gym.Hand` warns with
:class:`StabilityWarning` when its constructor or ``set_target`` is asked for such gains (one message per
benchmarked grid point, so a control loop is warned once, not every step); :func:`check_gain_ranges`
checks a whole box of gains, e.g. the action space of a variable-impedance environment, up front.
"""

from __future__ import annotations

import bisect
import itertools
import math
import warnings

import numpy as np

__all__ = [
    "CONTROL_HZ",
    "DAMPING_RATIO",
    "INERTIA_SCALE",
    "STIFFNESS",
    "UNSTABLE",
    "StabilityWarning",
    "check_gain_ranges",
    "check_gains",
    "is_unstable",
    "max_stable_stiffness",
    "unstable_neighbour",
    "warn_if_unstable",
]


class StabilityWarning(UserWarning):
    """Gains outside the stable region measured by the gain benchmark (``dlrhit-gym bench gains``)."""


# --- the measured map: benchmarks/results/gains/gains.csv; the sweep's report.md prints this literal, and a test
# checks that it matches the committed CSV.
STIFFNESS = (100.0, 150.0, 200.0, 300.0, 500.0, 700.0, 1000.0, 1500.0, 2000.0)  # K_x, N/m: the columns
DAMPING_RATIO = (0.3, 0.5, 0.7, 1.0, 1.5)  # ξ: the rows
INERTIA_SCALE = (1.0, 0.5, 0.2, 0.1)  # B_θ / B
CONTROL_HZ = (5000.0, 2500.0, 1000.0, 500.0)

# (B_θ/B, control rate [Hz]) → one row per ξ (ascending), one character per K_x (ascending): "x" unstable.
#   columns K_x [N/m]:  100 150 200 300 500 700 1000 1500 2000;  rows ξ: 0.3 0.5 0.7 1.0 1.5
UNSTABLE: dict[tuple[float, float], tuple[str, ...]] = {
    (1.0, 5000.0): (
        ".........",
        ".........",
        ".........",
        ".........",
        ".........",
    ),
    (1.0, 2500.0): (
        ".........",
        ".........",
        ".........",
        ".........",
        ".........",
    ),
    (1.0, 1000.0): (
        ".........",
        ".........",
        ".........",
        ".........",
        ".........",
    ),
    (1.0, 500.0): (
        ".........",
        ".........",
        ".........",
        ".........",
        ".........",
    ),
    (0.5, 5000.0): (
        ".........",
        ".........",
        ".........",
        ".........",
        ".........",
    ),
    (0.5, 2500.0): (
        "....xx...",
        "....x....",
        ".........",
        ".........",
        ".........",
    ),
    (0.5, 1000.0): (
        "...xxxxxx",
        "...xxxxxx",
        "....xx...",
        ".........",
        "....x....",
    ),
    (0.5, 500.0): (
        "xxxxxxxxx",
        ".xxxxxxxx",
        ".xxxxxxxx",
        ".xxxxxx..",
        ".xxxxxx..",
    ),
    (0.2, 5000.0): (
        ".........",
        ".........",
        ".........",
        ".........",
        ".........",
    ),
    (0.2, 2500.0): (
        "xxx......",
        "..xx..x..",
        ".........",
        ".........",
        ".........",
    ),
    (0.2, 1000.0): (
        "xxxxxxxxx",
        "xxxxxxxxx",
        "xxxxxxxxx",
        "xxxxxxxx.",
        "xxxxxx...",
    ),
    (0.2, 500.0): (
        "xxxxxxxxx",
        "xxxxxxxxx",
        "xxxxxxxxx",
        "xxxxxxxxx",
        "xxxxxxxxx",
    ),
    (0.1, 5000.0): (
        ".........",
        ".........",
        ".........",
        ".........",
        ".........",
    ),
    (0.1, 2500.0): (
        "xxxxxxxxx",
        "xxxxxx...",
        ".........",
        ".........",
        ".........",
    ),
    (0.1, 1000.0): (
        "xxxxxxxxx",
        "xxxxxxxxx",
        "xxxxxxxxx",
        "xxxxxxx..",
        "xxxx.....",
    ),
    (0.1, 500.0): (
        "xxxxxxxxx",
        "xxxxxxxxx",
        "xxxxxxxxx",
        "xxxxxxxxx",
        "xxxxxxxx.",
    ),
}


def _brackets(grid: tuple[float, ...], value: float) -> list[int]:
    """Indices of the grid points that bracket ``value`` on an axis (one if it sits on a point or beyond an end)."""
    g = sorted(grid)
    tol = 1e-9 * max(1.0, abs(value))
    if value <= g[0] + tol:
        return [grid.index(g[0])]
    if value >= g[-1] - tol:
        return [grid.index(g[-1])]
    i = bisect.bisect_left(g, value)
    if abs(g[i] - value) <= tol:
        return [grid.index(g[i])]
    return [grid.index(g[i - 1]), grid.index(g[i])]


def _largest_stiffness(stiffness) -> float:
    k = np.asarray(stiffness, dtype=float)
    if k.ndim >= 2 and k.shape[-2:] == (3, 3):
        return float(np.linalg.eigvalsh(k).max())
    return float(k.max())


def _damping_values(damping_ratio) -> list[float]:
    xi = np.asarray(damping_ratio, dtype=float)
    lo, hi = float(xi.min()), float(xi.max())
    return [lo] if lo == hi else [lo, hi]


def unstable_neighbour(
    stiffness: float, damping_ratio: float, inertia_scale: float, control_hz: float
) -> tuple[float, float, float, float] | None:
    """The first benchmarked grid point (K_x, ξ, B_θ/B, rate) bracketing this setting that was unstable, or
    None (ends of the grid: the nearest benchmarked value)."""
    for i, j, a, b in itertools.product(
        _brackets(STIFFNESS, stiffness),
        _brackets(DAMPING_RATIO, damping_ratio),
        _brackets(INERTIA_SCALE, inertia_scale),
        _brackets(CONTROL_HZ, control_hz),
    ):
        if UNSTABLE[(INERTIA_SCALE[a], CONTROL_HZ[b])][j][i] == "x":
            return STIFFNESS[i], DAMPING_RATIO[j], INERTIA_SCALE[a], CONTROL_HZ[b]
    return None


def is_unstable(stiffness: float, damping_ratio: float, inertia_scale: float, control_hz: float) -> bool:
    """True if any benchmarked grid point bracketing this setting was unstable (ends of the grid: clamped)."""
    return unstable_neighbour(stiffness, damping_ratio, inertia_scale, control_hz) is not None


def max_stable_stiffness(damping_ratio: float, inertia_scale: float, control_hz: float) -> float:
    """The largest benchmarked K_x [N/m] up to which every grid K_x is stable at this ξ, B_θ/B and rate
    (0 if even the softest benchmarked setting is unstable)."""
    best = 0.0
    for k in sorted(STIFFNESS):
        if is_unstable(k, damping_ratio, inertia_scale, control_hz):
            break
        best = k
    return best


def check_gains(stiffness, damping_ratio=0.7, inertia_scale: float = 0.2, control_hz: float = 5000.0) -> str | None:
    """None if the gains lie in the benchmarked stable region, else a sentence saying why not.

    ``stiffness``: K_x [N/m] — a number, per-axis values or (…, 3, 3) matrices (their largest eigenvalue
    counts); ``damping_ratio``: ξ, a number or per-axis values (the smallest and largest count);
    ``inertia_scale``: B_θ/B of the torque loop; ``control_hz``: the controller rate.

    The sentence names the benchmarked grid point that went unstable, not the exact request, so that a
    loop commanding slightly different gains every step repeats one warning (shown once per call site by
    Python's default warning filter) instead of printing a new one each step.
    """
    k = _largest_stiffness(stiffness)
    r, hz = float(inertia_scale), float(control_hz)
    xis = _damping_values(damping_ratio)
    if not all(math.isfinite(v) for v in (k, r, hz, *xis)):
        return "the gains are not finite"
    for xi in xis:
        bad = unstable_neighbour(k, xi, r, hz)
        if bad is not None:
            kb, xib, rb, hzb = bad
            k_ok = max_stable_stiffness(xib, rb, hzb)
            there = f"stable there up to K_x = {k_ok:g} N/m" if k_ok else "unstable there even at the softest K_x"
            return (
                f"gains near K_x = {kb:g} N/m, ξ = {xib:g} with B_θ/B = {rb:g} at {hzb:g} Hz went unstable in the "
                f"gain benchmark (`dlrhit-gym bench gains`; at ξ = {xib:g} {there}): lower K_x, or raise ξ, "
                "B_θ/B (params.controller.inertia_scale) or the control rate"
            )
    beyond = []
    if k > max(STIFFNESS) * (1 + 1e-9):
        beyond.append(f"K_x above {max(STIFFNESS):g} N/m")
    if r < min(INERTIA_SCALE) * (1 - 1e-9):
        beyond.append(f"B_θ/B below {min(INERTIA_SCALE):g}")
    if hz < min(CONTROL_HZ) * (1 - 1e-9):
        beyond.append(f"control rate below {min(CONTROL_HZ):g} Hz")
    if beyond:
        return (
            "stability unknown: " + ", ".join(beyond) + " is beyond the region benchmarked by `dlrhit-gym bench gains`"
        )
    return None


def check_gain_ranges(
    stiffness_range: tuple[float, float],
    damping_range: tuple[float, float],
    inertia_scale: float = 0.2,
    control_hz: float = 5000.0,
) -> str | None:
    """:func:`check_gains` over a box of gains (e.g. the action space of a variable-impedance env): None if
    every benchmarked K_x and ξ inside the ranges, and their ends, pass; else the first problem found."""
    (k_lo, k_hi), (x_lo, x_hi) = sorted(map(float, stiffness_range)), sorted(map(float, damping_range))
    ks = [k_lo, *(k for k in STIFFNESS if k_lo < k < k_hi), k_hi]
    xis = [x_lo, *(x for x in DAMPING_RATIO if x_lo < x < x_hi), x_hi]
    for k in ks:
        for xi in xis:
            msg = check_gains(k, xi, inertia_scale, control_hz)
            if msg is not None:
                return f"K_x in [{k_lo:g}, {k_hi:g}] N/m, ξ in [{x_lo:g}, {x_hi:g}]: {msg}"
    return None


def warn_if_unstable(
    stiffness, damping_ratio, inertia_scale: float, control_hz: float, stacklevel: int = 3
) -> str | None:
    """:func:`check_gains`, and a :class:`StabilityWarning` with its message if it finds a problem.
    ``stacklevel`` 3 points the warning at the caller of the function that calls this one."""
    msg = check_gains(stiffness, damping_ratio, inertia_scale, control_hz)
    if msg is not None:
        warnings.warn(msg, StabilityWarning, stacklevel=stacklevel)
    return msg
