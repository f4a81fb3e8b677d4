"""The four-Mecanum-wheel robot: parameters, kinematics and the inertia matrix.

Conventions (eqs. (5)-(7) of the paper):

- pose ``p = (x, y, phi)`` in the world frame, body velocity ``v = (vx, vy, w)`` in the robot frame,
  wheel speeds ``qdot = (w1, w2, w3, w4)``;
- inverse kinematics ``qdot = J v`` with ``J = (1/R) [[-1, 1, k], [1, 1, -k], [-1, 1, -k], [1, 1, k]]``
  and ``k = L + W``; forward kinematics ``v = F qdot`` with ``F J = I``;
- with every wheel turning forward the robot moves along its own ``+y``.

The inertia matrix is derived from the kinetic energy (7) through ``F``,
``M = m (Fx^T Fx + Fy^T Fy) + Iz Fw^T Fw + Iw I``. The matrix printed in the paper is the same
one with wheels 3 and 4 swapped (another wheel numbering than that of its eqs. (5)-(6)); this module
uses the one consistent with the kinematics.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mecanum_gym.specs import Checked, check_fields, checked, real

__all__ = [
    "RobotParams",
    "body_to_world",
    "forward_kinematics_matrix",
    "inertia_matrix",
    "inverse_kinematics_matrix",
    "kinetic_energy",
]


#: Every parameter is a finite number > 0 but the friction, which may be 0.
_POSITIVE = real(above=0.0)


@dataclass(frozen=True)
class RobotParams(Checked):
    """Physical parameters of the robot; the defaults are those of the paper's section 4.

    :param mass: total mass ``m`` of the robot, kg (the paper's "M0 = 98 kg").
    :param yaw_inertia: moment of inertia ``Iz`` of the body about the vertical axis, kg m^2.
    :param wheel_inertia: moment of inertia ``Iw`` of one wheel about its axle, kg m^2.
    :param friction: viscous friction ``D`` of each wheel, N m s/rad.
    :param wheel_radius: wheel radius ``R``, m.
    :param half_length: ``L``, distance from the centre to the wheel axles along the robot's y, m.
    :param half_width: ``W``, distance from the centre to the wheel planes along the robot's x, m.
    """

    prefix = "RobotParams"

    mass: float = checked(98.0, _POSITIVE)
    yaw_inertia: float = checked(4.1, _POSITIVE)
    wheel_inertia: float = checked(0.029, _POSITIVE)
    friction: float = checked(0.4, real(at_least=0.0))
    wheel_radius: float = checked(0.09, _POSITIVE)
    half_length: float = checked(0.52, _POSITIVE)
    half_width: float = checked(0.36, _POSITIVE)

    @property
    def lever(self) -> float:
        """``k = L + W``, the lever arm of a wheel's rolling direction about the centre, m."""
        return self.half_length + self.half_width

    def replace(self, **changes: float) -> RobotParams:
        """Return a copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **check_fields(RobotParams, changes, "robot", noun="parameter"))


def inverse_kinematics_matrix(params: RobotParams) -> NDArray[np.float64]:
    """``J`` (4 x 3) of eq. (5): wheel speeds from the body velocity, ``qdot = J v``."""
    k = params.lever
    return (
        np.array([[-1.0, 1.0, k], [1.0, 1.0, -k], [-1.0, 1.0, -k], [1.0, 1.0, k]], dtype=np.float64)
        / params.wheel_radius
    )


def forward_kinematics_matrix(params: RobotParams) -> NDArray[np.float64]:
    """``F`` (3 x 4) of eq. (6): body velocity from the wheel speeds, ``v = F qdot``."""
    c = 1.0 / params.lever
    return (params.wheel_radius / 4.0) * np.array(
        [[-1.0, 1.0, -1.0, 1.0], [1.0, 1.0, 1.0, 1.0], [c, -c, -c, c]], dtype=np.float64
    )


def inertia_matrix(params: RobotParams) -> NDArray[np.float64]:
    """The 4 x 4 wheel-space inertia matrix ``M`` derived from the kinetic energy (7).

    ``M = m (Fx^T Fx + Fy^T Fy) + Iz Fw^T Fw + Iw I`` where ``Fx, Fy, Fw`` are the rows of ``F``.
    In closed form, with ``A = m R^2 / 8``, ``B = Iz R^2 / (16 k^2)``, ``C = A + B + Iw`` and
    ``D' = A - B``, ``M = [[C, -B, D', B], [-B, C, B, D'], [D', B, C, -B], [B, D', -B, C]]``.
    """
    f = forward_kinematics_matrix(params)
    fx, fy, fw = f[0:1], f[1:2], f[2:3]
    return (
        params.mass * (fx.T @ fx + fy.T @ fy)
        + params.yaw_inertia * (fw.T @ fw)
        + params.wheel_inertia * np.eye(4)
    )


def kinetic_energy(params: RobotParams, wheel_speeds: ArrayLike) -> NDArray[np.float64]:
    """Kinetic energy of eq. (7), ``m (vx^2 + vy^2) / 2 + Iz w^2 / 2 + Iw sum(qdot_i^2) / 2``, J.

    Computed from the body velocity, independently of :func:`inertia_matrix`.

    :param params: the robot.
    :param wheel_speeds: wheel speeds, shape ``(..., 4)``, rad/s.
    :return: the energy, shape ``(...)``.
    """
    qdot = np.asarray(wheel_speeds, dtype=np.float64)
    v = qdot @ forward_kinematics_matrix(params).T
    return 0.5 * (
        params.mass * (v[..., 0] ** 2 + v[..., 1] ** 2)
        + params.yaw_inertia * v[..., 2] ** 2
        + params.wheel_inertia * np.sum(qdot**2, axis=-1)
    )


def body_to_world(phi: ArrayLike) -> NDArray[np.float64]:
    """``Rot(phi)`` (shape ``(..., 3, 3)``): world rates from body rates, ``pdot = Rot(phi) v``.

    It rotates ``(vx, vy)`` by ``phi`` and leaves ``w`` alone; its transpose maps a world-frame
    command into the robot frame.
    """
    phi = np.asarray(phi, dtype=np.float64)
    c, s = np.cos(phi), np.sin(phi)
    rot = np.zeros((*phi.shape, 3, 3))
    rot[..., 0, 0] = c
    rot[..., 0, 1] = -s
    rot[..., 1, 0] = s
    rot[..., 1, 1] = c
    rot[..., 2, 2] = 1.0
    return rot
