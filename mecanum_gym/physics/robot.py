"""Compiled rigid-body models of the robot: the paper's wheel dynamics and the Newton-Euler rigid body.

Both are update functions of the shape of :mod:`mecanum_gym.physics.dynamics`, ``f(t, x, u, plant,
out)`` (layouts ``S_*``, ``U_*``, ``P_*`` of :mod:`mecanum_gym.physics.layout`), called after the
actuator's part (:func:`~mecanum_gym.physics.actuator.actuator_derivative`) has written the motor
torques to ``out[S_IMPULSE:]``. The net wheel torque is that motor torque minus the disturbance
plus the dry friction of the inputs. The robot's parameters are :mod:`mecanum_gym.scenario.robot`'s,
encoded into the plant row by :mod:`mecanum_gym.scenario.plant`.

``paper``: the Lagrangian wheel dynamics of eqs. (5)-(11), ``M qddot + D qdot = tau - tau_d +
tau_c``, ``pdot = Rot(phi) F qdot``.

``newton_euler``: the body on rollers that never slip. Three degrees of freedom, wheel speeds
``qdot = J v``, the body-frame velocity-product terms, the wheels' inertia and friction reflected
through ``J``:

    (M_b + I_w J^T J) vdot + m w_z (-v_y, v_x, 0) = J^T (u - tau_d - D J v),   M_b = diag(m, m, I_z).

The wheel speeds are integrated as ``J vdot``, so that they stay ``J v``. The ground's force along
each roller axis is the rate of ``S_GROUND_IMPULSE`` that :func:`ground_force_of_wheels` writes,
the wheel balance ``I_w qddot = u - tau_d - D qdot - (R / sqrt2) f``.
"""

from __future__ import annotations

import math

import numpy as np

