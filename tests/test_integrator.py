"""The integrator against physics: power balance, exact solutions, order of convergence."""

import numpy as np
import pytest
from conftest import closed_loop_poses
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from mecanum_gym.envs.env import MecanumTrackEnv
from mecanum_gym.envs.simulator import BatchSimulator, SimulationConfig
from mecanum_gym.physics.layout import S_POSE
from mecanum_gym.scenario.presets import make_scenario
from mecanum_gym.scenario.robot import RobotParams, forward_kinematics_matrix, inertia_matrix, kinetic_energy

#: Wheel speeds and pose, the state of the rigid robot.
RIGID = S_POSE + 3


def coasting_simulator(control_period: float, robot: RobotParams) -> BatchSimulator:
    """A robot spinning its wheels at t = 0 with no torque and no disturbance."""
    scenario = make_scenario("nominal", robot=robot, duration=2.0)
    sim = BatchSimulator(scenario, SimulationConfig(control_period=control_period), 1)
    sim.load([0], [scenario.draw(np.random.default_rng(0))])
    sim.state[0, :4] = [12.0, -3.0, 7.0, 1.0]
    return sim


def test_coasting_energy_never_rises_and_decays_as_friction_dissipates() -> None:
    robot = RobotParams()
    sim = coasting_simulator(0.001, robot)
    zero = np.zeros((1, 4))
    energy, dissipation = [kinetic_energy(robot, sim.state[0, :4])], [np.sum(sim.state[0, :4] ** 2)]
    for _ in range(2000):
        sim.step(zero)
        energy.append(kinetic_energy(robot, sim.state[0, :4]))
        dissipation.append(np.sum(sim.state[0, :4] ** 2))
    energy, dissipation = np.array(energy), np.array(dissipation)
    assert np.all(np.diff(energy) < 0.0)
    # dE/dt = -D sum(qdot^2): compare each step's energy loss with the trapezoid of the power.
    lost = -np.diff(energy)
    dissipated = robot.friction * 0.001 * 0.5 * (dissipation[1:] + dissipation[:-1])
    np.testing.assert_allclose(lost, dissipated, rtol=1e-5)
    assert energy[-1] < 0.5 * energy[0]


def test_coasting_wheel_speeds_match_the_matrix_exponential() -> None:
    robot = RobotParams(friction=2.0)
    sim = coasting_simulator(0.001, robot)
    qdot0 = sim.state[0, :4].copy()
    for _ in range(300):
        sim.step(np.zeros((1, 4)))
    exact = expm(-np.linalg.inv(inertia_matrix(robot)) * robot.friction * 0.3) @ qdot0
    # RK4's local error on the fastest mode is (h lambda)^5 / 120 ~ 1e-8 of it per step.
    np.testing.assert_allclose(sim.state[0, :4], exact, rtol=1e-8)


def test_constant_torque_agrees_with_an_adaptive_solver() -> None:
    """The same equations solved by scipy's RK45 at tight tolerance, written independently."""
    robot = RobotParams()
    scenario = make_scenario("nominal", duration=3.0, initial_offset=(0.0, 0.0, 0.4))
    sim = BatchSimulator(scenario, SimulationConfig(control_period=0.01), 1)
    sim.load([0], [scenario.draw(np.random.default_rng(0))])
    torque = np.array([3.0, -1.0, 2.0, 4.0])
    y0 = sim.state[0, :RIGID].copy()
    np.testing.assert_allclose(y0, [0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.4])
    for _ in range(300):
        sim.step((torque / scenario.torque_limit)[None])
    m, f = inertia_matrix(robot), forward_kinematics_matrix(robot)

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        qdot, phi = y[:4], y[6]
        v = f @ qdot
        return np.concatenate(
            [np.linalg.solve(m, torque - robot.friction * qdot),
             [np.cos(phi) * v[0] - np.sin(phi) * v[1], np.sin(phi) * v[0] + np.cos(phi) * v[1], v[2]]]
        )  # fmt: skip

    exact = solve_ivp(rhs, (0.0, 3.0), y0, rtol=1e-12, atol=1e-12).y[:, -1]
    np.testing.assert_allclose(sim.state[0, :RIGID], exact, rtol=1e-8, atol=1e-9)


def smooth_run(substeps: int) -> np.ndarray:
    """A coarse control period with a smooth disturbance, so the integration error is visible."""
    env = MecanumTrackEnv(
        "nominal",
        disturbances=[{"name": "sine", "amplitude": 3.0, "angular_frequency": 2.0}],
        torque_limit=30.0,
        control_period=0.1,
        physics_substeps=substeps,
        duration=5.0,
        error_bound=1000.0,  # the open-loop robot drifts: keep its episode running
    )
    env.reset(seed=0)
    states = []
    for k in range(50):
        t = 0.1 * k
        action = 0.2 * np.array([np.sin(t), np.cos(2 * t), np.sin(0.5 * t + 1), -np.cos(t)])
        env.step(action.astype(np.float32))
        states.append(env.unwrapped.sim.state[0, :RIGID].copy())
    return np.array(states)


def test_rk4_converges_at_fourth_order() -> None:
    reference = smooth_run(256)
    errors = np.array([np.abs(smooth_run(n) - reference).max() for n in (2, 4, 8, 16)])
    ratios = errors[:-1] / errors[1:]
    assert errors[-1] > 1e-11  # still far above round-off, so the ratios mean something
    # Halving the step divides the error by 2^4 once the step is in the asymptotic range.
    assert np.all(np.diff(ratios) < 0.0), ratios
    assert 14.0 < ratios[-1] < 18.0, (errors, ratios)


@pytest.mark.parametrize("scenario", ["paper", "randomized"])
@pytest.mark.slow
def test_default_step_is_within_a_micrometre_of_a_fine_step_solution(scenario: str) -> None:
    """A whole episode in closed loop: default physics step vs 1e-5 s, same equations."""
    coarse = closed_loop_poses(MecanumTrackEnv(scenario))
    fine = closed_loop_poses(MecanumTrackEnv(scenario, physics_substeps=1000))
    assert coarse.shape == fine.shape == (3001, 3)
    assert np.abs(coarse[:, :2] - fine[:, :2]).max() < 1e-6
    assert np.abs(coarse[:, 2] - fine[:, 2]).max() < 1e-6
