r"""``mecanum-eval``: score scripted controllers and saved models on scenarios and seeds.

::

    mecanum-eval --policy pid smc nnasmc runs/residual_sac_s0/best_model.zip \\
                 --scenario paper randomized --seeds 0-99 --out results/eval [--control-period 0.01]

Every policy runs on every scenario for the same seeds through
:func:`mecanum_gym.evaluation.evaluate`, so all of them face the same episodes. The command prints
a Markdown table (policy x scenario, mean +- half-width of the 95 % confidence interval of the
main metrics, and the number of early terminations) and writes ``DIR/episodes.csv`` (one row per
policy, scenario and seed) and ``DIR/summary.json`` (the aggregate of every metric).

A policy is a controller name of :mod:`baselines` (``pid``, ``smc``, ``nnasmc``), a controller with
options (``nnasmc:path/to/options.yaml``, ``nnasmc:tuned`` for the options ``mecanum-tune`` wrote
for the scenario evaluated), the best scripted controller of a scenario (``best``, ``best:SCENARIO``;
see :mod:`train.tuned`), or the path of a
model saved by ``mecanum-train`` (a ``.zip``, loaded by :func:`agents.load_policy`). Loading a
model zip or a VecNormalize pickle runs code from it: evaluate only files you trust.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from mecanum_gym.env import ControlInterface
from mecanum_gym.evaluation import EvaluationResult, Policy, PolicyFactory, check_seeds, evaluate
from mecanum_gym.metrics import DEFAULT_SETTLE_TIME, MAIN_METRICS, METRICS

__all__ = [
    "NamedPolicy",
    "Results",
    "add_env_options",
    "env_arguments",
    "evaluate_all",
    "format_stat",
    "json_safe",
    "load_learned_policy",
    "main",
    "markdown_table",
    "parse_seeds",
    "resolve_policy",
    "scripted_policy",
    "write_episodes_csv",
    "write_summary_json",
]

Results = dict[tuple[str, str], EvaluationResult]
"""Evaluation results keyed by ``(policy label, scenario name)``."""


@dataclass(frozen=True)
class NamedPolicy:
    """A policy to evaluate: its label in tables and how to build it for an env.

    :param label: the controller name or the model path, as given.
    :param factory: builds the policy for the evaluation's env.
    """

    label: str
    factory: PolicyFactory


def scripted_policy(name: str, env: ControlInterface, **options: Any) -> Policy:
    """The scripted controller ``name`` of :mod:`baselines` for ``env``.

    :raises ValueError: an unknown controller or option.
    """
    import baselines

    return baselines.make(name, env, **options)


def load_learned_policy(path: str | Path, env: ControlInterface) -> Policy:
    """A model saved by ``mecanum-train`` as a policy for ``env``, through :func:`agents.load_policy`.

    ``agents`` (and with it torch and Stable-Baselines3) is imported only here.

    :raises ValueError: no such file, or the RL dependencies are not installed.
    """
    if not Path(path).is_file():
        raise ValueError(f"no such model file: {path}")
    try:
        from agents import load_policy
    except ImportError as error:
        raise ValueError(
            f"loading {path} needs the RL part of the package (pip install 'mecanum-track[rl]'): {error}"
        ) from error
    try:
        return load_policy(path, env)
    except FileNotFoundError as error:
        raise ValueError(str(error)) from error


def resolve_policy(spec: str) -> NamedPolicy:
    """A controller name, a name of :func:`train.tuned.tuned_policy`, or the path of a saved model.

    Controller names are :data:`baselines.CONTROLLERS`; the tuned names are ``nnasmc:path.yaml``,
    ``nnasmc:tuned``, ``best`` and ``best:SCENARIO``.

    :raises ValueError: none of these, or a tuned name whose files are missing or malformed.
    """
    from baselines import CONTROLLERS
    from train.tuned import tuned_policy

    if spec in CONTROLLERS:
        return NamedPolicy(spec, partial(scripted_policy, spec))
    tuned = tuned_policy(spec)
    if tuned is not None:
        return NamedPolicy(spec, tuned)
    if Path(spec).is_file():
        return NamedPolicy(spec, partial(load_learned_policy, spec))
    raise ValueError(
        f"unknown policy {spec!r}: neither a controller ({', '.join(CONTROLLERS)}) nor a model file"
    )


_SEED_TOKEN = re.compile(r"^(\d+)(?:-(\d+))?$")


def parse_seeds(specs: Sequence[str]) -> list[int]:
    """Seeds from ``"0-99"`` (inclusive range), ``"7"``, or comma-separated mixes (``"0-4,10"``).

    :raises ValueError: a malformed token, an empty or reversed range, or a duplicate seed.
    """
    seeds: list[int] = []
    for token in (t for spec in specs for t in spec.split(",")):
        match = _SEED_TOKEN.match(token.strip())
        if match is None:
            raise ValueError(f"seeds are whole numbers >= 0 or ranges like 0-99, got {token!r}")
        first = int(match.group(1))
        last = int(match.group(2)) if match.group(2) is not None else first
        if last < first:
            raise ValueError(f"seed range {token!r} is reversed")
        seeds.extend(range(first, last + 1))
    return list(check_seeds(seeds))


def evaluate_all(
    policies: Sequence[NamedPolicy],
    scenarios: Sequence[str],
    seeds: Sequence[int] | Mapping[str, Sequence[int]],
    env_kwargs: Mapping[str, Any] | None = None,
    *,
    settle_time: float = DEFAULT_SETTLE_TIME,
    keep_records: bool = False,
    log: bool = True,
) -> Results:
    """Evaluate every policy on every scenario.

    :param policies: what to evaluate.
    :param scenarios: preset names.
    :param seeds: the seeds of every scenario, or a mapping from scenario to its seeds.
    :param env_kwargs: env arguments (``control_period``, scenario overrides such as ``duration``).
    :param settle_time: see :func:`mecanum_gym.metrics.episode_metrics`.
    :param keep_records: keep the episodes' records.
    :param log: print a line per evaluation to stderr.
    :raises ValueError: see :func:`mecanum_gym.evaluation.evaluate`.
    """
    labels = [policy.label for policy in policies]
    for what, names in (("policy", labels), ("scenario", list(scenarios))):
        duplicates = sorted({name for name in names if names.count(name) > 1})
        if duplicates:
            raise ValueError(f"each {what} may be given once, got {duplicates} more than once")
    results: Results = {}
    for policy in policies:
        for scenario in scenarios:
            scenario_seeds = seeds[scenario] if isinstance(seeds, Mapping) else seeds
            start = time.perf_counter()
            results[policy.label, scenario] = evaluate(
                policy.factory,
                scenario,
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


def format_stat(stats: Mapping[str, float]) -> str:
    """``mean ± ci95`` with 3 significant digits (the mean alone below two episodes, n/a without any)."""
    if stats["n"] == 0:
        return "n/a"
    if math.isnan(stats["ci95"]):
        return f"{stats['mean']:.3g}"
    return f"{stats['mean']:.3g} ± {stats['ci95']:.2g}"


def markdown_table(results: Results, metrics: Sequence[str] = MAIN_METRICS) -> str:
    """One row per ``(policy, scenario)``: episodes, early terminations and ``mean ± ci95`` of ``metrics``."""
    header = ["policy", "scenario", "episodes", "failures"]
    header += [f"{name} [{METRICS[name].unit}]" for name in metrics]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for (label, scenario), result in results.items():
        failures = sum(episode["terminated"] for episode in result.episodes)
        cells = [label, scenario, str(len(result.episodes)), str(round(failures))]
        cells += [format_stat(result.summary[name]) for name in metrics]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_episodes_csv(path: Path, results: Results) -> None:
    """One row per policy, scenario and seed, with every metric (empty where undefined)."""
    with path.open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(["policy", "scenario", "seed", *METRICS])
        for (label, scenario), result in results.items():
            for seed, episode in zip(result.seeds, result.episodes, strict=True):
                values = ["" if math.isnan(episode[name]) else repr(episode[name]) for name in METRICS]
                writer.writerow([label, scenario, seed, *values])


def json_safe(value: Any) -> Any:
    """``value`` with NaN floats replaced by None (JSON has no NaN)."""
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, Mapping):
        return {key: json_safe(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(item) for item in value]
    return value


def write_summary_json(path: Path, results: Results, settings: Mapping[str, Any]) -> None:
    """``{"settings": ..., "results": {policy: {scenario: {metric: {mean, std, ci95, cvar, n}}}}}``."""
    summary: dict[str, dict[str, Any]] = {}
    for (label, scenario), result in results.items():
        summary.setdefault(label, {})[scenario] = result.summary
    document = {
        "settings": dict(settings),
        "metrics": {k: v.unit for k, v in METRICS.items()},
        "results": summary,
    }
    path.write_text(json.dumps(json_safe(document), indent=2) + "\n")


def env_arguments(control_period: float | None, duration: float | None) -> dict[str, Any]:
    """The env arguments of the command line options that were given."""
    kwargs: dict[str, Any] = {}
    if control_period is not None:
        kwargs["control_period"] = control_period
    if duration is not None:
        kwargs["duration"] = duration
    return kwargs


def add_env_options(parser: argparse.ArgumentParser) -> None:
    """``--control-period``, ``--duration`` and ``--settle-time``, shared with ``mecanum-paper``."""
    parser.add_argument("--control-period", type=float, default=None, help="s between actions (default 0.01)")
    parser.add_argument(
        "--duration", type=float, default=None, help="episode length, s (default: the scenario's)"
    )
    parser.add_argument(
        "--settle-time",
        type=float,
        default=DEFAULT_SETTLE_TIME,
        help=f"settled_rmse leaves out t < this, s (default {DEFAULT_SETTLE_TIME:g})",
    )


def main(argv: list[str] | None = None) -> int:
    """Run ``mecanum-eval``; 0 on success, 2 on bad input (the message on stderr)."""
    parser = argparse.ArgumentParser(
        prog="mecanum-eval", description="Score policies on MecanumTrack-v0 scenarios and seeds."
    )
    parser.add_argument(
        "--policy", nargs="+", required=True, help="controller names (pid smc nnasmc) or saved model zips"
    )
    parser.add_argument("--scenario", nargs="+", default=["paper"], help="scenario presets (default paper)")
    parser.add_argument(
        "--seeds", nargs="+", default=["0-99"], help="seeds, e.g. 0-99 or 0,5,7 (default 0-99)"
    )
    parser.add_argument("--out", type=Path, default=Path("results/eval"), help="output directory")
    add_env_options(parser)
    args = parser.parse_args(argv)
    try:
        seeds = parse_seeds(args.seeds)
        policies = [resolve_policy(spec) for spec in args.policy]
        env_kwargs = env_arguments(args.control_period, args.duration)
        results = evaluate_all(policies, args.scenario, seeds, env_kwargs, settle_time=args.settle_time)
    except ValueError as error:
        print(f"mecanum-eval: error: {error}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    write_episodes_csv(args.out / "episodes.csv", results)
    settings = {
        "policies": args.policy,
        "scenarios": args.scenario,
        "seeds": seeds,
        "env_kwargs": env_kwargs,
        "settle_time": args.settle_time,
    }
    write_summary_json(args.out / "summary.json", results, settings)
    print(markdown_table(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
