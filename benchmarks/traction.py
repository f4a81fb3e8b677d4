"""The slip model: its integrator's accuracy and cost against its step count, and the vector env's speed.

``mecanum-benchmarks-traction [--quick]`` prints both; ``mecanum-benchmarks --only
traction`` runs the same as a section.

Accuracy, against the same equations with :data:`REFERENCE_SUBSTEPS` steps per control period
(0.0098 ms, a fine-step solution of the second-order method):

- open loop, the hardest case: one robot on the ``slippery`` floor (friction coefficient 0.4)
  driven for 2 s by held random torques of up to the torque limit (30 N m, three times what the
  floor can take: the wheels slide, stick and reverse every control period);
- closed loop: the ``slippery`` episode of seed 0 under PID (30 s; it slides at the start and
  recovers). SMC and NNASMC are left out: on this floor they keep the wheels in a slip limit
  cycle whose phase any change of the integration moves.

Cost is the wall time per control step of the open loop, beside the rigid ``newton_euler``
robot's (RK4, one step per period); the default count is marked. The vector env's section
compares ``slippery`` with ``paper`` at the same N, interleaved.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import baselines
from benchmarks.env_throughput import compare_scenarios
from benchmarks.timing import Report
from mecanum_gym.envs.simulator import BatchSimulator, SimulationConfig
from mecanum_gym.evaluation.episodes import evaluate
from mecanum_gym.physics import layout
from mecanum_gym.scenario.presets import make_scenario
from train.cli import summary

SUBSTEPS = (1, 2, 3, 4, 8, 16)
REFERENCE_SUBSTEPS = 1024
POSE = slice(layout.S_POSE, layout.S_POSE + 2)
WHEELS = slice(layout.S_WHEEL_SPEED, layout.S_WHEEL_SPEED + 4)


def open_loop(substeps: int, actions: np.ndarray, **scenario: object) -> tuple[np.ndarray, float]:
    """The states after each action and the wall time per step, s."""
    sc = make_scenario("slippery", **scenario)
    sim = BatchSimulator(sc, SimulationConfig(slip_substeps=substeps), 1)
    sim.load([0], [sc.draw(np.random.default_rng(0))])
    sim.step(np.zeros((1, 4)))  # compiles
    sim.load([0], [sc.draw(np.random.default_rng(0))])
    states = []
    start = time.perf_counter()
    for a in actions:
        sim.step(a[None])
        states.append(sim.state[0].copy())
    return np.array(states), (time.perf_counter() - start) / len(actions)


def pid_episode(substeps: int) -> np.ndarray:
    """The poses of the ``slippery`` episode of seed 0 under PID."""
    factory = lambda env: baselines.make("pid", env)  # noqa: E731
    result = evaluate(factory, "slippery", [0], {"slip_substeps": substeps}, keep_records=True)
    return np.asarray(result.episode_records(0)["pose"])


def integrator_accuracy(report: Report, steps: int = 200) -> None:
    """Position and wheel-speed errors and cost of the slip model's midpoint steps at each count."""
    actions = np.random.default_rng(1).uniform(-1.0, 1.0, (steps, 4))
    floor = {"traction": {"friction_coefficient": 0.4}}
    reference, _ = open_loop(REFERENCE_SUBSTEPS, actions, **floor)
    closed_reference = pid_episode(REFERENCE_SUBSTEPS)
    _, rigid_cost = open_loop(1, actions, dynamics="newton_euler", traction=None)
    report.line("newton_euler (rigid, RK4), time per step", f"{rigid_cost * 1e6:.1f} us")
    for substeps in SUBSTEPS:
        states, cost = open_loop(substeps, actions, **floor)
        position = np.hypot(*(states[:, POSE] - reference[:, POSE]).T).max()
        speed = np.abs(states[:, WHEELS] - reference[:, WHEELS]).max()
        closed = pid_episode(substeps)
        closed_gap = np.hypot(*(closed[:, :2] - closed_reference[:, :2]).T).max()
        default = " (default)" if substeps == SimulationConfig.slip_substeps else ""
        report.line(
            f"slip_substeps {substeps}{default}",
            f"open loop: max position error {position * 1e3:.3f} mm, max wheel-speed error "
            f"{speed:.2e} rad/s, {cost * 1e6:.1f} us/step ({cost / rigid_cost:.1f}x rigid); "
            f"PID episode: max position error {closed_gap * 1e3:.3f} mm",
        )


def traction_vs_rigid(report: Report, num_envs: int, repeats: int, seconds: float) -> None:
    """The native vector env on ``slippery`` against ``paper`` (pre-drawn random actions)."""
    _, slip, _ = compare_scenarios(
        report, num_envs, repeats, seconds, rigid="paper", other="slippery", what="slip model"
    )
    if num_envs >= 16384:
        target = f"slippery at N = {num_envs} >= 0.5M env-steps/s"
        report.check(target, f"{slip.median / 1e6:.2f}M/s", slip.median >= 5e5)


def traction(report: Report, num_envs: int, repeats: int, seconds: float) -> None:
    """Both sections."""
    integrator_accuracy(report)
    traction_vs_rigid(report, num_envs, repeats, seconds)


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``mecanum-benchmarks-traction``."""
    parser = argparse.ArgumentParser(prog="mecanum-benchmarks-traction", description=summary(__doc__))
    parser.add_argument("--quick", action="store_true", help="N = 1024 and fewer repetitions")
    return parser


def main(argv: list[str] | None = None) -> None:
    """Run both sections and print their figures."""
    quick = build_parser().parse_args(argv).quick
    report = Report()
    with report.section("Slip model: its midpoint steps and the vector env"):
        if quick:
            traction(report, 1024, 3, 0.1)
        else:
            traction(report, 16384, 5, 0.3)
    report.summary([])


if __name__ == "__main__":
    main()
