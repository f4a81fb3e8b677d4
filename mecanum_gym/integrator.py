"""The compiled integrators: classical fourth-order Runge-Kutta, and adaptive ROS2 for the slip model.

The torque command is held over the period (zero-order hold). The time-varying disturbance is
evaluated at the stage times, so a smooth disturbance keeps the fourth order; white noise is
held over the control period. A physics step that contains a jump of the disturbance (a window
edge, a square wave's switch) is split at the jump. The robot enters only through
:func:`mecanum_gym.dynamics.derivative`, the state size and the dry friction (see
:func:`step_piece`). The slip model's stiff contact is integrated by :func:`ros2_piece` instead
(the method is described in :mod:`mecanum_gym.body_dynamics`).
"""

from __future__ import annotations

import math

import numpy as np

from mecanum_gym.actuator import coulomb_step
from mecanum_gym.body_dynamics import ROS2_GAMMA, factor_contact, solve_contact
from mecanum_gym.dynamics import derivative, paper_body_velocity
from mecanum_gym.jit import njit
from mecanum_gym.layout import (
    DYNAMICS_PAPER,
    DYNAMICS_TRACTION,
    INPUT_SIZE,
    P_COULOMB,
    P_DYNAMICS,
    P_ENCODER_COUNTS,
    P_NO_LOAD_SPEED,
    P_TIME_CONSTANT,
    S_EFFECTS,
    S_GROUND_IMPULSE,
    S_IMPULSE,
    S_WHEEL_SPEED,
    STATE_SIZE,
    U_DISTURBANCE,
    U_DRY_FRICTION,
    U_TORQUE,
)
from mecanum_gym.signals import next_edge, smooth_disturbance

#: Rows of the scratch array the integrator uses; its columns must hold a state and an input.
WORK_ROWS = 11
WORK_COLS = max(STATE_SIZE, INPUT_SIZE)

_jit = njit(fastmath=False, nogil=True)
#: Small functions on the RK4 path, inlined into their callers (a call passes every array
#: argument as a reference-counted struct, which costs more than their arithmetic).
_inline = njit(fastmath=False, nogil=True, inline="always")


@_inline
def integrated_size(plant: np.ndarray) -> int:
    """How much of the state the integrator advances for this plant row.

    The entries from ``S_EFFECTS`` on (motor torques, wheel angles, torque impulse, body velocity,
    ground impulse) only for a row with a lag, a torque-speed line or encoders, or a body model
    other than the paper's; the paper robot's ``S_EFFECTS`` entries otherwise (its body velocity
    is ``F qdot``, set after the step, and it has no ground forces).
    """
    if plant[P_DYNAMICS] != DYNAMICS_PAPER:
        return STATE_SIZE
    if plant[P_TIME_CONSTANT] > 0.0 or plant[P_NO_LOAD_SPEED] > 0.0 or plant[P_ENCODER_COUNTS] > 0.0:
        return STATE_SIZE
    return S_EFFECTS


@_inline
def _set_inputs(u: np.ndarray, disturbance: np.ndarray, dry: np.ndarray, inputs: np.ndarray) -> None:
    """``inputs = (u, disturbance, dry)`` in the ``U_*`` layout."""
    for j in range(4):
        inputs[U_TORQUE + j] = u[j]
        inputs[U_DISTURBANCE + j] = disturbance[j]
        inputs[U_DRY_FRICTION + j] = dry[j]


@_inline
def disturbance_stages(
    dist: np.ndarray,
    ta: float,
    tb: float,
    noise: np.ndarray,
    weight: float,
    mean_dist: np.ndarray,
    mean_windowed: np.ndarray,
    stages: np.ndarray,
) -> None:
    """The disturbance at the stage times ``ta``, ``(ta + tb) / 2``, ``tb`` of a piece into ``stages[0:3]``.

    Adds ``weight`` times the Simpson mean of the disturbance over the piece to ``mean_dist``, and
    that of its deterministic (windowed) terms alone to ``mean_windowed``.
    """
    d0, dm, d1 = stages[0], stages[1], stages[2]
    mid = ta + 0.5 * (tb - ta)
    smooth_disturbance(dist, ta, mid, d0)
    smooth_disturbance(dist, mid, mid, dm)
    smooth_disturbance(dist, tb, mid, d1)
    for j in range(4):
        mean_windowed[j] += weight * (d0[j] + 4.0 * dm[j] + d1[j]) / 6.0
        d0[j] += noise[j]
        dm[j] += noise[j]
        d1[j] += noise[j]
        mean_dist[j] += weight * (d0[j] + 4.0 * dm[j] + d1[j]) / 6.0


