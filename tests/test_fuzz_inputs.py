"""Malformed values anywhere a user gives one: a ``ValueError`` naming the field, before any compute.

Property-based (hypothesis) over every field of every scenario part (the scenario itself, the robot,
its uncertainty, the sensor noise, each trajectory and disturbance, and the effects: actuator,
sensors, traction), every simulation-config field, every controller option and every
training-config key. Each malformed value (NaN, an infinity, a number beyond float range, a
negative count, a bool for a number or a number for a bool, a wrong type, a range that is not
``[low, high]``) must be refused with a ``ValueError`` whose message names the field: never
accepted, never another exception (``TypeError``, ``OverflowError``, numba's ``SystemError``).
The training command must refuse a bad config with its one-line error and leave no files.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import fields
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import baselines
from agents.residual import ResidualSpec
from agents.training_reward import TrackingReward
from mecanum_gym.envs.env import MecanumTrackEnv
from mecanum_gym.envs.simulator import SimulationConfig
from mecanum_gym.scenario.actuator import Actuator
from mecanum_gym.scenario.disturbances import DISTURBANCES
from mecanum_gym.scenario.robot import RobotParams
from mecanum_gym.scenario.scenarios import Scenario
from mecanum_gym.scenario.sensors import SensorNoise, Sensors
from mecanum_gym.scenario.traction import Traction
from mecanum_gym.scenario.trajectories import TRAJECTORIES
from mecanum_gym.scenario.uncertainty import ParameterUncertainty
from train.train import CheckpointConfig, EvaluationConfig, TrainConfig
from train.train import main as train_main

#: A few examples of each case (every case is a test of its own), no deadline, nothing written to disk.
FAST = settings(
    max_examples=12, deadline=None, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)

#: Never a number: what a YAML file or a caller could put where a number belongs.
NOT_NUMBERS = st.sampled_from(["1.0", "fast", None, {}, {"low": 0.0}, b"1", object(), True, False])
#: Numbers that are no finite float: NaN, the infinities, an int beyond the float range.
NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf, 10**400, -(10**400)])
#: Sequences that are not a ``[low, high]`` range.
BAD_RANGES = st.sampled_from(
    [[], [1.0], [1.0, 2.0, 3.0], [2.0, 1.0], [0.0, math.nan], ["a", "b"], [[0.0, 1.0]]]
)


def bad_values(annotation: str, name: str) -> st.SearchStrategy[Any]:
    """Values malformed for any field of this annotation (the fields' own bounds aside)."""
    may_be_infinite = name == "end"  # a disturbance's window may last to the end of the episode
    non_finite = NON_FINITE.filter(lambda v: not (may_be_infinite and isinstance(v, float) and v > 0))
    if annotation in ("float", "Number", "Number | None"):
        ranges = BAD_RANGES if annotation.startswith("Number") else st.sampled_from([[1.0], [1.0, 2.0]])
        nones = NOT_NUMBERS.filter(lambda v: v is not None) if annotation.endswith("None") else NOT_NUMBERS
        return st.one_of(nones, non_finite, ranges)
    if annotation == "int":
        return st.one_of(
            st.sampled_from([1.5, 2.0, "3", None, True, math.nan, [1]]),
            st.integers(2**63, 2**70),
            st.integers(-50, -1),
        )
    if annotation == "bool":
        return st.sampled_from([0, 1, 1.0, "true", "yes", None, [True]])
    if annotation.startswith("tuple[float"):
        return st.one_of(NOT_NUMBERS, st.sampled_from([[], [0.0], [0.0] * 5, [math.nan] * 3, [math.inf] * 3]))
    if annotation in ("str", "Sequence[int] | str"):
        return st.sampled_from([3, None, True, 2.5, b"paper", ["paper"]])
    raise AssertionError(f"no malformed values for a field of type {annotation}")


def checked_fields(cls: type) -> list[tuple[str, str]]:
    """``(name, annotation)`` of each field of a checked dataclass that holds plain data."""
    plain = ("float", "int", "bool", "str", "Number", "Number | None", "Sequence[int] | str")
    return [
        (f.name, str(f.type))
        for f in fields(cls)
        if "check" in f.metadata and (str(f.type) in plain or str(f.type).startswith("tuple[float"))
    ]


def env_cases() -> Iterator[tuple[str, str, str, Callable[[Any], object]]]:
    """``(id, annotation, name in the message, build)``: every plain-data field an env takes."""
    for cls in (Scenario, SimulationConfig):
        for name, annotation in checked_fields(cls):
            yield name, annotation, name, lambda v, n=name: MecanumTrackEnv(**{n: v})
    parts = {
        "robot": RobotParams,
        "uncertainty": ParameterUncertainty,
        "sensor_noise": SensorNoise,
        "actuator": Actuator,
        "sensors": Sensors,
        "traction": Traction,
    }
    for part, cls in parts.items():
        for name, annotation in checked_fields(cls):
            where = f"{cls.prefix}.{name}"  # type: ignore[attr-defined]
            yield where, annotation, where, lambda v, p=part, n=name: MecanumTrackEnv(**{p: {n: v}})
    for kind, cls in TRAJECTORIES.items():
        for name, annotation in checked_fields(cls):
            yield (f"trajectory {kind}.{name}", annotation, f"{kind}.{name}",
                   lambda v, k=kind, n=name: MecanumTrackEnv(trajectory={"name": k, n: v}))  # fmt: skip
    for kind, cls in DISTURBANCES.items():
        for name, annotation in checked_fields(cls):
            yield (f"disturbance {kind}.{name}", annotation, f"{kind}.{name}",
                   lambda v, k=kind, n=name: MecanumTrackEnv(disturbances=[{"name": k, n: v}]))  # fmt: skip


ENV_CASES = {case[0]: case[1:] for case in env_cases()}


def test_the_cases_cover_every_part_of_a_scenario() -> None:
    assert len(ENV_CASES) > 80
    needed = (
        "torque_limit",
        "physics_substeps",
        "actuator.delay",
        "sensors.encoder_counts",
        "traction.com_offset",
    )
    assert set(needed) <= set(ENV_CASES)
    assert {"trajectory random.max_angular_speed", "disturbance step.wheels"} <= set(ENV_CASES)


def assert_refused(build: Callable[[Any], object], value: Any, where: str) -> None:
    """``build(value)`` raises ``ValueError`` naming ``where`` (and nothing else)."""
    try:
        build(value)
    except ValueError as error:
        assert where in str(error), f"{value!r}: {error}"
    else:
        raise AssertionError(f"{where}={value!r} was accepted")


@pytest.mark.parametrize("case", sorted(ENV_CASES))
@FAST
@given(data=st.data())
def test_a_malformed_env_argument_is_refused_naming_it(case: str, data: st.DataObject) -> None:
    annotation, where, build = ENV_CASES[case]
    value = data.draw(bad_values(annotation, where.rsplit(".", 1)[-1]), label=where)
    assert_refused(build, value, where)


NUMBER_CASES = sorted(
    case for case, (annotation, _, _) in ENV_CASES.items() if annotation in ("float", "Number")
)
#: The number fields that may be negative: positions, phases, rates of a trajectory, and the sign
#: and frequency of a disturbance torque.
SIGNED = {
    *(f"trajectory {kind}.{name}" for kind in TRAJECTORIES for name in
      ("center_x", "center_y", "phase", "heading", "heading_rate", "angular_speed", "x0", "y0", "vx", "vy")),
    *(f"disturbance {kind}.{name}" for kind in DISTURBANCES
      for name in ("amplitude", "angular_frequency", "phase")),
}  # fmt: skip


@pytest.mark.parametrize("case", NUMBER_CASES)
@FAST
@given(value=st.floats(max_value=-1e-300, allow_infinity=False))
def test_a_negative_number_is_refused_but_where_the_field_is_signed(case: str, value: float) -> None:
    _, where, build = ENV_CASES[case]
    if case in SIGNED:
        build(value)  # accepted
    else:
        assert_refused(build, value, where)


#: ``(controller, option, default)`` of every option of every controller.
CONTROLLER_CASES = sorted(
    (controller, name, default)
    for controller in baselines.CONTROLLERS
    for name, default in baselines.check_options(controller, {}).items()
)


def option_annotation(default: Any) -> str:
    """The kind of an option from its default."""
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "int"
    if isinstance(default, str):
        return "str"
    return "Number | None" if default is None else "float"


@pytest.mark.parametrize("case", CONTROLLER_CASES, ids=lambda case: f"{case[0]}.{case[1]}")
@FAST
@given(data=st.data())
def test_a_malformed_controller_option_is_refused_naming_it(
    case: tuple[str, str, Any], data: st.DataObject
) -> None:
    controller, name, default = case
    annotation = option_annotation(default)
    value = data.draw(bad_values(annotation, name))
    assert_refused(lambda v: baselines.check_options(controller, {name: v}), value, f"option {name!r}")


def config_cases() -> Iterator[tuple[str, str, Callable[[Any], dict[str, Any]]]]:
    """``(name in the message, annotation, config values with the field set)``: every training-config key."""
    base = {"name": "fuzz", "algorithm": "ppo", "timesteps": 100, "residual": {}, "training_reward": {}}
    for name, annotation in checked_fields(TrainConfig):
        yield name, annotation, lambda v, n=name: {**base, n: v}
    for key, cls in (("evaluation", EvaluationConfig), ("checkpoint", CheckpointConfig),
                     ("residual", ResidualSpec), ("training_reward", TrackingReward)):  # fmt: skip
        for name, annotation in checked_fields(cls):
            yield f"{key}.{name}", annotation, lambda v, k=key, n=name: {**base, k: {n: v}}


CONFIG_CASES = {case[0]: case[1:] for case in config_cases()}


@pytest.mark.parametrize("case", sorted(CONFIG_CASES))
@FAST
@given(data=st.data())
def test_a_malformed_training_config_key_stops_the_command_and_leaves_no_files(
    case: str,
    data: st.DataObject,
    tmp_path_factory: pytest.TempPathFactory,
    capsys: pytest.CaptureFixture[str],
) -> None:
    annotation, values = CONFIG_CASES[case]
    value = data.draw(bad_values(annotation, case.rsplit(".", 1)[-1]).filter(_representable))
    folder = tmp_path_factory.mktemp("config")
    path = folder / "config.yaml"
    path.write_text(yaml.safe_dump(values(value)))
    out = folder / "run"
    capsys.readouterr()
    assert train_main(["--config", str(path), "--out", str(out), "--no-progress-bar"]) == 2
    error = capsys.readouterr().err
    assert error.startswith("mecanum-train: error: ") and case in error, error
    assert sorted(p.name for p in folder.iterdir()) == ["config.yaml"]


def _representable(value: Any) -> bool:
    """Whether YAML can write ``value`` (plain data, not an arbitrary object)."""
    try:
        yaml.safe_dump(value)
    except yaml.representer.RepresenterError:
        return False
    return True


CHECKED = (
    Scenario, SimulationConfig, RobotParams, ParameterUncertainty, SensorNoise, Actuator, Sensors, Traction,
    *TRAJECTORIES.values(), *DISTURBANCES.values(),
    TrainConfig, EvaluationConfig, CheckpointConfig, ResidualSpec, TrackingReward,
)  # fmt: skip


@pytest.mark.parametrize("cls", CHECKED, ids=lambda cls: cls.__name__)
def test_every_field_is_checked(cls: type) -> None:
    """What the fuzz covers is what the classes declare: no field escapes its check."""
    for f in fields(cls):
        assert "check" in f.metadata, f"{cls.__name__}.{f.name} has no check"


def test_the_base_of_the_config_cases_is_valid() -> None:
    """So that only the fuzzed key can be refused."""
    TrainConfig.from_dict(CONFIG_CASES["timesteps"][1](100))
