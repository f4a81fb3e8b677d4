"""The scripted controllers' interface: construction, options, batching, memory, SB3 and the vector env."""

from __future__ import annotations

import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

import baselines
import mecanum_gym  # noqa: F401  (registers the env)
from baselines.batch import apply_matrix, sum_last

CONTROLLERS = baselines.CONTROLLERS


@pytest.fixture(scope="module")
def env() -> gym.Env:
    return gym.make("MecanumTrack-v0", scenario="paper")


def rollout_actions(policy: baselines.ScriptedPolicy, env: gym.Env, seed: int, steps: int) -> np.ndarray:
    """Actions of ``policy`` on a single env over ``steps`` steps, resetting it when an episode ends."""
    obs, _ = env.reset(seed=seed)
    start = True
    actions = []
    for _ in range(steps):
        action, _ = policy.predict(obs, episode_start=start)
        actions.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        start = terminated or truncated
        if start:
            obs, _ = env.reset()
    return np.array(actions)


# --- construction and options -------------------------------------------------------------------


def test_controllers_are_the_papers_three_and_the_comparators() -> None:
    assert baselines.PAPER_CONTROLLERS == ("pid", "smc", "nnasmc")
    assert CONTROLLERS == ("pid", "smc", "nnasmc", "adrc", "mpc")


@pytest.mark.parametrize("name", CONTROLLERS)
def test_make_reads_only_the_control_context(name: str, env: gym.Env) -> None:
    policy = baselines.make(name, env)
    assert policy.name == name
    assert policy.context == baselines.ControlContext(
        env.unwrapped.nominal_robot, env.unwrapped.control_period, env.unwrapped.torque_limit
    )


def test_unknown_controller() -> None:
    with pytest.raises(ValueError, match=r"unknown controller 'lqr'.*pid.*smc.*nnasmc"):
        baselines.make("lqr", gym.make("MecanumTrack-v0"))


@pytest.mark.parametrize("name", CONTROLLERS)
def test_unknown_option_lists_the_known_ones(name: str, env: gym.Env) -> None:
    with pytest.raises(ValueError, match=rf"unknown {name} option\(s\) \['gain'\].*known: \[.*'outer_kp'"):
        baselines.make(name, env, gain=1.0)


@pytest.mark.parametrize(
    ("name", "options", "message"),
    [
        ("smc", {"lambda1": [15.0, 15.0, 15.0]}, r"'lambda1' must be a number or 4 numbers"),
        ("smc", {"outer_kp": [1.0, 1.0, 1.0, 1.0]}, r"'outer_kp' must be a number or 3 numbers"),
        ("pid", {"kp": np.ones((2, 2))}, r"'kp' must be a number or 4 numbers"),
        ("smc", {"lambda1": 0.0}, r"'lambda1' must be > 0"),
        ("smc", {"Lambda": [10.0, -1.0, 10.0, 10.0]}, r"'Lambda'\[1\] must be > 0"),
        ("smc", {"lambda2": -1.0}, r"'lambda2' must be >= 0"),
        ("pid", {"kp": -2.0}, r"'kp' must be > 0"),
        ("pid", {"ki": -1.0}, r"'ki' must be >= 0"),
        ("pid", {"outer_kp": [1.0, 0.0, 1.0]}, r"'outer_kp'\[1\] must be > 0"),
        ("nnasmc", {"gamma": 0.0}, r"'gamma' must be > 0"),
        ("nnasmc", {"width": -3.0}, r"'width' must be > 0"),
        ("nnasmc", {"sigma": -0.1}, r"'sigma' must be >= 0"),
        ("nnasmc", {"weight_bound": 0.0}, r"'weight_bound' must be > 0"),
        ("nnasmc", {"nodes": 0}, r"'nodes' must be a whole number >= 1"),
        ("nnasmc", {"nodes": 2.5}, r"'nodes' must be a whole number"),
        ("nnasmc", {"nodes": 10**6}, r"'nodes' must be a whole number <= 1000"),
        ("smc", {"lambda1": math.nan}, r"'lambda1' must be finite"),
        ("pid", {"ki": [1.0, math.inf, 1.0, 1.0]}, r"'ki'\[1\] must be finite"),
        ("smc", {"lambda1": "15"}, r"'lambda1' must be a real number"),
        ("smc", {"switching": "signum"}, r"'switching' must be one of \['unit', 'sign', 'sat', 'tanh'\]"),
        ("nnasmc", {"learn": "all"}, r"'learn' must be one of \['uncertainty', 'full'\]"),
        ("pid", {"feedforward": 1}, r"'feedforward' must be true or false"),
        ("nnasmc", {"gamma": 1e4, "sigma": 2.0}, r"dt \* gamma \* sigma = 200 > 1"),
    ],
)
def test_bad_option_values(name: str, options: dict, message: str, env: gym.Env) -> None:
    with pytest.raises(ValueError, match=message):
        baselines.make(name, env, **options)


