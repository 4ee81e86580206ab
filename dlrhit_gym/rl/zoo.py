"""rl-zoo3 hyperparameter files, generated from ``agents/configs/*.toml``: ``agents/rl_zoo3/<algo>.yml``.

The TOML configs stay the one source; these YAML files give `rl-zoo3 <https://github.com/DLR-RM/rl-baselines3-zoo>`_
the same environment keyword arguments, observation normalisation, step budget, policy and
hyperparameters as ``dlrhit-gym train`` (HandReach: ``MultiInputPolicy`` with HER for SAC)::

    python -m dlrhit_gym.rl.zoo              # rewrite agents/rl_zoo3/{sac,ppo}.yml (a test fails when they differ)
    python -m dlrhit_gym.rl.zoo --check      # exit 1 where the shipped files differ from the configs
    python -m dlrhit_gym.rl.zoo --path sac   # where the shipped sac.yml lies (for rl-zoo3's -conf)

    python -m rl_zoo3.train --algo sac --env DLRHit/FingerReach-v0 --gym-packages dlrhit_gym \\
        -conf agents/rl_zoo3/sac.yml --num-threads 1 --eval-freq 5000 --eval-episodes 20 -f logs
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from importlib import resources
from pathlib import Path

import gymnasium as gym

from .tasks import ALGOS, TASKS, env_id, load_config

HEADER = """\
# rl-zoo3 hyperparameters ({algo}) for the DLR/HIT Hand II tasks: the same env kwargs, normalisation, step
# budget, policy and hyperparameters as `dlrhit-gym train --algo {algo}`.
# GENERATED from agents/configs/*.toml by `python -m dlrhit_gym.rl.zoo`: edit those, then rerun it.
#
#   python -m rl_zoo3.train --algo {algo} --env DLRHit/FingerReach-v0 --gym-packages dlrhit_gym \\
#       -conf agents/rl_zoo3/{algo}.yml --num-threads 1 --eval-freq 5000 --eval-episodes 20 -f logs
"""


def _dict_observations(task: str, env_kwargs: dict) -> bool:
    import dlrhit_gym.envs  # noqa: F401

    env = gym.make(env_id(task), **env_kwargs)
    try:
        return isinstance(env.observation_space, gym.spaces.Dict)
    finally:
        env.close()


def hyperparams(algo: str) -> dict[str, dict]:
    """rl-zoo3's hyperparameter dict for ``algo``: env id → its entry, from the task's TOML config."""
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    out = {}
    for task in TASKS:
        cfg = load_config(task)
        run, env_kwargs = cfg.get("train", {}), dict(cfg.get("env", {}))
        entry: dict = {
            "n_timesteps": int(run.get("steps", 50_000)),
            "policy": "MultiInputPolicy" if _dict_observations(task, env_kwargs) else "MlpPolicy",
        }
        if env_kwargs:
            entry["env_kwargs"] = env_kwargs
        if run.get("normalize_observations", False):
            entry["normalize"] = {"norm_obs": True, "norm_reward": False}
        entry.update(cfg.get(algo, {}))
        if algo == "sac" and "her" in cfg:
            entry["replay_buffer_class"] = "HerReplayBuffer"  # rl-zoo3 evaluates the name
            entry["replay_buffer_kwargs"] = dict(cfg["her"])
        out[env_id(task)] = entry
    return out


def _yaml(value) -> str:
    """One value in YAML flow style, as PyYAML (YAML 1.1) reads it back."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        return text if re.fullmatch(r"-?\d+\.\d+", text) else f"!!float {text}"  # YAML 1.1 reads 1e-05 as a string
    if isinstance(value, str):
        return (
            value if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", value) and value not in _YAML_WORDS else json.dumps(value)
        )
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_yaml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_yaml(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"no YAML for {value!r}")


_YAML_WORDS = {"true", "false", "yes", "no", "on", "off", "null", "y", "n"}  # YAML 1.1 reads these as bool/null


def yaml_text(algo: str) -> str:
    """The text of ``agents/rl_zoo3/<algo>.yml``."""
    lines = [HEADER.format(algo=algo)]
    for eid, entry in hyperparams(algo).items():
        lines.append(f"{json.dumps(eid)}:")
        lines += [f"  {k}: {_yaml(v)}" for k, v in entry.items()]
        lines.append("")
    return "\n".join(lines)


def config_path(algo: str) -> Path:
    """Where the shipped ``<algo>.yml`` lies (``agents/rl_zoo3/``, shipped as ``dlrhit_gym.agents``)."""
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    return Path(str(resources.files("dlrhit_gym.agents") / "rl_zoo3" / f"{algo}.yml"))


def write(folder: Path | None = None) -> list[Path]:
    """Write ``<algo>.yml`` for every algorithm into ``folder`` (default: the shipped ``agents/rl_zoo3/``)."""
    paths = []
    for algo in ALGOS:
        path = (Path(folder) / f"{algo}.yml") if folder is not None else config_path(algo)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(yaml_text(algo))
        paths.append(path)
    return paths


def stale() -> list[Path]:
    """The shipped files that differ from what the configs generate."""
    return [config_path(a) for a in ALGOS if not config_path(a).is_file() or config_path(a).read_text() != yaml_text(a)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dlrhit_gym.rl.zoo", description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 where the shipped files differ from the configs")
    ap.add_argument("--path", choices=ALGOS, help="print where the shipped ALGO.yml lies and exit")
    args = ap.parse_args(argv)
    if args.path:
        print(config_path(args.path))
        return 0
    if args.check:
        bad = stale()
        for p in bad:
            print(f"{p} differs from agents/configs: run python -m dlrhit_gym.rl.zoo", file=sys.stderr)
        return 1 if bad else 0
    for p in write():
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
