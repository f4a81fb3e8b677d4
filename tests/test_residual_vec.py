"""The residual composition batched over the native vector env against DummyVecEnv of ResidualWrapper."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import EPISODE_END_CASES, assert_bitwise_equal, compare_vec_envs, lean_and_full_steps
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize, unwrap_vec_wrapper

import baselines
import mecanum_gym
from agents import ResidualSpec, ResidualWrapper
from agents.native_vec_env import make_native_vec_env
from agents.residual_vec import ResidualVecEnv, residual_vec_env
from agents.training_reward import TrackingReward

NUM_ENVS = 5


def dummy_residual_env(
    num_envs: int, env_kwargs: dict[str, Any], spec: ResidualSpec, reward: TrackingReward | None
) -> DummyVecEnv:
    return DummyVecEnv(
        [lambda: ResidualWrapper(gym.make(mecanum_gym.ENV_ID, **env_kwargs), spec, reward=reward)] * num_envs
    )


#: What the agent observes besides the env's observation, and the training reward: the
#: observation sizes are 15 + 4 (base action) + 11 per step of history.
VIEWS = {
    "plain": ({"observe_base": False}, 15),
    "base_action": ({"observe_base": True}, 19),
    "history": ({"observe_base": False, "history": 2}, 37),
    "reference_shift": ({"observe_base": True, "history": 1, "reference_shift": 0.01}, 30),
    "base_history_reward": (
        {"observe_base": True, "history": 3, "reward": TrackingReward(effort_weight=0.1, rate_weight=0.2)},
        52,
    ),
}


@pytest.mark.parametrize("view", sorted(VIEWS))
@pytest.mark.parametrize("case", sorted(EPISODE_END_CASES))
def test_matches_dummy_vec_env_of_residual_wrappers(case: str, view: str) -> None:
    kwargs, expect = EPISODE_END_CASES[case]
    options, size = VIEWS[view]
    settings = {"base": "nnasmc", "scale": 0.5, **options}
    reward = settings.pop("reward", None)
    spec = ResidualSpec(**settings)
    ours = residual_vec_env(NUM_ENVS, kwargs, spec, reward=reward)
    theirs = dummy_residual_env(NUM_ENVS, kwargs, spec, reward)
    assert ours.observation_space == theirs.observation_space
    assert ours.observation_space.shape == (size,)
    assert ours.action_space == theirs.action_space
    # The unseeded reset in the middle also clears every robot's base controller.
    counts = compare_vec_envs(ours, theirs, bound=1.0)
    assert {kind for kind in ("terminated", "truncated") if counts[kind]} == expect, counts
    assert counts["saturated"] > 0, "the composition must have been clipped at some steps"


def test_observe_base_extends_terminal_observations_with_the_continued_base_action() -> None:
    # Independent of DummyVecEnv: the base action on a terminal observation is that of a
    # controller that ran the whole episode, which a freshly reset controller would not give.
    kwargs = {"scenario": "paper", "duration": 0.5}
    venv = residual_vec_env(2, kwargs, ResidualSpec(observe_base=True), seed=0)
    obs = venv.reset()
    reference = baselines.make("nnasmc", venv.venv.venv)
    expected, _ = reference.predict(obs[:, :15], episode_start=np.ones(2, bool))
    np.testing.assert_array_equal(obs[:, 15:], expected)
    for _ in range(60):
        obs, _, dones, infos = venv.step(np.zeros((2, 4), np.float32))
        if dones.any():
            break
        expected, _ = reference.predict(obs[:, :15])
        np.testing.assert_array_equal(obs[:, 15:], expected)
    assert dones.all()
    terminal = np.stack([info["terminal_observation"] for info in infos])
    continued, _ = reference.predict(terminal[:, :15])
    fresh, _ = baselines.make("nnasmc", venv.venv.venv).predict(terminal[:, :15])
    np.testing.assert_array_equal(terminal[:, 15:], continued)
    assert not np.array_equal(continued, fresh)
    restarted, _ = reference.predict(obs[:, :15], episode_start=np.ones(2, bool))
    np.testing.assert_array_equal(obs[:, 15:], restarted)


def test_without_physical_info_gives_the_same_transitions() -> None:
    kwargs = {"scenario": "randomized", "duration": 0.3, "error_bound": 0.3}
    full = residual_vec_env(NUM_ENVS, kwargs, ResidualSpec(observe_base=True), seed=5)
    lean = residual_vec_env(NUM_ENVS, kwargs, ResidualSpec(observe_base=True), seed=5, physical_info=False)
    assert_bitwise_equal(lean.reset(), full.reset(), "reset observations")
    for _, lean_out, full_out in lean_and_full_steps(lean, full):
        for mine, ref in zip(lean_out[3], full_out[3], strict=True):
            assert "saturated" not in mine
            if "terminal_observation" in ref:
                assert_bitwise_equal(mine["terminal_observation"], ref["terminal_observation"], "terminal")


def test_ppo_and_sac_learn_on_it_through_vec_normalize() -> None:
    torch.set_num_threads(1)
    venv = VecNormalize(
        VecMonitor(residual_vec_env(4, {"duration": 0.2}, ResidualSpec(observe_base=True), seed=0)),
        norm_reward=False,
    )
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    assert [episode["l"] for episode in model.ep_info_buffer] == [20] * 12
    assert venv.obs_rms.mean.shape == (19,)
    sac = SAC("MlpPolicy", venv, learning_starts=16, batch_size=16, seed=0, device="cpu")
    sac.learn(96)
    assert sac.replay_buffer.next_observations.shape[1:] == (4, 19)
    assert unwrap_vec_wrapper(venv, ResidualVecEnv) is venv.venv.venv


def test_attributes() -> None:
    venv = residual_vec_env(3, {"scenario": "heavy_payload"}, ResidualSpec(scale=0.3, observe_base=True))
    venv.reset()
    assert venv.get_attr("observation_space") == [venv.observation_space] * 3
    assert venv.get_attr("action_space", indices=[0]) == [venv.action_space]
    assert venv.get_attr("scale") == [0.3] * 3
    assert venv.get_attr("observe_base", indices=2) == [True]
    base_action = venv.composition.base_action
    np.testing.assert_array_equal(venv.get_attr("base_action", indices=[1])[0], base_action[1])
    assert venv.get_attr("torque_limit") == [venv.venv.venv.torque_limit] * 3
    assert venv.has_attr("scale") and venv.has_attr("nominal_robot") and not venv.has_attr("no_such")
    assert venv.env_is_wrapped(ResidualWrapper) == [False] * 3
    with pytest.raises(ValueError, match="out of range"):
        venv.get_attr("scale", indices=[3])


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="needs a NativeVecEnv"):
        ResidualVecEnv(DummyVecEnv([lambda: gym.make(mecanum_gym.ENV_ID)]))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="scale"):
        residual_vec_env(2, spec=ResidualSpec(scale=0.0))
    with pytest.raises(ValueError, match="unknown"):
        residual_vec_env(2, spec=ResidualSpec(base_options={"no_such_option": 1.0}))
    with pytest.raises(ValueError, match="policy object"):
        pid = baselines.make("pid", gym.make(mecanum_gym.ENV_ID))
        ResidualVecEnv(
            make_native_vec_env(2), ResidualSpec(base="pid", base_options={"kp": 1.0}), base_policy=pid
        )
    venv = residual_vec_env(2)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((2, 4)))
    venv.reset()
    with pytest.raises(ValueError, match=r"shape \(2, 4\)"):
        venv.step(np.zeros((3, 4)))
