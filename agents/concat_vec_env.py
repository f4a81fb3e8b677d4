"""Several SB3 ``VecEnv``s seen as one: :class:`ConcatVecEnv`.

The parts keep their own envs, wrappers and scenarios; the concatenation numbers their envs one
part after the other (part 0's envs first), so that env ``i`` of the whole is env ``i - offset``
of the part whose range holds ``i``. Each call is passed on to the parts and their answers
joined in that order: ``step_async`` splits the actions by rows, ``step_wait`` and ``reset``
concatenate observations, rewards and dones and join the info lists, ``reset_infos`` is the
parts' lists joined after every reset and step, and ``seed``, ``set_options``, ``get_attr``,
``set_attr``, ``env_method`` and ``env_is_wrapped`` go to the parts that hold the indices asked.

It lets one agent train on a mixture of scenarios (``mixture`` in ``mecanum-train``'s configs): a
native batch of each scenario, all stepped as one ``VecEnv`` under ``VecNormalize``.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

__all__ = ["ConcatVecEnv"]


def _concatenate(parts: Sequence[VecEnvObs]) -> VecEnvObs:
    """The parts' observations, row after row: arrays, or dicts or tuples of arrays, as the space."""
    first = parts[0]
    if isinstance(first, dict):
        return {key: np.concatenate([part[key] for part in parts]) for key in first}  # type: ignore[call-overload]
    if isinstance(first, tuple):
        return tuple(np.concatenate([part[k] for part in parts]) for k in range(len(first)))  # type: ignore[index]
    return np.concatenate(parts)  # type: ignore[arg-type]


def _describe(space: gym.Space[Any], other: gym.Space[Any]) -> str:
    """A space in a few words: its kind, shape and dtype; more where only the rest tells it from ``other``."""

    def words(s: gym.Space[Any]) -> str:
        return f"{type(s).__name__} of shape {s.shape}, {s.dtype}"

    text = words(space)
    if text != words(other):
        return text
    if isinstance(space, spaces.Box):
        return f"{text}, low {space.low.tolist()}, high {space.high.tolist()}"
    return repr(space)


