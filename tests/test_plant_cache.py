"""Episode starts: the plant rows a batch keeps and writes are those of each draw, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from mecanum_gym.envs.simulator import BODY_MODELS, BatchSimulator, SimulationConfig
from mecanum_gym.physics.layout import P_DYNAMICS, P_FRICTION, P_MINV
from mecanum_gym.scenario.plant import encode_body, encode_plant
from mecanum_gym.scenario.presets import make_scenario
from mecanum_gym.scenario.robot import RobotParams
from mecanum_gym.scenario.scenarios import EpisodeDraw, Scenario

PRESETS = ["paper", "randomized", "slippery", "paper_s2r", "randomized_s2r", "randomized_s2r_slip"]


def encoded_row(scenario: Scenario, config: SimulationConfig, draw: EpisodeDraw) -> np.ndarray:
    """The plant row of ``draw`` made afresh, as one episode start made it before rows were kept."""
    row = encode_plant(draw.robot, draw.actuator, draw.sensors, scenario.torque_limit, config.control_period)
    row[P_DYNAMICS] = BODY_MODELS[scenario.body_model]
    encode_body(draw.robot, row, *(draw.traction or ()))
    return row


def load_and_compare(sim: BatchSimulator, rows: list[int], draws: list[EpisodeDraw]) -> None:
    sim.load(rows, draws)
    for i, draw in zip(rows, draws, strict=True):
        expected = encoded_row(sim.scenario, sim.config, draw)
        assert sim.batch.plant[i].tobytes() == expected.tobytes(), f"row {i}"
        assert sim.robots[i] is draw.robot
        np.testing.assert_array_equal(sim.batch.state[i, 4:7], draw.initial_pose)


@pytest.mark.parametrize("name", PRESETS)
@pytest.mark.parametrize("seed", [0, 3])
def test_each_row_is_encode_plant_and_encode_body_of_its_draw(name: str, seed: int) -> None:
    scenario, config = make_scenario(name), SimulationConfig()
    sim = BatchSimulator(scenario, config, 8)
    rng = np.random.default_rng(seed)
    for rows in ([0, 1, 2, 3, 4, 5, 6, 7], [5, 2], [7], [0, 3, 6, 1, 4]):
        load_and_compare(sim, rows, [scenario.draw(rng) for _ in rows])
    # a preset that repeats its robot encodes its row once (a floor drawn per episode is written
    # per episode), the others once per episode
    assert len(sim._plant_rows) == (1 if name in ("paper", "paper_s2r", "slippery") else 16)


def test_a_kept_row_never_serves_another_plant() -> None:
    scenario, config = make_scenario("paper"), SimulationConfig()
    sim = BatchSimulator(scenario, config, 3)
    rng = np.random.default_rng(1)
    load_and_compare(sim, [0, 1, 2], [scenario.draw(rng) for _ in range(3)])
    paper_row = sim.batch.plant[0].copy()
    # a true robot given at reset gets its own row, and the drawn one its own again after it
    heavy = scenario.draw(rng, {"robot": {"mass": 130.0}})
    load_and_compare(sim, [1], [heavy])
    assert not np.array_equal(sim.batch.plant[1], paper_row)
    load_and_compare(sim, [1, 2], [scenario.draw(rng), heavy])
    assert sim.batch.plant[1].tobytes() == paper_row.tobytes()
    # values that compare equal as floats but differ in their bits get rows of their own
    frictionless = make_scenario("paper", robot=RobotParams(friction=0.0))
    sim = BatchSimulator(frictionless, config, 2)
    plus = frictionless.draw(rng)
    minus = frictionless.draw(rng, {"robot": {"friction": -0.0}})
    assert plus.robot == minus.robot
    load_and_compare(sim, [0, 1], [plus, minus])
    assert np.signbit(sim.batch.plant[[0, 1], P_FRICTION]).tolist() == [False, True]


def test_a_robot_given_at_reset_is_still_checked_and_a_refused_start_changes_no_row() -> None:
    scenario, config = make_scenario("paper"), SimulationConfig()
    sim = BatchSimulator(scenario, config, 2)
    rng = np.random.default_rng(2)
    sim.load([0, 1], [scenario.draw(rng), scenario.draw(rng)])
    before = {name: getattr(sim.batch, name).copy() for name in ("plant", "state", "traj", "keys")}
    feather = scenario.draw(rng, {"robot": {"wheel_inertia": 1e-4}})
    with pytest.raises(ValueError, match="cannot be integrated stably: the fastest wheel mode decays"):
        sim.load([0, 1], [scenario.draw(rng), feather])
    with pytest.raises(ValueError, match="cannot be integrated stably"):  # not kept by the first refusal
        sim.load([1], [feather])
    for name, values in before.items():
        np.testing.assert_array_equal(getattr(sim.batch, name), values, err_msg=name)
    with pytest.raises(ValueError, match="1 rows but 2 episode draws"):
        sim.load([0], [scenario.draw(rng), scenario.draw(rng)])


def test_the_kept_rows_are_bounded() -> None:
    scenario = make_scenario("randomized")
    sim = BatchSimulator(scenario, SimulationConfig(), 4)
    rng = np.random.default_rng(0)
    for _ in range(30):
        load_and_compare(sim, [0, 1, 2, 3], [scenario.draw(rng) for _ in range(4)])
    assert len(sim._plant_rows) == sim._plant_rows.size
    assert np.all(np.isfinite(sim.batch.plant[:, P_MINV : P_MINV + 16]))
