"""The true plant of one episode as data: the real-robot effects and the row the compiled kernel reads.

Two plain-data objects describe what lies between the policy and the rigid robot; every number
may be given as ``[low, high]`` to draw it at every reset from the env's ``np_random``:

- :class:`Actuator`: the command's ``delay``, the first-order lag ``time_constant`` of the
  applied torque, the motor's torque-speed line (``no_load_speed``) and dry
  ``coulomb_friction`` on each wheel;
- :class:`Sensors`: the ``latency`` of the measured pose and wheel speeds and the wheel
  encoders' ``encoder_counts`` per revolution.

Their defaults are zero / None: the rigid robot of the paper. :func:`encode_plant` turns the true
robot and the drawn effects of an episode into its plant row (layout ``P_*`` of
:mod:`mecanum_gym.layout`); the kernel never sees a :class:`~mecanum_gym.robot.RobotParams`.
The equations are on the docs' page "Real-robot effects".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.layout import (
    DYNAMICS_PAPER,
    P_COULOMB,
    P_DELAY_STEPS,
    P_DYNAMICS,
    P_ENCODER_COUNTS,
    P_FKIN,
    P_FRICTION,
    P_INERTIA,
    P_LATENCY_STEPS,
    P_MINV,
    P_NO_LOAD_SPEED,
    P_TIME_CONSTANT,
    P_TORQUE_LIMIT,
    PLANT_COLS,
)
from mecanum_gym.robot import RobotParams, forward_kinematics_matrix, inertia_matrix
from mecanum_gym.specs import Range, check_fields, check_value, draw

__all__ = [
    "Actuator",
    "Sensors",
    "encode_plant",
    "friction_rate",
    "lag_rate",
    "least_inertia",
    "line_rate",
    "make_actuator",
    "make_sensors",
    "whole_periods",
]

Number = float | Range

#: Relative tolerance of "a whole number of control periods".
PERIOD_TOLERANCE = 1e-9

T = TypeVar("T", "Actuator", "Sensors")


def _check(obj: Any, where: str, optional: str) -> None:
    """Validate each field of ``obj``: a finite number >= 0 or a range; ``optional`` is None or > 0."""
    for f in fields(obj):
        value = getattr(obj, f.name)
        name = f"{where}.{f.name}"
        if value is None and f.name == optional:
            continue
        value = check_value(value, name)
        low, high = value if isinstance(value, tuple) else (value, value)
        if not math.isfinite(high):
            raise ValueError(f"{name} must be finite, got {getattr(obj, f.name)!r}")
        if f.name == optional and low <= 0.0:
            raise ValueError(f"{name} must be > 0, got {getattr(obj, f.name)!r}")
        object.__setattr__(obj, f.name, value)


def _sample(obj: T, rng: np.random.Generator) -> T:
    """A copy with every range drawn from ``rng``, in field order; ``obj`` itself if it has no range."""
    values = {f.name: getattr(obj, f.name) for f in fields(obj)}
    if not any(isinstance(v, tuple) for v in values.values()):
        return obj
    drawn: dict[str, Any] = {k: v if v is None else draw(v, rng) for k, v in values.items()}
    return type(obj)(**drawn)


def _to_dict(obj: Any) -> dict[str, Any]:
    return {f.name: (list(v) if isinstance(v := getattr(obj, f.name), tuple) else v) for f in fields(obj)}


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
        _check(self, "actuator", optional="no_load_speed")

    def sample(self, rng: np.random.Generator) -> Actuator:
        """The actuator of one episode, drawing the ranges from ``rng`` in field order."""
        return _sample(self, rng)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form."""
        return _to_dict(self)


@dataclass(frozen=True)
class Sensors:
    """How the measured pose and wheel speeds differ from the true ones, besides their noise.

    :param latency: s; the measured pose and wheel speeds in the observation are this old, a
        whole number of control periods (a drawn latency is rounded to the nearest one); the
        reference entries stay current. Before that much time has passed the first measurement
        is repeated.
    :param encoder_counts: counts per wheel revolution, or None for the exact wheel speed; the
        measured speed is then the counted angle change over the control period divided by the
        period (a drawn count is rounded to the nearest whole number).
    """

    latency: Number = 0.0
    encoder_counts: Number | None = None

    def __post_init__(self) -> None:
        _check(self, "sensors", optional="encoder_counts")

    def sample(self, rng: np.random.Generator) -> Sensors:
        """The sensors of one episode, drawing the ranges from ``rng`` in field order."""
        return _sample(self, rng)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form."""
        return _to_dict(self)


def _make(cls: type[T], spec: Any, where: str) -> T:
    if spec is None:
        return cls()
    if isinstance(spec, cls):
        return spec
    return cls(**check_fields(cls, spec, where))


def make_actuator(spec: Any) -> Actuator:
    """From None (an ideal actuator), a mapping of fields or an instance.

    :raises ValueError: unknown field or invalid value.
    """
    return _make(Actuator, spec, "actuator")


def make_sensors(spec: Any) -> Sensors:
    """From None (exact, current measurements), a mapping of fields or an instance.

    :raises ValueError: unknown field or invalid value.
    """
    return _make(Sensors, spec, "sensors")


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
