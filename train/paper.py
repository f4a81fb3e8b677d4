"""``mecanum-paper``: the paper's experiment (section 4) with its three controllers; a robustness study.

::

    mecanum-paper --out DIR [--control-period 0.01|0.001]
    mecanum-paper --robustness --out DIR [--seeds 100]

The first form runs PID, SMC and NNASMC (:func:`baselines.make`) on the ``paper`` scenario (seed 0;
the scenario has no random part) and writes the paper's figures as PNG files:

- ``fig2_trajectory.png``: the circle, the reference and the three responses;
- ``fig3_disturbance_zoom.png``: a zoom on the path during the disturbance (10-16 s), where the
  largest error of that window occurs;
- ``fig4_x_error.png`` and ``fig5_y_error.png``: ``x_d - x`` and ``y_d - y`` against time, over
  the whole run and after the start transient;
- ``fig6_torques.png``: the four wheel torques of each controller;

and ``metrics.json`` (``{controller: {metric: value}}``, the metrics of :mod:`mecanum_gym.metrics`),
and prints the table of :func:`paper_table`, with each controller's rank on each metric.

``--robustness`` runs the three controllers on the scenarios of :data:`ROBUSTNESS_SEEDS`, 100
seeds each by default (every seed draws another plant, start or disturbance; the deterministic
``paper_s2r`` runs once), and writes ``robustness.md`` (the table it prints: means and 95 %
confidence intervals, failures = early terminations), ``robustness.json``,
``robustness_episodes.csv`` and ``robustness.png`` (:func:`plot_robustness`: the settled RMSE per
controller and scenario with its confidence interval, log scale).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from baselines import CONTROLLERS
from mecanum_gym.evaluation import EvaluationResult
from mecanum_gym.metrics import DEFAULT_SETTLE_TIME, METRICS, inferred_disturbance_window, position_errors
from train.evaluate import (
    Results,
    add_env_options,
    env_arguments,
    evaluate_all,
    json_safe,
    markdown_table,
    resolve_policy,
    write_episodes_csv,
    write_summary_json,
)

__all__ = [
    "PAPER_METRICS",
    "ROBUSTNESS_SEEDS",
    "main",
    "paper_metrics",
    "paper_table",
    "plot_paper_figures",
    "plot_robustness",
    "rank_controllers",
    "run_paper",
    "run_robustness",
]

#: The metrics of the paper table, each ranked across the controllers. The maximum position
#: error is left out: on ``paper`` it is the 1 m start error, the same for every controller.
PAPER_METRICS: tuple[str, ...] = (
    "position_rmse",
    "settled_rmse",
    "iae",
    "disturbance_rmse",
    "disturbance_max",
    "control_energy",
    "peak_torque",
    "chattering",
    "saturation_fraction",
)

#: Scenarios of the robustness study and their number of seeds. Only ``randomized`` draws
#: anything at reset; the others are deterministic (``tests/test_paper.py`` checks it), so one
#: seed says all.
ROBUSTNESS_SEEDS: dict[str, int] = {
    "randomized": 100,
    "heavy_payload": 100,
    "high_friction": 100,
    "figure_eight": 100,
    "square": 100,
    "randomized_s2r": 100,
    "paper_s2r": 1,
}

_LABELS = {"pid": "PID", "smc": "SMC", "nnasmc": "NNASMC"}
_COLORS = {"pid": "tab:blue", "smc": "tab:orange", "nnasmc": "tab:green"}


def run_paper(
    env_kwargs: Mapping[str, Any] | None = None,
    controllers: Sequence[str] = CONTROLLERS,
    *,
    settle_time: float = DEFAULT_SETTLE_TIME,
) -> dict[str, EvaluationResult]:
    """Each controller on the ``paper`` scenario, seed 0, with its records kept.

    :param env_kwargs: env arguments, e.g. ``control_period`` or a shorter ``duration``.
    :param controllers: names for :func:`baselines.make`.
    :param settle_time: see :func:`mecanum_gym.metrics.episode_metrics`.
    """
    results = evaluate_all(
        [resolve_policy(name) for name in controllers],
        ["paper"],
        [0],
        env_kwargs,
        settle_time=settle_time,
        keep_records=True,
        log=False,
    )
    return {label: result for (label, _), result in results.items()}


def paper_metrics(results: Mapping[str, EvaluationResult]) -> dict[str, dict[str, float]]:
    """``{controller: {metric: value}}`` of the single episode of each controller."""
    return {name: dict(result.episodes[0]) for name, result in results.items()}


def rank_controllers(
    metrics: Mapping[str, Mapping[str, float]], names: Sequence[str] = PAPER_METRICS
) -> dict[str, dict[str, int | None]]:
    """The rank of each controller on each metric: 1 is the best, equal values share a rank.

    :param metrics: ``{controller: {metric: value}}``.
    :param names: the metrics to rank (better is lower unless the metric's ``higher_is_worse``
        is False).
    :return: ``{metric: {controller: rank}}``; a NaN value gets no rank (None).
    """
    ranks: dict[str, dict[str, int | None]] = {}
    for name in names:
        sign = 1.0 if METRICS[name].higher_is_worse else -1.0
        values = {controller: sign * values[name] for controller, values in metrics.items()}
        finite = [v for v in values.values() if not math.isnan(v)]
        ranks[name] = {
            controller: None if math.isnan(v) else 1 + sum(other < v for other in finite)
            for controller, v in values.items()
        }
    return ranks


def paper_table(metrics: Mapping[str, Mapping[str, float]], names: Sequence[str] = PAPER_METRICS) -> str:
    """The Markdown table of the paper experiment: one row per controller, ``value (rank)`` cells."""
    ranks = rank_controllers(metrics, names)
    header = ["controller", *(f"{name} [{METRICS[name].unit}]" for name in names)]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for controller, values in metrics.items():
        cells = [_LABELS.get(controller, controller)]
        for name in names:
            rank = ranks[name][controller]
            cells.append("n/a" if rank is None else f"{values[name]:.4g} ({rank})")
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("(k): rank among the controllers on that metric, 1 = best (lowest).")
    return "\n".join(lines)


def _shade_window(ax: Axes, window: tuple[float, float] | None) -> None:
    if window is not None:
        ax.axvspan(*window, color="0.9", zorder=0, label="disturbance")


def _plot_paths(
    ax: Axes, reference: np.ndarray, traces: Mapping[str, Mapping[str, Any]], masks: Sequence[Any]
) -> None:
    """The reference and each controller's path, each cut by its mask of records."""
    ax.plot(*reference[masks[0], :2].T, "k-", lw=1.0, label="reference")
    for (name, trace), mask in zip(traces.items(), masks, strict=True):
        ax.plot(*trace["pose"][mask, :2].T, color=_COLORS.get(name), lw=1.0, label=_LABELS.get(name, name))


