"""Compiled dynamics models: the time derivative of one robot's state, one function per model.

Each model is an update function in the shape python-control gives a nonlinear plant,
``f(t, x, u, plant, out)``: ``out = dx/dt`` for the state ``x`` (layout ``S_*``), the inputs ``u``
(layout ``U_*``: commanded and disturbance wheel torques) and the robot's plant row (layout
``P_*``). :func:`derivative` dispatches on the row's ``P_DYNAMICS``; the integrator
(:mod:`mecanum_gym.integrator`) knows nothing else of the robot.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from mecanum_gym.layout import (
    DYNAMICS_PAPER,
    P_DYNAMICS,
    P_FKIN,
    P_FRICTION,
    P_MINV,
    S_PHI,
    S_WHEEL_SPEED,
    S_X,
    S_Y,
    U_DISTURBANCE,
    U_TORQUE,
)

_jit = numba.njit(cache=True, fastmath=False, nogil=True)


@_jit
def paper_derivative(t: float, x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """The paper's Lagrangian wheel dynamics, eqs. (5)-(11).

    ``M qddot + D qdot = tau - tau_d``, ``pdot = Rot(phi) F qdot``, with ``tau`` the commanded
    and ``tau_d`` the disturbance torques of ``u``; ``t`` is not used (the model is
    time-invariant).
    """
    w = S_WHEEL_SPEED
    friction = plant[P_FRICTION]
    for i in range(4):
        acc = 0.0
        for j in range(4):
            net = u[U_TORQUE + j] - u[U_DISTURBANCE + j]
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
    """``out = dx/dt`` by the dynamics model the plant row names.

    :raises ValueError: a ``P_DYNAMICS`` that no model has.
    """
    model = int(plant[P_DYNAMICS])
    if model == DYNAMICS_PAPER:
        paper_derivative(t, x, u, plant, out)
    else:
        raise ValueError("unknown dynamics model in a plant row")
