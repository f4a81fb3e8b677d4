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
from mecanum_gym.jit import njit
from mecanum_gym.layout import (
    DYNAMICS_PAPER,
    P_DYNAMICS,
    P_FKIN,
    P_FRICTION,
    P_MINV,
    S_IMPULSE,
    S_PHI,
    S_WHEEL_SPEED,
    S_X,
    S_Y,
    U_DISTURBANCE,
    U_DRY_FRICTION,
)

_jit = njit(fastmath=False, nogil=True)


@_jit
def paper_derivative(t: float, x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """The paper's Lagrangian wheel dynamics, eqs. (5)-(11): the wheel speeds' and the pose's rates.

    ``M qddot + D qdot = tau - tau_d + tau_c``, ``pdot = Rot(phi) F qdot``, with ``tau`` the motor
    torques that :func:`~mecanum_gym.actuator.actuator_derivative` wrote to ``out[S_IMPULSE:]``,
    ``tau_d`` the disturbance and ``tau_c`` the dry friction torques of ``u``; ``t`` is not used
    (the model is time-invariant).
    """
    w = S_WHEEL_SPEED
    friction = plant[P_FRICTION]
    for i in range(4):
        acc = 0.0
        for j in range(4):
            net = out[S_IMPULSE + j] - u[U_DISTURBANCE + j]
            if u[U_DRY_FRICTION + j] != 0.0:
                net += u[U_DRY_FRICTION + j]
            acc += plant[P_MINV + 4 * i + j] * (net - friction * x[w + j])
        out[w + i] = acc
    f = P_FKIN
    vx = plant[f] * x[w] + plant[f + 1] * x[w + 1] + plant[f + 2] * x[w + 2] + plant[f + 3] * x[w + 3]
    vy = plant[f + 4] * x[w] + plant[f + 5] * x[w + 1] + plant[f + 6] * x[w + 2] + plant[f + 7] * x[w + 3]
    om = plant[f + 8] * x[w] + plant[f + 9] * x[w + 1] + plant[f + 10] * x[w + 2] + plant[f + 11] * x[w + 3]
    c, s = math.cos(x[S_PHI]), math.sin(x[S_PHI])
    out[S_X] = c * vx - s * vy
    out[S_Y] = s * vx + c * vy
    out[S_PHI] = om


@_jit
def derivative(t: float, x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """``out = dx/dt``: the actuator's part, then the dynamics model the plant row names.

    :raises ValueError: a ``P_DYNAMICS`` that no model has.
    """
    actuator_derivative(x, u, plant, out)
    model = int(plant[P_DYNAMICS])
    if model == DYNAMICS_PAPER:
        paper_derivative(t, x, u, plant, out)
    else:
        raise ValueError("unknown dynamics model in a plant row")
