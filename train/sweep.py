r"""``mecanum-sweep``: a grid of training configs x seeds on Ray Tune, scored on held-out seeds.

::

    mecanum-sweep --config train/configs/sweeps/residual_seeds.yaml --out runs/sweeps/residual_seeds
                  [--address ADDR] [--num-cpus N] [--resume | --rescore]

The sweep file (YAML, :class:`SweepConfig`) lists ``mecanum-train`` configs, the training seeds,
overrides applied to every config, the test scenarios and seeds, and a baseline. Every (config,
seed) pair is a Tune trial that runs :func:`train.train.train` in its worker process (no shelling
out) with one CPU by default (``resources``), logs to TensorBoard in its trial directory, and
reports a Tune checkpoint (the latest ``mecanum-train`` checkpoint with its evaluation log and
best model) every ``checkpoint.every`` steps of its config. At its end a trial scores its final
and best models with :func:`mecanum_gym.evaluation.evaluate` on the test seeds.

A trial that fails (an exception, a non-finite loss) is marked with its error and the others go
on. An interrupted sweep (Ctrl-C, a killed process) continues with ``--resume``: finished trials
are kept, unfinished ones restart from their last checkpoint, failed ones are retried from
theirs.

The results (:mod:`train.sweep_results`) go to ``OUT/results.md`` (printed), ``OUT/trials.csv``
and ``OUT/summary.json``; Tune's experiment is ``OUT/tune``. ``--rescore`` scores the models of a
finished sweep again on the sweep file's test seeds, with the code installed now, and writes those
three files anew (:func:`rescore_sweep`).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

from mecanum_gym.evaluation import evaluate
from mecanum_gym.metrics import MAIN_METRICS, METRICS
from mecanum_gym.scenarios import PRESETS
from mecanum_gym.specs import check_fields
from train.cli import EXTRA_MODULES, MissingExtra, fail, require_extra, summary
from train.ray_cluster import check_address, start_ray, trial_error
from train.sweep_results import RunComparison, compare_runs, markdown_comparisons, write_comparisons
from train.train import TrainConfig, train

__all__ = ["MODELS", "SweepConfig", "TestConfig", "load_sweep", "main", "run_sweep"]

#: The models of a run that are scored: the last one and the one the periodic evaluation kept.
MODELS = ("final", "best")

#: The modules of the ``sweep`` extra that ``--rescore`` needs: all but Ray Tune and Optuna.
RESCORE_MODULES = tuple(name for name in EXTRA_MODULES["sweep"] if name not in ("ray.tune", "optuna"))

#: The files of a run that a Tune checkpoint carries (besides the ``mecanum-train`` checkpoint).
_RUN_FILES = ("evaluations.csv", "best_model.zip", "best_model.json", "final_model.zip", "final_model.json")


@dataclass(frozen=True)
class TestConfig:
    """Where a sweep's models are scored.

    :param scenarios: preset names.
    :param seeds: the held-out test seeds (``"10000-10099"`` or a list).
    :param env: env arguments of the evaluation (``control_period``, ``duration``...).
    """

    scenarios: list[str] = field(default_factory=lambda: ["randomized"])
    seeds: Any = "10000-10099"
    env: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        from train.evaluate import parse_seeds

        if isinstance(self.scenarios, str) or not isinstance(self.scenarios, Sequence) or not self.scenarios:
            raise ValueError(f"test.scenarios must be a list of preset names, got {self.scenarios!r}")
        unknown = [name for name in self.scenarios if name not in PRESETS]
        if unknown:
            raise ValueError(f"unknown test scenario(s) {unknown}; known: {sorted(PRESETS)}")
        if isinstance(self.seeds, (list, tuple)):
            seeds = parse_seeds([",".join(str(seed) for seed in self.seeds)])
        else:
            seeds = parse_seeds([str(self.seeds)])
        object.__setattr__(self, "seeds", seeds)
        if not isinstance(self.env, Mapping):
            raise ValueError(f"test.env must be a mapping of env arguments, got {self.env!r}")
        object.__setattr__(self, "scenarios", list(self.scenarios))
        object.__setattr__(self, "env", dict(self.env))


@dataclass(frozen=True)
class SweepConfig:
    """A sweep: every config with every seed.

    :param name: the sweep's name.
    :param configs: ``mecanum-train`` config files, relative to the sweep file's directory.
    :param seeds: the training seeds.
    :param overrides: keys of the training configs replaced in every config (mappings merged).
    :param test: where the models are scored.
    :param baseline: the name of one of ``configs`` or a policy of ``mecanum-eval``
        (``best:randomized``, ``nnasmc``, a model zip); the probability of improvement is over it.
    :param metric: the metric of the comparison (lower is better).
    :param resources: Tune's resources of a trial (``{"cpu": 1}``).
    :param training: the training configs, by name (filled in by :func:`load_sweep`).
    """

    name: str
    configs: list[str]
    seeds: list[int]
    overrides: dict[str, Any] = field(default_factory=dict)
    test: TestConfig = field(default_factory=TestConfig)
    baseline: str = "best:randomized"
    metric: str = "settled_rmse"
    resources: dict[str, float] = field(default_factory=lambda: {"cpu": 1})
    training: dict[str, TrainConfig] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not re.fullmatch(r"[\w.-]+", self.name):
            raise ValueError(f"name must be letters, digits, '_', '-' or '.', got {self.name!r}")
        if isinstance(self.configs, str) or not isinstance(self.configs, Sequence) or not self.configs:
            raise ValueError(f"configs must be a non-empty list of config files, got {self.configs!r}")
        seeds = self.seeds
        if (
            not isinstance(seeds, Sequence)
            or not seeds
            or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds)
            or len(set(seeds)) != len(seeds)
        ):
            raise ValueError(f"seeds must be a non-empty list of distinct whole numbers >= 0, got {seeds!r}")
        if not isinstance(self.overrides, Mapping):
            raise ValueError(f"overrides must be a mapping of training config keys, got {self.overrides!r}")
        if isinstance(self.test, Mapping):
            object.__setattr__(
                self, "test", TestConfig(**check_fields(TestConfig, self.test, "test", noun="key"))
            )
        if self.metric not in METRICS:
            raise ValueError(f"unknown metric {self.metric!r}; known: {sorted(METRICS)}")
        if not isinstance(self.resources, Mapping) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and v >= 0
            for v in self.resources.values()
        ):
            raise ValueError(f"resources must map resource names to numbers >= 0, got {self.resources!r}")


def _merge(base: Mapping[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``changes``, merging the mappings found in both."""
    out = dict(base)
    for key, value in changes.items():
        out[key] = (
            _merge(out[key], value)
            if isinstance(value, Mapping) and isinstance(out.get(key), Mapping)
            else value
        )
    return out


