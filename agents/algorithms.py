"""Construction of the Stable-Baselines3 agents: SAC, TD3 and PPO, residual or pure.

Hyperparameters are plain data (from YAML): every key must be an argument of the algorithm's
constructor, and ``policy_kwargs`` may hold only plain values (``net_arch``, ``log_std_init``...),
never a class, so that nothing read from a file is evaluated. The one translation: a number
given as ``action_noise`` (TD3, SAC) is the standard deviation of Gaussian action noise.
"""

from __future__ import annotations

import copy
import inspect
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import VecEnv

from mecanum_gym.specs import check_fields, check_real

__all__ = [
    "ALGORITHMS",
    "algorithm_class",
    "check_algorithm",
    "check_hyperparameters",
    "make_model",
    "zero_last_layer",
]

ALGORITHMS: dict[str, type[BaseAlgorithm]] = {"sac": SAC, "td3": TD3, "ppo": PPO}

#: Constructor arguments that the training script sets itself.
_RESERVED = {"policy", "env", "seed", "tensorboard_log", "verbose", "device", "_init_setup_model"}

#: Arguments of the policy's constructor that the algorithm passes itself.
_SET_BY_SB3 = {"self", "observation_space", "action_space", "lr_schedule", "use_sde"}


def algorithm_class(name: str) -> type[BaseAlgorithm]:
    """The SB3 class of ``name`` (``"sac"``, ``"td3"``, ``"ppo"``).

    :raises ValueError: an unknown algorithm.
    """
    if not isinstance(name, str) or name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; known: {sorted(ALGORITHMS)}")
    return ALGORITHMS[name]


def check_algorithm(name: Any, where: str) -> str:
    """``name``, after checking that it is an algorithm of :data:`ALGORITHMS` (a field's check).

    :raises ValueError: an unknown algorithm.
    """
    algorithm_class(name)
    return str(name)


def check_hyperparameters(name: str, hyperparameters: Mapping[str, Any]) -> None:
    """Check that every hyperparameter is a constructor argument of the algorithm ``name``.

    :raises ValueError: an unknown algorithm, an unknown or reserved hyperparameter, or a
        ``policy_kwargs`` that is not a mapping or holds an argument the MLP policy does not take.
    """
    cls = algorithm_class(name)
    accepted = set(inspect.signature(cls.__init__).parameters) - {"self"} - _RESERVED
    check_fields(accepted, hyperparameters, name, noun="hyperparameter")
    if hyperparameters.get("action_noise") is not None:  # a standard deviation
        check_real(hyperparameters["action_noise"], "action_noise", above=0.0)
    policy_kwargs = hyperparameters.get("policy_kwargs", {})
    if not isinstance(policy_kwargs, Mapping):
        raise ValueError(f"policy_kwargs must be a mapping, got {policy_kwargs!r}")
    policy_class = cls.policy_aliases["MlpPolicy"]
    policy_arguments = set(inspect.signature(policy_class.__init__).parameters) - _SET_BY_SB3
    check_fields(policy_arguments, policy_kwargs, f"{name} policy_kwargs", noun="key")


def zero_last_layer(model: BaseAlgorithm) -> None:
    """Zero the weights and bias of the layer that outputs the actor's mean action.

    SAC: the mean layer ``actor.mu``; TD3: the last Linear of the actor and of its target; PPO:
    ``policy.action_net``. The deterministic action is then exactly 0: a residual agent starts
    from its base controller's behaviour. The other layers keep their random initialisation, and
    the gradient with respect to the zeroed weights is not zero, so learning proceeds.

    :raises ValueError: a model of another algorithm.
    """
    layers: list[Any]
    if isinstance(model, SAC):
        layers = [model.actor.mu]
    elif isinstance(model, TD3):
        layers = [
            [m for m in actor.mu if isinstance(m, torch.nn.Linear)][-1]
            for actor in (model.actor, model.actor_target)
        ]
    elif isinstance(model, PPO):
        layers = [model.policy.action_net]
    else:
        raise ValueError(f"no zero initialisation is defined for {type(model).__name__}")
    with torch.no_grad():
        for layer in layers:
            layer.weight.zero_()
            layer.bias.zero_()


def make_model(
    name: str,
    env: VecEnv,
    hyperparameters: Mapping[str, Any] | None = None,
    *,
    seed: int | None = None,
    tensorboard_log: str | None = None,
    zero_init: bool = False,
    verbose: int = 0,
) -> BaseAlgorithm:
    """A new SB3 model with an MLP policy.

    :param name: ``"sac"``, ``"td3"`` or ``"ppo"``.
    :param env: the training VecEnv.
    :param hyperparameters: constructor arguments of the algorithm.
    :param seed: seed of the algorithm's generators (torch, numpy, action space).
    :param tensorboard_log: directory of the TensorBoard logs, or None.
    :param zero_init: zero the actor's output layer (:func:`zero_last_layer`).
    :param verbose: SB3's verbosity.
    :raises ValueError: see :func:`check_hyperparameters`.
    """
    # A deep copy: SB3 writes into the nested policy_kwargs (SAC and TD3 add use_sde).
    hyperparameters = copy.deepcopy(dict(hyperparameters or {}))
    check_hyperparameters(name, hyperparameters)
    if hyperparameters.get("action_noise") is not None:
        size = spaces.flatdim(env.action_space)
        std = float(hyperparameters["action_noise"])
        hyperparameters["action_noise"] = NormalActionNoise(np.zeros(size), np.full(size, std))
    model = algorithm_class(name)(
        "MlpPolicy",
        env,
        seed=seed,
        tensorboard_log=tensorboard_log,
        verbose=verbose,
        device="cpu",
        **hyperparameters,
    )
    if zero_init:
        zero_last_layer(model)
    return model
