"""Behaviour preserved on the learning side: the golden training runs of ``tests/golden_training.py`` (SAC, and
SAC with demonstrations) retrained by the code as it is now give the recorded weights, observation statistics
and evaluation curves bit for bit on the platform they were recorded on, and their statistics elsewhere."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="needs the rl extra")

from golden_training import GOLDEN, RUNS, platform  # noqa: E402
from reproduction import platform_note, strict  # noqa: E402

GROUPS = ("policy/actor.", "policy/critic.", "policy/critic_target.", "obs_rms/mean", "obs_rms/var")
TRAINING_STAT_RTOL = 2e-2
"""Another platform's drift of a golden run's statistics: the norm of each network's parameters (actor,
critics, target critics) and of the observation statistics, relative.  SAC's updates are chaotic: torch's
float32 kernels, rounding by an ulp (6e-8) differently per operation, part single weights by up to 30 % within
the 128 updates (scalar output biases near 0), but each network's norm by 5e-3 at most and the observation
statistics by 3e-3 (ATEN_CPU_CAPABILITY=default against AVX2, on an AMD EPYC); the tolerance is 4 × that."""
EXACT = ("evaluations/timesteps",)  # the schedule of the evaluations


def _group_norms(norms: dict[str, float]) -> dict[str, float]:
    return {g: float(np.sqrt(sum(v**2 for k, v in norms.items() if k.startswith(g)))) for g in GROUPS}


@pytest.mark.rl
@pytest.mark.parametrize("name", list(RUNS))
def test_golden_training_run_is_reproduced(name, tmp_path):
    recorded = json.loads(GOLDEN.read_text())
    was, here = recorded.get("platform"), platform()
    from dlrhit_gym.rl.extras import set_threads

    set_threads(1)
    now, want = RUNS[name](tmp_path / name), recorded["runs"][name]
    assert sorted(now["digests"]) == sorted(want["digests"])
    if strict(was, here):
        changed = [k for k in want["digests"] if now["digests"][k] != want["digests"][k]]
        assert not changed, f"{len(changed)} of {len(want['digests'])} differ, e.g. {changed[:5]}"
        return
    where = platform_note(was, here)
    assert all(now["digests"][k] == want["digests"][k] for k in EXACT), where
    got, ref = _group_norms(now["norms"]), _group_norms(want["norms"])
    far = {g: got[g] / ref[g] - 1 for g in GROUPS if ref[g] and not abs(got[g] / ref[g] - 1) <= TRAINING_STAT_RTOL}
    assert not far, f"norms drift past {TRAINING_STAT_RTOL} ({where}): {far}"
