"""Tests of dlrhit_gym.sim.friction: identification (30) on a simulated motor, smoothed sign (36), model (28)."""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np
import pytest

from dlrhit_gym.sim import friction

FrictionParams = friction.FrictionParams
identify = friction.identify

# Motor of the brief (inside the DLR-HIT II ranges of the reference notes), 5 kHz sampling.
TRUE = FrictionParams(inertia=4e-3, viscous=3e-3, coulomb=0.04)
DT = 2e-4
DURATION = 8.0
# multi-sine excitation: slow parts sweep the speed (viscous vs Coulomb), fast parts give θ̈ (inertia)
FREQS = np.array([0.2, 0.7, 1.1, 3.7, 9.3])  # Hz
AMPS = np.array([0.08, 0.05, 0.04, 0.06, 0.08])  # N·m, peak ≈ 0.3 N·m ≫ α: breaks stiction
PHASES = np.array([0.0, 1.1, 2.3, 0.7, 4.0])


def simulate_motor(torque: np.ndarray, dt: float, p: FrictionParams) -> tuple[np.ndarray, np.ndarray]:
    """Exact response of ``B θ̈ + β θ̇ + α sign(θ̇) = τ`` to ``τ`` linear between samples, with stiction.

    In each phase of constant ``sign(θ̇)`` the ODE is linear with a ramp input and is solved in closed form;
    a velocity zero crossing is located by bisection. At zero velocity the motor sticks while ``|τ| <= α``
    and breaks away (towards ``sign τ``) at the instant ``|τ|`` reaches ``α``. Returns the velocity at the
    samples and whether the motor is stuck there.
    """
    b_, beta, alpha = p.inertia, p.viscous, p.coulomb
    decay = beta / b_
    vel = np.zeros(torque.size)
    stuck = np.zeros(torque.size, dtype=bool)
    v, mode = 0.0, 0  # mode: sign of the velocity while moving, 0 while stuck
    stuck[0] = abs(torque[0]) <= alpha
    for k in range(torque.size - 1):
        t0, slope = torque[k], (torque[k + 1] - torque[k]) / dt
        s = 0.0
        while s < dt:
            tau_s = t0 + slope * s
            if mode == 0:
                v = 0.0
                if abs(tau_s) > alpha:
                    mode = 1 if tau_s > 0.0 else -1
                    continue
                r = (math.copysign(alpha, slope) - tau_s) / slope if slope != 0.0 else math.inf
                if s + r < dt:  # |τ| reaches α inside this step: break away
                    s, mode = s + r, (1 if slope > 0.0 else -1)
                else:
                    s = dt
                continue
            # B v' + β v = u0 + slope r, u0 = τ(s) − α mode  →  v(r) = p0 + p1 r + (v − p0) e^{−β r / B}
            p1 = slope / beta
            p0 = (tau_s - alpha * mode - b_ * p1) / beta
            c0 = v - p0

            def v_of(r: float, p0: float = p0, p1: float = p1, c0: float = c0) -> float:
                return p0 + p1 * r + c0 * math.exp(-decay * r)

            rest = dt - s
            lo, hit = 0.0, None
            for i in range(1, 5):
                if mode * v_of(rest * i / 4) <= 0.0:
                    hit = rest * i / 4
                    break
                lo = rest * i / 4
            if hit is None:
                v, s = v_of(rest), dt
                continue
            hi = hit
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if mode * v_of(mid) > 0.0 else (lo, mid)
            s, v = s + hi, 0.0
            tau_s = t0 + slope * s
            mode = 0 if abs(tau_s) <= alpha else (1 if tau_s > 0.0 else -1)
        vel[k + 1] = v
        stuck[k + 1] = mode == 0
    return vel, stuck


@pytest.fixture(scope="module")
def record() -> dict[str, np.ndarray]:
    t = np.arange(int(round(DURATION / DT)) + 1) * DT
    torque = (AMPS[:, None] * np.sin(2 * np.pi * FREQS[:, None] * t + PHASES[:, None])).sum(axis=0)
    velocity, stuck = simulate_motor(torque, DT, TRUE)
    return {"t": t, "torque": torque, "velocity": velocity, "stuck": stuck}


def rel_errors(p: FrictionParams) -> np.ndarray:
    est = np.array([p.inertia, p.viscous, p.coulomb])
    true = np.array([TRUE.inertia, TRUE.viscous, TRUE.coulomb])
    return (est - true) / true


# --- the synthetic plant itself ---


