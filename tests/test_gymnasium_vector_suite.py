"""Gymnasium's own vector-env tests (``tests/vector`` and ``make_vec``'s), adapted to the native
vector env of ``MecanumTrack-v0``, with ``SyncVectorEnv`` over the single env as the reference.
"""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import mecanum_gym
from mecanum_gym.envs.vector_env import MecanumTrackVectorEnv

N = 4


def native(**kwargs: object) -> gym.vector.VectorEnv:
    return gym.make_vec(mecanum_gym.ENV_ID, num_envs=N, **kwargs)


def sync(**kwargs: object) -> gym.vector.VectorEnv:
    return gym.make_vec(mecanum_gym.ENV_ID, num_envs=N, vectorization_mode="sync", **kwargs)


def test_vector_env_equal() -> None:
    """As Gymnasium's async-against-sync test: the same spaces, observations, rewards and infos."""
    kwargs = {"scenario": "randomized", "duration": 0.3, "error_bound": 0.4}
    ours, theirs = native(**kwargs), sync(**kwargs)
    for name in ("num_envs", "observation_space", "single_observation_space", "action_space"):
        assert getattr(ours, name) == getattr(theirs, name), name
    assert ours.single_action_space == theirs.single_action_space
    assert ours.metadata["autoreset_mode"] == theirs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert data_equivalence(ours.reset(seed=0), theirs.reset(seed=0), exact=True)
    ours.action_space.seed(0)
    ends = 0
    for _ in range(100):
        actions = ours.action_space.sample()
        assert actions in theirs.action_space
        out_ours, out_theirs = ours.step(actions), theirs.step(actions)
        assert data_equivalence(out_ours, out_theirs, exact=True)
        ends += int(np.sum(out_ours[2] | out_ours[3]))
    assert ends >= N
    ours.close()
    theirs.close()


def test_reset_and_step_return_types() -> None:
    env = native()
    observations, infos = env.reset()
    assert isinstance(observations, np.ndarray) and observations.dtype == env.observation_space.dtype
    assert observations.shape == (N, *env.single_observation_space.shape) == env.observation_space.shape
    assert isinstance(infos, dict)
    for actions in (env.action_space.sample(), [env.single_action_space.sample() for _ in range(N)]):
        observations, rewards, terminations, truncations, _ = env.step(actions)
        assert observations.shape == env.observation_space.shape
        assert isinstance(rewards, np.ndarray) and isinstance(rewards[0], (float, np.floating))
        assert rewards.shape == (N,)
        for flags in (terminations, truncations):
            assert isinstance(flags, np.ndarray) and flags.dtype == np.bool_ and flags.shape == (N,)
    env.close()


def test_random_seeding_basics() -> None:
    for env in (native(), sync()):
        env.reset(seed=42)
        assert env.np_random_seed == tuple(42 + i for i in range(N))
        env.reset(seed=None)  # an unseeded reset keeps the seeds
        assert env.np_random_seed == tuple(42 + i for i in range(N))


def test_partial_reset() -> None:
    """Gymnasium's partial-reset test, with the native env's next-step autoreset."""
    envs = native(scenario="randomized")
    reset_obs, _ = envs.reset(seed=[0, 1, 2, 3])
    envs.action_space.seed(123)
    for _ in range(3):
        step_obs, *_ = envs.step(envs.action_space.sample())
    mask = np.array([True, True, False, False])
    reset_mask_obs, _ = envs.reset(seed=[0, 1, 0, 0], options={"reset_mask": mask})
    assert np.all(reset_mask_obs[:2] == reset_obs[:2])
    assert np.all(reset_mask_obs[2:] == step_obs[2:])
    envs.close()


def test_action_count_compatibility() -> None:
    for envs in (native(), sync()):
        envs.reset()
        actions = envs.action_space.sample()
        assert all(len(x) == N for x in envs.step(actions)[:4])
        with pytest.raises(ValueError):
            envs.step(actions[: N - 1])
        with pytest.raises(ValueError):
            envs.step(np.concatenate([actions, actions[:1]]))
        with pytest.raises(TypeError):
            envs.step(0)
        envs.close()


def test_next_step_autoreset() -> None:
    """Gymnasium's next-step autoreset test: the step after an end resets, with reward 0."""
    envs = native(scenario="nominal", duration=0.02)
    envs.reset(seed=0)
    zero = np.zeros((N, 4), dtype=np.float32)
    flags = []
    for _ in range(5):
        _, rewards, terminations, truncations, info = envs.step(zero)
        assert not terminations.any()
        flags.append((truncations.tolist(), info["time"].tolist(), bool(np.all(rewards == 0.0))))
    assert flags == [
        ([False] * N, [0.01] * N, False),
        ([True] * N, [0.02] * N, False),
        ([False] * N, [0.0] * N, True),  # the reset step: the new episode's start, reward 0
        ([False] * N, [0.01] * N, False),
        ([True] * N, [0.02] * N, False),
    ]
    envs.close()


def test_make_vec_with_spec() -> None:
    envs = native(scenario="heavy_payload", max_episode_steps=5)
    recreated = gym.make_vec(envs.spec)
    assert envs.spec == recreated.spec and type(envs) is type(recreated) is MecanumTrackVectorEnv
    for name in ("num_envs", "observation_space", "single_observation_space", "action_space", "render_mode"):
        assert getattr(envs, name) == getattr(recreated, name), name
    assert recreated.max_episode_steps == 5 and recreated.scenario.name == "heavy_payload"
    envs.close()
    recreated.close()


def test_gymnasium_vector_wrappers_run_on_it() -> None:
    envs = gym.wrappers.vector.RecordEpisodeStatistics(native(scenario="nominal", duration=0.05))
    envs = gym.wrappers.vector.NormalizeObservation(envs)
    envs = gym.wrappers.vector.ClipReward(envs, min_reward=0.2, max_reward=0.8)
    envs.reset(seed=0)
    episodes = []
    for _ in range(12):
        *_, info = envs.step(envs.action_space.sample())
        if "episode" in info:
            episodes.append(info["episode"]["l"][info["_episode"]].tolist())
    assert episodes == [[5] * N, [5] * N]  # 5 steps, one reset step, 5 steps


def test_sync_of_the_single_env_is_what_the_native_env_matches() -> None:
    """The reference itself: SyncVectorEnv built by hand over ``gym.make`` is ``make_vec``'s sync."""
    by_hand = SyncVectorEnv([lambda: gym.make(mecanum_gym.ENV_ID) for _ in range(N)])
    assert data_equivalence(by_hand.reset(seed=3), native().reset(seed=3), exact=True)
