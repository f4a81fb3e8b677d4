"""The single env against Gymnasium's and SB3's contracts, and its documentation against the code."""

import inspect
import pickle
import re
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import mecanum_gym
from mecanum_gym.envs.env import MecanumTrackEnv
from mecanum_gym.envs.observation import OBSERVATION_NAMES, decode
from mecanum_gym.envs.simulator import SimulationConfig


def rollout(env: gym.Env, seed: int, steps: int = 200) -> list:
    obs, info = env.reset(seed=seed)
    actions = np.random.default_rng(seed).uniform(-1.2, 1.2, (steps, 4)).astype(np.float32)
    out = [(obs, info)]
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        out.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            obs, info = env.reset()
            out.append((obs, info))
    return out


def assert_same(a: object, b: object) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            assert_same(a[key], b[key])
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            assert_same(x, y)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
    else:
        assert a == b


@pytest.mark.parametrize("scenario", ["paper", "randomized", "randomized_s2r"])
def test_sb3_checker_passes_without_warnings(scenario: str) -> None:
    # Gymnasium's checks are in test_gymnasium_env_suite.py.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(MecanumTrackEnv(scenario), warn=True)
        sb3_check_env(MecanumTrackEnv(scenario, render_mode="rgb_array"), warn=True, skip_render_check=False)
        rollout(gym.make("MecanumTrack-v0", scenario=scenario), 0, 50)  # and the passive checker


def test_make_by_module_prefixed_name() -> None:
    env = gym.make("mecanum_gym:MecanumTrack-v0")
    assert isinstance(env.unwrapped, MecanumTrackEnv)
    assert env.unwrapped.scenario.name == "paper"


@pytest.mark.parametrize("scenario", ["paper", "randomized", "randomized_s2r"])
def test_same_seed_same_rollout_bit_for_bit(scenario: str) -> None:
    first = rollout(MecanumTrackEnv(scenario, duration=0.5), seed=3)
    second = rollout(MecanumTrackEnv(scenario, duration=0.5), seed=3)
    assert_same(first, second)
    other = rollout(MecanumTrackEnv(scenario, duration=0.5), seed=4)
    if scenario != "paper":
        assert not np.array_equal(first[0][0], other[0][0])


def test_pickle_round_trip_continues_identically() -> None:
    env = MecanumTrackEnv("randomized")
    env.reset(seed=1)
    action = np.full(4, 0.3, dtype=np.float32)
    for _ in range(10):
        env.step(action)
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(20):
        assert_same(env.step(action), clone.step(action))


def test_info_is_physical_and_observation_decodes_to_it() -> None:
    env = MecanumTrackEnv("paper", error_bound=1000.0)
    obs, info = env.reset(seed=0)
    assert set(info) >= {"time", "pose", "reference", "wheel_speeds", "torque", "disturbance"}
    np.testing.assert_allclose(info["pose"], [0.0, 1.0, 0.0])
    np.testing.assert_allclose(info["reference"], [0.0, 2.0, 0.0])
    for _ in range(1050):  # into the disturbance window
        obs, _, _, _, info = env.step(np.full(4, 0.1, dtype=np.float32))
    assert info["time"] == pytest.approx(10.5)
    np.testing.assert_allclose(info["torque"], 0.1 * env.torque_limit, rtol=1e-6)
    t0, t1 = 10.49, 10.5
    mean = 2.0 * (np.cos(t0) - np.cos(t1)) / (t1 - t0)  # mean of 2 sin(t) over the last step
    np.testing.assert_allclose(info["disturbance"], mean, rtol=1e-8)
    d = decode(obs)
    np.testing.assert_allclose(d.pose_error[0, :2], info["reference"][:2] - info["pose"][:2], atol=1e-6)
    np.testing.assert_allclose(d.wheel_speeds[0], info["wheel_speeds"], rtol=1e-6)
    np.testing.assert_allclose(d.heading[0], info["pose"][2], atol=1e-6)
    assert all(v.dtype == np.float64 for v in info.values() if isinstance(v, np.ndarray))


def test_reward_follows_its_documented_formula() -> None:
    env = MecanumTrackEnv("paper")
    env.reset(seed=0)
    action = np.array([0.5, -1.5, 0.2, 0.0], dtype=np.float32)
    _, reward, _, _, info = env.step(action)
    e = info["reference"] - info["pose"]
    clipped = np.clip(action.astype(np.float64), -1, 1)
    expected = np.exp(-((np.hypot(e[0], e[1]) / 0.1) ** 2) - (e[2] / 0.1) ** 2) - 0.05 * np.mean(clipped**2)
    assert reward == pytest.approx(expected, rel=1e-12)
    assert info["saturated"]


