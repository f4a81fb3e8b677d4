"""Real-robot effects against independent computations: delay, lag, torque-speed line, Coulomb friction,
latency, encoders; their draws and their bad input."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mecanum_gym.envs.env import MecanumTrackEnv
from mecanum_gym.envs.observation import WHEEL_SPEED_SCALE
from mecanum_gym.envs.simulator import BatchSimulator, SimulationConfig
from mecanum_gym.envs.vector_env import MecanumTrackVectorEnv
from mecanum_gym.physics import layout
from mecanum_gym.physics.actuator import actuator_derivative
from mecanum_gym.scenario.presets import make_scenario
from mecanum_gym.scenario.robot import RobotParams, forward_kinematics_matrix, inertia_matrix, kinetic_energy

DT = 0.01
RIGID = layout.S_POSE + 3


def open_loop_actions(steps: int, seed: int = 0) -> np.ndarray:
    """Smooth-ish actions with now and then a value beyond the limit."""
    rng = np.random.default_rng(seed)
    return np.clip(rng.normal(0.0, 0.5, (steps, 4)).cumsum(axis=0) * 0.2, -1.3, 1.3).astype(np.float32)


def run(env: MecanumTrackEnv, actions: np.ndarray, seed: int = 0) -> dict[str, np.ndarray]:
    obs, info = env.reset(seed=seed)
    out: dict[str, list[Any]] = {"obs": [obs], **{key: [value] for key, value in info.items()}}
    for action in actions:
        obs, _, terminated, _, info = env.step(action)
        out["obs"].append(obs)
        for key in out:
            if key != "obs":
                out[key].append(info[key])
        assert not terminated
    return {key: np.array(value) for key, value in out.items()}


def test_a_delay_of_k_periods_is_the_undelayed_env_fed_the_actions_k_steps_late() -> None:
    k, steps = 3, 250
    actions = open_loop_actions(steps)
    delayed = run(MecanumTrackEnv("randomized", actuator={"delay": k * DT}), actions, seed=5)
    shifted = np.concatenate([np.zeros((k, 4), dtype=np.float32), actions[:-k]])
    plain = run(MecanumTrackEnv("randomized"), shifted, seed=5)
    for key in ("obs", "pose", "wheel_speeds", "torque", "disturbance"):
        np.testing.assert_array_equal(delayed[key], plain[key], err_msg=key)
    np.testing.assert_array_equal(
        delayed["torque_command"][1:], np.clip(actions.astype(np.float64), -1, 1) * 30.0
    )
    np.testing.assert_array_equal(delayed["torque"][1 : k + 1], 0.0)  # the line starts at zero torque


def lagged_solution(robot: RobotParams, tau: float, commands: np.ndarray, y0: np.ndarray) -> np.ndarray:
    """The lagged equations solved by scipy's adaptive RK45, one held command per control period."""
    m, f = inertia_matrix(robot), forward_kinematics_matrix(robot)

    def rhs(_t: float, y: np.ndarray, command: np.ndarray) -> np.ndarray:
        qdot, phi, torque = y[:4], y[6], y[7:]
        v = f @ qdot
        world = [np.cos(phi) * v[0] - np.sin(phi) * v[1], np.sin(phi) * v[0] + np.cos(phi) * v[1], v[2]]
        return np.concatenate(
            [np.linalg.solve(m, torque - robot.friction * qdot), world, (command - torque) / tau]
        )

    out, y = [y0], y0
    for command in commands:
        y = solve_ivp(rhs, (0.0, DT), y, args=(command,), rtol=1e-12, atol=1e-13).y[:, -1]
        out.append(y)
    return np.array(out)


