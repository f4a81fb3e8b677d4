"""One evaluation for every policy: run it on a scenario for given seeds and score the episodes.

All episodes of a call run together in the native vector env, so a hundred seeds cost about as
many numpy calls as one episode. Seed ``s`` gives an episode the same reference, true plant,
disturbance and noise as ``MecanumTrackEnv.reset(seed=s)``, whatever the policy: a scripted and a
learned policy evaluated on the same scenario and seeds face exactly the same episodes.

A policy is any object with Stable-Baselines3's batched
``predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)``
(an SB3 model, or a scripted controller), or a callable that builds one from the env (its
``nominal_robot``, ``torque_limit`` and ``control_period``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.envs.info import INFO_FIELDS
from mecanum_gym.envs.interface import ControlInterface
from mecanum_gym.envs.vector_env import MecanumTrackVectorEnv
from mecanum_gym.evaluation.metrics import (
    DEFAULT_SETTLE_TIME,
    RECORD_FIELDS,
    aggregate_metrics,
    batch_metrics,
)
from mecanum_gym.scenario.robot import RobotParams
from mecanum_gym.scenario.scenarios import EpisodeDraw, Scenario
from mecanum_gym.specs import check_int

__all__ = ["EvaluationResult", "Policy", "PolicyFactory", "check_seeds", "evaluate"]


@runtime_checkable
class Policy(Protocol):
    """Stable-Baselines3's prediction interface, batched over a leading axis."""

    def predict(
        self,
        observation: NDArray[np.float32],
        state: Any = None,
        episode_start: NDArray[np.bool_] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[Any], Any]:
        """Actions ``(B, 4)`` in ``[-1, 1]`` for observations ``(B, 15)``, and the next state."""
        ...


PolicyFactory = Callable[[ControlInterface], Policy]
"""Builds a policy for an env (from what :class:`mecanum_gym.envs.interface.ControlInterface` tells)."""

_RESERVED_ENV_KWARGS = ("num_envs", "scenario", "render_mode")


@dataclass(frozen=True)
class EvaluationResult:
    """The outcome of :func:`evaluate`.

    :param scenario: the scenario as run (with the ``env_kwargs`` overrides).
    :param seeds: the seeds, in the order of the episodes.
    :param episodes: ``{metric: value}`` of each episode (see :mod:`mecanum_gym.evaluation.metrics`).
    :param summary: :func:`mecanum_gym.evaluation.metrics.aggregate_metrics` of the episodes.
    :param draws: what each episode drew (:class:`mecanum_gym.scenario.scenarios.EpisodeDraw`:
        its true robot, actuator and sensors...); the actuator's delay and the sensors' latency as
        drawn, before the simulator rounds them to whole control periods.
    :param records: if asked for, the ``info`` records of every episode, each field padded to
        ``(num_episodes, max_steps + 1, ...)`` (see :data:`mecanum_gym.evaluation.metrics.RECORD_FIELDS`),
        with ``length`` ``(num_episodes,)`` the number of valid records and ``terminated``.
    """

    scenario: Scenario
    seeds: tuple[int, ...]
    episodes: tuple[dict[str, float], ...]
    summary: dict[str, dict[str, float]]
    draws: tuple[EpisodeDraw, ...]
    records: dict[str, NDArray[Any]] | None = None

    @property
    def robots(self) -> tuple[RobotParams, ...]:
        """The true robot of each episode."""
        return tuple(draw.robot for draw in self.draws)

    def episode_records(self, index: int) -> dict[str, Any]:
        """The records of episode ``index``, cut to its length (``episode_metrics`` takes them).

        :raises ValueError: the evaluation did not keep its records.
        """
        if self.records is None:
            raise ValueError("this evaluation did not keep its records; pass keep_records=True")
        length = int(self.records["length"][index])
        out: dict[str, Any] = {key: self.records[key][index, :length] for key in RECORD_FIELDS}
        out["terminated"] = bool(self.records["terminated"][index])
        return out


def check_seeds(seeds: Iterable[int]) -> tuple[int, ...]:
    """Validate a list of episode seeds: non-empty, whole numbers >= 0, no duplicates.

    :raises ValueError: naming what is wrong.
    """
    if isinstance(seeds, (str, bytes, Mapping)) or not isinstance(seeds, Iterable):
        raise ValueError(f"seeds must be a list of whole numbers >= 0, got {seeds!r}")
    values = list(seeds)
    if not values:
        raise ValueError("seeds must not be empty")
    out = tuple(check_int(s, f"seeds[{i}]", at_least=0) for i, s in enumerate(values))
    duplicates = sorted({s for s in out if out.count(s) > 1})
    if duplicates:
        raise ValueError(f"seeds must be distinct, got duplicates {duplicates}")
    return out


