"""Every speed figure of MecanumTrack in one run, with the targets it is held to.

Usage::

    mecanum-benchmarks            # the full set (5 minutes on 2 cores, and residual trainings)
    mecanum-benchmarks --quick    # fewer sizes and repetitions (a minute or two)
    mecanum-benchmarks --only vector memory

from the repository's root.

Figures are medians over repetitions with their min-max; ratios compare runs made in the same
invocation. Timings on a machine shared with other work vary: the load average is printed at the
start and the end.
"""

from __future__ import annotations

import argparse
import os
import platform
from collections.abc import Callable
from dataclasses import dataclass

import gymnasium
import numba
import numpy as np
import stable_baselines3 as sb3
import torch

from benchmarks import (
    comparator_speed,
    controller_calls,
    env_throughput,
    evaluation_speed,
    memory,
    residual_throughput,
    sb3_throughput,
    startup,
    traction,
)
from benchmarks.timing import Report
from mecanum_gym.physics.jit import host_cpu
from train.cli import summary


@dataclass(frozen=True)
class Settings:
    """How much each section measures.

    :param repeats: repetitions of in-process timings.
    :param seconds: approximate duration of one repetition of a step loop, s.
    :param process_repeats: fresh processes per start-up figure.
    :param compile_repeats: fresh-cache compilations (each followed by a cached start).
    :param native_sizes: robots of the native vector env.
    :param sync_sizes: envs of ``SyncVectorEnv``.
    :param memory_sizes: robots of the memory runs.
    :param eval_repeats: in-process repetitions of the evaluation.
    :param eval_fresh_repeats: fresh-process repetitions of the evaluation.
    :param comparator_repeats: repetitions of the comparators' evaluations.
    :param ppo_n_steps: PPO rollout length per env.
    :param ppo_rollouts: PPO rollouts per run.
    :param ppo_rounds: parts in which the two PPO runs alternate.
    :param residual_envs: envs of the residual rollouts and trainings.
    :param residual_ppo_timesteps: steps of each residual PPO run (as shipped, and at ``residual_envs`` envs).
    :param residual_sac_timesteps: steps of each residual SAC run.
    """

    repeats: int
    seconds: float
    process_repeats: int
    compile_repeats: int
    native_sizes: tuple[int, ...]
    sync_sizes: tuple[int, ...]
    memory_sizes: tuple[int, ...]
    eval_repeats: int
    eval_fresh_repeats: int
    comparator_repeats: int
    ppo_n_steps: int
    ppo_rollouts: int
    ppo_rounds: int
    residual_envs: int
    residual_ppo_timesteps: int
    residual_sac_timesteps: int


FULL = Settings(
    repeats=7,
    seconds=0.3,
    process_repeats=7,
    compile_repeats=5,
    native_sizes=(1, 64, 1024, 16384),
    sync_sizes=(64, 16384),
    memory_sizes=(1024, 4096, 16384, 65536),
    eval_repeats=5,
    eval_fresh_repeats=3,
    comparator_repeats=2,
    ppo_n_steps=64,
    ppo_rollouts=120,
    ppo_rounds=6,
    residual_envs=64,
    residual_ppo_timesteps=131_072,
    residual_sac_timesteps=15_000,
)
QUICK = Settings(
    repeats=5,
    seconds=0.1,
    process_repeats=5,
    compile_repeats=1,
    native_sizes=(1, 64, 1024, 16384),
    sync_sizes=(64,),
    memory_sizes=(1024, 4096, 16384),
    eval_repeats=2,
    eval_fresh_repeats=1,
    comparator_repeats=1,
    ppo_n_steps=64,
    ppo_rollouts=8,
    ppo_rounds=2,
    residual_envs=64,
    residual_ppo_timesteps=4096,
    residual_sac_timesteps=6280,
)

#: Every target, for the summary of those a run leaves out (a section or a size not run).
TARGETS = (
    "single env >= 0.5x CartPole-v1",
    "native vector env at N = 16384 >= 2M env-steps/s (sustained)",
    "native vs sync at N = 16384 >= 20x",
    "randomized_s2r vs randomized at N = 16384 >= 0.6x",
    "slippery at N = 16384 >= 0.5M env-steps/s",
    "evaluation of 3 controllers x 100 seeds <= 10 s end to end",
    "tuned MPC x 100 randomized_s2r episodes <= 50x the tuned SMC's",
    "residual rollout at 64 envs >= 20x DummyVecEnv",
    "residual PPO end to end >= 3x today's path",
)


