"""The Smith predictor and the belief options against the nominal plant integrated by scipy."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

import baselines
import mecanum_gym  # noqa: F401  (registers the env)
from baselines.batch import BatchMemory
from baselines.nominal_model import WheelModel, expm
from baselines.predictor import SmithPredictor
from mecanum_gym.envs.observation import DecodedObservation
from mecanum_gym.evaluation.episodes import evaluate
from mecanum_gym.scenario.robot import RobotParams, forward_kinematics_matrix, inertia_matrix

ROBOT = RobotParams()
DT = 0.01
BELIEF_CONTROLLERS = baselines.CONTROLLERS


def nominal_path(
    commands: np.ndarray, delay: int, tau: float, coulomb: float, torque: np.ndarray, start: np.ndarray
) -> np.ndarray:
    """States ``(x, y, phi, qdot, u)`` at every step of the nominal plant, by scipy's RK45.

    ``M qddot + D qdot = u + w - F_c sign(qdot)``, ``tau du/dt = u_c - u`` (or ``u = u_c``),
    ``pdot = Rot(phi) F qdot``; over period ``j`` the command of step ``j - delay`` (zero before 0).
    """
    m, f = inertia_matrix(ROBOT), forward_kinematics_matrix(ROBOT)
    states = [start]
    for j in range(len(commands) + delay):
        held = commands[j - delay] if j >= delay else np.zeros(4)

        def rates(_: float, s: np.ndarray, held: np.ndarray = held) -> np.ndarray:
            qdot, u = s[3:7], s[7:11]
            applied = u if tau > 0.0 else held
            qddot = np.linalg.solve(m, applied + torque - ROBOT.friction * qdot - coulomb * np.sign(qdot))
            v = f @ qdot
            c, s_ = math.cos(s[2]), math.sin(s[2])
            du = (held - u) / tau if tau > 0.0 else np.zeros(4)
            return np.concatenate(([c * v[0] - s_ * v[1], s_ * v[0] + c * v[1], v[2]], qddot, du))

        solution = solve_ivp(rates, (0.0, DT), states[-1], rtol=1e-12, atol=1e-13, method="RK45")
        states.append(solution.y[:, -1])
    return np.array(states)


@pytest.mark.parametrize(
    ("delay", "latency", "tau", "coulomb"),
    [(0, 2, 0.0, 0.0), (2, 0, 0.0, 0.0), (1, 2, 0.03, 0.0), (2, 1, 0.02, 1.5), (0, 3, 0.0, 2.0)],
)
def test_the_prediction_is_the_nominal_plant_stepped_forward(
    delay: int, latency: int, tau: float, coulomb: float
) -> None:
    rng = np.random.default_rng(delay + 10 * latency)
    steps = 12
    commands = rng.uniform(-3.0, 3.0, (steps, 4))
    torque = np.array([0.4, -0.3, 0.2, 0.1])  # a disturbance the predictor is told of
    start = np.concatenate(
        ([0.3, -0.2, 0.4], [9.0, 3.0, 4.0, 10.0], rng.uniform(-2.0, 2.0, 4) if tau else [0] * 4)
    )
    path = nominal_path(commands, delay, tau, coulomb, torque, start)
    assert np.all(path[:, 3:7] > 0.5), "the wheels must keep turning the same way (explicit dry friction)"

    options = {"model_delay": delay * DT, "model_latency": latency * DT, "model_time_constant": tau,
               "model_coulomb_friction": coulomb, "predictor_filter": 0.0}  # fmt: skip
    memory = BatchMemory()
    predictor = SmithPredictor(ROBOT, DT, options, memory)
    memory.allocate(1)
    if tau > 0.0:
        memory["predictor_motor"][:, :] = start[7:11]  # the motor torque before the episode's start
    ref = np.array([1.0, -0.5, 0.2])
    ref_velocity, ref_acceleration = np.array([0.3, -0.1, 0.05]), np.array([0.02, 0.04, -0.01])
    for k in range(steps):
        measured = path[max(k - latency, 0)]
        obs = DecodedObservation(
            pose_error=(ref - measured[:3])[None],
            heading=measured[2:3].copy(),
            ref_velocity=ref_velocity[None],
            ref_acceleration=ref_acceleration[None],
            wheel_speeds=measured[3:7][None],
        )
        predicted = predictor.predict(obs, disturbance=torque[None])
        now = path[k + delay]
        ahead = delay * DT
        shifted = ref + ref_velocity * ahead + 0.5 * ref_acceleration * ahead**2
        np.testing.assert_allclose(predicted.wheel_speeds[0], now[3:7], rtol=0, atol=1e-9)
        np.testing.assert_allclose(predicted.heading[0], now[2], rtol=0, atol=1e-11)
        np.testing.assert_allclose(predicted.pose_error[0], shifted - now[:3], rtol=0, atol=1e-8)
        np.testing.assert_allclose(predicted.ref_velocity[0], ref_velocity + ref_acceleration * ahead)
        if tau > 0.0:
            np.testing.assert_allclose(predictor.motor_torque[0], now[7:11], rtol=0, atol=1e-9)
        predictor.record(commands[k][None])


def test_the_disturbance_estimate_finds_a_steady_torque() -> None:
    rng = np.random.default_rng(5)
    torque, latency, steps = np.array([1.2, -0.7, 0.4, 2.0]), 2, 40
    commands = rng.uniform(-3.0, 3.0, (steps, 4))
    start = np.concatenate(([0.0, 0.0, 0.0], [9.0, 6.0, 8.0, 10.0], [0.0] * 4))
    path = nominal_path(commands, 1, 0.02, 1.0, torque, start)
    options = {"model_delay": DT, "model_latency": latency * DT, "model_time_constant": 0.02,
               "model_coulomb_friction": 1.0, "predictor_filter": 0.01}  # fmt: skip
    memory = BatchMemory()
    predictor = SmithPredictor(ROBOT, DT, options, memory)
    memory.allocate(1)
    for k in range(steps):
        measured = path[max(k - latency, 0)]
        obs = DecodedObservation(
            np.zeros((1, 3)), measured[2:3].copy(), np.zeros((1, 3)), np.zeros((1, 3)), measured[3:7][None]
        )
        predictor.estimate(obs)
        if k <= latency:
            assert np.all(predictor.disturbance == 0.0)  # no new measurement yet
        predictor.record(commands[k][None])
    np.testing.assert_allclose(predictor.disturbance[0], torque, rtol=0, atol=1e-7)


def test_expm_and_the_wheel_model_against_scipy() -> None:
    rng = np.random.default_rng(0)
    for scale in (0.1, 3.0, 200.0):
        a = rng.normal(size=(6, 6)) * scale
        np.testing.assert_allclose(
            expm(a), scipy.linalg.expm(a), rtol=1e-11, atol=1e-13 * np.abs(scipy.linalg.expm(a)).max()
        )
    model = WheelModel(ROBOT, DT, 0.0, 0.0)
    # Without a lag the speed after a period is expm(-M^-1 D dt) qdot + the held torque's response.
    minv = np.linalg.inv(inertia_matrix(ROBOT))
    qdot, u = rng.normal(size=(1, 4)), rng.normal(size=(1, 4))
    decay = scipy.linalg.expm(-ROBOT.friction * minv * DT)
    response = np.linalg.solve(ROBOT.friction * minv, (np.eye(4) - decay)) @ minv
    zero = np.zeros((1, 4))
    _, speeds, motor, mean, *_ = model.step(speeds=qdot, motor=zero, command=u, torque=zero)
    np.testing.assert_allclose(speeds[0], decay @ qdot[0] + response @ u[0], rtol=1e-12)
    np.testing.assert_array_equal(motor, u)
    np.testing.assert_allclose(mean, u, rtol=1e-12)


@pytest.mark.parametrize("name", BELIEF_CONTROLLERS)
@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"model_delay": -0.01}, r"'model_delay' must be >= 0"),
        ({"model_latency": math.nan}, r"'model_latency' must be finite"),
        ({"model_latency": 0.015}, r"'model_latency' must be a whole number of control periods \(0.01 s\)"),
        ({"model_delay": 0.025}, r"'model_delay' must be a whole number of control periods"),
        ({"model_time_constant": -0.02}, r"'model_time_constant' must be >= 0"),
        ({"model_coulomb_friction": math.inf}, r"'model_coulomb_friction' must be finite"),
        ({"predictor_filter": -1.0}, r"'predictor_filter' must be >= 0"),
        ({"model_delay": "0.01"}, r"'model_delay' must be a real number"),
    ],
)
def test_bad_beliefs_are_refused_by_name(name: str, options: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        baselines.make(name, gym.make("MecanumTrack-v0"), **options)


@pytest.mark.parametrize("name", BELIEF_CONTROLLERS)
def test_beliefs_batched_match_single_robots_bit_for_bit(name: str) -> None:
    kwargs = {"scenario": "randomized_s2r", "duration": 0.6}
    beliefs = {"model_delay": 0.01, "model_latency": 0.02, "model_time_constant": 0.03,
               "model_coulomb_friction": 1.0}  # fmt: skip
    vector = gym.make_vec("MecanumTrack-v0", num_envs=3, **kwargs)
    policy = baselines.make(name, vector, **beliefs)
    obs, _ = vector.reset(seed=4)
    actions = []
    for step in range(40):
        action, _ = policy.predict(obs, episode_start=np.full(3, step == 0))
        actions.append(action)
        obs, *_ = vector.step(action)
    for i in range(3):
        single = gym.make("MecanumTrack-v0", **kwargs)
        own = baselines.make(name, single, **beliefs)
        obs_i, _ = single.reset(seed=4 + i)
        for step in range(40):
            action, _ = own.predict(obs_i, episode_start=step == 0)
            assert np.array_equal(action, actions[step][i]), (i, step)
            obs_i, *_ = single.step(action)
    assert not np.array_equal(np.array(actions), 0.0)


@pytest.mark.slow
@pytest.mark.parametrize("name", BELIEF_CONTROLLERS)
def test_a_correct_latency_belief_removes_the_latency_s_cost(name: str) -> None:
    """On ``paper`` with 20 ms of sensor latency the settled error is at most 3x the one without."""

    def settled(scenario_kwargs: dict, **options: float) -> float:
        result = evaluate(lambda env: baselines.make(name, env, **options), "paper", [0], scenario_kwargs)
        return result.summary["settled_rmse"]["mean"]

    latency = {"sensors": {"latency": 0.02}}
    without, blind, told = settled({}), settled(latency), settled(latency, model_latency=0.02)
    assert blind > 20 * without  # the latency's cost without the belief: about 10 mm
    assert told <= 3.0 * without, (told, without)
