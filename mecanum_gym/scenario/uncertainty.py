"""Plant uncertainty: how the true robot differs from the nominal model the controllers know.

Each field is a factor on the nominal parameter, ``true = nominal * factor``: a number (a fixed
offset, e.g. ``mass: 1.5`` for a payload the model does not know) or ``[low, high]`` (drawn
uniformly at every reset).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cached_property
from typing import Any

import numpy as np

from mecanum_gym.scenario.robot import RobotParams
from mecanum_gym.specs import Checked, Number, checked, draw, make_from, number_or_range, plain_data

__all__ = ["ParameterUncertainty", "make_uncertainty"]

#: A factor is a finite number > 0 or a range of them (the friction's may be 0).
_FACTOR = number_or_range(above=0.0)


@dataclass(frozen=True)
class ParameterUncertainty(Checked):
    """Factors from the nominal to the true robot parameters (1.0: exactly known).

    :param mass: factor on the mass.
    :param yaw_inertia: factor on the body's yaw inertia.
    :param wheel_inertia: factor on the wheel inertia.
    :param friction: factor on the viscous wheel friction (0 allowed: no friction).
    :param wheel_radius: factor on the wheel radius (changes the kinematics too).
    """

    prefix = "uncertainty"

    mass: Number = checked(1.0, _FACTOR)
    yaw_inertia: Number = checked(1.0, _FACTOR)
    wheel_inertia: Number = checked(1.0, _FACTOR)
    friction: Number = checked(1.0, number_or_range())
    wheel_radius: Number = checked(1.0, _FACTOR)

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
        return plain_data(self)


def make_uncertainty(spec: Any) -> ParameterUncertainty:
    """From ``None`` (exact model), a mapping of factors or an instance.

    :raises ValueError: unknown field or invalid factor.
    """
    return make_from(ParameterUncertainty, spec, "uncertainty")
