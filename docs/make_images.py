"""Every image and GIF that README.md and the docs show, made from the code: each task's scripted controller at
seed 0 with ``show_command=True`` (a thumbnail, a frame at its best moment and a GIF of the episode), the strip
of all tasks, and the paper's Fig. 3 and Fig. 4 from ``dlrhit-gym reproduce``.

    MUJOCO_GL=egl python docs/make_images.py            # → docs/images/ (about a minute)

Deterministic: the same versions give the same pictures.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
from pathlib import Path

import gymnasium as gym
import numpy as np
from PIL import Image

import dlrhit_gym  # noqa: F401
from dlrhit_gym.envs.scripted import scripted_policy
from dlrhit_gym.paper.experiments import reproduce
from dlrhit_gym.rl.tasks import TASKS, env_id
from dlrhit_gym.rl.video import write_video

OUT = Path(__file__).resolve().parent / "images"
SEED = 0
# the moment of each task's episode that shows most (environment steps after reset)
STILL_STEP = {"FingerReach": 30, "FingerPress": 45, "FingerSlide": 60, "HandReach": 30, "HandGrasp": 70, "HandTurn": 50}
SIZE = (480, 360)  # width, height of the frames
THUMB = (240, 180)
GIF_EVERY = 2  # of the 25 Hz steps: GIFs at 12.5 frames/s


def episode_frames(task: str) -> list[np.ndarray]:
    """The frames of one scripted episode of ``task`` (seed 0), the command and the forces drawn."""
    w, h = SIZE
    env = gym.make(env_id(task), render_mode="rgb_array", width=w, height=h, show_command=True)
    policy = scripted_policy(env)
    obs, _ = env.reset(seed=SEED)
    policy.reset()
    frames, done = [env.render()], False
    while not done:
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        frames.append(env.render())
        done = terminated or truncated
    env.close()
    return frames


def task_images(task: str, out: Path) -> Image.Image:
    """``<task>.png`` (a still), ``<task>-thumb.png`` and ``<task>.gif`` in ``out``; returns the still."""
    frames = episode_frames(task)
    still = Image.fromarray(frames[min(STILL_STEP[task], len(frames) - 1)])
    still.save(out / f"{task}.png", optimize=True)
    still.resize(THUMB, Image.LANCZOS).save(out / f"{task}-thumb.png", optimize=True)
    small = [np.asarray(Image.fromarray(f).resize(THUMB, Image.LANCZOS)) for f in frames[::GIF_EVERY]]
    write_video(out / f"{task}.gif", small, fps=25 / GIF_EVERY)
    return still


def strip(stills: list[Image.Image], out: Path) -> None:
    """``tasks.png``: the tasks' stills side by side, at thumbnail height."""
    w, h = THUMB
    canvas = Image.new("RGB", (w * len(stills), h))
    for i, still in enumerate(stills):
        canvas.paste(still.resize(THUMB, Image.LANCZOS), (i * w, 0))
    canvas.save(out / "tasks.png", optimize=True)


def paper_figures(out: Path) -> None:
    """``fig3_wall_contact.png`` and ``fig4_push_release.png``: ``dlrhit-gym reproduce`` at seed 0."""
    with tempfile.TemporaryDirectory() as tmp:
        reproduce(Path(tmp), seed=SEED)
        for name in ("fig3_wall_contact.png", "fig4_push_release.png", "felt_stiffness.png"):
            shutil.copy(Path(tmp) / name, out / name)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT, help=f"folder of the images (default: {OUT})")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    stills = []
    for task in TASKS:
        stills.append(task_images(task, args.out))
        print(f"{task}: {task}.png, {task}-thumb.png, {task}.gif")
    strip(stills, args.out)
    paper_figures(args.out)
    print(f"images in {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
