"""The deterministic action of an SB3 policy as a plain chain of its layers.

``model.predict(obs, deterministic=True)`` of PPO, SAC and TD3 with an MLP policy runs the
actor's layers and then, for PPO and SAC, builds the action distribution only to take its mode.
On a small batch (the periodic evaluation steps 8 robots at a time), the distribution objects
and torch's module-call bookkeeping cost more than the layers themselves. :func:`actor_layers`
lists the layers that give the same action, and :func:`run_layers` applies them:

- PPO (diagonal Gaussian): the actor's features extractor (``pi_features_extractor``, which is
  the shared one unless actor and critic have their own), ``mlp_extractor.policy_net`` and
  ``action_net``: the mode of the Gaussian is its mean;
- SAC (squashed diagonal Gaussian, no gSDE): the actor's features extractor, ``latent_pi``,
  ``mu`` and ``tanh``: the mode of the squashed Gaussian is the tanh of its mean;
- TD3: the actor's features extractor and ``mu``.

Sequential containers and SB3's flatten extractor are unrolled into their layers, and each
layer's ``forward`` is called directly: what calling the containers does when no hook is
registered (SB3 registers none). The observation is cast to float32 first, as SB3's
preprocessing of a non-image ``Box`` observation does.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
from gymnasium import spaces
from stable_baselines3.common.distributions import (
    DiagGaussianDistribution,
    SquashedDiagGaussianDistribution,
)
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy

__all__ = ["Layer", "actor_layers", "run_layers"]

Layer = Callable[[torch.Tensor], torch.Tensor]


def _unrolled(module: torch.nn.Module) -> list[Layer]:
    """The ``forward`` of each layer of ``module``, with Sequential and the flatten extractor unrolled."""
    if isinstance(module, (torch.nn.Sequential, FlattenExtractor)):
        return [layer for child in module.children() for layer in _unrolled(child)]
    return [module.forward]


def actor_layers(policy: BasePolicy) -> list[Layer] | None:
    """The layers whose chain gives ``policy``'s deterministic action (before clipping or unscaling).

    :returns: None for a policy without such a chain here (gSDE, image or non-``Box``
        observations, another features extractor or distribution): use the policy's own
        ``_predict``.
    """
    space = policy.observation_space
    if not isinstance(space, spaces.Box) or is_image_space(space):
        return None
    parts: list[torch.nn.Module]
    tail: list[Layer] = []
    if isinstance(policy, ActorCriticPolicy):
        if type(policy.action_dist) is not DiagGaussianDistribution:
            return None
        extractor = policy.pi_features_extractor
        parts = [extractor, policy.mlp_extractor.policy_net, policy.action_net]
    elif isinstance(policy, SACPolicy):
        actor = policy.actor
        if actor.use_sde or type(actor.action_dist) is not SquashedDiagGaussianDistribution:
            return None
        extractor = actor.features_extractor
        parts, tail = [extractor, actor.latent_pi, actor.mu], [torch.tanh]
    elif isinstance(policy, TD3Policy):
        extractor = policy.actor.features_extractor
        parts = [extractor, policy.actor.mu]
    else:
        return None
    if type(extractor) is not FlattenExtractor:
        return None
    return [layer for part in parts for layer in _unrolled(part)] + tail


def run_layers(layers: Sequence[Layer], observation: torch.Tensor) -> torch.Tensor:
    """Apply ``layers`` in order to ``observation`` cast to float32."""
    x = observation.float()
    for layer in layers:
        x = layer(x)
    return x
