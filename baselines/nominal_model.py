"""The controllers' nominal wheel model over one control period, with the believed motor lag.

The nominal wheel dynamics of eqs. (10)-(11), ``M0 qddot + D0 qdot = u + w``, with ``M0`` and
``D0`` of :mod:`mecanum_gym.scenario.robot` (the same matrices the controllers' laws use) and a direct
wheel torque ``w`` (a disturbance estimate, the believed dry friction). With a believed lag
``tau > 0`` the motor torque ``u`` is a state, ``tau du/dt = u_c - u``, driven by the command
``u_c``; with ``tau = 0`` it is the command. Over a period the command and ``w`` are held (zero-order
hold), so the model is linear and its exact discretisation is one matrix exponential, taken once:

    (dq, qdot', u', U, dq_h, qdot_h) = T (qdot, u, u_c, w),

with ``dq`` the wheel angles turned during the period, ``U`` the mean motor torque over it,
``dq_h`` and ``qdot_h`` the angles turned and the speeds at its middle, and ``T`` (24 x 16) from
``expm([[A, B], [0, 0]] h)`` for ``h = dt`` and ``dt / 2``. The believed dry friction enters ``w`` as
``-F_c sign(qdot)`` at the start of the period (explicit; the plant's implicit step, which stops a
wheel exactly, is not modelled).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from baselines.batch import apply_matrix
from mecanum_gym.physics.layout import NUM_WHEELS
from mecanum_gym.scenario.robot import RobotParams, inertia_matrix

__all__ = ["Period", "WheelModel", "block", "blocks", "expm"]

#: Terms of the Taylor series of :func:`expm` after scaling the matrix's norm below 1/2.
_TAYLOR_TERMS = 18


def blocks(start: int, stop: int) -> slice:
    """The rows (or columns) of the wheel blocks ``start`` to ``stop - 1`` of a block matrix.

    Each block is ``NUM_WHEELS`` wide, one entry a wheel: ``blocks(1, 3)`` is ``slice(4, 12)``.
    """
    return slice(start * NUM_WHEELS, stop * NUM_WHEELS)


def block(index: int) -> slice:
    """The rows (or columns) of the wheel block ``index`` of a block matrix: ``blocks(index, index + 1)``."""
    return blocks(index, index + 1)


def expm(matrix: NDArray[np.float64]) -> NDArray[np.float64]:
    """The matrix exponential by scaling and squaring of its Taylor series.

    The matrix is scaled by ``2^-s`` until its infinity norm is at most 1/2, where 18 terms of the
    series are exact to rounding, and the result squared ``s`` times.

    :param matrix: a square matrix.
    """
    a = np.asarray(matrix, dtype=np.float64)
    norm = float(np.abs(a).sum(axis=1).max()) if a.size else 0.0
    squarings = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    a = a / 2.0**squarings
    term = np.eye(a.shape[0])
    result = term.copy()
    for k in range(1, _TAYLOR_TERMS + 1):
        term = term @ a / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


class Period(NamedTuple):
    """One control period of :class:`WheelModel`, each ``(B, 4)``.

    :ivar turned: the wheel angles turned over the period, rad.
    :ivar speeds: the wheel speeds at its end, rad/s.
    :ivar motor: the motor torque at its end, N m.
    :ivar mean_motor: the mean motor torque over it, N m.
    :ivar half_turned: the wheel angles turned over its first half, rad.
    :ivar half_speeds: the wheel speeds at its middle, rad/s.
    """

    turned: NDArray[np.float64]
    speeds: NDArray[np.float64]
    motor: NDArray[np.float64]
    mean_motor: NDArray[np.float64]
    half_turned: NDArray[np.float64]
    half_speeds: NDArray[np.float64]


class WheelModel:
    """The exact discretisation of the nominal wheel model over a control period, batched.

    :param robot: the nominal robot (``M0``, ``D0``).
    :param control_period: ``dt``, s.
    :param time_constant: the believed motor lag ``tau``, s (0: the motor torque is the command).
    :param coulomb_friction: the believed dry friction ``F_c`` of each wheel, N m.
    """

    def __init__(
        self,
        robot: RobotParams,
        control_period: float,
        time_constant: float = 0.0,
        coulomb_friction: float = 0.0,
    ) -> None:
        self.robot = robot
        self.dt = control_period
        self.time_constant = time_constant
        self.coulomb_friction = coulomb_friction
        self.inertia = inertia_matrix(robot)
        self.inverse_inertia = np.linalg.inv(self.inertia)
        self.damping = robot.friction
        # Continuous state (q, qdot, u, U dt), inputs (u_c, w): 4 + 2 wheel blocks of columns.
        eye, zero = np.eye(NUM_WHEELS), np.zeros((NUM_WHEELS, NUM_WHEELS))
        minv = self.inverse_inertia
        lag = time_constant > 0.0
        rate = 1.0 / time_constant if lag else 0.0
        a = np.block(
            [
                [zero, eye, zero, zero],
                [zero, -self.damping * minv, minv if lag else zero, zero],
                [zero, zero, -rate * eye, zero],
                [zero, zero, eye if lag else zero, zero],
            ]
        )
        b = np.block(
            [
                [zero, zero],
                [zero if lag else minv, minv],
                [rate * eye, zero],
                [zero if lag else eye, zero],
            ]
        )
        augmented = np.zeros((6 * NUM_WHEELS, 6 * NUM_WHEELS))
        augmented[blocks(0, 4), blocks(0, 4)] = a
        augmented[blocks(0, 4), blocks(4, 6)] = b
        # Output blocks (dq, qdot', u', U, dq_h, qdot_h), input blocks (qdot, u, u_c, w).
        transition = np.zeros((6 * NUM_WHEELS, 4 * NUM_WHEELS))
        for rows, h in ((blocks(0, 4), control_period), (blocks(4, 6), 0.5 * control_period)):
            phi = expm(augmented * h)
            # Outputs from the inputs (qdot, u, u_c, w); the angles and the impulse start at 0.
            out = np.concatenate((phi[blocks(0, 4), blocks(1, 3)], phi[blocks(0, 4), blocks(4, 6)]), axis=1)
            transition[rows] = out[: rows.stop - rows.start]
        transition[block(3)] /= control_period
        if not lag:
            transition[block(2)] = 0.0
            transition[block(2), block(2)] = eye  # the motor torque is the command
        #: ``T``: the outputs of :class:`Period` from the inputs ``(qdot, u, u_c, w)``, 24 x 16.
        self.transition = transition

    @property
    def lag(self) -> bool:
        """Whether the motor torque is a state (a believed lag ``tau > 0``)."""
        return self.time_constant > 0.0

    def dry_friction(self, speeds: NDArray[np.float64]) -> NDArray[np.float64]:
        """The believed dry-friction torque ``-F_c sign(qdot)``, ``(B, 4)``, N m."""
        if self.coulomb_friction == 0.0:
            return np.zeros_like(speeds)
        return -self.coulomb_friction * np.sign(speeds)

    def step(
        self,
        *,
        speeds: NDArray[np.float64],
        motor: NDArray[np.float64],
        command: NDArray[np.float64],
        torque: NDArray[np.float64],
    ) -> Period:
        """One control period of every row.

        :param speeds: ``qdot`` at the start, ``(B, 4)`` rad/s.
        :param motor: the motor torque at the start, ``(B, 4)`` N m (ignored without a lag).
        :param command: the command held over the period, ``(B, 4)`` N m.
        :param torque: the direct wheel torque ``w`` held over the period, ``(B, 4)`` N m (the
            believed dry friction is added here).
        """
        inputs = np.concatenate((speeds, motor, command, torque + self.dry_friction(speeds)), axis=-1)
        out = apply_matrix(self.transition, inputs)
        return Period(*(out[:, block(i)] for i in range(len(Period._fields))))
