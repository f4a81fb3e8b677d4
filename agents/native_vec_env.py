"""Stable-Baselines3's ``VecEnv`` interface over the native vector env of ``MecanumTrack-v0``.

SB3 does not train on a Gymnasium ``VectorEnv``. Its ``DummyVecEnv`` over N single envs steps the
robots one after the other in Python; :class:`NativeVecEnv` hands SB3 the compiled batch of
:class:`mecanum_gym.envs.vector_env.MecanumTrackVectorEnv` instead and gives, step for step and bit for
bit, what ``DummyVecEnv`` over N single envs with the same seeds gives:

- ``step_wait`` returns ``(obs, rewards, dones, infos)`` with float32 rewards and a list of one
  info dict per robot. A robot whose episode ended is reset at once (SB3's convention; the
  native env itself resets at the next step), its info holds ``terminal_observation``, and
  ``TimeLimit.truncated`` tells a truncation from a termination.
- ``seed(seed)`` and ``set_options(options)`` apply at the next ``reset()``: robot ``i`` gets
  ``seed + i``. Episodes restarted inside ``step_wait`` continue each robot's generator.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from mecanum_gym import MAX_EPISODE_STEPS
from mecanum_gym.envs.vector_env import MecanumTrackVectorEnv

__all__ = ["NativeVecEnv", "make_native_vec_env"]


class NativeVecEnv(VecEnv):
    """SB3 ``VecEnv`` over a :class:`~mecanum_gym.envs.vector_env.MecanumTrackVectorEnv`.

    :param venv: the native vector env, e.g. ``gymnasium.make_vec("MecanumTrack-v0", num_envs=8)``.
    :param physical_info: copy the physical ``info`` entries (time, pose, reference, wheel_speeds,
        torque, disturbance, saturated) into every robot's info dict each step, as the single env
        gives them. ``False`` keeps only SB3's entries and ``termination_reason``, which saves
        about a microsecond per robot and step in large batches.
    :raises ValueError: ``venv`` is not a ``MecanumTrackVectorEnv``.
    """

    def __init__(self, venv: MecanumTrackVectorEnv, physical_info: bool = True) -> None:
        if not isinstance(venv, MecanumTrackVectorEnv):
            raise ValueError(
                f"NativeVecEnv needs a MecanumTrackVectorEnv (gymnasium.make_vec('MecanumTrack-v0', ...)), "
                f"got {type(venv).__name__}"
            )
        self.venv = venv
        self.physical_info = bool(physical_info)
        self._actions: NDArray[Any] | None = None
        #: The vector env's batched info of the last step (``{key, _key}`` arrays), taken before
        #: the robots whose episode ended are reset: the physical entries of every robot's step.
        self.step_infos: dict[str, Any] = {}
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    def reset(self) -> NDArray[np.float32]:
        """Reset every robot with the seeds and options set since the last reset, then clear them."""
        # set_options(dict) stores one deep copy shared by every robot: group robots by identity.
        groups: dict[int, tuple[dict[str, Any], list[int]]] = {}
        for i, options in enumerate(self._options):
            groups.setdefault(id(options), (options, []))[1].append(i)
        obs = None
        for options, members in groups.values():
            mask = np.zeros(self.num_envs, dtype=bool)
            mask[members] = True
            obs, infos = self.venv.reset(seed=list(self._seeds), options={**options, "reset_mask": mask})
            rows = np.asarray(members)
            for i, info in zip(rows, self._split_infos(infos, rows), strict=True):
                self.reset_infos[i] = info
        self._reset_seeds()
        self._reset_options()
        assert obs is not None  # num_envs >= 1, so there is at least one group
        return obs

    def step_async(self, actions: NDArray[Any]) -> None:
        self._actions = actions

    def step_wait(
        self,
    ) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.bool_], list[dict[str, Any]]]:
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        actions, self._actions = self._actions, None
        obs, rewards, terminated, truncated, step_infos = self.venv.step(actions)
        self.step_infos = step_infos
        dones = terminated | truncated
        infos = self._split_infos(step_infos, np.arange(self.num_envs))
        for info, flag in zip(infos, (truncated & ~terminated).tolist(), strict=True):
            info["TimeLimit.truncated"] = flag
        ended = np.flatnonzero(dones)
        if ended.size:
            for i in ended:
                infos[i]["terminal_observation"] = obs[i]
            obs, reset_infos = self.venv.reset(options={"reset_mask": dones})
            for i, info in zip(ended, self._split_infos(reset_infos, ended), strict=True):
                self.reset_infos[i] = info
        return obs, rewards.astype(np.float32), dones, infos

    def _split_infos(self, infos: dict[str, Any], rows: NDArray[np.intp]) -> list[dict[str, Any]]:
        """Per-robot info dicts for ``rows`` from the vector env's ``{key, _key}`` layout.

        Scalars become Python floats and bools and vectors stay float64 arrays, as in the single
        env's info.
        """
        indices = rows.tolist()
        out: list[dict[str, Any]] = [{} for _ in indices]
        for key, values in infos.items():
            if key.startswith("_") or not (self.physical_info or key == "termination_reason"):
                continue
            column = values.tolist() if values.ndim == 1 and values.dtype != object else list(values)
            present = infos[f"_{key}"].tolist()
            for info, i in zip(out, indices, strict=True):
                if present[i]:
                    info[key] = column[i]
        return out

    def close(self) -> None:
        self.venv.close()

    def checked_indices(self, indices: VecEnvIndices) -> list[int]:
        """The robot indices of ``indices`` (None: all).

        :raises ValueError: an index out of range.
        """
        chosen = [int(i) for i in self._get_indices(indices)]
        bad = [i for i in chosen if not 0 <= i < self.num_envs]
        if bad:
            raise ValueError(f"env indices {bad} out of range for {self.num_envs} envs")
        return chosen

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The robots' values of an attribute, by ``MecanumTrackVectorEnv.get_attr``.

        ``observation_space`` and ``action_space`` are one robot's spaces, as for a single env.

        :raises AttributeError: the vector env has no such attribute.
        """
        values = self.venv.get_attr(attr_name)
        return [values[i] for i in self.checked_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Not supported: the robots share one scenario and configuration.

        :raises NotImplementedError: always.
        """
        raise NotImplementedError(
            f"cannot set {attr_name!r} on some robots of a NativeVecEnv: they share one scenario and "
            "configuration; build a new env with the arguments you want"
        )

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        """Not supported: there is no env object per robot.

        :raises NotImplementedError: always.
        """
        raise NotImplementedError(
            f"a NativeVecEnv has no per-robot env on which to call {method_name!r}; "
            "call the MecanumTrackVectorEnv in NativeVecEnv.venv directly"
        )

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """``False`` for every index: no Gymnasium wrapper sits on the robots of the native env."""
        return [False for _ in self.checked_indices(indices)]

    def get_images(self) -> Sequence[NDArray[np.uint8] | None]:
        """Not supported: the native vector env does not render.

        :raises NotImplementedError: always.
        """
        raise NotImplementedError(
            "the native vector env does not render; render a single MecanumTrack-v0 env"
        )


def make_native_vec_env(
    num_envs: int, seed: int | None = None, physical_info: bool = True, **env_kwargs: Any
) -> NativeVecEnv:
    """A :class:`NativeVecEnv` of ``num_envs`` robots, like SB3's ``make_vec_env`` for the single env.

    :param num_envs: the number of robots.
    :param seed: robot ``i`` gets ``seed + i`` at the first reset (None: fresh entropy).
    :param physical_info: see :class:`NativeVecEnv`.
    :param env_kwargs: the single env's arguments (``scenario``, overrides, config fields) and
        ``max_episode_steps``, by default the registered one that ``gymnasium.make`` applies to each
        single env of ``make_vec_env``.
    """
    env_kwargs.setdefault("max_episode_steps", MAX_EPISODE_STEPS)
    venv = NativeVecEnv(MecanumTrackVectorEnv(num_envs=num_envs, **env_kwargs), physical_info=physical_info)
    if seed is not None:
        venv.seed(seed)
    return venv
