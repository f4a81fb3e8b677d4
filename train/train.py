"""``mecanum-train``: train an SB3 agent (residual on a scripted controller, or pure RL).

::

    mecanum-train --config train/configs/residual_sac.yaml [--timesteps N] [--seed S]
                  [--out DIR] [--resume CHECKPOINT]

The YAML config (read with ``yaml.safe_load``, see :class:`TrainConfig`) names the algorithm and
its hyperparameters, the env (its scenario may be a YAML scenario file), the residual composition
and the evaluation schedule. Everything is checked before ``DIR`` is created (see
:func:`prepare_run`); bad input ends with one ``mecanum-train: error:`` line and exit status 2.
A run writes into ``DIR`` (default ``runs/<name>_s<seed>``):

- ``tb/``: TensorBoard logs (SB3's and ``eval/*``),
- ``checkpoints/``: periodic checkpoints (with the replay buffer and VecNormalize if asked),
- ``evaluations.csv``: the periodic evaluation on held-out seeds,
- ``best_model.{zip,json}`` and ``final_model.{zip,json}``, loadable by :func:`agents.load_policy`.

Seeds: the training envs are seeded ``seed, seed + 1, ...`` at their first reset and then run on
without reseeding; the periodic evaluation runs on the seeds ``evaluation.seed`` (default
20_000) and up, which are used for model selection only. Final test sets should use other seeds
again (the project reports on 10_000-10_099), so that neither training nor model selection has
seen them.
"""

from __future__ import annotations

import argparse
import csv
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import torch
import yaml
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback
from stable_baselines3.common.vec_env import VecNormalize

from agents.algorithms import algorithm_class, check_algorithm, check_hyperparameters, make_model
from agents.policy import (
    LearnedPolicy,
    PolicySpec,
    action_shape,
    make_env,
    make_training_envs,
    observation_shape,
    save_policy,
)
from agents.residual import ResidualSpec
from agents.training_reward import TrackingReward
from mecanum_gym.envs.arguments import check_env_kwargs
from mecanum_gym.evaluation.episodes import evaluate
from mecanum_gym.specs import Checked, check_fields, checked, flag, mapping, nested, one_of, optional, whole
from train.cli import check_run_name, fail, prepare_output, scenario_spec

__all__ = [
    "CheckpointConfig",
    "EvaluationConfig",
    "TrainConfig",
    "evaluate_model",
    "load_config",
    "main",
    "prepare_run",
    "train",
]


#: The checks of the configs' counts and seeds.
_COUNT = whole(at_least=1)
_SEED = whole(at_least=0)


@dataclass(frozen=True)
class EvaluationConfig(Checked):
    """The periodic evaluation on held-out seeds, which keeps the best model.

    :param every: env steps between two evaluations.
    :param episodes: episodes per evaluation (one vector env of that many robots).
    :param seed: the first seed; episode ``i`` runs on ``seed + i``.
    :param env: the env evaluated on; None: the training env without its ``duration`` override
        (whole episodes of the scenario).
    """

    prefix = "evaluation"

    every: int = checked(10_000, _COUNT)
    episodes: int = checked(8, _COUNT)
    seed: int = checked(20_000, _SEED)
    env: dict[str, Any] | None = checked(None, optional(check_env_kwargs))


@dataclass(frozen=True)
class CheckpointConfig(Checked):
    """Periodic checkpoints.

    :param every: env steps between two checkpoints.
    :param save_replay_buffer: save the replay buffer too (off-policy algorithms; large).
    """

    prefix = "checkpoint"

    every: int = checked(50_000, _COUNT)
    save_replay_buffer: bool = checked(False, flag())


#: The values of ``TrainConfig.vec_env``.
VEC_ENVS = ("native", "dummy")


