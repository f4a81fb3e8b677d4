"""The shared checks of plain data: a real number that is not a bool, and known fields."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import baselines
from agents.residual import ResidualSpec
from mecanum_gym.envs.simulator import SimulationConfig
from mecanum_gym.scenario.presets import make_scenario
from mecanum_gym.scenario.robot import RobotParams
from mecanum_gym.specs import check_fields, check_real


@pytest.mark.parametrize("value", [3, 2.5, np.float32(1.5), np.int64(-4), -0.0])
def test_real_numbers_come_back_as_floats(value: Any) -> None:
    out = check_real(value, "x")
    assert type(out) is float and out == float(value)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (True, "x must be a real number, got True"),
        (np.bool_(False), "x must be a real number"),
        ("1.0", "x must be a real number"),
        (None, "x must be a real number"),
        (1j, "x must be a real number"),
        ([1.0], "x must be a real number"),
        (math.nan, "x must be finite, got nan"),
        (math.inf, "x must be finite, got inf"),
        (-np.inf, "x must be finite"),
    ],
)
def test_what_is_not_a_finite_real_number_is_named(value: Any, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        check_real(value, "x")


def test_infinity_may_be_allowed_but_never_nan() -> None:
    assert check_real(math.inf, "x", finite=False) == math.inf
    with pytest.raises(ValueError, match="x must be a number, not NaN"):
        check_real(math.nan, "x", finite=False)


def test_known_fields_from_a_dataclass_or_names() -> None:
    assert check_fields(RobotParams, {"mass": 1.0}, "robot") == {"mass": 1.0}
    assert check_fields(["a", "b"], {"b": 2}, "thing", noun="key") == {"b": 2}
    with pytest.raises(ValueError, match=r"unknown thing key\(s\) \['c'\]; known: \['a', 'b'\]"):
        check_fields(("a", "b"), {"c": 1}, "thing", noun="key")
    with pytest.raises(ValueError, match="thing must be a mapping"):
        check_fields(("a",), [("a", 1)], "thing")


CALLERS: dict[str, tuple[Callable[[Any], object], str]] = {
    "robot": (lambda v: RobotParams(mass=v), "RobotParams.mass"),
    "config": (lambda v: SimulationConfig(error_bound=v), "error_bound"),
    "scenario start": (
        lambda v: make_scenario("paper", initial_offset=(0.0, v, 0.0)),
        r"initial_offset\[1\]",
    ),
    "controller option": (lambda v: baselines.check_options("pid", {"kp": v}), "option 'kp'"),
    "residual scale": (lambda v: ResidualSpec(scale=v), r"residual\.scale"),
}


@pytest.mark.parametrize("caller", CALLERS)
@pytest.mark.parametrize(("value", "problem"), [(True, "a real number"), (math.inf, "finite")])
def test_every_number_of_the_project_is_checked_the_same_way(caller: str, value: Any, problem: str) -> None:
    build, where = CALLERS[caller]
    with pytest.raises(ValueError, match=f"{where} must be {problem}"):
        build(value)
