"""``mecanum-paper``: the paper's experiment (section 4) with its three controllers; a robustness study.

::

    mecanum-paper --out DIR [--control-period 0.01|0.001] [--scenario paper|FILE.yaml]
    mecanum-paper --robustness --out DIR [--seeds 100] [--scenario NAME|FILE.yaml ...]

The first form runs PID, SMC and NNASMC (:func:`baselines.make`) on the ``paper`` scenario (or the
one given; seed 0, the scenario has no random part) and writes the paper's figures as PNG files
(see :func:`plot_paper_figures`): ``fig2_trajectory.png`` (the path and the start transient),
``fig3_disturbance_zoom.png`` (around the largest error during the disturbance),
``fig4_x_error.png`` and ``fig5_y_error.png`` (the errors against time) and ``fig6_torques.png``
(the wheel torques and the torque limit); and ``metrics.json`` (``{controller: {metric: value}}``,
the metrics of :mod:`mecanum_gym.evaluation.metrics`), and prints the table of :func:`paper_table`, with
each controller's rank on each metric.

``--robustness`` runs the five controllers (``baselines.CONTROLLERS``, default options) on the
scenarios of :data:`ROBUSTNESS_SEEDS`, 100 seeds each by default (every seed draws another plant,
start or disturbance; the deterministic ``paper_s2r`` runs once), and writes ``robustness.md`` (the
table it prints: means and 95 % confidence intervals, failures = early terminations), ``robustness.json``,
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
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from baselines import CONTROLLERS, PAPER_CONTROLLERS
from mecanum_gym.envs.arguments import split_kwargs
from mecanum_gym.evaluation.episodes import EvaluationResult
from mecanum_gym.evaluation.metrics import (
    DEFAULT_SETTLE_TIME,
    METRICS,
    inferred_disturbance_window,
    position_errors,
)
from train.cli import (
    MissingExtra,
    add_env_options,
    env_arguments,
    fail,
    prepare_output,
    require_extra,
    scenario_spec,
)
from train.policies import evaluate_all, resolve_policy
from train.reporting import Results, json_safe, markdown_table, write_episodes_csv, write_summary_json

# matplotlib (the "plots" extra) is imported where the figures are drawn, so that mecanum-paper
# without it says which extra to install.
if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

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

#: Scenarios of the robustness study and their number of seeds. Every scenario but ``paper_s2r``
#: draws its plant, start or disturbance per seed; ``paper_s2r`` is deterministic
#: (``tests/test_paper.py`` checks the scenarios given one seed), so one seed says all.
ROBUSTNESS_SEEDS: dict[str, int] = {
    "randomized": 100,
    "heavy_payload": 100,
    "high_friction": 100,
    "figure_eight": 100,
    "square": 100,
    "randomized_s2r": 100,
    "paper_s2r": 1,
    "randomized_s2r_slip": 100,
}

_LABELS = {"pid": "PID", "smc": "SMC", "nnasmc": "NNASMC", "adrc": "ADRC", "mpc": "MPC"}
_COLORS = {
    "pid": "tab:blue", "smc": "tab:orange", "nnasmc": "tab:green", "adrc": "tab:red", "mpc": "tab:purple",
}  # fmt: skip


def run_paper(
    env_kwargs: Mapping[str, Any] | None = None,
    controllers: Sequence[str] = PAPER_CONTROLLERS,
    *,
    settle_time: float = DEFAULT_SETTLE_TIME,
    scenario: str = "paper",
) -> dict[str, EvaluationResult]:
    """Each controller on ``scenario``, seed 0, with its records kept.

    :param env_kwargs: env arguments, e.g. ``control_period`` or a shorter ``duration``.
    :param controllers: names for :func:`baselines.make`.
    :param settle_time: see :func:`mecanum_gym.evaluation.metrics.episode_metrics`.
    :param scenario: a preset name or a YAML scenario file (see :func:`train.cli.scenario_spec`).
    :raises ValueError: an unknown scenario or a bad scenario file.
    """
    results = evaluate_all(
        [resolve_policy(name) for name in controllers],
        [(scenario, scenario_spec(scenario))],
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


_STYLES = {"pid": "-", "smc": "--", "nnasmc": ":"}

#: Figure 6's last column shows the torques of this many last control steps, one by one.
TORQUE_ZOOM_STEPS = 25


def _style(name: str) -> dict[str, Any]:
    """Colour, line style and legend label of a controller's curves."""
    return {"color": _COLORS.get(name), "ls": _STYLES.get(name, "-"), "label": _LABELS.get(name, name)}