def test_truncation_at_duration_and_termination_at_the_error_bound() -> None:
    env = MecanumTrackEnv("nominal", duration=0.05)
    env.reset(seed=0)
    flags = [env.step(np.zeros(4, dtype=np.float32))[2:4] for _ in range(5)]
    assert flags == [(False, False)] * 4 + [(False, True)]
    env = MecanumTrackEnv("paper", error_bound=0.5)  # the paper starts 1 m away
    obs, *_ = env.reset(seed=0)
    assert obs[1] == pytest.approx(0.5)  # the observed error is clipped to the bound
    _, _, terminated, truncated, info = env.step(np.zeros(4, dtype=np.float32))
    assert terminated and not truncated
    assert info["termination_reason"] == "error_bound"


def test_a_blow_up_terminates_with_a_finite_observation() -> None:
    env = MecanumTrackEnv("nominal", torque_limit=1e308)
    _, info0 = env.reset(seed=0)
    obs, reward, terminated, _, info = env.step(np.ones(4, dtype=np.float32))
    assert terminated and info["termination_reason"] == "non_finite_state"
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)
    np.testing.assert_array_equal(info["pose"], info0["pose"])


def test_reset_options_override_the_draws() -> None:
    env = MecanumTrackEnv("randomized")
    _, info = env.reset(seed=0, options={"initial_pose": [0.5, -0.2, 0.1]})
    np.testing.assert_array_equal(info["pose"], [0.5, -0.2, 0.1])
    env.reset(seed=0, options={"robot": {"mass": 130.0}})
    assert env.sim.robots[0].mass == 130.0
    _, info_default = env.reset(seed=0)
    _, info_override = env.reset(seed=0, options={"robot": {"mass": 130.0}})
    np.testing.assert_array_equal(info_default["reference"], info_override["reference"])


def doc_table(doc: str, header: str) -> list[list[str]]:
    section = doc.split(f"## {header}")[1].split("## ")[0]
    rows = [line for line in section.splitlines() if line.strip().startswith("|")]
    return [[c.strip() for c in row.strip().strip("|").split("|")] for row in rows[2:]]


def test_documented_observation_table_matches_the_space() -> None:
    """The docs' observation table (generated from OBSERVATION_ENTRIES) against the space."""
    import importlib.util

    hooks_file = Path(__file__).parents[1] / "docs" / "hooks.py"
    spec = importlib.util.spec_from_file_location("docs_hooks", hooks_file)
    assert spec is not None and spec.loader is not None
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    lines = hooks.observation_table().splitlines()
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in lines[2:]]
    env = MecanumTrackEnv(error_bound=2.5)
    assert [int(r[0]) for r in rows] == list(range(env.observation_space.shape[0]))
    assert [r[1].strip("`") for r in rows] == list(OBSERVATION_NAMES)
    values = {
        "-error_bound": -2.5,
        "error_bound": 2.5,
        "-pi": -np.pi,
        "pi": np.pi,
        "-f32max": -3.4028235e38,
        "f32max": 3.4028235e38,
    }
    for row, low, high in zip(rows, env.observation_space.low, env.observation_space.high, strict=True):
        assert float(values.get(row[4], row[4])) == pytest.approx(low, rel=1e-6), row
        assert float(values.get(row[5], row[5])) == pytest.approx(high, rel=1e-6), row
    assert env.observation_space.dtype == np.float32 and env.action_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, -1.0)
    np.testing.assert_array_equal(env.action_space.high, 1.0)


def test_documented_argument_defaults_match_the_code() -> None:
    rows = doc_table(MecanumTrackEnv.__doc__, "Arguments")
    config = SimulationConfig()
    signature = inspect.signature(MecanumTrackEnv.__init__).parameters
    for name, default, *_ in rows:
        expected = signature[name].default if name in signature else getattr(config, name)
        assert repr(expected).replace("'", '"') == default, name


def test_documented_episode_length_and_presets() -> None:
    env = MecanumTrackEnv()
    assert env.scenario.name == "paper"
    assert "30 s, 3000 steps at 10 ms" in MecanumTrackEnv.__doc__
    assert env.sim.max_steps == 3000
    assert re.search(r"``error_bound`` \(3 m\)", MecanumTrackEnv.__doc__) and env.config.error_bound == 3.0
    assert mecanum_gym.ENV_ID == "MecanumTrack-v0"


