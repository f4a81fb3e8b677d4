"""``mecanum-eval --ray``: the evaluations of :func:`train.policies.evaluate_all` as Ray tasks.

One task per policy and scenario, each running :func:`mecanum_gym.evaluation.episodes.evaluate` on
all the seeds as the in-process run does (one batch), so every episode, and with it
``summary.json``, is bit for bit the in-process one; the tasks of a command run side by side on
the CPUs of a local Ray or of a cluster (:func:`train.ray_cluster.start_ray`). A task builds its
policy from its name in the worker: file names are made absolute first, so every node of a
cluster needs the files (and this package) at the same paths, as for ``mecanum-sweep``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from mecanum_gym.evaluation.episodes import EvaluationResult, evaluate
from mecanum_gym.evaluation.metrics import DEFAULT_SETTLE_TIME
from train.ray_cluster import start_ray
from train.reporting import Results

__all__ = ["evaluate_all_on_ray", "worker_spec"]


def worker_spec(spec: str) -> str:
    """``spec`` with the file it names made absolute, for a worker in another directory.

    ``C:FILE.yaml`` and ``MODEL.zip`` name files; controller names, ``C:tuned``, ``best`` and
    ``best:SCENARIO`` do not and are returned as they are.
    """
    from baselines import CONTROLLERS

    controller, separator, rest = spec.partition(":")
    if separator and controller in CONTROLLERS and rest != "tuned":
        return f"{controller}:{Path(rest).resolve()}"
    if Path(spec).is_file():
        return str(Path(spec).resolve())
    return spec


def _evaluate_pair(
    spec: str,
    scenario: str | Mapping[str, Any],
    seeds: Sequence[int],
    env_kwargs: Mapping[str, Any] | None,
    settle_time: float,
) -> tuple[EvaluationResult, float]:
    """One policy on one scenario, in a worker; the result and its wall time, s."""
    from train.policies import resolve_policy

    start = time.perf_counter()
    result = evaluate(resolve_policy(spec).factory, scenario, seeds, env_kwargs, settle_time=settle_time)
    return result, time.perf_counter() - start


def evaluate_all_on_ray(
    specs: Sequence[str],
    scenarios: Sequence[tuple[str, str | Mapping[str, Any]]],
    seeds: Sequence[int],
    env_kwargs: Mapping[str, Any] | None = None,
    *,
    settle_time: float = DEFAULT_SETTLE_TIME,
    address: str | None = None,
    num_cpus: int | None = None,
) -> Results:
    """Every policy on every scenario, one Ray task each; the results of :func:`train.policies.evaluate_all`.

    The caller checks the names first (:func:`train.policies.resolve_policy`), so that a bad one
    is refused before Ray starts.

    :param specs: the policies' names, as ``mecanum-eval --policy`` takes them (they label the
        results).
    :param scenarios: ``(label, scenario)`` pairs: a preset name or a scenario mapping.
    :param seeds: the seeds of every scenario.
    :param env_kwargs: env arguments (``control_period``, scenario overrides such as ``duration``).
    :param settle_time: see :func:`mecanum_gym.evaluation.metrics.episode_metrics`.
    :param address: a Ray cluster (None: a local Ray in this process).
    :param num_cpus: the CPUs of the local Ray (default all).
    :raises ValueError: an unreachable cluster; an evaluation's own errors.
    """
    import ray

    start_ray(address, num_cpus)
    task = ray.remote(num_cpus=1)(_evaluate_pair)
    pairs = [(spec, label, scenario) for spec in specs for label, scenario in scenarios]
    futures = [
        task.remote(worker_spec(spec), scenario, list(seeds), env_kwargs, settle_time)
        for spec, _, scenario in pairs
    ]
    results: Results = {}
    for (spec, label, _), future in zip(pairs, futures, strict=True):
        try:
            result, seconds = ray.get(future)
        except ray.exceptions.RayTaskError as error:
            cause = error.cause if isinstance(error.cause, ValueError) else None
            if cause is not None:
                raise cause from None
            raise
        results[spec, label] = result
        print(f"{spec} on {label}: {len(seeds)} episode(s) in {seconds:.1f} s (a Ray task)", file=sys.stderr)
    return results