class ConcatVecEnv(VecEnv):
    """SB3 ``VecEnv``s with the same spaces, as one ``VecEnv`` whose envs are theirs in order.

    The parts may be of any kind (``DummyVecEnv``, a native batch under ``VecMonitor``...); they
    are stepped one after the other, each with its rows of the actions. Their render modes must
    agree (SB3's ``VecEnv`` asks one of all its envs).

    :param venvs: the parts, at least one; env ``i`` of the concatenation is env ``i - offset``
        of the part whose envs ``offset, ..., offset + num_envs - 1`` hold ``i``.
    :raises ValueError: no part, or a part whose observation or action space differs from the
        first part's.
    """

    def __init__(self, venvs: Sequence[VecEnv]) -> None:
        parts = list(venvs)
        if not parts:
            raise ValueError("ConcatVecEnv needs at least one VecEnv")
        first = parts[0]
        for k, venv in enumerate(parts[1:], start=1):
            for what in ("observation_space", "action_space"):
                mine, theirs = getattr(venv, what), getattr(first, what)
                if mine != theirs:
                    raise ValueError(
                        f"ConcatVecEnv needs parts with the same spaces: part {k}'s {what} "
                        f"({_describe(mine, theirs)}) differs from part 0's ({_describe(theirs, mine)})"
                    )
        self.venvs = parts
        counts = [venv.num_envs for venv in parts]
        #: The index of each part's first env in the concatenation.
        self.offsets = [int(n) for n in np.cumsum([0, *counts[:-1]])]
        super().__init__(sum(counts), first.observation_space, first.action_space)
        self._join_reset_infos()

    def _join_reset_infos(self) -> None:
        self.reset_infos = [info for venv in self.venvs for info in venv.reset_infos]

    def _rows(self, k: int) -> slice:
        """The rows of part ``k`` in the concatenation's batches."""
        return slice(self.offsets[k], self.offsets[k] + self.venvs[k].num_envs)

    def _by_part(self, indices: VecEnvIndices) -> list[tuple[int, list[int], list[int]]]:
        """``(part, local indices, positions in the answer)`` for each part that holds some of ``indices``.

        :raises ValueError: an index out of range.
        """
        chosen = [int(i) for i in self._get_indices(indices)]
        bad = [i for i in chosen if not 0 <= i < self.num_envs]
        if bad:
            raise ValueError(f"env indices {bad} out of range for {self.num_envs} envs")
        groups: dict[int, tuple[list[int], list[int]]] = {}
        for position, i in enumerate(chosen):
            k = bisect.bisect_right(self.offsets, i) - 1
            local, positions = groups.setdefault(k, ([], []))
            local.append(i - self.offsets[k])
            positions.append(position)
        return [(k, local, positions) for k, (local, positions) in sorted(groups.items())]

    def _gather(self, indices: VecEnvIndices, ask: Callable[[VecEnv, list[int]], list[Any]]) -> list[Any]:
        """``ask(part, local_indices)`` of each part concerned, the answers in the order of ``indices``."""
        parts = self._by_part(indices)
        out: list[Any] = [None] * sum(len(positions) for _, _, positions in parts)
        for k, local, positions in parts:
            answers = ask(self.venvs[k], local)
            for position, answer in zip(positions, answers, strict=True):
                out[position] = answer
        return out

    def reset(self) -> VecEnvObs:
        """Reset every part (with the seeds and options set since the last reset)."""
        obs = _concatenate([venv.reset() for venv in self.venvs])
        self._join_reset_infos()
        return obs

    def step_async(self, actions: NDArray[Any]) -> None:
        """Send each part its rows of ``actions``.

        :raises ValueError: not one action per env.
        """
        if len(actions) != self.num_envs:
            raise ValueError(f"expected {self.num_envs} actions (one per env), got {len(actions)}")
        for k, venv in enumerate(self.venvs):
            venv.step_async(actions[self._rows(k)])

    def step_wait(self) -> VecEnvStepReturn:
        """The parts' steps joined: observations, rewards and dones concatenated, infos one list."""
        results = [venv.step_wait() for venv in self.venvs]
        infos = [info for _, _, _, part in results for info in part]
        obs = _concatenate([result[0] for result in results])
        rewards = np.concatenate([result[1] for result in results])
        dones = np.concatenate([result[2] for result in results])
        self._join_reset_infos()
        return obs, rewards, dones, infos

    def close(self) -> None:
        """Close every part."""
        for venv in self.venvs:
            venv.close()

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed env ``i`` with ``seed + i`` at the next reset, as SB3's ``VecEnv.seed`` does.

        Part ``k`` is seeded ``seed + offsets[k]``, so that it seeds its env ``j`` with ``seed +
        offsets[k] + j``.

        :param seed: the first env's seed; None draws one, as SB3 does.
        :returns: the parts' answers, joined.
        """
        if seed is None:
            seed = int(np.random.randint(0, np.iinfo(np.uint32).max, dtype=np.uint32))
        parts = zip(self.venvs, self.offsets, strict=True)
        return [s for venv, offset in parts for s in venv.seed(seed + offset)]

    def set_options(self, options: list[dict[str, Any]] | dict[str, Any] | None = None) -> None:
        """Options for the next reset: one dict for every env, or one per env (split by part).

        :raises ValueError: a list of options that is not one per env.
        """
        if options is None or isinstance(options, dict):
            for venv in self.venvs:
                venv.set_options(options)
            return
        if len(options) != self.num_envs:
            raise ValueError(f"expected {self.num_envs} option dicts (one per env), got {len(options)}")
        for k, venv in enumerate(self.venvs):
            venv.set_options(list(options[self._rows(k)]))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The envs' values of an attribute, each asked of its part.

        :raises ValueError: an index out of range.
        """
        return self._gather(indices, lambda venv, local: venv.get_attr(attr_name, local))

    def has_attr(self, attr_name: str) -> bool:
        """Whether every part has the attribute."""
        return all(venv.has_attr(attr_name) for venv in self.venvs)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute of the envs, each through its part.

        :raises ValueError: an index out of range.
        """
        for k, local, _ in self._by_part(indices):
            self.venvs[k].set_attr(attr_name, value, local)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        """Call a method of the envs, each through its part; the answers in the order of ``indices``.

        :raises ValueError: an index out of range.
        """
        return self._gather(
            indices,
            lambda venv, local: venv.env_method(method_name, *method_args, indices=local, **method_kwargs),
        )

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """Whether each env is wrapped by ``wrapper_class``, as its part answers.

        :raises ValueError: an index out of range.
        """
        return self._gather(indices, lambda venv, local: venv.env_is_wrapped(wrapper_class, local))

    def get_images(self) -> Sequence[NDArray[np.uint8] | None]:
        """The parts' images, joined (SB3's ``render`` tiles them)."""
        return [image for venv in self.venvs for image in venv.get_images()]