@pytest.mark.parametrize(("tau", "substeps"), [(0.05, 1), (0.03, 1), (0.01, 2)])
def test_the_lag_agrees_with_a_fine_solution_of_the_same_equations(tau: float, substeps: int) -> None:
    """Physics steps of at most half the lag keep the open-loop path within 1e-6 m."""
    steps = 300
    actions = open_loop_actions(steps, seed=2)
    env = MecanumTrackEnv(
        "nominal", torque_limit=30.0, actuator={"time_constant": tau}, physics_substeps=substeps,
        duration=5.0, error_bound=100.0,
    )  # fmt: skip
    records = run(env, actions)
    y0 = np.concatenate([records["wheel_speeds"][0], records["pose"][0], np.zeros(4)])
    exact = lagged_solution(RobotParams(), tau, np.clip(actions.astype(np.float64), -1, 1) * 30.0, y0)
    np.testing.assert_allclose(records["pose"][:, :2], exact[:, 4:6], atol=1e-6, rtol=0)
    np.testing.assert_allclose(records["wheel_speeds"], exact[:, :4], atol=2e-3, rtol=0)
    # info["torque"] is the mean lagged torque over a step: u_c + (u0 - u_c) tau (1 - e^(-dt / tau)) / dt.
    command = np.clip(actions.astype(np.float64), -1, 1) * 30.0
    mean = command + (exact[:-1, 7:] - command) * tau * (1.0 - np.exp(-DT / tau)) / DT
    np.testing.assert_allclose(records["torque"][1:], mean, atol=5e-3, rtol=0)


def test_the_motor_torque_stays_under_the_torque_speed_line() -> None:
    limit, w0 = 30.0, 20.0
    plant = np.zeros(layout.PLANT_COLS)
    plant[layout.P_TORQUE_LIMIT], plant[layout.P_NO_LOAD_SPEED] = limit, w0
    rng = np.random.default_rng(0)
    x, u, out = np.zeros(layout.STATE_SIZE), np.zeros(layout.INPUT_SIZE), np.zeros(layout.STATE_SIZE)
    for _ in range(2000):
        x[layout.S_WHEEL_SPEED : layout.S_WHEEL_SPEED + 4] = rng.uniform(-30.0, 30.0, 4)
        u[layout.U_TORQUE : layout.U_TORQUE + 4] = rng.uniform(-limit, limit, 4)
        actuator_derivative(x, u, plant, out)
        speed, command, torque = x[:4], u[:4], out[layout.S_IMPULSE : layout.S_IMPULSE + 4]
        driving = command * speed > 0.0
        line = limit * np.maximum(0.0, 1.0 - np.abs(speed) / w0)
        np.testing.assert_array_equal(torque[~driving], command[~driving])  # braking stays available
        np.testing.assert_array_equal(
            np.abs(torque[driving]), np.minimum(np.abs(command[driving]), line[driving])
        )
    # Full forward torque: the wheels settle where the line meets the viscous friction, T (1 - w / w0) = D w.
    env = MecanumTrackEnv(
        "nominal", torque_limit=limit, actuator={"no_load_speed": w0}, duration=20.0, error_bound=1e4
    )
    records = run(env, np.ones((1500, 4), dtype=np.float32))
    speed, torque = records["wheel_speeds"], records["torque"][1:]
    assert np.all(np.diff(speed[:, 0]) >= 0.0)
    # A step's mean torque is at most the line at the (lower) speed it started from.
    assert np.all(torque <= limit * (1.0 - speed[:-1] / w0) + 1e-12)
    np.testing.assert_allclose(speed[-1], limit / (0.4 + limit / w0), rtol=1e-9)
    braking = env.step(-np.ones(4, dtype=np.float32))[4]
    np.testing.assert_allclose(braking["torque"], -limit, rtol=1e-12)


def test_latency_shows_measurements_k_steps_old_beside_the_current_reference() -> None:
    k, steps = 2, 120
    actions = open_loop_actions(steps, seed=3)
    late = run(MecanumTrackEnv("randomized", sensors={"latency": k * DT}), actions, seed=9)
    now = run(MecanumTrackEnv("randomized"), actions, seed=9)
    np.testing.assert_array_equal(late["pose"], now["pose"])  # the plant is the same
    old = np.concatenate([np.repeat(now["obs"][:1], k, axis=0), now["obs"][:-k]])
    np.testing.assert_array_equal(late["obs"][:, 3:5], old[:, 3:5])  # measured heading
    np.testing.assert_array_equal(late["obs"][:, 11:], old[:, 11:])  # measured wheel speeds
    np.testing.assert_array_equal(late["obs"][:, 5:11], now["obs"][:, 5:11])  # current reference
    # Position error: the current reference minus the position measured k steps ago.
    old_ref = np.concatenate([np.repeat(now["reference"][:1], k, axis=0), now["reference"][:-k]])
    shift = (now["reference"] - old_ref)[:, :2]
    np.testing.assert_allclose(late["obs"][:, :2], old[:, :2] + shift, atol=1e-6)