def _shade_window(ax: Axes, window: tuple[float, float] | None) -> None:
    if window is not None:
        ax.axvspan(*window, color="0.9", zorder=0, label="disturbance")


def _plot_paths(
    ax: Axes,
    reference: NDArray[np.float64],
    traces: Mapping[str, Mapping[str, Any]],
    keep: NDArray[np.bool_] | None = None,
    origin: NDArray[np.float64] | None = None,
    scale: float = 1.0,
) -> None:
    """The reference (wide, grey, underneath) and each controller's path, in distinct line styles.

    :param keep: the records to draw (the same for every controller); None: all.
    :param origin: subtracted from the positions before ``scale`` multiplies them.
    """
    shift = np.zeros(2) if origin is None else origin
    rows = slice(None) if keep is None else keep
    ax.plot(*((reference[rows, :2] - shift) * scale).T, color="0.7", lw=4.0, label="reference", zorder=1)
    for name, trace in traces.items():
        ax.plot(*((trace["pose"][rows, :2] - shift) * scale).T, lw=1.4, zorder=2, **_style(name))


def _path_axes(ax: Axes, title: str, unit: str = "m") -> None:
    ax.set_title(title)
    ax.set_xlabel(f"x [{unit}]")
    ax.set_ylabel(f"y [{unit}]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")


def _worst_error(traces: Mapping[str, Mapping[str, Any]], window: tuple[float, float]) -> tuple[int, float]:
    """The record index and size of the largest position error inside ``window``, any controller."""
    best_index, best_error = 0, -1.0
    for trace in traces.values():
        inside = (trace["time"] >= window[0]) & (trace["time"] <= window[1])
        errors = np.where(inside, position_errors(trace["pose"], trace["reference"]), -1.0)
        index = int(np.argmax(errors))
        if errors[index] > best_error:
            best_index, best_error = index, float(errors[index])
    return best_index, best_error


