r"""The tuned controllers against their defaults on held-out test seeds, and the best of family.

::

    mecanum-tuning-report --scenario paper randomized --seeds 10000-10099 [--out results/tuned]

For every scenario and controller (ADRC and MPC where every scenario has a study of them), runs
the default options and the tuned ones
(``train/configs/tuned/<controller>_<scenario>.yaml``) on the same seeds with
:func:`mecanum_gym.evaluation.episodes.evaluate` and prints one Markdown row: the mean ``settled_rmse``,
``control_energy`` and ``chattering`` of each (default -> tuned) and whether the pair is the
scenario's best of family (chosen on the validation seeds, see :mod:`train.tuned`). The
``mecanum-eval`` outputs (``episodes.csv``, ``summary.json``) of all the runs go to ``--out``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mecanum_gym.scenario.presets import PRESETS
from train.cli import parse_seeds, summary
from train.policies import evaluate_all, resolve_policy
from train.reporting import Results, write_episodes_csv, write_summary_json
from train.tuned import best_of_family, tuned_paths

__all__ = ["main", "report_table"]


def report_table(results: Results, scenarios: list[str], controllers: list[str]) -> str:
    """One row per scenario and controller: default -> tuned, on the evaluated seeds."""
    header = [
        "scenario",
        "controller",
        "settled RMSE [mm], default -> tuned",
        "energy [N² m² s]",
        "chattering [N m]",
        "best of family",
    ]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for scenario in scenarios:
        best = best_of_family(scenario)
        for controller in controllers:
            default = results[controller, scenario].summary
            tuned = results[f"{controller}:tuned", scenario].summary

            def pair(metric: str, scale: float = 1.0, d: dict = default, t: dict = tuned) -> str:
                return f"{d[metric]['mean'] * scale:.4g} -> {t[metric]['mean'] * scale:.4g}"

            marker = ""
            if best.controller == controller:
                marker = "tuned" if best.options_path is not None else "default"
            cells = [
                scenario,
                controller,
                pair("settled_rmse", 1e3),
                pair("control_energy"),
                pair("chattering"),
            ]
            lines.append("| " + " | ".join([*cells, marker]) + " |")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``mecanum-tuning-report``."""
    parser = argparse.ArgumentParser(prog="mecanum-tuning-report", description=summary(__doc__))
    parser.add_argument("--scenario", nargs="+", required=True, help="scenario presets")
    parser.add_argument(
        "--seeds", nargs="+", default=["10000-10099"], help="test seeds (default 10000-10099)"
    )
    parser.add_argument("--out", type=Path, default=Path("results/tuned"), help="output directory")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Print the table; 0 on success, 2 on bad input (the message on stderr)."""
    from baselines import CONTROLLERS

    parser = build_parser()
    args = parser.parse_args(argv)
    # The paper's three have a record everywhere (best_of_family checks); ADRC and MPC where tuned.
    controllers = [c for c in CONTROLLERS if all(tuned_paths(c, s)[1].is_file() for s in args.scenario)]
    try:
        unknown = [name for name in args.scenario if name not in PRESETS]
        if unknown:
            raise ValueError(f"unknown scenario(s) {unknown}; known: {sorted(PRESETS)}")
        for scenario in args.scenario:
            best_of_family(scenario)
        seeds = parse_seeds(args.seeds)
        policies = [resolve_policy(f"{c}{suffix}") for c in controllers for suffix in ("", ":tuned")]
        results = evaluate_all(policies, args.scenario, seeds)
    except ValueError as error:
        print(f"tuning_report: error: {error}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    write_episodes_csv(args.out / "episodes.csv", results)
    settings = {"scenarios": args.scenario, "seeds": seeds}
    write_summary_json(args.out / "summary.json", results, settings)
    print(report_table(results, args.scenario, controllers))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