def _path_axes(ax: Axes, title: str) -> None:
    ax.set_title(title)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")


def plot_paper_figures(
    results: Mapping[str, EvaluationResult], out: Path, settle_time: float = DEFAULT_SETTLE_TIME
) -> list[Path]:
    """Write the figures 2 to 6 of the paper experiment into ``out``; their paths.

    Without a disturbance in the run (a ``duration`` below 10 s), figure 3 shows the whole path.

    :param results: :func:`run_paper`'s results (with records).
    :param settle_time: figures 4 and 5 show the errors from this time on as well, s.
    """
    traces = {name: result.episode_records(0) for name, result in results.items()}
    first = next(iter(traces.values()))
    reference = first["reference"]
    window = inferred_disturbance_window(first["time"], first["windowed_disturbance"])
    everything = [slice(None)] * len(traces)
    inside = everything
    if window is not None:
        # Figure 3 zooms on a square around the reference where the largest error of the window
        # occurs, four times that error wide each side, so that millimetre errors show.
        inside = [(t["time"] >= window[0]) & (t["time"] <= window[1]) for t in traces.values()]
        errors = np.stack(
            [
                np.where(m, position_errors(t["pose"], t["reference"]), 0.0)
                for t, m in zip(traces.values(), inside, strict=True)
            ]
        )
        worst = np.unravel_index(np.argmax(errors), errors.shape)
        half = max(4.0 * float(errors[worst]), 1e-3)
        low, high = reference[worst[1], :2] - half, reference[worst[1], :2] + half
    paths = []

    def save(fig: Figure, name: str) -> None:
        fig.tight_layout()
        paths.append(out / name)
        fig.savefig(paths[-1], dpi=120)

    fig = Figure(figsize=(6.0, 6.0))
    ax = fig.add_subplot()
    _plot_paths(ax, reference, traces, everything)
    ax.plot(*first["pose"][0, :2], "ko", ms=4, label="start")
    if window is not None:
        ax.add_patch(Rectangle(tuple(low), *(high - low), fill=False, ls="--", ec="tab:red", label="fig. 3"))
    _path_axes(ax, "Tracking the circle")
    save(fig, "fig2_trajectory.png")

    fig = Figure(figsize=(6.0, 6.0))
    ax = fig.add_subplot()
    _plot_paths(ax, reference, traces, inside)
    if window is None:
        _path_axes(ax, "No disturbance in this run: the whole path")
    else:
        ax.set_xlim(low[0], high[0])
        ax.set_ylim(low[1], high[1])
        _path_axes(ax, f"During the disturbance, {window[0]:.2f}-{window[1]:.2f} s")
    save(fig, "fig3_disturbance_zoom.png")

    for axis, label, name in ((0, "x", "fig4_x_error.png"), (1, "y", "fig5_y_error.png")):
        # Above, the whole run; below, after the start transient, on its own scale.
        fig = Figure(figsize=(7.0, 6.0))
        for ax, start in zip(fig.subplots(2, 1), (0.0, settle_time), strict=True):
            _shade_window(ax, window)
            for controller, trace in traces.items():
                keep = trace["time"] >= start
                error = trace["reference"][keep, axis] - trace["pose"][keep, axis]
                color, legend = _COLORS.get(controller), _LABELS.get(controller, controller)
                ax.plot(trace["time"][keep], error, color=color, lw=1.0, label=legend)
            ax.set_xlabel("t [s]")
            ax.set_ylabel(f"{label}_d - {label} [m]")
            ax.grid(True, alpha=0.3)
        fig.axes[0].set_title(f"Tracking error in {label}; below, from t = {settle_time:g} s")
        fig.axes[0].legend(loc="best", fontsize="small")
        save(fig, name)

    fig = Figure(figsize=(12.0, 2.4 * len(traces) + 0.6))
    axes = fig.subplots(len(traces), 4, sharex=True, sharey=True, squeeze=False)
    for row, (controller, trace) in enumerate(traces.items()):
        for wheel in range(4):
            ax = axes[row, wheel]
            _shade_window(ax, window)
            ax.plot(trace["time"][1:], trace["torque"][1:, wheel], color=_COLORS.get(controller), lw=0.8)
            ax.grid(True, alpha=0.3)
            if row == 0:
                ax.set_title(f"wheel {wheel + 1}")
            if row == len(traces) - 1:
                ax.set_xlabel("t [s]")
            if wheel == 0:
                ax.set_ylabel(f"{_LABELS.get(controller, controller)}\ntorque [N m]")
    save(fig, "fig6_torques.png")
    return paths


