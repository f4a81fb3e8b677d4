"""ADRC: the extended state observer's poles, its estimate of a steady torque, and the closed loop."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from test_predictor import DT, nominal_path

import baselines
import mecanum_gym  # noqa: F401  (registers the env)
from baselines.batch import BatchMemory
from baselines.observer import DisturbanceObserver, bandwidth_gains
from baselines.predictor import SmithPredictor
from mecanum_gym.evaluation.episodes import evaluate
from mecanum_gym.scenario.robot import RobotParams, inertia_matrix

ROBOT = RobotParams()


@pytest.mark.parametrize("bandwidth", [10.0, 60.0, 250.0])
def test_bandwidth_gains_put_a_double_pole_at_exp_minus_bandwidth_dt(bandwidth: float) -> None:
    speed_gain, disturbance_gain = bandwidth_gains(bandwidth, DT, inertia_matrix(ROBOT))
    l1 = speed_gain[0, 0]
    l2 = np.linalg.solve(inertia_matrix(ROBOT), disturbance_gain)[0, 0]
    # One wheel, the model qdot' = qdot + dt f: the current estimator's error dynamics.
    error_dynamics = np.array([[1.0 - l1, (1.0 - l1) * DT], [-l2, 1.0 - l2 * DT]])
    beta = math.exp(-bandwidth * DT)
    np.testing.assert_allclose(np.linalg.eigvals(error_dynamics), [beta, beta], atol=1e-6)


@pytest.mark.parametrize(("latency", "tau", "coulomb"), [(0, 0.0, 0.0), (2, 0.03, 1.0)])
def test_the_observer_finds_a_steady_torque_on_the_nominal_plant(
    latency: int, tau: float, coulomb: float
) -> None:
    rng = np.random.default_rng(2)
    torque, steps = np.array([1.5, -0.8, 0.3, 2.2]), 80
    commands = rng.uniform(2.0, 6.0, (steps, 4))
    start = np.concatenate(([0.0, 0.0, 0.0], [9.0, 6.0, 8.0, 10.0], [0.0] * 4))
    path = nominal_path(commands, 1, tau, coulomb, torque, start)
    assert np.all(path[:, 3:7] > 0.5), "the wheels must keep turning the same way (explicit dry friction)"
    options = {"model_delay": DT, "model_latency": latency * DT, "model_time_constant": tau,
               "model_coulomb_friction": coulomb}  # fmt: skip
    memory = BatchMemory()
    predictor = SmithPredictor(ROBOT, DT, options, memory, keep_commands=True)
    observer = DisturbanceObserver(
        "eso", predictor, *bandwidth_gains(40.0, DT, inertia_matrix(ROBOT)), memory
    )
    memory.allocate(1)
    for k in range(steps):
        measured = path[max(k - latency, 0)]
        observer.update(measured[3:7][None])
        predictor.record(commands[k][None])
    np.testing.assert_allclose(observer.disturbance[0], torque, rtol=0, atol=1e-6)
    np.testing.assert_allclose(observer.speeds[0], path[steps - 1 - latency][3:7], rtol=0, atol=1e-7)


def test_adrc_cancels_a_steady_torque_on_the_exact_model() -> None:
    """On ``nominal`` with 2 N m against every wheel the observer finds it and the error vanishes."""
    scenario = {"base": "nominal", "disturbances": [{"name": "step", "amplitude": 2.0, "start": 0.0}]}
    env = gym.make("MecanumTrack-v0", scenario=scenario)
    policy = baselines.make("adrc", env)
    obs, _ = env.reset(seed=0)
    for step in range(1500):
        action, _ = policy.predict(obs, episode_start=step == 0)
        obs, _, _, _, info = env.step(action)
    # The env's disturbance enters as M qddot + D qdot = u - tau_d: the observer's torque is -tau_d.
    np.testing.assert_allclose(policy.disturbance[0], -2.0, atol=1e-6)
    assert np.hypot(*(info["reference"][:2] - info["pose"][:2])) < 1e-6
    settled = evaluate(lambda e: baselines.make("adrc", e), scenario, [0]).summary["settled_rmse"]["mean"]
    assert settled < 1e-5


def test_bad_adrc_options_are_refused_by_name() -> None:
    env = gym.make("MecanumTrack-v0")
    with pytest.raises(ValueError, match=r"'observer_bandwidth' must be > 0"):
        baselines.make("adrc", env, observer_bandwidth=0.0)
    with pytest.raises(ValueError, match=r"'controller_bandwidth' must be finite"):
        baselines.make("adrc", env, controller_bandwidth=math.nan)