@dataclass(frozen=True)
class TrainConfig(Checked):
    """A training run.

    :param name: label of the run (default output directory ``runs/<name>_s<seed>``).
    :param algorithm: ``"sac"``, ``"td3"`` or ``"ppo"``.
    :param timesteps: total env steps.
    :param seed: seed of the model and of the training envs.
    :param n_envs: number of training envs.
    :param vec_env: how the training envs are stepped: ``"native"`` (default), all in one batch of
        the native vector env with the residual composition batched
        (:func:`agents.residual_vec_env`); ``"dummy"``, SB3's ``DummyVecEnv`` of single envs
        (each with its own ``ResidualWrapper``), the same transitions one env after the other.
    :param env: keyword arguments of ``gym.make("MecanumTrack-v0", ...)``: ``scenario`` and any
        override (``duration``, ``control_period``...).
    :param residual: the composition with a base controller; None trains a pure-RL agent.
    :param training_reward: a reward that replaces the env's for training, computed agent-side
        (:class:`agents.training_reward.TrackingReward`; residual agents only); None: the env's.
    :param zero_init: zero the actor's output layer, so that a residual agent starts from its
        base controller.
    :param normalize: normalise observations with ``VecNormalize`` (rewards are left alone).
    :param hyperparameters: constructor arguments of the SB3 algorithm.
    :param evaluation: the periodic evaluation.
    :param checkpoint: the periodic checkpoints.
    """

    name: str = checked(check=check_run_name)
    algorithm: str = checked(check=check_algorithm)
    timesteps: int = checked(check=_COUNT)
    seed: int = checked(0, _SEED)
    n_envs: int = checked(1, _COUNT)
    vec_env: str = checked("native", one_of(*VEC_ENVS))
    env: dict[str, Any] = checked(check=check_env_kwargs, factory=lambda: {"scenario": "randomized"})
    residual: ResidualSpec | None = checked(None, nested(ResidualSpec, optional=True))
    training_reward: TrackingReward | None = checked(None, nested(TrackingReward, optional=True))
    zero_init: bool = checked(False, flag())
    normalize: bool = checked(False, flag())
    hyperparameters: dict[str, Any] = checked(check=mapping(), factory=dict)
    evaluation: EvaluationConfig = checked(check=nested(EvaluationConfig), factory=EvaluationConfig)
    checkpoint: CheckpointConfig = checked(check=nested(CheckpointConfig), factory=CheckpointConfig)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.training_reward is not None and self.residual is None:
            raise ValueError("training_reward needs a residual composition (residual: ...)")
        check_hyperparameters(self.algorithm, self.hyperparameters)

    @classmethod
    def from_dict(cls, values: Any) -> TrainConfig:
        """From plain data (a parsed YAML file).

        :raises ValueError: an unknown key, algorithm, hyperparameter or scenario, or a bad value.
        """
        values = check_fields(cls, values, "config", noun="key")
        missing = {"name", "algorithm", "timesteps"} - set(values)
        if missing:
            raise ValueError(f"config is missing {sorted(missing)}")
        return cls(**values)

    def with_overrides(self, *, timesteps: int | None = None, seed: int | None = None) -> TrainConfig:
        """A copy with the command line's ``--timesteps`` and ``--seed``."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        if timesteps is not None:
            values["timesteps"] = timesteps
        if seed is not None:
            values["seed"] = seed
        return TrainConfig(**values)

    @property
    def evaluation_env(self) -> dict[str, Any]:
        """The env of the periodic evaluation."""
        if self.evaluation.env is not None:
            return dict(self.evaluation.env)
        return {k: v for k, v in self.env.items() if k != "duration"}

    def policy_spec(self) -> PolicySpec:
        """The description saved beside the models of this run."""
        return PolicySpec(
            algorithm=self.algorithm,
            env=dict(self.env),
            residual=self.residual,
            observation_shape=observation_shape(self.residual),
            action_shape=action_shape(self.residual),
        )


def load_config(path: str | Path) -> TrainConfig:
    """Read a YAML config.

    ``env.scenario`` and ``evaluation.env.scenario`` may name a YAML scenario file (a relative path
    starts from the config's folder, see :func:`train.cli.load_scenario_file`); its mapping takes
    the name's place in the config.

    :raises FileNotFoundError: no such file.
    :raises ValueError: not a valid config (see :meth:`TrainConfig.from_dict`).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such config file: {path}")
    try:
        values = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ValueError(f"{path} is not valid YAML: {error}") from error
    try:
        if isinstance(values, Mapping):
            values = dict(values)
            if "env" in values:
                values["env"] = _with_scenario_file(values["env"], path.parent)
            evaluation = values.get("evaluation")
            if isinstance(evaluation, Mapping) and "env" in evaluation:
                values["evaluation"] = {
                    **evaluation,
                    "env": _with_scenario_file(evaluation["env"], path.parent),
                }
        return TrainConfig.from_dict(values)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from error


def _with_scenario_file(env: Any, folder: Path) -> Any:
    """``env`` with a ``scenario`` that names a YAML file replaced by the file's mapping.

    The saved run then does not depend on the file. A relative path starts from ``folder``.
    """
    if isinstance(env, Mapping) and isinstance(env.get("scenario"), str):
        return {**env, "scenario": scenario_spec(env["scenario"], relative_to=folder)}
    return env


#: The metrics of :mod:`mecanum_gym.evaluation.metrics` the periodic evaluation logs (means over episodes).
LOGGED_METRICS = (
    "position_rmse",
    "settled_rmse",
    "disturbance_rmse",
    "control_energy",
    "chattering",
    "terminated",
)


def evaluate_model(
    model: BaseAlgorithm, spec: PolicySpec, env_kwargs: Mapping[str, Any], seeds: Sequence[int]
) -> dict[str, float]:
    """Score ``model`` deterministically, one episode a seed.

    The episodes are :func:`mecanum_gym.evaluation.episodes.evaluate`'s.

    :returns: the mean over the episodes of each of :data:`LOGGED_METRICS`.
    """
    kwargs = dict(env_kwargs)
    scenario = kwargs.pop("scenario", "paper")
    result = evaluate(
        lambda env: LearnedPolicy(model, spec, env, model.get_vec_normalize_env()), scenario, seeds, kwargs
    )
    return {name: result.summary[name]["mean"] for name in LOGGED_METRICS}


class TrackingEvalCallback(BaseCallback):
    """Evaluate on held-out seeds at the start, every ``config.evaluation.every`` steps and at the end.

    Keeps the best model.

    The best model is the one with the lowest mean ``position_rmse`` (the project's main tracking
    metric); each evaluation is logged to TensorBoard (``eval/*``) and appended to
    ``evaluations.csv``.
    """

    def __init__(self, config: TrainConfig, out: Path) -> None:
        super().__init__()
        self.config = config
        self.out = out
        self.spec = config.policy_spec()
        self.seeds = [config.evaluation.seed + i for i in range(config.evaluation.episodes)]
        self.best = math.inf
        self.csv_path = out / "evaluations.csv"
        self.next_evaluation = 0
        self.evaluated_at = -1

    def _on_training_start(self) -> None:
        every = self.config.evaluation.every
        self.next_evaluation = (self.num_timesteps // every + 1) * every
        if self.num_timesteps == 0:
            self.evaluate()  # the untrained agent: for a zero-initialised residual, its base controller
        elif self.csv_path.is_file():
            with self.csv_path.open() as file:
                errors = [float(row["position_rmse"]) for row in csv.DictReader(file)]
            self.best = min(errors, default=math.inf)

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next_evaluation:
            self.evaluate()
        return True

    def _on_training_end(self) -> None:
        if self.evaluated_at != self.num_timesteps:
            self.evaluate()

    def evaluate(self) -> dict[str, float]:
        """Evaluate now, log, and save the model if it is the best so far."""
        every = self.config.evaluation.every
        self.evaluated_at = self.num_timesteps
        self.next_evaluation = (self.num_timesteps // every + 1) * every
        result = evaluate_model(self.model, self.spec, self.config.evaluation_env, self.seeds)
        for key, value in result.items():
            self.logger.record(f"eval/{key}", value)
        new_file = not self.csv_path.is_file()
        with self.csv_path.open("a", newline="") as file:
            writer = csv.DictWriter(file, fieldnames=["timesteps", *result])
            if new_file:
                writer.writeheader()
            writer.writerow({"timesteps": self.num_timesteps, **result})
        if result["position_rmse"] < self.best:
            self.best = result["position_rmse"]
            save_policy(self.model, self.out / "best_model", self.spec, self.model.get_vec_normalize_env())
        return result


def _companion(checkpoint: Path, kind: str) -> Path | None:
    """The replay buffer or VecNormalize file that CheckpointCallback saved with ``checkpoint``."""
    match = re.fullmatch(r"(.*)_(\d+)_steps", checkpoint.stem)
    if match is None:
        return None
    path = checkpoint.with_name(f"{match.group(1)}_{kind}_{match.group(2)}_steps.pkl")
    return path if path.is_file() else None


def check_output(out: str | Path, resume: str | Path | None) -> None:
    """Check that a fresh run does not mix with an earlier one in ``out``, and that ``resume`` exists.

    :raises ValueError: ``out`` already holds an evaluation log and no checkpoint is resumed.
    :raises FileNotFoundError: the checkpoint does not exist.
    """
    if resume is None and (Path(out) / "evaluations.csv").exists():
        raise ValueError(f"{out} already holds a run; pass --resume CHECKPOINT or another --out")
    if resume is not None and not Path(resume).is_file():
        raise FileNotFoundError(f"no such checkpoint: {resume}")


def prepare_run(
    config: TrainConfig, out: str | Path, resume: str | Path | None = None
) -> BaseAlgorithm | None:
    """Check everything a run needs, then create ``out``; the checkpoint's model when resuming.

    Nothing is created when a check fails: the base controller is built on the training env, the
    checkpoint is loaded, and ``out`` is checked to be a writable directory.

    :raises FileNotFoundError: the checkpoint does not exist.
    :raises ValueError: see :func:`check_output`, a training env that cannot be built, a checkpoint
        that cannot be loaded, of another algorithm or already at ``config.timesteps`` or beyond,
        or an ``out`` that cannot be created or written.
    """
    check_output(out, resume)
    make_env(config.env, config.residual, config.training_reward).close()
    model: BaseAlgorithm | None = None
    if resume is not None:
        cls = algorithm_class(config.algorithm)
        try:
            model = cls.load(resume, device="cpu", tensorboard_log=str(Path(out) / "tb"))
        except Exception as error:  # SB3 and torch raise many kinds on a damaged file
            raise ValueError(
                f"cannot load checkpoint {resume} as a {config.algorithm} model: {error}"
            ) from error
        if model.num_timesteps >= config.timesteps:
            raise ValueError(
                f"checkpoint {resume} is at {model.num_timesteps} steps, "
                f"not below timesteps={config.timesteps}"
            )
    prepare_output(out)
    return model


def train(
    config: TrainConfig,
    out: str | Path,
    *,
    resume: str | Path | None = None,
    progress_bar: bool = True,
    callbacks: Sequence[BaseCallback] = (),
) -> BaseAlgorithm:
    """Train (or resume) the run of ``config`` into ``out``; returns the final model.

    :param resume: a checkpoint zip; training continues its step count up to ``config.timesteps``.
    :param callbacks: more SB3 callbacks, called after the checkpoint and the evaluation of a step.
    :raises FileNotFoundError: the checkpoint does not exist.
    :raises ValueError: see :func:`prepare_run`.
    """
    return _learn(config, Path(out), prepare_run(config, out, resume), resume, progress_bar, callbacks)


def _learn(
    config: TrainConfig,
    out: Path,
    model: BaseAlgorithm | None,
    resume: str | Path | None,
    progress_bar: bool,
    callbacks: Sequence[BaseCallback],
) -> BaseAlgorithm:
    """Train the run prepared by :func:`prepare_run` (``model``: the loaded checkpoint, or None)."""
    torch.set_num_threads(1)
    # On resume the training envs get fresh seeds, so that they do not replay the first episodes.
    env_seed = config.seed + (0 if model is None else model.num_timesteps)
    venv = make_training_envs(
        config.env, config.residual, config.n_envs, seed=env_seed, native=config.vec_env == "native",
        reward=config.training_reward,
    )  # fmt: skip
    if config.normalize:
        stats = None if resume is None else _companion(Path(resume), "vecnormalize")
        venv = (
            VecNormalize.load(str(stats), venv)
            if stats is not None
            else VecNormalize(venv, norm_obs=True, norm_reward=False)
        )
    if model is None:
        model = make_model(
            config.algorithm, venv, config.hyperparameters, seed=config.seed,
            tensorboard_log=str(out / "tb"), zero_init=config.zero_init, verbose=1,
        )  # fmt: skip
    else:
        model.set_env(venv)
        buffer = _companion(Path(resume), "replay_buffer")  # type: ignore[arg-type]
        if buffer is not None and hasattr(model, "load_replay_buffer"):
            model.load_replay_buffer(buffer)
    callbacks = [
        CheckpointCallback(
            save_freq=max(1, config.checkpoint.every // config.n_envs),
            save_path=str(out / "checkpoints"),
            save_replay_buffer=config.checkpoint.save_replay_buffer,
            save_vecnormalize=config.normalize,
        ),
        TrackingEvalCallback(config, out),
        *callbacks,
    ]
    model.learn(
        total_timesteps=config.timesteps - model.num_timesteps,
        callback=callbacks,
        progress_bar=progress_bar,
        reset_num_timesteps=resume is None,
        tb_log_name=config.name,
    )
    save_policy(model, out / "final_model", config.policy_spec(), model.get_vec_normalize_env())
    venv.close()
    return model


def main(argv: list[str] | None = None) -> int:
    """Run ``mecanum-train``; 0 on success, 2 on bad input (the message on stderr)."""
    parser = argparse.ArgumentParser(prog="mecanum-train", description=__doc__.split("\n")[0])
    parser.add_argument("--config", required=True, help="YAML config, e.g. train/configs/residual_sac.yaml")
    parser.add_argument("--timesteps", type=int, help="total env steps (replaces the config's)")
    parser.add_argument("--seed", type=int, help="seed (replaces the config's)")
    parser.add_argument("--out", help="output directory (default runs/<name>_s<seed>)")
    parser.add_argument("--resume", help="checkpoint zip to continue from (its step count continues)")
    parser.add_argument("--no-progress-bar", action="store_true", help="hide the progress bar")
    args = parser.parse_args(argv)
    try:
        config = load_config(args.config).with_overrides(timesteps=args.timesteps, seed=args.seed)
        out = Path(args.out) if args.out else Path("runs") / f"{config.name}_s{config.seed}"
        model = prepare_run(config, out, args.resume)
    except (FileNotFoundError, ValueError) as error:
        return fail(parser.prog, error)
    _learn(config, out, model, args.resume, not args.no_progress_bar, ())
    print(f"saved {out / 'final_model.zip'} and {out / 'best_model.zip'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