def plot_robustness(results: Results, path: Path, metric: str = "settled_rmse") -> Path:
    """Bars of ``metric`` (mean and 95 % confidence interval) per scenario and controller; its path.

    :param results: :func:`run_robustness`'s results.
    :param path: the PNG file to write.
    :param metric: a metric of :data:`mecanum_gym.metrics.METRICS`.
    """
    controllers = list(dict.fromkeys(policy for policy, _ in results))
    scenarios = list(dict.fromkeys(scenario for _, scenario in results))
    width = 0.8 / len(controllers)
    fig = Figure(figsize=(max(6.0, 1.3 * len(scenarios)), 4.0))
    ax = fig.subplots()
    shown: list[float] = []
    for k, controller in enumerate(controllers):
        stats = [results[controller, scenario].summary[metric] for scenario in scenarios]
        mean = np.array([s["mean"] for s in stats])
        ci = np.nan_to_num(np.array([s["ci95"] for s in stats]))
        shown += [value for value in mean if value > 0.0]
        x = np.arange(len(scenarios)) + (k - (len(controllers) - 1) / 2) * width
        ax.bar(
            x,
            mean,
            width,
            yerr=ci,
            capsize=3,
            color=_COLORS.get(controller),
            label=_LABELS.get(controller, controller),
        )
    ax.set_xticks(np.arange(len(scenarios)), scenarios, rotation=20, ha="right")
    if shown:  # a metric undefined everywhere (a run shorter than the settle time) stays linear
        ax.set_yscale("log")
    ax.set_ylabel(f"{metric} [{METRICS[metric].unit}]")
    ax.set_title(f"{metric}: mean and 95 % confidence interval")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


