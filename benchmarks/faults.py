"""Sensor faults: detection delay and fingertip force per fault kind (issue 43, part 3).

For each kind, ``--episodes`` scripted episodes of FingerPress and FingerSlide (randomised, the env's own fault
draw of :data:`dlrhit_gym.envs.faults.FAULT_MODEL`, seeds from ``dlrhit_gym.rl.tasks.TEST_SEEDS``) run beside
their healthy twin (the same seed with ``options={"sensor_fault": None}``, the same actions): the two are one
episode, bit for bit, up to the fault.  Per episode: whether and by which check the monitor flagged it, the
delay, the peak TRUE fingertip force from the fault's step to the end (the detection, or the time limit) and
its largest deviation from the twin's at the same instants (the ends of the env steps before the detection; the
tick-exact comparison is ``tests/test_faults.py``'s), beside the derived bound at the delay
(:func:`dlrhit_gym.sim.faults.force_deviation_bound`).

    python benchmarks/faults.py [--episodes 24] [--out benchmarks/results/faults]
"""

from __future__ import annotations

import argparse
import csv
import shlex
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import dlrhit_gym  # noqa: F401
from dlrhit_gym.envs.scripted import scripted_policy
from dlrhit_gym.rl.tasks import TEST_SEEDS
from dlrhit_gym.sim import faults as F

TASKS = ("FingerPress", "FingerSlide")


def episode(env, twin, policy, seed: int) -> dict:
    obs, info = env.reset(seed=seed)
    twin.reset(seed=seed, options={"sensor_fault": None})
    policy.reset()
    fault = info["injected_fault"]
    peak = deviation = 0.0
    row = {"kind": fault["kind"], "sensor": fault["sensor"], "magnitude": fault["magnitude"], "detected": False}
    row.update(check="", delay_ms=np.nan, bound_N=np.nan)
    for _ in range(env.spec.max_episode_steps):
        a = policy(obs)
        obs, _, term, trunc, info = env.step(a)
        _, _, term_t, trunc_t, info_t = twin.step(a)
        if env.unwrapped.hand.time >= fault["time"] - 1e-9 or "fault" in info:
            f, f_t = np.linalg.norm(info["tip_force"], axis=1), np.linalg.norm(info_t["tip_force"], axis=1)
            peak = max(peak, float(f.max()))
            if "fault" not in info:  # the same instant in both (a detection tick has no twin instant)
                deviation = max(deviation, float(np.max(np.abs(f - f_t))))
        if "fault" in info:
            d = info["fault"]
            row.update(detected=not d["false_alarm"], check=d["check"], false_alarm=d["false_alarm"])
            row["delay_ms"] = 1e3 * d["delay"] if d["delay"] is not None else np.nan
            row["bound_N"] = float(F.force_deviation_bound(twin.unwrapped.hand, d["delay"] or 0.0).max())
            break
        if term or trunc:
            break
    row.update(peak_N=peak, deviation_N=deviation)
    return row


def table(rows: list[dict]) -> str:
    lines = [
        "| task | kind | episodes | detected | by check | delay ms (median / max) | peak force N (max) "
        "| deviation from twin N, detected (max) | bound at the delay N (max) "
        "| undetected: n, largest \\|magnitude\\|, deviation from twin N (max) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for task in TASKS:
        for kind in F.KINDS:
            rs = [r for r in rows if r["task"] == task and r["kind"] == kind]
            if not rs:
                continue
            det = [r for r in rs if r["detected"]]
            und = [r for r in rs if not r["detected"]]
            checks = ", ".join(
                f"{c} {sum(r['check'] == c for r in det)}" for c in F.CHECKS if any(r["check"] == c for r in det)
            )
            delays = [r["delay_ms"] for r in det]
            mags = [abs(r["magnitude"]) for r in und if r["magnitude"] is not None]
            unit = " rad" if kind == "encoder" else " N·m"
            und_text = f"{len(und)}" + (f", {max(mags):.3g}{unit}" if mags else "")
            und_text += f", {max(r['deviation_N'] for r in und):.3f}" if und else ""
            lines.append(
                f"| {task} | {kind} | {len(rs)} | {len(det)} | {checks or '-'} | "
                + (f"{np.median(delays):.1f} / {max(delays):.1f}" if delays else "-")
                + f" | {max(r['peak_N'] for r in rs):.2f} | {max(r['deviation_N'] for r in det) if det else 0:.3f}"
                + f" | {max(r['bound_N'] for r in det) if det else 0:.3g} | {und_text} |"
            )
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=24)
    ap.add_argument("--out", default="benchmarks/results/faults")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, t0 = [], time.time()
    for task in TASKS:
        for kind in F.KINDS:
            kw = dict(randomize=True, disable_env_checker=True)
            env = gym.make(f"DLRHit/{task}-v0", sensor_faults=kind, **kw)
            twin = gym.make(f"DLRHit/{task}-v0", sensor_faults=kind, **kw)
            policy = scripted_policy(env)
            for seed in TEST_SEEDS[: args.episodes]:
                rows.append({"task": task, "seed": int(seed), **episode(env, twin, policy, int(seed))})
            print(f"{task} {kind}: {time.time() - t0:.0f} s", flush=True)
    keys = ["task", "seed", "kind", "sensor", "magnitude", "detected", "check", "delay_ms", "peak_N", "deviation_N"]
    with open(out / "faults.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=[*keys, "bound_N"], extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    false_alarms = sum(bool(r.get("false_alarm")) for r in rows)
    text = (
        f"# Sensor faults: detection and fingertip force\n\n{len(rows)} scripted episodes, randomised, "
        f"{time.time() - t0:.0f} s. False alarms (flagged before the fault): {false_alarms}.\n\n{table(rows)}\n"
    )
    (out / "table.md").write_text(text)
    (out / "command.txt").write_text(" ".join(["python", *map(shlex.quote, sys.argv)]) + "\n")
    print(text)


if __name__ == "__main__":
    main()