def test_simulated_motor_obeys_its_ode_and_sticks(record: dict[str, np.ndarray]) -> None:
    v, tau, stuck = record["velocity"], record["torque"], record["stuck"]
    # momentum balance per step where the motor moves in one direction: B Δv = ∫ (τ − βv − α sign v) dt
    moving = (np.sign(v[1:]) == np.sign(v[:-1])) & (v[1:] != 0.0)
    net = tau - TRUE.viscous * v - TRUE.coulomb * np.sign(v)
    resid = TRUE.inertia * np.diff(v) - 0.5 * DT * (net[1:] + net[:-1])
    assert moving.mean() > 0.9
    assert np.max(np.abs(resid[moving])) < 1e-4 * np.mean(np.abs(TRUE.inertia * np.diff(v)[moving]))
    # stiction really happens, and only where the drive torque cannot overcome Coulomb friction
    assert 0.005 < stuck.mean() < 0.1
    assert np.all(v[stuck] == 0.0)
    assert np.all(np.abs(tau[stuck]) <= TRUE.coulomb + 1e-12)
    assert np.count_nonzero(np.diff(np.sign(v[v != 0.0]))) >= 10  # many direction reversals
    assert 5.0 < np.max(np.abs(v)) < 20.0  # viscous torque comparable to Coulomb at speed


# --- identification (30) ---


@pytest.mark.parametrize("kwargs", [{}, {"window": 1}, {"window": 1000}, {"weighting": "hann"}], ids=str)
def test_identify_recovers_parameters_from_exact_velocity(record: dict[str, np.ndarray], kwargs: dict) -> None:
    # measured: |error| < 2e-5 for all three (only trapezoid discretisation error remains)
    p = identify(record["velocity"], record["torque"], DT, **kwargs)
    assert np.all(np.abs(rel_errors(p)) < 5e-3), rel_errors(p)


def _noisy(record: dict[str, np.ndarray], seed: int, sigma_v: float = 0.05, sigma_tau: float = 2e-3):
    rng = np.random.default_rng(seed)
    v = record["velocity"] + rng.normal(0.0, sigma_v, record["velocity"].size)
    tau = record["torque"] + rng.normal(0.0, sigma_tau, record["torque"].size)
    return v, tau


# Monte Carlo over 20 seeds, σ_v = 0.05 rad/s, σ_τ = 2 mN·m, default boxcar window (50 ms): errors of
# (B, β, α) have mean (−0.6, −0.7, +0.4) % and std (0.8, 2.7, 1.5) %; the tolerances are ≈ 4–6 std.
NOISY_TOL = np.array([0.05, 0.12, 0.08])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_identify_with_noisy_velocity_and_torque(record: dict[str, np.ndarray], seed: int) -> None:
    v, tau = _noisy(record, seed)
    err = rel_errors(identify(v, tau, DT))
    assert np.all(np.abs(err) < NOISY_TOL), err


def test_per_sample_rows_lose_the_inertia_under_noise(record: dict[str, np.ndarray]) -> None:
    # window=1 is exact on clean data (above) but its energy column ½(θ̇²ₖ₊₁ − θ̇²ₖ) is then pure noise:
    # least squares drives B to ~0 (measured −99.6 %); the windowed rows keep it (measured −0.6 %)
    v, tau = _noisy(record, 0)
    per_sample = rel_errors(identify(v, tau, DT, window=1))
    windowed = rel_errors(identify(v, tau, DT))
    assert per_sample[0] < -0.5
    assert abs(windowed[0]) < 0.05
    assert np.linalg.norm(per_sample) > 10 * np.linalg.norm(windowed)


def test_known_noise_variance_undoes_inertia_shrinkage(record: dict[str, np.ndarray]) -> None:
    # a short window (10 ms) leaves B shrunk by the energy column's noise (mean −9 % over 20 seeds);
    # bias-compensated least squares with the known σ² removes it (mean −0.1 %, std 1.4 %)
    sigma = 0.05
    for seed in (0, 1):
        v, tau = _noisy(record, seed, sigma_v=sigma)
        plain = rel_errors(identify(v, tau, DT, window=50))
        corrected = rel_errors(identify(v, tau, DT, window=50, velocity_noise_var=sigma**2))
        assert plain[0] < -0.05
        assert abs(corrected[0]) < 0.05
        assert np.all(np.abs(corrected) < NOISY_TOL)


def test_hann_weighting_with_white_noise(record: dict[str, np.ndarray]) -> None:
    # measured over 20 seeds: std (0.05, 0.23, 0.14) %, max |error| < 0.7 %
    for seed in (0, 1):
        v, tau = _noisy(record, seed)
        err = rel_errors(identify(v, tau, DT, weighting="hann"))
        assert np.all(np.abs(err) < 0.02), err


