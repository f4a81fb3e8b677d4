"""Compiled slip model: the body and four free wheels on traction-limited rollers.

The model and its friction curve are described with its data, :mod:`mecanum_gym.scenario.traction`.
Its functions are update functions of the shape of :mod:`mecanum_gym.physics.dynamics`, ``f(t, x,
u, plant, out)`` (layouts ``S_*``, ``U_*``, ``P_*`` of :mod:`mecanum_gym.physics.layout`), called
after the actuator's part has written the motor torques to ``out[S_IMPULSE:]``.

The body and the four wheels are coupled by the contact forces along the roller axes. The contact
is stiff (``mu N / s_0`` over the reflected inertia is 10^3-10^5 1/s against a control period of
10 ms) and switches between sticking and sliding within a period. It is integrated by the
implicit-explicit midpoint rule (:func:`traction_midpoint_stage`, :func:`traction_midpoint_end`):
the contact forces implicitly, at the step's midpoint, the rest explicitly, by the explicit
midpoint rule:

    Y = y + (h / 2) f(y) + (h / 2) B f_c(P Y),   y+ = y + h f(Y) + h B f_c(P Y),

``f`` the rates without the contact (:func:`traction_rates`, with the disturbance at the step's
mid time for ``f(Y)``), ``P`` the slip (``s = P y``), ``f_c`` the contact law (diagonal, per
wheel) and ``B`` how the forces move body and wheels. The contact part alone is the implicit
midpoint rule (``Y`` is the mean of ``y`` and ``y+``): second order, A-stable, and its work over a
step is ``h f_c(s_Y) . s_Y <= 0`` exactly, so it never adds energy. It is not L-stable: where ``h``
is far beyond the contact's time constant (``mu`` of 10 and more at the default step), a sticking
wheel's slip rings about its equilibrium, decaying, instead of settling at once. Writing ``s_Y = P
Y``, the midpoint is four equations for the four slips, ``s_Y = P Y* + (h / 2) K0 f_c(s_Y)``
(``Y* = y + (h / 2) f(y)``) with ``K0 = P B = (R^2 / 2) (J M_b^-1 J^T + I / I_w)`` fixed per
robot, the stationarity condition of the strictly convex function

    Phi(s) = (s - P Y*)^T K0^-1 (s - P Y*) / 2 + (h / 2) sum_i mu N_i s_0 log cosh(s_i / s_0),

so it has one solution, which :func:`solve_contact` finds by Newton's method with a line search
on ``Phi``. The velocity-product terms are applied as a rotation of ``(v_x, v_y)``, orthogonal
exactly (:func:`_rotate_velocity`), which keeps their power zero, as in the equations.

The ground's force along each roller axis is integrated in ``S_GROUND_IMPULSE`` by the slip
model's step (the force at the end of each step).
"""

from __future__ import annotations

import math

import numpy as np

from mecanum_gym.physics.jit import inlined, jitted
from mecanum_gym.physics.layout import (
    NUM_WHEELS,
    P_CONTACT_GAIN,
    P_CONTACT_GAIN_INV,
    P_FRICTION,
    P_LEVER,
    P_LOADS,
    P_MASS,
    P_MU,
    P_RADIUS,
    P_SLIP_SCALE,
    P_WHEEL_INERTIA,
    P_YAW_INERTIA,
    S_BODY_VELOCITY,
    S_GROUND_IMPULSE,
    S_WHEEL_SPEED,
)
from mecanum_gym.physics.robot import net_torque, pose_rates

__all__ = [
    "CONTACT_FORCE",
    "CONTACT_ITERATIONS",
    "CONTACT_SLIP",
    "CONTACT_SLOPE",
    "CONTACT_TARGET",
    "CONTACT_TOLERANCE",
    "STEP_SCRATCH",
    "contact_at",
    "slip_velocity",
    "solve_contact",
    "traction_derivative",
    "traction_midpoint_end",
    "traction_midpoint_stage",
    "traction_rates",
]