def test_gains_as_scalar_or_vector_give_the_same_law(env: gym.Env) -> None:
    scalar = baselines.make("smc", env, lambda1=12.0, outer_kp=3.0)
    vector = baselines.make("smc", env, lambda1=[12.0] * 4, outer_kp=np.array([3.0, 3.0, 3.0]))
    assert scalar.options == vector.options
    assert scalar.options["lambda1"] == (12.0, 12.0, 12.0, 12.0)
    assert np.array_equal(rollout_actions(scalar, env, 0, 20), rollout_actions(vector, env, 0, 20))


@pytest.mark.parametrize("name", CONTROLLERS)
def test_options_are_plain_data_with_every_default(name: str, env: gym.Env) -> None:
    policy = baselines.make(name, env)
    assert set(policy.options) == set(type(policy).declared_options)

    def plain(value: object) -> bool:
        if isinstance(value, tuple):
            return all(type(v) is float for v in value)
        return value is None or type(value) in (bool, int, float, str)

    assert all(plain(value) for value in policy.options.values()), policy.options


def test_smc_defaults_are_the_papers_gains(env: gym.Env) -> None:
    options = baselines.make("smc", env).options
    assert options["lambda1"] == (15.0,) * 4
    assert options["lambda2"] == (10.0,) * 4
    assert options["Lambda"] == (10.0,) * 4
    assert options["switching"] == "unit"


# --- env checks -----------------------------------------------------------------------------------