def load_sweep(path: str | Path) -> SweepConfig:
    """Read a sweep file and the training configs it names, applying the overrides.

    :raises FileNotFoundError: no such sweep file or config file.
    :raises ValueError: an unknown key (of the sweep or of a training config), an unknown scenario,
        a bad value, two configs of the same name, or a baseline that is neither a config of the
        sweep nor a policy of ``mecanum-eval``.
    """
    import yaml

    from train.policies import resolve_policy

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such sweep file: {path}")
    try:
        values = check_fields(SweepConfig, yaml.safe_load(path.read_text()), "sweep", noun="key")
        values.pop("training", None)
        missing = {"name", "configs", "seeds"} - set(values)
        if missing:
            raise ValueError(f"sweep is missing {sorted(missing)}")
        sweep = SweepConfig(**values)
        training: dict[str, TrainConfig] = {}
        for name in sweep.configs:
            config_path = path.parent / name
            if not config_path.is_file():
                raise FileNotFoundError(f"{path}: no such config file: {config_path}")
            try:
                config = TrainConfig.from_dict(
                    _merge(yaml.safe_load(config_path.read_text()), sweep.overrides)
                )
            except ValueError as error:
                raise ValueError(f"{config_path} with the sweep's overrides: {error}") from error
            if config.name in training:
                raise ValueError(f"two configs are named {config.name!r}")
            training[config.name] = config
        if sweep.baseline not in training:
            resolve_policy(sweep.baseline)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from error
    object.__setattr__(sweep, "training", training)
    return sweep


