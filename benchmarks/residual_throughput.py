"""Residual RL over the native vector env against SB3's ``DummyVecEnv`` of ``ResidualWrapper`` envs.

Two measurements, both with the env and the residual composition of a shipped config
(``train/configs/residual_ppo.yaml``: NNASMC as the base controller, its action observed, 15 s
episodes of the ``randomized`` scenario):

- rollout throughput: the training envs as ``mecanum-train`` builds them
  (``agents.make_training_envs``, monitor included) stepped with pre-drawn uniform random
  residuals, the two paths alternating repetition by repetition, with the bare native adapter
  (zero-residual composition left out) as the peer;
- training end to end: ``train.train.train`` run on a shipped config with ``vec_env: native`` and
  ``vec_env: dummy`` (and the config exactly as shipped), with the time split into collecting
  rollouts, the algorithm's updates, the periodic evaluations (which run inside the rollouts,
  from a callback, and are counted apart) and the rest (set-up, saving), each run after an
  untimed warm-up, so that the process's one-time costs fall on none of them.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import fields
from pathlib import Path
from typing import Any

import torch
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

import train.train as training
from agents.algorithms import algorithm_class
from agents.native_vec_env import make_native_vec_env
from agents.policy import make_training_envs
from benchmarks.env_throughput import ActionLoop
from benchmarks.timing import ROOT, Report, Sample, interleaved
from train.train import EvaluationConfig, TrainConfig, load_config

CONFIGS = ROOT / "train" / "configs"


def residual_rollout(report: Report, num_envs: int, repeats: int, seconds: float) -> None:
    """Env-steps per second of both training paths and of the bare native adapter."""
    config = load_config(CONFIGS / "residual_ppo.yaml")
    makers = {
        "ResidualVecEnv (native, as mecanum-train builds it)": lambda: make_training_envs(
            config.env, config.residual, num_envs, seed=0
        ),
        "DummyVecEnv of Monitor(ResidualWrapper(env))": lambda: make_training_envs(
            config.env, config.residual, num_envs, seed=0, native=False
        ),
        "peer: NativeVecEnv alone (no base controller)": lambda: make_native_vec_env(
            num_envs, seed=0, physical_info=False, **config.env
        ),
    }
    loops = []
    for make in makers.values():
        venv = make()
        venv.reset()
        loops.append(ActionLoop(venv, seconds))
    samples = interleaved([loop.rate for loop in loops], repeats)
    for loop in loops:
        loop.env.close()
    for label, sample in zip(makers, samples, strict=True):
        report.line(f"{label}, {num_envs} envs", sample.format(" env-steps/s"))
    native, dummy, bare = samples
    ratios = Sample(tuple(a / b for a, b in zip(native.values, dummy.values, strict=True)))
    report.line("ratio ResidualVecEnv / DummyVecEnv (per rep pair)", ratios.format("x", prefixes=False))
    report.line("ResidualVecEnv / bare native adapter", f"{native.median / bare.median:.2f}x (medians)")
    report.check(
        f"residual rollout at {num_envs} envs >= 20x DummyVecEnv",
        f"{ratios.median:.1f}x",
        ratios.median >= 20,
    )


PHASES = ("rollouts", "updates", "evaluations")


@contextmanager
def phase_clock(algorithm: str) -> Iterator[tuple[dict[str, float], dict[str, float]]]:
    """Wall and CPU seconds spent in the algorithm's ``collect_rollouts`` and ``train`` and in the
    evaluations (one dict of :data:`PHASES` each).

    Evaluations called from within a rollout (the periodic ones, from a callback) are taken out
    of its time. The methods are wrapped on the algorithm's class for the duration.
    """
    cls = algorithm_class(algorithm)
    assert issubclass(cls, (OnPolicyAlgorithm, OffPolicyAlgorithm))  # SAC, TD3 and PPO
    wall = dict.fromkeys(PHASES, 0.0)
    cpu = dict.fromkeys(PHASES, 0.0)
    originals = {name: cls.__dict__.get(name) for name in ("collect_rollouts", "train")}
    collect, update, evaluate = cls.collect_rollouts, cls.train, training.evaluate_model

    def timed(phase: str, function: Any, *args: Any, **kwargs: Any) -> Any:
        start, start_cpu = time.perf_counter(), time.process_time()
        before, before_cpu = wall["evaluations"], cpu["evaluations"]
        try:
            return function(*args, **kwargs)
        finally:
            wall[phase] += time.perf_counter() - start
            cpu[phase] += time.process_time() - start_cpu
            if phase != "evaluations":  # the evaluations run inside, from a callback
                wall[phase] -= wall["evaluations"] - before
                cpu[phase] -= cpu["evaluations"] - before_cpu

    def timed_collect(self: Any, *args: Any, **kwargs: Any) -> Any:
        return timed("rollouts", collect, self, *args, **kwargs)

    def timed_update(self: Any, *args: Any, **kwargs: Any) -> Any:
        return timed("updates", update, self, *args, **kwargs)

    def timed_evaluate(*args: Any, **kwargs: Any) -> Any:
        return timed("evaluations", evaluate, *args, **kwargs)

    cls.collect_rollouts, cls.train = timed_collect, timed_update  # type: ignore[method-assign]
    training.evaluate_model = timed_evaluate
    try:
        yield wall, cpu
    finally:
        training.evaluate_model = evaluate
        for name, original in originals.items():
            if original is None:
                delattr(cls, name)
            else:
                setattr(cls, name, original)


def timed_training(config: TrainConfig) -> tuple[dict[str, float], dict[str, float]]:
    """Train ``config`` into a temporary directory; the wall and the CPU seconds of the process
    (which another job on the machine inflates less), each in ``total``, per phase
    (:data:`PHASES`) and in the rest (``other``: set-up, saving).
    """
    torch.set_num_threads(1)
    with (
        tempfile.TemporaryDirectory() as out,
        phase_clock(config.algorithm) as (wall, cpu),
        contextlib.redirect_stdout(io.StringIO()),  # SB3's training log
    ):
        start, start_cpu = time.perf_counter(), time.process_time()
        training.train(config, Path(out) / "run", progress_bar=False)
        wall["total"], cpu["total"] = time.perf_counter() - start, time.process_time() - start_cpu
    for seconds in (wall, cpu):
        seconds["other"] = seconds["total"] - sum(seconds[phase] for phase in PHASES)
    return wall, cpu


def with_changes(config: TrainConfig, **changes: Any) -> TrainConfig:
    """A copy of ``config`` with some fields (or hyperparameters, given as ``hyperparameters``) changed."""
    values = {f.name: getattr(config, f.name) for f in fields(config)}
    hyperparameters = {**config.hyperparameters, **changes.pop("hyperparameters", {})}
    return TrainConfig(**{**values, **changes, "hyperparameters": hyperparameters})


#: Hyperparameters of the untimed warm-up runs: one short rollout (PPO), updates from the first
#: step (SAC, TD3).
_WARM_UP = {"ppo": {"n_steps": 64}, "sac": {"learning_starts": 0}, "td3": {"learning_starts": 0}}


def warm_up(config: TrainConfig) -> None:
    """Train ``config`` for a few steps, untimed, with one short evaluation episode.

    The process's one-time costs (imports, among them torch's compiler stack that the first
    optimizer loads; numba's cache; first calls) then fall on none of the timed runs, which share
    the process; otherwise the first run pays them.
    """
    evaluation = EvaluationConfig(
        every=config.evaluation.every, episodes=1, seed=config.evaluation.seed,
        env={**config.evaluation_env, "duration": 0.2},
    )  # fmt: skip
    hyperparameters = _WARM_UP[config.algorithm]
    timed_training(
        with_changes(
            config, timesteps=64 * config.n_envs, evaluation=evaluation, hyperparameters=hyperparameters
        )
    )


def residual_training(
    report: Report,
    name: str,
    runs: dict[str, dict[str, Any]],
    ratios: list[tuple[str, str]],
    target: tuple[str, float] | None = None,
) -> None:
    """Train ``train/configs/<name>.yaml`` once per entry of ``runs`` (label: config changes).

    Every run is warmed up first (:func:`warm_up`). Prints each run's env-steps per second and
    where its time went, then the speed-up of each pair ``(a, b)`` of ``ratios`` and its bound
    (Amdahl's): the speed-up if ``a`` spent no time outside the algorithm's updates, which cost
    the same per sample on either path. ``target = (text, x)`` checks the first pair against ``x``.
    """
    config = load_config(CONFIGS / f"{name}.yaml")
    plans = {label: with_changes(config, **changes) for label, changes in runs.items()}
    for run in plans.values():
        warm_up(run)
    rates, cpu_rates, updates, cpu_updates = {}, {}, {}, {}
    for label, run in plans.items():
        wall, cpu = timed_training(run)
        rates[label], cpu_rates[label] = run.timesteps / wall["total"], run.timesteps / cpu["total"]
        updates[label], cpu_updates[label] = wall["updates"] / run.timesteps, cpu["updates"] / run.timesteps
        report.line(
            f"{name}: {label}", f"{rates[label]:.0f} env-steps/s ({cpu_rates[label]:.0f} per CPU second)"
        )
        for kind, seconds in (("", wall), ("CPU ", cpu)):
            parts = ", ".join(f"{phase} {seconds[phase]:.1f} s" for phase in (*PHASES, "other"))
            report.line("", f"{run.timesteps} steps in {seconds['total']:.1f} {kind}s: {parts}")
    for a, b in ratios:
        report.line(
            f"{name}: ratio {a} / {b}",
            f"{rates[a] / rates[b]:.2f}x (per CPU second: {cpu_rates[a] / cpu_rates[b]:.2f}x)",
        )
        report.line(
            "",
            f"bound if {a} did nothing but its updates: {1 / updates[a] / rates[b]:.2f}x "
            f"(per CPU second: {1 / cpu_updates[a] / cpu_rates[b]:.2f}x)",
        )
    if target is not None:
        a, b = ratios[0]
        ratio = rates[a] / rates[b]
        report.check(target[0], f"{ratio:.2f}x", ratio >= target[1])


def residual_ppo_and_sac(
    report: Report, *, num_envs: int, ppo_timesteps: int, sac_timesteps: int, quick: bool
) -> None:
    """Residual PPO and residual SAC trained end to end on both paths, and each as shipped today.

    PPO keeps its shipped hyperparameters (``quick``: rollouts of 32 steps per env instead of
    1024). SAC at ``num_envs`` envs does ``num_envs`` gradient steps where the shipped single env
    does one, which keeps the shipped one gradient step per two transitions. The runs of a config
    all take the same number of steps, so that they evaluate and checkpoint as often per step:
    the same work.
    """
    native, dummy = f"native, {num_envs} envs", f"DummyVecEnv, {num_envs} envs"
    ppo: dict[str, Any] = {"n_envs": num_envs, "timesteps": ppo_timesteps}
    if quick:
        ppo["hyperparameters"] = {"n_steps": 32}
    sac = {"n_envs": num_envs, "timesteps": sac_timesteps, "hyperparameters": {"gradient_steps": num_envs}}
    # Per config: the changes of both paths, the run as shipped (on DummyVecEnv, as before the
    # native path existed) and the target.
    plans: dict[str, tuple[dict[str, Any], tuple[str, dict[str, Any]], tuple[str, float] | None]] = {
        "residual_ppo": (
            ppo,
            ("today: shipped config (DummyVecEnv, 4 envs)", {"timesteps": ppo_timesteps}),
            ("residual PPO end to end >= 3x today's path", 3.0),
        ),
        "residual_sac": (sac, ("shipped config (DummyVecEnv, 1 env)", {"timesteps": sac_timesteps}), None),
    }
    for name, (changes, (shipped, as_shipped), target) in plans.items():
        runs = {
            native: changes,
            dummy: {**changes, "vec_env": "dummy"},
            shipped: {**as_shipped, "vec_env": "dummy"},
        }
        residual_training(report, name, runs, [(native, shipped), (native, dummy)], target)
