from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import assert_bitwise_equal
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

import baselines
import mecanum_gym
from agents import (
    LearnedPolicy,
    PolicySpec,
    ResidualSpec,
    ResidualWrapper,
    compose_action,
    extend_observation,
    load_policy,
    make_env,
    make_model,
    save_policy,
    zero_last_layer,
)
from agents.actor import actor_layers, run_layers
from agents.residual import extended_observation_space
from mecanum_gym.envs.env import MecanumTrackEnv


class ConstantPolicy:
    """A stand-in base controller: the same action for every row, and a count of resets."""

    def __init__(self, action: float = 0.0) -> None:
        self.action = action
        self.resets = 0

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True):
        return np.full((len(obs), 4), self.action), state

    def reset(self) -> None:
        self.resets += 1


def rollout(env: gym.Env, act, seed: int, steps: int) -> list[tuple[Any, ...]]:
    obs, info = env.reset(seed=seed)
    out: list[tuple[Any, ...]] = [(obs, 0.0, False, False, info)]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(act(obs))
        out.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            break
    return out


def assert_same_rollouts(a: list[tuple[Any, ...]], b: list[tuple[Any, ...]]) -> None:
    assert len(a) == len(b)
    for (obs_a, r_a, te_a, tr_a, info_a), (obs_b, r_b, te_b, tr_b, info_b) in zip(a, b, strict=True):
        np.testing.assert_array_equal(obs_a, obs_b)
        assert r_a == r_b and te_a == te_b and tr_a == tr_b
        assert info_a.keys() == info_b.keys()
        for key in info_a:
            np.testing.assert_array_equal(info_a[key], info_b[key], err_msg=key)


def test_compose_action_clips_the_scaled_sum() -> None:
    base = np.array([[0.9, -0.5, 0.1, -0.95]])
    residual = np.array([[1.0, -1.0, -0.5, -1.0]])
    expected = np.array([[1.0, -0.7, 0.0, -1.0]])  # 0.9 + 0.2 clipped; -0.5 - 0.2; 0.1 - 0.1; clipped
    np.testing.assert_allclose(compose_action(base, residual, 0.2), expected, atol=1e-15)


def test_compose_action_passes_a_base_action_on_unchanged_with_a_zero_residual() -> None:
    base = np.random.default_rng(0).uniform(-1, 1, (5, 4))
    np.testing.assert_array_equal(compose_action(base, np.zeros((5, 4), np.float32), 0.3), base)


def test_extend_observation_appends_the_clipped_base_action() -> None:
    obs = np.arange(15, dtype=np.float32)
    out = extend_observation(obs, np.array([0.5, 2.0, -3.0, 0.0]))
    assert out.dtype == np.float32 and out.shape == (19,)
    np.testing.assert_array_equal(out[:15], obs)
    np.testing.assert_array_equal(out[15:], [0.5, 1.0, -1.0, 0.0])
    space = extended_observation_space(MecanumTrackEnv().observation_space)
    assert space.shape == (19,)
    np.testing.assert_array_equal(space.low[15:], -1.0)
    np.testing.assert_array_equal(space.high[15:], 1.0)


@pytest.mark.parametrize("base", ["nnasmc", "pid", "smc"])
@pytest.mark.slow
def test_zero_residual_reproduces_the_base_controller_bit_for_bit(base: str) -> None:
    bare = gym.make(mecanum_gym.ENV_ID, scenario="randomized", duration=3.0)
    policy = baselines.make(base, bare.unwrapped)
    first = [True]

    def scripted(obs: Any) -> Any:
        action, _ = policy.predict(obs[None], episode_start=np.array(first), deterministic=True)
        first[0] = False
        return action[0]

    policy.reset()
    first[0] = True
    obs, info = bare.reset(seed=7)
    expected = [(obs, 0.0, False, False, info)]
    while True:
        obs, reward, terminated, truncated, info = bare.step(scripted(obs))
        expected.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            break
    wrapped = ResidualWrapper(
        gym.make(mecanum_gym.ENV_ID, scenario="randomized", duration=3.0), ResidualSpec(base=base)
    )
    got = rollout(wrapped, lambda obs: np.zeros(4, np.float32), seed=7, steps=10_000)
    assert_same_rollouts(got, expected)


