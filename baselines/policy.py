"""The scripted-policy interface shared by the controllers.

A :class:`ScriptedPolicy` is built from an env, from which it takes only what a controller may know
(:class:`ControlContext`: the nominal robot, the control period and the torque limit), and then
sees nothing but observations. It speaks Stable-Baselines3's ``predict`` interface, batched: it
keeps its memory per row (:class:`~baselines.batch.BatchMemory`), reallocates it when the batch
size changes and clears the rows where ``episode_start`` is true, so that SB3's
``evaluate_policy``, the vector env and a residual-RL wrapper all use it the same way.

Every policy has a :class:`~baselines.predictor.SmithPredictor` built from its belief options
(``model_delay``, ``model_latency`` and, for the model-based ones, ``model_time_constant`` and
``model_coulomb_friction``): with a delay or latency belief the law sees the observation predicted
to the step its command acts, and the predictor keeps every command sent. At the default beliefs
(all 0) it does nothing and the policy is what it was without it, bit for bit.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from baselines.batch import BatchMemory
from baselines.options import Option, resolve_options
from baselines.predictor import SmithPredictor
from mecanum_gym.envs.observation import OBS_SIZE, DecodedObservation, decode
from mecanum_gym.scenario.robot import RobotParams
from mecanum_gym.specs import check_int, check_real, flag

__all__ = ["ANTI_WINDUP_OPTION", "ControlContext", "ScriptedPolicy", "control_context"]

_max_reduce = np.maximum.reduce  # ndarray.max without its Python wrapper (see baselines.batch.sum_last)

#: Conditional integration: hold every integrator (and the NNASMC's adaptation) of a row at a step
#: where its torque saturates. Common to every controller.
ANTI_WINDUP_OPTION: dict[str, Option] = {"anti_windup": Option(True, flag())}


@dataclass(frozen=True)
class ControlContext:
    """All that a controller knows of the env besides the observations.

    :param robot: the nominal robot parameters.
    :param control_period: time between two actions, s.
    :param torque_limit: the torque that the action 1.0 maps to, N m.
    """

    robot: RobotParams
    control_period: float
    torque_limit: float


def _observation_shape(env: Any) -> tuple[int, ...] | None:
    space = getattr(env, "single_observation_space", None)
    if space is None:
        space = getattr(env, "observation_space", None)
    return getattr(space, "shape", None)


def control_context(env: Any) -> ControlContext:
    """Read the :class:`ControlContext` of a MecanumTrack env, vector env or a wrapper of one.

    The nominal robot, control period and torque limit are read from ``env.unwrapped``; the
    observation layout is checked on both the outer env (what the policy will be given) and the
    unwrapped one.

    :raises ValueError: the env is not a MecanumTrack env, or its observations are not the
        15-entry layout of ``mecanum_gym.envs.observation``.
    """
    base = getattr(env, "unwrapped", env)
    missing = [
        name for name in ("nominal_robot", "control_period", "torque_limit") if not hasattr(base, name)
    ]
    if missing:
        hint = (
            " (for an SB3 VecEnv, pass one of its envs, e.g. vec_env.envs[0])" if hasattr(env, "envs") else ""
        )
        raise ValueError(f"env {type(env).__name__} is not a MecanumTrack env: it has no {missing}{hint}")
    robot = base.nominal_robot
    if not isinstance(robot, RobotParams):
        raise ValueError(f"env.nominal_robot must be a RobotParams, got {type(robot).__name__}")
    period = check_real(base.control_period, "env.control_period", above=0.0)
    limit = check_real(base.torque_limit, "env.torque_limit", above=0.0)
    for which in {id(env): env, id(base): base}.values():
        shape = _observation_shape(which)
        if shape != (OBS_SIZE,) and not (
            shape is not None and len(shape) == 2 and shape[1] == OBS_SIZE and hasattr(which, "num_envs")
        ):
            raise ValueError(
                f"env {type(which).__name__} has observations of shape {shape}; the controllers need the "
                f"{OBS_SIZE}-entry MecanumTrack-v0 layout (shape ({OBS_SIZE},) per robot)"
            )
    return ControlContext(robot, period, limit)


class ScriptedPolicy(ABC):
    """A controller with SB3's ``predict`` interface, batched over robots.

    Subclasses declare ``name`` and ``declared_options`` (with the belief options of
    :mod:`baselines.predictor`), build their parts in :meth:`_build` (declaring their memory
    there) and compute the wheel torques in :meth:`_torque` from the observation that
    :meth:`_predicted` gives.

    :param env: a MecanumTrack env, vector env, or a wrapper of one (see :func:`control_context`).
    :param options: the controller's options (see the subclass); unknown names are an error.
    :raises ValueError: an env the controller does not know, or a bad option.
    """

    name: ClassVar[str]
    declared_options: ClassVar[Mapping[str, Option]]
    #: Whether the controller has an estimator that needs every command sent (ADRC, MPC).
    estimates: ClassVar[bool] = False

    def __init__(self, env: Any, **options: Any) -> None:
        self.context = control_context(env)
        self.options: dict[str, Any] = resolve_options(self.name, self.declared_options, options)
        self.memory = BatchMemory()
        self.predictor = SmithPredictor(
            self.context.robot, self.context.control_period, self.options, self.memory, self.estimates
        )
        self._build()

    @abstractmethod
    def _build(self) -> None:
        """Build the controller's parts from ``self.context`` and ``self.options``."""

    @abstractmethod
    def _torque(self, obs: DecodedObservation) -> NDArray[np.float64]:
        """Wheel torques ``(B, 4)``, N m, before saturation; update the memory."""

    def _predicted(self, obs: DecodedObservation) -> DecodedObservation:
        """The observation the law sees: predicted from the measured one (see :mod:`baselines.predictor`).

        The predictor's own disturbance estimate acts over the predicted periods; controllers with
        an estimator override this to estimate at the measurement's time first.
        """
        self.predictor.estimate(obs)
        return self.predictor.predict(obs, disturbance=self.predictor.disturbance)

    def _lag_command(self, torque: NDArray[np.float64]) -> NDArray[np.float64]:
        """The command that brings the believed motor torque to ``torque`` in one period.

        With a believed lag ``tau``, ``u(t + dt) = a u(t) + (1 - a) u_c`` with ``a = exp(-dt / tau)``,
        so ``u_c = (torque - a u) / (1 - a)`` from the motor torque predicted for the step the
        command acts; without a lag belief, ``torque`` itself.
        """
        if not self.predictor.model.lag or self.predictor.motor_torque is None:
            return torque
        a = math.exp(-self.context.control_period / self.predictor.model.time_constant)
        return (torque - a * self.predictor.motor_torque) / (1.0 - a)

    def _integration_gate(self, torque: NDArray[np.float64]) -> NDArray[np.float64]:
        """Per row, 1.0 where the integrators may integrate this step, 0.0 where they hold.

        With ``anti_windup`` on, a row holds when any of its torques exceeds the torque limit.
        """
        if not self.options["anti_windup"]:
            return np.ones(torque.shape[0])
        return (_max_reduce(np.abs(torque), -1) <= self.context.torque_limit).astype(np.float64)

    @property
    def batch_size(self) -> int | None:
        """The number of rows the memory holds (None before the first call or after :meth:`reset`)."""
        return self.memory.batch_size

    def reset(self, batch_size: int | None = None) -> None:
        """Clear the memory of every row.

        :param batch_size: allocate for this many rows now; None lets the next :meth:`predict`
            allocate for the batch it is given.
        :raises ValueError: a batch size that is not a whole number >= 1.
        """
        if batch_size is None:
            self.memory.release()
            return
        self.memory.allocate(check_int(batch_size, "batch_size", at_least=1))

    def predict(
        self,
        observation: NDArray[np.floating],
        state: Any = None,
        episode_start: NDArray[np.bool_] | bool | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], Any]:
        """Normalised wheel torques for one observation ``(15,)`` or a batch ``(B, 15)``.

        :param observation: MecanumTrack-v0 observations.
        :param state: passed through unchanged (the policy keeps its own memory).
        :param episode_start: None (no reset) or ``(B,)`` booleans: rows whose memory is cleared
            before this step. A new batch size clears every row.
        :param deterministic: ignored; the controllers are deterministic.
        :return: ``(action, state)``, the action ``u / torque_limit`` clipped to ``[-1, 1]``,
            float32 of shape ``(4,)`` or ``(B, 4)``.
        :raises ValueError: a wrong shape, a non-finite observation, or an ``episode_start`` that
            does not match the batch.
        """
        obs = np.asarray(observation)
        single = obs.ndim == 1
        if obs.shape[-1:] != (OBS_SIZE,) or obs.ndim not in (1, 2) or obs.size == 0:
            raise ValueError(
                f"observation must have shape ({OBS_SIZE},) or (B, {OBS_SIZE}) (MecanumTrack-v0 layout), "
                f"got {obs.shape}"
            )
        if not np.isfinite(obs).all():
            raise ValueError("observation contains NaN or infinite entries")
        decoded = decode(obs)
        batch = decoded.wheel_speeds.shape[0]
        starts = None
        if episode_start is not None:
            starts = np.asarray(episode_start)
            if starts.shape != (batch,) and not (single and starts.shape == ()):
                raise ValueError(f"episode_start must have shape ({batch},), got {starts.shape}")
            starts = starts.reshape(batch).astype(bool)
        if batch != self.memory.batch_size:
            self.memory.allocate(batch)
        elif starts is not None and starts.any():
            self.memory.clear(starts)
        tracking = self.predictor.tracking
        if tracking:
            decoded = self._predicted(decoded)
        torque = self._torque(decoded)
        # np.minimum(np.maximum(.)) is np.clip without its Python-level overhead.
        action = np.minimum(np.maximum(torque / self.context.torque_limit, -1.0), 1.0).astype(np.float32)
        if tracking:
            self.predictor.record(action.astype(np.float64) * self.context.torque_limit)
        return (action[0] if single else action), state