def evaluate(
    policy: Policy | PolicyFactory,
    scenario: str | Mapping[str, Any] | Scenario,
    seeds: Iterable[int],
    env_kwargs: Mapping[str, Any] | None = None,
    *,
    deterministic: bool = True,
    settle_time: float = DEFAULT_SETTLE_TIME,
    disturbance_window: tuple[float, float] | None = None,
    keep_records: bool = False,
) -> EvaluationResult:
    """Run ``policy`` on ``scenario`` for one episode per seed and score the episodes.

    The episodes run side by side in a :class:`mecanum_gym.envs.vector_env.MecanumTrackVectorEnv`;
    each is recorded from its reset to its end (truncation or early termination), nothing after.
    The policy gets ``episode_start`` true at the first step. A step with a torque at the
    scenario's limit counts as saturated.

    :param policy: a :class:`Policy`, or a callable that builds one from the vector env.
    :param scenario: a preset name, a mapping or a :class:`mecanum_gym.Scenario`.
    :param seeds: one episode per seed (whole numbers >= 0, distinct).
    :param env_kwargs: other arguments of the env: ``control_period``, ``physics_substeps``,
        scenario overrides such as ``duration``...
    :param deterministic: passed to ``policy.predict``.
    :param settle_time: see :func:`mecanum_gym.evaluation.metrics.episode_metrics`.
    :param disturbance_window: see :func:`mecanum_gym.evaluation.metrics.episode_metrics`.
    :param keep_records: keep every episode's ``info`` records in the result.
    :raises ValueError: an unknown scenario or env argument, bad seeds, an object that is no
        policy, or bad metric options.
    """
    seeds = check_seeds(seeds)
    env_kwargs = dict(env_kwargs or {})
    reserved = [key for key in _RESERVED_ENV_KWARGS if key in env_kwargs]
    if reserved:
        raise ValueError(f"env_kwargs must not set {reserved}: evaluate sets them")
    if isinstance(scenario, Mapping):
        scenario = dict(scenario)
    env = MecanumTrackVectorEnv(num_envs=len(seeds), scenario=scenario, **env_kwargs)
    if isinstance(policy, type) or not isinstance(policy, Policy):  # a class is a factory
        if not callable(policy):
            raise ValueError(f"policy must have a predict method or build one from the env, got {policy!r}")
        policy = policy(env)
        if not isinstance(policy, Policy):
            raise ValueError(f"the policy factory returned {policy!r}, which has no predict method")
    try:
        records, draws = _run(policy, env, seeds, deterministic)
    finally:
        env.close()
    metrics = batch_metrics(
        records,
        records["length"],
        records["terminated"],
        settle_time=settle_time,
        disturbance_window=disturbance_window,
        torque_limit=env.torque_limit,
    )
    episodes = tuple({name: float(values[i]) for name, values in metrics.items()} for i in range(len(seeds)))
    return EvaluationResult(
        scenario=env.scenario,
        seeds=seeds,
        episodes=episodes,
        summary=aggregate_metrics(episodes),
        draws=draws,
        records=records if keep_records else None,
    )


def _run(
    policy: Policy, env: MecanumTrackVectorEnv, seeds: tuple[int, ...], deterministic: bool
) -> tuple[dict[str, NDArray[Any]], tuple[EpisodeDraw, ...]]:
    """Step every episode to its end; the padded records and the episodes' draws."""
    n, size = env.num_envs, env.sim.max_steps + 1
    records: dict[str, NDArray[Any]] = {
        key: np.zeros((n, size, *shape), dtype=INFO_FIELDS[key].dtype) for key, shape in RECORD_FIELDS.items()
    }
    records["length"] = np.ones(n, dtype=np.int64)
    records["terminated"] = np.zeros(n, dtype=bool)
    obs, info = env.reset(seed=list(seeds))
    draws = tuple(draw for draw in env.sim.draws if draw is not None)  # every row was reset
    for key in RECORD_FIELDS:
        records[key][:, 0] = info[key]
    active = np.ones(n, dtype=bool)
    # The rows recorded at this step: every row (a slice, which copies no data) until one ends.
    rows: slice | NDArray[np.bool_] = slice(None)
    episode_start = np.ones(n, dtype=bool)
    ended = np.zeros(n, dtype=bool)
    state: Any = None
    for step in range(1, size):
        actions, state = policy.predict(
            obs, state=state, episode_start=episode_start, deterministic=deterministic
        )
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (n, 4):
            raise ValueError(f"policy.predict returned actions of shape {actions.shape}, expected ({n}, 4)")
        # Rows already over are autoreset by this step; what they are given does not matter.
        actions = np.where(active[:, None], actions, 0.0) if rows is active else actions
        obs, _, terminated, truncated, info = env.step(actions)
        episode_start = ended  # the rows that ended at the previous step restarted in this one
        for key in RECORD_FIELDS:
            records[key][rows, step] = info[key][rows]
        records["length"][rows] = step + 1
        records["terminated"] |= active & terminated
        ended = terminated | truncated
        if ended.any():
            active &= ~ended
            rows = active
            if not active.any():
                break
    return records, draws
