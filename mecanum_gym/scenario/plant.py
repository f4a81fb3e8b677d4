"""The true plant of one episode as the row the compiled kernel reads, and the rates it must resolve.

:func:`encode_plant` turns the true robot (:mod:`mecanum_gym.scenario.robot`), the drawn actuator
(:mod:`mecanum_gym.scenario.actuator`) and sensors (:mod:`mecanum_gym.scenario.sensors`) of an
episode into its plant row (layout ``P_*`` of :mod:`mecanum_gym.physics.layout`);
:func:`encode_body` adds the body models' entries and :func:`encode_contact` the floor's
(:mod:`mecanum_gym.scenario.traction`). The kernel never sees a
:class:`~mecanum_gym.scenario.robot.RobotParams`. The decay rates below bound the step the
integrator can take. The equations are on the docs' page "Real-robot effects".
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.physics.layout import (
    DYNAMICS_PAPER,
    DYNAMICS_TRACTION,
    P_CONTACT_GAIN,
    P_CONTACT_GAIN_INV,
    P_COULOMB,
    P_DELAY_STEPS,
    P_DYNAMICS,
    P_ENCODER_COUNTS,
    P_FKIN,
    P_FRICTION,
    P_INERTIA,
    P_LATENCY_STEPS,
    P_LEVER,
    P_LOADS,
    P_MASS,
    P_MINV,
    P_MU,
    P_NO_LOAD_SPEED,
    P_RADIUS,
    P_RIGID_INV,
    P_SLIP_SCALE,
    P_TIME_CONSTANT,
    P_TORQUE_LIMIT,
    P_WHEEL_INERTIA,
    P_YAW_INERTIA,
    PLANT_COLS,
)
from mecanum_gym.scenario.actuator import Actuator
from mecanum_gym.scenario.robot import (
    RobotParams,
    forward_kinematics_matrix,
    inertia_matrix,
    inverse_kinematics_matrix,
)
from mecanum_gym.scenario.sensors import Sensors
from mecanum_gym.specs import Number

__all__ = [
    "encode_body",
    "encode_contact",
    "encode_plant",
    "friction_rate",
    "lag_rate",
    "least_inertia",
    "line_rate",
    "whole_periods",
]

#: Relative tolerance of "a whole number of control periods".
PERIOD_TOLERANCE = 1e-9


def whole_periods(value: Number, control_period: float, where: str) -> tuple[int, int]:
    """The smallest and largest number of control periods a delay (fixed or range) can be.

    :raises ValueError: a bound that is not a whole number of control periods.
    """
    bounds = value if isinstance(value, tuple) else (value, value)
    out = []
    for bound in bounds:
        periods = bound / control_period
        if abs(periods - round(periods)) > PERIOD_TOLERANCE * max(1.0, periods):
            raise ValueError(
                f"{where} must be a whole number of control periods ({control_period} s), got {bound!r} s"
            )
        out.append(round(periods))
    return out[0], out[1]


def encode_plant(
    robot: RobotParams, actuator: Actuator, sensors: Sensors, torque_limit: float, control_period: float
) -> NDArray[np.float64]:
    """The plant row of one episode under the paper's wheel dynamics.

    :param robot: the true robot.
    :param actuator: the drawn actuator (fixed values).
    :param sensors: the drawn sensors (fixed values).
    :param torque_limit: the stall torque of the torque-speed line, N m.
    :param control_period: s, to turn the delay and the latency into control periods.
    """
    row = np.zeros(PLANT_COLS)
    row[P_DYNAMICS] = DYNAMICS_PAPER
    inertia = inertia_matrix(robot)
    row[P_INERTIA : P_INERTIA + 16] = inertia.ravel()
    row[P_MINV : P_MINV + 16] = np.linalg.inv(inertia).ravel()
    row[P_FKIN : P_FKIN + 12] = forward_kinematics_matrix(robot).ravel()
    row[P_FRICTION] = robot.friction
    row[P_TORQUE_LIMIT] = torque_limit
    row[P_TIME_CONSTANT] = actuator.time_constant
    row[P_NO_LOAD_SPEED] = 0.0 if actuator.no_load_speed is None else actuator.no_load_speed
    row[P_COULOMB] = actuator.coulomb_friction
    row[P_DELAY_STEPS] = round(actuator.delay / control_period)  # type: ignore[operator]
    row[P_LATENCY_STEPS] = round(sensors.latency / control_period)  # type: ignore[operator]
    row[P_ENCODER_COUNTS] = 0.0 if sensors.encoder_counts is None else max(1, round(sensors.encoder_counts))  # type: ignore[arg-type]
    return row


def encode_body(
    robot: RobotParams,
    row: NDArray[np.float64],
    friction_coefficient: float = 0.0,
    slip_velocity_scale: float = 1.0,
    loads: NDArray[np.float64] | None = None,
) -> None:
    """Write the body models' part of the plant row ``row`` (``P_MASS`` to ``P_CONTACT_GAIN_INV``).

    For a ``traction`` row (``P_DYNAMICS`` already set) ``P_INERTIA`` becomes ``I_w I``: the dry
    friction acts on each wheel alone (:func:`~mecanum_gym.physics.actuator.coulomb_step`). The contact's
    entries are :func:`encode_contact`'s; the rest depends on the robot alone.

    :param robot: the true robot.
    :param row: the plant row.
    :param friction_coefficient: ``mu`` (``traction`` only).
    :param slip_velocity_scale: ``s_0``, m/s (``traction`` only).
    :param loads: normal loads of wheels 1 to 4, N (``traction`` only).
    """
    row[P_MASS] = robot.mass
    row[P_YAW_INERTIA] = robot.yaw_inertia
    row[P_WHEEL_INERTIA] = robot.wheel_inertia
    row[P_RADIUS] = robot.wheel_radius
    row[P_LEVER] = robot.lever
    encode_contact(row, friction_coefficient, slip_velocity_scale, loads)
    jac = inverse_kinematics_matrix(robot)
    body_mass = np.diag([robot.mass, robot.mass, robot.yaw_inertia])
    row[P_RIGID_INV : P_RIGID_INV + 9] = np.linalg.inv(body_mass + robot.wheel_inertia * jac.T @ jac).ravel()
    gain = jac @ np.linalg.inv(body_mass) @ jac.T + np.eye(4) / robot.wheel_inertia
    gain *= 0.5 * robot.wheel_radius**2
    row[P_CONTACT_GAIN : P_CONTACT_GAIN + 16] = gain.ravel()
    row[P_CONTACT_GAIN_INV : P_CONTACT_GAIN_INV + 16] = np.linalg.inv(gain).ravel()
    if row[P_DYNAMICS] == DYNAMICS_TRACTION:  # each wheel alone carries its dry friction
        row[P_INERTIA : P_INERTIA + 16] = (robot.wheel_inertia * np.eye(4)).ravel()


def encode_contact(
    row: NDArray[np.float64],
    friction_coefficient: float = 0.0,
    slip_velocity_scale: float = 1.0,
    loads: NDArray[np.float64] | None = None,
) -> None:
    """Write the contact's entries of the plant row ``row``: ``P_MU``, ``P_SLIP_SCALE``, ``P_LOADS``.

    :param row: the plant row.
    :param friction_coefficient: ``mu``.
    :param slip_velocity_scale: ``s_0``, m/s.
    :param loads: normal loads of wheels 1 to 4, N (None: 0).
    """
    row[P_MU] = friction_coefficient
    row[P_SLIP_SCALE] = slip_velocity_scale
    row[P_LOADS : P_LOADS + 4] = np.zeros(4) if loads is None else loads


def least_inertia(robot: RobotParams) -> float:
    """``min eig(M) = I_w``, in closed form.

    The rows of ``F`` are orthogonal, so ``M = m (Fx^T Fx + Fy^T Fy) + Iz Fw^T Fw + Iw I`` has the
    eigenvalue ``I_w`` on the wheel speeds ``(1, 1, -1, -1)``, which ``F`` maps to no motion of the
    body, and ``I_w`` plus a term >= 0 on the other three. It is also the inertia of a wheel that
    turns on its own (the slip model's wheels).
    """
    return robot.wheel_inertia


def friction_rate(robot: RobotParams) -> float:
    """The fastest decay rate of the wheel dynamics, ``max eig(M^-1 D) = D / min eig(M)``, 1/s.

    The same ``D / I_w`` for a wheel alone (:func:`least_inertia`).
    """
    return robot.friction / least_inertia(robot)


def line_rate(robot: RobotParams, actuator: Actuator, torque_limit: float) -> float:
    """The fastest decay the torque-speed line adds, ``torque_limit / (no_load_speed min eig(M))``, 1/s.

    On the line the torque falls by ``torque_limit / no_load_speed`` per rad/s of wheel speed, a
    damping like the viscous friction's; the smallest ``no_load_speed`` is the worst. The same for
    a wheel alone (:func:`least_inertia`).
    """
    if actuator.no_load_speed is None:
        return 0.0
    speed = actuator.no_load_speed
    low = speed[0] if isinstance(speed, tuple) else speed
    return torque_limit / (low * least_inertia(robot))


def lag_rate(actuator: Actuator) -> float:
    """The decay rate of the lag, ``1 / time_constant`` at its smallest non-zero value (0: none), 1/s."""
    tau = actuator.time_constant
    low = tau[0] if isinstance(tau, tuple) else tau
    if low == 0.0 and isinstance(tau, tuple) and tau[1] > 0.0:
        return math.inf  # draws come arbitrarily close to 0
    return 0.0 if low == 0.0 else 1.0 / low