def test_encoder_speeds_are_whole_quanta_of_the_counted_angle() -> None:
    counts, steps = 1024, 400
    actions = open_loop_actions(steps, seed=4)
    env = MecanumTrackEnv(
        "nominal", torque_limit=30.0, sensors={"encoder_counts": counts}, duration=5.0, error_bound=100.0
    )
    obs, _ = env.reset(seed=0)
    measured, angles, speeds = [obs[11:]], [np.zeros(4)], [np.zeros(4)]
    for action in actions:
        obs, *_, info = env.step(action)
        measured.append(obs[11:])
        angles.append(env.sim.state[0, layout.S_WHEEL_ANGLE : layout.S_WHEEL_ANGLE + 4].copy())
        speeds.append(info["wheel_speeds"])
    measured = np.array(measured, dtype=np.float64) / WHEEL_SPEED_SCALE
    quantum = 2.0 * np.pi / (counts * DT)
    quanta = measured / quantum
    np.testing.assert_allclose(quanta, np.round(quanta), atol=1e-4)
    assert np.abs(np.round(quanta)).max() >= 5
    # The count is the angle in whole counts (the wheel starts midway between two), the speed its change.
    angles, speeds = np.array(angles), np.array(speeds)
    count = np.floor(angles / (2.0 * np.pi / counts) + 0.5)
    np.testing.assert_array_equal(np.round(quanta[1:]), np.diff(count, axis=0))
    # The angle is the integral of the true wheel speeds (the trapezoidal rule on the records).
    trapezoid = np.cumsum(0.5 * (speeds[1:] + speeds[:-1]) * DT, axis=0)
    np.testing.assert_allclose(angles[1:], trapezoid, atol=1e-2)


def coasting(coulomb: float, speeds: list[float]) -> tuple[BatchSimulator, RobotParams]:
    scenario = make_scenario("nominal", duration=10.0, actuator={"coulomb_friction": coulomb})
    sim = BatchSimulator(scenario, SimulationConfig(), 1)
    sim.load([0], [scenario.draw(np.random.default_rng(0))])
    sim.state[0, layout.S_WHEEL_SPEED : layout.S_WHEEL_SPEED + 4] = speeds
    return sim, RobotParams()


#: Wheel speeds of a coast: mixed, forward (+y), sideways (+x) and turning on the spot (J of robot.py).
COASTS = [[12.0, -3.0, 7.0, 1.0], [5.0, 5.0, 5.0, 5.0], [-4.0, 4.0, -4.0, 4.0], [8.8, -8.8, -8.8, 8.8]]


@pytest.mark.parametrize("speeds", COASTS)
def test_coulomb_coasting_loses_energy_and_stops_without_reversing(speeds: list[float]) -> None:
    sim, robot = coasting(2.0, speeds)
    history = [sim.state[0, :4].copy()]
    for _ in range(800):
        sim.step(np.zeros((1, 4)))
        history.append(sim.state[0, :4].copy())
    history = np.array(history)
    energy = kinetic_energy(robot, history)
    assert np.all(np.diff(energy) <= 0.0)
    np.testing.assert_array_equal(history[-100:], 0.0)  # at rest, exactly, and stays there
    # No wheel turns the other way beyond a creep of 0.01 rad/s.
    assert np.all(history * np.sign(history[0]) >= -0.01)
    # Faster than without dry friction.
    free, _ = coasting(0.0, speeds)
    for _ in range(100):
        free.step(np.zeros((1, 4)))
    assert kinetic_energy(robot, history[100]) < kinetic_energy(robot, free.state[0, :4])


def test_coulomb_holds_the_robot_below_its_level_and_yields_above() -> None:
    for torque, moves in ((1.9, False), (2.1, True)):
        env = MecanumTrackEnv("nominal", torque_limit=30.0, actuator={"coulomb_friction": 2.0})
        env.reset(seed=0)
        action = np.array([torque / 30.0, 0.0, 0.0, 0.0], dtype=np.float32)
        for _ in range(50):
            info = env.step(action)[4]
        assert np.any(info["wheel_speeds"] != 0.0) == moves