def test_hann_weighting_with_quantised_encoder(record: dict[str, np.ndarray]) -> None:
    # velocity by backward differences of a quantised angle (q = 1e-4 rad → σ ≈ q / (√6 dt) ≈ 0.2 rad/s,
    # negatively correlated); torque averaged over the same step so both refer to t − dt/2
    v = record["velocity"]
    theta = np.concatenate(([0.0], np.cumsum(0.5 * DT * (v[1:] + v[:-1]))))
    q = 1e-4
    theta_q = np.floor((theta + 0.3 * q) / q) * q
    v_fd = np.diff(theta_q) / DT
    tau_mid = 0.5 * (record["torque"][1:] + record["torque"][:-1])
    assert 0.15 < np.std(v_fd - 0.5 * (v[1:] + v[:-1])) < 0.25
    err = rel_errors(identify(v_fd, tau_mid, DT, weighting="hann"))  # measured < 0.2 %
    assert np.all(np.abs(err) < 0.02), err
    # the paper's rows get B from the end samples only and are visibly worse here (measured −7.6 % on B)
    boxcar = rel_errors(identify(v_fd, tau_mid, DT))
    assert np.max(np.abs(boxcar)) > 3 * np.max(np.abs(err))


def test_identify_scales_and_returns_floats(record: dict[str, np.ndarray]) -> None:
    # the power balance is linear in (B, β, α): doubling the torque of a record doubles all three
    p = identify(record["velocity"], 2.0 * record["torque"], DT)
    assert isinstance(p, FrictionParams) and all(isinstance(x, float) for x in dataclasses.astuple(p))
    assert np.allclose(dataclasses.astuple(p), 2.0 * np.array(dataclasses.astuple(TRUE)), rtol=5e-3)


_V = np.sin(np.linspace(0.0, 20.0, 400)) * 3.0
_T = np.cos(np.linspace(0.0, 20.0, 400)) * 0.1


@pytest.mark.parametrize(
    ("args", "kwargs", "name"),
    [
        ((_V.reshape(20, 20), _T.reshape(20, 20), DT), {}, "velocity"),
        ((_V, _T.reshape(20, 20), DT), {}, "torque"),
        ((_V, _T[:-1], DT), {}, "torque"),
        ((_V[:3], _T[:3], DT), {}, "velocity"),
        ((_V[:8], _T[:8], DT), {"weighting": "hann"}, "velocity"),
        ((np.where(np.arange(400) == 7, np.nan, _V), _T, DT), {}, "velocity"),
        ((_V, np.where(np.arange(400) == 7, np.inf, _T), DT), {}, "torque"),
        ((["a"] * 400, _T, DT), {}, "velocity"),
        ((_V, _T, 0.0), {}, "dt"),
        ((_V, _T, -DT), {}, "dt"),
        ((_V, _T, math.nan), {}, "dt"),
        ((_V, _T, "0.001"), {}, "dt"),
        ((_V, _T, DT, 0), {}, "window"),
        ((_V, _T, DT, -5), {}, "window"),
        ((_V, _T, DT, 2.5), {}, "window"),
        ((_V, _T, DT, True), {}, "window"),
        ((_V, _T, DT, 134), {}, "window"),  # 399 steps: at most 133 per window for 3 rows
        ((_V, _T, DT, 3), {"weighting": "hann"}, "window"),
        ((_V, _T, DT, 200), {"weighting": "hann"}, "window"),
        ((_V, _T, DT), {"weighting": "triangle"}, "weighting"),
        ((_V, _T, DT), {"velocity_noise_var": -1.0}, "velocity_noise_var"),
        ((_V, _T, DT), {"velocity_noise_var": math.inf}, "velocity_noise_var"),
        ((np.ones(400), _T, DT), {}, "velocity"),  # constant speed: no kinetic-energy change
        ((np.zeros(400), _T, DT), {}, "velocity"),  # at rest: nothing to identify
        ((_V, _T, DT, 1), {"velocity_noise_var": 1.0}, "window"),  # energy column all noise
    ],
)
def test_identify_rejects_bad_input(args: tuple, kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=rf"^{name}:"):
        identify(*args, **kwargs)


def test_identify_accepts_boundary_window_and_lists() -> None:
    p = identify(list(_V), list(_T), DT, window=133)
    assert all(math.isfinite(x) for x in dataclasses.astuple(p))
    assert math.isfinite(identify(_V, _T, DT, window=199, weighting="hann").inertia)


