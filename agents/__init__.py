"""Residual RL on top of the scripted controllers, and Stable-Baselines3 construction helpers.

- :class:`ResidualSpec`: how a residual agent's action is composed with its base controller, the one
  description that :class:`ResidualWrapper`, :class:`ResidualVecEnv`, the composition and a saved
  policy's JSON take.
- :class:`ResidualWrapper`: the env seen by a residual agent (``clip(a_base + scale * a_res)``).
- :func:`make_model`: SAC, TD3 or PPO with plain-data hyperparameters, optionally with the
  actor's output layer zeroed so that training starts from the base controller.
- :func:`save_policy` / :func:`load_policy`: a model with its JSON description, loaded behind the
  scripted controllers' batched ``predict`` interface.
- :class:`NativeVecEnv`: SB3's ``VecEnv`` over the native vector env.
- :func:`residual_vec_env`: :class:`ResidualVecEnv`, the residual composition batched over it;
  :func:`make_training_envs`: the training envs of ``mecanum-train`` (either vec env).
- :class:`ConcatVecEnv`: several SB3 ``VecEnv`` objects (e.g. one per scenario) stepped as one, for a
  training mixture.
"""

from __future__ import annotations

from agents.algorithms import ALGORITHMS, make_model, zero_last_layer
from agents.concat_vec_env import ConcatVecEnv
from agents.native_vec_env import NativeVecEnv, make_native_vec_env
from agents.policy import (
    LearnedPolicy,
    PolicySpec,
    load_policy,
    make_env,
    make_training_envs,
    save_policy,
)
from agents.residual import DEFAULT_SCALE, ResidualSpec, ResidualWrapper, compose_action, extend_observation
from agents.residual_vec import ResidualVecEnv, residual_vec_env

__all__ = [
    "ALGORITHMS",
    "DEFAULT_SCALE",
    "ConcatVecEnv",
    "LearnedPolicy",
    "NativeVecEnv",
    "PolicySpec",
    "ResidualSpec",
    "ResidualVecEnv",
    "ResidualWrapper",
    "compose_action",
    "extend_observation",
    "load_policy",
    "make_env",
    "make_model",
    "make_native_vec_env",
    "make_training_envs",
    "residual_vec_env",
    "save_policy",
    "zero_last_layer",
]
