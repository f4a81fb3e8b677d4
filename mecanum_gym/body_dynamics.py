"""The compiled body models beside the paper's: the Newton-Euler rigid body and the slip model.

Each function works on one robot's state row (layout ``STATE_*`` of :mod:`mecanum_gym.kernel`:
wheel speeds, pose, body-frame velocity) and one row of body parameters (``BODY_*`` below).

``newton_euler``: the body on rollers that never slip. Three degrees of freedom, wheel speeds
``qdot = J v``, the body-frame velocity-product terms, the wheels' inertia and friction reflected
through ``J``:

    (M_b + I_w J^T J) vdot + m w_z (-v_y, v_x, 0) = J^T (u - tau_d - D J v),   M_b = diag(m, m, I_z).

``traction``: the body and four free wheels, coupled by the contact forces along the roller axes
(:mod:`mecanum_gym.traction` has the equations and the friction curve). The contact is stiff (its
rate ``mu N / s_0`` over the reflected inertia reaches 10^3-10^5 1/s, against a control period of
10 ms), so it is integrated with ROS2, the two-stage, second-order, L-stable Rosenbrock W-method
of Verwer, Spee, Blom and Hundsdorfer (SIAM J. Sci. Comput. 20(4), 1999):

    (I - g h A) k1 = f(t, y),   (I - g h A) k2 = f(t + h, y + h k1) - 2 k1,
    y+ = y + h (3 k1 + k2) / 2,   g = 1 + 1/sqrt2.

As a W-method it keeps order 2 with any matrix ``A``; here ``A`` is the exact Jacobian of the
contact forces only (``B G P``: slip ``s = P y``, ``df/ds = G`` diagonal, ``B`` how the forces
move the body and wheels). The rest (viscous friction, the velocity-product terms, the pose) is
treated explicitly, as Heun's method does it. ``A`` has rank 4, so ``(I - g h A)`` is inverted by
the Woodbury identity with one 4 x 4 solve, ``I - g h K0 G`` with ``K0 = P B =
(R^2 / 2) (J M_b^-1 J^T + I / I_w)`` fixed per robot.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from mecanum_gym.robot import RobotParams, inverse_kinematics_matrix

__all__ = [
    "BODY_COLS",
    "DYNAMICS",
    "encode_body",
]

#: The body models, by their scenario name; the numbers are the kernel's codes.
DYNAMICS = {"paper": 0, "newton_euler": 1, "traction": 2}
DYNAMICS_PAPER = 0
DYNAMICS_NEWTON_EULER = 1
DYNAMICS_TRACTION = 2

# Columns of a body parameter row.
BODY_MASS = 0
BODY_YAW_INERTIA = 1
BODY_WHEEL_INERTIA = 2
BODY_FRICTION = 3
BODY_RADIUS = 4
BODY_LEVER = 5
BODY_MU = 6
BODY_SLIP_SCALE = 7
BODY_LOADS = 8  # 4 values
BODY_RIGID_INV = 12  # (M_b + I_w J^T J)^-1, 3 x 3 row-major
BODY_CONTACT_GAIN = 21  # K0 = (R^2 / 2) (J M_b^-1 J^T + I / I_w), 4 x 4 row-major
BODY_COLS = 37

# State columns (the kernel's layout).
_W = 0
_X = 4
_V = 7

_SQRT1_2 = 1.0 / math.sqrt(2.0)
ROS2_GAMMA = 1.0 + _SQRT1_2

_jit = numba.njit(cache=True, fastmath=False, nogil=True)


def encode_body(
    robot: RobotParams,
    friction_coefficient: float = 0.0,
    slip_velocity_scale: float = 1.0,
    loads: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """The body parameter row of ``robot`` (and of its contact, for the ``traction`` model).

    :param robot: the true robot.
    :param friction_coefficient: ``mu``.
    :param slip_velocity_scale: ``s_0``, m/s.
    :param loads: normal loads of wheels 1 to 4, N.
    """
    row = np.zeros(BODY_COLS)
    row[BODY_MASS] = robot.mass
    row[BODY_YAW_INERTIA] = robot.yaw_inertia
    row[BODY_WHEEL_INERTIA] = robot.wheel_inertia
    row[BODY_FRICTION] = robot.friction
    row[BODY_RADIUS] = robot.wheel_radius
    row[BODY_LEVER] = robot.lever
    row[BODY_MU] = friction_coefficient
    row[BODY_SLIP_SCALE] = slip_velocity_scale
    row[BODY_LOADS : BODY_LOADS + 4] = np.zeros(4) if loads is None else loads
    jac = inverse_kinematics_matrix(robot)
    body_mass = np.diag([robot.mass, robot.mass, robot.yaw_inertia])
    rigid = body_mass + robot.wheel_inertia * jac.T @ jac
    row[BODY_RIGID_INV : BODY_RIGID_INV + 9] = np.linalg.inv(rigid).ravel()
    gain = 0.5 * robot.wheel_radius**2 * (jac @ np.linalg.inv(body_mass) @ jac.T + np.eye(4) / robot.wheel_inertia)
    row[BODY_CONTACT_GAIN : BODY_CONTACT_GAIN + 16] = gain.ravel()
    return row


@_jit
def wheel_speeds_of(s: np.ndarray, body: np.ndarray, out: np.ndarray) -> None:
    """``out = J v``: the wheel speeds of rollers that do not slip, from the state's body velocity."""
    vx, vy, w = s[_V], s[_V + 1], s[_V + 2]
    kw = body[BODY_LEVER] * w
    inv_r = 1.0 / body[BODY_RADIUS]
    out[0] = (-vx + vy + kw) * inv_r
    out[1] = (vx + vy - kw) * inv_r
    out[2] = (-vx + vy - kw) * inv_r
    out[3] = (vx + vy + kw) * inv_r