# --- smoothed sign (36) and friction torque (28) ---


@pytest.mark.parametrize("limit", [0.01, 0.5, 3.0])
def test_smoothed_sign_values_continuity_and_slope(limit: float) -> None:
    s, ds = friction.smoothed_sign, friction.smoothed_sign_slope
    assert s(0.0, limit) == 0.0
    assert s(0.5 * limit, limit) == pytest.approx(0.5)
    assert s(-0.25 * limit, limit) == pytest.approx(-0.25)
    assert s(limit, limit) == 1.0 and s(-limit, limit) == -1.0
    assert s(7.0 * limit, limit) == 1.0 and s(-1e9, limit) == -1.0
    grid = np.linspace(-3.0 * limit, 3.0 * limit, 6001)
    vals = np.array([s(x, limit) for x in grid])
    assert np.all(np.diff(vals) >= 0.0)  # monotone
    assert np.allclose(vals, -vals[::-1])  # odd
    assert np.max(np.abs(np.diff(vals))) <= (grid[1] - grid[0]) / limit * (1 + 1e-9)  # Lipschitz 1/limit
    eps = 1e-9 * limit
    for edge in (limit, -limit):  # continuous across the band edges
        assert s(edge - eps, limit) == pytest.approx(s(edge + eps, limit), abs=1e-8)
    # slope: 1/limit inside, 0 outside, and it is the derivative of s away from the kinks
    assert ds(0.3 * limit, limit) == pytest.approx(1.0 / limit)
    assert ds(2.0 * limit, limit) == 0.0 and ds(-2.0 * limit, limit) == 0.0
    h = 1e-6 * limit
    for x in (-2.0 * limit, -0.7 * limit, 0.0, 0.4 * limit, 1.5 * limit):
        numeric = (s(x + h, limit) - s(x - h, limit)) / (2 * h)
        assert ds(x, limit) == pytest.approx(numeric, rel=1e-6, abs=1e-9)


def test_smoothed_sign_degenerate_limit_and_nan() -> None:
    s, ds = friction.smoothed_sign, friction.smoothed_sign_slope
    assert (s(0.2, 0.0), s(-1e-12, 0.0), s(0.0, 0.0)) == (1.0, -1.0, 0.0)
    assert s(0.2, -1.0) == 1.0 and ds(0.2, 0.0) == 0.0
    assert math.isnan(s(math.nan, 0.1)) and math.isnan(ds(math.nan, 0.1)) and math.isnan(s(math.nan, 0.0))


def test_friction_torque_matches_model_28() -> None:
    limit = 0.05
    b, c = TRUE.viscous, TRUE.coulomb
    for v in (-8.0, -0.3, -0.02, 0.0, 0.01, 0.049, 2.5):
        expected = c * friction.smoothed_sign(v, limit) + b * v
        assert friction.friction_torque(v, b, c, limit) == pytest.approx(expected, rel=1e-12, abs=1e-15)
    # outside the band it is exactly α sign(θ̇) + β θ̇; at rest it vanishes (no chatter)
    assert friction.friction_torque(3.0, b, c, limit) == pytest.approx(0.04 + 9e-3)
    assert friction.friction_torque(-3.0, b, c, limit) == pytest.approx(-0.04 - 9e-3)
    assert friction.friction_torque(0.0, b, c, limit) == 0.0
    assert friction.friction_torque(0.025, b, c, limit) == pytest.approx(0.02 + 7.5e-5)


def test_friction_functions_callable_from_compiled_kernel() -> None:
    @numba.njit
    def kernel(velocities: np.ndarray, b: float, c: float, limit: float) -> np.ndarray:
        out = np.empty_like(velocities)
        for i in range(velocities.size):
            v = velocities[i]
            out[i] = friction.friction_torque(v, b, c, limit) - c * friction.smoothed_sign(v, limit)
        return out

    v = np.array([-1.0, -0.01, 0.0, 0.02, 4.0])
    assert np.allclose(kernel(v, TRUE.viscous, TRUE.coulomb, 0.05), TRUE.viscous * v, rtol=1e-12, atol=1e-15)


def test_friction_params_is_frozen_float_dataclass() -> None:
    p = FrictionParams(1, 2, 3)
    assert dataclasses.astuple(p) == (1.0, 2.0, 3.0) and isinstance(p.inertia, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.viscous = 0.0  # type: ignore[misc]
    assert dataclasses.replace(p, coulomb=0.5).coulomb == 0.5