def test_step_before_the_first_reset_raises_reset_needed() -> None:
    env = MecanumTrackEnv()
    with pytest.raises(gym.error.ResetNeeded, match=r"before calling env\.reset"):
        env.step(np.zeros(4, dtype=np.float32))
    env.reset(seed=0)
    env.step(np.zeros(4, dtype=np.float32))


def test_stepping_past_the_end_warns_once_per_episode() -> None:
    env = MecanumTrackEnv("nominal", duration=0.03)
    zero = np.zeros(4, dtype=np.float32)
    for _ in range(2):
        env.reset(seed=0)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            flags = [env.step(zero)[3] for _ in range(3)]
            assert flags == [False, False, True] and not caught
            for _ in range(4):
                env.step(zero)
        assert len(caught) == 1 and "after the episode ended" in str(caught[0].message)
    env = MecanumTrackEnv("paper", error_bound=0.5)
    env.reset(seed=0)
    assert env.step(zero)[2]  # terminated at once: the paper starts 1 m away
    with pytest.warns(UserWarning, match="after the episode ended"):
        env.step(zero)


def test_registration_has_the_default_episode_length() -> None:
    spec = gym.spec(mecanum_gym.ENV_ID)
    assert spec.max_episode_steps == mecanum_gym.MAX_EPISODE_STEPS == MecanumTrackEnv().sim.max_steps
    env = gym.make(mecanum_gym.ENV_ID)
    assert env.spec.max_episode_steps == 3000
    assert any(isinstance(w, gym.wrappers.TimeLimit) for w in wrappers_of(env))


def wrappers_of(env: gym.Env) -> list[gym.Env]:
    out = []
    while isinstance(env, gym.Wrapper):
        out.append(env)
        env = env.env
    return out


def episode_length(env: gym.Env) -> int:
    env.reset(seed=0)
    zero = np.zeros(4, dtype=np.float32)
    for step in range(1, 100_000):
        _, _, terminated, truncated, _ = env.step(zero)
        if terminated or truncated:
            return step
    raise AssertionError("no episode end")


def test_the_earlier_of_time_limit_and_own_truncation_ends_the_episode() -> None:
    kwargs = {"scenario": "nominal", "duration": 31.0}  # 3100 steps of its own
    assert episode_length(gym.make(mecanum_gym.ENV_ID, **kwargs)) == 3000  # the TimeLimit wins
    assert episode_length(gym.make(mecanum_gym.ENV_ID, max_episode_steps=5000, **kwargs)) == 3100
    assert episode_length(gym.make(mecanum_gym.ENV_ID, max_episode_steps=-1, **kwargs)) == 3100
    assert episode_length(MecanumTrackEnv(**kwargs)) == 3100  # no TimeLimit without gym.make
    short = {"scenario": "nominal", "duration": 0.5}
    assert episode_length(gym.make(mecanum_gym.ENV_ID, **short)) == 50  # the env's own wins


def test_time_aware_observation_counts_to_the_registered_length() -> None:
    env = gym.wrappers.TimeAwareObservation(gym.make(mecanum_gym.ENV_ID, scenario="nominal"))
    assert env.observation_space.shape == (16,)
    obs, _ = env.reset(seed=0)
    assert obs[-1] == 0.0
    zero = np.zeros(4, dtype=np.float32)
    for step in range(1, 3001):
        obs, _, terminated, truncated, _ = env.step(zero)
        assert obs[-1] == step and obs in env.observation_space
    assert truncated and not terminated
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*is different from the unwrapped version")
        check_env(gym.wrappers.TimeAwareObservation(gym.make(mecanum_gym.ENV_ID)), skip_render_check=True)


def test_the_layout_names_each_observation_entry_where_the_table_has_it() -> None:
    from mecanum_gym.envs.observation import OBSERVATION_NAMES
    from mecanum_gym.physics import layout

    assert len(OBSERVATION_NAMES) == layout.OBS_SIZE
    named = {
        "err_x": layout.OBS_ERR_X, "err_y": layout.OBS_ERR_Y, "err_phi": layout.OBS_ERR_PHI,
        "cos_phi": layout.OBS_COS_PHI, "sin_phi": layout.OBS_SIN_PHI, "ref_vx": layout.OBS_REF_VELOCITY,
        "ref_ax": layout.OBS_REF_ACCELERATION, "wheel_1": layout.OBS_WHEEL_SPEED,
    }  # fmt: skip
    assert {name: OBSERVATION_NAMES.index(name) for name in named} == named
    assert OBSERVATION_NAMES[layout.OBS_WHEEL_SPEED + layout.NUM_WHEELS - 1] == "wheel_4"
    assert float(np.finfo(np.float32).max) == layout.FLOAT32_MAX
