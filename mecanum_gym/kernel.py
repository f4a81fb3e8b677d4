"""The compiled physics kernel: every equation of the simulation, written once, for a batch of robots.

Each function works on arrays whose leading axis is the batch (one row per robot). The single env is
a batch of one and the vector env a batch of N; both call the functions here, nothing else
integrates the robot.

State of one row: ``(w1, w2, w3, w4, x, y, phi, vx, vy, w)`` (``STATE_*``): wheel speeds, pose
and body-frame velocity. The true plant of the ``paper`` dynamics is

    M qddot + D qdot = u - tau_d(t),        pdot = Rot(phi) F qdot,

integrated with the classical fourth-order Runge-Kutta method on ``substeps`` equal physics steps
per control period, under a zero-order hold on the control torque ``u``; its body velocity is
``F qdot``. The ``newton_euler`` rigid body is integrated the same way (its wheel speeds are
``J v``); the ``traction`` model with ROS2 (see :mod:`mecanum_gym.body_dynamics`). The time-varying
disturbance is evaluated at the stage times, so a smooth disturbance keeps the order; white noise
is held over the control period.

Random numbers drawn during an episode (white-noise disturbance, sensor noise) come from a
counter-based generator: ``normal(key, step, channel)``, with a key drawn per episode from the env's
``np_random``. A row's draws therefore do not depend on the batch it is simulated in.

Numbers encode the kinds of trajectory and disturbance; :mod:`mecanum_gym.trajectories` and
:mod:`mecanum_gym.disturbances` build the rows from named objects.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from mecanum_gym.body_dynamics import (
    BODY_FRICTION,
    BODY_RADIUS,
    BODY_WHEEL_INERTIA,
    DYNAMICS_NEWTON_EULER,
    DYNAMICS_PAPER,
    newton_euler_derivative,
    ros2_step,
    slip_velocity,
    wheel_speeds_of,
)
from mecanum_gym.observation import FLOAT32_MAX, WHEEL_SPEED_SCALE

# State layout of one row.
STATE_WHEELS = 0
STATE_POSE = 4
STATE_VELOCITY = 7
STATE_SIZE = 10
#: The entries the paper's equations integrate (wheel speeds and pose).
_PAPER_SIZE = 7

# Trajectory rows: [kind, heading0, heading_rate, p0, p1, ...].
TRAJ_COLS = 24
TRAJ_CIRCLE = 0
TRAJ_FIGURE_EIGHT = 1
TRAJ_SQUARE = 2
TRAJ_LINE = 3
TRAJ_RANDOM = 4
RANDOM_HARMONICS = 3

# Disturbance rows: [kind, amplitude, frequency, phase, t_start, t_end, mask1..mask4].
DIST_COLS = 10
DIST_NONE = 0
DIST_SINE = 1
DIST_RECT = 2
DIST_SQUARE_WAVE = 3
DIST_WHITE_NOISE = 4

# Layout of the float64 config vector shared by all rows.
CFG_DT = 0
CFG_SUBSTEPS = 1
CFG_TORQUE_LIMIT = 2
CFG_ERROR_BOUND = 3
CFG_POSITION_SCALE = 4
CFG_HEADING_SCALE = 5
CFG_EFFORT_WEIGHT = 6
CFG_RATE_WEIGHT = 7
CFG_NOISE_POSITION = 8
CFG_NOISE_HEADING = 9
CFG_NOISE_WHEEL = 10
CFG_DYNAMICS = 11
CFG_SLIP_TOLERANCE = 12
CFG_SIZE = 13

# Status codes written by step_batch.
STATUS_OK = 0
STATUS_ERROR_BOUND = 1
STATUS_NON_FINITE = 2
STATUS_BAD_ACTION = 3

_CHANNEL_SENSOR = 1000

#: Rows of the scratch array the kernel functions share (no allocation per robot and step).
WORK_ROWS = 14
#: Columns of that scratch array.
WORK_COLS = 16

_jit = numba.njit(cache=True, fastmath=False, nogil=True)


@_jit
def _mix64(z: np.uint64) -> np.uint64:
    """SplitMix64 finaliser: a bijective 64-bit hash."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@_jit
