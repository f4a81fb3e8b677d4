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

from mecanum_gym.specs import Number, Sampled, checked, make_from, number_or_range, optional

__all__ = ["Actuator", "make_actuator"]


@dataclass(frozen=True)
class Actuator(Sampled):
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

    prefix = "actuator"

    delay: Number = checked(0.0, number_or_range())
    time_constant: Number = checked(0.0, number_or_range())
    no_load_speed: Number | None = checked(None, optional(number_or_range(above=0.0)))
    coulomb_friction: Number = checked(0.0, number_or_range())


def make_actuator(spec: Any) -> Actuator:
    """From None (an ideal actuator), a mapping of fields or an instance.

    :raises ValueError: unknown field or invalid value.
    """
    return make_from(Actuator, spec, "actuator")