def test_every_effect_at_zero_is_the_rigid_env_bit_for_bit() -> None:
    actions = open_loop_actions(150, seed=6)
    zero = {"delay": 0.0, "time_constant": 0.0, "no_load_speed": None, "coulomb_friction": 0.0}
    with_zeros = run(
        MecanumTrackEnv("randomized", actuator=zero, sensors={"latency": 0.0, "encoder_counts": None}),
        actions,
    )
    plain = run(MecanumTrackEnv("randomized"), actions)
    for key, value in plain.items():
        np.testing.assert_array_equal(with_zeros[key], value, err_msg=key)


def test_effects_are_drawn_from_np_random_alike_in_the_single_and_the_vector_env() -> None:
    n = 4
    vector = MecanumTrackVectorEnv(n, "randomized_s2r")
    vector.reset(seed=21)
    plants = []
    for i in range(n):
        single = MecanumTrackEnv("randomized_s2r")
        single.reset(seed=21 + i)
        plants.append(single.sim.batch.plant[0].copy())
        np.testing.assert_array_equal(vector.sim.batch.plant[i], plants[-1])
    effects = np.array(plants)[:, layout.P_TIME_CONSTANT : layout.P_ENCODER_COUNTS + 1]
    assert len({tuple(row) for row in effects}) == n  # each seed draws other effects
    lo = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 512])
    hi = np.array([0.05, 0.0, 3.0, 2.0, 2.0, 4096])
    assert np.all((effects >= lo) & (effects <= hi))
    assert np.all(effects[:, 3:5] == np.round(effects[:, 3:5]))  # whole periods


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"actuator": {"delay": -0.01}}, "actuator.delay must be >= 0"),
        ({"actuator": {"delay": 0.015}}, r"actuator.delay must be a whole number of control periods"),
        ({"actuator": {"delay": [0.0, 0.025]}}, r"actuator.delay must be a whole number"),
        ({"actuator": {"time_constant": -0.02}}, "actuator.time_constant must be >= 0"),
        ({"actuator": {"time_constant": "fast"}}, "actuator.time_constant must be a real number"),
        ({"actuator": {"coulomb_friction": -1.0}}, "actuator.coulomb_friction must be >= 0"),
        ({"actuator": {"no_load_speed": 0.0}}, "actuator.no_load_speed must be > 0"),
        (
            {"actuator": {"no_load_speed": -5.0}},
            "actuator.no_load_speed must be >= 0|no_load_speed must be > 0",
        ),
        ({"actuator": {"delay": float("inf")}}, "actuator.delay must be finite"),
        ({"actuator": {"backlash": 0.1}}, r"unknown actuator field.*backlash"),
        ({"sensors": {"latency": -0.01}}, "sensors.latency must be >= 0"),
        ({"sensors": {"latency": 0.005}}, "sensors.latency must be a whole number of control periods"),
        ({"sensors": {"encoder_counts": -512}}, "sensors.encoder_counts must be >= 0"),
        ({"sensors": {"encoder_counts": 0}}, "sensors.encoder_counts must be > 0"),
        ({"sensors": {"encoder_counts": "many"}}, "sensors.encoder_counts must be a real number"),
        ({"sensors": "noisy"}, "sensors must be a mapping"),
    ],
)
def test_bad_effects_raise_a_value_error_naming_the_field(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        MecanumTrackEnv(**kwargs)


def test_the_stability_check_covers_the_lag_and_names_the_largest_step() -> None:
    with pytest.raises(ValueError, match=r"1 / time_constant.*below 0.005\d* s \(physics_substeps >= 2\)"):
        MecanumTrackEnv(actuator={"time_constant": 0.002})
    MecanumTrackEnv(actuator={"time_constant": 0.002}, physics_substeps=2).reset(seed=0)
    with pytest.raises(ValueError, match="arbitrarily close to 0"):
        MecanumTrackEnv(actuator={"time_constant": [0.0, 0.05]})
    with pytest.raises(ValueError, match="torque-speed line"):
        MecanumTrackEnv(actuator={"no_load_speed": 0.3})
