"""The steps a training run makes: SB3 runs whole rollouts, and the progress bar counts to their end."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from stable_baselines3.common.base_class import BaseAlgorithm

import train.callbacks
from agents.algorithms import make_model
from agents.policy import make_training_envs
from train.callbacks import RolloutProgressBar
from train.train import TrainConfig, timesteps_run
from train.train import train as train_run

ENV = {"scenario": "paper", "duration": 1.0}


def model_of(algorithm: str, n_envs: int, **hyperparameters: Any) -> BaseAlgorithm:
    venv = make_training_envs(ENV, None, n_envs, seed=0)
    return make_model(algorithm, venv, {"policy_kwargs": {"net_arch": [8]}, **hyperparameters}, seed=0)


@pytest.mark.parametrize(
    ("algorithm", "n_envs", "hyperparameters", "expected", "resumed"),
    [
        ("ppo", 2, {"n_steps": 64, "batch_size": 64}, 1024, 1068),  # rollouts of 2 x 64 steps
        ("ppo", 4, {"n_steps": 250, "batch_size": 250}, 1000, 1300),  # of 4 x 250
        ("sac", 1, {}, 1000, 1000),  # train_freq 1 of one env: rollouts of one step
        ("td3", 1, {"train_freq": 3}, 1002, 1002),
        ("sac", 4, {"train_freq": 2}, 1000, 1004),
        ("sac", 3, {"train_freq": 2}, 1002, 1002),
        ("sac", 1, {"train_freq": (1, "episode")}, 1000, 1000),  # rollouts end with episodes
    ],
)
def test_timesteps_run_rounds_up_to_whole_rollouts(
    algorithm: str, n_envs: int, hyperparameters: dict[str, Any], expected: int, resumed: int
) -> None:
    model = model_of(algorithm, n_envs, **hyperparameters)
    assert timesteps_run(model, 1000) == expected
    model.num_timesteps = 300  # a resumed run: its rollouts start from the checkpoint's count
    assert timesteps_run(model, 1000) == resumed


@pytest.mark.parametrize(
    ("algorithm", "n_envs", "hyperparameters", "timesteps", "expected"),
    [
        ("ppo", 2, {"n_steps": 16, "batch_size": 32, "n_epochs": 1}, 50, 64),
        ("sac", 1, {"train_freq": 3, "learning_starts": 100}, 10, 12),
        ("sac", 2, {"learning_starts": 100}, 9, 10),
    ],
)
def test_the_progress_bar_ends_at_the_steps_run(
    algorithm: str, n_envs: int, hyperparameters: dict[str, Any], timesteps: int, expected: int
) -> None:
    model = model_of(algorithm, n_envs, **hyperparameters)
    bar = RolloutProgressBar(timesteps_run(model, timesteps))
    model.learn(total_timesteps=timesteps, callback=bar)
    assert model.num_timesteps == expected
    assert bar.pbar.total == bar.pbar.n == expected


@pytest.mark.slow
def test_mecanum_train_shows_the_bar_of_the_steps_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    bars: list[RolloutProgressBar] = []

    class Recorded(RolloutProgressBar):
        def __init__(self, total: int) -> None:
            super().__init__(total)
            bars.append(self)

    monkeypatch.setattr(train.callbacks, "RolloutProgressBar", Recorded)
    config = TrainConfig.from_dict(
        {
            "name": "bar",
            "algorithm": "ppo",
            "timesteps": 50,
            "n_envs": 2,
            "env": ENV,
            "hyperparameters": {
                "n_steps": 16,
                "batch_size": 32,
                "n_epochs": 1,
                "policy_kwargs": {"net_arch": [8]},
            },
            "evaluation": {"every": 1000, "episodes": 1, "env": ENV},
        }
    )
    model = train_run(config, tmp_path / "run", progress_bar=True)
    assert model.num_timesteps == 64
    assert [(bar.pbar.total, bar.pbar.n) for bar in bars] == [(64, 64)]
