"""Behaviour preserved: the golden trajectories of ``tests/golden.py`` recomputed by the code as it is now.

Bit-identical on the platform they were recorded on; on another (another CPU's kernels, another build) within
the rounding drift of :data:`reproduction.GOLDEN_RTOL`, the chaotic recordings by their statistics.  A change
meant to alter behaviour re-records them (``python tests/golden.py``) and says so.
"""

from __future__ import annotations

import numpy as np
import pytest
from golden import CHAOTIC, GOLDEN, PLATFORM_KEY, SCENARIOS, platform, recorded_platform
from reproduction import CHAOTIC_STAT_RTOL, GOLDEN_RTOL, platform_note, strict


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_golden_trajectory_is_reproduced(name):
    path = GOLDEN / f"{name}.npz"
    assert path.is_file(), f"{path} missing: run `python tests/golden.py`"
    recorded = np.load(path)
    was, here = recorded_platform(recorded), platform()
    exact, where = strict(was, here), platform_note(was, here)
    now = SCENARIOS[name]()
    expected = {k: recorded[k] for k in recorded.files if k != PLATFORM_KEY and not k.startswith("__version_")}
    assert sorted(now) == sorted(expected)
    for key, want in expected.items():
        got = np.asarray(now[key])
        msg = f"{name}/{key}, {where}"
        assert got.shape == want.shape, msg
        if exact:
            np.testing.assert_array_equal(got, want, err_msg=msg)
            continue
        assert np.all(np.isfinite(got)) == np.all(np.isfinite(want)), msg
        if not want.size:
            continue
        scale = max(float(np.max(np.abs(want))), 1e-12)
        if f"{name}/{key}".startswith(CHAOTIC):  # their trajectories part; their statistics stay
            for stat in (np.mean, np.std):
                assert abs(stat(got) - stat(want)) <= CHAOTIC_STAT_RTOL * scale, f"{msg}: {stat.__name__}"
        else:
            np.testing.assert_allclose(got, want, rtol=0, atol=GOLDEN_RTOL * scale, err_msg=msg)
