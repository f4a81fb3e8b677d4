"""The compiled integrator: classical fourth-order Runge-Kutta over one control period.

The torque command is held over the period (zero-order hold). The time-varying disturbance is
evaluated at the stage times, so a smooth disturbance keeps the fourth order; white noise is
held over the control period. A physics step that contains a jump of the disturbance (a window
edge, a square wave's switch) is split at the jump. The robot enters only through
:func:`mecanum_gym.dynamics.derivative` and the state size.
"""

from __future__ import annotations

import numba
import numpy as np

from mecanum_gym.dynamics import derivative
from mecanum_gym.layout import INPUT_SIZE, STATE_SIZE, U_DISTURBANCE, U_TORQUE
from mecanum_gym.signals import next_edge, smooth_disturbance

#: Rows of the scratch array the integrator uses; its columns must hold a state and an input.
WORK_ROWS = 10
WORK_COLS = max(STATE_SIZE, INPUT_SIZE, 9)

_jit = numba.njit(cache=True, fastmath=False, nogil=True)


@_jit
def _set_inputs(u: np.ndarray, disturbance: np.ndarray, inputs: np.ndarray) -> None:
    """``inputs = (u, disturbance)`` in the ``U_*`` layout."""
    for j in range(4):
        inputs[U_TORQUE + j] = u[j]
        inputs[U_DISTURBANCE + j] = disturbance[j]


@_jit
def rk4_piece(
    x: np.ndarray,
    u: np.ndarray,
    ta: float,
    tb: float,
    plant: np.ndarray,
    dist: np.ndarray,
    noise: np.ndarray,
    weight: float,
    mean_dist: np.ndarray,
    work: np.ndarray,
) -> None:
    """One classical RK4 step of ``x`` from ``ta`` to ``tb``, a piece free of disturbance jumps.

    Adds ``weight`` times the Simpson mean of the disturbance over the piece to ``mean_dist``.
    """
    n = STATE_SIZE
    h = tb - ta
    k1, k2, k3, k4, tmp = work[0, :n], work[1, :n], work[2, :n], work[3, :n], work[4, :n]
    d0, dm, d1, inputs = work[5, :4], work[6, :4], work[7, :4], work[8, :INPUT_SIZE]
    mid = ta + 0.5 * h
    smooth_disturbance(dist, ta, mid, d0)
    smooth_disturbance(dist, mid, mid, dm)
    smooth_disturbance(dist, tb, mid, d1)
    for j in range(4):
        d0[j] += noise[j]
        dm[j] += noise[j]
        d1[j] += noise[j]
        mean_dist[j] += weight * (d0[j] + 4.0 * dm[j] + d1[j]) / 6.0
    _set_inputs(u, d0, inputs)
    derivative(ta, x, inputs, plant, k1)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * h * k1[i]
    _set_inputs(u, dm, inputs)
    derivative(mid, tmp, inputs, plant, k2)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * h * k2[i]
    derivative(mid, tmp, inputs, plant, k3)
    for i in range(n):
        tmp[i] = x[i] + h * k3[i]
    _set_inputs(u, d1, inputs)
    derivative(tb, tmp, inputs, plant, k4)
    for i in range(n):
        x[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@_jit
def integrate_control_period(
    x: np.ndarray,
    u: np.ndarray,
    step: np.int64,
    dt: float,
    substeps: int,
    plant: np.ndarray,
    dist: np.ndarray,
    noise: np.ndarray,
    mean_dist: np.ndarray,
    work: np.ndarray,
) -> None:
    """Advance one robot's state ``x`` in place over control step ``step``.

    ``u`` (the commanded torques) is held; the applied disturbance is ``smooth_disturbance(t) +
    noise``. The mean disturbance over the period is written to ``mean_dist``. Step boundaries
    are computed from the step index, so the end of one physics step is bit for bit the start of
    the next. ``work`` is scratch space, ``(WORK_ROWS, WORK_COLS)``.
    """
    for j in range(4):
        mean_dist[j] = 0.0
    for n in range(substeps):
        ta = (step + n / substeps) * dt
        tb = (step + (n + 1.0) / substeps) * dt
        while ta < tb:
            te = next_edge(dist, ta, tb)
            rk4_piece(x, u, ta, te, plant, dist, noise, (te - ta) / dt, mean_dist, work)
            ta = te
