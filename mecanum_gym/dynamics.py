"""Compiled dynamics models: the time derivative of one robot's state, one function per model.

Each model is an update function in the shape python-control gives a nonlinear plant,
``f(t, x, u, plant, out)``: ``out = dx/dt`` for the state ``x`` (layout ``S_*``), the inputs ``u``
(layout ``U_*``: commanded and disturbance wheel torques) and the robot's plant row (layout
``P_*``). :func:`derivative` computes the actuator's part (:mod:`mecanum_gym.actuator`: the lag
state, the motor torques, the wheel angles), then dispatches on the row's ``P_DYNAMICS`` for the
wheel speeds and the pose; the integrator (:mod:`mecanum_gym.integrator`) knows nothing else of
the robot.
"""

from __future__ import annotations

import math

import numpy as np

from mecanum_gym.actuator import actuator_derivative
from mecanum_gym.body_dynamics import newton_euler_derivative, traction_derivative
from mecanum_gym.jit import njit
from mecanum_gym.layout import (
    DYNAMICS_NEWTON_EULER,
    DYNAMICS_PAPER,
    DYNAMICS_TRACTION,
    P_COULOMB,
    P_DYNAMICS,
    P_FKIN,
    P_FRICTION,
    P_MINV,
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

_jit = njit(fastmath=False, nogil=True)
#: Small functions on the RK4 path, inlined into their callers (a call passes every array
#: argument as a reference-counted struct, which costs more than their arithmetic).
_inline = njit(fastmath=False, nogil=True, inline="always")


@_inline
def paper_derivative(t: float, x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """The paper's Lagrangian wheel dynamics, eqs. (5)-(11): the wheel speeds' and the pose's rates.

    ``M qddot + D qdot = tau - tau_d + tau_c``, ``pdot = Rot(phi) F qdot``, with ``tau`` the motor
    torques that :func:`~mecanum_gym.actuator.actuator_derivative` wrote to ``out[S_IMPULSE:]``,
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
    for i in range(4):
        m = P_MINV + 4 * i
        out[w + i] = plant[m] * f0 + plant[m + 1] * f1 + plant[m + 2] * f2 + plant[m + 3] * f3
    f = P_FKIN
    vx = plant[f] * x[w] + plant[f + 1] * x[w + 1] + plant[f + 2] * x[w + 2] + plant[f + 3] * x[w + 3]
    vy = plant[f + 4] * x[w] + plant[f + 5] * x[w + 1] + plant[f + 6] * x[w + 2] + plant[f + 7] * x[w + 3]
    om = plant[f + 8] * x[w] + plant[f + 9] * x[w + 1] + plant[f + 10] * x[w + 2] + plant[f + 11] * x[w + 3]
    c, s = math.cos(x[S_PHI]), math.sin(x[S_PHI])
    out[S_X] = c * vx - s * vy
    out[S_Y] = s * vx + c * vy
    out[S_PHI] = om


@_jit
def paper_body_velocity(x: np.ndarray, plant: np.ndarray) -> None:
    """``x[S_BODY_VELOCITY:] = F qdot``: the paper robot's body velocity, from its wheel speeds."""
    for r in range(3):
        acc = 0.0
        for j in range(4):
            acc += plant[P_FKIN + 4 * r + j] * x[S_WHEEL_SPEED + j]
        x[S_BODY_VELOCITY + r] = acc


@_inline
def derivative(t: float, x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """``out = dx/dt``: the actuator's part, then the dynamics model the plant row names.

    :raises ValueError: a ``P_DYNAMICS`` that no model has.
    """
    actuator_derivative(x, u, plant, out)
    model = int(plant[P_DYNAMICS])
    if model == DYNAMICS_PAPER:
        paper_derivative(t, x, u, plant, out)
        for r in range(3):
            out[S_BODY_VELOCITY + r] = 0.0
        for j in range(4):
            out[S_GROUND_IMPULSE + j] = 0.0
    elif model == DYNAMICS_NEWTON_EULER:
        newton_euler_derivative(t, x, u, plant, out)
    elif model == DYNAMICS_TRACTION:
        traction_derivative(t, x, u, plant, out)
    else:
        raise ValueError("unknown dynamics model in a plant row")
