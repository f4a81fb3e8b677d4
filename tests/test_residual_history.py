"""The history observation and the training reward of a residual agent, against independent records."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env

from agents import PolicySpec, ResidualSpec, ResidualWrapper, load_policy, make_env, make_model, save_policy
from agents.history import MEASURED_ENTRIES, ObservationHistory
from agents.policy import observation_shape
from agents.training_reward import TrackingReward
from mecanum_gym.envs.env import MecanumTrackEnv

S2R = {"scenario": "randomized_s2r", "duration": 0.15}


def run_episodes(env: ResidualWrapper, episodes: int, seed: int) -> list[list[tuple[Any, ...]]]:
    """Random residuals over whole episodes: per step the agent's observation, reward and info."""
    rng = np.random.default_rng(seed)
    out = []
    for episode in range(episodes):
        obs, info = env.reset(seed=seed + episode)
        steps = [(obs, None, info)]
        done = False
        while not done:
            obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
            steps.append((obs, reward, info))
            done = terminated or truncated
        out.append(steps)
    return out


def test_history_holds_the_past_applied_actions_and_measurements_and_starts_at_zero() -> None:
    k = 3
    env = ResidualWrapper(MecanumTrackEnv(**S2R), ResidualSpec(base="smc", scale=0.5, history=k))
    assert env.observation_space.shape == (15 + 11 * k,)
    limit = env.unwrapped.torque_limit
    for steps in run_episodes(env, episodes=2, seed=4):
        observations = [step[0][:15] for step in steps]
        # The applied action of each step, from the env's own record of the commanded torque.
        applied = [None] + [step[2]["torque_command"] / limit for step in steps[1:]]
        for t, (obs, _, _) in enumerate(steps):
            actions = obs[15 : 15 + 4 * k].reshape(k, 4)
            measured = obs[15 + 4 * k :].reshape(k, len(MEASURED_ENTRIES))
            for lag in range(1, k + 1):
                if t - lag < 0:  # before the episode: zero memory
                    assert not actions[lag - 1].any() and not measured[lag - 1].any()
                    continue
                np.testing.assert_allclose(actions[lag - 1], applied[t - lag + 1], rtol=0, atol=1e-6)
                np.testing.assert_array_equal(
                    measured[lag - 1], observations[t - lag][list(MEASURED_ENTRIES)]
                )
        assert len(steps) > k + 1 and np.abs(np.diff(applied[1:], axis=0)).max() > 0.1


def test_history_bounds_are_those_of_the_entries() -> None:
    env = MecanumTrackEnv(error_bound=2.0)
    low, high = ObservationHistory(2).space(env.observation_space)
    assert low.shape == high.shape == (22,)
    np.testing.assert_array_equal(high[:8], 1.0)
    np.testing.assert_array_equal(low[:8], -1.0)
    np.testing.assert_array_equal(high[8:11], [2.0, 2.0, np.float32(math.pi)])
    assert high[8:].tolist() == high[8:15].tolist() * 2


@pytest.mark.parametrize("bad", [-1, 1.5, True, "3", None])
def test_history_rejects_a_bad_length(bad: Any) -> None:
    with pytest.raises(ValueError, match=r"residual\.history must be a whole number"):
        ResidualSpec(history=bad)


def reward_by_hand(reward: TrackingReward, pose: Any, reference: Any, applied: Any, previous: Any) -> float:
    dx, dy = reference[0] - pose[0], reference[1] - pose[1]
    dphi = math.remainder(reference[2] - pose[2], 2 * math.pi)
    shaped = (dx * dx + dy * dy) / reward.position_scale**2 + dphi**2 / reward.heading_scale**2
    zero = (reward.zero_error / reward.position_scale) ** 2
    if reward.form == "log":
        tracking = max(0.0, 1 - math.log(1 + shaped) / math.log(1 + zero))
    else:
        tracking = max(0.0, 1 - shaped / zero)
    effort = sum(a * a for a in applied) / 4 / reward.effort_reference
    rate = 0.0 if previous is None else sum(abs(a - b) for a, b in zip(applied, previous, strict=True)) / 4
    return tracking - reward.effort_weight * effort - reward.rate_weight * rate / reward.rate_reference


@pytest.mark.parametrize("form", ["log", "quadratic"])
def test_training_reward_values(form: str) -> None:
    reward = TrackingReward(
        form=form, effort_weight=0.1, effort_reference=0.25, rate_weight=0.2, rate_reference=0.05
    )
    zero, none = np.zeros((1, 3)), np.full((1, 4), np.nan)
    still = np.zeros((1, 4))
    assert reward(zero, zero, still, none)[0] == 1.0
    at_scale = reward(zero, np.array([[0.0, 0.002, 0.0]]), still, none)[0]
    expected = 1 - math.log(2) / math.log(1 + 50**2) if form == "log" else 1 - 1 / 50**2
    assert at_scale == pytest.approx(expected, rel=1e-12)
    assert reward(zero, np.array([[0.3, 0.0, 0.0]]), still, none)[0] == 0.0  # beyond zero_error
    # At the reference effort, the effort term costs its weight; the rate term needs a previous step.
    half = np.full((1, 4), 0.5)
    assert reward(zero, zero, half, none)[0] == pytest.approx(1 - 0.1)
    assert reward(zero, zero, half, half - 0.05)[0] == pytest.approx(1 - 0.1 - 0.2)
    rng = np.random.default_rng(0)
    pose, reference = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    reference[:, :2] = pose[:, :2] + rng.normal(scale=0.01, size=(50, 2))
    reference[:, 2] = pose[:, 2] + rng.normal(scale=0.02, size=50) + 2 * math.pi * rng.integers(-2, 3, 50)
    applied, previous = rng.uniform(-1, 1, (50, 4)), rng.uniform(-1, 1, (50, 4))
    previous[::3] = np.nan
    got = reward(pose, reference, applied, previous)
    for i in range(50):
        prev = None if np.isnan(previous[i]).any() else previous[i]
        assert got[i] == pytest.approx(
            reward_by_hand(reward, pose[i], reference[i], applied[i], prev), abs=1e-12
        )
    assert len(set(np.round(got, 3))) > 40


