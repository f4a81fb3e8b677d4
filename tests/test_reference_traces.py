"""Rollouts of every preset reproduce, bit for bit, recorded traces.

The traces in ``tests/data/reference_traces.npz`` of the rigid presets were first recorded with
the kernel of 16-20 positional arguments, before the plant became an encoded row; the env with no
real-robot effect configured must still give exactly those numbers. Those of the presets with
real-robot effects or slip (:data:`EFFECT_PRESETS`) were recorded with the kernel that produced the
README's tables for them, so that a change meant to be a speed-up alone is shown to be one; those
with dry friction on the paper's model (``paper_s2r``, ``randomized_s2r``) again when the dry
friction's step became the exact minimiser of its problem (it moved their poses by at most 1.3e-9
m; the other presets' traces stayed as they were, bit for bit).
``python tests/test_reference_traces.py`` records them all again (only ever from a commit whose
rollouts are known to be right).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

import mecanum_gym
from mecanum_gym.env import MecanumTrackEnv
from mecanum_gym.observation import decode
from mecanum_gym.robot import inverse_kinematics_matrix
from mecanum_gym.vector_env import MecanumTrackVectorEnv

TRACES = Path(__file__).parent / "data" / "reference_traces.npz"
SEEDS = (3, 2027)
#: 17 s: through the ``paper`` disturbance window (10-16 s); every 50th record is kept.
STEPS = 1700
STRIDE = 50
INFO_KEYS = (
    "time", "pose", "reference", "wheel_speeds", "torque_command", "torque", "disturbance", "saturated",
    "body_velocity", "wheel_slip", "traction_force",
)  # fmt: skip
VECTOR_SCENARIOS: dict[str, Any] = {
    "randomized": "randomized",
    "square": "square",
    "kinds": {
        "base": "paper",
        "initial_offset": (0.0, -0.1, 0.0),
        "disturbances": [
            {"name": "square_wave", "amplitude": 3.0, "angular_frequency": 40.0, "phase": 0.3},
            {"name": "impulse", "amplitude": 25.0, "time": 0.105, "duration": 0.033, "wheels": [2]},
            {"name": "step", "amplitude": -4.0, "start": 0.0517, "end": 0.2, "wheels": [1, 3]},
            {"name": "white_noise", "std": 1.0, "start": 0.1, "wheels": [4]},
            {"name": "sine", "amplitude": 2.0, "angular_frequency": 9.0, "start": 0.02},
        ],
    },
    "randomized_s2r": "randomized_s2r",
    "randomized_s2r_slip": "randomized_s2r_slip",
}
#: The presets of the recordings (those added since have their own tests).
RECORDED_PRESETS = (
    "figure_eight",
    "heavy_payload",
    "high_friction",
    "nominal",
    "paper",
    "randomized",
    "square",
)
#: The presets with real-robot effects or slip.
EFFECT_PRESETS = ("paper_s2r", "randomized_s2r", "randomized_s2r_slip", "slippery")
CASES = [(name, seed) for name in RECORDED_PRESETS + EFFECT_PRESETS for seed in SEEDS]


def tracking_law(obs: NDArray[np.float32], k: int, torque_limit: float) -> NDArray[np.float64]:
    """A frozen closed loop with a dither that reaches the torque limit now and then."""
    d = decode(obs)
    c, s = np.cos(d.heading), np.sin(d.heading)
    world = d.ref_velocity + 2.0 * d.pose_error
    body = np.stack([c * world[:, 0] + s * world[:, 1], -s * world[:, 0] + c * world[:, 1], world[:, 2]], 1)
    wheel_ref = body @ inverse_kinematics_matrix(mecanum_gym.RobotParams()).T
    dither = 0.6 * np.sin(0.37 * k + np.arange(4)) ** 9
    return 5.0 * (wheel_ref - d.wheel_speeds) / torque_limit + dither


def single_trace(scenario: str, seed: int, **kwargs: Any) -> dict[str, NDArray[Any]]:
    """Strided obs, reward, flags and info of one episode of the single env under :func:`tracking_law`."""
    env = MecanumTrackEnv(scenario, **kwargs)
    obs, info = env.reset(seed=seed)
    rows: dict[str, list[Any]] = {key: [] for key in ("obs", "reward", "terminated", "truncated", *INFO_KEYS)}

    def keep(obs: NDArray[np.float32], reward: float, terminated: bool, truncated: bool, info: Any) -> None:
        for key, value in (("obs", obs), ("reward", reward), ("terminated", terminated),
                           ("truncated", truncated), *((k, info[k]) for k in INFO_KEYS)):  # fmt: skip
            rows[key].append(np.asarray(value))

    keep(obs, 0.0, False, False, info)
    for k in range(STEPS):
        obs, reward, terminated, truncated, info = env.step(tracking_law(obs[None], k, env.torque_limit)[0])
        if terminated or truncated or (k + 1) % STRIDE == 0:
            keep(obs, reward, terminated, truncated, info)
        if terminated or truncated:
            break
    return {key: np.array(value) for key, value in rows.items()}


def vector_trace() -> dict[str, NDArray[Any]]:
    """Every step of vector envs crossing terminations and autoresets, with every disturbance kind."""
    out: dict[str, list[Any]] = {}
    for scenario, spec in VECTOR_SCENARIOS.items():
        env = MecanumTrackVectorEnv(4, spec, duration=0.3, error_bound=0.3, physics_substeps=2)
        obs, _ = env.reset(seed=40)
        for k in range(70):
            obs, reward, terminated, truncated, infos = env.step(tracking_law(obs, k, env.torque_limit))
            for key, value in (("obs", obs), ("reward", reward), ("terminated", terminated),
                               ("truncated", truncated), *((k, infos[k]) for k in INFO_KEYS)):  # fmt: skip
                out.setdefault(f"vector/{scenario}/{key}", []).append(np.asarray(value))
    return {key: np.array(value) for key, value in out.items()}


def all_traces() -> dict[str, NDArray[Any]]:
    traces = vector_trace()
    for name, seed in CASES:
        for key, value in single_trace(name, seed).items():
            traces[f"{name}/{seed}/{key}"] = value
    return traces


@pytest.fixture(scope="module")
def recorded() -> dict[str, NDArray[Any]]:
    with np.load(TRACES) as data:
        return dict(data)


@pytest.mark.parametrize(("scenario", "seed"), CASES)
def test_single_env_reproduces_the_recorded_trace(recorded: dict, scenario: str, seed: int) -> None:
    trace = single_trace(scenario, seed)
    for key, value in trace.items():
        expected = recorded[f"{scenario}/{seed}/{key}"]
        assert value.dtype == expected.dtype, key
        np.testing.assert_array_equal(value, expected, err_msg=f"{scenario} seed {seed}: {key}")


def test_vector_env_reproduces_the_recorded_trace(recorded: dict) -> None:
    trace = vector_trace()
    assert set(trace) == {key for key in recorded if key.startswith("vector/")}
    for key, value in trace.items():
        assert value.dtype == recorded[key].dtype, key
        np.testing.assert_array_equal(value, recorded[key], err_msg=key)


if __name__ == "__main__":
    traces = all_traces()
    np.savez_compressed(TRACES, **traces)
    lengths = {name: len(traces[f"{name}/{SEEDS[0]}/time"]) for name in RECORDED_PRESETS + EFFECT_PRESETS}
    print(
        f"wrote {TRACES} ({TRACES.stat().st_size / 1e3:.0f} kB); records per trace: {lengths}",
        file=sys.stderr,
    )
