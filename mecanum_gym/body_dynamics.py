"""Compiled body models beside the paper's: the Newton-Euler rigid body and the slip model.

Both are update functions of the shape of :mod:`mecanum_gym.dynamics`, ``f(t, x, u, plant, out)``
(layouts ``S_*``, ``U_*``, ``P_*`` of :mod:`mecanum_gym.layout`), called after the actuator's part
has written the motor torques to ``out[S_IMPULSE:]``. The net wheel torque is that motor torque
minus the disturbance plus the dry friction of the inputs.

``newton_euler``: the body on rollers that never slip. Three degrees of freedom, wheel speeds
``qdot = J v``, the body-frame velocity-product terms, the wheels' inertia and friction reflected
through ``J``:

    (M_b + I_w J^T J) vdot + m w_z (-v_y, v_x, 0) = J^T (u - tau_d - D J v),   M_b = diag(m, m, I_z).

The wheel speeds are integrated as ``J vdot``, so that they stay ``J v``.

``traction``: the body and four free wheels, coupled by the contact forces along the roller axes
(:mod:`mecanum_gym.traction` has the equations and the friction curve). The contact is stiff
(``mu N / s_0`` over the reflected inertia is 10^3-10^5 1/s against a control period of 10 ms),
so it is integrated by ROS2, the two-stage, second-order, L-stable Rosenbrock W-method of Verwer,
Spee, Blom and Hundsdorfer (SIAM J. Sci. Comput. 20(4), 1999):

    (I - g h A) k1 = f(t, y),   (I - g h A) k2 = f(t + h, y + h k1) - 2 k1,
    y+ = y + h (3 k1 + k2) / 2,   g = 1 + 1/sqrt2,

with an adaptive step (:func:`mecanum_gym.integrator.ros2_step`). As a W-method it keeps order
2 with any matrix ``A``; here ``A`` is the exact Jacobian of the contact forces only (``B G P``:
slip ``s = P y``, ``df/ds = G`` diagonal, ``B`` how the forces move body and wheels); the rest
(viscous friction, actuator lag, velocity-product terms, pose) is explicit, as in Heun's method.
``A`` has rank 4, so ``(I - g h A)`` is inverted by the Woodbury identity with one 4 x 4 solve of
``I - g h K0 G``, ``K0 = P B = (R^2 / 2) (J M_b^-1 J^T + I / I_w)`` fixed per robot.

Every model writes the rate of ``S_GROUND_IMPULSE``, the ground's force along each roller axis:
the contact law under ``traction``, the wheel balance ``I_w qddot = u - tau_d - D qdot - (R /
sqrt2) f`` under the rigid models.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.jit import njit
from mecanum_gym.layout import (
    P_CONTACT_GAIN,
    P_FRICTION,
    P_LEVER,
    P_LOADS,
    P_MASS,
    P_MU,
    P_RADIUS,
    P_RIGID_INV,
    P_SLIP_SCALE,
    P_WHEEL_INERTIA,
    P_YAW_INERTIA,
    S_BODY_VELOCITY,
    S_GROUND_IMPULSE,
    S_IMPULSE,
    S_PHI,
    S_WHEEL_SPEED,
    S_X,
    S_Y,
    U_DISTURBANCE,
    U_DRY_FRICTION,
)
from mecanum_gym.robot import RobotParams, inverse_kinematics_matrix

__all__ = [
    "ROS2_GAMMA",
    "encode_body",
    "factor_contact",
    "ground_force_of_wheels",
    "newton_euler_derivative",
    "slip_velocity",
    "solve_contact",
    "traction_derivative",
]

_SQRT1_2 = 1.0 / math.sqrt(2.0)
#: ``g`` of ROS2.
ROS2_GAMMA = 1.0 + _SQRT1_2
_V = S_BODY_VELOCITY
_W = S_WHEEL_SPEED

_jit = njit(fastmath=False, nogil=True)


def encode_body(
    robot: RobotParams,
    row: NDArray[np.float64],
    friction_coefficient: float = 0.0,
    slip_velocity_scale: float = 1.0,
    loads: NDArray[np.float64] | None = None,
) -> None:
    """Write the body models' part of the plant row ``row`` (``P_MASS`` to ``P_CONTACT_GAIN``).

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
    row[P_MU] = friction_coefficient
    row[P_SLIP_SCALE] = slip_velocity_scale
    row[P_LOADS : P_LOADS + 4] = np.zeros(4) if loads is None else loads
    jac = inverse_kinematics_matrix(robot)
    body_mass = np.diag([robot.mass, robot.mass, robot.yaw_inertia])
    row[P_RIGID_INV : P_RIGID_INV + 9] = np.linalg.inv(body_mass + robot.wheel_inertia * jac.T @ jac).ravel()
    gain = jac @ np.linalg.inv(body_mass) @ jac.T + np.eye(4) / robot.wheel_inertia
    row[P_CONTACT_GAIN : P_CONTACT_GAIN + 16] = (0.5 * robot.wheel_radius**2 * gain).ravel()


