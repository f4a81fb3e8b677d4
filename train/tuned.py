"""Tuned controller options: the files ``mecanum-tune`` writes, and the policies they name.

A tuning study of controller ``C`` on scenario ``S`` writes two files into
:data:`TUNED_DIR` (``train/configs/tuned/``):

- ``C_S.yaml``: the tuned options, a YAML mapping of option names that
  ``baselines.make(C, env, **options)`` takes as is;
- ``C_S.json``: the study's record (:class:`TuningRecord`): the validation seeds and the
  validation metrics of the default and of the tuned options.

The *best of family* of a scenario is the scripted controller, tuned or default, with the lowest
validation ``settled_rmse`` among the records of that scenario: each of
:data:`baselines.PAPER_CONTROLLERS` must have one, and the other controllers of
:data:`baselines.CONTROLLERS` (ADRC, MPC) compete where they have one. Policy names that
:func:`tuned_policy` understands (and ``mecanum-eval --policy`` with it):

- ``C:PATH.yaml``: controller ``C`` with the options of a YAML file;
- ``C:tuned``: controller ``C`` with the tuned options of the scenario being evaluated;
- ``best``: the best of family of the scenario being evaluated;
- ``best:S``: the best of family of scenario ``S`` (on whatever scenario is evaluated).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path
from typing import Any

from mecanum_gym.envs.interface import ControlInterface
from mecanum_gym.evaluation.episodes import Policy, PolicyFactory
from mecanum_gym.specs import check_fields
from train.cli import read_yaml, require_extra

__all__ = [
    "TUNED_DIR",
    "BestOfFamily",
    "TuningRecord",
    "best_of_family",
    "read_options",
    "read_record",
    "tuned_paths",
    "tuned_policy",
    "write_tuned",
]

#: Where the tuned options of the shipped presets live.
TUNED_DIR = Path(__file__).resolve().parent / "configs" / "tuned"


@dataclass(frozen=True)
class TuningRecord:
    """What a tuning study found, saved beside the tuned options.

    :param controller: the controller's name.
    :param scenario: the scenario's preset name.
    :param trials: the study's trial budget.
    :param validation_seeds: the seeds the objective was measured on.
    :param objective: how the trials were ranked (a sentence).
    :param default: the default options' mean validation metrics.
    :param tuned: the tuned options' mean validation metrics.
    :param options: the tuned options (the content of the YAML file).
    """

    controller: str
    scenario: str
    trials: int
    validation_seeds: list[int]
    objective: str
    default: dict[str, float]
    tuned: dict[str, float]
    options: dict[str, Any]


def tuned_paths(controller: str, scenario: str, directory: str | Path | None = None) -> tuple[Path, Path]:
    """The options file and the record file of ``controller`` tuned on ``scenario``.

    :param directory: where they are (default :data:`TUNED_DIR`).
    """
    stem = Path(TUNED_DIR if directory is None else directory) / f"{controller}_{scenario}"
    return stem.with_suffix(".yaml"), stem.with_suffix(".json")


def _plain(value: Any) -> Any:
    """Tuples as lists, so that YAML and JSON write plain sequences."""
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value


def write_tuned(record: TuningRecord, directory: str | Path | None = None) -> tuple[Path, Path]:
    """Write the options file and the record of a study; returns their paths.

    :raises train.cli.MissingExtra: PyYAML (of the ``rl`` extra) is not installed.
    """
    require_extra("rl", "writing tuned options", ["yaml"])
    import yaml

    options_path, record_path = tuned_paths(record.controller, record.scenario, directory)
    options_path.parent.mkdir(parents=True, exist_ok=True)
    options = {name: _plain(value) for name, value in record.options.items()}
    header = (
        f"# {record.controller} tuned on {record.scenario} by mecanum-tune ({record.trials} trials);\n"
        f"# validation metrics of the default and of these options: {record_path.name}\n"
    )
    options_path.write_text(header + yaml.safe_dump(options, sort_keys=True))
    document = asdict(record) | {"options": options}
    record_path.write_text(json.dumps(document, indent=2, sort_keys=True) + "\n")
    return options_path, record_path


def read_options(path: str | Path) -> dict[str, Any]:
    """The options of a YAML file: a mapping of option names (an empty file is no options).

    The values are checked by the controller when it is built (``baselines.make``).

    :raises ValueError: no such file, YAML that does not parse, or not a mapping with string keys.
    :raises train.cli.MissingExtra: PyYAML (of the ``rl`` extra) is not installed.
    """
    path = Path(path)
    values = read_yaml(path, "options file")
    if values is None:
        return {}
    if not isinstance(values, Mapping) or not all(isinstance(key, str) for key in values):
        raise ValueError(f"{path}: controller options must be a mapping of option names, got {values!r}")
    return dict(values)


def read_record(path: str | Path) -> TuningRecord:
    """A study's record, as written by :func:`write_tuned`.

    :raises ValueError: no such file, or not a record.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no such tuning record: {path}")
    try:
        values = check_fields(TuningRecord, json.loads(path.read_text()), str(path), noun="key")
        return TuningRecord(**values)
    except (json.JSONDecodeError, TypeError) as error:
        raise ValueError(f"{path} is not a tuning record: {error}") from error


