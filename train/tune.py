r"""``mecanum-tune``: tune a scripted controller's options on a scenario with Optuna's TPE on Ray Tune.

::

    mecanum-tune --controller pid smc nnasmc --scenario paper randomized [--trials 40]
                 [--validation-seeds 30000-30031] [--out train/configs/tuned]
                 [--study-dir results/tune] [--address ADDR] [--resume] [--beliefs]
                 [--constraint-reference smc:tuned | defaults]

Each (controller, scenario) pair is one study of ``--trials`` trials, the same budget for every
controller. A trial builds the controller with the options Optuna suggests (the search space of
:data:`SEARCH_SPACES`, and for ADRC and MPC, or every controller with ``--beliefs``, the beliefs
about the effects the preset draws, within its ranges: :func:`belief_space`), runs it on the
validation seeds with :func:`mecanum_gym.evaluation.episodes.evaluate` and reports the means over the
episodes.

**Objective and constraints.** Optuna minimises the validation ``settled_rmse`` under the
constraints that the mean ``control_energy`` and the mean ``chattering`` are not above the default
options' on the same seeds and that no episode ends early; the constraints go to Optuna's
constrained TPE (``Trial.set_constraint``), not into the objective as a penalty. The
first trial is the default options, which are feasible by definition, and the tuned options are
the feasible trial with the lowest ``settled_rmse``: a tuned controller is never worse than its
default on the validation seeds, and never uses more energy or chatters more.
ADRC and MPC are bounded instead by the best of the paper's three on the scenario (its tuned
record's figures, :func:`default_constraint_reference`): they are the comparators of the residual
agents, and enter the best of family at no more effort than the comparator they would replace; the
first trial may then be infeasible. ``--constraint-reference POLICY`` names another policy
(``smc:tuned``), or ``defaults`` the controller's own default options; the record keeps the
controller's own default's figures.

Seeds: validation seeds (tuning and best-of-family selection) are 30000 and up, disjoint from the
held-out test seeds (10000-10099) on which the README reports and from the training-time
evaluation seeds of ``mecanum-train`` (20000 and up).

Each study writes ``OUT/<controller>_<scenario>.yaml`` (the options, which ``baselines.make`` and
``mecanum-eval --policy nnasmc:OUT/nnasmc_paper.yaml`` take) and ``.json`` (the record, see
:mod:`train.tuned`), and keeps Tune's experiment in ``STUDY_DIR/<controller>_<scenario>`` with a
``trials.csv`` of every trial; ``--resume`` continues an interrupted study there without
repeating its finished trials.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from mecanum_gym.envs.vector_env import MecanumTrackVectorEnv
from mecanum_gym.evaluation.episodes import evaluate
from mecanum_gym.scenario.presets import PRESETS
from mecanum_gym.specs import check_int
from train.cli import MissingExtra, fail, parse_seeds, require_extra, summary
from train.ray_cluster import check_address, start_ray, trial_error
from train.tuned import TUNED_DIR, TuningRecord, best_of_family, read_record, tuned_paths, write_tuned

__all__ = [
    "BELIEF_FAMILIES",
    "DEFAULTS_REFERENCE",
    "DEFAULT_TRIALS",
    "SEARCH_SPACES",
    "VALIDATION_SEEDS",
    "Searched",
    "belief_space",
    "default_constraint_reference",
    "default_point",
    "main",
    "run_study",
    "search_space",
    "validation_metrics",
]

#: The validation seeds: 30000 and up, disjoint from the test (10000+) and training-time (20000+) seeds.
VALIDATION_SEEDS: tuple[int, ...] = tuple(range(30_000, 30_032))

#: The trial budget of every study (the same for every controller).
DEFAULT_TRIALS = 40

#: The validation metrics a trial reports (means over the episodes).
REPORTED_METRICS = ("settled_rmse", "position_rmse", "control_energy", "chattering", "terminated")

#: The modules of the ``sweep`` extra that a study needs (Ray Tune and Optuna; PyYAML and scipy
#: through the ``rl`` extra it includes; not torch).
TUNE_MODULES = ("ray.tune", "optuna", "yaml", "scipy.stats")

#: The objective reported for a trial whose ``settled_rmse`` is not finite, m.
FAILED_OBJECTIVE = 1e3

OBJECTIVE = (
    "minimise the mean validation settled_rmse subject to mean control_energy and mean chattering "
    "<= the default options' and no early termination (Optuna's constrained TPE)"
)


@dataclass(frozen=True)
class Searched:
    """The range of one searched option.

    :param low: the lowest value (numbers).
    :param high: the highest value (numbers).
    :param log: search ``[low, high]`` on a log scale.
    :param choices: the values of a categorical option (instead of a range).
    :param when: ``(option, values)``: search this option only when ``option`` takes one of
        ``values`` (else the controller's default applies).
    """

    low: float = 0.0
    high: float = 0.0
    log: bool = False
    choices: tuple[Any, ...] | None = None
    when: tuple[str, tuple[Any, ...]] | None = None

    def contains(self, value: Any) -> bool:
        """Whether ``value`` is in the range (or among the choices)."""
        if self.choices is not None:
            return value in self.choices
        return self.low <= value <= self.high


_OUTER_LOOP = {"outer_kp": Searched(1.5, 12.0, log=True), "outer_ki": Searched(0.3, 20.0, log=True)}
_SLIDING_MODE = {
    "lambda1": Searched(4.0, 60.0, log=True),
    "lambda2": Searched(1.0, 50.0, log=True),
    "Lambda": Searched(3.0, 40.0, log=True),
    "switching": Searched(choices=("unit", "sign", "sat", "tanh")),
    "boundary_layer": Searched(0.01, 1.0, log=True, when=("switching", ("sat", "tanh"))),
}

#: The options searched for each controller: inner-loop gains, switching function and its boundary
#: layer, the RBF adaptation gain, width and leak, and the outer-loop gains, each within a factor of
#: about 4 of its default (log scale). Gains are searched as one number for every channel. Every
#: default lies inside its range (tested).
SEARCH_SPACES: dict[str, dict[str, Searched]] = {
    "pid": {
        "kp": Searched(0.8, 8.0, log=True),
        "ki": Searched(8.0, 200.0, log=True),
        "kd": Searched(0.0, 0.05),
        "feedforward": Searched(choices=(False, True)),
        **_OUTER_LOOP,
    },
    "smc": {**_SLIDING_MODE, **_OUTER_LOOP},
    "nnasmc": {
        **_SLIDING_MODE,
        "gamma": Searched(10.0, 500.0, log=True),
        "width": Searched(1.0, 10.0, log=True),
        "sigma": Searched(1e-3, 0.1, log=True),
        **_OUTER_LOOP,
    },
    "adrc": {
        "controller_bandwidth": Searched(4.0, 40.0, log=True),
        "observer_bandwidth": Searched(15.0, 250.0, log=True),
        **_OUTER_LOOP,
    },
    "mpc": {
        "angle_weight": Searched(12.0**4 / 16.0, 12.0**4 * 16.0, log=True),
        "speed_weight": Searched(36.0, 2304.0, log=True),
        "disturbance_noise": Searched(0.1, 10.0, log=True),
        "speed_noise": Searched(0.01, 2.0, log=True),
        "horizon": Searched(choices=(5, 10, 20)),
        **_OUTER_LOOP,
    },
}

#: The controllers whose studies also search their beliefs (``--beliefs`` adds them for every one):
#: the comparators built for the effects a preset draws.
BELIEF_FAMILIES: tuple[str, ...] = ("adrc", "mpc")


def belief_space(scenario: str, control_period: float = 0.01) -> dict[str, Searched]:
    """The belief options searched on a preset: each effect it draws, within its range.

    ``model_delay`` and ``model_latency`` among the whole control periods from 0 to the preset's
    largest delay or latency; ``model_time_constant`` and ``model_coulomb_friction`` in ``[0,
    largest]``. An effect the preset does not have is not searched (its belief stays 0, the
    default, which every range contains).

    :param scenario: a preset name.
    :param control_period: s.
    """
    preset = PRESETS[scenario]

    def largest(value: Any) -> float:
        return float(value[1] if isinstance(value, tuple) else value)

    space: dict[str, Searched] = {}
    for option, value in (("model_delay", preset.actuator.delay), ("model_latency", preset.sensors.latency)):
        periods = round(largest(value) / control_period)
        if periods > 0:
            space[option] = Searched(choices=tuple(k * control_period for k in range(periods + 1)))
    for option, value in (
        ("model_time_constant", preset.actuator.time_constant),
        ("model_coulomb_friction", preset.actuator.coulomb_friction),
    ):
        if largest(value) > 0.0:
            space[option] = Searched(0.0, largest(value))
    return space


#: The ``constraint_reference`` that bounds a study by the controller's own default options.
DEFAULTS_REFERENCE = "defaults"


def default_constraint_reference(controller: str, scenario: str) -> str:
    """What bounds a study's energy and chattering when the user names nothing.

    The paper's three are bounded by their own default options. ADRC and MPC
    (:data:`BELIEF_FAMILIES`), the comparators of the residual agents, are bounded by the best of
    the paper's three on the scenario (:func:`train.tuned.best_of_family` over
    ``baselines.PAPER_CONTROLLERS``): a new family enters the best of family at no more effort
    than the comparator it would replace.

    :raises ValueError: a comparator's scenario lacks the tuning records of the paper's three.
    """
    if controller not in BELIEF_FAMILIES:
        return DEFAULTS_REFERENCE
    from baselines import PAPER_CONTROLLERS

    best = best_of_family(scenario, families=PAPER_CONTROLLERS)
    return best.controller if best.options_path is None else f"{best.controller}:tuned"


def search_space(
    controller: str, scenario: str, control_period: float = 0.01, beliefs: bool = False
) -> dict[str, Searched]:
    """The options a study of ``controller`` on ``scenario`` searches.

    :data:`SEARCH_SPACES`, and :func:`belief_space` for the :data:`BELIEF_FAMILIES` (for every
    controller with ``beliefs``).
    """
    space = dict(SEARCH_SPACES[controller])
    if beliefs or controller in BELIEF_FAMILIES:
        space.update(belief_space(scenario, control_period))
    return space


def default_point(controller: str, space: Mapping[str, Searched] | None = None) -> dict[str, Any]:
    """The controller's default value of each option of its search space (a scalar for a gain).

    :param space: the search space (default :data:`SEARCH_SPACES` of the controller).
    """
    import baselines

    declared = baselines.policy_class(controller).declared_options
    point: dict[str, Any] = {}
    for name, searched in (SEARCH_SPACES[controller] if space is None else space).items():
        value = declared[name].default
        value = value[0] if isinstance(value, tuple) else value
        if searched.when is None or point.get(searched.when[0]) in searched.when[1]:
            point[name] = value
    return point


def _suggest(space: Mapping[str, Searched], trial: Any) -> None:
    """Optuna's define-by-run search space: suggest each option (conditional ones when they apply)."""
    chosen: dict[str, Any] = {}
    for name, searched in space.items():
        if searched.when is not None and chosen.get(searched.when[0]) not in searched.when[1]:
            continue
        if searched.choices is not None:
            chosen[name] = trial.suggest_categorical(name, list(searched.choices))
        else:
            chosen[name] = trial.suggest_float(name, searched.low, searched.high, log=searched.log)


