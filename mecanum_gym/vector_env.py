"""The native vector twin of ``MecanumTrack-v0``: N robots in one compiled batch.

It behaves as ``gymnasium.vector.SyncVectorEnv`` over N single envs, step for step and bit for
bit: the same per-robot seeding (``seed + i``), the same next-step autoreset, the same ``info``
layout (each key with its ``_key`` mask). Only the loop over robots moves into the kernel.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from mecanum_gym.env import ControlInterface, split_kwargs
from mecanum_gym.observation import observation_space
from mecanum_gym.scenarios import Scenario
from mecanum_gym.simulator import BatchSimulator

__all__ = ["MecanumTrackVectorEnv"]


class MecanumTrackVectorEnv(ControlInterface, VectorEnv):
    """``num_envs`` robots of ``MecanumTrack-v0``, stepped together.

    Takes the single env's arguments (see ``mecanum_gym.MecanumTrackEnv``) and ``num_envs``.
    Every robot draws its own episode (true plant, trajectory, disturbance, start) from its own
    generator. Rendering is not supported: render a single env.

    :param num_envs: the number of robots.
    :param scenario: preset name, mapping or ``Scenario``.
    :param render_mode: must be ``None``.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        scenario: str | dict[str, Any] | Scenario = "paper",
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        if render_mode is not None:
            raise ValueError("the vector env does not render; render a single MecanumTrack-v0 env")
        self.scenario, self.config = split_kwargs(scenario, kwargs)
        self.sim = BatchSimulator(self.scenario, self.config, num_envs)
        self.num_envs = self.sim.num_rows
        self.render_mode = None
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self.single_observation_space = observation_space(self.config.error_bound)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._action = np.zeros((self.num_envs, 4))

    def _load(self, rows: NDArray[np.intp], options: dict[str, Any] | None) -> None:
        draws = []
        for i in rows:
            rng = self._rngs[i]
            if rng is None:
                rng, _ = seeding.np_random()
                self._rngs[i] = rng
            draws.append(self.scenario.draw(rng, options))
        self.sim.load(rows, draws)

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
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, dtype=bool)
        elif not isinstance(mask, np.ndarray) or mask.shape != (self.num_envs,) or mask.dtype != bool:
            raise ValueError(f"options['reset_mask'] must be a bool array of shape ({self.num_envs},)")
        rows = np.flatnonzero(mask)
        for i in rows:
            if seeds[i] is not None:
                self._rngs[i], _ = seeding.np_random(seeds[i])
        self._load(rows, options or None)
        self._autoreset[rows] = False
        return self.sim.obs.copy(), self._infos(rows)

    def step(
        self, actions: NDArray[np.float32]
    ) -> tuple[
        NDArray[np.float32], NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]
    ]:
        """Step every robot; those whose episode ended at the last step are reset instead."""
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs, 4):
            raise ValueError(f"actions must have shape ({self.num_envs}, 4), got {actions.shape}")
        if not np.issubdtype(actions.dtype, np.number) or np.issubdtype(actions.dtype, np.complexfloating):
            raise ValueError(f"actions must be real numbers, got dtype {actions.dtype}")
        self._action[:] = actions
        restart = np.flatnonzero(self._autoreset)
        self.sim.step(self._action, ~self._autoreset if restart.size else None)
        if restart.size:
            self._load(restart, None)
        terminated = self.sim.terminated
        truncated = self.sim.truncated
        self._autoreset = terminated | truncated
        return self.sim.obs.copy(), self.sim.reward.copy(), terminated, truncated, self._infos(None)

    def _infos(self, rows: NDArray[np.intp] | None) -> dict[str, Any]:
        """The info of ``SyncVectorEnv`` layout for ``rows`` (None: every robot)."""
        sim = self.sim
        mask = np.ones(self.num_envs, dtype=bool)
        if rows is not None:
            mask = np.zeros(self.num_envs, dtype=bool)
            mask[rows] = True

        def masked(values: NDArray[Any]) -> NDArray[Any]:
            return (
                values.copy()
                if rows is None
                else np.where(mask.reshape((-1,) + (1,) * (values.ndim - 1)), values, 0).astype(values.dtype)
            )

        infos: dict[str, Any] = {}
        for key, value in sim.info_arrays().items():
            infos[key] = masked(np.asarray(value))
            infos[f"_{key}"] = mask.copy()
        ended = np.flatnonzero(mask & sim.terminated)
        if ended.size:
            reasons = np.full(self.num_envs, None, dtype=object)
            for i in ended:
                reasons[i] = sim.termination_reason(i)
            infos["termination_reason"] = reasons
            infos["_termination_reason"] = np.isin(np.arange(self.num_envs), ended)
        return infos
