"""Behaviour preserved: the golden trajectories of ``tests/golden.py`` recomputed by the code as it is now.

Bit-identical on the MuJoCo, numpy and numba versions they were recorded with; within rounding drift on
others.  A change meant to alter behaviour re-records them (``python tests/golden.py``) and says so.
"""

from __future__ import annotations

import numpy as np
import pytest
from golden import CHAOTIC, CROSS_VERSION_RTOL, GOLDEN, SCENARIOS, versions


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_golden_trajectory_is_reproduced(name):
    path = GOLDEN / f"{name}.npz"
    assert path.is_file(), f"{path} missing: run `python tests/golden.py`"
    recorded = np.load(path)
    meta = {k.removeprefix("__version_"): str(recorded[k]) for k in recorded.files if k.startswith("__version_")}
    same_versions = meta == versions()
    now = SCENARIOS[name]()
    expected = {k: recorded[k] for k in recorded.files if not k.startswith("__version_")}
    assert sorted(now) == sorted(expected)
    for key, want in expected.items():
        got = np.asarray(now[key])
        assert got.shape == want.shape, key
        if same_versions:
            np.testing.assert_array_equal(got, want, err_msg=f"{name}/{key} (recorded with {meta})")
        elif f"{name}/{key}".startswith(CHAOTIC):
            assert np.all(np.isfinite(got)), f"{name}/{key}"
        else:
            scale = max(float(np.max(np.abs(want))) if want.size else 0.0, 1e-12)
            np.testing.assert_allclose(
                got, want, rtol=0, atol=CROSS_VERSION_RTOL * scale, err_msg=f"{name}/{key} ({meta} → {versions()})"
            )
