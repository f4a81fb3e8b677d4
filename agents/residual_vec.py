"""Residual composition batched over the native vector env, as an SB3 ``VecEnv``.

:class:`ResidualVecEnv` wraps a :class:`~agents.native_vec_env.NativeVecEnv` and does for all its
robots at once what :class:`~agents.residual.ResidualWrapper` does for one env: at every step
one call of the base controller on the whole batch, then ``clip(a_base + scale * a_residual, -1,
1)`` (:class:`~agents.residual.ResidualComposition`). It gives, step for step and bit for bit,
what SB3's ``DummyVecEnv`` over ``ResidualWrapper`` envs with the same seeds gives:

- a robot whose episode ended is reset at once and its base controller's memory and history
  cleared, as ``ResidualWrapper.reset`` does; ``terminal_observation`` holds the agent's view of
  the last observation of the episode (with ``observe_base`` and ``history``: the base action
  and history computed on it before the memory is cleared);
- with a training ``reward``, the rewards are computed from the native env's batched physical
  info of the step (:attr:`NativeVecEnv.step_infos`), as ``ResidualWrapper`` computes them from
  each robot's ``info``;
- ``seed``, ``set_options``, ``reset_infos`` and ``TimeLimit.truncated`` are those of the native
  adapter underneath.

There is no Gymnasium wrapper on the robots, so ``env_is_wrapped`` is false for every wrapper
class; find the composition with SB3's ``unwrap_vec_wrapper(venv, ResidualVecEnv)``.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
    VecEnvWrapper,
)

from agents.native_vec_env import NativeVecEnv, make_native_vec_env
from agents.residual import BasePolicy, ResidualComposition, ResidualSpec, make_base_policy
from agents.training_reward import TrackingReward

__all__ = ["ResidualVecEnv", "residual_vec_env"]

#: Attributes a ``ResidualWrapper`` answers itself, and their meaning here.
_COMPOSITION_ATTRIBUTES = ("scale", "observe_base")


class ResidualVecEnv(VecEnvWrapper):
    """The robots of a :class:`NativeVecEnv`, each driven by a residual on a scripted controller.

    :param venv: the native adapter (``agents.make_native_vec_env(...)``).
    :param spec: the composition (default :class:`~agents.residual.ResidualSpec`'s).
    :param base_policy: a policy object run as the base controller instead of the one
        ``spec.base`` names (batched ``predict``, ``reset``, and a deep copy when ``observe_base``
        is true or ``history`` > 0: the agent's view of a terminal observation is computed on a
        copy of the composition, so that the robots that go on are not stepped twice).
    :param reward: a training reward that replaces the env's, or None.
    :raises ValueError: ``venv`` is not a :class:`NativeVecEnv`, or base options with a policy object.
    """

    venv: NativeVecEnv

    def __init__(
        self,
        venv: NativeVecEnv,
        spec: ResidualSpec | None = None,
        *,
        base_policy: BasePolicy | None = None,
        reward: TrackingReward | None = None,
    ) -> None:
        if not isinstance(venv, NativeVecEnv):
            raise ValueError(
                "ResidualVecEnv needs a NativeVecEnv (agents.make_native_vec_env(...)), "
                f"got {type(venv).__name__}"
            )
        spec = spec or ResidualSpec()
        composition = ResidualComposition(make_base_policy(spec, venv.venv, base_policy), spec)
        observation_space = venv.observation_space
        assert isinstance(observation_space, spaces.Box)  # one robot's, of MecanumTrack-v0
        super().__init__(
            venv,
            observation_space=composition.observation_space(observation_space),
            action_space=spaces.Box(-1.0, 1.0, shape=(spec.action_size,), dtype=np.float32),
        )
        self.composition = composition
        self.native = venv
        self.reward = reward
        self.reset_infos = venv.reset_infos  # the adapter fills this list in place
        self._all = np.ones(self.num_envs, dtype=bool)

    @property
    def base(self) -> BasePolicy:
        """The base controller, one batch for every robot."""
        return self.composition.base

    def reset(self) -> VecEnvObs:
        """Reset every robot (seeds and options as the adapter sets them) and the base controller."""
        obs = self.venv.reset()
        self.base.reset()
        return self.composition.observe(obs, self._all)

    def step_async(self, actions: NDArray[Any]) -> None:
        """Compose the residuals with the base actions of the last observations and send them.

        :raises ValueError: actions not of shape ``(num_envs, action_size)``.
        """
        residual = np.asarray(actions)
        expected = (self.num_envs, self.composition.spec.action_size)
        if residual.shape != expected:
            raise ValueError(f"residual actions must have shape {expected}, got {residual.shape}")
        self.venv.step_async(self.composition.compose(residual))

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        composition = self.composition
        if self.reward is not None:
            step = self.native.step_infos
            rewards = self.reward(step["pose"], step["reference"], *composition.applied_actions()).astype(
                np.float32
            )
        ended = np.flatnonzero(dones)
        if ended.size and composition.has_memory:
            self._extend_terminal_observations(obs, ended, infos)
        return composition.observe(obs, dones), rewards, dones, infos

    def _extend_terminal_observations(
        self, obs: NDArray[np.float32], ended: NDArray[np.intp], infos: list[dict[str, Any]]
    ) -> None:
        """Replace the terminal observations by the agent's view of them, memory continued.

        A copy of the composition observes the whole batch (the terminal observations in their
        rows), so that the rows still running are stepped once, by :meth:`step_wait`.
        """
        terminal = obs.copy()
        for i in ended:
            terminal[i] = infos[i]["terminal_observation"]
        extended = copy.deepcopy(self.composition).observe(terminal, None)[ended]
        for i, row in zip(ended, extended, strict=True):
            infos[i]["terminal_observation"] = row

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """As ``DummyVecEnv`` over ``ResidualWrapper`` envs answers it, once per index.

        ``observation_space`` and ``action_space`` are the agent's spaces of one robot,
        ``scale`` and ``observe_base`` the composition's, ``base_action`` the robot's last base
        action; every other attribute is read from the native env.
        """
        own = {"observation_space": self.observation_space, "action_space": self.action_space}
        if attr_name in own or attr_name in _COMPOSITION_ATTRIBUTES:
            value = own[attr_name] if attr_name in own else getattr(self.composition.spec, attr_name)
            return [value for _ in self.venv.checked_indices(indices)]
        if attr_name == "base_action":
            rows = self.venv.checked_indices(indices)
            actions = self.composition.base_action
            return [None if actions is None else actions[i].copy() for i in rows]
        return self.venv.get_attr(attr_name, indices)

    def has_attr(self, attr_name: str) -> bool:
        own = (*_COMPOSITION_ATTRIBUTES, "base_action")
        return attr_name in own or super().has_attr(attr_name)


def residual_vec_env(
    num_envs: int,
    env_kwargs: Mapping[str, Any] | None = None,
    spec: ResidualSpec | None = None,
    *,
    base_policy: BasePolicy | None = None,
    seed: int | None = None,
    physical_info: bool = True,
    reward: TrackingReward | None = None,
) -> ResidualVecEnv:
    """``num_envs`` residual robots in one native batch: the vectorised ``ResidualWrapper``.

    :param num_envs: the number of robots.
    :param env_kwargs: the single env's arguments (``scenario``, overrides, config fields).
    :param spec: the composition (default :class:`~agents.residual.ResidualSpec`'s).
    :param base_policy: a policy object run as the base controller instead of ``spec.base``.
    :param seed: robot ``i`` gets ``seed + i`` at the first reset (None: fresh entropy).
    :param physical_info: keep the physical ``info`` entries (see :class:`NativeVecEnv`); training
        does not read them and runs faster without.
    :param reward: a training reward that replaces the env's, or None.
    """
    venv = make_native_vec_env(num_envs, seed=seed, physical_info=physical_info, **dict(env_kwargs or {}))
    return ResidualVecEnv(venv, spec, base_policy=base_policy, reward=reward)
