"""Plant uncertainty: how the true robot differs from the nominal model the controllers know.

Each field is a factor on the nominal parameter, ``true = nominal * factor``: a number (a fixed
offset, e.g. ``mass: 1.5`` for a payload the model does not know) or ``[low, high]`` (drawn
uniformly at every reset).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from functools import cached_property
from typing import Any

import numpy as np

from mecanum_gym.scenario.robot import RobotParams
from mecanum_gym.specs import Range, check_fields, check_value, draw

__all__ = ["ParameterUncertainty", "make_uncertainty"]

Factor = float | Range


@dataclass(frozen=True)
class ParameterUncertainty:
    """Factors from the nominal to the true robot parameters (1.0: exactly known).

    :param mass: factor on the mass.
    :param yaw_inertia: factor on the body's yaw inertia.
    :param wheel_inertia: factor on the wheel inertia.
    :param friction: factor on the viscous wheel friction (0 allowed: no friction).
    :param wheel_radius: factor on the wheel radius (changes the kinematics too).
    """

    mass: Factor = 1.0
    yaw_inertia: Factor = 1.0
    wheel_inertia: Factor = 1.0
    friction: Factor = 1.0
    wheel_radius: Factor = 1.0

    def __post_init__(self) -> None:
        for field in fields(self):
            value = check_value(getattr(self, field.name), f"uncertainty.{field.name}")
            low = value[0] if isinstance(value, tuple) else value
            if field.name != "friction" and low <= 0.0:
                raise ValueError(f"uncertainty.{field.name} must be > 0, got {value!r}")
            object.__setattr__(self, field.name, value)

    @cached_property
    def exact(self) -> bool:
        """Every factor is exactly 1.0: the true robot is the nominal one."""
        return all(getattr(self, f.name) == 1.0 for f in fields(self))

    def sample(self, nominal: RobotParams, rng: np.random.Generator) -> RobotParams:
        """The true parameters of one episode, drawing the ranges from ``rng`` in field order.

        With every factor exactly 1.0 (nothing drawn) it is ``nominal`` itself.
        """
        if self.exact:
            return nominal
        return nominal.replace(
            **{f.name: getattr(nominal, f.name) * draw(getattr(self, f.name), rng) for f in fields(self)}
        )

    def corners(self, nominal: RobotParams) -> list[RobotParams]:
        """The true robots at every corner of the uncertainty box (for worst-case checks)."""
        robots = [nominal]
        for field in fields(self):
            value = getattr(self, field.name)
            factors = value if isinstance(value, tuple) else (value,)
            robots = [
                robot.replace(**{field.name: getattr(nominal, field.name) * factor})
                for robot in robots
                for factor in factors
            ]
        return robots

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


def make_uncertainty(spec: Any) -> ParameterUncertainty:
    """From ``None`` (exact model), a mapping of factors or an instance.

    :raises ValueError: unknown field or invalid factor.
    """
    if spec is None:
        return ParameterUncertainty()
    if isinstance(spec, ParameterUncertainty):
        return spec
    return ParameterUncertainty(**check_fields(ParameterUncertainty, spec, "uncertainty"))
