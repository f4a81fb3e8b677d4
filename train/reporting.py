"""Tables and files of evaluation results: a Markdown table, a CSV of episodes, a JSON summary."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from mecanum_gym.evaluation.episodes import EvaluationResult
from mecanum_gym.evaluation.metrics import MAIN_METRICS, METRICS

__all__ = [
    "Results",
    "format_stat",
    "json_safe",
    "markdown_table",
    "write_episodes_csv",
    "write_summary_json",
]

Results = dict[tuple[str, str], EvaluationResult]
"""Evaluation results keyed by ``(policy label, scenario name)``."""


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