def _report(metrics: dict[str, Any], out: Path, checkpoint_files: Any) -> None:
    """``tune.report`` with a checkpoint of the run's files and of ``checkpoint_files``."""
    from ray import tune

    with tempfile.TemporaryDirectory() as directory:
        saved = Path(directory)
        (saved / "checkpoints").mkdir()
        for path in checkpoint_files:
            shutil.copy2(path, saved / "checkpoints" / path.name)
        for name in _RUN_FILES:
            if (out / name).is_file():
                shutil.copy2(out / name, saved / name)
        if "scores" in metrics:
            (saved / "scores.json").write_text(json.dumps(metrics))
        tune.report(metrics, checkpoint=tune.Checkpoint.from_directory(directory))


def score_run(out: Path, test: TestConfig) -> dict[str, float]:
    """The means over the test seeds of :data:`MAIN_METRICS` of the run's final and best models.

    Keyed ``"MODEL/SCENARIO/METRIC"``.
    """
    from agents import load_policy

    scores: dict[str, float] = {}
    for model in MODELS:
        path = out / f"{model}_model.zip"
        for scenario in test.scenarios:
            result = evaluate(partial(load_policy, path), scenario, test.seeds, test.env)
            for metric in MAIN_METRICS:
                scores[f"{model}/{scenario}/{metric}"] = result.summary[metric]["mean"]
    return scores


def _sweep_trial(params: dict[str, Any], *, configs: dict[str, TrainConfig], test: TestConfig) -> None:
    """Tune's trainable: train one (config, seed), reporting checkpoints, then score its models."""
    from ray import tune

    from train.callbacks import TuneCheckpointCallback

    config = configs[params["config"]].with_overrides(seed=params["seed"])
    out = Path(tune.get_context().get_trial_dir()) / "run"
    checkpoint = tune.get_checkpoint()
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    resume = None
    if checkpoint is not None:
        with checkpoint.as_directory() as directory:
            shutil.copytree(directory, out, dirs_exist_ok=True)
        if (out / "scores.json").is_file():  # finished before the interruption
            tune.report(json.loads((out / "scores.json").read_text()))
            return
        resume = next(iter(sorted((out / "checkpoints").glob("rl_model_*_steps.zip"))), None)
    model = train(
        config, out, resume=resume, progress_bar=False, callbacks=[TuneCheckpointCallback(config, out)]
    )
    scores = {"timesteps": model.num_timesteps, "scores": True, **score_run(out, test)}
    _report(scores, out, [])


def _trial_dirname(trial: Any) -> str:
    return f"{trial.config['config']}_s{trial.config['seed']}_{trial.trial_id}"


