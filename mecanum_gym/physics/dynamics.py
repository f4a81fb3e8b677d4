"""The one derivative function of the plant: the time derivative of one robot's state.

Each model is an update function in the shape python-control gives a nonlinear plant,
``f(t, x, u, plant, out)``: ``out = dx/dt`` for the state ``x`` (layout ``S_*``), the inputs ``u``
(layout ``U_*``: commanded and disturbance wheel torques) and the robot's plant row (layout
``P_*``). :func:`derivative` computes the actuator's part (:mod:`mecanum_gym.physics.actuator`:
the lag state, the motor torques, the wheel angles), then dispatches on the row's ``P_DYNAMICS``
to a body model (:mod:`mecanum_gym.physics.robot`, :mod:`mecanum_gym.physics.traction`) for the
wheel speeds and the pose; the integrator (:mod:`mecanum_gym.physics.integrator`) knows nothing
else of the robot.
"""

from __future__ import annotations

import numpy as np

from mecanum_gym.physics.actuator import actuator_derivative
from mecanum_gym.physics.jit import inlined
from mecanum_gym.physics.layout import (
    DYNAMICS_NEWTON_EULER,
    DYNAMICS_PAPER,
    DYNAMICS_TRACTION,
    NUM_WHEELS,
    P_DYNAMICS,
    S_BODY_VELOCITY,
    S_GROUND_IMPULSE,
)
from mecanum_gym.physics.robot import newton_euler_derivative, paper_derivative
from mecanum_gym.physics.traction import traction_derivative

__all__ = ["derivative"]


@inlined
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
        for j in range(NUM_WHEELS):
            out[S_GROUND_IMPULSE + j] = 0.0
    elif model == DYNAMICS_NEWTON_EULER:
        newton_euler_derivative(t, x, u, plant, out)
    elif model == DYNAMICS_TRACTION:
        traction_derivative(t, x, u, plant, out)
    else:
        raise ValueError("unknown dynamics model in a plant row")
