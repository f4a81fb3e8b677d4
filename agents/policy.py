"""Learned policies saved with what is needed to rebuild them, and loaded behind ``predict``.

A saved policy is the SB3 zip ``NAME.zip``, a JSON description ``NAME.json`` beside it (see
:class:`PolicySpec`) and, if observations were normalised, the VecNormalize statistics
``NAME_vecnormalize.pkl``. :func:`load_policy` returns a :class:`LearnedPolicy` whose ``predict``
has the interface of the scripted controllers (SB3's, batched) and returns the action applied to
the env: for a residual agent, the composition with its base controller.

SB3 zips and VecNormalize pickles execute code when they are loaded: load only files you trust.
:func:`load_policy` opens only the model the caller names and the two files beside it.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor, VecNormalize

from agents.actor import Layer, actor_layers, run_layers
from agents.algorithms import algorithm_class, check_algorithm
from agents.concat_vec_env import ConcatVecEnv
from agents.native_vec_env import make_native_vec_env
from agents.residual import BasePolicy, ResidualComposition, ResidualSpec, ResidualWrapper, make_base_policy
from agents.residual_vec import residual_vec_env
from agents.training_reward import TrackingReward
from mecanum_gym import ENV_ID
from mecanum_gym.envs.arguments import check_env_kwargs
from mecanum_gym.envs.env import MecanumTrackEnv
from mecanum_gym.physics.layout import ACTION_SIZE, OBS_SIZE
from mecanum_gym.specs import Checked, check_fields, check_int, checked, nested, optional, text

__all__ = [
    "LearnedPolicy",
    "PolicySpec",
    "action_shape",
    "load_policy",
    "make_env",
    "make_training_envs",
    "save_policy",
]


def make_env(
    env_kwargs: Mapping[str, Any], residual: ResidualSpec | None, reward: TrackingReward | None = None
) -> gym.Env:
    """``gym.make("MecanumTrack-v0", **env_kwargs)``, wrapped by :class:`ResidualWrapper` if residual.

    :param reward: the training reward of the residual wrapper (None: the env's).
    :raises ValueError: a training reward without a residual.
    """
    env = gym.make(ENV_ID, **dict(env_kwargs))
    if residual is None:
        if reward is not None:
            raise ValueError("a training reward needs a residual composition (residual: ...)")
        return env
    return ResidualWrapper(env, residual, reward=reward)


def make_training_envs(
    env_kwargs: Mapping[str, Any],
    residual: ResidualSpec | None,
    num_envs: int,
    seed: int | None = None,
    native: bool = True,
    reward: TrackingReward | None = None,
    mixture: Sequence[tuple[int, Mapping[str, Any]]] = (),
) -> VecEnv:
    """``num_envs`` training envs with an episode monitor; env ``i`` is seeded ``seed + i``.

    With a ``mixture``, the envs are those of ``env_kwargs`` (``num_envs`` minus the groups'
    counts) followed by each group's, in order: each part is what this function builds for it
    alone, seeded with ``seed`` plus the number of envs before it, and :class:`ConcatVecEnv`
    joins them. Env ``i`` of the whole is then seeded ``seed + i`` too, and no two share a seed.

    :param env_kwargs: keyword arguments of ``gym.make("MecanumTrack-v0", ...)``.
    :param residual: the composition with a base controller, or None for a pure-RL agent.
    :param num_envs: the number of envs, the mixture's included.
    :param seed: the first env's seed at the first reset (None: fresh entropy).
    :param native: one batch of the native vector env (:func:`agents.residual_vec_env`, or
        :class:`agents.NativeVecEnv` for a pure-RL agent) under ``VecMonitor``, without the
        physical ``info`` entries, which training does not read. ``False``: SB3's ``DummyVecEnv``
        of ``Monitor(make_env(...))``, one env after the other; the same transitions, slower.
    :param reward: the training reward of a residual agent (None: the env's).
    :param mixture: ``(n_envs, env_kwargs)`` of each group of envs on other arguments (another
        scenario), the same residual and reward; empty: every env on ``env_kwargs``, one part.
    :raises ValueError: a training reward without a residual, or a mixture that leaves
        ``env_kwargs`` no env.
    """
    groups = [(int(n), dict(kwargs)) for n, kwargs in mixture]
    main = num_envs - sum(n for n, _ in groups)
    if groups and min(n for n, _ in groups) < 1:
        raise ValueError(f"a mixture needs at least one env in each group, got {[n for n, _ in groups]}")
    if groups and main < 1:
        raise ValueError(
            f"a mixture of {[n for n, _ in groups]} envs leaves none of num_envs={num_envs} to the main env"
        )
    if groups:
        parts, offset = [], 0
        for n, kwargs in [(main, dict(env_kwargs)), *groups]:
            first = None if seed is None else seed + offset
            parts.append(make_training_envs(kwargs, residual, n, seed=first, native=native, reward=reward))
            offset += n
        return ConcatVecEnv(parts)
    if not native:
        return make_vec_env(lambda: make_env(env_kwargs, residual, reward), n_envs=num_envs, seed=seed)
    if residual is None:
        if reward is not None:
            raise ValueError("a training reward needs a residual composition (residual: ...)")
        return VecMonitor(make_native_vec_env(num_envs, seed=seed, physical_info=False, **dict(env_kwargs)))
    return VecMonitor(
        residual_vec_env(num_envs, env_kwargs, residual, seed=seed, physical_info=False, reward=reward)
    )


def observation_shape(residual: ResidualSpec | None) -> tuple[int, ...]:
    """The agent's observation shape: the env's, plus the base action and the history if observed."""
    return (OBS_SIZE if residual is None else residual.observation_size,)


def action_shape(residual: ResidualSpec | None) -> tuple[int, ...]:
    """The agent's action shape: the env's torques, plus the reference and time shifts the residual has."""
    return (ACTION_SIZE if residual is None else residual.action_size,)


def _shape(value: Any, where: str) -> tuple[int, ...]:
    """A shape: a sequence of whole numbers >= 1."""
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"{where} must be a list of whole numbers, got {value!r}")
    return tuple(check_int(n, f"{where}[{i}]", at_least=1) for i, n in enumerate(value))


@dataclass(frozen=True)
class PolicySpec(Checked):
    """What is saved beside a model to rebuild its policy (``NAME.json``).

    :param algorithm: ``"sac"``, ``"td3"`` or ``"ppo"``.
    :param env: keyword arguments of ``gym.make("MecanumTrack-v0", ...)`` trained with (scenario
        and overrides, plain data).
    :param residual: the composition with a base controller, or None for a pure-RL agent.
    :param observation_shape: the model's observation shape.
    :param action_shape: the model's action shape.
    :param vecnormalize: file name (beside the model) of the VecNormalize statistics, or None.
    """

    algorithm: str = checked(check=check_algorithm)
    env: dict[str, Any] = checked(check=check_env_kwargs)
    residual: ResidualSpec | None = checked(None, nested(ResidualSpec, optional=True))
    observation_shape: tuple[int, ...] = checked((OBS_SIZE,), _shape)
    action_shape: tuple[int, ...] = checked((ACTION_SIZE,), _shape)
    vecnormalize: str | None = checked(None, optional(text()))

    def to_dict(self) -> dict[str, Any]:
        """Plain data for JSON."""
        values = asdict(self)
        values["observation_shape"] = list(self.observation_shape)
        values["action_shape"] = list(self.action_shape)
        return values

    @classmethod
    def from_dict(cls, values: Any) -> PolicySpec:
        """From plain data.

        :raises ValueError: an unknown key or an invalid value.
        """
        return cls(**check_fields(cls, values, "policy description", noun="key"))


def _paths(path: str | Path) -> tuple[Path, Path]:
    """The model zip and its JSON for a path given with or without ``.zip``."""
    path = Path(path)
    stem = path.with_suffix("") if path.suffix == ".zip" else path
    return stem.with_name(stem.name + ".zip"), stem.with_name(stem.name + ".json")


def save_policy(
    model: BaseAlgorithm, path: str | Path, spec: PolicySpec, vec_normalize: VecNormalize | None = None
) -> Path:
    """Save ``model`` as ``path`` (``.zip``), its description as JSON and its VecNormalize if any.

    :returns: the path of the zip.
    """
    zip_path, json_path = _paths(path)
    zip_path.parent.mkdir(parents=True, exist_ok=True)
    model.save(zip_path)
    if vec_normalize is not None:
        name = zip_path.stem + "_vecnormalize.pkl"
        vec_normalize.save(str(zip_path.with_name(name)))
        spec = replace(spec, vecnormalize=name)
    json_path.write_text(json.dumps(spec.to_dict(), indent=2) + "\n")
    return zip_path


class LearnedPolicy:
    """A trained SB3 model behind the scripted controllers' ``predict`` interface.

    ``predict`` takes the env's observations, of shape ``(15,)`` or ``(B, 15)``, and returns the
    action applied to the env: for a residual agent ``clip(a_base + scale * a_residual, -1, 1)``,
    with the base controller run on the same observations and the agent observing what
    :class:`ResidualComposition` gives it (the base action, the history); the base controller's
    memory and the history are cleared where ``episode_start`` is true, as for the scripted
    controllers.

    :param model: the SB3 model.
    :param spec: its description.
    :param env: the env (single or vector) it runs on; the base controller reads the nominal
        robot, torque limit and control period from it.
    :param vec_normalize: observation normalisation of the model, or None.
    """

    def __init__(
        self,
        model: BaseAlgorithm,
        spec: PolicySpec,
        env: Any,
        vec_normalize: VecNormalize | None = None,
    ) -> None:
        self.model = model
        self.spec = spec
        self.vec_normalize = vec_normalize
        residual = spec.residual
        self.composition = None
        if residual is not None:
            self.composition = ResidualComposition(make_base_policy(residual, env), residual)
        self._layers_of: object = None  # the policy object whose actor layers _layers lists
        self._layers: list[Layer] | None = None
        self._device = torch.device("cpu")

    def predict(
        self,
        observation: NDArray[np.floating],
        state: Any = None,
        episode_start: NDArray[np.bool_] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.floating], Any]:
        """The env actions for a batch of observations; ``state`` is passed through.

        :raises ValueError: observations not of the MecanumTrack-v0 layout.
        """
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        if batch.ndim != 2 or batch.shape[1] != OBS_SIZE:
            raise ValueError(
                f"expected observations of shape ({OBS_SIZE},) or (B, {OBS_SIZE}), got {obs.shape}"
            )
        agent_obs = batch
        if self.composition is not None:
            start = None if episode_start is None else np.atleast_1d(np.asarray(episode_start, dtype=bool))
            agent_obs = self.composition.observe(batch, start)
        if self.vec_normalize is not None:
            agent_obs = np.asarray(self.vec_normalize.normalize_obs(agent_obs))
        action: NDArray[np.floating] = self._model_action(agent_obs, deterministic)
        if self.composition is not None:
            action = self.composition.compose(action)
        return (action[0] if single else action), state

    def _model_action(self, agent_obs: NDArray[np.floating], deterministic: bool) -> NDArray[np.float32]:
        """``model.predict(agent_obs, deterministic=deterministic)[0]`` for a batch, bit for bit.

        SB3's ``predict`` switches the network to evaluation mode at every call, which walks all
        its modules, and builds the action distribution to take its mode; on a small batch each
        costs more than the network itself. Here the mode is switched only when the network is in
        training mode, and a deterministic action is the chain of the actor's layers
        (:func:`agents.actor.actor_layers`, listed once per policy object, with its device). The
        rest is ``predict``'s: no gradients, then clipping (or unscaling a squashed output) to the
        action space.
        """
        policy = self.model.policy
        if policy is not self._layers_of:
            self._layers_of, self._layers, self._device = policy, actor_layers(policy), policy.device
        if policy.training:
            policy.set_training_mode(False)
        with torch.inference_mode():
            obs = torch.as_tensor(agent_obs, device=self._device)
            if deterministic and self._layers is not None:
                tensor = run_layers(self._layers, obs)
            else:
                tensor = policy._predict(obs, deterministic)
        action = tensor.cpu().numpy().reshape((-1, *self.spec.action_shape))
        if policy.squash_output:
            return policy.unscale_action(action)
        space = policy.action_space
        assert isinstance(space, spaces.Box)  # MecanumTrack-v0's torques
        return np.clip(action, space.low, space.high)

    @property
    def base(self) -> BasePolicy | None:
        """The base controller of a residual agent (None for a pure-RL agent)."""
        return None if self.composition is None else self.composition.base

    def reset(self) -> None:
        """Clear the base controller's memory and the history."""
        if self.composition is not None:
            self.composition.reset()


def _observation_size(env: Any) -> tuple[int, ...]:
    space = getattr(env, "single_observation_space", None) or env.observation_space
    return tuple(space.shape)


def load_policy(path: str | Path, env: Any = None) -> LearnedPolicy:
    """Load a policy saved by :func:`save_policy` (the model zip, its JSON and VecNormalize file).

    :param path: the model zip, with or without ``.zip``.
    :param env: the MecanumTrack-v0 env (single or vector) the policy will run on; None builds the
        env it was trained with.
    :raises FileNotFoundError: the zip, its JSON or its VecNormalize file is missing.
    :raises ValueError: an invalid JSON, or a model whose observation or action layout differs
        from the description or from the env.
    """
    zip_path, json_path = _paths(path)
    for needed in (zip_path, json_path):
        if not needed.is_file():
            raise FileNotFoundError(f"no such policy file: {needed}")
    try:
        spec = PolicySpec.from_dict(json.loads(json_path.read_text()))
    except (json.JSONDecodeError, TypeError) as error:
        raise ValueError(f"{json_path} is not a valid policy description: {error}") from error
    expected = observation_shape(spec.residual), action_shape(spec.residual)
    if (spec.observation_shape, spec.action_shape) != expected:
        raise ValueError(
            f"{json_path} declares observation shape {spec.observation_shape} and action shape "
            f"{spec.action_shape}; its residual settings need {expected[0]} and {expected[1]}"
        )
    model = algorithm_class(spec.algorithm).load(zip_path, device="cpu")
    got = (tuple(model.observation_space.shape or ()), tuple(model.action_space.shape or ()))
    if got != (spec.observation_shape, spec.action_shape):
        raise ValueError(
            f"model {zip_path} has observation shape {got[0]} and action shape {got[1]}, but "
            f"{json_path} describes {spec.observation_shape} and {spec.action_shape}"
        )
    if env is None:
        env = MecanumTrackEnv(**spec.env)
    elif _observation_size(env) != (OBS_SIZE,):
        raise ValueError(
            f"the env's observation shape is {_observation_size(env)}; the policy {zip_path} "
            f"needs the MecanumTrack-v0 layout ({OBS_SIZE},)"
        )
    vec_normalize = None
    if spec.vecnormalize is not None:
        vn_path = zip_path.with_name(spec.vecnormalize)
        if not vn_path.is_file():
            raise FileNotFoundError(f"no such VecNormalize file: {vn_path} (named by {json_path})")
        vec_normalize = VecNormalize.load(
            str(vn_path), DummyVecEnv([lambda: make_env(spec.env, spec.residual)])
        )
        vec_normalize.training = False
    return LearnedPolicy(model, spec, getattr(env, "unwrapped", env), vec_normalize)
