"""At their default beliefs the controllers give the actions they gave before the beliefs existed.

``tests/data/controller_actions.npz`` holds, for each controller and option set of :data:`CASES`,
closed-loop observations and the actions the controllers gave on them, recorded with the
controllers of commit 40372c2 (before the belief options and the predictor). The test replays
the observations open loop (so that no difference of the env's rounding on another machine can
grow) and compares the actions: bit for bit with ``MECANUM_EXACT_TRACES=1`` (on the machine that
recorded them), else to within two float32 ulps of the action, a bound far below what any change
of a law gives.

``python tests/test_default_actions.py`` records them again (only from a commit whose controllers
are known to be right).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import baselines
from mecanum_gym.envs.vector_env import MecanumTrackVectorEnv

ACTIONS = Path(__file__).parent / "data" / "controller_actions.npz"
EXACT = os.environ.get("MECANUM_EXACT_TRACES", "") == "1"

#: (label, controller, options): the defaults and one variant of each controller's other paths.
CASES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("pid", "pid", {}),
    ("pid_feedforward", "pid", {"feedforward": True, "kd": 0.02}),
    ("smc", "smc", {}),
    ("smc_sat", "smc", {"switching": "sat", "anti_windup": False}),
    ("nnasmc", "nnasmc", {}),
    ("nnasmc_full", "nnasmc", {"learn": "full", "acceleration_input": False}),
)
#: (scenario, seeds, steps): the paper's start transient (saturated torques) and three s2r robots.
RUNS: tuple[tuple[str, tuple[int, ...], int], ...] = (
    ("paper", (0,), 400),
    ("randomized_s2r", (1, 2, 3), 200),
)
#: The step at which the second row's memory is cleared in the runs with more than one robot.
CLEAR_AT = 120


def closed_loop(
    name: str, options: dict[str, Any], scenario: str, seeds: tuple[int, ...], steps: int
) -> dict:
    """Observations, episode starts and actions of a closed-loop run of the vector env."""
    env = MecanumTrackVectorEnv(num_envs=len(seeds), scenario=scenario)
    policy = baselines.make(name, env, **options)
    obs, _ = env.reset(seed=list(seeds))
    observations, starts, actions = [], [], []
    for step in range(steps):
        start = np.full(len(seeds), step == 0)
        if step == CLEAR_AT and len(seeds) > 1:
            start[1] = True
        action, _ = policy.predict(obs, episode_start=start)
        observations.append(obs.copy())
        starts.append(start)
        actions.append(action)
        obs, *_ = env.step(action)
    env.close()
    return {"obs": np.array(observations), "starts": np.array(starts), "actions": np.array(actions)}


def record() -> None:
    """Write :data:`ACTIONS` from the installed controllers."""
    arrays = {}
    for label, name, options in CASES:
        for scenario, seeds, steps in RUNS:
            for key, value in closed_loop(name, options, scenario, seeds, steps).items():
                arrays[f"{label}/{scenario}/{key}"] = value
    np.savez_compressed(ACTIONS, **arrays)


@pytest.fixture(scope="module")
def recorded() -> dict[str, np.ndarray]:
    with np.load(ACTIONS) as data:
        return {key: data[key] for key in data.files}


@pytest.mark.parametrize(("scenario", "seeds", "steps"), RUNS)
@pytest.mark.parametrize(("label", "name", "options"), CASES)
def test_default_beliefs_keep_the_recorded_actions(
    recorded: dict[str, np.ndarray],
    label: str,
    name: str,
    options: dict[str, Any],
    scenario: str,
    seeds: tuple[int, ...],
    steps: int,
) -> None:
    obs, starts = recorded[f"{label}/{scenario}/obs"], recorded[f"{label}/{scenario}/starts"]
    expected = recorded[f"{label}/{scenario}/actions"]
    env = MecanumTrackVectorEnv(num_envs=len(seeds), scenario=scenario)
    for beliefs in ({}, {"model_delay": 0.0, "model_latency": 0.0}):
        policy = baselines.make(name, env, **options, **beliefs)
        actions = np.array([policy.predict(o, episode_start=s)[0] for o, s in zip(obs, starts, strict=True)])
        if EXACT:
            np.testing.assert_array_equal(actions, expected)
        else:
            np.testing.assert_allclose(actions, expected, rtol=0.0, atol=2.0 * np.finfo(np.float32).eps)
    env.close()


if __name__ == "__main__":
    sys.exit(record())
