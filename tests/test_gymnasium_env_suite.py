"""Gymnasium's own env tests (``tests/envs`` of Gymnasium), adapted to ``MecanumTrack-v0``.

The API check with its render check, the passive checker, the determinism rollout, pickling and
the rendered frames, each run on the registered spec as Gymnasium runs them on its own envs.
"""

import pickle
import warnings
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pygame
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

import mecanum_gym

SPECS = {
    "default": gym.spec(mecanum_gym.ENV_ID),
    "randomized": replace(gym.spec(mecanum_gym.ENV_ID), kwargs={"scenario": "randomized"}),
}
#: The warnings Gymnasium's suite tolerates for its own envs; ours must give none at all.
TOLERATED = ()


@pytest.fixture(params=sorted(SPECS))
def spec(request: pytest.FixtureRequest) -> gym.envs.registration.EnvSpec:
    return SPECS[request.param]


def test_env_api_with_the_render_check(spec: gym.envs.registration.EnvSpec) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = spec.make().unwrapped
        check_env(env)  # renders "rgb_array" and "human" envs made from the spec
        env.close()
    unexpected = [str(w.message) for w in caught if str(w.message) not in TOLERATED]
    assert not unexpected


def test_passive_env_checker_is_silent(spec: gym.envs.registration.EnvSpec) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make(spec)
        env.reset()
        env.step(env.action_space.sample())
        env.close()
    assert not [str(w.message) for w in caught]


def test_env_determinism_rollout(spec: gym.envs.registration.EnvSpec, seed: int = 0, steps: int = 50) -> None:
    assert not spec.nondeterministic
    env_1 = spec.make(disable_env_checker=True)
    env_2 = spec.make(disable_env_checker=True)
    obs_1, info_1 = env_1.reset(seed=seed)
    obs_2, info_2 = env_2.reset(seed=seed)
    assert data_equivalence(obs_1, obs_2, exact=True) and data_equivalence(info_1, info_2, exact=True)
    env_1.action_space.seed(seed)
    for step in range(steps):
        action = env_1.action_space.sample()
        out_1, out_2 = env_1.step(action), env_2.step(action)
        assert env_1.observation_space.contains(out_1[0])
        assert data_equivalence(out_1, out_2, exact=True), step
        if out_1[2] or out_1[3]:
            env_1.reset(seed=seed)
            env_2.reset(seed=seed)


def test_pickle_env(spec: gym.envs.registration.EnvSpec) -> None:
    env = spec.make()
    action = env.action_space.sample()
    env_reset = env.reset(seed=123)
    env_step = env.step(action)
    pickled = pickle.loads(pickle.dumps(env))
    assert data_equivalence(env_reset, pickled.reset(seed=123))
    assert data_equivalence(env_step, pickled.step(action))
    env.close()
    pickled.close()


@pytest.mark.parametrize("mode", gym.spec(mecanum_gym.ENV_ID).make().metadata["render_modes"])
def test_render_modes(spec: gym.envs.registration.EnvSpec, mode: str) -> None:
    env = spec.make(render_mode=mode)
    env.reset(seed=0)
    frame = env.render()
    if mode == "rgb_array":
        assert isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.shape[2] == 3
        assert frame.dtype == np.uint8
    else:
        assert frame is None
    env.close()


def test_pygame_selective_init() -> None:
    """Rendering initialises pygame's display (for ``human``) and never its mixer."""
    for mode in ("rgb_array", "human"):
        env = gym.make(mecanum_gym.ENV_ID, render_mode=mode)
        env.reset(seed=0)
        env.render()
        assert pygame.mixer.get_init() is None
        assert pygame.display.get_init() == (mode == "human")
        env.close()
