"""Compiled actuator effects: delay line, first-order lag, torque-speed line, Coulomb friction.

Each effect is one small function reading the robot's plant row (layout ``P_*``); each is inert
when its parameter is 0 (the rigid robot of the paper, bit for bit). The chain from the policy to
the wheel is: command -> :func:`delayed_command` -> lag (the state ``S_MOTOR_TORQUE``, see
:func:`actuator_derivative`) -> :func:`torque_speed_line` = the motor torque at the wheel; dry
friction acts on the wheel as :func:`coulomb_step`, after each integrator step.
"""

from __future__ import annotations

import math

import numpy as np

from mecanum_gym.physics.jit import inlined, jitted
from mecanum_gym.physics.layout import (
    NUM_WHEELS,
    P_COULOMB,
    P_DELAY_STEPS,
    P_INERTIA,
    P_NO_LOAD_SPEED,
    P_TIME_CONSTANT,
    P_TORQUE_LIMIT,
    S_IMPULSE,
    S_MOTOR_TORQUE,
    S_WHEEL_ANGLE,
    S_WHEEL_SPEED,
    U_TORQUE,
)

#: Sweeps of :func:`coulomb_step`'s coordinate descent at most (it stops when a sweep changes
#: no speed by more than ``COULOMB_TOLERANCE`` rad/s).
COULOMB_SWEEPS = 200
COULOMB_TOLERANCE = 1e-12
#: Sweeps of that descent between two tries of the exact solve for the wheels it stopped.
COULOMB_SWEEPS_PER_SOLVE = 2

#: The four wheel speeds at the start of a dry-friction step.
Speeds = tuple[float, float, float, float]


@jitted
def delayed_command(
    line: np.ndarray, step: np.int64, plant: np.ndarray, command: np.ndarray, out: np.ndarray
) -> None:
    """``out`` = the command that reaches the motor at control step ``step``, given this step's ``command``.

    With a delay of ``k = P_DELAY_STEPS`` periods, that is the command of step ``step - k``, or
    zero torque before step ``k``. ``line`` (``(L, 4)``, ``L > k``) keeps the last commands.
    """
    k = int(plant[P_DELAY_STEPS])
    if k == 0:
        for j in range(NUM_WHEELS):
            out[j] = command[j]
        return
    size = line.shape[0]
    slot = step % size
    for j in range(NUM_WHEELS):
        line[slot, j] = command[j]
    for j in range(NUM_WHEELS):
        out[j] = line[(step - k) % size, j] if step >= k else 0.0


@jitted
def torque_speed_line(torque: float, speed: float, plant: np.ndarray) -> float:
    """``torque`` limited by the DC motor's torque-speed line at wheel ``speed``.

    In the direction of rotation (``torque * speed > 0``) at most ``torque_limit * (1 - |speed| /
    no_load_speed)``, and none beyond the no-load speed; a braking torque is left as it is.
    """
    w0 = plant[P_NO_LOAD_SPEED]
    if w0 <= 0.0 or torque * speed <= 0.0:
        return torque
    available = plant[P_TORQUE_LIMIT] * max(0.0, 1.0 - abs(speed) / w0)
    return min(torque, available) if torque > 0.0 else max(torque, -available)