def validation_metrics(
    controller: str,
    options: Mapping[str, Any],
    scenario: str,
    seeds: Sequence[int],
    env_kwargs: Mapping[str, Any] | None = None,
) -> dict[str, float]:
    """The means over ``seeds`` of :data:`REPORTED_METRICS` of ``controller`` with ``options``."""
    import baselines

    result = evaluate(lambda env: baselines.make(controller, env, **options), scenario, seeds, env_kwargs)
    return {name: result.summary[name]["mean"] for name in REPORTED_METRICS}


#: The constraints of a trial, each feasible when <= 0.
CONSTRAINTS = ("energy_above_default", "chattering_above_default", "terminated")


def _constraints(metrics: Mapping[str, float], reference: Mapping[str, float]) -> list[float]:
    """The values of :data:`CONSTRAINTS`.

    Energy and chattering above the default's (relative), and the fraction of episodes that ended
    early.
    """
    return [
        metrics["control_energy"] / reference["control_energy"] - 1.0,
        metrics["chattering"] / reference["chattering"] - 1.0 if reference["chattering"] > 0 else 0.0,
        metrics["terminated"],
    ]


def _trial(
    options: dict[str, Any],
    *,
    controller: str,
    scenario: str,
    seeds: Sequence[int],
    env_kwargs: Mapping[str, Any],
    reference: Mapping[str, float],
) -> None:
    """Tune's trainable: one evaluation on the validation seeds, reported once.

    Options that the controller refuses (e.g. a leak ``gamma * sigma`` too fast for the control
    period) make an infeasible trial, reported with the reason.
    """
    from ray import tune

    import baselines

    try:
        baselines.make(
            controller, MecanumTrackVectorEnv(num_envs=1, scenario=scenario, **env_kwargs), **options
        )
    except ValueError as error:
        metrics = dict.fromkeys(REPORTED_METRICS, math.nan)
        tune.report({**metrics, "objective": FAILED_OBJECTIVE, "constraints": [1.0] * 3, "feasible": False,
                     "refused": str(error)})  # fmt: skip
        return
    metrics = validation_metrics(controller, options, scenario, seeds, env_kwargs)
    constraints = [c if math.isfinite(c) else 1.0 for c in _constraints(metrics, reference)]
    settled = metrics["settled_rmse"]
    tune.report(
        {
            **metrics,
            "objective": settled if math.isfinite(settled) else FAILED_OBJECTIVE,
            "constraints": constraints,
            "feasible": all(c <= 0.0 for c in constraints),
            "refused": "",
        }
    )


