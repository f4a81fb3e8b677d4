"""Residual control: a learned correction added to a scripted controller's action.

The composition ``a = clip(a_base + scale * a_residual, -1, 1)`` and the extension of the
observation with the base action are defined here once, batched (:class:`ResidualComposition`),
with an optional second channel: a shift of the reference the base controller tracks.
:class:`ResidualWrapper` (one env) and :class:`agents.residual_vec.ResidualVecEnv` (the native
vector env) compose env-side for training, :class:`agents.policy.LearnedPolicy` policy-side for
evaluation.

Composing env-side means that the agent only ever sees the residual: while an off-policy algorithm
acts at random during ``learning_starts``, the robot is still driven by the scripted controller.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from agents.history import MEASURED_ENTRIES, ObservationHistory
from agents.training_reward import TrackingReward
from mecanum_gym.evaluation.episodes import Policy
from mecanum_gym.physics.layout import (
    ACTION_SIZE,
    OBS_ERR_PHI,
    OBS_ERR_X,
    OBS_ERR_Y,
    OBS_REF_ACCELERATION,
    OBS_REF_VELOCITY,
    OBS_SIZE,
)
from mecanum_gym.specs import Checked, checked, flag, mapping, real, text, whole

__all__ = [
    "DEFAULT_SCALE",
    "SHIFTED_ENTRIES",
    "BasePolicy",
    "ResidualComposition",
    "ResidualSpec",
    "ResidualWrapper",
    "RuledResidual",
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

#: The observation entries a reference shift moves: the pose errors ``err_x``, ``err_y``,
#: ``err_phi`` ("reference minus measured"), so that the base controller tracks the shifted pose.
SHIFTED_ENTRIES = (OBS_ERR_X, OBS_ERR_Y, OBS_ERR_PHI)


class BasePolicy(Policy, Protocol):
    """A scripted base controller: the batched ``predict`` of every policy, and ``reset``."""

    def reset(self) -> None:
        """Clear the memory of every batch row."""
        ...


@dataclass(frozen=True)
class ResidualSpec(Checked):
    """How a residual agent's action is composed with its base controller.

    The one description that the wrapper, the vector env, the composition and the saved JSON take.

    :param base: controller name for :func:`baselines.make`.
    :param base_options: the controller's options.
    :param scale: residual authority, fraction of the torque limit (> 0).
    :param observe_base: the agent observes the base action too.
    :param history: the agent observes the last ``history`` applied actions and measurements
        (:class:`agents.history.ObservationHistory`); 0 in descriptions saved before it existed.
    :param reference_shift: the agent may also shift the reference the base controller tracks, by
        up to this much (m and rad; see :class:`ResidualComposition`); 0: torques only, as in
        descriptions saved before it existed.
    :param time_shift: the agent may also move the reference the base controller tracks along
        its own course, by up to this much time (s; see :class:`ResidualComposition`); 0: no such
        channel, as in descriptions saved before it existed.
    :raises ValueError: naming ``residual.FIELD``: an unknown controller or a bad option of it, a
        scale that is not a finite number > 0, a history that is not a whole number >= 0, a
        reference or time shift that is not a finite number >= 0.
    """

    prefix = "residual"

    base: str = checked("nnasmc", text())
    base_options: dict[str, Any] = checked(check=mapping(), factory=dict)
    scale: float = checked(DEFAULT_SCALE, real(above=0.0))
    observe_base: bool = checked(False, flag())
    history: int = checked(0, whole(at_least=0))
    reference_shift: float = checked(0.0, real(at_least=0.0))
    time_shift: float = checked(0.0, real(at_least=0.0))

    def __post_init__(self) -> None:
        super().__post_init__()
        import baselines

        if self.base not in baselines.CONTROLLERS:
            raise ValueError(
                f"residual.base must be one of the controllers {list(baselines.CONTROLLERS)}, "
                f"got {self.base!r}"
            )
        try:
            baselines.check_options(self.base, self.base_options)
        except ValueError as error:
            raise ValueError(f"residual.base_options: {error}") from error

    @property
    def action_size(self) -> int:
        """The residual action's size: the torques, 3 reference shifts, 1 time shift (each if used)."""
        shifts = len(SHIFTED_ENTRIES) if self.reference_shift > 0.0 else 0
        return ACTION_SIZE + shifts + (1 if self.time_shift > 0.0 else 0)

    @property
    def observation_size(self) -> int:
        """The agent's observation size: the env's, then the base action and the history if observed."""
        base = ACTION_SIZE if self.observe_base else 0
        return OBS_SIZE + base + self.history * (ACTION_SIZE + len(MEASURED_ENTRIES))