_SQRT1_2 = 1.0 / math.sqrt(2.0)
#: Newton iterations of :func:`solve_contact` at most, and the residual of the slip equations
#: (m/s) below which it stops.
CONTACT_ITERATIONS = 40
CONTACT_TOLERANCE = 1e-10
#: Where :func:`solve_contact` reads the slips without the forces of the step (``c``), its first
#: guess and the forces and their slopes there, in its scratch array (4 entries each); it leaves
#: the solution's in the last three.
CONTACT_TARGET = 0
CONTACT_SLIP = 4
CONTACT_FORCE = 8
CONTACT_SLOPE = 12
# the rest of the scratch: the impulses of the step
_IMPULSE = 16
#: Scratch entries the slip model's step needs (:func:`traction_midpoint_stage`).
STEP_SCRATCH = 20
#: Halvings of the Newton step at most in the line search, and the Armijo constant.
LINE_SEARCH_HALVINGS = 40
ARMIJO = 1e-4
_V = S_BODY_VELOCITY
_W = S_WHEEL_SPEED


@inlined
def _slip_at(x: np.ndarray, plant: np.ndarray, out: np.ndarray, at: int) -> None:
    """``out[at:at+4] = (R / sqrt2) (J v - qdot)``: each contact point's velocity along its roller axis."""
    vx, vy, kw = x[_V], x[_V + 1], plant[P_LEVER] * x[_V + 2]
    out[at] = _SQRT1_2 * (-vx + vy + kw) - plant[P_RADIUS] * _SQRT1_2 * x[_W]
    out[at + 1] = _SQRT1_2 * (vx + vy - kw) - plant[P_RADIUS] * _SQRT1_2 * x[_W + 1]
    out[at + 2] = _SQRT1_2 * (-vx + vy - kw) - plant[P_RADIUS] * _SQRT1_2 * x[_W + 2]
    out[at + 3] = _SQRT1_2 * (vx + vy + kw) - plant[P_RADIUS] * _SQRT1_2 * x[_W + 3]


