"""The SB3 adapter over the native vector env against SB3's DummyVecEnv over the single env."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import (
    EPISODE_END_CASES,
    assert_bitwise_equal,
    assert_infos_equal,
    compare_vec_envs,
    lean_and_full_steps,
    step_side_by_side,
)
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

import mecanum_gym
from agents.native_vec_env import NativeVecEnv, make_native_vec_env

NUM_ENVS = 5


def dummy_vec_env(num_envs: int, **kwargs: Any) -> DummyVecEnv:
    return DummyVecEnv([lambda: gym.make(mecanum_gym.ENV_ID, **kwargs)] * num_envs)


@pytest.mark.parametrize("case", sorted(EPISODE_END_CASES))
def test_matches_dummy_vec_env_through_episode_ends(case: str) -> None:
    kwargs, expect = EPISODE_END_CASES[case]
    ours, theirs = make_native_vec_env(NUM_ENVS, **kwargs), dummy_vec_env(NUM_ENVS, **kwargs)
    assert ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space
    counts = compare_vec_envs(ours, theirs, bound=1.2)
    assert {kind for kind in ("terminated", "truncated") if counts[kind]} == expect, counts


def test_the_registered_time_limit_applies_as_to_dummy_vec_env_over_gym_make() -> None:
    kwargs = {"scenario": "nominal", "control_period": 0.001}  # 30000 steps of its own
    ours, theirs = make_native_vec_env(2, **kwargs), dummy_vec_env(2, **kwargs)
    ours.seed(0)
    theirs.seed(0)
    ours.reset()
    theirs.reset()
    zero = np.zeros((2, 4), dtype=np.float32)
    for step in range(1, mecanum_gym.MAX_EPISODE_STEPS + 1):
        _, _, dones, infos = ours.step(zero)
        _, _, ref_dones, ref_infos = theirs.step(zero)
        assert dones.tolist() == ref_dones.tolist() == [step == mecanum_gym.MAX_EPISODE_STEPS] * 2, step
    assert [info["TimeLimit.truncated"] for info in infos + ref_infos] == [True] * 4


def test_seed_applies_to_the_next_reset_only() -> None:
    venv = make_native_vec_env(NUM_ENVS, scenario="randomized")
    venv.seed(3)
    first = venv.reset()
    again = venv.reset()
    venv.seed(3)
    assert_bitwise_equal(venv.reset(), first, "reset after seeding again")
    assert not np.array_equal(again, first), "an unseeded reset must continue the generators"
    assert len({row.tobytes() for row in first}) == NUM_ENVS, "robot i must get its own seed + i"


def test_options_match_dummy_vec_env() -> None:
    ours, theirs = make_native_vec_env(NUM_ENVS), dummy_vec_env(NUM_ENVS)
    shared = {"initial_pose": [0.5, 1.5, 0.2], "robot": {"mass": 120.0}}
    per_env = [{"initial_pose": [0.1 * i, 1.0, 0.0]} if i % 2 else {} for i in range(NUM_ENVS)]
    for options in (shared, per_env):
        ours.set_options(options)
        theirs.set_options(options)
        assert_bitwise_equal(ours.reset(), theirs.reset(), f"reset with options {options}")
        assert_infos_equal(ours.reset_infos, theirs.reset_infos, f"reset infos with options {options}")
        step_side_by_side(ours, theirs, 3, np.random.default_rng(0), bound=1.2)
    np.testing.assert_array_equal(ours.reset_infos[1]["pose"], [0.1, 1.0, 0.0])


def test_without_physical_info_keeps_sb3_entries_and_outputs() -> None:
    kwargs = {"scenario": "randomized", "duration": 0.3, "error_bound": 0.3}
    full = make_native_vec_env(NUM_ENVS, seed=5, **kwargs)
    lean = make_native_vec_env(NUM_ENVS, seed=5, physical_info=False, **kwargs)
    assert_bitwise_equal(lean.reset(), full.reset(), "reset observations")
    assert lean.reset_infos == [{} for _ in range(NUM_ENVS)]
    sb3_keys = {"TimeLimit.truncated", "terminal_observation", "termination_reason"}
    for t, lean_out, full_out in lean_and_full_steps(lean, full):
        expected = [{k: v for k, v in info.items() if k in sb3_keys} for info in full_out[3]]
        assert_infos_equal(lean_out[3], expected, f"step {t} infos")


def test_ppo_learns_on_it_with_vec_monitor() -> None:
    torch.set_num_threads(1)
    venv = VecMonitor(make_native_vec_env(4, seed=0, duration=0.2))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    assert model.num_timesteps == 256
    # 64 steps per robot of 20-step episodes: 3 finished episodes each, all of length 20.
    lengths = [episode["l"] for episode in model.ep_info_buffer]
    assert lengths == [20] * 12


def test_attributes_and_unsupported_methods() -> None:
    venv = make_native_vec_env(3, scenario="heavy_payload")
    assert venv.render_mode is None
    assert venv.get_attr("torque_limit") == [venv.venv.torque_limit] * 3
    assert venv.get_attr("nominal_robot", indices=[0, 2]) == [venv.venv.nominal_robot] * 2
    assert venv.get_attr("observation_space", indices=1) == [venv.observation_space]
    assert venv.get_attr("action_space") == [gym.make(mecanum_gym.ENV_ID).action_space] * 3
    assert venv.has_attr("scenario") and not venv.has_attr("no_such_attribute")
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * 3
    with pytest.raises(ValueError, match="out of range"):
        venv.get_attr("torque_limit", indices=[3])
    with pytest.raises(NotImplementedError, match="share one scenario"):
        venv.set_attr("torque_limit", 5.0)
    with pytest.raises(NotImplementedError, match="no per-robot env"):
        venv.env_method("reset")
    with pytest.raises(NotImplementedError, match="does not render"):
        venv.get_images()


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="needs a MecanumTrackVectorEnv"):
        NativeVecEnv(gym.make(mecanum_gym.ENV_ID))  # type: ignore[arg-type]
    venv = make_native_vec_env(2)
    venv.reset()
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.full((2, 4), np.nan))
    with pytest.raises(RuntimeError, match="without step_async"):
        venv.step_wait()