def _constrained_search(space: Callable[[Any], None], default: dict[str, Any], seed: int) -> Any:
    """Ray Tune's OptunaSearch with Optuna's constrained TPE, the default options as first trial."""
    import optuna
    from ray.tune.search.optuna import OptunaSearch

    class ConstrainedOptunaSearch(OptunaSearch):
        """Hands each trial's reported constraints to Optuna before the trial is told."""

        def on_trial_complete(self, trial_id: str, result: dict | None = None, error: bool = False) -> None:
            if result is not None and trial_id in self._ot_trials and "constraints" in result:
                for key, value in zip(CONSTRAINTS, result["constraints"], strict=True):
                    self._ot_trials[trial_id].set_constraint(key, value)
            super().on_trial_complete(trial_id, result, error)

    sampler = optuna.samplers.TPESampler(seed=seed, multivariate=True, group=True)
    return ConstrainedOptunaSearch(
        space=space, metric="objective", mode="min", points_to_evaluate=[default], sampler=sampler, seed=seed
    )


def _trial_dirname(trial: Any) -> str:
    return f"trial_{trial.trial_id}"


def check_study(
    controller: str, scenario: str, trials: int, study_dir: str | Path, resume: bool = False
) -> None:
    """Check a study's arguments before anything runs.

    :raises ValueError: an unknown controller or scenario, fewer than one trial, or (without
        ``resume``) an experiment of the same study already in ``study_dir``.
    """
    if controller not in SEARCH_SPACES:
        raise ValueError(f"unknown controller {controller!r}; known: {sorted(SEARCH_SPACES)}")
    if scenario not in PRESETS:
        raise ValueError(f"unknown scenario {scenario!r}; known: {sorted(PRESETS)}")
    check_int(trials, "trials", at_least=1)
    path = Path(study_dir) / f"{controller}_{scenario}"
    if not resume and path.exists():
        raise ValueError(f"{path} already holds a study; pass --resume or another --study-dir")


