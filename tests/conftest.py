"""Shared helpers of the test suite."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.env import MecanumTrackEnv
from mecanum_gym.metrics import EpisodeRecorder
from mecanum_gym.observation import decode
from mecanum_gym.robot import inverse_kinematics_matrix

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
