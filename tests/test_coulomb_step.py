"""The dry-friction step against an independent solution of its problem, and its descent's bits.

:func:`~mecanum_gym.physics.actuator.coulomb_step` minimises ``(w - w*)^T M (w - w*) / 2 + t sum_j |w_j|``.
The minimiser is unique (``M`` is positive definite) and is the one point that meets the optimality
conditions; here it is found by trying every pattern of stopped wheels and directions (81) with
numpy's solver. Python's float arithmetic is IEEE double with no contraction, as the kernel's
(numba, fastmath off), so the coordinate descent written out below has the kernel's bits.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from numpy.typing import NDArray

from mecanum_gym.physics import layout
from mecanum_gym.physics.actuator import COULOMB_SWEEPS_PER_SOLVE, _solve_active_set, coulomb_step
from mecanum_gym.scenario.robot import RobotParams, inertia_matrix

H = 0.01


def minimiser(start: NDArray[np.float64], inertia: NDArray[np.float64], t: float) -> NDArray[np.float64]:
    """The pattern of stopped wheels and directions that meets the optimality conditions, solved."""
    for pattern in itertools.product((-1.0, 0.0, 1.0), repeat=4):
        s = np.array(pattern)
        turning = s != 0.0
        w = np.zeros(4)
        if turning.any():
            rhs = (inertia @ start)[turning] - t * s[turning]
            w[turning] = np.linalg.solve(inertia[np.ix_(turning, turning)], rhs)
        if (np.sign(w[turning]) == s[turning]).all() and (np.abs(inertia @ (start - w))[~turning] <= t).all():
            return w
    raise AssertionError("no pattern meets the optimality conditions")


def descent(start: list[float], inertia: NDArray[np.float64], t: float, sweeps: int) -> list[float]:
    """``sweeps`` sweeps of Gauss-Seidel with soft thresholding, ``copysign(max(|g| - t, 0), g) / M_jj``."""
    w = list(start)
    for _ in range(sweeps):
        for j in range(4):
            g = 0.0
            for k in range(4):
                g += float(inertia[j, k]) * start[k]
                if k != j:
                    g -= float(inertia[j, k]) * w[k]
            shrunk = abs(g) - t
            w[j] = math.copysign(0.0 if shrunk < 0.0 else shrunk, g) / float(inertia[j, j])
    return w


def plant_row(inertia: NDArray[np.float64], coulomb: float) -> NDArray[np.float64]:
    plant = np.zeros(layout.PLANT_COLS)
    plant[layout.P_COULOMB] = coulomb
    plant[layout.P_INERTIA : layout.P_INERTIA + 16] = inertia.ravel()
    return plant


def stepped(start: list[float], plant: NDArray[np.float64]) -> NDArray[np.float64]:
    x = np.zeros(layout.STATE_SIZE)
    x[layout.S_WHEEL_SPEED : layout.S_WHEEL_SPEED + 4] = start
    coulomb_step(x, plant, H, np.full(20, np.nan))
    return x[layout.S_WHEEL_SPEED : layout.S_WHEEL_SPEED + 4].copy()


def random_case(rng: np.random.Generator, case: int) -> tuple[list[float], NDArray[np.float64], float]:
    robot = RobotParams(
        mass=float(rng.uniform(60.0, 140.0)),
        yaw_inertia=float(rng.uniform(2.0, 8.0)),
        wheel_inertia=float(rng.uniform(0.01, 0.1)),
        half_length=float(rng.uniform(0.3, 0.6)),
    )
    scale = [0.0, 0.03, 0.3, 3.0][case % 4]  # at rest, most wheels stopping, some, all turning
    start = [float(v) for v in rng.normal(0.0, scale, 4)]
    if case % 7 == 0:
        start[case % 4] = -0.0
    return start, inertia_matrix(robot), float(rng.uniform(0.1, 5.0))


def test_coulomb_step_is_the_minimiser_of_its_problem() -> None:
    rng = np.random.default_rng(0)
    stopped = turning = mixed = refound = 0
    for case in range(600):
        start, inertia, coulomb = random_case(rng, case)
        got = stepped(start, plant_row(inertia, coulomb))
        want = minimiser(np.array(start), inertia, H * coulomb)
        np.testing.assert_array_equal(got == 0.0, want == 0.0, err_msg=f"case {case}: stopped wheels")
        np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-13, err_msg=f"case {case}")
        stopped += int((want == 0.0).sum())
        turning += int((want != 0.0).sum())
        mixed += int(0 < (want == 0.0).sum() < 4)
        # cases where the descent's first sweeps give a wrong active set, so it goes on
        first = np.array(descent(start, inertia, H * coulomb, COULOMB_SWEEPS_PER_SOLVE))
        refound += int(((first == 0.0) != (want == 0.0)).any() or (np.sign(first) != np.sign(want)).any())
    assert stopped > 200 and turning > 200 and mixed > 50 and refound > 5, (stopped, turning, mixed, refound)


def test_coulomb_step_takes_one_sweep_for_a_diagonal_inertia_bit_for_bit() -> None:
    """The slip model's free wheels (``M = I_w I``): the first sweep is the minimiser, signed zeros too."""
    rng = np.random.default_rng(1)
    for case in range(200):
        start, _, coulomb = random_case(rng, case)
        inertia = float(rng.uniform(0.01, 0.1)) * np.eye(4)
        got = stepped(start, plant_row(inertia, coulomb))
        want = np.array(descent(start, inertia, H * coulomb, 1))
        assert (got.view(np.int64) == want.view(np.int64)).all(), (case, got, want)


@pytest.mark.parametrize("wrong", ["direction", "stopped wheel", "turning wheel"])
def test_a_wrong_active_set_is_refused_and_leaves_the_speeds(wrong: str) -> None:
    inertia = inertia_matrix(RobotParams())
    t = H * 2.0
    start = np.array([0.9, -0.7, -0.02, 0.8])
    want = minimiser(start, inertia, t)
    assert want[2] == 0.0 and (want[[0, 1, 3]] != 0.0).all()
    plant = plant_row(inertia, 2.0)
    guess = {
        "direction": np.array([0.7, 0.4, 0.0, 0.2]),
        "stopped wheel": np.array([0.7, -0.4, 0.0, 0.0]),
        "turning wheel": np.array([0.7, -0.4, 0.001, 0.2]),
    }[wrong]
    x = np.zeros(layout.STATE_SIZE)
    x[:4] = guess
    assert not _solve_active_set(x, tuple(start), plant, t, np.zeros(20))
    np.testing.assert_array_equal(x[:4], guess)
    x[:4] = np.sign(want) * 0.1  # the right active set, whatever the speeds
    assert _solve_active_set(x, tuple(start), plant, t, np.zeros(20))
    np.testing.assert_allclose(x[:4], want, rtol=0.0, atol=1e-14)
