"""Run a scripted controller on one episode and plot the path and the position error.

python examples/track_and_plot.py --controller nnasmc --scenario figure_eight --out track.png
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import matplotlib
import numpy as np

import baselines
import mecanum_gym  # noqa: F401  (registers MecanumTrack-v0)

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--controller", default="nnasmc", choices=baselines.CONTROLLERS)
    parser.add_argument("--scenario", default="paper", help="a preset name")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--duration", type=float, default=None, help="episode length, s")
    parser.add_argument("--out", default="track.png", help="the PNG to write")
    args = parser.parse_args()

    overrides = {} if args.duration is None else {"duration": args.duration}
    env = gym.make("MecanumTrack-v0", scenario=args.scenario, **overrides)
    policy = baselines.make(args.controller, env)
    obs, info = env.reset(seed=args.seed)
    records = [info]
    start, done = True, False
    while not done:
        action, _ = policy.predict(obs, episode_start=start)
        obs, _, terminated, truncated, info = env.step(action)
        records.append(info)
        start, done = False, terminated or truncated

    time = np.array([r["time"] for r in records])
    pose = np.array([r["pose"] for r in records])
    reference = np.array([r["reference"] for r in records])
    error = np.linalg.norm(reference[:, :2] - pose[:, :2], axis=1)

    fig, (path_ax, error_ax) = plt.subplots(1, 2, figsize=(10, 4.5))
    path_ax.plot(reference[:, 0], reference[:, 1], "k--", label="reference")
    path_ax.plot(pose[:, 0], pose[:, 1], label=args.controller)
    path_ax.set(xlabel="x [m]", ylabel="y [m]", aspect="equal", title=args.scenario)
    path_ax.legend()
    error_ax.semilogy(time, np.maximum(error, 1e-9))
    error_ax.set(xlabel="t [s]", ylabel="position error [m]")
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    settled = np.sqrt(np.mean(error[time >= min(5.0, time[-1])] ** 2))
    print(f"{args.controller} on {args.scenario}: {len(time) - 1} steps, settled RMSE {settled:.3g} m")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
