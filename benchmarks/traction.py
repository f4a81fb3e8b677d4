"""The slip model: its integrator's accuracy and cost against its tolerance, and the vector env's speed.

``python -m benchmarks.traction [--quick]`` prints both; ``python -m benchmarks.run_all --only
traction`` runs the same as a section.

Accuracy: one robot on the ``slippery`` floor (friction coefficient 0.4) driven for 2 s by held
random torques of up to the torque limit (30 N m, three times what the floor can take: the
wheels slide, stick and reverse every control period, the hardest case), solved at each
``slip_tolerance`` and compared with the same equations solved at ``slip_tolerance = 1e-10``.
Cost is the wall time per control step of that loop, beside the rigid ``newton_euler`` robot's.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.env_throughput import compare_scenarios
from benchmarks.timing import Report
from mecanum_gym import layout
from mecanum_gym.scenarios import make_scenario
from mecanum_gym.simulator import BatchSimulator, SimulationConfig

TOLERANCES = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)
REFERENCE_TOLERANCE = 1e-10


def open_loop(tolerance: float, actions: np.ndarray, **scenario: object) -> tuple[np.ndarray, float]:
    """The states after each action and the wall time per step, s."""
    sc = make_scenario("slippery", **scenario)
    sim = BatchSimulator(sc, SimulationConfig(slip_tolerance=tolerance), 1)
    sim.load([0], [sc.draw(np.random.default_rng(0))])
    sim.step(np.zeros((1, 4)))  # compiles
    sim.load([0], [sc.draw(np.random.default_rng(0))])
    states = []
    start = time.perf_counter()
    for a in actions:
        sim.step(a[None])
        states.append(sim.state[0].copy())
    return np.array(states), (time.perf_counter() - start) / len(actions)


def integrator_accuracy(report: Report, steps: int = 200) -> None:
    """Position and wheel-speed errors and cost of adaptive ROS2 at each tolerance."""
    actions = np.random.default_rng(1).uniform(-1.0, 1.0, (steps, 4))
    floor = {"traction": {"friction_coefficient": 0.4}}
    reference, _ = open_loop(REFERENCE_TOLERANCE, actions, **floor)
    _, rigid_cost = open_loop(1e-5, actions, dynamics="newton_euler", traction=None)
    pose = slice(layout.S_POSE, layout.S_POSE + 2)
    wheels = slice(layout.S_WHEEL_SPEED, layout.S_WHEEL_SPEED + 4)
    report.line("newton_euler (rigid, RK4), time per step", f"{rigid_cost * 1e6:.1f} us")
    for tol in TOLERANCES:
        states, cost = open_loop(tol, actions, **floor)
        position = np.hypot(*(states[:, pose] - reference[:, pose]).T).max()
        speed = np.abs(states[:, wheels] - reference[:, wheels]).max()
        report.line(
            f"slip_tolerance {tol:.0e}",
            f"max position error {position * 1e3:.4f} mm, max wheel-speed error {speed:.2e} rad/s, "
            f"{cost * 1e6:.1f} us/step ({cost / rigid_cost:.1f}x rigid)",
        )


def traction_vs_rigid(report: Report, num_envs: int, repeats: int, seconds: float) -> None:
    """The native vector env on ``slippery`` against ``paper`` (pre-drawn random actions)."""
    _, slip, _ = compare_scenarios(report, num_envs, repeats, seconds, "paper", "slippery", "slip model")
    report.check(
        f"slippery at N = {num_envs} >= 0.5M env-steps/s", f"{slip.median / 1e6:.2f}M/s", slip.median >= 5e5
    )


def traction(report: Report, num_envs: int, repeats: int, seconds: float) -> None:
    """Both sections."""
    integrator_accuracy(report)
    traction_vs_rigid(report, num_envs, repeats, seconds)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="N = 1024 and fewer repetitions")
    args = parser.parse_args(argv)
    report = Report()
    with report.section("Slip model: adaptive ROS2 and the vector env"):
        if args.quick:
            traction(report, 1024, 3, 0.1)
        else:
            traction(report, 16384, 5, 0.3)
    report.summary([])


if __name__ == "__main__":
    main()
