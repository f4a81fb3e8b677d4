"""Compiled body models beside the paper's: the Newton-Euler rigid body and the slip model.

Both are update functions of the shape of :mod:`mecanum_gym.dynamics`, ``f(t, x, u, plant, out)``
(layouts ``S_*``, ``U_*``, ``P_*`` of :mod:`mecanum_gym.layout`), called after the actuator's part
has written the motor torques to ``out[S_IMPULSE:]``. The net wheel torque is that motor torque
minus the disturbance plus the dry friction of the inputs.

``newton_euler``: the body on rollers that never slip. Three degrees of freedom, wheel speeds
``qdot = J v``, the body-frame velocity-product terms, the wheels' inertia and friction reflected
through ``J``:

    (M_b + I_w J^T J) vdot + m w_z (-v_y, v_x, 0) = J^T (u - tau_d - D J v),   M_b = diag(m, m, I_z).

The wheel speeds are integrated as ``J vdot``, so that they stay ``J v``.

``traction``: the body and four free wheels, coupled by the contact forces along the roller axes
(:mod:`mecanum_gym.traction` has the equations and the friction curve). The contact is stiff
(``mu N / s_0`` over the reflected inertia is 10^3-10^5 1/s against a control period of 10 ms)
and switches between sticking and sliding within a period. It is integrated by
:func:`traction_euler_step`, a semi-implicit (IMEX) Euler step that treats the contact forces
implicitly and the rest explicitly, the time stepping of rigid-body simulators with friction:

    y* = y + h (f(y) - B f_c(P y)),   y+ = y* + h B f_c(P y+),

``P`` the slip (``s = P y``), ``f_c`` the contact law (diagonal, per wheel) and ``B`` how the
forces move body and wheels. Writing ``s+ = P y+``, that is four equations for the four slips,
``s+ = P y* + h K0 f_c(s+)`` with ``K0 = P B = (R^2 / 2) (J M_b^-1 J^T + I / I_w)`` fixed per
robot, the stationarity condition of the strictly convex function

    Phi(s) = (s - P y*)^T K0^-1 (s - P y*) / 2 + h sum_i mu N_i s_0 log cosh(s_i / s_0),

so it has one solution, which :func:`solve_contact` finds by Newton's method with a line search
on ``Phi``. The step is first order, stable at any ``h`` (backward Euler on the contact) and
never adds energy through the contact: the kinetic energy changes by ``h f_c(s+) . s+`` minus a
square from ``y*`` to ``y+``. The velocity-product terms are applied as the exact rotation of
``(v_x, v_y)`` by ``-w_z h``, which keeps their power zero, as in the equations.

Every model writes the rate of ``S_GROUND_IMPULSE``, the ground's force along each roller axis:
the contact law under ``traction``, the wheel balance ``I_w qddot = u - tau_d - D qdot - (R /
sqrt2) f`` under the rigid models.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.jit import njit
from mecanum_gym.layout import (
    DYNAMICS_TRACTION,
    P_CONTACT_GAIN,
    P_CONTACT_GAIN_INV,
    P_DYNAMICS,
    P_FRICTION,
    P_INERTIA,
    P_LEVER,
    P_LOADS,
    P_MASS,
    P_MU,
    P_RADIUS,
    P_RIGID_INV,
    P_SLIP_SCALE,
    P_WHEEL_INERTIA,
    P_YAW_INERTIA,
    S_BODY_VELOCITY,
    S_GROUND_IMPULSE,
    S_IMPULSE,
    S_PHI,
    S_WHEEL_ANGLE,
    S_WHEEL_SPEED,
    S_X,
    S_Y,
    U_DISTURBANCE,
    U_DRY_FRICTION,
)
from mecanum_gym.robot import RobotParams, inverse_kinematics_matrix

__all__ = [
    "CONTACT_FORCE",
    "CONTACT_ITERATIONS",
    "CONTACT_SLIP",
    "CONTACT_TARGET",
    "CONTACT_TOLERANCE",
    "STEP_SCRATCH",
    "encode_body",
    "ground_force_of_wheels",
    "newton_euler_derivative",
    "slip_velocity",
    "solve_contact",
    "traction_derivative",
    "traction_euler_step",
]

_SQRT1_2 = 1.0 / math.sqrt(2.0)
#: Newton iterations of :func:`solve_contact` at most, and the residual of the slip equations
#: (m/s) below which it stops.
CONTACT_ITERATIONS = 40
CONTACT_TOLERANCE = 1e-10
#: Where :func:`solve_contact` reads the slips without the forces of the step (``c``), its first
#: guess and the forces there, in its scratch array (4 entries each); it leaves the solution and its
#: forces in the last two.
CONTACT_TARGET = 0
CONTACT_SLIP = 4
CONTACT_FORCE = 8
# the rest of the scratch: the slopes, residual and Newton step at the iterate, the same at the
# trial point, the LU factors of the Newton matrix, the forces at the start of the step
_SLOPE, _RESIDUAL, _STEP = 12, 16, 20
_TRIAL, _TRIAL_FORCE, _TRIAL_SLOPE, _TRIAL_RESIDUAL = 24, 28, 32, 36
_LU, _START = 40, 56
#: Scratch entries :func:`traction_euler_step` needs.
STEP_SCRATCH = 60
#: Halvings of the Newton step at most in the line search, and the Armijo constant.
LINE_SEARCH_HALVINGS = 40
ARMIJO = 1e-4
_V = S_BODY_VELOCITY
_W = S_WHEEL_SPEED

_jit = njit(fastmath=False, nogil=True)
#: The slip model's step and its contact solve, inlined into their callers (a call passes every
#: array argument as a reference-counted struct, which costs more than their arithmetic).
_inline = njit(fastmath=False, nogil=True, inline="always")


def encode_body(
    robot: RobotParams,
    row: NDArray[np.float64],
    friction_coefficient: float = 0.0,
    slip_velocity_scale: float = 1.0,
    loads: NDArray[np.float64] | None = None,
) -> None:
    """Write the body models' part of the plant row ``row`` (``P_MASS`` to ``P_CONTACT_GAIN_INV``).

    For a ``traction`` row (``P_DYNAMICS`` already set) ``P_INERTIA`` becomes ``I_w I``: the dry
    friction acts on each wheel alone (:func:`~mecanum_gym.actuator.coulomb_step`).

    :param robot: the true robot.
    :param row: the plant row.
    :param friction_coefficient: ``mu`` (``traction`` only).
    :param slip_velocity_scale: ``s_0``, m/s (``traction`` only).
    :param loads: normal loads of wheels 1 to 4, N (``traction`` only).
    """
    row[P_MASS] = robot.mass
    row[P_YAW_INERTIA] = robot.yaw_inertia
    row[P_WHEEL_INERTIA] = robot.wheel_inertia
    row[P_RADIUS] = robot.wheel_radius
    row[P_LEVER] = robot.lever
    row[P_MU] = friction_coefficient
    row[P_SLIP_SCALE] = slip_velocity_scale
    row[P_LOADS : P_LOADS + 4] = np.zeros(4) if loads is None else loads
    jac = inverse_kinematics_matrix(robot)
    body_mass = np.diag([robot.mass, robot.mass, robot.yaw_inertia])
    row[P_RIGID_INV : P_RIGID_INV + 9] = np.linalg.inv(body_mass + robot.wheel_inertia * jac.T @ jac).ravel()
    gain = jac @ np.linalg.inv(body_mass) @ jac.T + np.eye(4) / robot.wheel_inertia
    gain *= 0.5 * robot.wheel_radius**2
    row[P_CONTACT_GAIN : P_CONTACT_GAIN + 16] = gain.ravel()
    row[P_CONTACT_GAIN_INV : P_CONTACT_GAIN_INV + 16] = np.linalg.inv(gain).ravel()
    if row[P_DYNAMICS] == DYNAMICS_TRACTION:  # each wheel alone carries its dry friction
        row[P_INERTIA : P_INERTIA + 16] = (robot.wheel_inertia * np.eye(4)).ravel()


@_inline
def _net_torque(j: int, u: np.ndarray, out: np.ndarray) -> float:
    """Wheel ``j``'s motor torque (already in ``out[S_IMPULSE:]``) minus disturbance plus dry friction."""
    return out[S_IMPULSE + j] - u[U_DISTURBANCE + j] + u[U_DRY_FRICTION + j]


