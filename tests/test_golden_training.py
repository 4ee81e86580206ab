"""Behaviour preserved on the learning side: the golden training runs of ``tests/golden_training.py`` (SAC, and
SAC with demonstrations) retrained by the code as it is now give the recorded weights, observation statistics
and evaluation curves bit for bit, on the versions they were recorded with."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("stable_baselines3", reason="needs the rl extra")

from golden_training import GOLDEN, RUNS, versions  # noqa: E402


@pytest.mark.rl
@pytest.mark.parametrize("name", list(RUNS))
def test_golden_training_run_is_reproduced_bit_for_bit(name, tmp_path):
    recorded = json.loads(GOLDEN.read_text())
    if recorded["versions"] != versions():
        pytest.skip(f"recorded with {recorded['versions']}, here {versions()}: another build's rounding")
    from dlrhit_gym.rl.extras import set_threads

    set_threads(1)
    now = RUNS[name](tmp_path / name)
    want = recorded["runs"][name]
    assert sorted(now) == sorted(want)
    changed = [k for k in want if now[k] != want[k]]
    assert not changed, f"{len(changed)} of {len(want)} differ, e.g. {changed[:5]}"
