from __future__ import annotations

import fnmatch
import json
import tomllib
from pathlib import Path

import gymnasium as gym
import numpy as np

import agents
import baselines
import mecanum_gym
from agents import load_policy
from train.evaluate import main as evaluate_main

PRETRAINED = Path(agents.__file__).resolve().parent / "pretrained" / "residual_ppo.zip"


def test_the_shipped_agent_is_a_residual_on_nnasmc_that_acts() -> None:
    policy = load_policy(PRETRAINED)
    assert policy.spec.algorithm == "ppo" and policy.vec_normalize is not None
    assert policy.spec.residual is not None and policy.spec.residual.base == "nnasmc"
    env = gym.make(mecanum_gym.ENV_ID, scenario="randomized")
    base = baselines.make("nnasmc", env.unwrapped)
    obs, _ = env.reset(seed=10_000)
    differences = []
    start = np.array([True])
    for _ in range(50):
        action, _ = policy.predict(obs[None], episode_start=start)
        base_action, _ = base.predict(obs[None], episode_start=start)
        differences.append(np.abs(action - np.clip(base_action, -1, 1)).max())
        assert np.all(np.abs(action) <= 1.0)
        obs, _, terminated, truncated, _ = env.step(action[0])
        start = np.array([False])
        assert not (terminated or truncated)
    assert max(differences) > 0.0


def test_mecanum_eval_scores_the_shipped_agent(tmp_path: Path) -> None:
    argv = ["--policy", "nnasmc", str(PRETRAINED), "--scenario", "paper", "--seeds", "0-1"]
    assert evaluate_main([*argv, "--duration", "2", "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    text = json.dumps(summary)
    assert str(PRETRAINED) in text and "nnasmc" in text
    with (tmp_path / "episodes.csv").open() as file:
        rows = file.read().splitlines()
    assert len(rows) == 1 + 2 * 2


def test_the_shipped_agent_is_package_data() -> None:
    """The model, its description and the VecNormalize file it names are installed with ``agents``."""
    project = tomllib.loads((PRETRAINED.parents[2] / "pyproject.toml").read_text())
    patterns = project["tool"]["setuptools"]["package-data"]["agents"]
    description = json.loads(PRETRAINED.with_suffix(".json").read_text())
    files = [PRETRAINED, PRETRAINED.with_suffix(".json"), PRETRAINED.with_name(description["vecnormalize"])]
    for path in files:
        assert path.is_file(), path
        relative = path.relative_to(PRETRAINED.parents[1]).as_posix()
        assert any(fnmatch.fnmatch(relative, pattern) for pattern in patterns), relative