def run_study(
    controller: str,
    scenario: str,
    *,
    trials: int = DEFAULT_TRIALS,
    seeds: Sequence[int] = VALIDATION_SEEDS,
    env_kwargs: Mapping[str, Any] | None = None,
    out: str | Path | None = None,
    study_dir: str | Path = Path("results/tune"),
    resume: bool = False,
    concurrency: int = 1,
    seed: int = 0,
    verbose: int = 1,
    beliefs: bool = False,
    constraint_reference: str | None = None,
) -> TuningRecord:
    """Run (or resume) the study of ``controller`` on ``scenario`` and write its tuned options.

    Ray must be running (:func:`train.ray_cluster.start_ray`).

    :param trials: the trial budget (the default options are the first trial).
    :param seeds: the validation seeds.
    :param env_kwargs: env arguments of every evaluation (``control_period``, ``duration``...).
    :param out: where the options and record files go (default :data:`train.tuned.TUNED_DIR`).
    :param study_dir: where Tune keeps the experiment.
    :param resume: continue the experiment in ``study_dir`` if there is one (its finished trials
        are kept), else start it.
    :param concurrency: trials at a time (1 makes a study reproducible: TPE sees every result
        before it suggests the next trial).
    :param seed: the sampler's seed.
    :param verbose: Tune's verbosity (0 silent, 1 the progress table).
    :param beliefs: search the belief options within the preset's ranges (:func:`belief_space`)
        for this controller too (always for :data:`BELIEF_FAMILIES`).
    :param constraint_reference: a policy name of ``mecanum-eval`` (e.g. ``"smc:tuned"``) whose
        validation energy and chattering bound the trials', or ``"defaults"`` (the controller's
        default options); None takes :func:`default_constraint_reference`.
    :raises ValueError: see :func:`check_study`; no feasible trial; an unknown reference.
    """
    from ray import tune

    check_study(controller, scenario, trials, study_dir, resume)
    name = f"{controller}_{scenario}"
    path = Path(study_dir).resolve() / name
    record_path = tuned_paths(controller, scenario, out)[1]
    if resume and (path / "trials.csv").is_file() and record_path.is_file():
        return read_record(record_path)  # the study had finished: its table is written last
    env_kwargs = dict(env_kwargs or {})
    control_period = MecanumTrackVectorEnv(num_envs=1, scenario=scenario, **env_kwargs).control_period
    space = search_space(controller, scenario, control_period, beliefs)
    default = default_point(controller, space)
    default_metrics = validation_metrics(controller, {}, scenario, seeds, env_kwargs)
    reference, objective = default_metrics, OBJECTIVE
    if constraint_reference is None:
        constraint_reference = default_constraint_reference(controller, scenario)
    if constraint_reference != DEFAULTS_REFERENCE:
        from train.policies import resolve_policy

        factory = resolve_policy(constraint_reference).factory
        summary = evaluate(factory, scenario, seeds, env_kwargs).summary
        reference = {metric: summary[metric]["mean"] for metric in REPORTED_METRICS}
        objective = OBJECTIVE.replace("the default options'", f"{constraint_reference}'s")
    trainable = tune.with_parameters(
        _trial,
        controller=controller,
        scenario=scenario,
        seeds=list(seeds),
        env_kwargs=env_kwargs,
        reference=reference,
    )
    if resume and tune.Tuner.can_restore(str(path)):
        tuner = tune.Tuner.restore(str(path), trainable, resume_errored=True)
    else:
        tuner = tune.Tuner(
            trainable,
            tune_config=tune.TuneConfig(
                search_alg=_constrained_search(partial(_suggest, space), default, seed),
                num_samples=trials,
                max_concurrent_trials=concurrency,
                reuse_actors=True,
                trial_dirname_creator=_trial_dirname,
            ),
            run_config=tune.RunConfig(name=name, storage_path=str(path.parent), verbose=verbose),
        )
    grid = tuner.fit()
    rows = []
    for i in range(len(grid)):  # ResultGrid is a sequence by __getitem__, without __iter__
        result = grid[i]
        error = "" if result.error is None else trial_error(result.error)
        if error or "objective" in (result.metrics or {}):
            rows.append({"error": error, **(result.config or {}), **(result.metrics or {})})
    if len(rows) < trials:
        raise KeyboardInterrupt(f"the study {name} stopped before its end; continue it with --resume")
    _write_trials(path / "trials.csv", rows, list(space))
    feasible = [row for row in rows if row.get("feasible") and not row["error"]]
    if not feasible:
        raise ValueError(f"no feasible trial in the study {name} (see {path / 'trials.csv'})")
    best = min(feasible, key=lambda row: (row["settled_rmse"], row["objective"]))
    options = {key: best[key] for key in space if key in best}
    record = TuningRecord(
        controller=controller,
        scenario=scenario,
        trials=trials,
        validation_seeds=list(seeds),
        objective=objective,
        default=dict(default_metrics),
        tuned={name: float(best[name]) for name in REPORTED_METRICS},
        options=options,
    )
    write_tuned(record, out)
    return record


