"""Scores across training seeds: mean and 95 % CI, interquartile mean, probability of improvement.

A sweep gives, for each training config, one score per training seed (a *run*): the mean of a
metric over the held-out test episodes of that run's model. :func:`compare_runs` summarises the
runs of a config as Agarwal et al. (NeurIPS 2021) recommend, with ``rliable``: the mean with the
half-width of its 95 % Student t interval over runs, the interquartile mean (IQM) and the
probability of improvement over a baseline, ``P(X < Y)`` for a metric where lower is better, the
Mann-Whitney estimate over every pair of a config's run and a baseline's run (a scripted
baseline has one run), and the relative change against the baseline's mean, ``X / mean(Y) - 1``
per run, with its mean and 95 % t interval over runs (negative is better). The tables are
written like ``mecanum-eval``'s (Markdown, CSV, JSON).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mecanum_gym.evaluation.metrics import METRICS, aggregate_metrics
from train.reporting import json_safe

__all__ = ["RunComparison", "compare_runs", "markdown_comparisons", "write_comparisons"]


@dataclass(frozen=True)
class RunComparison:
    """The runs of one config on one scenario, summarised.

    :param config: the training config's name.
    :param model: ``"final"`` or ``"best"``.
    :param scenario: the test scenario.
    :param metric: the metric compared (lower is better).
    :param runs: the runs that finished; ``failed`` the runs that did not.
    :param mean: mean over runs; ``ci95`` the half-width of its 95 % t interval (NaN below 2 runs).
    :param iqm: the interquartile mean over runs.
    :param baseline: the baseline's label; ``improvement`` ``P(run < baseline run)``.
    :param change: the mean over runs of ``run / mean(baseline runs) - 1``; ``change_ci95`` the
        half-width of its 95 % t interval (NaN below 2 runs).
    :param scores: the score of each run, by training seed.
    """

    config: str
    model: str
    scenario: str
    metric: str
    runs: int
    failed: int
    mean: float
    ci95: float
    iqm: float
    baseline: str
    improvement: float
    change: float
    change_ci95: float
    scores: dict[int, float]


def compare_runs(
    *,
    config: str,
    model: str,
    scenario: str,
    metric: str,
    scores: Mapping[int, float],
    failed: int,
    baseline: str,
    baseline_scores: Sequence[float],
) -> RunComparison:
    """Summarise the runs of ``config`` (``{training seed: score}``) against ``baseline_scores``.

    Every argument is named: four of them are strings.

    :param config: the training config of the runs.
    :param model: which model of each run was scored (``"final"``, ``"best"``).
    :param scenario: the test scenario.
    :param metric: the metric of the scores (lower is better).
    :param scores: each training seed's score.
    :param failed: how many runs failed.
    :param baseline: what the runs are compared to (a config or a scripted policy).
    :param baseline_scores: the baseline's scores (one for a scripted policy).
    :raises ValueError: an unknown metric.
    """
    from rliable import metrics as rly

    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}; known: {sorted(METRICS)}")
    values = np.array([scores[seed] for seed in sorted(scores)], dtype=np.float64)
    reference = np.asarray(baseline_scores, dtype=np.float64)
    nan = math.nan
    if values.size:
        stats = aggregate_metrics([{metric: value} for value in values])[metric]
        mean, ci95 = stats["mean"], stats["ci95"]
        iqm = float(rly.aggregate_iqm(values[:, None]))
    else:
        mean = ci95 = iqm = nan
    improvement = change = change_ci95 = nan
    if values.size and reference.size:
        # rliable counts higher as better: compare the negated errors.
        improvement = float(rly.probability_of_improvement(-values[:, None], -reference[:, None]))
        relative = aggregate_metrics([{metric: value / reference.mean() - 1.0} for value in values])[metric]
        change, change_ci95 = relative["mean"], relative["ci95"]
    return RunComparison(
        config=config,
        model=model,
        scenario=scenario,
        metric=metric,
        runs=int(values.size),
        failed=failed,
        mean=float(mean),
        ci95=float(ci95),
        iqm=iqm,
        baseline=baseline,
        improvement=improvement,
        change=float(change),
        change_ci95=float(change_ci95),
        scores={seed: float(scores[seed]) for seed in sorted(scores)},
    )


def _number(value: float) -> str:
    return "n/a" if math.isnan(value) else f"{value:.4g}"


def markdown_comparisons(comparisons: Sequence[RunComparison]) -> str:
    """One row per config, model and scenario."""
    if not comparisons:
        return "(no runs)"
    first = comparisons[0]
    unit = METRICS[first.metric].unit
    header = [
        "config", "model", "scenario", "runs", "failed", f"{first.metric} mean ± 95 % CI [{unit}]",
        f"IQM [{unit}]", f"P(better than {first.baseline})", f"change vs {first.baseline} ± 95 % CI",
    ]  # fmt: skip
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for c in comparisons:
        stat = _number(c.mean) if math.isnan(c.ci95) else f"{c.mean:.4g} ± {c.ci95:.2g}"
        cells = [c.config, c.model, c.scenario, str(c.runs), str(c.failed), stat, _number(c.iqm)]
        cells.append(_number(c.improvement))
        if math.isnan(c.change):
            cells.append("n/a")
        elif math.isnan(c.change_ci95):
            cells.append(f"{100 * c.change:+.1f} %")
        else:
            cells.append(f"{100 * c.change:+.1f} ± {100 * c.change_ci95:.1f} %")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_comparisons(
    out: Path,
    comparisons: Sequence[RunComparison],
    trials: Sequence[Mapping[str, Any]],
    settings: Mapping[str, Any],
) -> None:
    """Write the table, the trials and a summary into ``out``.

    ``out/results.md`` (the table), ``out/trials.csv`` (one row per trial, with its error if it
    failed) and ``out/summary.json`` (settings, comparisons and trials).
    """
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.md").write_text(markdown_comparisons(comparisons) + "\n")
    columns = sorted(
        {key for trial in trials for key in trial}, key=lambda k: (k not in _FIRST, _order(k), k)
    )
    with (out / "trials.csv").open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=columns)
        writer.writeheader()
        writer.writerows(trials)
    document = {
        "settings": dict(settings),
        "comparisons": [asdict(c) for c in comparisons],
        "trials": list(trials),
    }
    (out / "summary.json").write_text(json.dumps(json_safe(document), indent=2, default=str) + "\n")


_FIRST = ("config", "seed", "status", "error")


def _order(key: str) -> int:
    return _FIRST.index(key) if key in _FIRST else len(_FIRST)
