"""Golden training runs: a fixed-seed short ``train`` of SAC, and of SAC with scripted demonstrations, reduced to
the SHA-256 of every network parameter, of the observation statistics and of the evaluation curves, and to
their norms, for platforms that round differently.

``tests/test_golden_training.py`` reruns them and compares the digests bit for bit on the platform they were
recorded on (:mod:`dlrhit_gym.fingerprint`; training is deterministic on one torch thread): a refactoring of the
learning side must not move a single weight.  Elsewhere training is chaotic (another CPU's float32 rounding
grows to 1e-2 of some weights within the 128 updates) and it compares statistics: each network's norm.  A
change meant to alter training re-records them (``python tests/golden_training.py``) and says so.
"""

from __future__ import annotations

import hashlib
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


def platform() -> dict:
    from dlrhit_gym.fingerprint import fingerprint

    return fingerprint(with_rl=True)


def _digest(a) -> str:
    a = np.ascontiguousarray(a)
    return hashlib.sha256(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes()).hexdigest()


def arrays(out: Path) -> dict[str, np.ndarray]:
    """Each tensor of model.zip's policy (actor, critics, targets), the observation statistics and
    evaluations.npz's arrays, by name."""
    import torch

    with zipfile.ZipFile(out / "model.zip") as z:
        state = torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu", weights_only=True)
    found = {f"policy/{k}": v.numpy() for k, v in sorted(state.items())}
    if (out / "vecnormalize.pkl").exists():
        import pickle

        with open(out / "vecnormalize.pkl", "rb") as f:
            vn = pickle.load(f)
        found["obs_rms/mean"], found["obs_rms/var"] = vn.obs_rms.mean, vn.obs_rms.var
    ev = np.load(out / "evaluations.npz")
    found.update({f"evaluations/{k}": ev[k] for k in sorted(ev.files)})
    return found


def fingerprint(out: Path) -> dict[str, dict]:
    """The SHA-256 (``digests``) and the Euclidean norm (``norms``) of every array of :func:`arrays`."""
    found = arrays(out)
    flat = {k: np.asarray(v, np.float64).ravel() for k, v in found.items()}
    return {
        "digests": {k: _digest(v) for k, v in found.items()},
        "norms": {k: float(np.sqrt(v @ v)) for k, v in flat.items()},
    }


def sac(out: Path) -> dict[str, str]:
    """SAC on FingerPress (the tallies scaled by their bounds, observations standardised)."""
    from dlrhit_gym.rl.training import train

    return fingerprint(train("FingerPress", "sac", out=out, command="golden", backend="sb3", **RUN))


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


def record(path: Path = GOLDEN) -> None:
    from dlrhit_gym.rl.extras import set_threads

    set_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        runs = {name: run(Path(tmp) / name) for name, run in RUNS.items()}
    path.write_text(json.dumps({"platform": platform(), "runs": runs}, indent=1) + "\n")
    print(f"recorded {path} ({', '.join(runs)})")


if __name__ == "__main__":
    import sys

    record(Path(sys.argv[1]) if len(sys.argv) > 1 else GOLDEN)
