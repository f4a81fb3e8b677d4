"""A scenario of your own as a YAML file on top of a preset, checked, and evaluated.

python examples/custom_scenario.py --seeds 10
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import yaml

import baselines
from mecanum_gym import evaluate, make_scenario

#: A heavier robot with a lagging, delayed drive, pushed by a step torque on two wheels.
SCENARIO = """
base: paper
uncertainty: {mass: [1.2, 1.5], yaw_inertia: [1.2, 1.5]}
actuator: {delay: 0.01, time_constant: 0.02}
disturbances:
  - {name: step, amplitude: 3.0, start: 12.0, end: 18.0, wheels: [1, 2]}
initial_offset_range: [0.05, 0.05, 0.02]
description: heavier robot, delayed drive, a step torque on wheels 1 and 2
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=10, help="episodes per controller")
    parser.add_argument("--duration", type=float, default=None, help="episode length, s")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "heavy_delayed.yaml"
        path.write_text(SCENARIO)  # mecanum-eval --scenario PATH takes the same file
        scenario = make_scenario(yaml.safe_load(path.read_text()))
    print(f"scenario: {scenario.description}; torque limit {scenario.torque_limit:g} N m")

    overrides = {} if args.duration is None else {"duration": args.duration}
    for name in baselines.CONTROLLERS:
        result = evaluate(lambda env, n=name: baselines.make(n, env), scenario, range(args.seeds), overrides)
        rmse = result.summary["settled_rmse"]
        print(f"{name:7} settled RMSE {rmse['mean'] * 1e3:.3f} +- {rmse['ci95'] * 1e3:.3f} mm")


if __name__ == "__main__":
    main()