def run_sweep(
    sweep: SweepConfig, out: str | Path, *, resume: bool = False, verbose: int = 1
) -> list[RunComparison]:
    """Run (or resume) ``sweep`` into ``out`` and write its results there.

    Ray must be running (:func:`train.ray_cluster.start_ray`).

    :raises ValueError: ``resume`` without a sweep in ``out``, or a fresh sweep into an ``out``
        that already holds one.
    :raises KeyboardInterrupt: the sweep was interrupted (the results so far are written).
    """
    from ray import tune

    out = Path(out).resolve()
    experiment = out / "tune"
    check_output(out, resume)
    trainable = tune.with_resources(
        tune.with_parameters(_sweep_trial, configs=sweep.training, test=sweep.test), dict(sweep.resources)
    )
    if resume:
        tuner = tune.Tuner.restore(str(experiment), trainable, resume_errored=True)
    else:
        tuner = tune.Tuner(
            trainable,
            param_space={
                "config": tune.grid_search(list(sweep.training)),
                "seed": tune.grid_search(list(sweep.seeds)),
            },
            tune_config=tune.TuneConfig(trial_dirname_creator=_trial_dirname),
            run_config=tune.RunConfig(
                name=experiment.name,
                storage_path=str(out),
                verbose=verbose,
                failure_config=tune.FailureConfig(max_failures=0, fail_fast=False),
                checkpoint_config=tune.CheckpointConfig(num_to_keep=2),
            ),
        )
    grid = tuner.fit()
    reported = {}
    for i in range(len(grid)):  # ResultGrid is a sequence by __getitem__, without __iter__
        result = grid[i]
        if result.config is None:  # a trial that had not started
            continue
        metrics = {k: v for k, v in (result.metrics or {}).items() if k.split("/")[0] in MODELS}
        error = "" if result.error is None else trial_error(result.error)
        status = "error" if error else ("done" if metrics else "unfinished")
        reported[result.config["config"], result.config["seed"]] = {
            "status": status,
            "error": error,
            **metrics,
        }
    trials = [
        {"config": name, "seed": seed, **reported.get((name, seed), {"status": "unfinished", "error": ""})}
        for name in sweep.training
        for seed in sweep.seeds
    ]
    comparisons = _write_results(sweep, out, trials)
    if any(trial["status"] == "unfinished" for trial in trials):
        raise KeyboardInterrupt(
            f"the sweep stopped before its end (partial results in {out}); continue with --resume"
        )
    return comparisons


def rescore_sweep(sweep: SweepConfig, out: str | Path) -> list[RunComparison]:
    """Score the models of the finished trials of the sweep in ``out`` again, and write its results anew.

    Each trial that ``OUT/summary.json`` lists as done has its final and best models scored on
    ``sweep``'s test scenarios and seeds with the code installed now (:func:`score_run`); failed and
    unfinished trials stay as they were. Nothing is trained and Ray is not needed: this is how a
    finished sweep is scored after a change of the env or on other test seeds. The scores the
    trials reported to Tune stay in ``OUT/tune``.

    :raises ValueError: no finished sweep in ``out``, one of other configs or seeds, or a finished
        trial whose directory is gone.
    """
    out = Path(out).resolve()
    if not (out / "summary.json").is_file():
        raise ValueError(f"no finished sweep to score again in {out} (no summary.json)")
    written = json.loads((out / "summary.json").read_text())["trials"]
    listed = {(trial["config"], trial["seed"]) for trial in written}
    expected = {(name, seed) for name in sweep.training for seed in sweep.seeds}
    if listed != expected:
        raise ValueError(f"the sweep in {out} has other configs or seeds than this sweep file")
    runs = {}
    for params in (out / "tune").glob("*/params.json"):  # Tune's record of each trial's parameters
        values = json.loads(params.read_text())
        runs[values["config"], values["seed"]] = params.parent / "run"
    trials = []
    for trial in written:
        kept = {key: trial[key] for key in ("config", "seed", "status", "error")}
        if trial["status"] == "done":
            run = runs.get((trial["config"], trial["seed"]))
            if run is None:
                raise ValueError(f"no trial of {trial['config']} seed {trial['seed']} in {out / 'tune'}")
            kept.update(score_run(run, sweep.test))
        trials.append(kept)
    return _write_results(sweep, out, trials)


