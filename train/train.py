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

Seeds: the training envs are seeded ``seed, seed + 1, ...`` at their first reset (with a
``mixture``, ``env``'s envs first, then each group's) and then run on without reseeding; the
periodic evaluation runs on the seeds ``evaluation.seed`` (default 20_000) and up, which are used
for model selection only. Final test sets should use other seeds again (the project reports on
10_000-10_099), so that neither training nor model selection has seen them.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mecanum_gym.envs.arguments import check_env_kwargs
from mecanum_gym.evaluation.episodes import evaluate
from mecanum_gym.specs import Checked, check_fields, checked, flag, mapping, nested, one_of, optional, whole
from train.cli import (
    MissingExtra,
    check_run_name,
    fail,
    prepare_output,
    require_extra,
    scenario_spec,
    summary,
)

# torch, Stable-Baselines3 and agents (the "rl" extra) are imported where they are used, so that
# mecanum-train without them says which extra to install.
if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.callbacks import BaseCallback

    from agents.policy import PolicySpec
    from agents.residual import ResidualSpec
    from agents.training_reward import TrackingReward

__all__ = [
    "CheckpointConfig",
    "EvaluationConfig",
    "MixtureGroup",
    "TrainConfig",
    "evaluate_model",
    "load_config",
    "main",
    "prepare_run",
    "timesteps_run",
    "train",
]


#: The checks of the configs' counts and seeds.
_COUNT = whole(at_least=1)
_SEED = whole(at_least=0)


# The checks that need agents (the "rl" extra), imported when a config is checked.
def _algorithm(value: Any, where: str) -> str:
    from agents.algorithms import check_algorithm

    return check_algorithm(value, where)


def _residual(value: Any, where: str) -> ResidualSpec | None:
    from agents.residual import ResidualSpec

    return nested(ResidualSpec, optional=True)(value, where)


def _training_reward(value: Any, where: str) -> TrackingReward | None:
    from agents.training_reward import TrackingReward

    return nested(TrackingReward, optional=True)(value, where)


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


@dataclass(frozen=True)
class MixtureGroup(Checked):
    """A group of training envs on other env arguments than the config's ``env`` (its mixture).

    :param n_envs: the group's number of envs, taken from the config's ``n_envs``.
    :param env: keyword arguments of ``gym.make("MecanumTrack-v0", ...)``, as the config's ``env``.
    """

    prefix = "mixture"

    n_envs: int = checked(check=_COUNT)
    env: dict[str, Any] = checked(check=check_env_kwargs)

    @classmethod
    def from_dict(cls, values: Any) -> MixtureGroup:
        """From plain data: ``{n_envs: K, env: {...}}``.

        :raises ValueError: not a mapping, an unknown or missing key, or an invalid value.
        """
        values = check_fields(cls, values, "mixture group", noun="key")
        missing = {f.name for f in fields(cls)} - set(values)
        if missing:
            raise ValueError(f"mixture group is missing {sorted(missing)}")
        return cls(**values)


def _mixture(value: Any, where: str) -> tuple[MixtureGroup, ...]:
    """A list of mixture groups; a bad one is named by its index (``mixture[1]: ...``)."""
    if isinstance(value, (str, Mapping)) or not isinstance(value, Sequence):
        raise ValueError(f"{where} must be a list of groups {{n_envs: K, env: {{...}}}}, got {value!r}")
    groups = []
    for i, group in enumerate(value):
        try:
            groups.append(nested(MixtureGroup)(group, f"{where}[{i}]"))
        except ValueError as error:
            raise ValueError(f"{where}[{i}]: {error}") from error
    return tuple(groups)


#: The values of ``TrainConfig.vec_env``.
VEC_ENVS = ("native", "dummy")


