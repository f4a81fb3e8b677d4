"""The native vector twin of ``MecanumTrack-v0``: N robots in one compiled batch.

It behaves as ``gymnasium.vector.SyncVectorEnv`` over N single envs made by ``gymnasium.make``,
step for step and bit for bit: the same per-robot seeding (``seed + i``, ``np_random_seed`` one
seed per robot), the same next-step autoreset, the same ``info`` layout (each key with its ``_key``
mask), the same ``TimeLimit`` (``max_episode_steps``), the same errors on bad input. Only the loop
over robots moves into the kernel.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from mecanum_gym.envs.arguments import check_real_dtype, split_kwargs
from mecanum_gym.envs.interface import ControlInterface
from mecanum_gym.envs.observation import observation_space
from mecanum_gym.envs.simulator import BatchSimulator
from mecanum_gym.scenario.scenarios import Scenario, reset_options

__all__ = ["MecanumTrackVectorEnv"]

#: What a single env's ``observation_space`` and ``action_space`` are in the vector env.
_SINGLE_SPACES = {"observation_space": "single_observation_space", "action_space": "single_action_space"}


class MecanumTrackVectorEnv(ControlInterface, VectorEnv):
    """``num_envs`` robots of ``MecanumTrack-v0``, stepped together.

    Takes the single env's arguments (see ``mecanum_gym.MecanumTrackEnv``) and ``num_envs``.
    Every robot draws its own episode (true plant, trajectory, disturbance, start) from its own
    generator. Rendering is not supported: render a single env.

    The robots are rows of one batch, not env objects: they share one scenario and config.
    ``get_attr`` gives one value per robot (``np_random`` and ``np_random_seed`` are each robot's;
    ``observation_space`` and ``action_space`` one robot's space; any other attribute is the vector
    env's), ``set_attr`` sets a robot's ``np_random`` or a new attribute of the robots' own, and
    ``call`` reads as ``get_attr`` does (there is no per-robot method to call).

    :param num_envs: the number of robots.
    :param scenario: preset name, mapping or ``Scenario``.
    :param render_mode: must be ``None``.
    :param max_episode_steps: truncate every robot's episode after this many steps, as
        ``gymnasium.make``'s ``TimeLimit`` does for the single env (``gymnasium.make_vec`` passes
        the registered 3000); ``None`` or ``-1``: only the env's own truncation at
        ``duration / control_period``. The earlier of the two ends an episode.
    :raises TypeError: ``max_episode_steps`` is not an int (as ``TimeLimit``).
    :raises ValueError: ``max_episode_steps`` is 0 or below -1, or a bad env argument.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        scenario: str | dict[str, Any] | Scenario = "paper",
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        **kwargs: Any,
    ) -> None:
        if render_mode is not None:
            raise ValueError("the vector env does not render; render a single MecanumTrack-v0 env")
        if max_episode_steps is not None and not isinstance(max_episode_steps, int):
            raise TypeError(
                f"max_episode_steps must be an int or None, got {type(max_episode_steps).__name__}"
            )
        if max_episode_steps is not None and max_episode_steps != -1 and max_episode_steps <= 0:
            raise ValueError(
                f"max_episode_steps must be positive (or -1 or None: no limit), got {max_episode_steps}"
            )
        self.scenario, self.config = split_kwargs(scenario, kwargs)
        self.sim = BatchSimulator(self.scenario, self.config, num_envs)
        self.max_episode_steps = None if max_episode_steps in (None, -1) else max_episode_steps
        self._episode_steps = min(self.sim.max_steps, self.max_episode_steps or self.sim.max_steps)
        self.num_envs = self.sim.num_rows
        self.render_mode = None
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self.single_observation_space = observation_space(self.config.error_bound)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._seeds: list[int] = [-1] * self.num_envs
        self._robot_attrs: dict[str, list[Any]] = {}
        self._has_reset = np.zeros(self.num_envs, dtype=bool)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._info_copies = FreshCopies(self.sim.info_arrays())

    def _rng(self, i: int) -> np.random.Generator:
        """Robot ``i``'s generator, made from fresh entropy on first use (as ``Env.np_random``)."""
        rng = self._rngs[i]
        if rng is None:
            rng, self._seeds[i] = seeding.np_random()
            self._rngs[i] = rng
        return rng

    @property  # type: ignore[misc]  # read-only, as SyncVectorEnv's
    def np_random(self) -> tuple[np.random.Generator, ...]:  # type: ignore[override]
        """Each robot's generator, as ``SyncVectorEnv.np_random``."""
        return tuple(self._rng(i) for i in range(self.num_envs))

    @property
    def np_random_seed(self) -> tuple[int, ...]:  # type: ignore[override]
        """Each robot's seed (-1 for a generator set through ``set_attr``), as ``SyncVectorEnv``."""
        self.np_random  # noqa: B018  (makes the missing generators, as Env.np_random_seed does)
        return tuple(self._seeds)

    def _load(self, rows: NDArray[np.intp], options: dict[str, Any] | None) -> None:
        indices = [int(i) for i in rows]
        self.sim.load(indices, [self.scenario.draw(self._rng(i), options) for i in indices])

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset every robot, or those of ``options["reset_mask"]``.

        :param seed: ``None``, an int (robot ``i`` gets ``seed + i``) or one seed per robot.
        :param options: the single env's options, applied to every robot reset, and
            ``reset_mask``, a ``(num_envs,)`` bool array of the robots to reset.
        """
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed list must have num_envs={self.num_envs} entries, got {len(seeds)}")
        options = reset_options(options)
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, dtype=bool)
        else:
            self._check_reset_mask(mask)
        rows = np.flatnonzero(mask)
        for i in rows:
            if seeds[i] is not None:
                self._rngs[i], self._seeds[i] = seeding.np_random(seeds[i])
        self._load(rows, options or None)
        self._has_reset[rows] = True
        self._autoreset[rows] = False
        return self.sim.obs.copy(), self._infos(rows)

    def _check_reset_mask(self, mask: Any) -> None:
        """The checks, error types and messages of ``SyncVectorEnv.reset``."""
        if not isinstance(mask, np.ndarray):
            raise TypeError(f"`options['reset_mask']` must be a numpy array, got {type(mask)}")
        if mask.shape != (self.num_envs,):
            raise ValueError(
                f"`options['reset_mask']` must have shape `({self.num_envs},)`, got {mask.shape}"
            )
        if mask.dtype != np.bool_:
            raise TypeError(f"`options['reset_mask']` must have `dtype=np.bool_`, got {mask.dtype}")
        if not np.any(mask):
            raise ValueError(
                "`options['reset_mask']` must contain a boolean array with at least one True value, "
                f"got reset_mask={mask}"
            )

    def step(
        self, actions: NDArray[np.float32]
    ) -> tuple[
        NDArray[np.float32], NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]
    ]:
        """Step every robot; those whose episode ended at the last step are reset instead.

        :raises gymnasium.error.ResetNeeded: some robot was never reset.
        :raises TypeError: ``actions`` is a scalar (as ``SyncVectorEnv``).
        :raises ValueError: a wrong shape, or an entry that is not a finite real number.
        """
        if not self._has_reset.all():
            raise ResetNeeded(
                f"Cannot call step() before reset(): robots {np.flatnonzero(~self._has_reset).tolist()} "
                "were never reset"
            )
        actions = np.asarray(actions)
        if actions.ndim == 0:
            raise TypeError(f"Unable to iterate over the following elements: {actions}")
        if actions.shape != (self.num_envs, 4):
            raise ValueError(f"actions must have shape ({self.num_envs}, 4), got {actions.shape}")
        check_real_dtype(actions, "actions")
        restart = np.flatnonzero(self._autoreset)
        self.sim.step(actions, ~self._autoreset if restart.size else None)
        if restart.size:
            self._load(restart, None)
        terminated = self.sim.terminated
        truncated = self.sim.batch.steps >= self._episode_steps
        self._autoreset = terminated | truncated
        return self.sim.obs.copy(), self.sim.reward.copy(), terminated, truncated, self._infos(None)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """One value of attribute ``name`` per robot, as ``SyncVectorEnv.get_attr``.

        ``np_random`` and ``np_random_seed`` are each robot's, ``observation_space`` and
        ``action_space`` one robot's space, an attribute set by :meth:`set_attr` each robot's value,
        and any other attribute the vector env's, shared by every robot.

        :raises AttributeError: no such attribute.
        """
        if name in ("np_random", "np_random_seed"):
            return getattr(self, name)
        if name in self._robot_attrs:
            return tuple(self._robot_attrs[name])
        value = getattr(self, _SINGLE_SPACES.get(name, name))
        return (value,) * self.num_envs

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """As ``SyncVectorEnv.call``: the value of ``name`` per robot.

        A function that :meth:`set_attr` gave the robots is called with ``args`` and ``kwargs``.

        :raises NotImplementedError: ``name`` is a method of the vector env (the robots are rows
            of one batch, with no methods of their own).
        """
        values = self.get_attr(name)
        if name in self._robot_attrs:
            return tuple(v(*args, **kwargs) if callable(v) else v for v in values)
        if callable(values[0]):
            raise NotImplementedError(
                f"the robots of MecanumTrackVectorEnv are rows of one batch with no {name!r} of their "
                "own; call it on the vector env itself"
            )
        return values

    def set_attr(self, name: str, values: list[Any] | tuple[Any, ...] | Any) -> None:
        """As ``SyncVectorEnv.set_attr``: one value per robot (a list or tuple) or one for all.

        ``np_random`` replaces the robots' generators (their seed becomes -1, as ``Env``'s); any
        name that is not an attribute of the vector env becomes an attribute of each robot, read
        back by :meth:`get_attr` and :meth:`call`.

        :raises ValueError: a list or tuple whose length is not ``num_envs``.
        :raises TypeError: an ``np_random`` that is not a ``numpy.random.Generator``.
        :raises NotImplementedError: ``name`` is an attribute of the vector env: the robots share
            one scenario and config (build a new env with the values you want).
        """
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(
                "Values must be a list or tuple with length equal to the number of environments. "
                f"Got `{len(values)}` values for {self.num_envs} environments."
            )
        if name == "np_random":
            for rng in values:
                if not isinstance(rng, np.random.Generator):
                    raise TypeError(f"np_random must be a numpy.random.Generator, got {type(rng).__name__}")
            self._rngs = list(values)
            self._seeds = [-1] * self.num_envs
        elif name in self._robot_attrs or not hasattr(self, name):
            self._robot_attrs[name] = list(values)
        else:
            raise NotImplementedError(
                f"cannot set {name!r} per robot: the robots of MecanumTrackVectorEnv share one scenario "
                "and config; build a new env with the arguments you want"
            )

    def _infos(self, rows: NDArray[np.intp] | None) -> dict[str, Any]:
        """The info of ``SyncVectorEnv`` layout for ``rows`` (None: every robot).

        Every array is the caller's own: later steps never change it (see :class:`FreshCopies`).
        """
        sim = self.sim
        infos = self._info_copies(sim.info_arrays())
        # one mask per key and one for termination_reason, each its own row of one allocation
        masks = np.zeros((len(infos) + 1, self.num_envs), dtype=bool)
        *key_masks, ended = masks
        if rows is None:
            masks[:-1] = True
        else:
            masks[:-1, rows] = True
            others = ~key_masks[0]
            for values in infos.values():
                values[others] = 0
        infos.update({f"_{key}": mask for key, mask in zip(list(infos), key_masks, strict=True)})
        np.logical_and(key_masks[0], sim.terminated, out=ended)
        if ended.any():
            infos["termination_reason"] = sim.termination_reasons(ended)
            infos["_termination_reason"] = ended
        return infos


#: From this many bytes on, :class:`FreshCopies` copies into one buffer per dtype.
ONE_BUFFER_BYTES = 1 << 20


class FreshCopies:
    """Copies of a fixed set of arrays (same keys, shapes and dtypes at every call), each C-contiguous.

    From :data:`ONE_BUFFER_BYTES` in all on, the copies of one dtype are parts of one new buffer:
    one block of a few MB instead of a dozen of a few hundred kB, which the allocator (glibc's,
    which raises its thresholds to the largest block freed) keeps for the next step's copies,
    where the dozen smaller ones go back to the system and each of their pages faults in again
    at the next step. Below it, each array is copied on its own (fewer steps per copy).

    :param arrays: the arrays as they will be given, for their keys, shapes and dtypes.
    """

    def __init__(self, arrays: dict[str, NDArray[Any]]) -> None:
        self.one_buffer = sum(values.nbytes for values in arrays.values()) >= ONE_BUFFER_BYTES
        self._dtypes = list(dict.fromkeys(values.dtype for values in arrays.values()))
        self._sizes = [0] * len(self._dtypes)
        #: (key, buffer, start, stop, shape) of each copy, in the order of ``arrays``
        self._parts: list[tuple[str, int, int, int, tuple[int, ...]]] = []
        for key, values in arrays.items():
            buffer = self._dtypes.index(values.dtype)
            start = self._sizes[buffer]
            self._sizes[buffer] += values.size
            self._parts.append((key, buffer, start, start + values.size, values.shape))

    def __call__(self, arrays: dict[str, NDArray[Any]]) -> dict[str, NDArray[Any]]:
        """Fresh copies of ``arrays`` (with the keys, shapes and dtypes given at construction)."""
        if not self.one_buffer:
            return {key: values.copy() for key, values in arrays.items()}
        buffers = [np.empty(size, dtype=dtype) for dtype, size in zip(self._dtypes, self._sizes, strict=True)]
        copies: dict[str, NDArray[Any]] = {}
        for key, buffer, start, stop, shape in self._parts:
            copy = buffers[buffer][start:stop].reshape(shape)
            copy[...] = arrays[key]
            copies[key] = copy
        return copies