def test_wrapper_resets_the_base_controller_with_the_episode() -> None:
    env = ResidualWrapper(gym.make(mecanum_gym.ENV_ID, scenario="randomized", duration=1.0), ResidualSpec())
    residual = np.random.default_rng(1).uniform(-1, 1, (200, 4)).astype(np.float32)
    counter = iter(range(10**6))

    def act(obs: Any) -> Any:
        return residual[next(counter) % 200]

    first = rollout(env, act, seed=3, steps=150)
    counter = iter(range(10**6))
    second = rollout(env, act, seed=3, steps=150)
    assert_same_rollouts(first, second)


def test_wrapper_applies_the_scaled_residual_and_reports_clipping() -> None:
    base = ConstantPolicy(0.5)
    env = ResidualWrapper(
        MecanumTrackEnv(scenario="paper"), ResidualSpec(scale=0.25, observe_base=True), base_policy=base
    )
    obs, _ = env.reset(seed=0)
    assert base.resets == 1
    assert env.observation_space.shape == (19,) and env.observation_space.contains(obs)
    np.testing.assert_array_equal(obs[15:], 0.5)
    _, _, _, _, info = env.step(np.array([1.0, -1.0, 0.0, 0.4], np.float32))
    np.testing.assert_allclose(info["torque"], 30.0 * np.array([0.75, 0.25, 0.5, 0.6]), rtol=1e-6)
    assert not info["saturated"]
    _, _, _, _, info = env.step(np.array([1.0, 1.0, 1.0, 1.0], np.float32) * 3.0)
    assert info["saturated"]
    np.testing.assert_allclose(info["torque"], 30.0)


@pytest.mark.parametrize("scale", [0.0, -0.1, float("nan"), float("inf"), "0.2", True])
def test_wrapper_rejects_a_bad_scale(scale: Any) -> None:
    with pytest.raises(ValueError, match="scale"):
        ResidualWrapper(MecanumTrackEnv(), ResidualSpec(scale=scale), base_policy=ConstantPolicy())


def test_wrapper_rejects_a_residual_of_the_wrong_shape() -> None:
    env = ResidualWrapper(MecanumTrackEnv(), base_policy=ConstantPolicy())
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3, np.float32))


def test_wrapper_rejects_options_with_a_policy_object() -> None:
    with pytest.raises(ValueError, match="options"):
        ResidualWrapper(
            MecanumTrackEnv(), ResidualSpec(base_options={"kp": 1.0}), base_policy=ConstantPolicy()
        )


@pytest.mark.parametrize("algorithm", ["sac", "td3", "ppo"])
@pytest.mark.slow
def test_zeroed_actor_outputs_exactly_zero(algorithm: str) -> None:
    venv = make_vec_env(
        lambda: ResidualWrapper(MecanumTrackEnv(), base_policy=ConstantPolicy()), n_envs=1, seed=0
    )
    model = make_model(algorithm, venv, {"policy_kwargs": {"net_arch": [16, 16]}}, seed=0, zero_init=True)
    obs = np.random.default_rng(0).normal(size=(32, 15)).astype(np.float32)
    action, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(action, 0.0)
    if algorithm == "td3":
        with torch.no_grad():
            target = model.actor_target(torch.as_tensor(obs))
        np.testing.assert_array_equal(target.numpy(), 0.0)
    fresh = make_model(algorithm, venv, {"policy_kwargs": {"net_arch": [16, 16]}}, seed=0)
    assert np.abs(fresh.predict(obs, deterministic=True)[0]).max() > 0.0


@pytest.mark.parametrize("algorithm", ["sac", "td3", "ppo"])
def test_make_model_leaves_the_hyperparameters_it_is_given_unchanged(algorithm: str) -> None:
    # SB3 writes into policy_kwargs (SAC and TD3 add use_sde); a config reused for a second
    # model must not carry what the first one wrote.
    venv = make_vec_env(lambda: MecanumTrackEnv(), n_envs=1)
    hyperparameters = {"policy_kwargs": {"net_arch": [8]}}
    make_model(algorithm, venv, hyperparameters, seed=0)
    assert hyperparameters == {"policy_kwargs": {"net_arch": [8]}}
    make_model(algorithm, venv, hyperparameters, seed=0)


def test_zero_last_layer_rejects_another_algorithm() -> None:
    with pytest.raises(ValueError, match="no zero initialisation"):
        zero_last_layer(object())  # type: ignore[arg-type]


def test_make_model_rejects_an_unknown_algorithm_or_hyperparameter() -> None:
    venv = make_vec_env(lambda: MecanumTrackEnv(), n_envs=1)
    with pytest.raises(ValueError, match="unknown algorithm 'a2c'"):
        make_model("a2c", venv)
    with pytest.raises(ValueError, match="learning_rat"):
        make_model("sac", venv, {"learning_rat": 0.1})
    with pytest.raises(ValueError, match="action_noise"):
        make_model("td3", venv, {"action_noise": -1.0})