@_jit
def slip_velocity(s: np.ndarray, body: np.ndarray, out: np.ndarray) -> None:
    """``out = (R / sqrt2) (J v - qdot)``: each contact point's velocity along its roller axis, m/s."""
    wheel_speeds_of(s, body, out)
    scale = body[BODY_RADIUS] * _SQRT1_2
    for i in range(4):
        out[i] = scale * (out[i] - s[_W + i])


@_jit
def _pose_rates(s: np.ndarray, out: np.ndarray) -> None:
    """``out[pose] = Rot(phi) v``."""
    c, sn = math.cos(s[_X + 2]), math.sin(s[_X + 2])
    out[_X] = c * s[_V] - sn * s[_V + 1]
    out[_X + 1] = sn * s[_V] + c * s[_V + 1]
    out[_X + 2] = s[_V + 2]


@_jit
def newton_euler_derivative(s: np.ndarray, torque: np.ndarray, body: np.ndarray, out: np.ndarray) -> None:
    """``out = d/dt state`` of the rigid body on no-slip rollers, for net wheel torque ``torque``.

    The wheel-speed entries get ``J vdot``, so that they stay ``J v``.
    """
    vx, vy, w = s[_V], s[_V + 1], s[_V + 2]
    m, d, k = body[BODY_MASS], body[BODY_FRICTION], body[BODY_LEVER]
    inv_r = 1.0 / body[BODY_RADIUS]
    kw = k * w
    # the wheels' net torques u - tau_d - D J v, then J^T of them, minus the velocity products
    t1 = torque[0] - d * (-vx + vy + kw) * inv_r
    t2 = torque[1] - d * (vx + vy - kw) * inv_r
    t3 = torque[2] - d * (-vx + vy - kw) * inv_r
    t4 = torque[3] - d * (vx + vy + kw) * inv_r
    gx = (-t1 + t2 - t3 + t4) * inv_r + m * w * vy
    gy = (t1 + t2 + t3 + t4) * inv_r - m * w * vx
    gw = (t1 - t2 - t3 + t4) * k * inv_r
    inv = body[BODY_RIGID_INV : BODY_RIGID_INV + 9]
    ax = inv[0] * gx + inv[1] * gy + inv[2] * gw
    ay = inv[3] * gx + inv[4] * gy + inv[5] * gw
    aw = inv[6] * gx + inv[7] * gy + inv[8] * gw
    out[_V], out[_V + 1], out[_V + 2] = ax, ay, aw
    kaw = k * aw
    out[_W] = (-ax + ay + kaw) * inv_r
    out[_W + 1] = (ax + ay - kaw) * inv_r
    out[_W + 2] = (-ax + ay - kaw) * inv_r
    out[_W + 3] = (ax + ay + kaw) * inv_r
    _pose_rates(s, out)


@_jit
def contact_force(slip: np.ndarray, body: np.ndarray, force: np.ndarray) -> None:
    """``force = -mu N tanh(slip / s_0)``, the ground's force along each roller axis, N."""
    mu, scale = body[BODY_MU], body[BODY_SLIP_SCALE]
    for i in range(4):
        force[i] = -mu * body[BODY_LOADS + i] * math.tanh(slip[i] / scale)


@_jit
def _add_contact_response(force: np.ndarray, body: np.ndarray, out: np.ndarray) -> None:
    """``out += B force``: the accelerations that roller-axis forces ``force`` give body and wheels."""
    f1, f2, f3, f4 = force[0], force[1], force[2], force[3]
    out[_V] += _SQRT1_2 * (-f1 + f2 - f3 + f4) / body[BODY_MASS]
    out[_V + 1] += _SQRT1_2 * (f1 + f2 + f3 + f4) / body[BODY_MASS]
    out[_V + 2] += _SQRT1_2 * body[BODY_LEVER] * (f1 - f2 - f3 + f4) / body[BODY_YAW_INERTIA]
    arm = body[BODY_RADIUS] * _SQRT1_2 / body[BODY_WHEEL_INERTIA]
    for i in range(4):
        out[_W + i] -= arm * force[i]


