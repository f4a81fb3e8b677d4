"""Residual RL on top of the scripted controllers, and Stable-Baselines3 construction helpers.

- :class:`ResidualWrapper`: the env seen by a residual agent (``clip(a_base + scale * a_res)``).
- :func:`make_model`: SAC, TD3 or PPO with plain-data hyperparameters, optionally with the
  actor's output layer zeroed so that training starts from the base controller.
- :func:`save_policy` / :func:`load_policy`: a model with its JSON description, loaded behind the
  scripted controllers' batched ``predict`` interface.
"""

from __future__ import annotations

from agents.algorithms import ALGORITHMS, make_model, zero_last_layer
from agents.policy import LearnedPolicy, PolicySpec, ResidualSpec, load_policy, make_env, save_policy
from agents.residual import DEFAULT_SCALE, ResidualWrapper, compose_action, extend_observation

__all__ = [
    "ALGORITHMS",
    "DEFAULT_SCALE",
    "LearnedPolicy",
    "PolicySpec",
    "ResidualSpec",
    "ResidualWrapper",
    "compose_action",
    "extend_observation",
    "load_policy",
    "make_env",
    "make_model",
    "save_policy",
    "zero_last_layer",
]