def plot_paper_figures(
    results: Mapping[str, EvaluationResult], out: Path, settle_time: float = DEFAULT_SETTLE_TIME
) -> list[Path]:
    """Write the figures 2 to 6 of the paper experiment into ``out``; their paths.

    - Figure 2: the whole path (the three controllers coincide at this scale) and, beside it, the
      start transient, where the position error exceeds 1 cm; a circle marks figure 3's place.
    - Figure 3: the paths around the largest position error inside the disturbance window, in mm
      from the reference at that time, with each controller's position at that time marked.
    - Figures 4 and 5: the x and y errors over the whole run, in mm, and below on the same time
      axis in micrometres, scaled to the errors from ``settle_time`` on.
    - Figure 6: the wheel torques of each controller with the torque limit, and beside them
      wheel 1 over the last :data:`TORQUE_ZOOM_STEPS` steps, where the chattering shows step by
      step.

    Without a disturbance in the run (a ``duration`` below 10 s), figure 3 shows the end of the run.

    :param results: :func:`run_paper`'s results (with records), all of one scenario and length.
    :param settle_time: figures 4 and 5 scale their lower panel to the errors from this time on, s.
    """
    from matplotlib.figure import Figure

    traces = {name: result.episode_records(0) for name, result in results.items()}
    first = next(iter(traces.values()))
    time, reference = first["time"], first["reference"]
    scenario = next(iter(results.values())).scenario
    window = inferred_disturbance_window(time, first["windowed_disturbance"])
    paths: list[Path] = []

    def save(fig: Figure, name: str) -> None:
        fig.tight_layout()
        paths.append(out / name)
        fig.savefig(paths[-1], dpi=120)

    # Figure 3's place: the largest error during the disturbance, or the end of the run.
    if window is not None:
        worst, error = _worst_error(traces, window)
        where = f"the largest error during the disturbance ({window[0]:.0f}-{window[1]:.0f} s)"
    else:
        worst, error = (
            len(time) - 1,
            max(float(position_errors(t["pose"], t["reference"])[-1]) for t in traces.values()),
        )
        where = "the end of the run (no disturbance in it)"
    half = max(4.0 * error, 1e-3)
    centre = reference[worst, :2]

    fig = Figure(figsize=(12.0, 6.0))
    whole, start = fig.subplots(1, 2)
    _plot_paths(whole, reference, traces)
    whole.plot(*first["pose"][0, :2], "ko", ms=4, label="start")
    whole.plot(*centre, "o", ms=16, mfc="none", mec="tab:red", mew=1.5, label="fig. 3")
    path_name = scenario.trajectory.name.replace("_", " ")
    _path_axes(whole, f"Tracking the {path_name} (the three paths coincide at this scale)")
    transient = np.zeros(len(time), dtype=bool)
    for trace in traces.values():
        transient |= position_errors(trace["pose"], trace["reference"]) > 0.01
    above = np.flatnonzero(transient)
    end = int(above[-1]) + 1 if above.size else len(time)
    _plot_paths(start, reference, traces, np.arange(len(time)) < end)
    start.plot(*first["pose"][0, :2], "ko", ms=4, label="start")
    _path_axes(start, f"The start transient, t = 0-{time[end - 1]:.1f} s (error above 1 cm)")
    save(fig, "fig2_trajectory.png")

    fig = Figure(figsize=(6.5, 6.5))
    ax = fig.add_subplot()
    near = np.abs(np.arange(len(time)) - worst) <= max(
        1, int(np.ceil(4 * half / max(1e-9, _speed(reference, worst))))
    )
    _plot_paths(ax, reference, traces, near, origin=centre, scale=1e3)
    ax.plot(0.0, 0.0, "o", color="0.4", ms=7, label=f"reference at t = {time[worst]:.2f} s", zorder=3)
    for name, trace in traces.items():
        offset = (trace["pose"][worst, :2] - centre) * 1e3
        ax.plot(*offset, "o", ms=6, color=_COLORS.get(name), zorder=4)
    ax.set_xlim(-half * 1e3, half * 1e3)
    ax.set_ylim(-half * 1e3, half * 1e3)
    _path_axes(ax, f"Around t = {time[worst]:.2f} s, {where}", unit="mm")
    ax.set_title(f"Around t = {time[worst]:.2f} s,\n{where}", fontsize="medium")
    ax.set_xlabel(f"x {'-' if centre[0] >= 0 else '+'} {abs(centre[0]):.4f} m [mm]")
    ax.set_ylabel(f"y {'-' if centre[1] >= 0 else '+'} {abs(centre[1]):.4f} m [mm]")
    save(fig, "fig3_disturbance_zoom.png")

    for axis, label, name in ((0, "x", "fig4_x_error.png"), (1, "y", "fig5_y_error.png")):
        fig = Figure(figsize=(7.5, 6.5))
        upper, lower = fig.subplots(2, 1, sharex=True)
        settled = time >= settle_time
        largest = 0.0
        for ax, scale in ((upper, 1e3), (lower, 1e6)):
            _shade_window(ax, window)
            for controller, trace in traces.items():
                error = trace["reference"][:, axis] - trace["pose"][:, axis]
                ax.plot(trace["time"], error * scale, lw=1.1, **_style(controller))
                if ax is lower and settled.any():
                    largest = max(largest, float(np.abs(error[trace["time"] >= settle_time]).max()) * scale)
            ax.grid(True, alpha=0.3)
        upper.set_ylabel(f"{label}_d - {label} [mm]")
        upper.set_title(f"Tracking error in {label}")
        upper.legend(loc="best", fontsize="small")
        lower.set_ylabel(f"{label}_d - {label} [µm]")
        lower.set_xlabel("t [s]")
        if largest > 0.0:
            lower.set_ylim(-1.15 * largest, 1.15 * largest)
        lower.set_title(f"The same in µm, scaled to the errors from t = {settle_time:g} s on")
        lower.set_xlim(time[0], time[-1])
        save(fig, name)

    limit = scenario.torque_limit
    fig = Figure(figsize=(15.0, 2.4 * len(traces) + 0.6))
    axes = fig.subplots(len(traces), 5, squeeze=False, gridspec_kw={"width_ratios": [1, 1, 1, 1, 1.1]})
    last = slice(max(1, len(time) - TORQUE_ZOOM_STEPS), None)
    for row, (controller, trace) in enumerate(traces.items()):
        color, name = _COLORS.get(controller), _LABELS.get(controller, controller)
        for wheel in range(4):
            ax = axes[row, wheel]
            ax.sharex(axes[0, 0])
            ax.sharey(axes[0, 0])
            _shade_window(ax, window)
            ax.plot(trace["time"][1:], trace["torque"][1:, wheel], color=color, lw=0.6)
            for bound in (-limit, limit):
                ax.axhline(
                    bound, color="tab:red", ls="--", lw=0.9, label="torque limit" if bound > 0 else None
                )
            ax.grid(True, alpha=0.3)
            if row == 0:
                ax.set_title(f"wheel {wheel + 1}")
            if row == len(traces) - 1:
                ax.set_xlabel("t [s]")
            if wheel == 0:
                ax.set_ylabel(f"{name}\ntorque [N m]")
        ax = axes[row, 4]
        ax.step(
            trace["time"][last], trace["torque"][last, 0], where="pre", color=color, lw=1.0, marker=".", ms=3
        )
        ax.grid(True, alpha=0.3)
        if row == 0:
            ax.set_title(f"wheel 1, the last {TORQUE_ZOOM_STEPS} steps")
        if row == len(traces) - 1:
            ax.set_xlabel("t [s]")
    axes[0, 0].legend(loc="upper right", fontsize="small")
    save(fig, "fig6_torques.png")
    return paths


