"""The Stable-Baselines3 callbacks of ``mecanum-train`` and ``mecanum-sweep``.

This module imports Stable-Baselines3 (the ``rl`` extra), which :mod:`train.train` and
:mod:`train.sweep` import only when they train, so that their commands without it say which extra
to install.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from stable_baselines3.common import callbacks as sb3_callbacks
from stable_baselines3.common.callbacks import BaseCallback, ProgressBarCallback

from agents.policy import save_policy
from train import sweep
from train import train as training
from train.train import TrainConfig

__all__ = ["RolloutProgressBar", "TrackingEvalCallback", "TuneCheckpointCallback"]


class RolloutProgressBar(ProgressBarCallback):
    """SB3's progress bar (tqdm with rich), counting to the steps the run will make.

    SB3's own bar counts to the ``total_timesteps`` asked, but the run goes on to the end of its
    last rollout (:func:`train.train.timesteps_run`), past that total.

    :param total: the env steps of this run (from the model's count at the start).
    """

    def __init__(self, total: int) -> None:
        super().__init__()
        self.total = total

    def _on_training_start(self) -> None:
        # The bar SB3's callback makes (tqdm.rich's), with this total.
        self.pbar = sb3_callbacks.tqdm(total=self.total)


class TrackingEvalCallback(BaseCallback):
    """Evaluate on held-out seeds at the start, every ``config.evaluation.every`` steps and at the end.

    Keeps the best model.

    The best model is the one with the lowest mean ``position_rmse`` (the project's main tracking
    metric); each evaluation is logged to TensorBoard (``eval/*``) and appended to
    ``evaluations.csv``.
    """

    def __init__(self, config: TrainConfig, out: Path) -> None:
        super().__init__()
        self.config = config
        self.out = out
        self.spec = config.policy_spec()
        self.seeds = [config.evaluation.seed + i for i in range(config.evaluation.episodes)]
        self.best = math.inf
        self.csv_path = out / "evaluations.csv"
        self.next_evaluation = 0
        self.evaluated_at = -1

    def _on_training_start(self) -> None:
        every = self.config.evaluation.every
        self.next_evaluation = (self.num_timesteps // every + 1) * every
        if self.num_timesteps == 0:
            self.evaluate()  # the untrained agent: for a zero-initialised residual, its base controller
        elif self.csv_path.is_file():
            with self.csv_path.open() as file:
                errors = [float(row["position_rmse"]) for row in csv.DictReader(file)]
            self.best = min(errors, default=math.inf)

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next_evaluation:
            self.evaluate()
        return True

    def _on_training_end(self) -> None:
        if self.evaluated_at != self.num_timesteps:
            self.evaluate()

    def evaluate(self) -> dict[str, float]:
        """Evaluate now, log, and save the model if it is the best so far."""
        every = self.config.evaluation.every
        self.evaluated_at = self.num_timesteps
        self.next_evaluation = (self.num_timesteps // every + 1) * every
        # Looked up in train.train at each call, where the throughput benchmark times it.
        result = training.evaluate_model(self.model, self.spec, self.config.evaluation_env, self.seeds)
        for key, value in result.items():
            self.logger.record(f"eval/{key}", value)
        new_file = not self.csv_path.is_file()
        with self.csv_path.open("a", newline="") as file:
            writer = csv.DictWriter(file, fieldnames=["timesteps", *result])
            if new_file:
                writer.writeheader()
            writer.writerow({"timesteps": self.num_timesteps, **result})
        if result["position_rmse"] < self.best:
            self.best = result["position_rmse"]
            save_policy(self.model, self.out / "best_model", self.spec, self.model.get_vec_normalize_env())
        return result


class TuneCheckpointCallback(BaseCallback):
    """Report a Tune checkpoint after each ``mecanum-train`` checkpoint; stop on a non-finite loss.

    :param config: the run's config.
    :param out: the run's directory.
    """

    def __init__(self, config: TrainConfig, out: Path) -> None:
        super().__init__()
        self.config = config
        self.out = out
        self.save_freq = max(1, config.checkpoint.every // config.n_envs)  # as CheckpointCallback counts

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0 and self.num_timesteps < self.config.timesteps:
            zip_path = self.out / "checkpoints" / f"rl_model_{self.num_timesteps}_steps.zip"
            sweep._report(
                {"timesteps": self.num_timesteps},
                self.out,
                zip_path.parent.glob(f"*_{self.num_timesteps}_steps*"),
            )
        return True

    def _on_rollout_end(self) -> None:
        losses = {k: v for k, v in self.model.logger.name_to_value.items() if "loss" in k}
        bad = {k: v for k, v in losses.items() if not math.isfinite(v)}
        if bad:
            raise FloatingPointError(f"non-finite loss at {self.num_timesteps} steps: {bad}")