def compose_action(
    base_action: NDArray[np.floating], residual_action: NDArray[np.floating], scale: float
) -> NDArray[np.float64]:
    """The applied action ``clip(a_base + scale * a_residual, -1, 1)``, any batch shape.

    It is float64, so that a zero residual passes the base action on unchanged, bit for bit.
    """
    raw = np.asarray(base_action, dtype=np.float64) + scale * np.asarray(residual_action, dtype=np.float64)
    return np.clip(raw, -1.0, 1.0)


def extend_observation(
    observation: NDArray[np.floating], base_action: NDArray[np.floating]
) -> NDArray[np.float32]:
    """The observation followed by the base action clipped to ``[-1, 1]`` (last axis), float32."""
    base = np.clip(np.asarray(base_action, dtype=np.float32), -1.0, 1.0)
    return np.concatenate([np.asarray(observation, dtype=np.float32), base], axis=-1)


def extended_observation_space(space: spaces.Box, action_dim: int = ACTION_SIZE) -> spaces.Box[np.float32]:
    """The Box of :func:`extend_observation`: ``space`` followed by ``action_dim`` entries in [-1, 1]."""
    ones = np.ones(action_dim, dtype=np.float32)
    return spaces.Box(
        np.concatenate([space.low, -ones]).astype(np.float32),
        np.concatenate([space.high, ones]).astype(np.float32),
        dtype=np.float32,
    )


def make_base_policy(spec: ResidualSpec, env: Any, policy: BasePolicy | None = None) -> BasePolicy:
    """The scripted base controller: ``baselines.make(spec.base, env, **spec.base_options)``, or ``policy``.

    :param spec: the composition, which names the controller and its options.
    :param env: the env (single or vector) the controller runs on; it reads only the nominal
        robot, the torque limit and the control period from it.
    :param policy: an object with ``predict`` and ``reset`` to run instead of the controller the
        spec names.
    :raises ValueError: a policy object given with base options.
    """
    if policy is None:
        import baselines

        return baselines.make(spec.base, env, **spec.base_options)
    if spec.base_options:
        raise ValueError("base options apply to a controller name, not to a policy object")
    return policy