ENV = {"scenario": "randomized", "duration": 0.5}


def saved_residual(
    tmp_path: Path, algorithm: str = "sac", observe_base: bool = True
) -> tuple[Any, Path, ResidualSpec]:
    residual = ResidualSpec(base="nnasmc", scale=0.3, observe_base=observe_base)
    venv = make_vec_env(lambda: make_env(ENV, residual), n_envs=1, seed=0)
    model = make_model(algorithm, venv, {"policy_kwargs": {"net_arch": [16, 16]}}, seed=0)
    spec = PolicySpec(algorithm, dict(ENV), residual, observation_shape=(19 if observe_base else 15,))
    return model, save_policy(model, tmp_path / "agent", spec), residual


def test_loaded_policy_gives_the_actions_the_wrapper_applied(tmp_path: Path) -> None:
    model, path, residual = saved_residual(tmp_path)
    wrapped = make_env(ENV, residual)
    trained = rollout(wrapped, lambda obs: model.predict(obs, deterministic=True)[0], seed=5, steps=40)
    policy = load_policy(path)
    bare = MecanumTrackEnv(**ENV)
    first = [True]

    def act(obs: Any) -> Any:
        action, _ = policy.predict(obs, episode_start=np.array(first))
        first[0] = False
        return action

    loaded = rollout(bare, act, seed=5, steps=40)
    assert len(trained) == len(loaded) == 41
    for a, b in zip(trained, loaded, strict=True):
        np.testing.assert_array_equal(a[4]["torque"], b[4]["torque"])
        np.testing.assert_array_equal(a[4]["pose"], b[4]["pose"])
    assert np.abs(np.diff([step[4]["torque"] for step in loaded], axis=0)).max() > 0.0


def test_loaded_policy_is_batched_over_a_vector_env(tmp_path: Path) -> None:
    _, path, _ = saved_residual(tmp_path)
    envs = gym.make_vec(mecanum_gym.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", **ENV)
    policy = load_policy(path, env=envs)
    obs, _ = envs.reset(seed=[1, 2, 3])
    batched, _ = policy.predict(obs, episode_start=np.ones(3, bool))
    assert batched.shape == (3, 4)
    for i in range(3):
        single = load_policy(path)
        action, _ = single.predict(obs[i], episode_start=np.array([True]))
        # The scripted base is bit for bit row-wise; torch's batched matmul may round the
        # network's float32 output differently from a batch of one, by an ulp or so.
        np.testing.assert_allclose(action, batched[i], rtol=0.0, atol=4 * np.finfo(np.float32).eps)


@pytest.mark.parametrize("algorithm", ["ppo", "sac", "td3"])
def test_pure_policy_round_trip(algorithm: str, tmp_path: Path) -> None:
    venv = make_vec_env(lambda: MecanumTrackEnv(**ENV), n_envs=1, seed=0)
    model = make_model(algorithm, venv, {"policy_kwargs": {"net_arch": [16]}}, seed=0)
    path = save_policy(model, tmp_path / "pure", PolicySpec(algorithm, dict(ENV)))
    obs = 3.0 * np.random.default_rng(2).normal(size=(6, 15)).astype(np.float32)
    policy = load_policy(path)
    assert isinstance(policy, LearnedPolicy)
    policy.model.policy.set_training_mode(True)  # as training leaves it between evaluations
    actions = policy.predict(obs)[0]
    assert not policy.model.policy.training
    assert_bitwise_equal(actions, policy.model.predict(obs, deterministic=True)[0], "actions")
    assert_bitwise_equal(actions, model.predict(obs, deterministic=True)[0], "actions of the saved model")
    stochastic = [policy.predict(obs, deterministic=False)[0] for _ in range(2)]
    assert np.array_equal(*stochastic) == (algorithm == "td3")  # TD3's actor has no noise of its own
    assert np.abs(stochastic[0]).max() <= 1.0


@pytest.mark.parametrize(
    ("algorithm", "hyperparameters", "chained"),
    [
        ("ppo", {}, True),
        ("sac", {}, True),
        ("td3", {}, True),
        ("ppo", {"use_sde": True}, False),  # PPO's gSDE distribution
        ("sac", {"use_sde": True}, False),
    ],
)
def test_actor_layers_give_the_deterministic_action(
    algorithm: str, hyperparameters: dict[str, Any], chained: bool
) -> None:
    venv = make_vec_env(lambda: MecanumTrackEnv(**ENV), n_envs=1, seed=0)
    model = make_model(algorithm, venv, {"policy_kwargs": {"net_arch": [16, 8]}, **hyperparameters}, seed=0)
    layers = actor_layers(model.policy)
    assert (layers is not None) == chained
    if layers is None:
        return
    obs = torch.as_tensor(3.0 * np.random.default_rng(4).normal(size=(7, 15)), dtype=torch.float64)
    model.policy.set_training_mode(False)
    with torch.no_grad():
        expected = model.policy._predict(obs, deterministic=True)
        got = run_layers(layers, obs)
    assert_bitwise_equal(got.numpy(), expected.numpy(), "actions")
    assert float(got.abs().max()) > 0.0


def test_deterministic_ppo_policy_with_separate_actor_and_critic_extractors() -> None:
    venv = make_vec_env(lambda: MecanumTrackEnv(**ENV), n_envs=1, seed=0)
    kwargs = {"net_arch": [16], "share_features_extractor": False}
    model = make_model("ppo", venv, {"policy_kwargs": kwargs}, seed=0)
    policy = LearnedPolicy(model, PolicySpec("ppo", dict(ENV)), venv)
    obs = 3.0 * np.random.default_rng(3).normal(size=(5, 15)).astype(np.float32)
    assert_bitwise_equal(policy.predict(obs)[0], model.predict(obs, deterministic=True)[0], "actions")


def test_load_policy_names_a_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"nothing\.zip"):
        load_policy(tmp_path / "nothing.zip")
    _, path, _ = saved_residual(tmp_path)
    path.with_suffix(".json").unlink()
    with pytest.raises(FileNotFoundError, match=r"agent\.json"):
        load_policy(path)