@_inline
def _slip_at(x: np.ndarray, plant: np.ndarray, out: np.ndarray, at: int) -> None:
    """``out[at:at+4] = (R / sqrt2) (J v - qdot)``: each contact point's velocity along its roller axis."""
    vx, vy, kw = x[_V], x[_V + 1], plant[P_LEVER] * x[_V + 2]
    out[at] = _SQRT1_2 * (-vx + vy + kw) - plant[P_RADIUS] * _SQRT1_2 * x[_W]
    out[at + 1] = _SQRT1_2 * (vx + vy - kw) - plant[P_RADIUS] * _SQRT1_2 * x[_W + 1]
    out[at + 2] = _SQRT1_2 * (-vx + vy - kw) - plant[P_RADIUS] * _SQRT1_2 * x[_W + 2]
    out[at + 3] = _SQRT1_2 * (vx + vy + kw) - plant[P_RADIUS] * _SQRT1_2 * x[_W + 3]


@_inline
def slip_velocity(x: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """``out = (R / sqrt2) (J v - qdot)``: each contact point's velocity along its roller axis, m/s."""
    _slip_at(x, plant, out, 0)


@_inline
def _pose_rates(x: np.ndarray, out: np.ndarray) -> None:
    """``out[pose] = Rot(phi) v``."""
    c, sn = math.cos(x[S_PHI]), math.sin(x[S_PHI])
    out[S_X] = c * x[_V] - sn * x[_V + 1]
    out[S_Y] = sn * x[_V] + c * x[_V + 1]
    out[S_PHI] = x[_V + 2]


@_jit
def ground_force_of_wheels(x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """``out[S_GROUND_IMPULSE:] = (sqrt2 / R) (u - tau_d - D qdot - I_w qddot)`` of rigid rollers."""
    arm = math.sqrt(2.0) / plant[P_RADIUS]
    d, iw = plant[P_FRICTION], plant[P_WHEEL_INERTIA]
    for j in range(4):
        out[S_GROUND_IMPULSE + j] = arm * (_net_torque(j, u, out) - d * x[_W + j] - iw * out[_W + j])


@_jit
def newton_euler_derivative(
    t: float, x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray
) -> None:
    """The rigid body on no-slip rollers: the rates of the body velocity, wheel speeds and pose."""
    vx, vy, w = x[_V], x[_V + 1], x[_V + 2]
    m, d, k = plant[P_MASS], plant[P_FRICTION], plant[P_LEVER]
    inv_r = 1.0 / plant[P_RADIUS]
    kw = k * w
    # the wheels' net torques u - tau_d - D J v, J^T of them, minus the velocity products
    t1 = _net_torque(0, u, out) - d * (-vx + vy + kw) * inv_r
    t2 = _net_torque(1, u, out) - d * (vx + vy - kw) * inv_r
    t3 = _net_torque(2, u, out) - d * (-vx + vy - kw) * inv_r
    t4 = _net_torque(3, u, out) - d * (vx + vy + kw) * inv_r
    gx = (-t1 + t2 - t3 + t4) * inv_r + m * w * vy
    gy = (t1 + t2 + t3 + t4) * inv_r - m * w * vx
    gw = (t1 - t2 - t3 + t4) * k * inv_r
    i = P_RIGID_INV
    ax = plant[i] * gx + plant[i + 1] * gy + plant[i + 2] * gw
    ay = plant[i + 3] * gx + plant[i + 4] * gy + plant[i + 5] * gw
    aw = plant[i + 6] * gx + plant[i + 7] * gy + plant[i + 8] * gw
    out[_V], out[_V + 1], out[_V + 2] = ax, ay, aw
    kaw = k * aw
    out[_W] = (-ax + ay + kaw) * inv_r
    out[_W + 1] = (ax + ay - kaw) * inv_r
    out[_W + 2] = (-ax + ay - kaw) * inv_r
    out[_W + 3] = (ax + ay + kaw) * inv_r
    _pose_rates(x, out)
    ground_force_of_wheels(x, u, plant, out)


@_inline
def _add_contact_response(force: np.ndarray, at: int, plant: np.ndarray, out: np.ndarray) -> None:
    """``out += B f``: the accelerations that roller-axis forces ``f = force[at:at+4]`` give body and wheels."""
    f1, f2, f3, f4 = force[at], force[at + 1], force[at + 2], force[at + 3]
    out[_V] += _SQRT1_2 * (-f1 + f2 - f3 + f4) / plant[P_MASS]
    out[_V + 1] += _SQRT1_2 * (f1 + f2 + f3 + f4) / plant[P_MASS]
    out[_V + 2] += _SQRT1_2 * plant[P_LEVER] * (f1 - f2 - f3 + f4) / plant[P_YAW_INERTIA]
    arm = plant[P_RADIUS] * _SQRT1_2 / plant[P_WHEEL_INERTIA]
    for i in range(4):
        out[_W + i] -= arm * force[at + i]


@_jit
def traction_derivative(t: float, x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """The body and four wheels with slip; ``out[S_GROUND_IMPULSE:]`` gets the contact forces.

    The forces are ``-mu N tanh(s / s_0)`` of the slip velocities ``s`` (:func:`slip_velocity`).
    """
    _slip_at(x, plant, out, S_GROUND_IMPULSE)
    mu, scale = plant[P_MU], plant[P_SLIP_SCALE]
    for i in range(4):
        out[S_GROUND_IMPULSE + i] = -mu * plant[P_LOADS + i] * math.tanh(out[S_GROUND_IMPULSE + i] / scale)
    out[_V] = x[_V + 2] * x[_V + 1]
    out[_V + 1] = -x[_V + 2] * x[_V]
    out[_V + 2] = 0.0
    iw, d = plant[P_WHEEL_INERTIA], plant[P_FRICTION]
    for i in range(4):
        out[_W + i] = (_net_torque(i, u, out) - d * x[_W + i]) / iw
    _add_contact_response(out, S_GROUND_IMPULSE, plant, out)
    _pose_rates(x, out)


@_inline
def _log_cosh_change(a: float, delta: float) -> float:
    """``log cosh(a + delta) - log cosh(a)``, without the cancellation of the difference.

    ``log(cosh delta + tanh(a) sinh delta)``, written as ``log1p(2 sinh^2(delta / 2) + tanh(a) sinh
    delta)`` for the small changes of Newton's last steps; directly beyond ``|delta| = 20``.
    """
    if abs(delta) > 20.0:
        b, c = abs(a + delta), abs(a)
        return b - c + math.log1p(math.exp(-2.0 * b)) - math.log1p(math.exp(-2.0 * c))
    half = math.sinh(0.5 * delta)
    return math.log1p(2.0 * half * half + math.tanh(a) * math.sinh(delta))


@_inline
def _contact_forces(work: np.ndarray, s: int, f: int, plant: np.ndarray) -> None:
    """``work[f:f+4] = -mu N tanh(s / s_0)``: the contact forces at the slips ``work[s:s+4]``."""
    mu, scale = plant[P_MU], plant[P_SLIP_SCALE]
    for i in range(4):
        work[f + i] = -mu * plant[P_LOADS + i] * math.tanh(work[s + i] / scale)


@_inline
def _contact_residual(work: np.ndarray, h: float, plant: np.ndarray, s: int, f: int, g: int, r: int) -> float:
    """From the forces ``f`` at the slips ``s``: their slopes ``g`` and ``r = s - c - h K0 f``; max ``|r_i|``.

    ``s``, ``f``, ``g`` and ``r`` are offsets of 4-vectors in ``work``, ``c`` is at
    :data:`CONTACT_TARGET`. ``g_i = -(mu N_i / s_0) (1 - tanh^2)``, with ``tanh = -f_i / (mu N_i)``
    (0 where ``mu N_i = 0``).
    """
    mu, scale = plant[P_MU], plant[P_SLIP_SCALE]
    for i in range(4):
        bound = mu * plant[P_LOADS + i]
        force = work[f + i]
        work[g + i] = (force * force / bound - bound) / scale if bound > 0.0 else 0.0
    largest = 0.0
    for i in range(4):
        acc = 0.0
        for j in range(4):
            acc += plant[P_CONTACT_GAIN + 4 * i + j] * work[f + j]
        work[r + i] = work[s + i] - work[CONTACT_TARGET + i] - h * acc
        largest = max(largest, abs(work[r + i]))
    return largest


@_inline
def solve_contact(h: float, plant: np.ndarray, work: np.ndarray) -> None:
    """The slips that solve ``s = c + h K0 f_c(s)`` and their forces, in ``work``, from a first guess.

    On entry ``work`` holds ``c`` at :data:`CONTACT_TARGET`, the guess at :data:`CONTACT_SLIP` and
    the forces at the guess at :data:`CONTACT_FORCE` (4 entries each); on return the solution and
    its forces are in the last two. Newton's method on the residual ``r = s - c - h K0 f_c(s)``:
    the step ``d`` solves ``(I - h K0 G) d = -r`` with ``G = diag(df_c/ds) <= 0``. The full step is
    taken if it halves ``max |r_i|``; otherwise ``d``, which is also Newton's step on ``Phi``
    (gradient ``K0^-1 r``, Hessian ``K0^-1 (I - h K0 G)``) and so a descent direction of it, is
    halved until ``Phi`` falls by the Armijo fraction of its slope (the fall computed as a sum of
    differences, exact to round-off however small): the safeguard that makes the iteration converge
    from any guess. Stops when every ``|r_i|`` is at most :data:`CONTACT_TOLERANCE`. No pivoting is
    needed: every leading principal minor of ``I - h K0 G`` is ``det(I + h |G|^(1/2) K0 |G|^(1/2))``
    of a block of the symmetric positive definite ``K0``, positive. Scratch: ``work`` holds at least
    :data:`STEP_SCRATCH` entries (offsets, not views: a view costs reference counting).
    """
    mu, scale = plant[P_MU], plant[P_SLIP_SCALE]
    gain, inverse = P_CONTACT_GAIN, P_CONTACT_GAIN_INV
    s, f, g, r, d = CONTACT_SLIP, CONTACT_FORCE, _SLOPE, _RESIDUAL, _STEP
    trial, f1, g1, r1, lu = _TRIAL, _TRIAL_FORCE, _TRIAL_SLOPE, _TRIAL_RESIDUAL, _LU
    largest = _contact_residual(work, h, plant, s, f, g, r)
    for _ in range(CONTACT_ITERATIONS):
        if largest <= CONTACT_TOLERANCE:
            return
        for i in range(4):
            for j in range(4):
                work[lu + 4 * i + j] = (1.0 if i == j else 0.0) - h * plant[gain + 4 * i + j] * work[g + j]
        for p in range(4):
            for i in range(p + 1, 4):
                work[lu + 4 * i + p] /= work[lu + 5 * p]
                for j in range(p + 1, 4):
                    work[lu + 4 * i + j] -= work[lu + 4 * i + p] * work[lu + 4 * p + j]
        for i in range(4):
            work[d + i] = -work[r + i]
            for j in range(i):
                work[d + i] -= work[lu + 4 * i + j] * work[d + j]
        for i in range(3, -1, -1):
            for j in range(i + 1, 4):
                work[d + i] -= work[lu + 4 * i + j] * work[d + j]
            work[d + i] /= work[lu + 5 * i]
        for i in range(4):
            work[trial + i] = work[s + i] + work[d + i]
        _contact_forces(work, trial, f1, plant)
        next_largest = _contact_residual(work, h, plant, trial, f1, g1, r1)
        if next_largest <= 0.5 * largest:
            for i in range(4):
                work[s + i], work[f + i] = work[trial + i], work[f1 + i]
                work[g + i], work[r + i] = work[g1 + i], work[r1 + i]
            largest = next_largest
            continue
        # Phi(s + a d) - Phi(s) = a (slope + h d.f) + a^2 d.K0^-1 d / 2 + h sum mu N s0 (log cosh change),
        # slope = d.K0^-1 r < 0 (K0^-1 (s - c) = K0^-1 r + h f)
        slope, curvature, along = 0.0, 0.0, 0.0
        for i in range(4):
            kr, kd = 0.0, 0.0
            for j in range(4):
                kr += plant[inverse + 4 * i + j] * work[r + j]
                kd += plant[inverse + 4 * i + j] * work[d + j]
            slope += kr * work[d + i]
            curvature += kd * work[d + i]
            along += work[d + i] * work[f + i]
        step = 1.0
        for _ in range(LINE_SEARCH_HALVINGS):
            fall = step * (slope + h * along) + 0.5 * step * step * curvature
            for i in range(4):
                change = _log_cosh_change(work[s + i] / scale, step * work[d + i] / scale)
                fall += h * mu * plant[P_LOADS + i] * scale * change
            if fall <= ARMIJO * step * slope:
                break
            step *= 0.5
        for i in range(4):
            work[s + i] += step * work[d + i]
        _contact_forces(work, s, f, plant)
        largest = _contact_residual(work, h, plant, s, f, g, r)


@_inline
def traction_euler_step(
    x: np.ndarray, rates: np.ndarray, h: float, plant: np.ndarray, work: np.ndarray
) -> None:
    """One semi-implicit Euler step of the slip model (module docstring) of ``h`` from ``x``, in place.

    ``rates`` is :func:`traction_derivative`'s ``dx/dt`` at ``x`` (with the actuator's part); its
    contact forces, those at the start of the step, are replaced by the forces at its end, which
    ``S_GROUND_IMPULSE`` integrates. Newton's method starts from the slips at the start of the
    step. ``work`` holds at least :data:`STEP_SCRATCH` entries.
    """
    vx, vy, w = x[_V], x[_V + 1], x[_V + 2]
    start = _START
    _slip_at(x, plant, work, CONTACT_SLIP)
    for i in range(4):
        work[start + i] = rates[S_GROUND_IMPULSE + i]
        work[CONTACT_FORCE + i] = work[start + i]
    for i in range(x.shape[0]):
        x[i] += h * rates[i]
    c, sn = math.cos(w * h), math.sin(w * h)  # the velocity products as the exact rotation
    x[_V] += c * vx + sn * vy - vx - h * w * vy
    x[_V + 1] += -sn * vx + c * vy - vy + h * w * vx
    _slip_at(x, plant, work, CONTACT_TARGET)
    for i in range(4):  # P y* - h K0 f_start: the slips without the forces of the step
        for j in range(4):
            work[CONTACT_TARGET + i] -= h * plant[P_CONTACT_GAIN + 4 * i + j] * work[start + j]
    solve_contact(h, plant, work)
    for i in range(4):
        work[start + i] = h * (work[CONTACT_FORCE + i] - work[start + i])
        x[S_GROUND_IMPULSE + i] += work[start + i]
    _add_contact_response(work, start, plant, x)
    # the pose and the wheel angles by the trapezoid of the velocities at both ends of the step
    x[S_PHI] += 0.5 * h * (x[_V + 2] - w)
    for i in range(4):
        x[S_WHEEL_ANGLE + i] += 0.5 * h * (x[_W + i] - rates[S_WHEEL_ANGLE + i])
    c, sn = math.cos(x[S_PHI]), math.sin(x[S_PHI])
    x[S_X] += 0.5 * h * (c * x[_V] - sn * x[_V + 1] - rates[S_X])
    x[S_Y] += 0.5 * h * (sn * x[_V] + c * x[_V + 1] - rates[S_Y])
