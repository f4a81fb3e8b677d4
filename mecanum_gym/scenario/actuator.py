"""The actuator's data: what lies between the commanded and the applied wheel torque.

:class:`Actuator` describes the command's ``delay``, the first-order lag ``time_constant`` of the
applied torque, the motor's torque-speed line (``no_load_speed``) and dry ``coulomb_friction`` on
each wheel; every number may be given as ``[low, high]`` to draw it at every reset from the env's
``np_random``. Its defaults (zero / None) are the ideal actuator of the paper. The compiled code
of the same effects is :mod:`mecanum_gym.physics.actuator`; :mod:`mecanum_gym.scenario.plant`
writes an episode's actuator into its plant row.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mecanum_gym.specs import Range, check_effect, make_from, plain_data, sample_ranges

__all__ = ["Actuator", "make_actuator"]

Number = float | Range


@dataclass(frozen=True)
class Actuator:
    """What lies between the commanded and the applied wheel torque (all zero / None: nothing).

    :param delay: s; the command reaches the motor this much later, a whole number of control
        periods (a drawn delay is rounded to the nearest one); before the first command arrives
        the motor gets zero torque.
    :param time_constant: s; first-order lag of the motor torque ``u`` behind the (delayed)
        command ``u_c``: ``time_constant * du/dt = u_c - u``, integrated with the plant.
    :param no_load_speed: rad/s, or None; the motor's torque-speed line: the torque available in
        the direction of rotation falls linearly from the torque limit at standstill to zero at
        this wheel speed; braking torque stays available up to the torque limit.
    :param coulomb_friction: N m; dry friction on each wheel, ``-coulomb_friction * sign(qdot)``
        while it turns, holding it at rest while the other torques on it stay below it.
    """

    delay: Number = 0.0
    time_constant: Number = 0.0
    no_load_speed: Number | None = None
    coulomb_friction: Number = 0.0

    def __post_init__(self) -> None:
        check_effect(self, "actuator", optional="no_load_speed")

    def sample(self, rng: np.random.Generator) -> Actuator:
        """The actuator of one episode, drawing the ranges from ``rng`` in field order."""
        return sample_ranges(self, rng)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form."""
        return plain_data(self)


def make_actuator(spec: Any) -> Actuator:
    """From None (an ideal actuator), a mapping of fields or an instance.

    :raises ValueError: unknown field or invalid value.
    """
    return make_from(Actuator, spec, "actuator")
