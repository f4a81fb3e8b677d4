"""The true plant of one episode as data: the row the compiled dynamics read.

:func:`encode_plant` turns the true robot of an episode into its plant row (layout ``P_*`` of
:mod:`mecanum_gym.layout`); the kernel never sees a :class:`~mecanum_gym.robot.RobotParams`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.layout import DYNAMICS_PAPER, P_DYNAMICS, P_FKIN, P_FRICTION, P_MINV, PLANT_COLS
from mecanum_gym.robot import RobotParams, forward_kinematics_matrix, inertia_matrix

__all__ = ["encode_plant", "friction_rate"]


def encode_plant(robot: RobotParams) -> NDArray[np.float64]:
    """The plant row of ``robot`` under the paper's wheel dynamics."""
    row = np.zeros(PLANT_COLS)
    row[P_DYNAMICS] = DYNAMICS_PAPER
    row[P_MINV : P_MINV + 16] = np.linalg.inv(inertia_matrix(robot)).ravel()
    row[P_FKIN : P_FKIN + 12] = forward_kinematics_matrix(robot).ravel()
    row[P_FRICTION] = robot.friction
    return row


def friction_rate(robot: RobotParams) -> float:
    """The fastest decay rate of the wheel dynamics, ``max eig(M^-1 D) = D / min eig(M)``, 1/s."""
    return robot.friction / float(np.linalg.eigvalsh(inertia_matrix(robot))[0])