@njit(fastmath=False, nogil=True, inline="always")
def _rk4(
    x: np.ndarray,
    u: np.ndarray,
    ta: float,
    tb: float,
    plant: np.ndarray,
    stages: np.ndarray,
    dry: np.ndarray,
    work: np.ndarray,
    n: int,
) -> None:
    """:func:`rk4_piece` on the first ``n`` entries of the state (inlined, so ``n`` is a constant)."""
    h = tb - ta
    k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
    inputs = work[5, :INPUT_SIZE]
    mid = ta + 0.5 * h
    _set_inputs(u, stages[0], dry, inputs)
    derivative(ta, x, inputs, plant, k1)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * h * k1[i]
    _set_inputs(u, stages[1], dry, inputs)
    derivative(mid, tmp, inputs, plant, k2)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * h * k2[i]
    derivative(mid, tmp, inputs, plant, k3)
    for i in range(n):
        tmp[i] = x[i] + h * k3[i]
    _set_inputs(u, stages[2], dry, inputs)
    derivative(tb, tmp, inputs, plant, k4)
    for i in range(n):
        x[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@_inline
def rk4_piece(
    x: np.ndarray,
    u: np.ndarray,
    ta: float,
    tb: float,
    plant: np.ndarray,
    stages: np.ndarray,
    dry: np.ndarray,
    work: np.ndarray,
) -> None:
    """One classical RK4 step of ``x`` from ``ta`` to ``tb``, a piece free of disturbance jumps.

    ``stages`` holds the disturbance at ``ta``, the midpoint and ``tb``; ``dry`` the dry friction
    torques, held over the piece. Advances :func:`integrated_size` entries of the state.
    """
    if integrated_size(plant) == S_EFFECTS:
        _rk4(x, u, ta, tb, plant, stages, dry, work, S_EFFECTS)
    else:
        _rk4(x, u, ta, tb, plant, stages, dry, work, STATE_SIZE)


@_inline
def step_piece(
    x: np.ndarray,
    u: np.ndarray,
    ta: float,
    tb: float,
    plant: np.ndarray,
    stages: np.ndarray,
    work: np.ndarray,
) -> None:
    """Advance ``x`` over one piece, with the dry friction if the plant has any.

    While every wheel turns the same way over the piece, the dry friction ``-F_c sign(qdot)`` is a
    held torque of the RK4 step (fourth order). If a wheel is at rest at the start or its speed
    changes sign, the piece is done again without it, followed by the implicit stick-slip step
    :func:`~mecanum_gym.actuator.coulomb_step` (first order, at the stops only).
    """
    dry, saved = work[6, :4], work[7, :STATE_SIZE]
    fc = plant[P_COULOMB]
    held = fc > 0.0  # the first attempt holds the dry friction of each wheel's direction
    for j in range(4):
        held = held and x[S_WHEEL_SPEED + j] != 0.0
    for j in range(4):
        dry[j] = (-fc if x[S_WHEEL_SPEED + j] > 0.0 else fc) if held else 0.0
    if held:
        for i in range(STATE_SIZE):
            saved[i] = x[i]
    # one call site of the (inlined) Runge-Kutta step, for the size of the compiled code
    for attempt in range(2):
        rk4_piece(x, u, ta, tb, plant, stages, dry, work)
        if fc <= 0.0:
            return
        if attempt == 0 and held:
            turning = True
            for j in range(4):
                speed = x[S_WHEEL_SPEED + j]
                turning = turning and (speed > 0.0) == (dry[j] < 0.0) and speed != 0.0
            if turning:
                return
            for i in range(STATE_SIZE):
                x[i] = saved[i]
            for j in range(4):
                dry[j] = 0.0
        else:
            coulomb_step(x, plant, tb - ta)
            return


@_jit
def ros2_step(
    t: float,
    x: np.ndarray,
    u0: np.ndarray,
    u1: np.ndarray,
    h: float,
    plant: np.ndarray,
    tolerance: float,
    out: np.ndarray,
    work: np.ndarray,
) -> float:
    """One ROS2 step of the slip model from ``x`` at ``t`` over ``h`` into ``out``; returns its error norm.

    ``u0`` and ``u1`` are the inputs (layout ``U_*``) at ``t`` and ``t + h``. The error is the
    difference to the embedded first-order solution ``x + h k1``, ``h (k1 + k2) / 2``, filtered
    through ``(I - g h A)^-1`` (Shampine's remedy: the embedded solution is not L-stable, and
    unfiltered the difference would measure the decay of the stiff modes, not the error), as the
    RMS over the state of ``error_i / (tolerance (1 + |x_i|))``: the step is good to ``tolerance``
    when the norm is at most 1. ``work`` rows 0 to 3 are scratch.
    """
    n = STATE_SIZE
    k1, k2 = work[0, :n], work[1, :n]
    g, z, lu = work[2, :4], work[2, 4:8], work[3, :16]
    gh = ROS2_GAMMA * h
    derivative(t, x, u0, plant, k1)
    factor_contact(x, plant, gh, lu, g)
    solve_contact(k1, plant, gh, lu, g, z)
    for i in range(n):
        out[i] = x[i] + h * k1[i]
    derivative(t + h, out, u1, plant, k2)
    for i in range(n):
        k2[i] -= 2.0 * k1[i]
    solve_contact(k2, plant, gh, lu, g, z)
    for i in range(n):
        out[i] = x[i] + h * (1.5 * k1[i] + 0.5 * k2[i])
        k1[i] = 0.5 * h * (k1[i] + k2[i])
    solve_contact(k1, plant, gh, lu, g, z)
    err = 0.0
    for i in range(n):
        e = k1[i] / (tolerance * (1.0 + abs(x[i])))
        err += e * e
    return math.sqrt(err / n)


#: Bounds of the step-size change per ROS2 step and the safety factor of the step-size control.
ROS2_GROW, ROS2_SHRINK, ROS2_SAFETY = 4.0, 0.2, 0.9
#: The shortest ROS2 step, as a fraction of the piece: there a step is taken whatever its error.
ROS2_MIN_FRACTION = 1e-6


@_jit
def ros2_piece(
    x: np.ndarray,
    u: np.ndarray,
    ta: float,
    tb: float,
    plant: np.ndarray,
    dist: np.ndarray,
    noise: np.ndarray,
    tolerance: float,
    work: np.ndarray,
) -> None:
    """The slip model from ``ta`` to ``tb`` (a piece free of disturbance jumps) by adaptive ROS2 steps.

    The first step tries the whole piece; a step whose error norm exceeds 1 is retried shorter,
    and every step proposes the next, ``h clip(0.9 / sqrt(err), 0.2, 4)`` (the estimate is of
    order 2 in ``h``). The steps depend on the row alone, so a row's result does not depend on
    its batch.
    """
    trial, u0, u1, d = work[4, :STATE_SIZE], work[5, :INPUT_SIZE], work[6, :INPUT_SIZE], work[7, :4]
    zero = work[7, 4:8]
    for j in range(4):
        zero[j] = 0.0
    mid = ta + 0.5 * (tb - ta)
    smooth_disturbance(dist, ta, mid, d)
    for j in range(4):
        d[j] += noise[j]
    _set_inputs(u, d, zero, u1)
    length = tb - ta
    h = length
    t = ta
    while t < tb:
        t_end = tb if t + h >= tb else t + h
        step = t_end - t
        for i in range(INPUT_SIZE):
            u0[i] = u1[i]
        smooth_disturbance(dist, t_end, mid, d)
        for j in range(4):
            d[j] += noise[j]
        _set_inputs(u, d, zero, u1)
        err = ros2_step(t, x, u0, u1, step, plant, tolerance, trial, work)
        if err <= 1.0 or h <= ROS2_MIN_FRACTION * length:
            for i in range(STATE_SIZE):
                x[i] = trial[i]
            t = t_end
        else:
            for i in range(INPUT_SIZE):
                u1[i] = u0[i]
        h = step * min(ROS2_GROW, max(ROS2_SHRINK, ROS2_SAFETY / math.sqrt(max(err, 1e-12))))
        h = max(h, ROS2_MIN_FRACTION * length)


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
    mean_windowed: np.ndarray,
    slip_tolerance: float,
    work: np.ndarray,
) -> None:
    """Advance one robot's state ``x`` in place over control step ``step``.

    ``u`` (the torques commanded to the motors) is held; the applied disturbance is
    ``smooth_disturbance(t) + noise``. The mean disturbance over the period is written to
    ``mean_dist``, that of its deterministic terms to ``mean_windowed``; ``x[S_IMPULSE:]`` starts
    at 0, so it ends as the integral of the motor torques over the period, and so does
    ``x[S_GROUND_IMPULSE:]`` for the ground's forces. The slip model takes adaptive ROS2 steps
    good to ``slip_tolerance``. Step boundaries are
    computed from the step index, so the end of one physics step is bit for bit the start of the
    next. ``work`` is scratch space, ``(WORK_ROWS, WORK_COLS)``.
    """
    stages = work[8:11, :4]
    for j in range(4):
        mean_dist[j] = 0.0
        mean_windowed[j] = 0.0
        x[S_IMPULSE + j] = 0.0
        x[S_GROUND_IMPULSE + j] = 0.0
    slipping = int(plant[P_DYNAMICS]) == DYNAMICS_TRACTION
    for n in range(substeps):
        ta: float = (step + n / substeps) * dt
        tb = (step + (n + 1.0) / substeps) * dt
        while ta < tb:
            te = next_edge(dist, ta, tb)
            disturbance_stages(dist, ta, te, noise, (te - ta) / dt, mean_dist, mean_windowed, stages)
            if slipping:
                ros2_piece(x, u, ta, te, plant, dist, noise, slip_tolerance, work)
            else:
                step_piece(x, u, ta, te, plant, stages, work)
            ta = te
    if int(plant[P_DYNAMICS]) == DYNAMICS_PAPER:
        paper_body_velocity(x, plant)
