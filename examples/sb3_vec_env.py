"""The native vector env through Stable-Baselines3's VecEnv API: evaluate_policy, VecNormalize.

python examples/sb3_vec_env.py --num-envs 16 --episodes 16
"""

from __future__ import annotations

import argparse

import numpy as np
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecNormalize

import baselines
from agents import make_native_vec_env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--num-envs", type=int, default=16)
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--duration", type=float, default=30.0, help="episode length, s")
    args = parser.parse_args()

    venv = make_native_vec_env(args.num_envs, seed=0, scenario="randomized", duration=args.duration)
    print(f"{type(venv).__name__}: {venv.num_envs} robots, observations {venv.observation_space.shape}")

    # A scripted controller speaks SB3's predict, so SB3's own evaluation runs it as it is.
    policy = baselines.make("smc", venv.venv)  # built from the native vector env it adapts
    mean, std = evaluate_policy(policy, venv, n_eval_episodes=args.episodes)  # type: ignore[arg-type]
    print(f"SMC: mean episode reward {mean:.1f} +- {std:.1f}")

    # Any SB3 VecEnv wrapper fits on top, e.g. observation normalisation for training.
    normalized = VecNormalize(venv, norm_reward=False)
    normalized.reset()
    for _ in range(50):
        actions = np.stack([venv.action_space.sample() for _ in range(venv.num_envs)])
        obs, _, _, infos = normalized.step(actions)
    shape = np.asarray(obs).shape
    print(f"VecNormalize: observations {shape}, first robot's pose {infos[0]['pose'].round(2)}")


if __name__ == "__main__":
    main()