def header() -> None:
    """The machine and the versions that ran."""
    print("# MecanumTrack benchmarks")
    print(f"  machine: {os.cpu_count()} CPUs ({len(os.sched_getaffinity(0))} usable), {host_cpu()}")
    versions = f"Python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}"
    print(
        f"  {versions}, gymnasium {gymnasium.__version__}, SB3 {sb3.__version__}, torch {torch.__version__}"
    )
    threads = f"numba threads {numba.config.NUMBA_NUM_THREADS}, layer {numba.config.THREADING_LAYER}"
    blas = os.environ.get("OPENBLAS_CORETYPE", "(unset)")
    print(f"  {threads}; OPENBLAS_CORETYPE={blas} (the kernel uses no BLAS)")
    print(f"  load average at start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)


#: Each section: what it runs with the settings of the run.
SECTIONS: dict[str, Callable[[Report, Settings], None]] = {
    "single": lambda r, s: env_throughput.single_env_vs_cartpole(r, s.repeats, s.seconds),
    "vector": lambda r, s: env_throughput.vector_env(r, s.native_sizes, s.sync_sizes, s.repeats, s.seconds),
    "effects": lambda r, s: env_throughput.effects_vs_rigid(r, 16384, s.repeats, s.seconds),
    "traction": lambda r, s: traction.traction(r, 16384, s.repeats, s.seconds),
    "numba": lambda r, s: env_throughput.without_jit(r, s.repeats, s.seconds),
    "startup": lambda r, s: startup.startup(r, s.process_repeats, s.compile_repeats),
    "memory": lambda r, s: memory.memory(r, s.memory_sizes),
    "evaluation": lambda r, s: evaluation_speed.evaluation(
        r, num_seeds=100, repeats=s.eval_repeats, fresh_repeats=s.eval_fresh_repeats
    ),
    "comparators": lambda r, s: comparator_speed.comparator_speed(r, s.comparator_repeats),
    "sb3": lambda r, s: sb3_throughput.sb3_throughput(
        r, n_steps=s.ppo_n_steps, rollouts=s.ppo_rollouts, rounds=s.ppo_rounds
    ),
    "controllers": lambda r, s: controller_calls.controller_calls(r, s.repeats, s.seconds),
    "residual": lambda r, s: residual_throughput.residual_rollout(r, s.residual_envs, s.repeats, s.seconds),
    "residual_training": lambda r, s: residual_throughput.residual_ppo_and_sac(
        r,
        num_envs=s.residual_envs,
        ppo_timesteps=s.residual_ppo_timesteps,
        sac_timesteps=s.residual_sac_timesteps,
        quick=s is QUICK,
    ),
}
#: The title of each section.
TITLES = {
    "single": "Single env (gym.make), fixed action, reset on done",
    "vector": "Vector envs, pre-drawn random actions",
    "effects": "Real-robot effects (randomized_s2r) against the rigid plant (randomized)",
    "traction": "Slip model: its midpoint steps against their count, slippery against paper",
    "numba": "Numba's part: the same loops without the JIT",
    "startup": "Start-up",
    "memory": "Memory (peak RSS, one process per N)",
    "evaluation": "Batched evaluation",
    "comparators": "The comparators' cost: tuned MPC and ADRC against the tuned SMC on randomized_s2r",
    "sb3": "SB3 PPO throughput (torch threads = 1)",
    "controllers": "Scripted controllers: one predict call",
    "residual": "Residual rollouts: random residuals on NNASMC",
    "residual_training": "Residual PPO and SAC end to end (mecanum-train's train(), torch threads = 1)",
}


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``mecanum-benchmarks``."""
    parser = argparse.ArgumentParser(
        prog="mecanum-benchmarks",
        description=summary(__doc__),
    )
    parser.add_argument("--quick", action="store_true", help="fewer sizes and repetitions")
    parser.add_argument(
        "--only", nargs="+", choices=list(SECTIONS), default=list(SECTIONS), help="sections to run"
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    """Run the sections of the command line and print their figures and targets."""
    args = build_parser().parse_args(argv)
    settings = QUICK if args.quick else FULL
    header()
    report = Report(machine=host_cpu())
    for name in args.only:
        with report.section(TITLES[name]):
            SECTIONS[name](report, settings)
    measured = {target for target, _, _ in report.checks}
    report.summary([target for target in TARGETS if target not in measured])
    print(f"\n  load average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