@inlined
def actuator_derivative(x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """The actuator's part of ``dx/dt``; writes the motor torque of each wheel to ``out[S_IMPULSE:]``.

    The lag ``tau du/dt = u_c - u`` (``u_c`` the commanded torque of the inputs) if
    ``P_TIME_CONSTANT > 0``, else ``u = u_c``; the motor torque is :func:`torque_speed_line` of
    ``u``; the wheel angles integrate the wheel speeds. A dynamics model reads the motor torques
    from ``out[S_IMPULSE:]`` (their integral over the period is the mean torque of ``info``).
    """
    tau = plant[P_TIME_CONSTANT]
    line = plant[P_NO_LOAD_SPEED] > 0.0
    for j in range(NUM_WHEELS):
        if tau > 0.0:
            applied = x[S_MOTOR_TORQUE + j]
            out[S_MOTOR_TORQUE + j] = (u[U_TORQUE + j] - applied) / tau
        else:
            applied = u[U_TORQUE + j]
            out[S_MOTOR_TORQUE + j] = 0.0
        speed = x[S_WHEEL_SPEED + j]
        out[S_IMPULSE + j] = torque_speed_line(applied, speed, plant) if line else applied
        out[S_WHEEL_ANGLE + j] = speed


@inlined
def _soft_thresholded(g: float, threshold: float, m: float) -> float:
    """``copysign(max(|g| - threshold, 0), g) / m`` for ``threshold > 0``, bit for bit.

    The numerator is picked among ``g - threshold``, ``g + threshold`` (which is ``-(|g| -
    threshold)`` exactly) and ``copysign(0, g)``, each computed from ``g`` at once and selected
    without a branch (one expression: split into statements, it compiles to branches): fewer
    operations one after the other than the formula's, on the coordinate descent's chain of
    dependencies (each update needs the one before).
    """
    numerator = (
        g - threshold if g > threshold else (g + threshold if not g >= -threshold else math.copysign(0.0, g))
    )
    return numerator / m


@inlined
def _descent_sweep(x: np.ndarray, start: Speeds, plant: np.ndarray, threshold: float) -> float:
    """One sweep of coordinate descent on the wheel speeds; returns the largest change of a speed."""
    change = 0.0
    for j in range(NUM_WHEELS):
        # g = M_jj w*_j - sum_{k != j} M_jk (w_k - w*_k) = (M w*)_j - sum_{k != j} M_jk w_k
        g = 0.0
        for k in range(NUM_WHEELS):
            m = plant[P_INERTIA + NUM_WHEELS * j + k]
            g += m * start[k]
            if k != j:
                g -= m * x[S_WHEEL_SPEED + k]
        new = _soft_thresholded(g, threshold, plant[P_INERTIA + 5 * j])
        change = max(change, abs(new - x[S_WHEEL_SPEED + j]))
        x[S_WHEEL_SPEED + j] = new
    return change


@inlined
def _solve_active_set(
    x: np.ndarray, start: Speeds, plant: np.ndarray, threshold: float, scratch: np.ndarray
) -> bool:
    """Write the minimiser of :func:`coulomb_step`'s problem to ``x`` if the active set of ``x`` is its own.

    The wheels at rest in ``x`` are held at rest and the others ``F`` keep their directions
    ``s_F``: then the speeds of ``F`` solve ``M_FF w_F = (M w*)_F - h F_c s_F`` (Gaussian
    elimination; ``M_FF`` is positive definite). They are the minimiser if the optimality
    conditions hold: each wheel of ``F`` turns the way it was taken to, and each wheel at rest has
    ``|(M (w* - w))_j| <= h F_c``. Returns whether they hold (and ``x`` was written).
    ``scratch`` holds 20 numbers.
    """
    a, b = scratch[:16], scratch[16:20]
    for i in range(NUM_WHEELS):
        free = x[S_WHEEL_SPEED + i] != 0.0
        r = 0.0
        for k in range(NUM_WHEELS):
            m = plant[P_INERTIA + NUM_WHEELS * i + k]
            r += m * start[k]
            a[NUM_WHEELS * i + k] = m if free and x[S_WHEEL_SPEED + k] != 0.0 else (1.0 if i == k else 0.0)
        b[i] = (r - threshold if x[S_WHEEL_SPEED + i] > 0.0 else r + threshold) if free else 0.0
    for p in range(3):
        for i in range(p + 1, NUM_WHEELS):
            f = a[4 * i + p] / a[5 * p]
            for k in range(p + 1, NUM_WHEELS):
                a[NUM_WHEELS * i + k] -= f * a[NUM_WHEELS * p + k]
            b[i] -= f * b[p]
    for i in range(3, -1, -1):
        v = b[i]
        for k in range(i + 1, NUM_WHEELS):
            v -= a[NUM_WHEELS * i + k] * b[k]
        b[i] = v / a[5 * i]
    for i in range(NUM_WHEELS):
        w = x[S_WHEEL_SPEED + i]
        if w != 0.0:
            if b[i] == 0.0 or (b[i] > 0.0) != (w > 0.0):
                return False
        else:
            g = 0.0
            for k in range(NUM_WHEELS):
                g += plant[P_INERTIA + NUM_WHEELS * i + k] * (start[k] - b[k])
            if abs(g) > threshold:
                return False
    for i in range(NUM_WHEELS):
        if x[S_WHEEL_SPEED + i] != 0.0:
            x[S_WHEEL_SPEED + i] = b[i]
    return True


@jitted
def coulomb_step(x: np.ndarray, plant: np.ndarray, h: float, scratch: np.ndarray) -> None:
    """Dry friction over a step of ``h`` seconds, as an implicit (proximal) step on the wheel speeds.

    The new speeds ``w`` minimise ``(w - w*)^T M (w - w*) / 2 + h F_c sum_j |w_j|`` (``w*`` the speeds
    before, ``M`` the plant row's ``P_INERTIA``: the inertia matrix of the paper's model, ``I_w I``
    for the slip model's free wheels): backward Euler of ``M dw/dt = -F_c sign(w)`` with the
    set-valued sign at rest. A wheel whose other torques stay below ``F_c`` stops exactly and stays
    at rest (no creep, no chatter); a turning wheel loses ``h F_c`` of angular momentum and does
    not reverse; the kinetic energy never rises (the step is the proximal map of a convex function
    that is least at rest).

    Coordinate descent with soft thresholding finds which wheels stop and which way the others
    turn (for a diagonal ``M`` its first sweep is the minimiser). After every
    ``COULOMB_SWEEPS_PER_SOLVE`` sweeps, the exact minimiser for the wheels it has stopped and the
    directions it has found is tried (:func:`_solve_active_set`): it is taken if it meets the
    optimality conditions, else the descent goes on, until no sweep changes a speed by more than
    ``COULOMB_TOLERANCE``. ``scratch`` holds 20 numbers.
    """
    fc = plant[P_COULOMB]
    if fc <= 0.0:
        return
    threshold = h * fc
    start = (x[S_WHEEL_SPEED], x[S_WHEEL_SPEED + 1], x[S_WHEEL_SPEED + 2], x[S_WHEEL_SPEED + 3])
    for sweep in range(COULOMB_SWEEPS):
        if _descent_sweep(x, start, plant, threshold) <= COULOMB_TOLERANCE:
            return
        solve = sweep % COULOMB_SWEEPS_PER_SOLVE == COULOMB_SWEEPS_PER_SOLVE - 1
        if solve and _solve_active_set(x, start, plant, threshold, scratch):
            return
