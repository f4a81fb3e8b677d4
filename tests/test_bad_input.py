"""Bad input gets a ValueError that names the problem, never a NaN or a crash deep in numpy."""

import re

import gymnasium as gym
import numpy as np
import pytest

import mecanum_gym  # noqa: F401
from mecanum_gym.envs.env import MecanumTrackEnv


@pytest.fixture
def env() -> MecanumTrackEnv:
    env = MecanumTrackEnv()
    env.reset(seed=0)
    return env


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (np.zeros(3), r"shape \(4,\)"),
        (np.zeros((1, 4)), r"shape \(4,\)"),
        (np.array([0.0, np.nan, 0.0, 0.0]), "finite"),
        (np.array([0.0, 0.0, np.inf, 0.0]), "finite"),
        (np.array([0.0, 0.0, 0.0, -np.inf]), "finite"),
        (np.array(["a", "b", "c", "d"]), "real numbers"),
        (np.array([1j, 0, 0, 0]), "real numbers"),
    ],
)
def test_bad_actions_raise_and_leave_the_state_unchanged(
    env: MecanumTrackEnv, action: np.ndarray, message: str
) -> None:
    before = env.sim.state.copy()
    with pytest.raises(ValueError, match=message):
        env.step(action)
    np.testing.assert_array_equal(env.sim.state, before)
    obs, *_ = env.step(np.zeros(4, dtype=np.float32))  # still usable
    assert np.all(np.isfinite(obs))


@pytest.mark.parametrize("dtype", ["<U1", "complex128", "bool", "timedelta64[s]", "object"])
def test_the_single_and_the_vector_env_refuse_the_same_non_real_actions(dtype: str) -> None:
    from mecanum_gym.envs.vector_env import MecanumTrackVectorEnv

    single = MecanumTrackEnv()
    single.reset(seed=0)
    vector = MecanumTrackVectorEnv(num_envs=2)
    vector.reset(seed=0)
    message = f"real numbers, got dtype {np.dtype(dtype)}"
    with pytest.raises(ValueError, match=re.escape(f"action must be {message}")):
        single.step(np.zeros(4, dtype=dtype))
    with pytest.raises(ValueError, match=re.escape(f"actions must be {message}")):
        vector.step(np.zeros((2, 4), dtype=dtype))