@_jit
def traction_derivative(
    s: np.ndarray, torque: np.ndarray, body: np.ndarray, out: np.ndarray, slip: np.ndarray, force: np.ndarray
) -> None:
    """``out = d/dt state`` of the body and four wheels with slip; ``slip`` and ``force`` get theirs."""
    vx, vy, w = s[_V], s[_V + 1], s[_V + 2]
    slip_velocity(s, body, slip)
    contact_force(slip, body, force)
    out[_V] = w * vy
    out[_V + 1] = -w * vx
    out[_V + 2] = 0.0
    iw, d = body[BODY_WHEEL_INERTIA], body[BODY_FRICTION]
    for i in range(4):
        out[_W + i] = (torque[i] - d * s[_W + i]) / iw
    _add_contact_response(force, body, out)
    _pose_rates(s, out)


@_jit
def _factor_contact(slip: np.ndarray, body: np.ndarray, gh: float, lu: np.ndarray, g: np.ndarray) -> None:
    """LU factors of ``I - gh K0 G`` into ``lu`` (4 x 4, row-major) and ``G`` into ``g``.

    ``G = diag(df_i/ds_i) <= 0``, so every leading principal minor of the matrix is
    ``det(I + gh |G|^(1/2) K0 |G|^(1/2))`` of a sub-block, positive: no pivoting is needed.
    """
    mu, scale = body[BODY_MU], body[BODY_SLIP_SCALE]
    for j in range(4):
        t = math.tanh(slip[j] / scale)
        g[j] = -mu * body[BODY_LOADS + j] * (1.0 - t * t) / scale
    for i in range(4):
        for j in range(4):
            lu[4 * i + j] = (1.0 if i == j else 0.0) - gh * body[BODY_CONTACT_GAIN + 4 * i + j] * g[j]
    for p in range(4):
        for i in range(p + 1, 4):
            lu[4 * i + p] /= lu[5 * p]
            for j in range(p + 1, 4):
                lu[4 * i + j] -= lu[4 * i + p] * lu[4 * p + j]


@_jit
def _solve_contact(
    rhs: np.ndarray, body: np.ndarray, gh: float, lu: np.ndarray, g: np.ndarray, z: np.ndarray
) -> None:
    """``rhs <- (I - gh B G P)^-1 rhs`` by Woodbury: ``rhs + gh B G (I - gh K0 G)^-1 P rhs``."""
    slip_velocity(rhs, body, z)  # z = P rhs
    for i in range(4):
        for j in range(i):
            z[i] -= lu[4 * i + j] * z[j]
    for i in range(3, -1, -1):
        for j in range(i + 1, 4):
            z[i] -= lu[4 * i + j] * z[j]
        z[i] /= lu[5 * i]
    for i in range(4):
        z[i] *= gh * g[i]
    _add_contact_response(z, body, rhs)


@_jit
def ros2_step(
    s: np.ndarray,
    net0: np.ndarray,
    net1: np.ndarray,
    h: float,
    body: np.ndarray,
    tolerance: float,
    out: np.ndarray,
    force: np.ndarray,
    work: np.ndarray,
) -> float:
    """One ROS2 step of the slip model from ``s`` over ``h`` into ``out``; returns its error norm.

    ``net0`` and ``net1`` are the net wheel torques at the start and the end of the step. The
    error is the difference to the embedded first-order solution ``s + h k1``, ``h (k1 + k2) / 2``,
    as the RMS over the state of ``error_i / (tolerance (1 + |s_i|))``; the step is good to
    ``tolerance`` when the norm is at most 1. ``force`` gets the mean of the contact forces at the
    two stages. ``work`` is scratch, ``(8, >= 16)``.
    """
    n = s.shape[0]
    k1, k2 = work[0, :n], work[1, :n]
    slip, f1, g, z = work[3, :4], work[4, :4], work[5, :4], work[6, :4]
    lu = work[7, :16]
    gh = ROS2_GAMMA * h
    traction_derivative(s, net0, body, k1, slip, f1)
    _factor_contact(slip, body, gh, lu, g)
    _solve_contact(k1, body, gh, lu, g, z)
    for i in range(n):
        out[i] = s[i] + h * k1[i]
    traction_derivative(out, net1, body, k2, slip, force)
    for j in range(4):
        force[j] = 0.5 * (force[j] + f1[j])
    for i in range(n):
        k2[i] -= 2.0 * k1[i]
    _solve_contact(k2, body, gh, lu, g, z)
    for i in range(n):
        out[i] = s[i] + h * (1.5 * k1[i] + 0.5 * k2[i])
        k1[i] = 0.5 * h * (k1[i] + k2[i])
    _solve_contact(k1, body, gh, lu, g, z)
    err = 0.0
    for i in range(n):
        e = k1[i] / (tolerance * (1.0 + abs(s[i])))
        err += e * e
    return math.sqrt(err / n)