@dataclass(frozen=True)
class TrainConfig(Checked):
    """A training run.

    :param name: label of the run (default output directory ``runs/<name>_s<seed>``).
    :param algorithm: ``"sac"``, ``"td3"`` or ``"ppo"``.
    :param timesteps: total env steps. SB3 runs whole rollouts, so a run ends at the first whole
        rollout at or past it (:func:`timesteps_run`; the progress bar counts to there): rollouts
        of ``n_steps`` x ``n_envs`` steps for PPO, ``train_freq`` x ``n_envs`` for SAC and TD3.
    :param seed: seed of the model and of the training envs.
    :param n_envs: number of training envs, the mixture's included.
    :param vec_env: how the training envs are stepped: ``"native"`` (default), all in one batch of
        the native vector env with the residual composition batched
        (:func:`agents.residual_vec_env`); ``"dummy"``, SB3's ``DummyVecEnv`` of single envs
        (each with its own ``ResidualWrapper``), the same transitions one env after the other.
    :param env: keyword arguments of ``gym.make("MecanumTrack-v0", ...)``: ``scenario`` and any
        override (``duration``, ``control_period``...).
    :param mixture: groups of training envs on other env arguments, e.g. a scenario without
        real-robot effects beside an ``env`` with them, as a list of ``{n_envs: K, env: {...}}``.
        Their ``n_envs`` are taken from the config's: ``env`` gets the rest, at least 1. Env ``i``
        of the whole (``env``'s envs first, then each group's in order) is seeded ``seed + i``.
        ``env`` alone is saved with the models and, by default, evaluated on.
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
    algorithm: str = checked(check=_algorithm)
    timesteps: int = checked(check=_COUNT)
    seed: int = checked(0, _SEED)
    n_envs: int = checked(1, _COUNT)
    vec_env: str = checked("native", one_of(*VEC_ENVS))
    env: dict[str, Any] = checked(check=check_env_kwargs, factory=lambda: {"scenario": "randomized"})
    mixture: tuple[MixtureGroup, ...] = checked((), _mixture)
    residual: ResidualSpec | None = checked(None, _residual)
    training_reward: TrackingReward | None = checked(None, _training_reward)
    zero_init: bool = checked(False, flag())
    normalize: bool = checked(False, flag())
    hyperparameters: dict[str, Any] = checked(check=mapping(), factory=dict)
    evaluation: EvaluationConfig = checked(check=nested(EvaluationConfig), factory=EvaluationConfig)
    checkpoint: CheckpointConfig = checked(check=nested(CheckpointConfig), factory=CheckpointConfig)

    def __post_init__(self) -> None:
        from agents.algorithms import check_hyperparameters

        super().__post_init__()
        if self.training_reward is not None and self.residual is None:
            raise ValueError("training_reward needs a residual composition (residual: ...)")
        taken = sum(group.n_envs for group in self.mixture)
        if self.mixture and taken >= self.n_envs:
            raise ValueError(
                f"mixture takes {taken} of the n_envs={self.n_envs} training envs and leaves none to "
                f"env: n_envs counts the mixture's envs too, so it must be more than {taken}"
            )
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
    def mixture_groups(self) -> list[tuple[int, dict[str, Any]]]:
        """The mixture as :func:`agents.make_training_envs` takes it: ``(n_envs, env)`` of each group."""
        return [(group.n_envs, dict(group.env)) for group in self.mixture]

    @property
    def evaluation_env(self) -> dict[str, Any]:
        """The env of the periodic evaluation."""
        if self.evaluation.env is not None:
            return dict(self.evaluation.env)
        return {k: v for k, v in self.env.items() if k != "duration"}

    def policy_spec(self) -> PolicySpec:
        """The description saved beside the models of this run."""
        from agents.policy import PolicySpec, action_shape, observation_shape

        return PolicySpec(
            algorithm=self.algorithm,
            env=dict(self.env),
            residual=self.residual,
            observation_shape=observation_shape(self.residual),
            action_shape=action_shape(self.residual),
        )


def load_config(path: str | Path) -> TrainConfig:
    """Read a YAML config.

    ``env.scenario``, ``evaluation.env.scenario`` and each ``mixture[i].env.scenario`` may name a
    YAML scenario file (a relative path starts from the config's folder, see
    :func:`train.cli.load_scenario_file`); its mapping takes the name's place in the config.

    :raises FileNotFoundError: no such file.
    :raises ValueError: not a valid config (see :meth:`TrainConfig.from_dict`).
    """
    import yaml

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
            if isinstance(values.get("mixture"), list):
                values["mixture"] = [
                    _group_with_scenario_file(group, f"mixture[{i}]", path.parent)
                    for i, group in enumerate(values["mixture"])
                ]
            evaluation = values.get("evaluation")
            if isinstance(evaluation, Mapping) and "env" in evaluation:
                values["evaluation"] = {
                    **evaluation,
                    "env": _with_scenario_file(evaluation["env"], path.parent),
                }
        return TrainConfig.from_dict(values)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from error


def _group_with_scenario_file(group: Any, where: str, folder: Path) -> Any:
    """A mixture group with its env's scenario file read (:func:`_with_scenario_file`).

    :raises ValueError: the scenario file cannot be read, the message naming ``where``.
    """
    if not (isinstance(group, Mapping) and "env" in group):
        return group
    try:
        return {**group, "env": _with_scenario_file(group["env"], folder)}
    except ValueError as error:
        raise ValueError(f"{where}: {error}") from error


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
    from agents.policy import LearnedPolicy

    kwargs = dict(env_kwargs)
    scenario = kwargs.pop("scenario", "paper")
    result = evaluate(
        lambda env: LearnedPolicy(model, spec, env, model.get_vec_normalize_env()), scenario, seeds, kwargs
    )
    return {name: result.summary[name]["mean"] for name in LOGGED_METRICS}


def _companion(checkpoint: Path, kind: str) -> Path | None:
    """The replay buffer or VecNormalize file that CheckpointCallback saved with ``checkpoint``."""
    match = re.fullmatch(r"(.*)_(\d+)_steps", checkpoint.stem)
    if match is None:
        return None
    path = checkpoint.with_name(f"{match.group(1)}_{kind}_{match.group(2)}_steps.pkl")
    return path if path.is_file() else None


def timesteps_run(model: BaseAlgorithm, timesteps: int) -> int:
    """The step count at which ``model`` stops when it learns up to ``timesteps`` steps.

    SB3 checks the count only between rollouts and runs every rollout whole: PPO's (on-policy)
    have ``n_steps`` steps of each of ``n_envs`` envs, SAC's and TD3's (off-policy) ``train_freq``
    steps of each env. The run goes on from ``model.num_timesteps`` up to the end of the first
    rollout that reaches ``timesteps``. With ``train_freq`` counted in episodes, rollouts end with
    episodes, at counts not known in advance: ``timesteps`` is returned then.

    :param model: the model, with its training envs set.
    :param timesteps: the total of the config (:attr:`TrainConfig.timesteps`).
    """
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
    from stable_baselines3.common.type_aliases import TrainFreq, TrainFrequencyUnit

    if isinstance(model, OnPolicyAlgorithm):
        rollout = model.n_steps * model.n_envs
    elif (
        isinstance(model, OffPolicyAlgorithm)
        and isinstance(model.train_freq, TrainFreq)
        and model.train_freq.unit == TrainFrequencyUnit.STEP
    ):
        rollout = model.train_freq.frequency * model.n_envs
    else:
        return timesteps
    rollouts = max(0, -(-(timesteps - model.num_timesteps) // rollout))  # rounded up
    return model.num_timesteps + rollouts * rollout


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

    Nothing is created when a check fails: the base controller is built on each training env, the
    checkpoint is loaded, and ``out`` is checked to be a writable directory.

    :raises FileNotFoundError: the checkpoint does not exist.
    :raises ValueError: see :func:`check_output`, a training env that cannot be built, a checkpoint
        that cannot be loaded, of another algorithm or already at ``config.timesteps`` or beyond,
        or an ``out`` that cannot be created or written.
    """
    from agents.algorithms import algorithm_class
    from agents.policy import make_env

    check_output(out, resume)
    for env_kwargs in (config.env, *(group.env for group in config.mixture)):
        make_env(env_kwargs, config.residual, config.training_reward).close()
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
    import torch
    from stable_baselines3.common.callbacks import CheckpointCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.algorithms import make_model
    from agents.policy import make_training_envs, save_policy
    from train.callbacks import RolloutProgressBar, TrackingEvalCallback

    torch.set_num_threads(1)
    # On resume the training envs get fresh seeds, so that they do not replay the first episodes.
    env_seed = config.seed + (0 if model is None else model.num_timesteps)
    venv = make_training_envs(
        config.env, config.residual, config.n_envs, seed=env_seed, native=config.vec_env == "native",
        reward=config.training_reward, mixture=config.mixture_groups,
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
    run_callbacks: list[BaseCallback] = [
        CheckpointCallback(
            save_freq=max(1, config.checkpoint.every // config.n_envs),
            save_path=str(out / "checkpoints"),
            save_replay_buffer=config.checkpoint.save_replay_buffer,
            save_vecnormalize=config.normalize,
        ),
        TrackingEvalCallback(config, out),
        *callbacks,
    ]
    if progress_bar:  # SB3's own bar counts to config.timesteps, short of the last rollout's end
        run_callbacks.append(RolloutProgressBar(timesteps_run(model, config.timesteps) - model.num_timesteps))
    model.learn(
        total_timesteps=config.timesteps - model.num_timesteps,
        callback=run_callbacks,
        progress_bar=False,
        reset_num_timesteps=resume is None,
        tb_log_name=config.name,
    )
    save_policy(model, out / "final_model", config.policy_spec(), model.get_vec_normalize_env())
    venv.close()
    return model


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``mecanum-train``."""
    parser = argparse.ArgumentParser(prog="mecanum-train", description=summary(__doc__))
    parser.add_argument("--config", required=True, help="YAML config, e.g. train/configs/residual_sac.yaml")
    parser.add_argument(
        "--timesteps",
        type=int,
        help="total env steps (replaces the config's); the run ends with a whole rollout, at or past it",
    )
    parser.add_argument("--seed", type=int, help="seed (replaces the config's)")
    parser.add_argument("--out", help="output directory (default runs/<name>_s<seed>)")
    parser.add_argument("--resume", help="checkpoint zip to continue from (its step count continues)")
    parser.add_argument("--no-progress-bar", action="store_true", help="hide the progress bar")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``mecanum-train``; 0 on success, 2 on bad input (the message on stderr)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        require_extra("rl", parser.prog)
        config = load_config(args.config).with_overrides(timesteps=args.timesteps, seed=args.seed)
        out = Path(args.out) if args.out else Path("runs") / f"{config.name}_s{config.seed}"
        model = prepare_run(config, out, args.resume)
    except (FileNotFoundError, MissingExtra, ValueError) as error:
        return fail(parser.prog, error)
    _learn(config, out, model, args.resume, not args.no_progress_bar, ())
    print(f"saved {out / 'final_model.zip'} and {out / 'best_model.zip'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