@_jit
def _net_torque(j: int, u: np.ndarray, out: np.ndarray) -> float:
    """Wheel ``j``'s motor torque (already in ``out[S_IMPULSE:]``) minus disturbance plus dry friction."""
    return out[S_IMPULSE + j] - u[U_DISTURBANCE + j] + u[U_DRY_FRICTION + j]


@_jit
def slip_velocity(x: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """``out = (R / sqrt2) (J v - qdot)``: each contact point's velocity along its roller axis, m/s."""
    vx, vy, kw = x[_V], x[_V + 1], plant[P_LEVER] * x[_V + 2]
    out[0] = _SQRT1_2 * (-vx + vy + kw) - plant[P_RADIUS] * _SQRT1_2 * x[_W]
    out[1] = _SQRT1_2 * (vx + vy - kw) - plant[P_RADIUS] * _SQRT1_2 * x[_W + 1]
    out[2] = _SQRT1_2 * (-vx + vy - kw) - plant[P_RADIUS] * _SQRT1_2 * x[_W + 2]
    out[3] = _SQRT1_2 * (vx + vy + kw) - plant[P_RADIUS] * _SQRT1_2 * x[_W + 3]


@_jit
def _pose_rates(x: np.ndarray, out: np.ndarray) -> None:
    """``out[pose] = Rot(phi) v``."""
    c, sn = math.cos(x[S_PHI]), math.sin(x[S_PHI])
    out[S_X] = c * x[_V] - sn * x[_V + 1]
    out[S_Y] = sn * x[_V] + c * x[_V + 1]
    out[S_PHI] = x[_V + 2]


@_jit
def ground_force_of_wheels(x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """``out[S_GROUND_IMPULSE:] = (sqrt2 / R) (u - tau_d - D qdot - I_w qddot)`` of rigid rollers."""
    arm = math.sqrt(2.0) / plant[P_RADIUS]
    d, iw = plant[P_FRICTION], plant[P_WHEEL_INERTIA]
    for j in range(4):
        out[S_GROUND_IMPULSE + j] = arm * (_net_torque(j, u, out) - d * x[_W + j] - iw * out[_W + j])


@_jit
def newton_euler_derivative(
    t: float, x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray
) -> None:
    """The rigid body on no-slip rollers: the rates of the body velocity, wheel speeds and pose."""
    vx, vy, w = x[_V], x[_V + 1], x[_V + 2]
    m, d, k = plant[P_MASS], plant[P_FRICTION], plant[P_LEVER]
    inv_r = 1.0 / plant[P_RADIUS]
    kw = k * w
    # the wheels' net torques u - tau_d - D J v, J^T of them, minus the velocity products
    t1 = _net_torque(0, u, out) - d * (-vx + vy + kw) * inv_r
    t2 = _net_torque(1, u, out) - d * (vx + vy - kw) * inv_r
    t3 = _net_torque(2, u, out) - d * (-vx + vy - kw) * inv_r
    t4 = _net_torque(3, u, out) - d * (vx + vy + kw) * inv_r
    gx = (-t1 + t2 - t3 + t4) * inv_r + m * w * vy
    gy = (t1 + t2 + t3 + t4) * inv_r - m * w * vx
    gw = (t1 - t2 - t3 + t4) * k * inv_r
    i = P_RIGID_INV
    ax = plant[i] * gx + plant[i + 1] * gy + plant[i + 2] * gw
    ay = plant[i + 3] * gx + plant[i + 4] * gy + plant[i + 5] * gw
    aw = plant[i + 6] * gx + plant[i + 7] * gy + plant[i + 8] * gw
    out[_V], out[_V + 1], out[_V + 2] = ax, ay, aw
    kaw = k * aw
    out[_W] = (-ax + ay + kaw) * inv_r
    out[_W + 1] = (ax + ay - kaw) * inv_r
    out[_W + 2] = (-ax + ay - kaw) * inv_r
    out[_W + 3] = (ax + ay + kaw) * inv_r
    _pose_rates(x, out)
    ground_force_of_wheels(x, u, plant, out)


@_jit
def _add_contact_response(force: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """``out += B force``: the accelerations that roller-axis forces ``force`` give body and wheels."""
    f1, f2, f3, f4 = force[0], force[1], force[2], force[3]
    out[_V] += _SQRT1_2 * (-f1 + f2 - f3 + f4) / plant[P_MASS]
    out[_V + 1] += _SQRT1_2 * (f1 + f2 + f3 + f4) / plant[P_MASS]
    out[_V + 2] += _SQRT1_2 * plant[P_LEVER] * (f1 - f2 - f3 + f4) / plant[P_YAW_INERTIA]
    arm = plant[P_RADIUS] * _SQRT1_2 / plant[P_WHEEL_INERTIA]
    for i in range(4):
        out[_W + i] -= arm * force[i]


@_jit
def traction_derivative(t: float, x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """The body and four wheels with slip; ``out[S_GROUND_IMPULSE:]`` gets the contact forces.

    The forces are ``-mu N tanh(s / s_0)`` of the slip velocities ``s`` (:func:`slip_velocity`).
    """
    force = out[S_GROUND_IMPULSE : S_GROUND_IMPULSE + 4]
    slip_velocity(x, plant, force)
    mu, scale = plant[P_MU], plant[P_SLIP_SCALE]
    for i in range(4):
        force[i] = -mu * plant[P_LOADS + i] * math.tanh(force[i] / scale)
    out[_V] = x[_V + 2] * x[_V + 1]
    out[_V + 1] = -x[_V + 2] * x[_V]
    out[_V + 2] = 0.0
    iw, d = plant[P_WHEEL_INERTIA], plant[P_FRICTION]
    for i in range(4):
        out[_W + i] = (_net_torque(i, u, out) - d * x[_W + i]) / iw
    _add_contact_response(force, plant, out)
    _pose_rates(x, out)


@_jit
def factor_contact(x: np.ndarray, plant: np.ndarray, gh: float, lu: np.ndarray, g: np.ndarray) -> None:
    """LU factors of ``I - gh K0 G`` at state ``x`` into ``lu`` (4 x 4 row-major), ``G`` into ``g``.

    ``G = diag(df_i/ds_i) <= 0``, so every leading principal minor of the matrix is
    ``det(I + gh |G|^(1/2) K0 |G|^(1/2))`` of a block of the symmetric positive definite ``K0``,
    positive: no pivoting is needed.
    """
    slip_velocity(x, plant, g)
    mu, scale = plant[P_MU], plant[P_SLIP_SCALE]
    for j in range(4):
        th = math.tanh(g[j] / scale)
        g[j] = -mu * plant[P_LOADS + j] * (1.0 - th * th) / scale
    for i in range(4):
        for j in range(4):
            lu[4 * i + j] = (1.0 if i == j else 0.0) - gh * plant[P_CONTACT_GAIN + 4 * i + j] * g[j]
    for p in range(4):
        for i in range(p + 1, 4):
            lu[4 * i + p] /= lu[5 * p]
            for j in range(p + 1, 4):
                lu[4 * i + j] -= lu[4 * i + p] * lu[4 * p + j]


@_jit
def solve_contact(
    rhs: np.ndarray, plant: np.ndarray, gh: float, lu: np.ndarray, g: np.ndarray, z: np.ndarray
) -> None:
    """``rhs <- (I - gh B G P)^-1 rhs`` by Woodbury: ``rhs + gh B G (I - gh K0 G)^-1 P rhs``."""
    slip_velocity(rhs, plant, z)  # z = P rhs
    for i in range(4):
        for j in range(i):
            z[i] -= lu[4 * i + j] * z[j]
    for i in range(3, -1, -1):
        for j in range(i + 1, 4):
            z[i] -= lu[4 * i + j] * z[j]
        z[i] /= lu[5 * i]
    for i in range(4):
        z[i] *= gh * g[i]
    _add_contact_response(z, plant, rhs)