def run_robustness(
    seeds: Mapping[str, int] = ROBUSTNESS_SEEDS,
    env_kwargs: Mapping[str, Any] | None = None,
    controllers: Sequence[str] = CONTROLLERS,
    *,
    settle_time: float = DEFAULT_SETTLE_TIME,
) -> Results:
    """Each controller on each scenario of ``seeds``, with seeds ``0 .. n - 1``.

    :param seeds: ``{scenario: number of seeds}``.
    :param env_kwargs: env arguments, e.g. ``control_period``.
    :param controllers: names for :func:`baselines.make`.
    :param settle_time: see :func:`mecanum_gym.metrics.episode_metrics`.
    """
    return evaluate_all(
        [resolve_policy(name) for name in controllers],
        list(seeds),
        {scenario: list(range(count)) for scenario, count in seeds.items()},
        env_kwargs,
        settle_time=settle_time,
    )


def main(argv: list[str] | None = None) -> int:
    """Run ``mecanum-paper``; 0 on success, 2 on bad input (the message on stderr)."""
    parser = argparse.ArgumentParser(
        prog="mecanum-paper",
        description="The paper's experiment with PID, SMC and NNASMC (figures 2-6, metrics), "
        "or a robustness study over several scenarios.",
    )
    parser.add_argument("--out", type=Path, default=Path("results/paper"), help="output directory")
    parser.add_argument("--robustness", action="store_true", help="run the robustness study instead")
    parser.add_argument(
        "--seeds",
        type=int,
        default=ROBUSTNESS_SEEDS["randomized"],
        help=f"robustness: seeds per scenario (default {ROBUSTNESS_SEEDS['randomized']})",
    )
    add_env_options(parser)
    args = parser.parse_args(argv)
    env_kwargs = env_arguments(args.control_period, args.duration)
    settings: dict[str, Any] = {"env_kwargs": env_kwargs, "settle_time": args.settle_time}
    try:
        if args.seeds < 1:
            raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
        if args.robustness:
            seeds = {name: 1 if count == 1 else args.seeds for name, count in ROBUSTNESS_SEEDS.items()}
            robustness = run_robustness(seeds, env_kwargs, settle_time=args.settle_time)
        else:
            results = run_paper(env_kwargs, settle_time=args.settle_time)
    except ValueError as error:
        print(f"mecanum-paper: error: {error}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    if args.robustness:
        table = markdown_table(robustness)
        (args.out / "robustness.md").write_text(table + "\n")
        write_summary_json(args.out / "robustness.json", robustness, {**settings, "seeds": seeds})
        write_episodes_csv(args.out / "robustness_episodes.csv", robustness)
        print(f"wrote {plot_robustness(robustness, args.out / 'robustness.png')}", file=sys.stderr)
        print(table)
        return 0
    metrics = paper_metrics(results)
    (args.out / "metrics.json").write_text(json.dumps(json_safe(metrics), indent=2) + "\n")
    for path in plot_paper_figures(results, args.out, args.settle_time):
        print(f"wrote {path}", file=sys.stderr)
    print(paper_table(metrics))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