@inlined
def slip_velocity(x: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """``out = (R / sqrt2) (J v - qdot)``: each contact point's velocity along its roller axis, m/s."""
    _slip_at(x, plant, out, 0)


@inlined
def _add_contact_response(force: np.ndarray, at: int, plant: np.ndarray, out: np.ndarray) -> None:
    """``out += B f``: the accelerations that the roller-axis forces ``f = force[at:at+4]`` give."""
    f1, f2, f3, f4 = force[at], force[at + 1], force[at + 2], force[at + 3]
    out[_V] += _SQRT1_2 * (-f1 + f2 - f3 + f4) / plant[P_MASS]
    out[_V + 1] += _SQRT1_2 * (f1 + f2 + f3 + f4) / plant[P_MASS]
    out[_V + 2] += _SQRT1_2 * plant[P_LEVER] * (f1 - f2 - f3 + f4) / plant[P_YAW_INERTIA]
    arm = plant[P_RADIUS] * _SQRT1_2 / plant[P_WHEEL_INERTIA]
    for i in range(NUM_WHEELS):
        out[_W + i] -= arm * force[at + i]


@inlined
def traction_rates(t: float, x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """The body and four wheels with slip, without the contact forces: the step's explicit part.

    The part of ``dx/dt`` that :func:`traction_midpoint_stage` takes explicitly: the wheels'
    torques and viscous friction, the body's velocity-product terms and the pose rates. The contact
    forces ``-mu N tanh(s / s_0)`` of the slip velocities (:func:`slip_velocity`) and their rate of
    ``S_GROUND_IMPULSE`` are added by the step, implicitly (``out[S_GROUND_IMPULSE:]`` is 0 here).
    ``t`` is not used.
    """
    out[_V] = x[_V + 2] * x[_V + 1]
    out[_V + 1] = -x[_V + 2] * x[_V]
    out[_V + 2] = 0.0
    iw, d = plant[P_WHEEL_INERTIA], plant[P_FRICTION]
    for i in range(NUM_WHEELS):
        out[_W + i] = (net_torque(i, u, out) - d * x[_W + i]) / iw
        out[S_GROUND_IMPULSE + i] = 0.0
    pose_rates(x, out)


@jitted
def traction_derivative(t: float, x: np.ndarray, u: np.ndarray, plant: np.ndarray, out: np.ndarray) -> None:
    """:func:`traction_rates` compiled on its own, for :func:`mecanum_gym.physics.dynamics.derivative`.

    The slip model's integrator calls :func:`traction_rates` inline (a call passes every array as a
    reference-counted struct, which costs more than the arithmetic).
    """
    traction_rates(t, x, u, plant, out)


@inlined
def _log_cosh_change(a: float, delta: float) -> float:
    """``log cosh(a + delta) - log cosh(a)``, without the cancellation of the difference.

    ``log(cosh delta + tanh(a) sinh delta)``, written as ``log1p(2 sinh^2(delta / 2) + tanh(a) sinh
    delta)`` for the small changes of Newton's last steps (``|delta| <= 1``, where the argument stays
    above ``e^-1 - 1``); beyond, directly as ``|b| - |a| + log1p(e^(-2|b|)) - log1p(e^(-2|a|))``, ``b
    = a + delta`` (the first form would cancel to round-off, or below -1, where ``tanh(a) = -+1``).
    """
    if abs(delta) > 1.0:
        b, c = abs(a + delta), abs(a)
        return b - c + math.log1p(math.exp(-2.0 * b)) - math.log1p(math.exp(-2.0 * c))
    half = math.sinh(0.5 * delta)
    return math.log1p(2.0 * half * half + math.tanh(a) * math.sinh(delta))


@inlined
def _force_and_slope(slip: float, bound: float, inv_scale: float) -> tuple[float, float]:
    """One wheel's contact force ``-bound tanh(slip / s_0)`` and its slope ``-(bound / s_0) (1 - tanh^2)``.

    ``bound`` is ``mu N_i``, ``inv_scale`` is ``1 / s_0``.
    """
    z = slip * inv_scale
    e = math.expm1(-2.0 * abs(z))
    slope = math.copysign(-e / (2.0 + e), z)
    return -bound * slope, -bound * inv_scale * (1.0 - slope * slope)


# The contact solve keeps its 4-vectors (tuples) and 4x4 matrices (16-tuples, row-major) in local
# variables: read from ``work`` and ``plant`` once, they stay in registers, where entries of arrays
# that may alias one another are stored and loaded again at each use. Every value is computed by
# the same operations in the same order as by the loops over the scratch that they replace.
Vector = tuple[float, float, float, float]


@inlined
def _vector(a: np.ndarray, at: int) -> Vector:
    """``a[at:at+4]`` as a tuple."""
    return a[at], a[at + 1], a[at + 2], a[at + 3]


@inlined
def _matrix(a: np.ndarray, at: int) -> tuple[float, ...]:
    """The row-major 4x4 matrix ``a[at:at+16]`` as a 16-tuple."""
    return _vector(a, at) + _vector(a, at + 4) + _vector(a, at + 8) + _vector(a, at + 12)


@inlined
def _store(a: np.ndarray, at: int, v: Vector) -> None:
    """``a[at:at+4] = v``."""
    a[at], a[at + 1], a[at + 2], a[at + 3] = v


@inlined
def _dot(a: Vector, b: Vector) -> float:
    """``a . b``, summed from 0 in index order."""
    return 0.0 + a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]


@inlined
def _times(m: tuple[float, ...], v: Vector) -> Vector:
    """``m v`` of the row-major 16-tuple ``m``, each entry summed from 0 in column order."""
    return (
        _dot((m[0], m[1], m[2], m[3]), v),
        _dot((m[4], m[5], m[6], m[7]), v),
        _dot((m[8], m[9], m[10], m[11]), v),
        _dot((m[12], m[13], m[14], m[15]), v),
    )


@inlined
def _bounds(plant: np.ndarray) -> Vector:
    """``mu N_i`` of each wheel: the largest force its contact can carry."""
    mu, loads = plant[P_MU], _vector(plant, P_LOADS)
    return mu * loads[0], mu * loads[1], mu * loads[2], mu * loads[3]


@inlined
def _forces(s: Vector, bound: Vector, inv_scale: float) -> tuple[Vector, Vector]:
    """The contact forces at the slips ``s`` and their slopes (:func:`_force_and_slope` of each wheel)."""
    f0, g0 = _force_and_slope(s[0], bound[0], inv_scale)
    f1, g1 = _force_and_slope(s[1], bound[1], inv_scale)
    f2, g2 = _force_and_slope(s[2], bound[2], inv_scale)
    f3, g3 = _force_and_slope(s[3], bound[3], inv_scale)
    return (f0, f1, f2, f3), (g0, g1, g2, g3)


@inlined
def _contact_residual(
    s: Vector, c: Vector, f: Vector, gain: tuple[float, ...], h: float
) -> tuple[Vector, float]:
    """``r = s - c - h K0 f`` of the slips ``s`` and forces ``f`` (``gain`` is ``K0``), and ``max |r_i|``."""
    k = _times(gain, f)
    r = (s[0] - c[0] - h * k[0], s[1] - c[1] - h * k[1], s[2] - c[2] - h * k[2], s[3] - c[3] - h * k[3])
    largest = max(max(max(max(0.0, abs(r[0])), abs(r[1])), abs(r[2])), abs(r[3]))
    return r, largest


@inlined
def _newton_step(h: float, k: tuple[float, ...], g: Vector, r: Vector) -> Vector:
    """The step ``d`` that solves ``(I - h K0 G) d = -r`` (``k`` is ``K0``, ``G = diag(g)``).

    LU factors without pivoting (see :func:`solve_contact`), written out: ``a_ij`` are the entries
    as elimination leaves them, ``p_i`` the reciprocals of the pivots.
    """
    g0, g1, g2, g3 = g
    a00, a01, a02, a03 = 1.0 - h * k[0] * g0, 0.0 - h * k[1] * g1, 0.0 - h * k[2] * g2, 0.0 - h * k[3] * g3
    a10, a11, a12, a13 = 0.0 - h * k[4] * g0, 1.0 - h * k[5] * g1, 0.0 - h * k[6] * g2, 0.0 - h * k[7] * g3
    a20, a21, a22, a23 = 0.0 - h * k[8] * g0, 0.0 - h * k[9] * g1, 1.0 - h * k[10] * g2, 0.0 - h * k[11] * g3
    a30, a31, a32, a33 = (
        0.0 - h * k[12] * g0,
        0.0 - h * k[13] * g1,
        0.0 - h * k[14] * g2,
        1.0 - h * k[15] * g3,
    )
    p0 = 1.0 / a00
    a10, a20, a30 = a10 * p0, a20 * p0, a30 * p0
    a11, a12, a13 = a11 - a10 * a01, a12 - a10 * a02, a13 - a10 * a03
    a21, a22, a23 = a21 - a20 * a01, a22 - a20 * a02, a23 - a20 * a03
    a31, a32, a33 = a31 - a30 * a01, a32 - a30 * a02, a33 - a30 * a03
    p1 = 1.0 / a11
    a21, a31 = a21 * p1, a31 * p1
    a22, a23 = a22 - a21 * a12, a23 - a21 * a13
    a32, a33 = a32 - a31 * a12, a33 - a31 * a13
    p2 = 1.0 / a22
    a32 = a32 * p2
    a33 = a33 - a32 * a23
    p3 = 1.0 / a33
    y0 = -r[0]
    y1 = -r[1] - a10 * y0
    y2 = -r[2] - a20 * y0 - a21 * y1
    y3 = -r[3] - a30 * y0 - a31 * y1 - a32 * y2
    d3 = y3 * p3
    d2 = (y2 - a23 * d3) * p2
    d1 = (y1 - a12 * d2 - a13 * d3) * p1
    d0 = (y0 - a01 * d1 - a02 * d2 - a03 * d3) * p0
    return d0, d1, d2, d3


@inlined
def _line_search(h: float, plant: np.ndarray, s: Vector, d: Vector, r: Vector, f: Vector) -> float:
    """The fraction ``2^-k`` of the Newton step ``d`` from ``s`` at which ``Phi`` falls by Armijo's rule.

    ``r`` and ``f`` are the residual and the forces at ``s`` (see :func:`solve_contact`).
    """
    mu, scale = plant[P_MU], plant[P_SLIP_SCALE]
    inv_scale = 1.0 / scale
    # Phi(s + a d) - Phi(s) = a (slope + h d.f) + a^2 d.K0^-1 d / 2 + h sum mu N s0 (log cosh change),
    # slope = d.K0^-1 r < 0 (K0^-1 (s - c) = K0^-1 r + h f)
    inverse = _matrix(plant, P_CONTACT_GAIN_INV)
    slope, curvature, along = _dot(_times(inverse, r), d), _dot(_times(inverse, d), d), _dot(d, f)
    step = 1.0
    for _ in range(LINE_SEARCH_HALVINGS):
        fall = step * (slope + h * along) + 0.5 * step * step * curvature
        for i in range(NUM_WHEELS):
            change = _log_cosh_change(s[i] * inv_scale, step * d[i] * inv_scale)
            fall += h * mu * plant[P_LOADS + i] * scale * change
        if fall <= ARMIJO * step * slope:
            break
        step *= 0.5
    return step


@inlined
def solve_contact(h: float, plant: np.ndarray, work: np.ndarray) -> None:
    """The slips that solve ``s = c + h K0 f_c(s)``, their forces and slopes, in ``work``, from a guess.

    On entry ``work`` holds ``c`` at :data:`CONTACT_TARGET` and the guess, the forces and the
    slopes ``df_c/ds`` there at :data:`CONTACT_SLIP`, :data:`CONTACT_FORCE` and
    :data:`CONTACT_SLOPE` (4 entries each); on return the last three hold the solution's. Newton's
    method on the residual ``r = s - c - h K0 f_c(s)``: the step ``d`` solves ``(I - h K0 G) d =
    -r`` with ``G = diag(df_c/ds) <= 0``. The full step is taken if it halves ``max |r_i|``;
    otherwise ``d``, which is also Newton's step on ``Phi`` (gradient ``K0^-1 r``, Hessian ``K0^-1
    (I - h K0 G)``) and so a descent direction of it, is halved until ``Phi`` falls by the Armijo
    fraction of its slope (the fall computed as a sum of differences, exact to round-off however
    small): the safeguard that makes the iteration converge from any guess. Stops when every
    ``|r_i|`` is at most :data:`CONTACT_TOLERANCE`. No pivoting is needed: every leading principal
    minor of ``I - h K0 G`` is ``det(I + h |G|^(1/2) K0 |G|^(1/2))`` of a block of the symmetric
    positive definite ``K0``, positive. ``work`` holds at least :data:`STEP_SCRATCH` entries
    (offsets, not views: a view costs reference counting).
    """
    bound, inv_scale = _bounds(plant), 1.0 / plant[P_SLIP_SCALE]
    gain = _matrix(plant, P_CONTACT_GAIN)
    c = _vector(work, CONTACT_TARGET)
    s, f, g = _vector(work, CONTACT_SLIP), _vector(work, CONTACT_FORCE), _vector(work, CONTACT_SLOPE)
    r, largest = _contact_residual(s, c, f, gain, h)
    for _ in range(CONTACT_ITERATIONS):
        if largest <= CONTACT_TOLERANCE:
            break
        d = _newton_step(h, gain, g, r)
        trial = (s[0] + d[0], s[1] + d[1], s[2] + d[2], s[3] + d[3])
        trial_f, trial_g = _forces(trial, bound, inv_scale)
        trial_r, trial_largest = _contact_residual(trial, c, trial_f, gain, h)
        if not trial_largest <= 0.5 * largest:  # (not >: a NaN residual goes to the line search)
            step = _line_search(h, plant, s, d, r, f)
            if step != 1.0:  # at the full step, s + 1.0 d is the trial point, whose forces are known
                s = (s[0] + step * d[0], s[1] + step * d[1], s[2] + step * d[2], s[3] + step * d[3])
                f, g = _forces(s, bound, inv_scale)
                r, largest = _contact_residual(s, c, f, gain, h)
                continue
        s, f, g, r, largest = trial, trial_f, trial_g, trial_r, trial_largest
    _store(work, CONTACT_SLIP, s)
    _store(work, CONTACT_FORCE, f)
    _store(work, CONTACT_SLOPE, g)


@inlined
def contact_at(x: np.ndarray, plant: np.ndarray, work: np.ndarray) -> None:
    """The slips at ``x``, their forces and slopes, into ``work``: a guess for :func:`solve_contact`."""
    _slip_at(x, plant, work, CONTACT_SLIP)
    f, g = _forces(_vector(work, CONTACT_SLIP), _bounds(plant), 1.0 / plant[P_SLIP_SCALE])
    _store(work, CONTACT_FORCE, f)
    _store(work, CONTACT_SLOPE, g)


@inlined
def _rotate_velocity(x: np.ndarray, w: float, h: float) -> None:
    """Rotate ``x``'s ``(v_x, v_y)`` by ``-w h``: the velocity-product terms over ``h`` at yaw rate ``w``.

    The rotation is the Cayley transform ``(I - A / 2)^-1 (I + A / 2)`` of ``A = -w h [[0, -1], [1,
    0]]``: orthogonal exactly, so that the velocity products' power stays zero, as in the equations,
    and its angle ``2 atan(w h / 2)`` is ``w h`` to third order, within the step's second order.
    """
    a = w * h
    q = 1.0 / (1.0 + 0.25 * a * a)
    c, sn = (1.0 - 0.25 * a * a) * q, a * q
    vx, vy = x[_V], x[_V + 1]
    x[_V] = c * vx + sn * vy
    x[_V + 1] = -sn * vx + c * vy


@inlined
def traction_midpoint_stage(
    x: np.ndarray, rates: np.ndarray, h: float, plant: np.ndarray, work: np.ndarray, stage: np.ndarray
) -> None:
    """The midpoint ``Y`` of a step of ``h`` of the slip model from ``x`` (module docstring), into ``stage``.

    ``Y = x + (h / 2) f(x) + (h / 2) B f_c(P Y)``: ``rates`` is :func:`traction_rates`' part of
    ``dx/dt`` at ``x`` (with the actuator's), taken explicitly; the contact forces are solved
    implicitly at ``Y``. Newton's method starts from the slips, forces and slopes in ``work``
    (:func:`contact_at` of ``x``, or the midpoint of the step before) and leaves ``Y``'s there, for
    :func:`traction_midpoint_end`. ``work`` holds at least :data:`STEP_SCRATCH` entries.
    """
    half = 0.5 * h
    for i in range(x.shape[0]):
        stage[i] = x[i] + half * rates[i]
    stage[_V], stage[_V + 1] = x[_V], x[_V + 1]  # the velocity products as a rotation instead
    _rotate_velocity(stage, x[_V + 2], half)
    _slip_at(stage, plant, work, CONTACT_TARGET)  # P Y*: the slips without the forces of the step
    solve_contact(half, plant, work)
    for i in range(NUM_WHEELS):
        work[_IMPULSE + i] = half * work[CONTACT_FORCE + i]
    _add_contact_response(work, _IMPULSE, plant, stage)


@inlined
def traction_midpoint_end(
    x: np.ndarray, rates: np.ndarray, h: float, plant: np.ndarray, work: np.ndarray, stage: np.ndarray
) -> None:
    """The end ``x + h f(Y) + h B f_c(P Y)`` of the step whose midpoint ``Y`` is in ``stage``, in place.

    ``rates`` is :func:`traction_rates`' part of ``dx/dt`` at ``Y`` (at the step's mid time)
    and ``work`` as :func:`traction_midpoint_stage` left it, with ``Y``'s contact forces, which
    ``S_GROUND_IMPULSE`` integrates.
    """
    vx, vy = x[_V], x[_V + 1]
    for i in range(x.shape[0]):
        x[i] += h * rates[i]
    # the velocity products as the rotation by Y's yaw rate, in two halves about the contact's impulse
    x[_V], x[_V + 1] = vx, vy
    _rotate_velocity(x, stage[_V + 2], 0.5 * h)
    for i in range(NUM_WHEELS):
        work[_IMPULSE + i] = h * work[CONTACT_FORCE + i]
        x[S_GROUND_IMPULSE + i] += work[_IMPULSE + i]
    _add_contact_response(work, _IMPULSE, plant, x)
    _rotate_velocity(x, stage[_V + 2], 0.5 * h)