class ResidualComposition:
    """A residual agent's view of a batch of robots driven by a scripted controller.

    :meth:`observe` runs the base controller on a batch of observations and keeps its actions;
    :meth:`compose` adds a batch of residuals to them. :class:`ResidualWrapper` (one robot),
    :class:`agents.residual_vec.ResidualVecEnv` (a batch) and
    :class:`agents.policy.LearnedPolicy` (evaluation) all compose through it.

    The agent's observation is the env's, then the base action (with ``observe_base``), then the
    history features of :class:`agents.history.ObservationHistory`: ``spec.observation_size``
    entries in all.

    With ``reference_shift`` > 0 the residual action has 3 more entries, ``r_s`` in ``[-1, 1]``:
    the base controller tracks the reference moved by ``reference_shift * r_s`` (m in x and y, rad
    in heading, world frame), that is, it sees the pose errors :data:`SHIFTED_ENTRIES` plus the
    shift. A shift chosen at one step applies from the next observation on (the base action of a
    step is computed before the agent acts), and is zero at an episode's start. An integrating
    base controller drives its measured error to zero whatever torque is added to its own, so
    a torque residual cannot move where it settles; a shift of its reference can (for example
    by the distance the robot travels during the sensor latency).

    With ``time_shift`` > 0 the residual action has one more entry (the last), ``r_t`` in
    ``[-1, 1]``: the base controller tracks the reference ``tau = time_shift * r_t`` later along
    its course, to second order from the observed reference velocity ``v`` and acceleration
    ``a``: the pose errors plus ``v tau + a tau^2 / 2``, the reference velocity plus ``a tau``.
    It takes effect as the reference shift does (from the next observation, zero at a start).
    It is the shift a wrong latency belief asks for: under a sensor latency ``L`` the
    measurements show the robot ``L`` behind where it is, so a controller that believes ``L'``
    settles ``(L - L') v`` off its reference, and ``tau = L' - L`` moves it back, along curves
    and at any speed, with one number.

    :param base: the base controller (batched ``predict`` and ``reset``).
    :param spec: the composition: its ``scale``, ``observe_base``, ``history``,
        ``reference_shift`` and ``time_shift`` (its ``base`` names the controller that
        :func:`make_base_policy` builds).
    """

    def __init__(self, base: BasePolicy, spec: ResidualSpec) -> None:
        self.base = base
        self.spec = spec
        self.history = ObservationHistory(spec.history)
        #: ``(B, 3)`` the shift the base controller sees at the next :meth:`observe`, or None.
        self.shift: NDArray[np.float32] | None = None
        #: ``(B,)`` the time shift (s) the base controller sees at the next :meth:`observe`, or None.
        self.time_shift: NDArray[np.float32] | None = None
        self.base_action: NDArray[np.float32] | None = None
        #: ``(B, 4)`` the actions of the last :meth:`compose`, and those of the step before (NaN
        #: rows where that step began an episode).
        self.applied: NDArray[np.float64] | None = None
        self.previous_applied: NDArray[np.float64] | None = None
        self._starts = np.ones(0, dtype=bool)

    def applied_actions(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(applied, previous_applied)`` of the last :meth:`compose`.

        :raises RuntimeError: nothing composed yet.
        """
        if self.applied is None or self.previous_applied is None:
            raise RuntimeError("no action composed yet: reset the env and step it first")
        return self.applied, self.previous_applied

    def reset(self) -> None:
        """Clear the base controller's memory and the history: the next :meth:`observe` starts every row."""
        self.base.reset()
        self.base_action = self.applied = self.previous_applied = self.shift = self.time_shift = None

    @property
    def has_memory(self) -> bool:
        """Whether the agent's observation depends on more than the env's observation."""
        return self.spec.observe_base or self.spec.history > 0

    def observation_space(self, space: spaces.Box[np.float32]) -> spaces.Box[np.float32]:
        """The agent's observation space, for the env's ``space`` of one robot."""
        if self.spec.observe_base:
            space = extended_observation_space(space)
        if not self.spec.history:
            return space
        low, high = self.history.space(space)
        return spaces.Box(
            np.concatenate([space.low, low]), np.concatenate([space.high, high]), dtype=np.float32
        )

    def observe(
        self, observation: NDArray[np.floating], episode_start: NDArray[np.bool_] | None
    ) -> NDArray[np.floating]:
        """Run the base controller on a batch ``(B, 15)``; the agent's observations ``(B, ...)``.

        :param episode_start: ``(B,)``, the rows whose memory (base controller's and history) is
            cleared first, or None (every row goes on; on a new batch size, every row starts).
        """
        batch = observation.shape[0]
        if self.base_action is None or self.base_action.shape[0] != batch:
            starts = np.ones(batch, dtype=bool)
        elif episode_start is None:
            starts = np.zeros(batch, dtype=bool)
        else:
            starts = np.asarray(episode_start, dtype=bool).reshape(batch)
        action, _ = self.base.predict(
            self._shifted(observation, starts), episode_start=episode_start, deterministic=True
        )
        self.base_action = np.asarray(action)
        self._starts = starts
        if self.history.length:
            self.history.advance(np.asarray(observation), starts)
        agent = extend_observation(observation, self.base_action) if self.spec.observe_base else observation
        if not self.history.length:
            return agent
        return np.concatenate([np.asarray(agent, dtype=np.float32), self.history.features()], axis=1)

    def _shifted(self, observation: NDArray[np.floating], starts: NDArray[np.bool_]) -> NDArray[np.floating]:
        """The base controller's view: its reference moved by the shifts in effect (none at a start)."""
        batch = observation.shape[0]
        shift, later = self.shift, self.time_shift
        shift = None if shift is None or shift.shape[0] != batch else shift
        later = None if later is None or later.shape[0] != batch else later
        if shift is None and later is None:
            return observation
        seen = np.array(observation, dtype=np.float32)
        zero = np.float32(0.0)
        if shift is not None:
            seen[:, list(SHIFTED_ENTRIES)] += np.where(starts[:, None], zero, shift)
        if later is not None:
            tau = np.where(starts, zero, later)[:, None]
            velocity = seen[:, OBS_REF_VELOCITY : OBS_REF_VELOCITY + 3].copy()
            acceleration = seen[:, OBS_REF_ACCELERATION : OBS_REF_ACCELERATION + 3]
            seen[:, list(SHIFTED_ENTRIES)] += tau * velocity + np.float32(0.5) * tau * tau * acceleration
            seen[:, OBS_REF_VELOCITY : OBS_REF_VELOCITY + 3] += tau * acceleration
        return seen

    def compose(self, residual: NDArray[np.floating]) -> NDArray[np.float64]:
        """The applied actions (:func:`compose_action`) for a batch of residuals on the last base actions.

        The torque entries are composed with the base actions; the reference- and time-shift
        entries, if any, are kept for the next :meth:`observe`.

        :raises RuntimeError: no base action yet (:meth:`observe` was not called).
        """
        if self.base_action is None:
            raise RuntimeError("compose() called before observe(): reset the env first")
        residual = np.asarray(residual)
        spec = self.spec
        entry = ACTION_SIZE
        if spec.reference_shift > 0.0:
            shift = np.clip(np.asarray(residual[:, entry : entry + 3], dtype=np.float32), -1.0, 1.0)
            self.shift = np.float32(spec.reference_shift) * shift
            entry += 3
        if spec.time_shift > 0.0:
            later = np.clip(np.asarray(residual[:, entry], dtype=np.float32), -1.0, 1.0)
            self.time_shift = np.float32(spec.time_shift) * later
        residual = residual[:, :ACTION_SIZE]
        applied = compose_action(self.base_action, residual, spec.scale)
        previous = self.applied
        if previous is None or previous.shape != applied.shape:
            previous = np.full_like(applied, np.nan)
        self.previous_applied = np.where(self._starts[:, None], np.nan, previous)
        self.applied = applied
        if self.history.length:
            self.history.record(applied)
        return applied


class RuledResidual:
    """A residual composition driven by a fixed rule of the observation instead of an agent.

    A policy (batched ``predict`` and ``reset``) for :func:`mecanum_gym.evaluate`, to measure what
    a channel can do before an agent learns to use it: for example a constant time shift.

    :param env: the env (single or vector) the base controller runs on.
    :param spec: the composition (base controller, scale, channels).
    :param rule: ``(B, 15)`` observations to ``(B, spec.action_size)`` residual actions.
    """

    def __init__(
        self, env: Any, spec: ResidualSpec, rule: Callable[[NDArray[np.float32]], NDArray[np.floating]]
    ) -> None:
        self.composition = ResidualComposition(make_base_policy(spec, env), spec)
        self.rule = rule

    def reset(self) -> None:
        """Clear the base controller's memory and the history."""
        self.composition.reset()

    def predict(
        self,
        observation: NDArray[np.float32],
        state: Any = None,
        episode_start: NDArray[np.bool_] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float64], Any]:
        """The applied actions for a batch ``(B, 15)``; ``state`` is passed through."""
        self.composition.observe(observation, episode_start)
        return self.composition.compose(self.rule(observation)), state


