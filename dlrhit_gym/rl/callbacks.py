"""The callbacks of a training run: SB3's evaluations and checkpoints, each also run once at the end of
training, and the best model kept by success rate.  Needs Stable-Baselines3 (imported by
:func:`dlrhit_gym.rl.training.train` after it checked for the rl extra)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback, EvalCallback

from .tasks import NORMALIZATION_FILE


class FinalEvalCallback(EvalCallback):
    """SB3's evaluation, also run at the end of training, that keeps ``best_model.zip`` (and its
    ``best_vecnormalize.pkl``) in ``out``: the evaluation of the highest success rate, ties broken by mean
    return — a return can rank policies differently from success.  ``evaluate_at_start``: also evaluate
    before the first step (a residual run's start: the scripted controller)."""

    def __init__(self, eval_env, out: Path, evaluate_at_start: bool = False, **kwargs):
        super().__init__(eval_env, **kwargs)
        self.out = Path(out)
        self.best_key = (-math.inf, -math.inf)
        self.evaluate_at_start = evaluate_at_start

    def _on_training_start(self) -> None:
        super()._on_training_start()
        if self.evaluate_at_start:
            self._on_step()  # n_calls is 0: a multiple of eval_freq

    def _on_step(self) -> bool:
        n = len(self.evaluations_timesteps)
        go_on = super()._on_step()
        if len(self.evaluations_timesteps) > n:
            success = np.mean(self.evaluations_successes[-1]) if self.evaluations_successes else -math.inf
            key = (float(success), float(np.mean(self.evaluations_results[-1])))
            if key > self.best_key:
                self.best_key = key
                self.model.save(self.out / "best_model.zip")
                train_env = self.model.get_vec_normalize_env()
                if train_env is not None:
                    train_env.save(str(self.out / ("best_" + NORMALIZATION_FILE)))
        return go_on

    def _on_training_end(self) -> None:
        self.num_timesteps = self.model.num_timesteps
        if self.evaluations_timesteps and self.evaluations_timesteps[-1] == self.num_timesteps:
            return
        freq, self.eval_freq = self.eval_freq, 1  # _on_step evaluates where n_calls % eval_freq == 0
        try:
            self._on_step()
        finally:
            self.eval_freq = freq


class FreezeNormalization(BaseCallback):
    """Stop updating the observation statistics (``VecNormalize``) after ``at_step`` environment steps: a
    policy whose inputs are standardised by statistics that keep moving changes without any gradient step."""

    def __init__(self, at_step: int):
        super().__init__()
        self.at_step = at_step

    def _on_step(self) -> bool:
        vec = self.model.get_vec_normalize_env()
        if vec is not None and vec.training and self.num_timesteps >= self.at_step:
            vec.training = False
        return True


class FinalCheckpointCallback(CheckpointCallback):
    """SB3's checkpoints, with one at the end of training too (unless the last was at the final step)."""

    def _on_training_end(self) -> None:
        self.num_timesteps = self.model.num_timesteps
        if Path(self._checkpoint_path(extension="zip")).exists():
            return
        freq, self.save_freq = self.save_freq, 1
        try:
            self._on_step()
        finally:
            self.save_freq = freq


def training_callbacks(
    eval_env,
    out: Path,
    eval_freq: int,
    eval_episodes: int,
    save_freq: int,
    evaluate_at_start: bool = False,
    freeze_normalization_at: int | None = None,
) -> CallbackList:
    """SB3's evaluation and checkpoint callbacks, each also run once at the end of training (unless
    its last run was at the final step): a run of any length ends with an evaluation and a checkpoint;
    ``evaluate_at_start``: one evaluation before the first step too; ``freeze_normalization_at``: the
    observation statistics stop moving after that many steps."""
    freeze = [] if freeze_normalization_at is None else [FreezeNormalization(freeze_normalization_at)]
    return CallbackList(
        [
            *freeze,
            FinalEvalCallback(
                eval_env,
                out,
                evaluate_at_start,
                n_eval_episodes=eval_episodes,
                eval_freq=eval_freq,
                log_path=str(out),
                deterministic=True,
                verbose=0,
            ),
            FinalCheckpointCallback(
                save_freq=save_freq, save_path=str(out / "checkpoints"), name_prefix="model", save_vecnormalize=True
            ),
        ]
    )