def test_load_policy_rejects_a_layout_that_does_not_match(tmp_path: Path) -> None:
    _, path, _ = saved_residual(tmp_path, observe_base=True)
    description = json.loads(path.with_suffix(".json").read_text())
    description["residual"]["observe_base"] = False
    description["observation_shape"] = [15]
    path.with_suffix(".json").write_text(json.dumps(description))
    with pytest.raises(ValueError, match=r"observation shape \(19,\)"):
        load_policy(path)
    description["observation_shape"] = [19]
    path.with_suffix(".json").write_text(json.dumps(description))
    with pytest.raises(ValueError, match="residual settings need"):
        load_policy(path)
    description["residual"]["observe_base"] = True
    description["colour"] = "red"
    path.with_suffix(".json").write_text(json.dumps(description))
    with pytest.raises(ValueError, match="colour"):
        load_policy(path)


def test_load_policy_rejects_an_env_of_another_layout(tmp_path: Path) -> None:
    _, path, _ = saved_residual(tmp_path)
    other = gym.make("Pendulum-v1")
    with pytest.raises(ValueError, match=r"needs the MecanumTrack-v0 layout \(15,\)"):
        load_policy(path, env=other)
    policy = load_policy(path)
    with pytest.raises(ValueError, match="expected observations of shape"):
        policy.predict(np.zeros((2, 19), np.float32))


def test_normalised_policy_saved_again_after_loading_gives_the_same_actions(tmp_path: Path) -> None:
    residual = ResidualSpec(base="nnasmc", scale=0.2)
    venv = VecNormalize(make_vec_env(lambda: make_env(ENV, residual), n_envs=1, seed=0), norm_reward=False)
    venv.reset()
    for _ in range(20):
        venv.step(np.random.default_rng(0).uniform(-1, 1, (1, 4)))
    model = make_model("ppo", venv, {"policy_kwargs": {"net_arch": [16]}}, seed=0)
    first = save_policy(model, tmp_path / "a", PolicySpec("ppo", dict(ENV), residual), venv)
    loaded = load_policy(first)
    second = save_policy(loaded.model, tmp_path / "b", loaded.spec, loaded.vec_normalize)
    assert json.loads(second.with_suffix(".json").read_text())["vecnormalize"] == "b_vecnormalize.pkl"
    obs = np.random.default_rng(3).normal(size=(4, 15)).astype(np.float32)
    start = np.ones(4, bool)
    again = load_policy(second)
    np.testing.assert_array_equal(
        loaded.predict(obs, episode_start=start)[0], again.predict(obs, episode_start=start)[0]
    )
    np.testing.assert_array_equal(again.vec_normalize.obs_rms.mean, venv.obs_rms.mean)
    (tmp_path / "b_vecnormalize.pkl").unlink()
    with pytest.raises(FileNotFoundError, match="VecNormalize"):
        load_policy(second)
