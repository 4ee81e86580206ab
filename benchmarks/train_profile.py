"""Where a SAC training step of ``dlrhit-gym train`` spends its time: the env (its Python and the compiled 5 kHz
kernel), Gymnasium's and SB3's wrappers, observation normalisation, the replay buffer and the learner, from
cProfile's cumulative times over a short run, and the run's env steps per second without the profiler.

    python benchmarks/train_profile.py [--task FingerPress] [--steps 3000] [--n-envs 1] [--gradient-steps 1]
        [--adam foreach|fused|loop] [--label NAME] [--out benchmarks/results/train_profile.json]

``--n-envs 2 --gradient-steps 2`` keeps the update-to-data ratio (one gradient step per env step) while the
two envs step on two threads; ``--adam`` picks torch's Adam kernel (:data:`ADAMS`: ``dlrhit-gym train``'s
multi-tensor default, its ``--fused-adam``, or the loop SB3 used before).  Results are appended to the JSON
(one entry per configuration).
"""

from __future__ import annotations

import argparse
import cProfile
import json
import platform
import pstats
import tempfile
import time
from pathlib import Path

# (label, file suffix, function name): cumulative time of each, summed over matching entries
PARTS = {
    "hand (the compiled 5 kHz kernel and its call)": [("dlrhit_gym/sim/hand.py", "_advance")],
    "env step (DLRHitEnv.step, kernel included)": [("dlrhit_gym/envs/base.py", "step")],
    "vec env step (Gymnasium + SB3 wrappers, env included)": [
        ("stable_baselines3/common/vec_env/base_vec_env.py", "step")
    ],
    "normalisation (VecNormalize)": [("vec_normalize.py", "normalize_obs"), ("running_mean_std.py", "update")],
    "replay buffer (add, sample)": [("buffers.py", "add"), ("buffers.py", "sample")],
    "acting (actor forward)": [("off_policy_algorithm.py", "_sample_action")],
    "learner (SAC.train)": [("sac/sac.py", "train")],
    "whole run (learn)": [("off_policy_algorithm.py", "learn")],
}


def _cumulative(stats: pstats.Stats, parts: list[tuple[str, str]]) -> float:
    total = 0.0
    for (file, _, name), (_, _, _, cum, _) in stats.stats.items():
        if any(file.endswith(f) or f in file for f, n in parts if n == name):
            total += cum
    return total


ADAMS = ("foreach", "fused", "loop")
"""torch's Adam kernels: ``dlrhit-gym train``'s default multi-tensor one, its ``--fused-adam``, and the loop over
the parameters that SB3 gets from torch on the CPU when nothing is said (the default before the multi-tensor one)."""


def _train(task: str, steps: int, n_envs: int, gradient_steps: int, out: Path, adam: str) -> Path:
    from dlrhit_gym.rl.training import load_config, train

    algo_kwargs = {"gradient_steps": gradient_steps, "learning_starts": 500}
    if adam == "loop":
        policy_kwargs = load_config(task)["sac"].get("policy_kwargs", {})
        algo_kwargs["policy_kwargs"] = {**policy_kwargs, "optimizer_kwargs": {"foreach": False}}
    fused = adam == "fused"
    return train(task, "sac", steps=steps, n_envs=n_envs, out=out, eval_every=10**9, eval_episodes=1,
                 progress_bar=False, algo_kwargs=algo_kwargs, command="benchmark", fused_adam=fused)  # fmt: skip


def profile(task: str, steps: int, n_envs: int, gradient_steps: int, adam: str = "foreach") -> dict:
    """The split of one profiled run, and the steps per second of an unprofiled run of the same recipe."""
    with tempfile.TemporaryDirectory() as tmp:
        _train(task, 600, n_envs, gradient_steps, Path(tmp) / "warm", adam)  # compile and load once
        t0 = time.perf_counter()
        run = _train(task, steps, n_envs, gradient_steps, Path(tmp) / "plain", adam)
        wall = time.perf_counter() - t0
        summary = json.loads((run / "summary.json").read_text())
        prof = cProfile.Profile()
        prof.enable()
        _train(task, steps, n_envs, gradient_steps, Path(tmp) / "profiled", adam)
        prof.disable()
    stats = pstats.Stats(prof)
    seconds = {label: _cumulative(stats, parts) for label, parts in PARTS.items()}
    whole = seconds["whole run (learn)"]
    return {
        "task": task,
        "steps": steps,
        "n_envs": n_envs,
        "gradient_steps": gradient_steps,
        "update_to_data": gradient_steps / n_envs,
        "adam": adam,
        "steps_per_s": summary["steps_per_s"],
        "wall_s_including_setup": wall,
        "profiled_seconds": seconds,
        "profiled_share": {k: v / whole for k, v in seconds.items()},
        "machine": f"{platform.machine()}, {platform.python_version()}",
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="FingerPress")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--n-envs", type=int, default=1)
    ap.add_argument("--gradient-steps", type=int, default=1)
    ap.add_argument("--adam", choices=ADAMS, default="foreach", help="torch's Adam kernel (see ADAMS)")
    ap.add_argument("--label", default=None, help="a name for this configuration in the JSON")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/train_profile.json"))
    a = ap.parse_args(argv)
    result = {"label": a.label or f"n_envs={a.n_envs}, gradient_steps={a.gradient_steps}"}
    result |= profile(a.task, a.steps, a.n_envs, a.gradient_steps, a.adam)
    rows = json.loads(a.out.read_text()) if a.out.exists() else []
    rows = [r for r in rows if r["label"] != result["label"]] + [result]
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(rows, indent=2) + "\n")
    print(f"{result['label']}: {result['steps_per_s']:.0f} env steps/s (UTD {result['update_to_data']:g})")
    for k, v in result["profiled_share"].items():
        print(f"  {k:<55} {v:6.1%}  ({result['profiled_seconds'][k]:.2f} s)")


if __name__ == "__main__":
    main()
