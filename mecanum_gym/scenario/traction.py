"""Traction-limited rollers: the contact between each Mecanum roller and the floor, as scenario data.

With a :class:`Traction` in the scenario, the body is its own planar rigid body (pose and body-frame
velocity ``v = (v_x, v_y, w_z)``) and each wheel its own rotational degree of freedom. The model is
that of Williams, Carter, Gallina and Rosati, "Dynamic model with slip for wheeled omnidirectional
robots", IEEE Trans. Robotics and Automation 18(3):285-293, 2002, written for the geometry of
``J`` (``shared/paper/NOTES.md``): wheel ``i`` touches the floor at ``(+-W, +-L)``, its free
roller carries no force across the roller's axis ``e_i`` and a force ``f_i e_i`` along it.

Slip velocity and contact force of wheel ``i`` (all four at once, ``J`` of eq. (5)):

    s = (R / sqrt2) (J v - qdot),            f_i = -mu N_i tanh(s_i / s_0),

``s_i`` being the velocity of the contact point along ``e_i`` minus the rim's. The friction curve is
a regularised Coulomb law: the force is bounded by ``mu N_i``, reaches 76 % of it at ``s = s_0`` and
96 % at ``2 s_0``, and near rest behaves as a viscous contact of damping ``mu N_i / s_0``. The
equations of motion are

    m (vdot_x - w_z v_y, vdot_y + w_z v_x) = (R / sqrt2) (J^T f)_{x, y},
    I_z wdot_z = (R / sqrt2) (J^T f)_w,
    I_w qddot = u - tau_d - D qdot - (R / sqrt2) f.

At ``mu -> inf`` (or ``s_0 -> 0``) the slip vanishes, ``qdot = J v``, and the equations become the
Newton-Euler rigid body ``(M_b + I_w J^T J) vdot + m w_z (-v_y, v_x, 0) = J^T (u - tau_d - D J v)``,
not the paper's model. The power of the contact forces is ``f . s = -sum mu N_i s_i tanh(s_i/s_0)
<= 0``: slip only dissipates.

Normal loads are the static shares of the weight ``m g``: with the centre of mass at body-frame
``(c_x, c_y)``, ``N_i = m g (1/4 + c_x a_i / (4 W^2) + c_y b_i / (4 L^2))`` for wheel ``i`` at
``(a_i, b_i)``, the least-norm solution of the three equilibrium equations (a rigid chassis on four
equal springs). The offset changes the loads only; mass and yaw inertia stay those of the robot's
parameters, about the geometric centre.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.scenario.robot import RobotParams
from mecanum_gym.specs import Checked, Number, check_fields, checked, draw, number_or_range, real, vector

__all__ = ["GRAVITY", "WHEEL_SIGNS", "Traction", "make_traction", "normal_loads"]

#: Standard gravity, m/s^2.
GRAVITY = 9.81

#: Signs of the contact points ``(a_i / W, b_i / L)`` of wheels 1 to 4 in the body frame.
WHEEL_SIGNS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])


def normal_loads(robot: RobotParams, com_offset: tuple[float, float] = (0.0, 0.0)) -> NDArray[np.float64]:
    """The static normal loads of wheels 1 to 4, N (see the module docstring).

    :param robot: the robot (mass and the wheels' positions).
    :param com_offset: the centre of mass in the body frame, ``(c_x, c_y)``, m.
    :raises ValueError: an offset that lifts a wheel (``|c_x| / W + |c_y| / L >= 1``).
    """
    cx, cy = com_offset
    if abs(cx) / robot.half_width + abs(cy) / robot.half_length >= 1.0:
        raise ValueError(
            f"traction.com_offset {tuple(com_offset)!r} lifts a wheel: it needs "
            f"|c_x| / W + |c_y| / L < 1 (W = {robot.half_width}, L = {robot.half_length})"
        )
    shares = 0.25 + 0.25 * (cx / robot.half_width) * WHEEL_SIGNS[:, 0]
    shares += 0.25 * (cy / robot.half_length) * WHEEL_SIGNS[:, 1]
    return robot.mass * GRAVITY * shares


@dataclass(frozen=True)
class Traction(Checked):
    """The floor's grip on the rollers. Any number may be ``[low, high]``, drawn at each reset.

    :param friction_coefficient: ``mu``, the bound of the force along a roller's axis over its
        normal load (0 allowed: an ice rink). The default, 0.6, is polyurethane rollers on
        sealed concrete.
    :param slip_velocity_scale: ``s_0`` of the friction curve, m/s (> 0): the slip at which the
        force reaches ``tanh(1) = 76 %`` of ``mu N``.
    :param com_offset: the centre of mass in the body frame ``(c_x, c_y)``, m; it sets the
        normal loads (fixed, not drawn).
    """

    prefix = "traction"

    friction_coefficient: Number = checked(0.6, number_or_range())
    slip_velocity_scale: Number = checked(0.02, number_or_range(above=0.0))
    com_offset: tuple[float, float] = checked((0.0, 0.0), vector(2, real()))

    def check(self, robot: RobotParams) -> None:
        """Check the offset against the robot's wheel base.

        :raises ValueError: an offset that lifts a wheel.
        """
        normal_loads(robot, self.com_offset)

    def draw(self, robot: RobotParams, rng: np.random.Generator) -> tuple[float, float, NDArray[np.float64]]:
        """``(mu, s_0, N)`` of one episode for the true ``robot``, drawing ranges in field order."""
        mu = draw(self.friction_coefficient, rng)
        scale = draw(self.slip_velocity_scale, rng)
        return mu, scale, normal_loads(robot, self.com_offset)


def make_traction(spec: Any) -> Traction | None:
    """From ``None`` (rollers that never slip), a mapping of fields or an instance.

    :raises ValueError: unknown field or invalid value.
    """
    if spec is None or isinstance(spec, Traction):
        return spec
    if isinstance(spec, Mapping):
        return Traction(**check_fields(Traction, spec, "traction"))
    raise ValueError(f"traction must be None, a mapping or Traction, got {spec!r}")