def test_wrapper_trains_on_the_training_reward_of_its_info() -> None:
    reward = TrackingReward(effort_weight=0.2, effort_reference=0.1, rate_weight=0.1, rate_reference=0.05)
    env = ResidualWrapper(MecanumTrackEnv(**S2R), ResidualSpec(base="smc", scale=0.5), reward=reward)
    limit = env.unwrapped.torque_limit
    checked = 0
    for steps in run_episodes(env, episodes=2, seed=9):
        previous = None
        for _, got, info in steps[1:]:
            applied = info["torque_command"] / limit
            expected = reward_by_hand(reward, info["pose"], info["reference"], applied, previous)
            assert got == pytest.approx(expected, abs=1e-6)
            previous = applied
            checked += 1
    assert checked > 20


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"position_scale": 0.0}, "position_scale must be > 0"),
        ({"effort_reference": -1.0}, "effort_reference must be > 0"),
        ({"rate_weight": -0.1}, "rate_weight must be >= 0"),
        ({"heading_scale": float("nan")}, "heading_scale"),
        ({"effort_weight": "high"}, "effort_weight must be a real number"),
        ({"zero_error": 0.001}, "zero_error .* must be > position_scale"),
        ({"scale": 1.0}, "scale"),
        ({"form": "cubic"}, "form must be one of"),
    ],
)
def test_training_reward_rejects_bad_fields(values: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        TrackingReward.from_dict(values)


def test_the_quadratic_form_ranks_episodes_by_their_mean_squared_error() -> None:
    # Two error sequences: the same mean log error, different mean squared errors. The log form
    # cannot tell them apart; the quadratic form prefers the one with the smaller RMSE.
    steady = np.full(2, 0.004)  # 4 mm throughout: RMSE 4 mm
    mixed = np.array([0.002, 0.008])  # 2 mm then 8 mm: RMSE 5.8 mm
    zero, still, none = np.zeros((2, 3)), np.zeros((2, 4)), np.full((2, 4), np.nan)

    def mean_reward(form: str, errors: np.ndarray) -> float:
        reward = TrackingReward(form=form, position_scale=1e-9, zero_error=0.1)
        reference = np.column_stack([errors, np.zeros(2), np.zeros(2)])
        return float(reward(zero, reference, still, none).mean())

    assert mean_reward("log", steady) == pytest.approx(mean_reward("log", mixed), abs=1e-9)
    assert mean_reward("quadratic", steady) > mean_reward("quadratic", mixed)


def test_a_training_reward_needs_a_residual() -> None:
    with pytest.raises(ValueError, match="needs a residual"):
        make_env(S2R, None, TrackingReward())


def test_saved_policy_records_the_history_and_load_policy_rebuilds_it(tmp_path: Path) -> None:
    residual = ResidualSpec(base="smc", scale=0.3, observe_base=True, history=2)
    assert observation_shape(residual) == (15 + 4 + 22,)
    venv = make_vec_env(lambda: make_env(S2R, residual), n_envs=1, seed=0)
    model = make_model("ppo", venv, {"policy_kwargs": {"net_arch": [16]}}, seed=0)
    path = save_policy(model, tmp_path / "agent", PolicySpec("ppo", dict(S2R), residual, (41,)))
    assert json.loads(path.with_suffix(".json").read_text())["residual"]["history"] == 2
    wrapped = make_env(S2R, residual)
    policy = load_policy(path)
    bare = MecanumTrackEnv(**S2R)
    for seed in (3, 4):  # two episodes: the loaded policy's history restarts with the second
        obs, _ = wrapped.reset(seed=seed)
        bare_obs, _ = bare.reset(seed=seed)
        start = True
        done = False
        while not done:
            action, _ = policy.predict(bare_obs, episode_start=np.array([start]))
            start = False
            obs, _, terminated, truncated, info = wrapped.step(model.predict(obs, deterministic=True)[0])
            bare_obs, _, _, _, bare_info = bare.step(action)
            np.testing.assert_array_equal(info["torque_command"], bare_info["torque_command"])
            done = terminated or truncated
    # A description saved before the history existed has none.
    description = json.loads(path.with_suffix(".json").read_text())
    del description["residual"]["history"]
    assert PolicySpec.from_dict(description).residual.history == 0
