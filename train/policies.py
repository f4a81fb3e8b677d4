"""Policies by name (a controller of :mod:`baselines` or a saved model) and their joint evaluation.

:func:`evaluate_all` runs every policy on every scenario for the same seeds through
:func:`mecanum_gym.evaluation.episodes.evaluate`, so that all of them face the same episodes; ``mecanum-eval``
and ``mecanum-paper`` use it.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from mecanum_gym.envs.interface import ControlInterface
from mecanum_gym.evaluation.episodes import Policy, PolicyFactory, evaluate
from mecanum_gym.evaluation.metrics import DEFAULT_SETTLE_TIME
from train.cli import require_extra
from train.reporting import Results

__all__ = [
    "LEARNED_ROWS_NOTE",
    "NamedPolicy",
    "check_distinct",
    "evaluate_all",
    "load_learned_policy",
    "resolve_policy",
    "scripted_policy",
]

#: What a table with rows of saved models says of them. torch's matrix products (MKL on x86) take
#: the code path of the CPU's vector extensions, and the closed loop grows the rounding: the same
#: model and seeds on an AVX-512 Intel Xeon and an AVX2 AMD EPYC gave figures up to 5 % apart
#: (scripted controllers: the same printed digits).
LEARNED_ROWS_NOTE = (
    "Rows of saved models depend on the CPU (torch's kernels pick their code path by its vector "
    "extensions): between two x86 CPUs they moved by up to 5 %; scripted rows kept their digits."
)

#: The modules of the ``rl`` extra that loading a saved model needs.
_MODEL_MODULES = ("torch", "stable_baselines3")


@dataclass(frozen=True)
class NamedPolicy:
    """A policy to evaluate: its label in tables and how to build it for an env.

    :param label: the controller name or the model path, as given.
    :param factory: builds the policy for the evaluation's env.
    :param learned: a saved model (its figures depend on the CPU: :data:`LEARNED_ROWS_NOTE`).
    """

    label: str
    factory: PolicyFactory
    learned: bool = False


def scripted_policy(name: str, env: ControlInterface, **options: Any) -> Policy:
    """The scripted controller ``name`` of :mod:`baselines` for ``env``.

    :raises ValueError: an unknown controller or option.
    """
    import baselines

    return baselines.make(name, env, **options)


def load_learned_policy(path: str | Path, env: ControlInterface) -> Policy:
    """A model saved by ``mecanum-train`` as a policy for ``env``, through :func:`agents.load_policy`.

    ``agents`` (and with it torch and Stable-Baselines3) is imported only here. Torch is set to
    one thread, as for training: the networks run on batches of a few hundred rows at most, where
    a second thread only adds OpenMP's synchronisation, and with another job on the machine each
    call then waits for a time slice (100 times slower measured here).

    :raises ValueError: no such file.
    :raises train.cli.MissingExtra: torch or Stable-Baselines3 (the ``rl`` extra) is not installed.
    """
    if not Path(path).is_file():
        raise ValueError(f"no such model file: {path}")
    require_extra("rl", f"loading {path}", _MODEL_MODULES)
    import torch

    from agents import load_policy

    torch.set_num_threads(1)
    try:
        return load_policy(path, env)
    except FileNotFoundError as error:
        raise ValueError(str(error)) from error


def resolve_policy(spec: str) -> NamedPolicy:
    """A controller name, a name of :func:`train.tuned.tuned_policy`, or the path of a saved model.

    Controller names are :data:`baselines.CONTROLLERS`; the tuned names are ``nnasmc:path.yaml``,
    ``nnasmc:tuned``, ``best`` and ``best:SCENARIO``.

    :raises ValueError: none of these, or a tuned name whose files are missing or malformed.
    :raises train.cli.MissingExtra: a model file without the ``rl`` extra, or a tuned name's YAML
        file without PyYAML.
    """
    from baselines import CONTROLLERS
    from train.tuned import tuned_policy

    if spec in CONTROLLERS:
        return NamedPolicy(spec, partial(scripted_policy, spec))
    tuned = tuned_policy(spec)
    if tuned is not None:
        return NamedPolicy(spec, tuned)
    if Path(spec).is_file():
        require_extra("rl", f"loading {spec}", _MODEL_MODULES)
        return NamedPolicy(spec, partial(load_learned_policy, spec), learned=True)
    raise ValueError(
        f"unknown policy {spec!r}: neither a controller ({', '.join(CONTROLLERS)}) nor a model file"
    )


def check_distinct(policies: Sequence[str], scenarios: Sequence[str]) -> None:
    """Each policy and each scenario label once (they key the results).

    :raises ValueError: a label given twice.
    """
    for what, names in (("policy", policies), ("scenario", scenarios)):
        duplicates = sorted({name for name in names if list(names).count(name) > 1})
        if duplicates:
            raise ValueError(f"each {what} may be given once, got {duplicates} more than once")


def evaluate_all(
    policies: Sequence[NamedPolicy],
    scenarios: Sequence[str | tuple[str, str | Mapping[str, Any]]],
    seeds: Sequence[int] | Mapping[str, Sequence[int]],
    env_kwargs: Mapping[str, Any] | None = None,
    *,
    settle_time: float = DEFAULT_SETTLE_TIME,
    keep_records: bool = False,
    log: bool = True,
) -> Results:
    """Evaluate every policy on every scenario.

    :param policies: what to evaluate.
    :param scenarios: preset names, or ``(label, scenario)`` pairs (a scenario read from a file:
        its path and its mapping); the label keys the results.
    :param seeds: the seeds of every scenario, or a mapping from scenario label to its seeds.
    :param env_kwargs: env arguments (``control_period``, scenario overrides such as ``duration``).
    :param settle_time: see :func:`mecanum_gym.evaluation.metrics.episode_metrics`.
    :param keep_records: keep the episodes' records.
    :param log: print a line per evaluation to stderr.
    :raises ValueError: see :func:`mecanum_gym.evaluation.episodes.evaluate`.
    """
    named = [(item, item) if isinstance(item, str) else item for item in scenarios]
    check_distinct([policy.label for policy in policies], [label for label, _ in named])
    results: Results = {}
    for policy in policies:
        for scenario, spec in named:
            scenario_seeds = seeds[scenario] if isinstance(seeds, Mapping) else seeds
            start = time.perf_counter()
            results[policy.label, scenario] = evaluate(
                policy.factory,
                spec,
                scenario_seeds,
                env_kwargs,
                settle_time=settle_time,
                keep_records=keep_records,
            )
            if log:
                print(
                    f"{policy.label} on {scenario}: {len(scenario_seeds)} episode(s) in "
                    f"{time.perf_counter() - start:.1f} s",
                    file=sys.stderr,
                )
    return results
