"""The library's knowledge of the stable gains (dlrhit_gym.sim.stability) and the Hand's StabilityWarning."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from dlrhit_gym import Hand, HandParams
from dlrhit_gym.sim import stability
from dlrhit_gym.sim.stability import (
    StabilityWarning,
    check_gain_ranges,
    check_gains,
    is_unstable,
    max_stable_stiffness,
)

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "gains"


def _params(**controller) -> HandParams:
    p = HandParams()
    return dataclasses.replace(p, controller=dataclasses.replace(p.controller, **controller))


def _flagged_and_stable_points():
    """Robust witnesses from the table: a point in a (B_θ/B, rate) block that is unstable throughout, and
    one in the slowest block that is stable throughout (both cheap to simulate at a low rate)."""
    blocks = sorted(stability.UNSTABLE.items(), key=lambda kv: kv[0][1])  # slowest rate first
    bad = next(key for key, grid in blocks if all(set(row) == {"x"} for row in grid))
    good = next(key for key, grid in blocks if all(set(row) == {"."} for row in grid))
    k, xi = stability.STIFFNESS[4], stability.DAMPING_RATIO[2]
    return (k, xi, *bad), (k, xi, *good)


def test_table_is_complete():
    assert set(stability.UNSTABLE) == {(r, hz) for r in stability.INERTIA_SCALE for hz in stability.CONTROL_HZ}
    for grid in stability.UNSTABLE.values():
        assert len(grid) == len(stability.DAMPING_RATIO)
        assert all(len(row) == len(stability.STIFFNESS) and set(row) <= {".", "x"} for row in grid)


def test_defaults_pass_and_build_no_warning():
    c = HandParams().controller
    assert check_gains(c.stiffness, c.damping_ratio, c.inertia_scale, c.control_hz) is None
    with warnings.catch_warnings():
        warnings.simplefilter("error", StabilityWarning)
        hand = Hand(fingers=("index",))
        hand.set_target(hand.target, stiffness=[[100, 500, 2000]], damping_ratio=[[0.3, 0.7, 1.5]])


def test_the_papers_range_is_stable_at_5_khz():
    # the defaults' B_θ/B and rate, ξ from 0.7 to 1.5: the paper's K_x range and beyond, between grid points too
    for k in (100.0, 250.0, 500.0, 600.0, 1000.0, 2000.0):
        for xi in (0.7, 0.85, 1.0, 1.5):
            assert check_gains(k, xi, 0.2, 5000.0) is None, (k, xi)


def test_unstable_corner_is_flagged_with_advice():
    msg = check_gains(2000.0, 0.7, 0.1, 500.0)
    assert msg is not None and "went unstable" in msg and "inertia_scale" in msg


def test_between_grid_points_is_conservative():
    bad, _ = _flagged_and_stable_points()
    k, xi, r, hz = bad
    # a point just next to an unstable grid point, inside its cell, is flagged too
    assert is_unstable(k * 1.01 if k < max(stability.STIFFNESS) else k * 0.99, xi, r, hz)


def test_beyond_the_benchmarked_grid_is_unknown():
    assert "unknown" in check_gains(5000.0, 0.7, 0.2, 5000.0)
    assert "unknown" in check_gains(500.0, 0.7, 1.0, 250.0)  # B_θ/B = 1 is stable at every benchmarked rate
    assert check_gains(50.0, 0.7, 0.2, 5000.0) is None  # softer than benchmarked: clamped, the safe side


def test_matrix_and_per_axis_gains():
    bad, _ = _flagged_and_stable_points()
    k, xi, r, hz = bad
    rot = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0]
    K = rot @ np.diag([min(stability.STIFFNESS), min(stability.STIFFNESS), k]) @ rot.T
    assert check_gains(K[None], xi, r, hz) == check_gains(k, xi, r, hz)  # the largest eigenvalue counts
    assert check_gains(500.0, [[0.7, 0.7, 0.7]], 0.2, 5000.0) is None


def test_hand_warns_at_construction_and_in_set_target():
    bad, _ = _flagged_and_stable_points()
    k, xi, r, hz = bad
    with pytest.warns(StabilityWarning, match="went unstable"):
        hand = Hand(fingers=("index",), control_hz=hz, params=_params(stiffness=k, damping_ratio=xi, inertia_scale=r))
    good = Hand(fingers=("index",))
    with pytest.warns(StabilityWarning, match="stability unknown"):
        good.set_target(good.target, stiffness=[[5000.0] * 3])
    with warnings.catch_warnings():
        warnings.simplefilter("error", StabilityWarning)
        hand.set_target(hand.target)  # no new gains asked: no check


def test_flagged_point_is_unstable_and_stable_point_is_stable_in_simulation():
    from dlrhit_gym.bench.design import NOMINAL
    from dlrhit_gym.bench.protocol import measure

    bad, good = _flagged_and_stable_points()
    for point, unstable in ((bad, True), (good, False)):
        k, xi, r, hz = point
        cfg = dataclasses.replace(NOMINAL, stiffness=k, damping_ratio=xi, inertia_scale=r, control_hz=hz)
        assert measure(cfg)["unstable"] is unstable, point
    assert max_stable_stiffness(0.7, 0.2, 5000.0) == max(stability.STIFFNESS)


def test_table_matches_the_committed_sweep():
    csv_path = RESULTS / "gains.csv"
    if not csv_path.exists():
        pytest.skip("no committed sweep results")
    from dlrhit_gym.bench.report import read_csv, stability_map

    rows = read_csv(csv_path)
    assert stability_map(rows) == stability.UNSTABLE
    stab = [r for r in rows if "stability" in r["groups"]]
    assert sorted({r["stiffness"] for r in stab}) == sorted(stability.STIFFNESS)
    assert sorted({r["damping_ratio"] for r in stab}) == sorted(stability.DAMPING_RATIO)


def test_one_message_per_unstable_grid_point():
    """A loop that asks for slightly different gains each step repeats one warning, not a new one per step."""
    bad, _ = _flagged_and_stable_points()
    k, xi, r, hz = bad
    msgs = {check_gains(k * f, xi, r, hz) for f in (0.999, 0.995, 0.99)}
    assert len(msgs) == 1 and None not in msgs
    with pytest.warns(StabilityWarning):
        hand = Hand(fingers=("index",), control_hz=hz, params=_params(inertia_scale=r))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        for f in np.linspace(0.9, 0.99, 20):  # inside one grid cell
            hand.set_target(hand.target, stiffness=[[k * f] * 3], damping_ratio=xi)
    assert len([w for w in caught if w.category is StabilityWarning]) == 1


def test_gain_ranges_of_an_action_space():
    assert check_gain_ranges((50.0, 2000.0), (0.7, 1.5), 0.2, 5000.0) is None  # the defaults' rate and B_θ/B
    bad, _ = _flagged_and_stable_points()
    k, xi, r, hz = bad
    assert "went unstable" in check_gain_ranges((k / 2, k * 2), (xi, xi), r, hz)
