"""Figures of the body models: the two rigid models on a drive-and-turn command, and a slipping start.

Usage::

    mecanum-slip --out runs/slip

writes ``rigid_models.png`` (the ``paper`` and ``newton_euler`` robots under the same held
command, 1.5 N m forward plus 1.5 N m turning on each wheel for 2 s from rest) and
``slipping_start.png`` (NNASMC on ``slippery`` at friction coefficient 0.4, seed 0: each
wheel's rim speed along its roller axis against the ground speed of its contact point, over the
first 3 s), and prints the end poses of the first figure.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray

import baselines
from mecanum_gym.envs.env import MecanumTrackEnv
from mecanum_gym.scenario.robot import inverse_kinematics_matrix
from train.cli import summary

#: The drive-and-turn wheel torques, N m: 1.5 forward plus 1.5 turning on each wheel.
DRIVE_AND_TURN = np.array([3.0, 0.0, 0.0, 3.0])


def drive_and_turn(dynamics: str, seconds: float = 2.0) -> NDArray[np.float64]:
    """Poses of the robot under :data:`DRIVE_AND_TURN` from rest at the origin."""
    env = MecanumTrackEnv(scenario="nominal", dynamics=dynamics, torque_limit=30.0, duration=seconds)
    _, info = env.reset(seed=0, options={"initial_pose": (0.0, 0.0, 0.0)})
    poses = [info["pose"]]
    action = (DRIVE_AND_TURN / env.torque_limit).astype(np.float32)
    for _ in range(round(seconds / env.control_period)):
        _, _, _, _, info = env.step(action)
        poses.append(info["pose"])
    return np.array(poses)


def slipping_start(
    seconds: float = 3.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Times, rim speeds and ground speeds along the roller axes under NNASMC on a slippery floor."""
    env = MecanumTrackEnv(scenario="slippery", traction={"friction_coefficient": 0.4})
    policy = baselines.make("nnasmc", env)
    obs, info = env.reset(seed=0)
    robot = env.sim.robots[0]
    assert robot is not None  # set by the reset above
    jac = inverse_kinematics_matrix(robot)
    scale = robot.wheel_radius / math.sqrt(2.0)
    times, rim, ground = [], [], []
    start = True
    for _ in range(round(seconds / env.control_period)):
        action, _ = policy.predict(obs[None], episode_start=np.array([start]))
        start = False
        obs, _, _, _, info = env.step(action[0])
        times.append(info["time"])
        rim.append(scale * info["wheel_speeds"])
        ground.append(scale * (jac @ info["body_velocity"]))
    return np.array(times), np.array(rim), np.array(ground)


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``mecanum-slip``."""
    parser = argparse.ArgumentParser(prog="mecanum-slip", description=summary(__doc__))
    parser.add_argument("--out", default="runs/slip", help="output directory")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Write the two figures into ``--out``."""
    out = Path(build_parser().parse_args(argv).out)
    out.mkdir(parents=True, exist_ok=True)

    fig, ax = plt.subplots(figsize=(5.5, 5))
    for dynamics in ("paper", "newton_euler"):
        poses = drive_and_turn(dynamics)
        ax.plot(poses[:, 0], poses[:, 1], label=dynamics)
        ax.plot(*poses[-1, :2], "o")
        print(
            f"{dynamics}: end pose x {poses[-1, 0]:.3f} m, y {poses[-1, 1]:.3f} m, phi {poses[-1, 2]:.3f} rad"
        )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.set_title("drive and turn, 2 s from rest: the two rigid models")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "rigid_models.png", dpi=120)
    plt.close(fig)

    times, rim, ground = slipping_start()
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    for j, ax in enumerate(axes.ravel()):
        ax.plot(times, rim[:, j], label="rim (R/sqrt2) qdot")
        ax.plot(times, ground[:, j], label="ground (R/sqrt2) (J v)")
        ax.set_title(f"wheel {j + 1}")
        ax.set_ylabel("speed along the roller axis [m/s]")
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].legend()
    fig.suptitle("NNASMC on slippery (mu = 0.4), seed 0: the slipping start")
    fig.tight_layout()
    fig.savefig(out / "slipping_start.png", dpi=120)
    plt.close(fig)
    print(f"figures written to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