def counter_normal(key: np.uint64, step: np.int64, channel: np.int64) -> float:
    """A standard normal draw that depends only on ``(key, step, channel)`` (Box-Muller)."""
    h = _mix64(key ^ _mix64(np.uint64(step) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(channel)))
    g = _mix64(h + np.uint64(0x632BE59BD9B4E019))
    u1 = ((h >> np.uint64(11)) + np.uint64(1)) * (1.0 / 9007199254740993.0)
    u2 = (g >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@_jit
def reference(traj: np.ndarray, t: float, out: np.ndarray) -> None:
    """Reference pose, velocity and acceleration at time ``t``: ``out = (p, pdot, pddot)``, 9 values."""
    kind = int(traj[0])
    p = traj[3:]
    x = y = vx = vy = ax = ay = 0.0
    if kind == TRAJ_CIRCLE:
        r, om, cx, cy, ph = p[0], p[1], p[2], p[3], p[4]
        a = om * t + ph
        s, c = math.sin(a), math.cos(a)
        x, y = cx + r * s, cy + r * c
        vx, vy = r * om * c, -r * om * s
        ax, ay = -r * om * om * s, -r * om * om * c
    elif kind == TRAJ_FIGURE_EIGHT:
        a, om, cx, cy = p[0], p[1], p[2], p[3]
        s1, c1 = math.sin(om * t), math.cos(om * t)
        s2, c2 = math.sin(2.0 * om * t), math.cos(2.0 * om * t)
        x, y = cx + a * s1, cy + 0.5 * a * s2
        vx, vy = a * om * c1, a * om * c2
        ax, ay = -a * om * om * s1, -2.0 * a * om * om * s2
    elif kind == TRAJ_SQUARE:
        side, speed, cx, cy = p[0], p[1], p[2], p[3]
        d = (speed * t) % (4.0 * side)
        edge = min(int(d // side), 3)
        r = d - edge * side
        x0, y0 = cx - 0.5 * side, cy - 0.5 * side
        if edge == 0:
            x, y, vx, vy = x0 + r, y0, speed, 0.0
        elif edge == 1:
            x, y, vx, vy = x0 + side, y0 + r, 0.0, speed
        elif edge == 2:
            x, y, vx, vy = x0 + side - r, y0 + side, -speed, 0.0
        else:
            x, y, vx, vy = x0, y0 + side - r, 0.0, -speed
    elif kind == TRAJ_LINE:
        x, y = p[0] + p[2] * t, p[1] + p[3] * t
        vx, vy = p[2], p[3]
    elif kind == TRAJ_RANDOM:
        n = RANDOM_HARMONICS
        x, y = p[6 * n], p[6 * n + 1]
        for k in range(n):
            for axis in range(2):
                amp = p[3 * n * axis + k]
                om = p[3 * n * axis + n + k]
                ph = p[3 * n * axis + 2 * n + k]
                s, c = math.sin(om * t + ph), math.cos(om * t + ph)
                pos, vel, acc = amp * (s - math.sin(ph)), amp * om * c, -amp * om * om * s
                if axis == 0:
                    x += pos
                    vx += vel
                    ax += acc
                else:
                    y += pos
                    vy += vel
                    ay += acc
    out[0], out[1], out[2] = x, y, traj[1] + traj[2] * t
    out[3], out[4], out[5] = vx, vy, traj[2]
    out[6], out[7], out[8] = ax, ay, 0.0


@_jit
def reference_series(traj: np.ndarray, times: np.ndarray, out: np.ndarray) -> None:
    """:func:`reference` at each of ``times``, into ``out`` of shape ``(len(times), 9)``."""
    for k in range(times.shape[0]):
        reference(traj, times[k], out[k])


@_jit
def smooth_disturbance(dist: np.ndarray, t: float, t_piece: float, out: np.ndarray) -> None:
    """Sum of the deterministic disturbance torques at time ``t`` (N m per wheel) into ``out``.

    Which terms are on, and the sign of a square wave, are read at ``t_piece``, a time inside the
    same continuous piece of the disturbance (see :func:`next_edge`), so that a stage on a jump
    takes the value of the piece being integrated.
    """
    for j in range(4):
        out[j] = 0.0
    for k in range(dist.shape[0]):
        row = dist[k]
        kind = int(row[0])
        if kind in (DIST_NONE, DIST_WHITE_NOISE) or not row[4] <= t_piece <= row[5]:
            continue
        if kind == DIST_SINE:
            value = row[1] * math.sin(row[2] * t + row[3])
        elif kind == DIST_RECT:
            value = row[1]
        else:  # DIST_SQUARE_WAVE
            value = row[1] if math.sin(row[2] * t_piece + row[3]) >= 0.0 else -row[1]
        for j in range(4):
            out[j] += value * row[6 + j]


@_jit
def next_edge(dist: np.ndarray, ta: float, tb: float) -> float:
    """The first jump of the deterministic disturbance in ``(ta, tb)``, or ``tb``.

    Jumps are the window edges of every term and the sign changes of square waves.
    """
    best = tb
    for k in range(dist.shape[0]):
        row = dist[k]
        kind = int(row[0])
        if kind in (DIST_NONE, DIST_WHITE_NOISE):
            continue
        for edge in (row[4], row[5]):
            if ta < edge < best:
                best = edge
        w = row[2]
        if kind == DIST_SQUARE_WAVE and w != 0.0:
            # zeros of sin(w t + phase): t = (j pi - phase) / w, the first one after ta
            turns = (w * ta + row[3]) / math.pi
            j = math.floor(turns) + 1.0 if w > 0.0 else math.ceil(turns) - 1.0
            zero = (j * math.pi - row[3]) / w
            if ta < zero < best:
                best = zero
    return best


@_jit
def held_noise(dist: np.ndarray, t: float, key: np.uint64, step: np.int64, out: np.ndarray) -> None:
    """White-noise disturbance torque held over control step ``step`` (starting at ``t``)."""
    for j in range(4):
        out[j] = 0.0
    for k in range(dist.shape[0]):
        row = dist[k]
        if int(row[0]) != DIST_WHITE_NOISE or not row[4] <= t < row[5]:
            continue
        for j in range(4):
            if row[6 + j] != 0.0:
                out[j] += row[1] * row[6 + j] * counter_normal(key, step, 4 * k + j)


@_jit
def _derivative(
    s: np.ndarray,
    torque: np.ndarray,
    minv: np.ndarray,
    fkin: np.ndarray,
    friction: float,
    out: np.ndarray,
) -> None:
    """``out = d/dt (qdot, pose)`` for net wheel torque ``torque`` (control minus disturbance)."""
    for i in range(4):
        acc = 0.0
        for j in range(4):
            acc += minv[i, j] * (torque[j] - friction * s[j])
        out[i] = acc
    vx = fkin[0, 0] * s[0] + fkin[0, 1] * s[1] + fkin[0, 2] * s[2] + fkin[0, 3] * s[3]
    vy = fkin[1, 0] * s[0] + fkin[1, 1] * s[1] + fkin[1, 2] * s[2] + fkin[1, 3] * s[3]
    w = fkin[2, 0] * s[0] + fkin[2, 1] * s[1] + fkin[2, 2] * s[2] + fkin[2, 3] * s[3]
    c, sn = math.cos(s[6]), math.sin(s[6])
    out[4] = c * vx - sn * vy
    out[5] = sn * vx + c * vy
    out[6] = w


@_jit
def _piece_disturbance(
    dist: np.ndarray,
    ta: float,
    tb: float,
    noise: np.ndarray,
    weight: float,
    mean_dist: np.ndarray,
    d0: np.ndarray,
    dm: np.ndarray,
    d1: np.ndarray,
) -> None:
    """The disturbance at the start, middle and end of a piece free of jumps into ``d0, dm, d1``.

    Adds ``weight`` times its Simpson mean over the piece to ``mean_dist``.
    """
    mid = ta + 0.5 * (tb - ta)
    smooth_disturbance(dist, ta, mid, d0)
    smooth_disturbance(dist, mid, mid, dm)
    smooth_disturbance(dist, tb, mid, d1)
    for j in range(4):
        d0[j] += noise[j]
        dm[j] += noise[j]
        d1[j] += noise[j]
        mean_dist[j] += weight * (d0[j] + 4.0 * dm[j] + d1[j]) / 6.0


@_jit
def _rigid_derivative(
    kind: int,
    s: np.ndarray,
    torque: np.ndarray,
    minv: np.ndarray,
    fkin: np.ndarray,
    friction: float,
    body: np.ndarray,
    weight: float,
    mean_force: np.ndarray,
    out: np.ndarray,
) -> None:
    """The derivative of a rigid model; adds ``weight`` times the ground's roller-axis force to ``mean_force``.

    That force follows from each wheel's balance, ``I_w qddot = u - tau_d - D qdot - (R/sqrt2) f``.
    """
    if kind == DYNAMICS_PAPER:
        _derivative(s, torque, minv, fkin, friction, out)
    else:
        newton_euler_derivative(s, torque, body, out)
    arm = math.sqrt(2.0) / body[BODY_RADIUS]
    d, iw = body[BODY_FRICTION], body[BODY_WHEEL_INERTIA]
    for j in range(4):
        mean_force[j] += weight * arm * (torque[j] - d * s[j] - iw * out[j])


@_jit
def _rk4_piece(
    kind: int,
    s: np.ndarray,
    u: np.ndarray,
    ta: float,
    tb: float,
    minv: np.ndarray,
    fkin: np.ndarray,
    friction: float,
    body: np.ndarray,
    dist: np.ndarray,
    noise: np.ndarray,
    weight: float,
    mean_dist: np.ndarray,
    mean_force: np.ndarray,
    work: np.ndarray,
) -> None:
    """One classical RK4 step of a rigid model from ``ta`` to ``tb``, a piece free of disturbance jumps.

    Adds ``weight`` times the Simpson mean of the disturbance over the piece to ``mean_dist`` and
    the RK4-weighted mean of the ground forces to ``mean_force``.
    """
    h = tb - ta
    n = _PAPER_SIZE if kind == DYNAMICS_PAPER else STATE_SIZE
    k1, k2, k3, k4, tmp = work[0, :n], work[1, :n], work[2, :n], work[3, :n], work[4, :n]
    d0, dm, d1, net = work[5, :4], work[6, :4], work[7, :4], work[8, :4]
    _piece_disturbance(dist, ta, tb, noise, weight, mean_dist, d0, dm, d1)
    for j in range(4):
        net[j] = u[j] - d0[j]
    _rigid_derivative(kind, s, net, minv, fkin, friction, body, weight / 6.0, mean_force, k1)
    for i in range(n):
        tmp[i] = s[i] + 0.5 * h * k1[i]
    for j in range(4):
        net[j] = u[j] - dm[j]
    _rigid_derivative(kind, tmp, net, minv, fkin, friction, body, weight / 3.0, mean_force, k2)
    for i in range(n):
        tmp[i] = s[i] + 0.5 * h * k2[i]
    _rigid_derivative(kind, tmp, net, minv, fkin, friction, body, weight / 3.0, mean_force, k3)
    for i in range(n):
        tmp[i] = s[i] + h * k3[i]
    for j in range(4):
        net[j] = u[j] - d1[j]
    _rigid_derivative(kind, tmp, net, minv, fkin, friction, body, weight / 6.0, mean_force, k4)
    for i in range(n):
        s[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


#: Bounds of the step-size change per ROS2 step, and the safety factor of the step-size control.
_GROW, _SHRINK, _SAFETY = 4.0, 0.2, 0.9
#: The smallest ROS2 step as a fraction of the piece: the step-size control stops shrinking there.
_MIN_FRACTION = 1e-6


@_jit
def _ros2_piece(
    s: np.ndarray,
    u: np.ndarray,
    ta: float,
    tb: float,
    body: np.ndarray,
    tolerance: float,
    dist: np.ndarray,
    noise: np.ndarray,
    weight: float,
    mean_dist: np.ndarray,
    mean_force: np.ndarray,
    work: np.ndarray,
) -> None:
    """The slip model from ``ta`` to ``tb`` (a piece free of disturbance jumps) by adaptive ROS2 steps.

    The first step tries the whole piece; a step whose error norm exceeds 1 is rejected and
    retried shorter, an accepted one proposes the next, ``h * clip(0.9 / sqrt(err), 0.2, 4)``
    (the error estimate is of order 2). Every draw of the step sequence depends on the row alone.
    """
    n = s.shape[0]
    trial = work[2, :n]
    d0, dm, d1, net0, net1 = work[8, :4], work[9, :4], work[10, :4], work[11, :4], work[12, :4]
    force = work[2, n : n + 4]
    _piece_disturbance(dist, ta, tb, noise, weight, mean_dist, d0, dm, d1)
    mid = ta + 0.5 * (tb - ta)
    length = tb - ta
    h = length
    t = ta
    for j in range(4):
        net1[j] = u[j] - d0[j]
    while t < tb:
        t_end = tb if t + h >= tb else t + h
        step = t_end - t
        for j in range(4):
            net0[j] = net1[j]
        smooth_disturbance(dist, t_end, mid, d1)
        for j in range(4):
            d1[j] = u[j] - d1[j] - noise[j]
        err = ros2_step(s, net0, d1, step, body, tolerance, trial, force, work)
        if err <= 1.0 or h <= _MIN_FRACTION * length:
            for i in range(n):
                s[i] = trial[i]
            for j in range(4):
                mean_force[j] += (step / length) * weight * force[j]
                net1[j] = d1[j]
            t = t_end
        else:
            for j in range(4):
                net1[j] = net0[j]
        h = step * min(_GROW, max(_SHRINK, _SAFETY / math.sqrt(max(err, 1e-12))))
        h = max(h, _MIN_FRACTION * length)


@_jit
def integrate_control_period(
    kind: int,
    s: np.ndarray,
    u: np.ndarray,
    step: np.int64,
    dt: float,
    substeps: int,
    minv: np.ndarray,
    fkin: np.ndarray,
    friction: float,
    body: np.ndarray,
    tolerance: float,
    dist: np.ndarray,
    noise: np.ndarray,
    mean_dist: np.ndarray,
    mean_force: np.ndarray,
    work: np.ndarray,
) -> None:
    """Advance one row's state ``s`` in place over control step ``step``.

    ``kind`` is the body model (``DYNAMICS_*``): the rigid ones are integrated with RK4, the slip
    model with adaptive ROS2 steps good to ``tolerance``. ``u`` is held; the applied disturbance is ``smooth_disturbance(t) + noise``.
    A physics step that contains a jump of the disturbance (a window edge, a square wave's switch)
    is split at the jump, so the order of the method is kept. The mean disturbance over the period
    is written to ``mean_dist``, the mean ground force along each roller axis to ``mean_force``.
    Step boundaries are computed from the step index, so the end of one physics step is bit for
    bit the start of the next. The entries a model does not integrate are set from the others
    (``v = F qdot`` for ``paper``, ``qdot = J v`` for ``newton_euler``). ``work`` is scratch space,
    ``(WORK_ROWS, WORK_COLS)``.
    """
    for j in range(4):
        mean_dist[j] = 0.0
        mean_force[j] = 0.0
    for n in range(substeps):
        ta = (step + n / substeps) * dt
        tb = (step + (n + 1.0) / substeps) * dt
        while ta < tb:
            te = next_edge(dist, ta, tb)
            weight = (te - ta) / dt
            if kind == DYNAMICS_PAPER or kind == DYNAMICS_NEWTON_EULER:
                _rk4_piece(
                    kind, s, u, ta, te, minv, fkin, friction, body, dist, noise, weight, mean_dist,
                    mean_force, work,
                )  # fmt: skip
            else:
                _ros2_piece(
                    s, u, ta, te, body, tolerance, dist, noise, weight, mean_dist,
                    mean_force, work,
                )  # fmt: skip
            ta = te
    if kind == DYNAMICS_PAPER:
        for r in range(3):
            acc = 0.0
            for j in range(4):
                acc += fkin[r, j] * s[STATE_WHEELS + j]
            s[STATE_VELOCITY + r] = acc
    elif kind == DYNAMICS_NEWTON_EULER:
        wheel_speeds_of(s, body, s[STATE_WHEELS : STATE_WHEELS + 4])


@_jit
def wrap_angle(a: float) -> float:
    """Wrap an angle to ``[-pi, pi)``."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@_jit
def observe(
    s: np.ndarray,
    step: np.int64,
    traj: np.ndarray,
    key: np.uint64,
    config: np.ndarray,
    obs: np.ndarray,
    ref_pose: np.ndarray,
    ref: np.ndarray,
) -> float:
    """Write one row's float32 observation at control step ``step``; return the position error (m).

    ``ref_pose`` receives the reference pose; ``ref`` (9 values) is scratch space. Sensor noise
    (from ``config``) is added to the measured pose and wheel speeds; the returned error is the
    true one.
    """
    t = step * config[CFG_DT]
    reference(traj, t, ref)
    ex, ey = ref[0] - s[4], ref[1] - s[5]
    ephi = wrap_angle(ref[2] - s[6])
    sp, sh, sw = config[CFG_NOISE_POSITION], config[CFG_NOISE_HEADING], config[CFG_NOISE_WHEEL]
    c = _CHANNEL_SENSOR
    phi_meas = s[6]
    if sp > 0.0:
        ex -= sp * counter_normal(key, step, c)
        ey -= sp * counter_normal(key, step, c + 1)
    if sh > 0.0:
        noise_phi = sh * counter_normal(key, step, c + 2)
        ephi = wrap_angle(ephi - noise_phi)
        phi_meas += noise_phi
    bound = config[CFG_ERROR_BOUND]
    obs[0] = min(max(ex, -bound), bound)
    obs[1] = min(max(ey, -bound), bound)
    obs[2] = ephi
    obs[3] = math.cos(phi_meas)
    obs[4] = math.sin(phi_meas)
    for i in range(6):
        obs[5 + i] = min(max(ref[3 + i], -FLOAT32_MAX), FLOAT32_MAX)
    for j in range(4):
        w = s[j]
        if sw > 0.0:
            w += sw * counter_normal(key, step, c + 3 + j)
        obs[11 + j] = min(max(w * WHEEL_SPEED_SCALE, -FLOAT32_MAX), FLOAT32_MAX)
    ref_pose[0], ref_pose[1], ref_pose[2] = ref[0], ref[1], ref[2]
    return math.sqrt((ref[0] - s[4]) ** 2 + (ref[1] - s[5]) ** 2)


@_jit
def observe_batch(
    rows: np.ndarray,
    state: np.ndarray,
    steps: np.ndarray,
    traj: np.ndarray,
    keys: np.ndarray,
    config: np.ndarray,
    obs: np.ndarray,
    ref_pose: np.ndarray,
) -> None:
    """:func:`observe` for the listed rows (used at reset)."""
    ref = np.empty(9)
    for i in rows:
        observe(state[i], steps[i], traj[i], keys[i], config, obs[i], ref_pose[i], ref)


@_jit
def first_bad_action(active: np.ndarray, action: np.ndarray) -> int:
    """The first active row with a non-finite action, or -1."""
    for i in range(action.shape[0]):
        if active[i]:
            for j in range(4):
                if not math.isfinite(action[i, j]):
                    return i
    return -1


@_jit
def step_rows(
    lo: int,
    hi: int,
    active: np.ndarray,
    action: np.ndarray,
    state: np.ndarray,
    steps: np.ndarray,
    minv: np.ndarray,
    fkin: np.ndarray,
    friction: np.ndarray,
    body: np.ndarray,
    traj: np.ndarray,
    dist: np.ndarray,
    keys: np.ndarray,
    config: np.ndarray,
    obs: np.ndarray,
    reward: np.ndarray,
    status: np.ndarray,
    ref_pose: np.ndarray,
    torque: np.ndarray,
    mean_dist: np.ndarray,
    traction: np.ndarray,
    slip: np.ndarray,
    saturated: np.ndarray,
) -> None:
    """Advance the active rows ``lo <= i < hi`` by one control period, in place.

    The action (normalised torques, finite: see :func:`first_bad_action`) is clipped to
    ``[-1, 1]`` and scaled by the torque limit, then held over the period. Writes the new state,
    observation, reward, status (``STATUS_*``), reference pose, applied torque, mean disturbance,
    mean ground force along each roller axis (``traction``), slip velocity at the end of the period
    and whether some torque was at the limit. A row whose state would stop being finite keeps its last
    finite state and gets ``STATUS_NON_FINITE``.
    """
    dt = config[CFG_DT]
    substeps = int(config[CFG_SUBSTEPS])
    limit = config[CFG_TORQUE_LIMIT]
    kind = int(config[CFG_DYNAMICS])
    tolerance = config[CFG_SLIP_TOLERANCE]
    work = np.empty((WORK_ROWS, WORK_COLS))
    u = np.empty(4)
    noise = np.empty(4)
    saved = np.empty(STATE_SIZE)
    ref = work[WORK_ROWS - 1]
    for i in range(lo, hi):
        if not active[i]:
            continue
        sat = False
        effort = 0.0
        rate = 0.0
        for j in range(4):
            a = action[i, j]
            if a >= 1.0 or a <= -1.0:
                sat = True
                a = 1.0 if a > 0.0 else -1.0
            effort += a * a
            rate += (a - torque[i, j] / limit) ** 2
            u[j] = a * limit
        held_noise(dist[i], steps[i] * dt, keys[i], steps[i], noise)
        s = state[i]
        saved[:] = s
        integrate_control_period(
            kind, s, u, steps[i], dt, substeps, minv[i], fkin[i], friction[i], body[i], tolerance,
            dist[i], noise, mean_dist[i], traction[i], work,
        )  # fmt: skip
        finite = True
        for k in range(STATE_SIZE):
            if not math.isfinite(s[k]):
                finite = False
        if not finite:
            s[:] = saved
            status[i] = STATUS_NON_FINITE
            reward[i] = 0.0
            observe(s, steps[i], traj[i], keys[i], config, obs[i], ref_pose[i], ref)
            continue
        steps[i] += 1
        slip_velocity(s, body[i], slip[i])
        for j in range(4):
            torque[i, j] = u[j]
        saturated[i] = sat
        err = observe(s, steps[i], traj[i], keys[i], config, obs[i], ref_pose[i], ref)
        ephi = wrap_angle(ref_pose[i, 2] - s[6])
        shaped = (err / config[CFG_POSITION_SCALE]) ** 2 + (ephi / config[CFG_HEADING_SCALE]) ** 2
        reward[i] = (
            math.exp(-shaped)
            - config[CFG_EFFORT_WEIGHT] * effort / 4.0
            - config[CFG_RATE_WEIGHT] * rate / 4.0
        )
        status[i] = STATUS_ERROR_BOUND if err > config[CFG_ERROR_BOUND] else STATUS_OK


#: Batches at least this large are stepped by :func:`step_batch_parallel`.
PARALLEL_MIN_ROWS = 2048
_CHUNK = 1024


@numba.njit(cache=True, parallel=True, nogil=True)
def step_batch_parallel(
    active: np.ndarray,
    action: np.ndarray,
    state: np.ndarray,
    steps: np.ndarray,
    minv: np.ndarray,
    fkin: np.ndarray,
    friction: np.ndarray,
    body: np.ndarray,
    traj: np.ndarray,
    dist: np.ndarray,
    keys: np.ndarray,
    config: np.ndarray,
    obs: np.ndarray,
    reward: np.ndarray,
    status: np.ndarray,
    ref_pose: np.ndarray,
    torque: np.ndarray,
    mean_dist: np.ndarray,
    traction: np.ndarray,
    slip: np.ndarray,
    saturated: np.ndarray,
) -> None:
    """:func:`step_rows` over all rows, in chunks spread over the CPU's threads.

    Rows are independent, so the result is bit for bit that of the serial call.
    """
    n = state.shape[0]
    for c in numba.prange((n + _CHUNK - 1) // _CHUNK):
        step_rows(
            c * _CHUNK, min(n, (c + 1) * _CHUNK), active, action, state, steps, minv, fkin,
            friction, body, traj, dist, keys, config, obs, reward, status, ref_pose, torque,
            mean_dist, traction, slip, saturated,
        )  # fmt: skip
