r"""``mecanum-pareto``: control energy against settled RMSE, one figure per scenario.

::

    mecanum-pareto --scenario paper randomized --seeds 10000-10099 --out results/pareto
                   [--policy pid smc nnasmc adrc mpc pid:tuned ... mpc:tuned best MODEL.zip]
                   [--outer-kp 1.5 2 3 4 6 8 12]

Every policy (any name ``mecanum-eval`` takes) is one point: its mean ``control_energy`` and mean
``settled_rmse`` over the seeds. The classical front is NNASMC with its default options but the
outer-loop gain ``outer_kp`` (the bandwidth of the pose loop) swept over ``--outer-kp``: a stiffer
outer loop tracks more closely for more energy. Writes ``OUT/pareto_<scenario>.png`` and
``OUT/pareto.csv`` (one row per scenario and point).
"""

from __future__ import annotations

import argparse
import csv
from collections.abc import Sequence
from functools import partial
from pathlib import Path

from baselines import CONTROLLERS
from mecanum_gym.scenario.presets import PRESETS
from train.cli import MissingExtra, fail, parse_seeds, require_extra
from train.policies import NamedPolicy, evaluate_all, resolve_policy, scripted_policy

__all__ = ["DEFAULT_OUTER_KP", "DEFAULT_POLICIES", "front_policies", "main", "plot_scenario"]

#: The outer-loop gains of the classical front, 1/s (the default is 4).
DEFAULT_OUTER_KP = (1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0)

#: The policies of the figure unless ``--policy`` says otherwise: every controller, at its defaults
#: and tuned.
DEFAULT_POLICIES = (*CONTROLLERS, *(f"{name}:tuned" for name in CONTROLLERS))

_FRONT = "nnasmc outer_kp="


def front_policies(outer_kp: Sequence[float]) -> list[NamedPolicy]:
    """NNASMC with each outer-loop gain of ``outer_kp``, labelled ``"nnasmc outer_kp=K"``."""
    return [
        NamedPolicy(f"{_FRONT}{kp:g}", partial(scripted_policy, "nnasmc", outer_kp=kp)) for kp in outer_kp
    ]


def plot_scenario(scenario: str, points: dict[str, tuple[float, float]], path: Path) -> None:
    """Draw ``{label: (control_energy, settled_rmse)}``: the front as a line, the others as markers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(7, 4.5))
    front = sorted(
        (energy, rmse, label) for label, (energy, rmse) in points.items() if label.startswith(_FRONT)
    )
    axes.plot(
        [p[0] for p in front], [p[1] * 1e3 for p in front], "o-", color="0.6", label="NNASMC, outer_kp swept"
    )
    for energy, rmse, label in front:
        axes.annotate(label.removeprefix(_FRONT), (energy, rmse * 1e3), fontsize=7, color="0.4",
                      textcoords="offset points", xytext=(3, 3))  # fmt: skip
    markers = iter("sD^v<>pPX*h")
    for label, (energy, rmse) in points.items():
        if not label.startswith(_FRONT):
            axes.plot(energy, rmse * 1e3, next(markers, "o"), markersize=8, label=label)
    axes.set_yscale("log")
    axes.set_xlabel("control energy [N² m² s]")
    axes.set_ylabel("settled RMSE [mm]")
    axes.set_title(f"{scenario}: energy against settled tracking error")
    axes.grid(True, which="both", alpha=0.3)
    axes.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``mecanum-pareto``."""
    parser = argparse.ArgumentParser(prog="mecanum-pareto", description="Energy against settled RMSE.")
    parser.add_argument("--scenario", nargs="+", required=True, help="scenario presets")
    parser.add_argument(
        "--policy", nargs="+", default=list(DEFAULT_POLICIES), help="policies (mecanum-eval names)"
    )
    parser.add_argument("--seeds", nargs="+", default=["10000-10099"], help="seeds (default 10000-10099)")
    parser.add_argument(
        "--outer-kp",
        nargs="+",
        type=float,
        default=list(DEFAULT_OUTER_KP),
        help="outer-loop gains of the front",
    )
    parser.add_argument("--out", type=Path, default=Path("results/pareto"), help="output directory")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``mecanum-pareto``; 0 on success, 2 on bad input (the message on stderr)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        require_extra("plots", parser.prog)
        unknown = [name for name in args.scenario if name not in PRESETS]
        if unknown:
            raise ValueError(f"unknown scenario(s) {unknown}; known: {sorted(PRESETS)}")
        seeds = parse_seeds(args.seeds)
        policies = [resolve_policy(spec) for spec in args.policy] + front_policies(args.outer_kp)
        results = evaluate_all(policies, args.scenario, seeds)
    except (MissingExtra, ValueError) as error:
        return fail(parser.prog, error)
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "pareto.csv").open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(["scenario", "policy", "control_energy", "settled_rmse"])
        for scenario in args.scenario:
            points = {
                policy.label: (
                    results[policy.label, scenario].summary["control_energy"]["mean"],
                    results[policy.label, scenario].summary["settled_rmse"]["mean"],
                )
                for policy in policies
            }
            for label, (energy, rmse) in points.items():
                writer.writerow([scenario, label, repr(energy), repr(rmse)])
            plot_scenario(scenario, points, args.out / f"pareto_{scenario}.png")
            print(f"wrote {args.out / f'pareto_{scenario}.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