class DropWheelSpeeds(gym.ObservationWrapper):
    """An env with another observation layout: the last four entries removed."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        box = env.observation_space
        self.observation_space = spaces.Box(box.low[:11], box.high[:11], dtype=np.float32)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return observation[:11]


def test_env_with_another_observation_layout_is_refused() -> None:
    with pytest.raises(ValueError, match=r"observations of shape \(11,\).*15-entry"):
        baselines.make("smc", DropWheelSpeeds(gym.make("MecanumTrack-v0")))


def test_env_that_is_not_mecanum_track_is_refused() -> None:
    with pytest.raises(ValueError, match=r"not a MecanumTrack env: it has no \['nominal_robot'"):
        baselines.make("pid", gym.make("CartPole-v1"))


def test_sb3_vec_env_is_refused_with_a_hint() -> None:
    venv = DummyVecEnv([lambda: gym.make("MecanumTrack-v0")])
    with pytest.raises(ValueError, match=r"pass one of its envs, e.g. vec_env.envs\[0\]"):
        baselines.make("smc", venv)


def test_wrapped_and_vector_envs_are_accepted() -> None:
    wrapped = Monitor(gym.make("MecanumTrack-v0", scenario="nominal"))
    assert baselines.make("smc", wrapped).context.torque_limit == 1000.0
    vector = gym.make_vec("MecanumTrack-v0", num_envs=3, control_period=0.005)
    assert baselines.make("smc", vector).context.control_period == 0.005


# --- predict: shapes, bad input, memory -----------------------------------------------------------


@pytest.mark.parametrize("name", CONTROLLERS)
def test_predict_shapes_dtype_and_bounds(name: str, env: gym.Env) -> None:
    policy = baselines.make(name, env)
    obs, _ = env.reset(seed=0)
    action, state = policy.predict(obs, state="kept", episode_start=True)
    assert action.shape == (4,) and action.dtype == np.float32
    assert state == "kept"
    assert np.all(np.abs(action) <= 1.0)
    batch = np.stack([obs, 0.5 * obs, obs])
    actions, state = policy.predict(batch)
    assert actions.shape == (3, 4) and actions.dtype == np.float32 and state is None
    assert policy.batch_size == 3


@pytest.mark.parametrize(
    ("observation", "message"),
    [
        (np.zeros(14, dtype=np.float32), r"shape \(15,\) or \(B, 15\).*got \(14,\)"),
        (np.zeros((2, 3, 15), dtype=np.float32), r"got \(2, 3, 15\)"),
        (np.zeros((0, 15), dtype=np.float32), r"got \(0, 15\)"),
        (np.full(15, np.nan, dtype=np.float32), r"NaN or infinite"),
    ],
)
def test_predict_rejects_bad_observations(observation: np.ndarray, message: str, env: gym.Env) -> None:
    with pytest.raises(ValueError, match=message):
        baselines.make("smc", env).predict(observation)


def test_predict_rejects_episode_start_of_the_wrong_size(env: gym.Env) -> None:
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"episode_start must have shape \(2,\), got \(3,\)"):
        baselines.make("smc", env).predict(np.stack([obs, obs]), episode_start=np.ones(3, dtype=bool))


@pytest.mark.parametrize("name", CONTROLLERS)
def test_episode_start_clears_only_its_rows(name: str) -> None:
    env = gym.make("MecanumTrack-v0", scenario="nominal")  # a limit the torques do not reach
    rng = np.random.default_rng(3)
    obs, _ = env.reset(seed=0)
    history = [obs + rng.normal(0.0, 0.05, 15).astype(np.float32) for _ in range(30)]
    fresh_obs = history[-1]

    running = baselines.make(name, env)
    for past in history[:-1]:
        running.predict(np.stack([past, past]))
    continued = baselines.make(name, env)
    for past in history[:-1]:
        continued.predict(past)
    expected_continued, _ = continued.predict(fresh_obs)
    expected_fresh, _ = baselines.make(name, env).predict(fresh_obs)

    both, _ = running.predict(np.stack([fresh_obs, fresh_obs]), episode_start=np.array([True, False]))
    assert np.array_equal(both[0], expected_fresh)
    assert np.array_equal(both[1], expected_continued)
    assert not np.array_equal(expected_fresh, expected_continued)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_reset_and_a_new_batch_size_start_afresh(name: str, env: gym.Env) -> None:
    obs, _ = env.reset(seed=0)
    expected, _ = baselines.make(name, env).predict(obs)
    policy = baselines.make(name, env)
    for _ in range(10):
        policy.predict(obs)
    policy.reset()
    assert policy.batch_size is None
    assert np.array_equal(policy.predict(obs)[0], expected)
    for _ in range(10):
        policy.predict(obs)
    policy.reset(batch_size=1)
    assert np.array_equal(policy.predict(obs)[0], expected)
    for _ in range(10):
        policy.predict(obs)
    assert np.array_equal(policy.predict(np.stack([obs, obs]))[0], np.stack([expected, expected]))
    with pytest.raises(ValueError, match="batch_size must be a whole number >= 1"):
        policy.reset(batch_size=0)


# --- Stable-Baselines3 and the vector env ---------------------------------------------------------


@pytest.mark.parametrize("name", CONTROLLERS)
def test_evaluate_policy_runs_and_matches_a_manual_rollout(name: str) -> None:
    def make_env() -> gym.Env:
        return Monitor(gym.make("MecanumTrack-v0", scenario="paper", duration=1.5))

    venv = DummyVecEnv([make_env])
    policy = baselines.make(name, venv.envs[0])
    returns, lengths = evaluate_policy(policy, venv, n_eval_episodes=2, return_episode_rewards=True)
    assert lengths == [150, 150]

    env = make_env()
    obs, _ = env.reset(seed=0)
    manual = baselines.make(name, env)
    total, start, done = 0.0, True, False
    while not done:
        action, _ = manual.predict(obs, episode_start=start)
        obs, reward, terminated, truncated, _ = env.step(action)
        total += reward
        start, done = False, terminated or truncated
    # The paper scenario draws nothing at random: both episodes are the manual one, which they
    # can only be if the policy's memory is cleared at the second episode's start.
    assert returns == pytest.approx([total, total], rel=1e-6)


@pytest.mark.parametrize("num_envs", [4, 70])  # 70: every row-wise product sums term by term
@pytest.mark.parametrize("name", CONTROLLERS)
def test_batched_policy_in_the_vector_env_matches_single_envs_bit_for_bit(name: str, num_envs: int) -> None:
    seed, steps = 11, 130
    kwargs = {"scenario": "randomized", "duration": 0.5}
    vector = gym.make_vec("MecanumTrack-v0", num_envs=num_envs, **kwargs)
    policy = baselines.make(name, vector)
    obs, _ = vector.reset(seed=seed)
    starts = np.ones(num_envs, dtype=bool)
    pending = np.zeros(num_envs, dtype=bool)
    applied: list[list[np.ndarray]] = [[] for _ in range(num_envs)]
    for _ in range(steps):
        actions, _ = policy.predict(obs, episode_start=starts)
        for i in np.flatnonzero(~pending):
            applied[i].append(actions[i])
        resetting = pending
        obs, _, terminated, truncated, _ = vector.step(actions)
        starts, pending = resetting, terminated | truncated
    assert all(len(rows) > 100 for rows in applied), "the run must cross an autoreset"

    for i in range(num_envs):
        single = gym.make("MecanumTrack-v0", **kwargs)
        expected = rollout_actions(baselines.make(name, single), single, seed + i, len(applied[i]))
        assert np.array_equal(np.array(applied[i]), expected), f"robot {i}"


@pytest.mark.parametrize("batch", [1, 3, 20, 70, 300])
def test_row_wise_sums_equal_numpy_reductions_bit_for_bit(batch: int) -> None:
    rng = np.random.default_rng(batch)
    for matrix_shape, middle in (((12, 3), (2,)), ((3, 3), ()), ((9, 4), ()), ((4, 4), (5,)), ((9, 16), ())):
        matrix = rng.normal(size=matrix_shape) * (rng.random(matrix_shape) < 0.7)
        vectors = rng.normal(size=(batch, *middle, matrix_shape[1])) * 10.0 ** rng.integers(-8, 8)
        vectors[rng.random(vectors.shape) < 0.2] = 0.0
        vectors[rng.random(vectors.shape) < 0.2] = -0.0  # the sign of a zero sum is part of the result
        products = vectors[..., None, :] * matrix
        expected = np.add.reduce(products, axis=-1)
        assert apply_matrix(matrix, vectors).tobytes() == expected.tobytes(), matrix_shape
        assert sum_last(products).tobytes() == expected.tobytes(), matrix_shape


@pytest.mark.parametrize("name", CONTROLLERS)
def test_same_seed_same_actions(name: str) -> None:
    runs = []
    for _ in range(2):
        env = gym.make("MecanumTrack-v0", scenario="randomized")
        runs.append(rollout_actions(baselines.make(name, env), env, 5, 200))
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.parametrize("name", CONTROLLERS)
def test_a_pickled_policy_continues_with_its_memory(name: str) -> None:
    env = gym.make("MecanumTrack-v0", scenario="nominal")
    obs, _ = env.reset(seed=0)
    policy = baselines.make(name, env)
    for _ in range(5):
        policy.predict(obs)
    copy = pickle.loads(pickle.dumps(policy))
    fresh, _ = baselines.make(name, env).predict(obs)
    for _ in range(5):
        action, _ = policy.predict(obs)
        assert np.array_equal(action, copy.predict(obs)[0])
        assert not np.array_equal(action, fresh)
