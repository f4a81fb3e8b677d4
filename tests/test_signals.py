"""The compiled references and disturbances against plain numpy evaluations of the same objects.

One case per registered trajectory and disturbance kind (a new kind without a case here fails),
written from the formulas of the objects' docstrings, not from the kernel; and the kernel's error
path for a row of a kind that nothing encodes.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from mecanum_gym.envs.simulator import BatchSimulator, SimulationConfig
from mecanum_gym.physics import disturbances, layout
from mecanum_gym.physics.dynamics import derivative
from mecanum_gym.physics.trajectories import reference
from mecanum_gym.scenario.disturbances import DISTURBANCES, encode_disturbances, make_disturbances
from mecanum_gym.scenario.presets import make_scenario
from mecanum_gym.scenario.trajectories import TRAJECTORIES, evaluate_row, make_trajectory

TIMES = np.linspace(0.0, 37.0, 211)


def circle(t: np.ndarray) -> np.ndarray:
    a = 0.3 * t + 0.7
    return np.stack([1.0 + 2.5 * np.sin(a), -2.0 + 2.5 * np.cos(a)], axis=1)


def figure_eight(t: np.ndarray) -> np.ndarray:
    return np.stack([0.5 + 3.0 * np.sin(0.2 * t), 0.25 + 1.5 * np.sin(0.4 * t)], axis=1)


def square(t: np.ndarray) -> np.ndarray:
    side, speed = 3.0, 0.5
    corners = 1.5 * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]]) + np.array([0.2, 0.1])
    d = (speed * t) % (4 * side)
    edge = np.minimum(d // side, 3).astype(int)
    frac = (d - edge * side) / side
    return corners[edge] + frac[:, None] * (corners[edge + 1] - corners[edge])


def line(t: np.ndarray) -> np.ndarray:
    return np.stack([0.3 - 0.2 * t, -1.0 + 0.45 * t], axis=1)


CASES = {
    "circle": (
        {"radius": 2.5, "angular_speed": 0.3, "center_x": 1.0, "center_y": -2.0, "phase": 0.7},
        circle,
    ),
    "figure_eight": ({"size": 3.0, "angular_speed": 0.2, "center_x": 0.5, "center_y": 0.25}, figure_eight),
    "square": ({"side": 3.0, "speed": 0.5, "center_x": 0.2, "center_y": 0.1}, square),
    "line": ({"x0": 0.3, "y0": -1.0, "vx": -0.2, "vy": 0.45}, line),
    "random": ({"amplitude": 1.2, "center_x": 0.4, "center_y": -0.3}, None),
}


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_every_trajectory_kind_matches_a_numpy_evaluation(name: str) -> None:
    fields, expected = CASES[name]
    trajectory = make_trajectory({"name": name, "heading": -0.4, "heading_rate": 0.05, **fields})
    rng = np.random.default_rng(8)
    row = trajectory.encode(rng)
    pose, _, _ = evaluate_row(row, TIMES)
    if expected is None:  # the random curve: its drawn amplitudes, frequencies, phases, in draw order
        rng = np.random.default_rng(8)
        n = layout.RANDOM_HARMONICS
        xy = np.array([0.4, -0.3]) + np.zeros((TIMES.size, 2))
        for axis in range(2):
            amp = rng.uniform(1.2 / (2 * n), 1.2 / n, n)
            om = rng.uniform(0.1, 0.4, n)
            ph = rng.uniform(0.0, 2 * math.pi, n)
            xy[:, axis] += np.sum(amp * (np.sin(np.outer(TIMES, om) + ph) - np.sin(ph)), axis=1)
        expected_xy = xy
    else:
        expected_xy = expected(TIMES)
    np.testing.assert_allclose(pose[:, :2], expected_xy, atol=1e-12)
    np.testing.assert_allclose(pose[:, 2], -0.4 + 0.05 * TIMES, atol=1e-12)


DISTURBANCE_CASES = {
    "sine": (
        {
            "amplitude": 1.5,
            "angular_frequency": 2.0,
            "phase": 0.3,
            "start": 4.0,
            "end": 20.0,
            "wheels": [1, 3],
        },
        lambda t: 1.5 * np.sin(2.0 * t + 0.3) * ((t >= 4.0) & (t <= 20.0)),
    ),
    "step": (
        {"amplitude": -2.0, "start": 3.0, "end": 9.0, "wheels": [1, 3]},
        lambda t: -2.0 * ((t >= 3.0) & (t <= 9.0)),
    ),
    "impulse": (
        {"amplitude": 7.0, "time": 5.0, "duration": 2.5, "wheels": [1, 3]},
        lambda t: 7.0 * ((t >= 5.0) & (t <= 7.5)),
    ),
    "square_wave": (
        {
            "amplitude": 0.8,
            "angular_frequency": 1.3,
            "phase": 0.2,
            "start": 1.0,
            "end": 30.0,
            "wheels": [1, 3],
        },
        lambda t: 0.8 * np.where(np.sin(1.3 * t + 0.2) >= 0.0, 1.0, -1.0) * ((t >= 1.0) & (t <= 30.0)),
    ),
    "white_noise": ({"std": 0.7, "start": 2.0, "end": 25.0, "wheels": [1, 3]}, lambda t: 0.0 * t),
}


@pytest.mark.parametrize("name", sorted(DISTURBANCES))
def test_every_disturbance_kind_matches_a_numpy_evaluation(name: str) -> None:
    fields, expected = DISTURBANCE_CASES[name]
    table = encode_disturbances(make_disturbances({"name": name, **fields}), np.random.default_rng(0))
    out = np.empty(4)
    values = []
    for t in TIMES:
        disturbances.smooth_disturbance(table, t, t, out)
        values.append(out.copy())
    values = np.array(values)
    want = expected(TIMES)
    np.testing.assert_allclose(values[:, 0], want, atol=1e-12)
    np.testing.assert_allclose(values[:, 2], want, atol=1e-12)
    np.testing.assert_array_equal(values[:, [1, 3]], 0.0)
    # The white noise is the held part: std on the listed wheels inside its window, 0 elsewhere.
    dt = 0.01
    noise = np.array([_held(table, k * dt, k) for k in range(4000)])
    inside = (np.arange(4000) * dt >= 2.0) & (np.arange(4000) * dt < 25.0)
    if name == "white_noise":
        assert noise[inside][:, [0, 2]].std() == pytest.approx(0.7, rel=0.05)
        np.testing.assert_array_equal(noise[~inside], 0.0)
        np.testing.assert_array_equal(noise[:, [1, 3]], 0.0)
    else:
        np.testing.assert_array_equal(noise, 0.0)


def _held(table: np.ndarray, t: float, step: int) -> np.ndarray:
    out = np.empty(4)
    disturbances.held_noise(table, t, np.uint64(12345), np.int64(step), out)
    return out


def test_rows_of_an_unknown_kind_are_refused_by_the_kernel_and_the_simulator() -> None:
    row = make_trajectory("circle").encode(np.random.default_rng(0))
    row[0] = 17.0
    with pytest.raises(ValueError, match="unknown trajectory kind"):
        reference(row, 1.0, np.empty(9))
    table = encode_disturbances(make_disturbances("paper"), np.random.default_rng(0))
    table[0, 0] = 9.0
    with pytest.raises(ValueError, match="unknown disturbance kind"):
        disturbances.smooth_disturbance(table, 12.0, 12.0, np.empty(4))
    plant = np.zeros(layout.PLANT_COLS)
    plant[layout.P_DYNAMICS] = 5.0
    with pytest.raises(ValueError, match="unknown dynamics model"):
        derivative(
            0.0, np.zeros(layout.STATE_SIZE), np.zeros(layout.INPUT_SIZE), plant, np.empty(layout.STATE_SIZE)
        )
    scenario = make_scenario("paper")
    sim = BatchSimulator(scenario, SimulationConfig(), 1)
    good = scenario.draw(np.random.default_rng(0))
    for bad, what in (
        (replace(good, trajectory=row), "trajectory"),
        (replace(good, disturbances=table), "disturbance"),
    ):
        with pytest.raises(ValueError, match=f"{what} row of unknown kind"):
            sim.load([0], [bad])