def _speed(reference: NDArray[np.float64], index: int) -> float:
    """Distance the reference moves per record around ``index``, m."""
    low, high = max(0, index - 1), min(len(reference) - 1, index + 1)
    return float(np.hypot(*(reference[high, :2] - reference[low, :2]))) / max(1, high - low)


def plot_robustness(results: Results, path: Path, metric: str = "settled_rmse") -> Path:
    """Bars of ``metric`` (mean and 95 % confidence interval) per scenario and controller; its path.

    :param results: :func:`run_robustness`'s results.
    :param path: the PNG file to write.
    :param metric: a metric of :data:`mecanum_gym.evaluation.metrics.METRICS`.
    """
    from matplotlib.figure import Figure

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

    :param seeds: ``{scenario: number of seeds}``, a scenario being a preset name or a YAML file.
    :param env_kwargs: env arguments, e.g. ``control_period``.
    :param controllers: names for :func:`baselines.make`.
    :param settle_time: see :func:`mecanum_gym.evaluation.metrics.episode_metrics`.
    """
    return evaluate_all(
        [resolve_policy(name) for name in controllers],
        [(scenario, scenario_spec(scenario)) for scenario in seeds],
        {scenario: list(range(count)) for scenario, count in seeds.items()},
        env_kwargs,
        settle_time=settle_time,
    )


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``mecanum-paper``."""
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
    parser.add_argument(
        "--scenario",
        nargs="+",
        default=None,
        help="preset or YAML scenario file: the experiment's (default paper) or, with --robustness, "
        "the scenarios (default: " + " ".join(ROBUSTNESS_SEEDS) + ")",
    )
    add_env_options(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``mecanum-paper``; 0 on success, 2 on bad input (the message on stderr)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    env_kwargs = env_arguments(args.control_period, args.duration)
    settings: dict[str, Any] = {"env_kwargs": env_kwargs, "settle_time": args.settle_time}
    try:
        require_extra("plots", parser.prog)
        if args.seeds < 1:
            raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
        names = args.scenario or (list(ROBUSTNESS_SEEDS) if args.robustness else ["paper"])
        if not args.robustness and len(names) != 1:
            raise ValueError(f"the experiment runs on one --scenario, got {len(names)}: {names}")
        for name in names:
            split_kwargs(scenario_spec(name), env_kwargs)
        prepare_output(args.out)
        if args.robustness:
            seeds = {name: 1 if ROBUSTNESS_SEEDS.get(name) == 1 else args.seeds for name in names}
            robustness = run_robustness(seeds, env_kwargs, settle_time=args.settle_time)
        else:
            results = run_paper(env_kwargs, settle_time=args.settle_time, scenario=names[0])
    except (MissingExtra, ValueError) as error:
        return fail(parser.prog, error)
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