from mecanum_gym.physics.jit import inlined, jitted
from mecanum_gym.physics.layout import (
    NUM_WHEELS,
    P_COULOMB,
    P_FKIN,
    P_FRICTION,
    P_LEVER,
    P_MASS,
    P_MINV,
    P_RADIUS,
    P_RIGID_INV,
    P_WHEEL_INERTIA,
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

__all__ = [
    "ground_force_of_wheels",
    "net_torque",
    "newton_euler_derivative",
    "paper_body_velocity",
    "paper_derivative",
    "pose_rates",
]

_V = S_BODY_VELOCITY
_W = S_WHEEL_SPEED


@inlined
def paper_derivative(t: float, x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """The paper's Lagrangian wheel dynamics, eqs. (5)-(11): the wheel speeds' and the pose's rates.

    ``M qddot + D qdot = tau - tau_d + tau_c``, ``pdot = Rot(phi) F qdot``, with ``tau`` the motor
    torques that :func:`~mecanum_gym.physics.actuator.actuator_derivative` wrote to ``out[S_IMPULSE:]``,
    ``tau_d`` the disturbance and ``tau_c`` the dry friction torques of ``u``; ``t`` is not used
    (the model is time-invariant). It has no contact forces (``S_GROUND_IMPULSE`` stays 0) and
    its body velocity is ``F qdot`` (:func:`paper_body_velocity`), not a state it integrates.
    """
    w = S_WHEEL_SPEED
    friction = plant[P_FRICTION]
    f0 = out[S_IMPULSE] - u[U_DISTURBANCE] - friction * x[w]
    f1 = out[S_IMPULSE + 1] - u[U_DISTURBANCE + 1] - friction * x[w + 1]
    f2 = out[S_IMPULSE + 2] - u[U_DISTURBANCE + 2] - friction * x[w + 2]
    f3 = out[S_IMPULSE + 3] - u[U_DISTURBANCE + 3] - friction * x[w + 3]
    if plant[P_COULOMB] > 0.0:  # the dry friction's torques, held over the step
        d = U_DRY_FRICTION
        f0 = out[S_IMPULSE] - u[U_DISTURBANCE] + u[d] - friction * x[w]
        f1 = out[S_IMPULSE + 1] - u[U_DISTURBANCE + 1] + u[d + 1] - friction * x[w + 1]
        f2 = out[S_IMPULSE + 2] - u[U_DISTURBANCE + 2] + u[d + 2] - friction * x[w + 2]
        f3 = out[S_IMPULSE + 3] - u[U_DISTURBANCE + 3] + u[d + 3] - friction * x[w + 3]
    for i in range(NUM_WHEELS):
        m = P_MINV + NUM_WHEELS * i
        out[w + i] = plant[m] * f0 + plant[m + 1] * f1 + plant[m + 2] * f2 + plant[m + 3] * f3
    f = P_FKIN
    vx = plant[f] * x[w] + plant[f + 1] * x[w + 1] + plant[f + 2] * x[w + 2] + plant[f + 3] * x[w + 3]
    vy = plant[f + 4] * x[w] + plant[f + 5] * x[w + 1] + plant[f + 6] * x[w + 2] + plant[f + 7] * x[w + 3]
    om = plant[f + 8] * x[w] + plant[f + 9] * x[w + 1] + plant[f + 10] * x[w + 2] + plant[f + 11] * x[w + 3]
    c, s = math.cos(x[S_PHI]), math.sin(x[S_PHI])
    out[S_X] = c * vx - s * vy
    out[S_Y] = s * vx + c * vy
    out[S_PHI] = om


@jitted
def paper_body_velocity(x: np.ndarray, plant: np.ndarray) -> None:
    """``x[S_BODY_VELOCITY:] = F qdot``: the paper robot's body velocity, from its wheel speeds."""
    for r in range(3):
        acc = 0.0
        for j in range(NUM_WHEELS):
            acc += plant[P_FKIN + NUM_WHEELS * r + j] * x[S_WHEEL_SPEED + j]
        x[S_BODY_VELOCITY + r] = acc


@inlined
def net_torque(j: int, u: np.ndarray, out: np.ndarray) -> float:
    """Wheel ``j``'s motor torque (already in ``out[S_IMPULSE:]``) minus disturbance plus dry friction."""
    return out[S_IMPULSE + j] - u[U_DISTURBANCE + j] + u[U_DRY_FRICTION + j]


@inlined
def pose_rates(x: np.ndarray, out: np.ndarray) -> None:
    """``out[pose] = Rot(phi) v``."""
    c, sn = math.cos(x[S_PHI]), math.sin(x[S_PHI])
    out[S_X] = c * x[_V] - sn * x[_V + 1]
    out[S_Y] = sn * x[_V] + c * x[_V + 1]
    out[S_PHI] = x[_V + 2]


@jitted
def ground_force_of_wheels(x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """``out[S_GROUND_IMPULSE:] = (sqrt2 / R) (u - tau_d - D qdot - I_w qddot)`` of rigid rollers."""
    arm = math.sqrt(2.0) / plant[P_RADIUS]
    d, iw = plant[P_FRICTION], plant[P_WHEEL_INERTIA]
    for j in range(NUM_WHEELS):
        out[S_GROUND_IMPULSE + j] = arm * (net_torque(j, u, out) - d * x[_W + j] - iw * out[_W + j])


@jitted
def newton_euler_derivative(
    t: float, x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray
) -> None:
    """The rigid body on no-slip rollers: the rates of the body velocity, wheel speeds and pose."""
    vx, vy, w = x[_V], x[_V + 1], x[_V + 2]
    m, d, k = plant[P_MASS], plant[P_FRICTION], plant[P_LEVER]
    inv_r = 1.0 / plant[P_RADIUS]
    kw = k * w
    # the wheels' net torques u - tau_d - D J v, J^T of them, minus the velocity products
    t1 = net_torque(0, u, out) - d * (-vx + vy + kw) * inv_r
    t2 = net_torque(1, u, out) - d * (vx + vy - kw) * inv_r
    t3 = net_torque(2, u, out) - d * (-vx + vy - kw) * inv_r
    t4 = net_torque(3, u, out) - d * (vx + vy + kw) * inv_r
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
    pose_rates(x, out)
    ground_force_of_wheels(x, u, plant, out)
