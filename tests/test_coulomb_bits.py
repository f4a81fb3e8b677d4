"""The compiled dry-friction step against the coordinate descent as written in its docstring, bit for bit.

Python's float arithmetic is IEEE double with no contraction, as the kernel's (numba, fastmath off):
the same operations in the same order give the same bits, signed zeros included.
"""

from __future__ import annotations

import math

import numpy as np

from mecanum_gym import layout
from mecanum_gym.actuator import COULOMB_SWEEPS, COULOMB_TOLERANCE, coulomb_step
from mecanum_gym.robot import RobotParams, inertia_matrix


def descent(start: list[float], inertia: np.ndarray, threshold: float) -> list[float]:
    """Gauss-Seidel with soft thresholding, ``copysign(max(|g| - threshold, 0), g) / M_jj``."""
    w = list(start)
    for _ in range(COULOMB_SWEEPS):
        change = 0.0
        for j in range(4):
            g = 0.0
            for k in range(4):
                g += float(inertia[j, k]) * start[k]
                if k != j:
                    g -= float(inertia[j, k]) * w[k]
            shrunk = abs(g) - threshold
            new = math.copysign(0.0 if shrunk < 0.0 else shrunk, g) / float(inertia[j, j])
            change = abs(new - w[j]) if abs(new - w[j]) > change else change  # numba's max
            w[j] = new
        if change <= COULOMB_TOLERANCE:
            break
    return w


def test_coulomb_step_has_the_bits_of_the_coordinate_descent() -> None:
    rng = np.random.default_rng(0)
    stopped = moving = 0
    for case in range(400):
        robot = RobotParams(mass=float(rng.uniform(60.0, 140.0)), wheel_inertia=float(rng.uniform(0.01, 0.1)))
        inertia = inertia_matrix(robot)
        h, coulomb = 0.01, float(rng.uniform(0.1, 5.0))
        scale = [0.0, 0.3, 3.0][case % 3]  # at rest, some wheels stopping, all turning
        start = [float(v) for v in rng.normal(0.0, scale, 4)]
        if case % 7 == 0:
            start[case % 4] = -0.0
        plant = np.zeros(layout.PLANT_COLS)
        plant[layout.P_COULOMB] = coulomb
        plant[layout.P_INERTIA : layout.P_INERTIA + 16] = inertia.ravel()
        x = np.zeros(layout.STATE_SIZE)
        x[layout.S_WHEEL_SPEED : layout.S_WHEEL_SPEED + 4] = start
        coulomb_step(x, plant, h)
        got = x[layout.S_WHEEL_SPEED : layout.S_WHEEL_SPEED + 4]
        want = np.array(descent(start, inertia, h * coulomb))
        assert (got.view(np.int64) == want.view(np.int64)).all(), (case, got, want)
        stopped += int((want == 0.0).sum())
        moving += int((want != 0.0).sum())
    assert stopped > 100 and moving > 100  # both outcomes of the threshold are reached
