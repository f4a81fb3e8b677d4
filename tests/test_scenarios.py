"""Trajectories, disturbances, uncertainty and presets: analytic derivatives, draws, plain data."""

import math

import numpy as np
import pytest
import yaml

from mecanum_gym.envs.env import MecanumTrackEnv
from mecanum_gym.physics import disturbances
from mecanum_gym.scenario import presets as presets_module
from mecanum_gym.scenario.actuator import Actuator
from mecanum_gym.scenario.disturbances import make_disturbances, paper_disturbance
from mecanum_gym.scenario.presets import PRESETS, make_scenario
from mecanum_gym.scenario.robot import RobotParams
from mecanum_gym.scenario.sensors import Sensors
from mecanum_gym.scenario.trajectories import TRAJECTORIES, evaluate_row, make_trajectory
from mecanum_gym.scenario.uncertainty import ParameterUncertainty


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_analytic_velocity_and_acceleration_match_finite_differences(name: str) -> None:
    trajectory = make_trajectory({"name": name, "heading": 0.3, "heading_rate": 0.1})
    row = trajectory.encode(np.random.default_rng(4))
    times = np.linspace(0.3, 40.0, 400)
    if name == "square":  # keep away from the corners, where the velocity jumps
        side, speed = trajectory.side, trajectory.speed
        corners = side / speed * np.arange(1, 5)
        _, before, _ = evaluate_row(row, corners - 1e-3)
        _, after, _ = evaluate_row(row, corners + 1e-3)
        np.testing.assert_allclose(np.linalg.norm(after[:, :2] - before[:, :2], axis=1), math.sqrt(2) * speed)
        times = times[np.abs(((times * speed) % side) - side / 2) < 0.45 * side]
    h = 1e-5
    pose, vel, acc = evaluate_row(row, times)
    plus, vel_plus, _ = evaluate_row(row, times + h)
    minus, vel_minus, _ = evaluate_row(row, times - h)
    np.testing.assert_allclose(vel, (plus - minus) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(acc, (vel_plus - vel_minus) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(pose[:, 2], 0.3 + 0.1 * times)


def test_paper_circle_is_the_papers_reference() -> None:
    times = np.linspace(0, 30, 31)
    pose, _, _ = make_trajectory("circle").evaluate(times)
    np.testing.assert_allclose(pose[:, 0], 2 * np.sin(0.25 * times), atol=1e-15)
    np.testing.assert_allclose(pose[:, 1], 2 * np.cos(0.25 * times), atol=1e-15)
    np.testing.assert_allclose(pose[:, 2], 0.0)


def test_square_visits_its_corners_at_constant_speed() -> None:
    pose, vel, _ = make_trajectory({"name": "square", "side": 2.0, "speed": 0.5}).evaluate(
        [0, 4, 8, 12, 16, 2]
    )
    np.testing.assert_allclose(pose[:5, :2], [[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]], atol=1e-12)
    np.testing.assert_allclose(np.hypot(vel[:, 0], vel[:, 1]), 0.5)


def test_random_curves_start_at_the_centre_and_stay_within_twice_their_amplitude() -> None:
    trajectory = make_trajectory({"name": "random", "amplitude": 1.5, "max_angular_speed": 0.4})
    times = np.linspace(0, 60, 2000)
    for seed in range(20):
        row = trajectory.encode(np.random.default_rng(seed))
        pose, vel, _ = evaluate_row(row, times)
        np.testing.assert_allclose(pose[0, :2], 0.0, atol=1e-15)
        assert np.abs(pose[:, :2]).max() <= 2 * 1.5  # each axis: sum of |a_k| (s - s0) <= 2 amplitude
        assert np.hypot(vel[:, 0], vel[:, 1]).max() <= math.sqrt(2) * 1.5 * 0.4
    rows = [trajectory.encode(np.random.default_rng(s)) for s in (0, 1)]
    assert not np.array_equal(rows[0], rows[1])


def disturbance_at(spec: object, t: float) -> np.ndarray:
    table = np.stack([d.encode(np.random.default_rng(0)) for d in make_disturbances(spec)])
    out = np.empty(4)
    disturbances.smooth_disturbance(table, t, t, out)
    return out


def test_disturbance_values() -> None:
    assert disturbance_at("paper", 9.99).tolist() == [0.0] * 4
    np.testing.assert_allclose(disturbance_at("paper", 12.0), 2 * np.sin(12.0))
    assert disturbance_at("paper", 16.01).tolist() == [0.0] * 4
    np.testing.assert_allclose(
        disturbance_at({"name": "step", "amplitude": 1.5, "start": 2.0, "wheels": [2, 4]}, 3.0),
        [0, 1.5, 0, 1.5],
    )
    impulse = {"name": "impulse", "amplitude": 10.0, "time": 1.0, "duration": 0.1}
    assert disturbance_at(impulse, 1.05)[0] == 10.0 and disturbance_at(impulse, 1.2)[0] == 0.0
    square = {"name": "square_wave", "amplitude": 2.0, "angular_frequency": 1.0}
    assert disturbance_at(square, 1.0)[0] == 2.0 and disturbance_at(square, 4.0)[0] == -2.0
    both = ["paper", {"name": "step", "amplitude": 1.0, "start": 0.0}]
    np.testing.assert_allclose(disturbance_at(both, 12.0), 2 * np.sin(12.0) + 1.0)
    assert paper_disturbance().wheels == (1, 2, 3, 4)


def test_square_wave_jumps_are_found_inside_a_step() -> None:
    table = np.stack([d.encode(np.random.default_rng(0)) for d in make_disturbances(
        [{"name": "square_wave", "angular_frequency": 2.0, "phase": 0.5}, {"name": "step", "start": 0.37}]
    )])  # fmt: skip
    assert disturbances.next_edge(table, 0.3, 0.4) == 0.37
    zero = (math.pi - 0.5) / 2.0
    assert disturbances.next_edge(table, 1.2, 1.4) == pytest.approx(zero)
    assert disturbances.next_edge(table, 0.5, 0.6) == 0.6


def test_white_noise_has_the_requested_spread_and_is_held_per_step() -> None:
    env = MecanumTrackEnv(
        "nominal", disturbances=[{"name": "white_noise", "std": 0.5}], duration=40.0, error_bound=1000.0
    )  # the error bound keeps the drifting robot's episode running
    env.reset(seed=0)
    samples = [env.step(np.zeros(4, dtype=np.float32))[4]["disturbance"] for _ in range(4000)]
    samples = np.array(samples)
    assert samples.std() == pytest.approx(0.5, rel=0.05)
    assert abs(samples.mean()) < 0.05
    assert abs(np.corrcoef(samples[:-1, 0], samples[1:, 0])[0, 1]) < 0.05
    assert abs(np.corrcoef(samples[:, 0], samples[:, 1])[0, 1]) < 0.05


def test_uncertainty_draws_stay_in_their_ranges_and_fixed_factors_apply() -> None:
    uncertainty = ParameterUncertainty(mass=(0.8, 1.6), friction=3.0)
    nominal = PRESETS["paper"].robot
    robots = [uncertainty.sample(nominal, np.random.default_rng(s)) for s in range(200)]
    masses = np.array([r.mass for r in robots])
    assert masses.min() >= 0.8 * 98 and masses.max() <= 1.6 * 98 and masses.std() > 10
    assert all(r.friction == pytest.approx(1.2) for r in robots)
    assert len(uncertainty.corners(nominal)) == 2


def test_fixed_parts_of_a_draw_draw_nothing_and_are_not_rebuilt() -> None:
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    nominal = RobotParams()
    assert ParameterUncertainty().sample(nominal, rng) is nominal
    actuator, sensors = Actuator(delay=0.01, time_constant=0.03), Sensors(encoder_counts=2048.0)
    assert actuator.sample(rng) is actuator and sensors.sample(rng) is sensors
    assert ParameterUncertainty(mass=1.5).sample(nominal, rng) == nominal.replace(mass=147.0)
    assert rng.bit_generator.state == state
    # ranges are drawn in field order
    twin = np.random.default_rng(0)
    drawn = ParameterUncertainty(mass=(1.0, 2.0), friction=(0.5, 1.0)).sample(nominal, rng)
    assert drawn.mass == 98.0 * twin.uniform(1.0, 2.0) and drawn.friction == 0.4 * twin.uniform(0.5, 1.0)
    assert Actuator(time_constant=(0.01, 0.05)).sample(rng).time_constant == twin.uniform(0.01, 0.05)


def test_controllers_never_see_the_true_plant() -> None:
    env = MecanumTrackEnv("heavy_payload")
    env.reset(seed=0)
    assert env.nominal_robot.mass == 98.0
    assert 1.3 * 98.0 <= env.sim.robots[0].mass <= 1.7 * 98.0


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_presets_round_trip_through_yaml(name: str) -> None:
    scenario = PRESETS[name]
    text = yaml.safe_dump(scenario.to_dict())
    again = make_scenario(yaml.safe_load(text))
    assert again == scenario
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    a, b = scenario.draw(rng_a), again.draw(rng_b)
    np.testing.assert_array_equal(a.trajectory, b.trajectory)
    np.testing.assert_array_equal(a.disturbances, b.disturbances)
    assert a.robot == b.robot


def test_presets_are_the_documented_ones() -> None:
    documented = [
        line.split()[0].strip("`") for line in presets_module.__doc__.splitlines() if line.startswith("``")
    ]
    assert documented == list(PRESETS)
    paper = PRESETS["paper"]
    assert (paper.duration, paper.torque_limit, paper.initial_offset) == (30.0, 30.0, (0.0, -1.0, 0.0))
    assert PRESETS["nominal"].disturbances == () and PRESETS["nominal"].torque_limit == 1000.0


def test_keyword_overrides_of_gym_make() -> None:
    env = MecanumTrackEnv(
        "paper", trajectory={"name": "circle", "radius": 3.0}, uncertainty={"mass": [1.0, 2.0]}
    )
    _, info = env.reset(seed=0)
    np.testing.assert_allclose(info["reference"], [0.0, 3.0, 0.0])
    assert 98.0 <= env.sim.robots[0].mass <= 196.0
