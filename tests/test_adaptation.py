"""The adaptation level of FingerPress (``level=3``): a spring-mounted wall of unseen stiffness, its checks and
physics, and the committed reference controllers (``benchmarks/results/adaptation``)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import dlrhit_gym  # noqa: F401
from dlrhit_gym import Hand
from dlrhit_gym.envs.adaptive import settings_for
from dlrhit_gym.envs.episodes import run_episode
from dlrhit_gym.envs.scripted import scripted_policy
from dlrhit_gym.rl.tasks import TEST_SEEDS
from dlrhit_gym.sim.params import HandParams, SurfaceMount

RESULTS = Path(__file__).parents[1] / "benchmarks" / "results" / "adaptation" / "results.jsonl"


def test_level_3_draws_the_wall_stiffness_within_its_range_and_never_observes_it():
    env = gym.make("DLRHit/FingerPress-v0", level=3, privileged=True).unwrapped
    lo, hi = env.surface_stiffness
    assert (lo, hi) == (300.0, 20_000.0)
    spring = env.model.joint("surface_spring").id
    drawn = []
    for seed in range(8):
        obs, info = env.reset(seed=seed)
        k = info["task_params"]["surface_stiffness"]
        assert lo <= k <= hi and env.model.jnt_stiffness[spring] == k  # what MuJoCo simulates
        drawn.append(k)
    assert len(set(drawn)) == 8 and max(drawn) / min(drawn) > 5
    assert not any("stiff" in name for name in env.observation_layout)  # nor among the privileged extras
    soft, stiff = (
        gym.make("DLRHit/FingerPress-v0", level=3, privileged=True, surface_stiffness=(k, k)).unwrapped
        for k in (300.0, 20_000.0)
    )
    assert np.array_equal(soft.reset(seed=0)[0], stiff.reset(seed=0)[0])  # the reset shows nothing of k


def test_levels_below_3_keep_the_rigid_wall_and_report_no_task_params():
    env = gym.make("DLRHit/FingerPress-v0", level=2).unwrapped
    _, info = env.reset(seed=0)
    assert "task_params" not in info and env.model.njnt == gym.make("DLRHit/FingerPress-v0").unwrapped.model.njnt
    assert env.model.body("surface").mocapid[0] >= 0 and env.hand.params.mount is None


@pytest.mark.parametrize("bad", [(100.0, 1000.0), (300.0, 60_000.0), (-1.0, 300.0)])
def test_a_stiffness_range_outside_the_safe_one_is_a_value_error(bad):
    with pytest.raises(ValueError, match=r"surface_stiffness must lie within the physically safe range \[200, 50000\]"):
        gym.make("DLRHit/FingerPress-v0", level=3, surface_stiffness=bad)
    hand = Hand(scene="wall", fingers=("index",), params=HandParams(mount=SurfaceMount()))
    with pytest.raises(ValueError, match="safe range"):
        hand.set_surface_stiffness(bad[0] if bad[0] < 200 else bad[1])
    with pytest.raises(ValueError, match="no spring"):
        Hand(scene="wall", fingers=("index",)).set_surface_stiffness(1000.0)


@pytest.mark.parametrize("k", [300.0, 3000.0, 20_000.0])
def test_the_mounted_wall_feels_its_stiffness_under_a_press(k):
    """Pressed by the finger to rest, the wall gives F / k: its measured stiffness (true force over the plate's
    deflection) is the drawn k within 10 %."""
    hand = Hand(scene="wall", fingers=("index",), seed=0, params=HandParams(mount=SurfaceMount()))
    hand.set_surface_stiffness(k)
    n = hand.surface.normal
    hand.set_target(hand.target - 0.014 * n, stiffness=[[800, 800, 800]], damping_ratio=1.0)
    hand.run(1.0)
    force = float(hand.tip_force()[0] @ n)
    deflection = hand.surface_deflection()
    assert force > 0.3 and deflection > 0
    assert force / deflection == pytest.approx(k, rel=0.1)


@pytest.mark.parametrize("k", [200.0, 50_000.0])
def test_an_extreme_stiffness_never_makes_nan_and_ends_unstable_episodes(k):
    env = gym.make("DLRHit/FingerPress-v0", level=3, surface_stiffness=(k, k), impedance_mode="variable")
    rng = np.random.default_rng(0)
    env.reset(seed=1)
    for _ in range(40):
        obs, _, _, truncated, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        assert np.all(np.isfinite(obs))
        if truncated:
            assert info["sim_unstable"]
            break


def test_the_oracle_table_picks_its_bin():
    table = ((0.0, {"gain": 1.0}), (800.0, {"gain": 0.6}), (6000.0, {"gain": 0.3}))
    assert [settings_for(table, k)["gain"] for k in (300.0, 800.0, 5999.0, 20_000.0)] == [1.0, 0.6, 0.6, 0.3]


@pytest.mark.parametrize("seed", [0, 1])
def test_the_press_told_a_soft_wall_overshoots_unless_its_force_loop_waits_for_x_d(seed):
    """On a 300 N/m wall x_d needs F*·(1/K + 1/k) beyond the contact, some 5 steps at the 5 mm step limit: the
    force loop integrating meanwhile winds up past 8 N; with ``anti_windup`` it waits and holds F*.  The
    defaults (``wall_stiffness`` 0, ``anti_windup`` 0) are the rigid-wall press of levels 0-2."""
    env = gym.make("DLRHit/FingerPress-v0", level=3, impedance_mode="variable_kp", surface_stiffness=(300.0, 300.0))
    assert scripted_policy(env).series(700.0) == 700.0
    told = {"stiffness": 700.0, "wall_stiffness": 300.0, "gain": 0.5, "approach_step": 0.005}
    assert scripted_policy(env).configure(told).series(700.0) == pytest.approx(210.0)
    wound, waiting = (
        run_episode(env, scripted_policy(env).configure({**told, "anti_windup": aw}), seed) for aw in (0, 1)
    )
    assert wound.infos[-1]["peak_force"] > 8.0 and not wound.success
    assert waiting.infos[-1]["peak_force"] < 8.0 and waiting.success


def _rows() -> dict[str, dict]:
    return {r["controller"]: r for r in map(json.loads, RESULTS.read_text().splitlines()) if r["kind"] == "row"}


def test_the_committed_reference_table_is_complete():
    """The four rows on the same 100 test episodes.  Issue 42's targets (best constant <= 50 %, oracle >= 90 %)
    are NOT met by this level (92 % and 87 %): the integral force loop adapts to the wall's stiffness on its own.
    The test checks what was measured, not the targets (the README and the docstring say so)."""
    rows = _rows()
    assert set(rows) == {"scripted", "best constant", "oracle", "adaptive"}
    for r in rows.values():
        assert r["first_seed"] == TEST_SEEDS[0] and r["episodes"] == len(r["successes"]) >= 100
        assert r["success"] == pytest.approx(np.mean(r["successes"]))
        assert min(r["k"]) >= 300.0 and max(r["k"]) <= 20_000.0
    assert rows["scripted"]["success"] <= 0.5 and rows["best constant"]["success"] > rows["scripted"]["success"]
    table = (RESULTS.parent / "table.md").read_text()
    assert all(f"| {name} | {r['success']:.0%} |" in table for name, r in rows.items())
