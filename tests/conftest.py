"""Shared helpers of the test suite."""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.envs.env import MecanumTrackEnv
from mecanum_gym.envs.observation import decode
from mecanum_gym.evaluation.metrics import EpisodeRecorder
from mecanum_gym.scenario.robot import inverse_kinematics_matrix

# pygame's windows open on SDL's dummy video driver: a display for the tests of render_mode="human".
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")


def wheel_speed_loop(
    env: MecanumTrackEnv, obs: NDArray[np.float32], gain: float = 4.0
) -> NDArray[np.float32]:
    """A minimal closed loop for physics tests: kinematic P on the pose, P on the wheel speeds."""
    d = decode(obs)
    c, s = np.cos(d.heading[0]), np.sin(d.heading[0])
    world = d.ref_velocity[0] + 2.0 * d.pose_error[0]
    body = np.array([c * world[0] + s * world[1], -s * world[0] + c * world[1], world[2]])
    wheel_ref = inverse_kinematics_matrix(env.nominal_robot) @ body
    torque = gain * (wheel_ref - d.wheel_speeds[0])
    return (torque / env.torque_limit).astype(np.float32)


def closed_loop_poses(env: MecanumTrackEnv, seed: int = 0) -> NDArray[np.float64]:
    """Poses of one whole episode under :func:`wheel_speed_loop`."""
    obs, info = env.reset(seed=seed)
    poses = [info["pose"]]
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(wheel_speed_loop(env, obs))
        poses.append(info["pose"])
        done = terminated or truncated
    return np.array(poses)


def record_episode(env: MecanumTrackEnv, policy: Any, seed: int) -> EpisodeRecorder:
    """One episode of a batched ``predict`` policy in the single ``env``, recorded from its infos."""
    obs, info = env.reset(seed=seed)
    recorder = EpisodeRecorder()
    recorder.add(info)
    start = True
    while not recorder.ended:
        action, _ = policy.predict(obs[None], episode_start=np.array([start]))
        start = False
        obs, _, _, truncated, info = env.step(action[0])
        recorder.add(info, truncated=truncated)
    return recorder


def assert_bitwise_equal(a: Any, b: Any, what: str) -> None:
    """Same dtype, shape and bytes."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape, f"{what}: {a.dtype}{a.shape} != {b.dtype}{b.shape}"
    assert a.tobytes() == b.tobytes(), f"{what} differs:\n{a}\n{b}"


def assert_infos_equal(ours: list[dict[str, Any]], theirs: list[dict[str, Any]], what: str) -> None:
    """Per env the same keys, and every value of the same type and bitwise equal."""
    assert len(ours) == len(theirs)
    for i, (mine, ref) in enumerate(zip(ours, theirs, strict=True)):
        assert mine.keys() == ref.keys(), f"{what} env {i}: keys {sorted(mine)} != {sorted(ref)}"
        for key, value in ref.items():
            assert type(mine[key]) is type(value), f"{what} env {i} {key}: {type(mine[key])} != {type(value)}"
            assert_bitwise_equal(mine[key], value, f"{what} env {i} {key}")


#: Ways of ending episodes, for comparing vector envs: the env's arguments, and the ends a run
#: must go through. In the first, some robots end while the others go on.
EPISODE_END_CASES: dict[str, tuple[dict[str, Any], set[str]]] = {
    "random_starts_and_plants": (
        {"scenario": "randomized", "duration": 0.3, "error_bound": 0.3},
        {"terminated", "truncated"},
    ),
    "early_truncation": ({"scenario": "paper", "duration": 0.2}, {"truncated"}),
    "termination_every_step": ({"scenario": "paper", "error_bound": 0.05}, {"terminated"}),
}


def step_side_by_side(
    ours: Any, theirs: Any, steps: int, rng: np.random.Generator, bound: float
) -> Counter[str]:
    """Step two SB3 VecEnvs with the same uniform random actions in ``[-bound, bound]``; check
    that every output is the same, bit for bit.

    :return: how many steps ended ``terminated`` and ``truncated``, and were ``saturated``.
    """
    counts: Counter[str] = Counter()
    for t in range(steps):
        size = (ours.num_envs, *ours.action_space.shape)
        actions = rng.uniform(-bound, bound, size=size).astype(np.float32)
        obs, rewards, dones, infos = ours.step(actions)
        ref_obs, ref_rewards, ref_dones, ref_infos = theirs.step(actions)
        assert_bitwise_equal(obs, ref_obs, f"step {t} observations")
        assert_bitwise_equal(rewards, ref_rewards, f"step {t} rewards")
        assert_bitwise_equal(dones, ref_dones, f"step {t} dones")
        assert_infos_equal(infos, ref_infos, f"step {t} infos")
        assert_infos_equal(ours.reset_infos, theirs.reset_infos, f"step {t} reset infos")
        for info, done in zip(infos, dones, strict=True):
            counts["saturated"] += info.get("saturated", False)
            if done:
                counts["truncated" if info["TimeLimit.truncated"] else "terminated"] += 1
    return counts


def lean_and_full_steps(
    lean: Any, full: Any, steps: int = 40, seed: int = 1
) -> Iterator[tuple[int, tuple[Any, ...], tuple[Any, ...]]]:
    """Step two reset SB3 VecEnvs, one without the physical ``info`` entries, with the same random actions.

    Checks that the observations, rewards and dones are the same, bit for bit, and yields ``(step,
    lean outputs, full outputs)`` for the caller to compare the infos.
    """
    rng = np.random.default_rng(seed)
    for t in range(steps):
        actions = rng.uniform(-1.0, 1.0, size=(lean.num_envs, *lean.action_space.shape))
        lean_out, full_out = lean.step(actions), full.step(actions)
        for k, what in enumerate(("observations", "rewards", "dones")):
            assert_bitwise_equal(lean_out[k], full_out[k], f"step {t} {what}")
        yield t, lean_out, full_out


def compare_vec_envs(ours: Any, theirs: Any, bound: float, steps: int = 45, seed: int = 11) -> Counter[str]:
    """:func:`step_side_by_side` after a seeded reset, then after an unseeded one (which continues
    each env's generator); the resets are compared too.
    """
    rng = np.random.default_rng(seed)
    counts: Counter[str] = Counter()
    for reset_seed in (seed, None):
        if reset_seed is not None:
            expected_seeds = [seed + i for i in range(ours.num_envs)]
            assert ours.seed(reset_seed) == theirs.seed(reset_seed) == expected_seeds
        assert_bitwise_equal(ours.reset(), theirs.reset(), f"reset with seed {reset_seed}")
        assert_infos_equal(ours.reset_infos, theirs.reset_infos, f"reset infos with seed {reset_seed}")
        counts += step_side_by_side(ours, theirs, steps, rng, bound)
    return counts