Array = NDArray[np.float32]


class ResidualWrapper(gym.Wrapper[Array, Array, Array, Array]):
    """The env seen by a residual agent: its action is added to a scripted controller's.

    At every step the base controller is run on the current observation, and the env receives
    ``clip(a_base + scale * a_residual, -1, 1)``. The base controller's memory and the history are
    cleared at each reset. ``info["saturated"]`` is the env's: an action entry at -1 or 1, which a
    clipped composition is, counts as saturated.

    :param env: a ``MecanumTrack-v0`` env (possibly wrapped).
    :param spec: the composition (default :class:`ResidualSpec`'s: NNASMC, scale 0.2).
    :param base_policy: a policy object (``predict`` and ``reset``) run as the base controller
        instead of the one ``spec.base`` names (``spec.base_options`` must then be empty).
    :param reward: a training reward that replaces the env's
        (:class:`agents.training_reward.TrackingReward`), or None for the env's.
    """

    def __init__(
        self,
        env: gym.Env[NDArray[np.float32], NDArray[np.float32]],
        spec: ResidualSpec | None = None,
        *,
        base_policy: BasePolicy | None = None,
        reward: TrackingReward | None = None,
    ) -> None:
        super().__init__(env)
        spec = spec or ResidualSpec()
        self.composition = ResidualComposition(make_base_policy(spec, env.unwrapped, base_policy), spec)
        #: The composition, its base controller, and the two settings a VecEnv's ``get_attr`` asks for.
        self.residual, self.base = spec, self.composition.base
        self.scale, self.observe_base = spec.scale, spec.observe_base
        self.reward = reward
        observation_space = env.observation_space
        assert isinstance(observation_space, spaces.Box)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(spec.action_size,), dtype=np.float32)
        self.observation_space = self.composition.observation_space(observation_space)

    def _observe(self, obs: NDArray[np.float32], episode_start: bool) -> NDArray[np.float32]:
        return self.composition.observe(obs[None], np.array([episode_start]))[0]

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
        composition = self.composition
        obs, reward, terminated, truncated, info = self.env.step(composition.compose(residual[None])[0])
        if self.reward is not None:
            pose, reference = info["pose"][None], info["reference"][None]
            reward = self.reward(pose, reference, *composition.applied_actions())[0]
        return self._observe(obs, False), float(reward), terminated, truncated, info
