r"""``mecanum-eval``: score scripted controllers and saved models on scenarios and seeds.

::

    mecanum-eval --policy pid smc nnasmc runs/residual_sac_s0/best_model.zip \\
                 --scenario paper randomized my_scenario.yaml --seeds 0-99 --out results/eval \\
                 [--control-period 0.01] [--ray [--address HOST:PORT | --num-cpus N]]

Every policy runs on every scenario for the same seeds through
:func:`mecanum_gym.evaluation.episodes.evaluate`, so all of them face the same episodes. The command prints
a Markdown table (policy x scenario, mean +- half-width of the 95 % confidence interval of the
main metrics, and the number of early terminations) and writes ``DIR/episodes.csv`` (one row per
policy, scenario and seed) and ``DIR/summary.json`` (the aggregate of every metric). With
``--ray`` each policy and scenario is a Ray task (:mod:`train.ray_evaluation`), on a local Ray or
the cluster at ``--address``: the same episodes and the same files, the evaluations side by side.

A scenario is a preset name or a YAML file holding a scenario mapping (read with
``yaml.safe_load``, checked as keyword arguments are, see :func:`train.cli.load_scenario_file`);
a file is labelled by its path in the table and files.

A policy is a controller name of :mod:`baselines` (``pid``, ``smc``, ``nnasmc``), a controller with
options (``nnasmc:path/to/options.yaml``, ``nnasmc:tuned`` for the options ``mecanum-tune`` wrote
for the scenario evaluated), the best scripted controller of a scenario (``best``, ``best:SCENARIO``;
see :mod:`train.tuned`), or the path of a
model saved by ``mecanum-train`` (a ``.zip``, loaded by :func:`agents.load_policy`). Loading a
model zip or a VecNormalize pickle runs code from it: evaluate only files you trust.
"""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path

from mecanum_gym.envs.arguments import split_kwargs
from mecanum_gym.physics.jit import host_cpu
from mecanum_gym.scenario.presets import PRESETS
from train.cli import (
    MissingExtra,
    add_env_options,
    env_arguments,
    fail,
    parse_seeds,
    prepare_output,
    require_extra,
    scenario_spec,
)
from train.policies import LEARNED_ROWS_NOTE, check_distinct, evaluate_all, resolve_policy
from train.ray_cluster import check_address
from train.reporting import markdown_table, write_episodes_csv, write_summary_json

__all__ = ["build_parser", "main", "policy_help"]


def policy_help() -> str:
    """The forms of ``--policy`` and the scenario presets, as ``mecanum-eval --help`` ends with them."""
    from baselines import CONTROLLERS

    presets = textwrap.fill(", ".join(PRESETS), width=76, initial_indent="  ", subsequent_indent="  ")
    return f"""\
policies (--policy), each one of:
  C              controller family C ({", ".join(CONTROLLERS)}) with its default options
  C:FILE.yaml    controller C with the options of a YAML file, e.g.
                 nnasmc:train/configs/tuned/nnasmc_paper.yaml
  C:tuned        controller C with the options mecanum-tune wrote for the scenario
                 evaluated (train/configs/tuned/C_SCENARIO.yaml)
  best           the best of family of the scenario evaluated: of every controller
                 family, tuned or default, the one with the lowest validation
                 settled_rmse in the scenario's tuning records (train/configs/tuned/)
  best:SCENARIO  the best of family of the preset SCENARIO, run on every scenario
                 evaluated
  MODEL.zip      a model saved by mecanum-train (needs the "rl" extra); loading a
                 model runs code from it: evaluate only files you trust

scenarios (--scenario): a preset or a YAML file of a scenario mapping. Presets:
{presets}
"""


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``mecanum-eval``."""
    parser = argparse.ArgumentParser(
        prog="mecanum-eval",
        description="Score policies on MecanumTrack-v0 scenarios and seeds.",
        epilog=policy_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--policy",
        nargs="+",
        required=True,
        help="controllers (C, C:FILE.yaml, C:tuned), best, best:SCENARIO or model zips: see below",
    )
    parser.add_argument(
        "--scenario",
        nargs="+",
        default=["paper"],
        help="scenario presets (see below) or YAML scenario files (default paper)",
    )
    parser.add_argument(
        "--seeds", nargs="+", default=["0-99"], help="seeds, e.g. 0-99 or 0,5,7 (default 0-99)"
    )
    parser.add_argument("--out", type=Path, default=Path("results/eval"), help="output directory")
    parser.add_argument(
        "--ray",
        action="store_true",
        help="one Ray task per policy and scenario, side by side (the same results; needs the sweep extra)",
    )
    parser.add_argument("--address", help="with --ray: an existing Ray cluster (default: a local Ray)")
    parser.add_argument("--num-cpus", type=int, help="with --ray: CPUs of the local Ray (default all)")
    add_env_options(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``mecanum-eval``; 0 on success, 2 on bad input (the message on stderr)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        require_extra("stats", parser.prog)
        if not args.ray and (args.address is not None or args.num_cpus is not None):
            raise ValueError("--address and --num-cpus need --ray")
        if args.ray:
            require_extra("sweep", f"{parser.prog} --ray", ("ray",))
            check_address(args.address)
        seeds = parse_seeds(args.seeds)
        policies = [resolve_policy(spec) for spec in args.policy]
        env_kwargs = env_arguments(args.control_period, args.duration)
        scenarios = [(name, scenario_spec(name)) for name in args.scenario]
        for _, spec in scenarios:
            split_kwargs(spec, env_kwargs)
        check_distinct(args.policy, args.scenario)
        prepare_output(args.out)
        if args.ray:
            from train.ray_evaluation import evaluate_all_on_ray

            results = evaluate_all_on_ray(
                args.policy, scenarios, seeds, env_kwargs, settle_time=args.settle_time,
                address=args.address, num_cpus=args.num_cpus,
            )  # fmt: skip
        else:
            results = evaluate_all(policies, scenarios, seeds, env_kwargs, settle_time=args.settle_time)
    except (MissingExtra, ValueError) as error:
        return fail(parser.prog, error)
    write_episodes_csv(args.out / "episodes.csv", results)
    settings = {
        "policies": args.policy,
        "scenarios": args.scenario,
        "seeds": seeds,
        "env_kwargs": env_kwargs,
        "settle_time": args.settle_time,
        "machine": host_cpu(),
    }
    write_summary_json(args.out / "summary.json", results, settings)
    print(markdown_table(results))
    if any(policy.learned for policy in policies):
        print(f"\n{LEARNED_ROWS_NOTE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
