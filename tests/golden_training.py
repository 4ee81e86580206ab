"""Golden training runs: a fixed-seed short ``train`` of SAC, and of SAC with scripted demonstrations, reduced to
the SHA-256 of every network parameter, of the observation statistics and of the evaluation curves.

``tests/test_golden_training.py`` reruns them and compares bit for bit on the versions they were recorded
with (training is deterministic on one torch thread): a refactoring of the learning side must not move a
single weight.  A change meant to alter training re-records them (``python tests/golden_training.py``) and
says so.
"""

from __future__ import annotations

import hashlib
import importlib.metadata as md
import io
import json
import tempfile
import zipfile
from pathlib import Path

import numpy as np

GOLDEN = Path(__file__).resolve().parent / "golden" / "training.json"
SMOKE = {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000}
DEMOS = {"warm_start_steps": 50, "critic_warmup_steps": 96}  # the actor's own SAC gradient on from step 96
RUN = {"steps": 192, "seed": 3, "eval_every": 64, "eval_episodes": 1, "progress_bar": False, "algo_kwargs": SMOKE}


def versions() -> dict[str, str]:
    names = ("mujoco", "numpy", "numba", "torch", "stable-baselines3", "gymnasium")
    return {n: md.version(n) for n in names}


def _digest(a) -> str:
    a = np.ascontiguousarray(a)
    return hashlib.sha256(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes()).hexdigest()


def fingerprint(out: Path) -> dict[str, str]:
    """SHA-256 of each tensor of model.zip's policy (actor, critics, targets), of the observation statistics and
    of evaluations.npz."""
    import torch

    prints = {}
    with zipfile.ZipFile(out / "model.zip") as z:
        state = torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu", weights_only=True)
    for k, v in sorted(state.items()):
        prints[f"policy/{k}"] = _digest(v.numpy())
    if (out / "vecnormalize.pkl").exists():
        import pickle

        with open(out / "vecnormalize.pkl", "rb") as f:
            vn = pickle.load(f)
        prints["obs_rms/mean"], prints["obs_rms/var"] = _digest(vn.obs_rms.mean), _digest(vn.obs_rms.var)
    ev = np.load(out / "evaluations.npz")
    for k in sorted(ev.files):
        prints[f"evaluations/{k}"] = _digest(ev[k])
    return prints


def sac(out: Path) -> dict[str, str]:
    """SAC on FingerPress (the tallies scaled by their bounds, observations standardised)."""
    from dlrhit_gym.rl.training import train

    return fingerprint(train("FingerPress", "sac", out=out, command="golden", **RUN))


def sac_with_demonstrations(out: Path) -> dict[str, str]:
    """SAC with 2 noisy scripted demonstrations of FingerPress: warm start, cloning-only actor, then SAC's own."""
    from unittest import mock

    import dlrhit_gym.rl.training as training

    cfg = training.load_config("FingerPress")
    cfg["demos"].update(DEMOS)
    with mock.patch.object(training, "load_config", lambda task: cfg):
        out = training.train("FingerPress", "sac", out=out, demos="scripted", demo_episodes=2, command="golden", **RUN)
    return fingerprint(out)


RUNS = {f.__name__: f for f in (sac, sac_with_demonstrations)}


def record() -> None:
    from dlrhit_gym.rl.extras import set_threads

    set_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        runs = {name: run(Path(tmp) / name) for name, run in RUNS.items()}
    GOLDEN.write_text(json.dumps({"versions": versions(), "runs": runs}, indent=1) + "\n")
    print(f"recorded {GOLDEN} ({', '.join(runs)})")


if __name__ == "__main__":
    record()