@dataclass(frozen=True)
class BestOfFamily:
    """The scripted controller with the lowest validation ``settled_rmse`` on a scenario.

    :param scenario: the scenario.
    :param controller: the controller's name.
    :param options_path: its tuned options, or None if its default options are the better.
    :param settled_rmse: its validation ``settled_rmse``, m.
    """

    scenario: str
    controller: str
    options_path: Path | None
    settled_rmse: float


def best_of_family(
    scenario: str, directory: str | Path | None = None, *, families: Sequence[str] | None = None
) -> BestOfFamily:
    """The best of family of ``scenario`` from the tuning records in ``directory``.

    Each controller with a record competes with its tuned options and its defaults, on the
    validation seeds of its study; a tie keeps the default (and the earlier controller of
    ``baselines.CONTROLLERS``).

    :param scenario: the scenario's name.
    :param directory: the records' folder (default :data:`TUNED_DIR`).
    :param families: the controllers that compete (default ``baselines.CONTROLLERS``, all five).
    :raises ValueError: one of the paper's controllers has no tuning record for ``scenario``.
    """
    from baselines import CONTROLLERS, PAPER_CONTROLLERS

    candidates: list[tuple[float, int, BestOfFamily]] = []
    missing = []
    for rank, controller in enumerate(CONTROLLERS):
        if families is not None and controller not in families:
            continue
        options_path, record_path = tuned_paths(controller, scenario, directory)
        if not record_path.is_file():
            if controller in PAPER_CONTROLLERS:
                missing.append(controller)
            continue
        record = read_record(record_path)
        for tuned, metrics in ((False, record.default), (True, record.tuned)):
            value = float(metrics["settled_rmse"])
            if math.isfinite(value):
                best = BestOfFamily(scenario, controller, options_path if tuned else None, value)
                candidates.append((value, 2 * rank + tuned, best))
    if missing:
        raise ValueError(
            f"no best of family for scenario {scenario!r}: no tuning record of {missing} in "
            f"{tuned_paths('', '', directory)[0].parent} "
            f"(run mecanum-tune --scenario {scenario})"
        )
    return min(candidates, key=lambda item: item[:2])[2]


def _scenario_name(env: ControlInterface) -> str:
    scenario = getattr(getattr(env, "unwrapped", env), "scenario", None)
    name = getattr(scenario, "name", None)
    if not isinstance(name, str):
        raise ValueError(f"env {type(env).__name__} does not say its scenario's name")
    return name


def _build(controller: str, options_path: str | Path | None, env: ControlInterface) -> Policy:
    import baselines

    options = {} if options_path is None else read_options(options_path)
    return baselines.make(controller, env, **options)


def _build_tuned(controller: str, env: ControlInterface) -> Policy:
    options_path, _ = tuned_paths(controller, _scenario_name(env))
    if not options_path.is_file():
        raise ValueError(
            f"no tuned options of {controller} for scenario {_scenario_name(env)!r}: {options_path}"
        )
    return _build(controller, options_path, env)


def _build_best(scenario: str | None, env: ControlInterface) -> Policy:
    best = best_of_family(scenario if scenario is not None else _scenario_name(env))
    return _build(best.controller, best.options_path, env)


def tuned_policy(spec: str) -> PolicyFactory | None:
    """The policy factory of a name of the forms in the module docstring; None for other names.

    Files are checked now; a name that depends on the scenario evaluated (``C:tuned``, ``best``)
    is resolved when the policy is built for an env.

    :raises ValueError: an unknown controller, a missing options file, a malformed file, or an
        unknown scenario or missing tuning records after ``best:``.
    :raises train.cli.MissingExtra: a name whose options are read from YAML, without PyYAML (of
        the ``rl`` extra); for ``best`` that is known only when the policy is built.
    """
    from baselines import CONTROLLERS
    from mecanum_gym.scenario.presets import PRESETS

    if spec == "best":
        return partial(_build_best, None)
    if ":" not in spec:
        return None
    head, tail = spec.split(":", 1)
    if head == "best":
        if tail not in PRESETS:
            raise ValueError(f"unknown scenario {tail!r} in {spec!r}; known: {sorted(PRESETS)}")
        if best_of_family(tail).options_path is not None:
            require_extra("rl", spec, ["yaml"])
        return partial(_build_best, tail)
    if head not in CONTROLLERS:
        return None
    if tail == "tuned":
        require_extra("rl", spec, ["yaml"])
        return partial(_build_tuned, head)
    read_options(tail)
    return partial(_build, head, tail)
