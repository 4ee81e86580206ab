"""Golden trajectories: per-tick traces of the Hand and episodes of every task, recorded once and compared
by ``tests/test_golden.py``, so that a change meant to preserve behaviour (a refactor) provably does.

    python tests/golden.py            # record tests/golden/*.npz with the code as it is now

Each scenario returns named arrays.  The recording notes its platform (:mod:`dlrhit_gym.fingerprint`): there
the test demands bit-identical arrays; on another CPU or build (CI's lowest versions) agreement within
rounding drift (:mod:`reproduction`).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

GOLDEN = Path(__file__).resolve().parent / "golden"
TICK_STRIDE = 5  # keep every 5th tick of a trace (1 kHz): any change in the loop shows up there too
CHAOTIC = ("episodes/FingerPress_variable_absolute",)
"""Recordings that another platform cannot follow within rounding: random absolute targets slam the fingertip
into the wall at every step, and each impact amplifies a build's 1e-11 differences (MuJoCo 4.0.1 against
4.1.0) to 1e-3 within the 25 steps.  Elsewhere these are checked by their statistics; on the recording
platform they are bit-identical like every other."""
PLATFORM_KEY = "__platform"


def _trace(trace) -> dict[str, np.ndarray]:
    return {k: np.asarray(v)[::TICK_STRIDE] for k, v in dataclasses.asdict(trace).items()}


def _hand(**kw):
    from dlrhit_gym import Hand

    return Hand(seed=0, **kw)


def free_step() -> dict[str, np.ndarray]:
    """Index finger in free space: x_d steps 5 mm sideways, then 8 mm down with an anisotropic K_x."""
    h = _hand(scene="free", fingers=("index",))
    h.set_target(h.target + [[0.0, 0.005, 0.0]], stiffness=[[500, 500, 500]], damping_ratio=0.7)
    a = _trace(h.run(0.3, record=True))
    h.set_target(h.target + [[0.0, 0.0, -0.008]], stiffness=[[300, 800, 1500]], damping_ratio=[[0.5, 0.7, 1.0]])
    b = _trace(h.run(0.3, record=True))
    return {f"{k}_{p}": v for p, t in (("a", a), ("b", b)) for k, v in t.items()}


def wall_push_release() -> dict[str, np.ndarray]:
    """Fig. 3 and Fig. 4: x_d 4 mm beyond the wall, then a 1.5 N push and its release (FD observer)."""
    out = {}
    h = _hand(scene="wall", fingers=("index",))
    h.set_target(h.target - 0.015 * h.surface.normal, stiffness=[[500, 500, 500]], damping_ratio=0.7)
    out.update({f"{k}_press": v for k, v in _trace(h.run(0.8, record=True)).items()})
    out["tip_force_press"] = h.tip_force()
    h = _hand(scene="free", fingers=("index",), observer="fd")
    out.update({f"{k}_push": v for k, v in _trace(h.apply_tip_force([[1.5, 0, 0]], 0.2, record=True)).items()})
    out.update({f"{k}_release": v for k, v in _trace(h.run(0.2, record=True)).items()})
    return out


def control_modes() -> dict[str, np.ndarray]:
    """Joint-position PD and raw motor torques on one finger; impedance on all five."""
    out = {}
    h = _hand(scene="free", fingers=("index",))
    h.set_motor_position_target(h.motor_positions() + [[0.1, -0.05, 0.05]], kp=5.0, kd=0.1)
    out.update({f"{k}_joint": v for k, v in _trace(h.run(0.2, record=True)).items()})
    h = _hand(scene="free", fingers=("index",))
    h.set_motor_torque([[0.05, -0.02, 0.03]])
    out.update({f"{k}_torque": v for k, v in _trace(h.run(0.1, record=True)).items()})
    h = _hand(scene="free")
    h.set_target(h.target + 0.004, stiffness=np.full((5, 3), 600.0))
    out.update({f"{k}_hand": v for k, v in _trace(h.run(0.1, record=True)).items()})
    return out


def episodes(steps: int = 25) -> dict[str, np.ndarray]:
    """``steps`` seeded random actions in every task, randomised, with every control of FingerPress."""
    import gymnasium as gym

    import dlrhit_gym.envs  # noqa: F401
    from dlrhit_gym.envs import ENV_IDS

    cases = [(i, {}) for i in ENV_IDS] + [
        ("DLRHit/FingerPress-v0", {"control": "joint_position"}),
        ("DLRHit/FingerPress-v0", {"control": "motor_torque"}),
        ("DLRHit/FingerPress-v0", {"impedance_mode": "variable", "target_mode": "absolute", "privileged": True}),
    ]
    out = {}
    for env_id, kw in cases:
        env = gym.make(env_id, randomize=True, disable_env_checker=True, **kw)
        name = env_id.split("/")[1].removesuffix("-v0") + "".join(f"_{v}" for v in kw.values() if v is not True)
        obs, info = env.reset(seed=7)
        rng = np.random.default_rng(7)
        flat = [_flat(obs)]
        rewards, tips, forces = [], [info["tip_pos"]], [info["tip_force"]]
        for _ in range(steps):
            obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
            flat.append(_flat(obs))
            rewards.append(r)
            tips.append(info["tip_pos"])
            forces.append(info["tip_force"])
            if term or trunc:
                break
        out[f"{name}_obs"] = np.array(flat)
        out[f"{name}_reward"] = np.array(rewards, float)
        out[f"{name}_tip_pos"] = np.array(tips)
        out[f"{name}_tip_force"] = np.array(forces)
        env.close()
    return out


def _flat(obs) -> np.ndarray:
    return np.concatenate([obs[k] for k in sorted(obs)]) if isinstance(obs, dict) else np.asarray(obs)


SCENARIOS = {f.__name__: f for f in (free_step, wall_push_release, control_modes, episodes)}


def platform() -> dict:
    from dlrhit_gym.fingerprint import fingerprint

    return fingerprint()


def recorded_platform(recording) -> dict | None:
    """The platform a loaded recording names (None: one from before platforms were recorded)."""
    return json.loads(str(recording[PLATFORM_KEY])) if PLATFORM_KEY in recording.files else None


def record(folder: Path = GOLDEN) -> None:
    folder.mkdir(exist_ok=True)
    for name, scenario in SCENARIOS.items():
        arrays = scenario()
        np.savez_compressed(folder / f"{name}.npz", **arrays, **{PLATFORM_KEY: np.array(json.dumps(platform()))})
        print(f"recorded {folder / name}.npz ({len(arrays)} arrays)")


if __name__ == "__main__":
    import sys

    record(Path(sys.argv[1]) if len(sys.argv) > 1 else GOLDEN)
