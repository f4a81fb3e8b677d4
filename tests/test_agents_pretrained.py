from __future__ import annotations

import fnmatch
import json
import tomllib
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import agents
import baselines
import mecanum_gym
import train
from agents import load_policy
from mecanum_gym.jit import host_cpu
from train.evaluate import main as evaluate_main
from train.policies import LEARNED_ROWS_NOTE

PRETRAINED = Path(agents.__file__).resolve().parent / "pretrained" / "residual_ppo.zip"
#: The agent of randomized_s2r: a residual with a reference shift on the tuned SMC of that preset.
PRETRAINED_S2R = PRETRAINED.with_name("residual_ppo_s2r.zip")
SHIPPED = [PRETRAINED, PRETRAINED_S2R]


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


def test_the_shipped_s2r_agent_shifts_the_reference_of_the_tuned_smc() -> None:
    """Its description names the tuned SMC of randomized_s2r as its base, and on that preset it
    moves the base controller's reference (the shift entries of its actions are not all zero)."""
    policy = load_policy(PRETRAINED_S2R)
    residual = policy.spec.residual
    assert policy.spec.algorithm == "ppo" and policy.vec_normalize is not None
    assert residual is not None and residual.base == "smc" and residual.reference_shift > 0
    tuned_file = Path(train.__file__).parent / "configs" / "tuned" / "smc_randomized_s2r.yaml"
    tuned = yaml.safe_load(tuned_file.read_text())
    assert residual.base_options == tuned
    assert policy.spec.action_shape == (7,)
    env = gym.make(mecanum_gym.ENV_ID, scenario="randomized_s2r")
    obs, _ = env.reset(seed=10_000)
    start = np.array([True])
    shifts = []
    for _ in range(50):
        action, _ = policy.predict(obs[None], episode_start=start)
        assert policy.composition is not None and policy.composition.shift is not None
        shifts.append(np.abs(policy.composition.shift).max())
        obs, _, terminated, truncated, _ = env.step(action[0])
        start = np.array([False])
        assert not (terminated or truncated)
    assert 0.0 < max(shifts) <= residual.reference_shift


@pytest.mark.parametrize("shipped", SHIPPED, ids=lambda path: path.stem)
def test_mecanum_eval_scores_the_shipped_agent(
    tmp_path: Path, shipped: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["--policy", "nnasmc", str(shipped), "--scenario", "paper", "--seeds", "0-1"]
    assert evaluate_main([*argv, "--duration", "2", "--out", str(tmp_path)]) == 0
    assert capsys.readouterr().out.rstrip().endswith(LEARNED_ROWS_NOTE)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["settings"]["machine"] == host_cpu()
    text = json.dumps(summary)
    assert str(shipped) in text and "nnasmc" in text
    with (tmp_path / "episodes.csv").open() as file:
        rows = file.read().splitlines()
    assert len(rows) == 1 + 2 * 2


@pytest.mark.parametrize("shipped", SHIPPED, ids=lambda path: path.stem)
def test_the_shipped_agent_is_package_data(shipped: Path) -> None:
    """The model, its description and the VecNormalize file it names are installed with ``agents``."""
    project = tomllib.loads((shipped.parents[2] / "pyproject.toml").read_text())
    patterns = project["tool"]["setuptools"]["package-data"]["agents"]
    description = json.loads(shipped.with_suffix(".json").read_text())
    files = [shipped, shipped.with_suffix(".json"), shipped.with_name(description["vecnormalize"])]
    for path in files:
        assert path.is_file(), path
        relative = path.relative_to(shipped.parents[1]).as_posix()
        assert any(fnmatch.fnmatch(relative, pattern) for pattern in patterns), relative