def test_out_of_range_actions_are_clipped(env: MecanumTrackEnv) -> None:
    _, _, _, _, info = env.step(np.array([3.0, -7.0, 0.5, 1.0], dtype=np.float32))
    np.testing.assert_allclose(info["torque"], np.array([1.0, -1.0, 0.5, 1.0]) * env.torque_limit)
    assert info["saturated"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"scenario": "moon"}, "unknown scenario 'moon'.*paper"),
        ({"trajectory": "spiral"}, "unknown trajectory 'spiral'.*circle"),
        ({"trajectory": {"name": "circle", "radius_m": 2}}, r"unknown trajectory .circle. field.*radius_m"),
        ({"trajectory": {"name": "square", "side": 0.0}}, "square.side must be > 0"),
        ({"disturbances": "earthquake"}, "unknown disturbance 'earthquake'"),
        ({"disturbances": [{"name": "step", "wheels": [5]}]}, "wheels"),
        ({"disturbances": [{"name": "step", "wheels": [True]}]}, r"wheels must be distinct wheel numbers"),
        ({"disturbances": [{"name": "step", "wheels": 5}]}, r"step.wheels must be 'all' or a list.*got 5"),
        ({"disturbances": [{"name": "sine", "amplitude": float("inf")}]}, "sine.amplitude must be finite"),
        ({"disturbances": [{"name": "step", "amplitude": -float("inf")}]}, "step.amplitude must be finite"),
        (
            {"disturbances": [{"name": "white_noise", "std": [0.0, float("inf")]}]},
            "white_noise.std must be finite",
        ),
        (
            {"disturbances": [{"name": "impulse", "amplitude": float("inf")}]},
            "impulse.amplitude must be finite",
        ),
        ({"disturbances": [{"name": "step", "start": float("inf")}]}, "step.start must be finite"),
        ({"disturbances": [{"name": "sine", "start": 16.0, "end": 10.0}]}, r"needs start < end.*start=16"),
        ({"disturbances": [{"name": "sine", "start": 10.0, "end": 10.0}]}, r"needs start < end"),
        (
            {"disturbances": [{"name": "step", "start": [5.0, 15.0], "end": [12.0, 20.0]}]},
            r"needs start < end",
        ),
        ({"disturbances": [{"name": "impulse", "duration": 0.0}]}, "impulse.duration must be > 0"),
        ({"disturbances": [{"name": "white_noise", "std": -1.0}]}, "white_noise.std must be >= 0"),
        ({"disturbances": [{"name": "sine", "amplitude": [3.0, 1.0]}]}, "low > high"),
        ({"robot": {"mass": -98.0}}, "mass must be > 0"),
        ({"robot": {"yaw_inertia": 0.0}}, "yaw_inertia must be > 0"),
        ({"robot": {"friction": -0.1}}, "friction must be >= 0"),
        ({"robot": {"wheel_inertia": float("nan")}}, "wheel_inertia must be finite"),
        ({"uncertainty": {"mass": 0.0}}, "uncertainty.mass must be > 0"),
        ({"uncertainty": {"payload": 2.0}}, "unknown uncertainty field"),
        ({"sensor_noise": {"position": -0.1}}, "sensor_noise.position"),
        ({"torque_limit": 0.0}, "torque_limit must be > 0"),
        ({"duration": float("inf")}, "duration must be finite"),
        ({"duration": 0.001}, "shorter than one control period"),
        ({"initial_offset": (0.0, 1.0)}, "initial_offset must be 3 numbers"),
        ({"control_period": -0.01}, "control_period must be > 0"),
        ({"control_period": float("nan")}, "control_period must be finite"),
        ({"physics_substeps": 0}, "physics_substeps must be a whole number >= 1"),
        ({"physics_substeps": 1.5}, "physics_substeps must be a whole number"),
        ({"control_period": 1e-9}, r"control_period must be >= 1e-05 s"),
        ({"physics_substeps": 10**7}, r"physics step 1e-09 s; it must be >= 1e-06 s.*at most 10000 substeps"),
        ({"control_period": 1e-4, "physics_substeps": 101}, r"at most 100 substeps"),
        ({"control_period": 0.25}, "cannot be integrated stably"),
        ({"scenario": "randomized", "control_period": 0.06}, "cannot be integrated stably"),
        ({"error_bound": 0.0}, "error_bound must be > 0"),
        (
            {"scenario": "slippery", "slip_substeps": 10**5},
            "slip model's step 1e-07 s; it must be >= 1e-06 s",
        ),
        ({"reward_effort_weight": -1.0}, "reward_effort_weight must be >= 0"),
        ({"wheel_count": 3}, "unknown scenario field.*wheel_count"),
    ],
)
def test_bad_configuration_is_rejected_at_construction(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        gym.make("MecanumTrack-v0", **kwargs)


def test_disturbance_windows_and_bounds_that_do_act_are_accepted() -> None:
    """The bounds reject only what never acts or cannot be integrated: their edges are accepted."""
    env = MecanumTrackEnv(
        disturbances=[
            {"name": "sine", "start": [5.0, 15.0], "end": [15.0, 25.0]},  # touching ranges
            {"name": "step", "wheels": [1, 3], "end": float("inf")},
            {"name": "impulse", "duration": 1e-3},
        ],
        control_period=1e-5,
        physics_substeps=10,
        duration=0.01,
    )
    assert env.scenario.disturbances[1].wheels == (1, 3)
    assert env.config.physics_step == pytest.approx(1e-6)
    MecanumTrackEnv(physics_substeps=10_000)  # 1e-6 s at the default 10 ms


def test_unknown_render_mode() -> None:
    with pytest.raises(ValueError, match="render_mode must be one of"):
        MecanumTrackEnv(render_mode="ascii")


def test_unstable_step_message_says_what_would_work() -> None:
    with pytest.raises(ValueError, match=r"physics step below 0\.\d+ s"):
        MecanumTrackEnv(control_period=0.25)
    MecanumTrackEnv(control_period=0.25, physics_substeps=2)  # a finer physics step is fine


def test_bad_reset_options(env: MecanumTrackEnv) -> None:
    for options in ("x", ["initial_pose"], 3):
        with pytest.raises(ValueError, match=r"reset options must be a dict \(or None\), got"):
            env.reset(options=options)
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"start": [0, 0, 0]})
    with pytest.raises(ValueError, match="initial_pose"):
        env.reset(options={"initial_pose": [0.0, np.nan, 0.0]})
    with pytest.raises(ValueError, match="mass must be > 0"):
        env.reset(options={"robot": {"mass": -1.0}})
    with pytest.raises(ValueError, match="cannot be integrated stably"):
        env.reset(options={"robot": {"wheel_inertia": 1e-4, "friction": 50.0}})