def _write_results(sweep: SweepConfig, out: Path, trials: list[dict[str, Any]]) -> list[RunComparison]:
    """The comparisons of ``trials``, written with the sweep's settings into ``out``."""
    comparisons = _comparisons(sweep, trials)
    settings = {
        "sweep": sweep.name,
        "configs": sweep.configs,
        "seeds": sweep.seeds,
        "overrides": sweep.overrides,
        "test": {"scenarios": sweep.test.scenarios, "seeds": sweep.test.seeds, "env": sweep.test.env},
        "baseline": sweep.baseline,
        "metric": sweep.metric,
    }
    write_comparisons(out, comparisons, trials, settings)
    return comparisons


def _comparisons(sweep: SweepConfig, trials: list[dict[str, Any]]) -> list[RunComparison]:
    """One comparison per config, model and test scenario."""
    from train.policies import resolve_policy

    scripted: dict[str, list[float]] = {}
    if sweep.baseline not in sweep.training:
        policy = resolve_policy(sweep.baseline)
        for scenario in sweep.test.scenarios:
            result = evaluate(policy.factory, scenario, sweep.test.seeds, sweep.test.env)
            scripted[scenario] = [result.summary[sweep.metric]["mean"]]
    comparisons = []
    for name in sweep.training:
        runs = [trial for trial in trials if trial["config"] == name]
        for model in MODELS:
            for scenario in sweep.test.scenarios:
                key = f"{model}/{scenario}/{sweep.metric}"

                def scores_of(group: list[dict[str, Any]], key: str = key) -> dict[int, float]:
                    return {t["seed"]: t[key] for t in group if t["status"] == "done"}

                scores = scores_of(runs)
                baseline = scripted.get(scenario)
                if baseline is None:
                    baseline = list(scores_of([t for t in trials if t["config"] == sweep.baseline]).values())
                failed = sum(trial["status"] == "error" for trial in runs)
                comparisons.append(
                    compare_runs(
                        name, model, scenario, sweep.metric, scores, failed, sweep.baseline, baseline
                    )
                )
    return comparisons


def check_output(out: str | Path, resume: bool) -> None:
    """Check that a fresh sweep does not mix with an earlier one in ``out``, or that one is there to resume.

    :raises ValueError: naming the problem.
    """
    from ray import tune

    experiment = Path(out).resolve() / "tune"
    if resume and not tune.Tuner.can_restore(str(experiment)):
        raise ValueError(f"no sweep to resume in {out}")
    if not resume and experiment.exists():
        raise ValueError(f"{out} already holds a sweep; pass --resume or another --out")


def main(argv: list[str] | None = None) -> int:
    """Run ``mecanum-sweep``; 0 on success, 2 on bad input (the message on stderr)."""
    parser = argparse.ArgumentParser(prog="mecanum-sweep", description=summary(__doc__))
    parser.add_argument(
        "--config", required=True, help="sweep file, e.g. train/configs/sweeps/residual_seeds.yaml"
    )
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--address", help="an existing Ray cluster (default: a local Ray in this process)")
    parser.add_argument("--num-cpus", type=int, help="CPUs of the local Ray (default all)")
    parser.add_argument("--resume", action="store_true", help="continue the interrupted sweep in --out")
    parser.add_argument(
        "--rescore",
        action="store_true",
        help="score the models of the finished sweep in --out again on the test seeds (no training)",
    )
    args = parser.parse_args(argv)
    try:
        require_extra("sweep", parser.prog, RESCORE_MODULES if args.rescore else None)
        sweep = load_sweep(args.config)
        if args.rescore:
            print(markdown_comparisons(rescore_sweep(sweep, args.out)))
            return 0
        check_output(args.out, args.resume)
        check_address(args.address)
    except (FileNotFoundError, MissingExtra, ValueError) as error:
        return fail(parser.prog, error)
    start_ray(args.address, args.num_cpus)
    try:
        comparisons = run_sweep(sweep, args.out, resume=args.resume)
    except KeyboardInterrupt as interruption:
        print(f"mecanum-sweep: interrupted: {interruption or 'continue with --resume'}", file=sys.stderr)
        return 130
    print(markdown_comparisons(comparisons))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