def _write_trials(path: Path, rows: list[dict[str, Any]], options: list[str]) -> None:
    """One row per trial: its options, validation metrics, feasibility and error (if it failed)."""
    columns = [*options, *REPORTED_METRICS, "objective", "feasible", "refused", "error"]
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``mecanum-tune``."""
    parser = argparse.ArgumentParser(prog="mecanum-tune", description=summary(__doc__))
    parser.add_argument(
        "--controller", nargs="+", default=list(SEARCH_SPACES), help="controllers (default all)"
    )
    parser.add_argument("--scenario", nargs="+", required=True, help="scenario presets")
    parser.add_argument(
        "--trials", type=int, default=DEFAULT_TRIALS, help=f"trials a study (default {DEFAULT_TRIALS})"
    )
    parser.add_argument(
        "--validation-seeds",
        nargs="+",
        default=["30000-30031"],
        help="validation seeds (default 30000-30031)",
    )
    parser.add_argument("--out", type=Path, default=TUNED_DIR, help="where the tuned options go")
    parser.add_argument("--study-dir", type=Path, default=Path("results/tune"), help="Tune's experiments")
    parser.add_argument("--address", help="an existing Ray cluster (default: a local Ray in this process)")
    parser.add_argument("--num-cpus", type=int, help="CPUs of the local Ray (default all)")
    parser.add_argument(
        "--concurrency", type=int, default=1, help="trials at a time (default 1, reproducible)"
    )
    parser.add_argument(
        "--resume", action="store_true", help="continue the studies in --study-dir (start those not there)"
    )
    parser.add_argument("--seed", type=int, default=0, help="the sampler's seed (default 0)")
    parser.add_argument(
        "--constraint-reference",
        help="a policy (e.g. smc:tuned) whose validation energy and chattering bound the trials', or "
        f"'{DEFAULTS_REFERENCE}' (default: the controller's defaults for the paper's three, the best "
        f"of the paper's three on the scenario for {', '.join(BELIEF_FAMILIES)})",
    )
    parser.add_argument(
        "--beliefs",
        action="store_true",
        help=f"search the belief options within the preset's ranges for every controller "
        f"(always for {', '.join(BELIEF_FAMILIES)})",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``mecanum-tune``; 0 on success, 2 on bad input (the message on stderr)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        require_extra("sweep", parser.prog, TUNE_MODULES)
        seeds = parse_seeds(args.validation_seeds)
        for controller in args.controller:
            for scenario in args.scenario:
                check_study(controller, scenario, args.trials, args.study_dir, args.resume)
        if args.concurrency < 1:
            raise ValueError(f"--concurrency must be >= 1, got {args.concurrency}")
        check_address(args.address)
    except (MissingExtra, ValueError) as error:
        return fail(parser.prog, error)
    start_ray(args.address, args.num_cpus)
    try:
        for scenario in args.scenario:
            for controller in args.controller:
                record = run_study(
                    controller, scenario, trials=args.trials, seeds=seeds, out=args.out,
                    study_dir=args.study_dir, resume=args.resume, concurrency=args.concurrency,
                    seed=args.seed, beliefs=args.beliefs, constraint_reference=args.constraint_reference,
                )  # fmt: skip
                print(
                    f"{controller} on {scenario}: validation settled_rmse "
                    f"{record.default['settled_rmse']:.4g} m (default) -> "
                    f"{record.tuned['settled_rmse']:.4g} m (tuned)"
                )
    except KeyboardInterrupt as interruption:
        print(f"mecanum-tune: interrupted: {interruption or 'continue with --resume'}", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
