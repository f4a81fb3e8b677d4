"""Train a residual PPO agent on top of NNASMC with SB3, on the native vector env, and score it.

python examples/train_residual.py --timesteps 20000 --out runs/example_residual
"""

from __future__ import annotations

import argparse
from pathlib import Path

import baselines
from agents import PolicySpec, ResidualSpec, load_policy, make_model, residual_vec_env, save_policy
from mecanum_gym import evaluate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--timesteps", type=int, default=20_000)
    parser.add_argument("--n-envs", type=int, default=8, help="robots in the training batch")
    parser.add_argument("--seeds", type=int, default=8, help="evaluation episodes")
    parser.add_argument("--out", type=Path, default=Path("runs/example_residual"))
    args = parser.parse_args()

    env_kwargs = {"scenario": "randomized", "duration": 15.0, "reward_effort_weight": 0.5}
    residual = ResidualSpec(base="nnasmc", scale=0.2, observe_base=True)
    # All robots in one compiled batch, NNASMC and the composition batched: an SB3 VecEnv.
    venv = residual_vec_env(args.n_envs, env_kwargs, residual, seed=0)
    hyperparameters = {
        "n_steps": 256,
        "batch_size": 256,
        "policy_kwargs": {"net_arch": [64, 64], "log_std_init": -1.0},
    }
    model = make_model("ppo", venv, hyperparameters, seed=0, zero_init=True)  # starts as NNASMC
    model.learn(total_timesteps=args.timesteps)

    spec = PolicySpec(algorithm="ppo", env=env_kwargs, residual=residual, observation_shape=(19,))
    path = save_policy(model, args.out / "model.zip", spec)
    policy = load_policy(path)  # the same batched predict as a scripted controller
    seeds = range(20_000, 20_000 + args.seeds)
    for label, candidate in (("nnasmc", lambda env: baselines.make("nnasmc", env)), ("residual", policy)):
        result = evaluate(candidate, "randomized", seeds, {"duration": env_kwargs["duration"]})
        print(f"{label:8} settled RMSE {result.summary['settled_rmse']['mean'] * 1e3:.3f} mm")
    print(f"saved {path}")


if __name__ == "__main__":
    main()
