"""Residual control: a learned correction added to a scripted controller's action.

The composition ``a = clip(a_base + scale * a_residual, -1, 1)`` and the extension of the
observation with the base action are defined here once; :class:`ResidualWrapper` (training, env
side) and :class:`agents.policy.LearnedPolicy` (evaluation, policy side) both call them.

Composing env-side means that the agent only ever sees the residual: while an off-policy algorithm
acts at random during ``learning_starts``, the robot is still driven by the scripted controller.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from mecanum_gym.evaluation import Policy
from mecanum_gym.specs import check_real

__all__ = [
    "DEFAULT_SCALE",
    "BasePolicy",
    "ResidualWrapper",
    "compose_action",
    "extend_observation",
    "extended_observation_space",
    "make_base_policy",
]

#: Default residual authority: 0.2 of the torque limit (6 N m at the 30 N m default), twice the
#: largest disturbance amplitude of the ``randomized`` preset (3 N m), so the residual can cancel
#: it, yet small next to the base controller's authority, so that uniform random residuals (SB3's
#: off-policy warm-up) perturb but do not destabilise the scripted controller.
DEFAULT_SCALE = 0.2


class BasePolicy(Policy, Protocol):
    """A scripted base controller: the batched ``predict`` of every policy, and ``reset``."""

    def reset(self) -> None:
        """Clear the memory of every batch row."""
        ...


def _unclipped(
    base_action: NDArray[np.floating], residual_action: NDArray[np.floating], scale: float
) -> NDArray[np.float64]:
    return np.asarray(base_action, dtype=np.float64) + scale * np.asarray(residual_action, dtype=np.float64)


def compose_action(
    base_action: NDArray[np.floating], residual_action: NDArray[np.floating], scale: float
) -> NDArray[np.float64]:
    """The applied action ``clip(a_base + scale * a_residual, -1, 1)``, any batch shape.

    It is float64, so that a zero residual passes the base action on unchanged, bit for bit.
    """
    return np.clip(_unclipped(base_action, residual_action, scale), -1.0, 1.0)


def extend_observation(
    observation: NDArray[np.floating], base_action: NDArray[np.floating]
) -> NDArray[np.float32]:
    """The observation followed by the base action clipped to ``[-1, 1]`` (last axis), float32."""
    base = np.clip(np.asarray(base_action, dtype=np.float32), -1.0, 1.0)
    return np.concatenate([np.asarray(observation, dtype=np.float32), base], axis=-1)


def extended_observation_space(space: spaces.Box, action_dim: int = 4) -> spaces.Box:
    """The Box of :func:`extend_observation`: ``space`` followed by ``action_dim`` entries in [-1, 1]."""
    ones = np.ones(action_dim, dtype=np.float32)
    return spaces.Box(
        np.concatenate([space.low, -ones]).astype(np.float32),
        np.concatenate([space.high, ones]).astype(np.float32),
        dtype=np.float32,
    )


def check_scale(scale: float) -> float:
    """``scale`` as a float.

    :raises ValueError: not a finite number > 0.
    """
    if check_real(scale, "residual scale") <= 0.0:
        raise ValueError(f"residual scale must be > 0, got {scale!r}")
    return float(scale)


def make_base_policy(
    base: str | BasePolicy, env: Any, options: Mapping[str, Any] | None = None
) -> BasePolicy:
    """The scripted base controller: ``baselines.make(base, env, **options)``, or ``base`` itself.

    :param base: a controller name of :func:`baselines.make` (``"pid"``, ``"smc"``, ``"nnasmc"``) or
        an object with ``predict`` and ``reset``.
    :param env: the env (single or vector) the controller runs on; it reads only the nominal
        robot, the torque limit and the control period from it.
    :param options: the controller's options (names only).
    :raises ValueError: options given together with a policy object.
    """
    if isinstance(base, str):
        import baselines

        return baselines.make(base, env, **dict(options or {}))
    if options:
        raise ValueError("base options apply to a controller name, not to a policy object")
    return base


Array = NDArray[np.float32]


class ResidualWrapper(gym.Wrapper[Array, Array, Array, Array]):
    """The env seen by a residual agent: its action is added to a scripted controller's.

    At every step the base controller is run on the current observation, and the env receives
    ``clip(a_base + scale * a_residual, -1, 1)``. The base controller's memory is cleared at each
    reset. ``info["saturated"]`` tells whether the composed action was clipped (by the composition
    or by the env), as it would for a controller acting on the env directly.

    :param env: a ``MecanumTrack-v0`` env (possibly wrapped).
    :param base: the controller name for :func:`baselines.make` or a policy object.
    :param base_options: the controller's options.
    :param scale: residual authority as a fraction of the torque limit.
    :param observe_base: append the base action (4 entries in [-1, 1]) to the observation.
    """

    def __init__(
        self,
        env: gym.Env[NDArray[np.float32], NDArray[np.float32]],
        base: str | BasePolicy = "nnasmc",
        base_options: Mapping[str, Any] | None = None,
        scale: float = DEFAULT_SCALE,
        observe_base: bool = False,
    ) -> None:
        super().__init__(env)
        self.scale = check_scale(scale)
        self.observe_base = bool(observe_base)
        self.base = make_base_policy(base, env.unwrapped, base_options)
        action_dim = spaces.flatdim(env.action_space)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(action_dim,), dtype=np.float32)
        if self.observe_base:
            if not isinstance(env.observation_space, spaces.Box):
                raise ValueError(f"observe_base needs a Box observation space, got {env.observation_space}")
            self.observation_space = extended_observation_space(  # type: ignore[assignment]
                env.observation_space, action_dim
            )
        self.base_action = np.zeros(action_dim, dtype=np.float32)

    def _observe(self, obs: NDArray[np.float32], episode_start: bool) -> NDArray[np.float32]:
        action, _ = self.base.predict(obs[None], episode_start=np.array([episode_start]), deterministic=True)
        self.base_action = np.asarray(action)[0]
        return extend_observation(obs, self.base_action) if self.observe_base else obs

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.base.reset()
        return self._observe(obs, True), info

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        residual = np.asarray(action)
        if residual.shape != self.action_space.shape:
            raise ValueError(
                f"residual action must have shape {self.action_space.shape}, got {residual.shape}"
            )
        applied = compose_action(self.base_action, residual, self.scale)
        clipped = bool(np.any(applied != _unclipped(self.base_action, residual, self.scale)))
        # float64 on purpose: a zero residual passes the base action on bit for bit.
        obs, reward, terminated, truncated, info = self.env.step(applied)  # type: ignore[arg-type]
        info["saturated"] = bool(info["saturated"] or clipped)
        return self._observe(obs, False), float(reward), terminated, truncated, info
