"""CI's core-only check (variants (a) and (b) of .ci/run): what a plain ``pip install .`` must give.

Every registered task is made, reset and stepped, and passes Gymnasium's ``check_env`` exactly as a user
calls it (headless); the README's Python examples run; ``identify`` and a quick gain benchmark run.  No
pytest, scipy, torch or Stable-Baselines3 here: those belong to the extras.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from readme_examples import python_examples  # noqa: E402

import dlrhit_gym  # noqa: E402, F401  (registers the ids)


def main() -> int:
    t0 = time.perf_counter()
    for extra in ("scipy", "torch", "stable_baselines3", "pytest"):
        if importlib.util.find_spec(extra) is not None:
            print(f"note: {extra} is installed; this check is meant for the core dependencies alone")
    ids = sorted(i for i in gym.registry if i.startswith("DLRHit/"))
    assert ids, "no DLRHit task registered"
    for env_id in ids:
        env = gym.make(env_id)
        obs, info = env.reset(seed=0)
        for _ in range(3):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert env.observation_space.contains(obs), f"{env_id}: observation outside its space"
            assert np.isfinite(reward), f"{env_id}: reward {reward}"
        env.close()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the checker's advice (wrappers, bounds) is not a failure
            check_env(gym.make(env_id))
        print(f"ok  {env_id}: make, reset, step, check_env")
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            for readme, line, code in python_examples():
                if "stable_baselines3" in code or "torch" in code:
                    print(f"skip {readme}:{line} (needs the rl extra)")
                    continue
                exec(compile(code, f"{readme}:{line}", "exec"), {"__name__": "__readme__"})
                print(f"ok  {readme}:{line} runs")
        finally:
            os.chdir(cwd)
        cli = str(Path(sys.executable).parent / "dlrhit-gym")  # the console script of this venv
        for cmd in (
            [cli, "identify", "--duration", "1"],
            [cli, "bench", "gains", "--quick", "--no-progress", "--out", str(Path(tmp) / "gains")],
        ):
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            print(f"ok  dlrhit-gym {' '.join(cmd[1:4])}")
    print(f"core check passed in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
