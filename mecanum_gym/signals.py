"""Compiled signals of an episode: the reference trajectory, the disturbance torques, the random draws.

Each function evaluates one encoded row (see :mod:`mecanum_gym.layout`); :mod:`mecanum_gym.trajectories`
and :mod:`mecanum_gym.disturbances` build the rows from named objects. A row of a kind that no
object encodes is refused with ``ValueError``.

Random numbers drawn during an episode (white-noise disturbance, sensor noise) come from a
counter-based generator: ``counter_normal(key, step, channel)``, with a key drawn per episode from the
env's ``np_random``. A row's draws therefore do not depend on the batch it is simulated in.
"""

from __future__ import annotations

import math

import numpy as np

from mecanum_gym.jit import njit
from mecanum_gym.layout import (
    DIST_KINDS,
    DIST_NONE,
    DIST_RECT,
    DIST_SINE,
    DIST_SQUARE_WAVE,
    DIST_WHITE_NOISE,
    RANDOM_HARMONICS,
    TRAJ_CIRCLE,
    TRAJ_FIGURE_EIGHT,
    TRAJ_KINDS,
    TRAJ_LINE,
    TRAJ_RANDOM,
    TRAJ_SQUARE,
)

_jit = njit(fastmath=False, nogil=True)
#: Small functions on the RK4 path, inlined into their callers (a call passes every array
#: argument as a reference-counted struct, which costs more than their arithmetic).
_inline = njit(fastmath=False, nogil=True, inline="always")


@_jit
def _mix64(z: np.uint64) -> np.uint64:
    """SplitMix64 finaliser: a bijective 64-bit hash."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@_jit
def counter_normal(key: np.uint64, step: np.int64, channel: int) -> float:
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
    if kind not in TRAJ_KINDS:
        raise ValueError("unknown trajectory kind in a trajectory row")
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


@_inline
def smooth_disturbance(dist: np.ndarray, t: float, t_piece: float, out: np.ndarray) -> None:
    """Sum of the deterministic disturbance torques at time ``t`` (N m per wheel) into ``out``.

    Which terms are on, and the sign of a square wave, are read at ``t_piece``, a time inside the
    same continuous piece of the disturbance (see :func:`next_edge`), so that a stage on a jump
    takes the value of the piece being integrated.
    """
    for j in range(4):
        out[j] = 0.0
    for k in range(dist.shape[0]):  # dist[k, c], not a row view: a view costs reference counting
        kind = int(dist[k, 0])
        if kind not in DIST_KINDS:
            raise ValueError("unknown disturbance kind in a disturbance row")
        if kind in (DIST_NONE, DIST_WHITE_NOISE) or not dist[k, 4] <= t_piece <= dist[k, 5]:
            continue
        if kind == DIST_SINE:
            value = dist[k, 1] * math.sin(dist[k, 2] * t + dist[k, 3])
        elif kind == DIST_RECT:
            value = dist[k, 1]
        else:  # DIST_SQUARE_WAVE
            value = dist[k, 1] if math.sin(dist[k, 2] * t_piece + dist[k, 3]) >= 0.0 else -dist[k, 1]
        for j in range(4):
            out[j] += value * dist[k, 6 + j]


@_inline
def next_edge(dist: np.ndarray, ta: float, tb: float) -> float:
    """The first jump of the deterministic disturbance in ``(ta, tb)``, or ``tb``.

    Jumps are the window edges of every term and the sign changes of square waves.
    """
    best = tb
    for k in range(dist.shape[0]):
        kind = int(dist[k, 0])
        if kind in (DIST_NONE, DIST_WHITE_NOISE):
            continue
        for edge in (dist[k, 4], dist[k, 5]):
            if ta < edge < best:
                best = edge
        w = dist[k, 2]
        if kind == DIST_SQUARE_WAVE and w != 0.0:
            # zeros of sin(w t + phase): t = (j pi - phase) / w, the first one after ta
            turns = (w * ta + dist[k, 3]) / math.pi
            j = math.floor(turns) + 1.0 if w > 0.0 else math.ceil(turns) - 1.0
            zero = (j * math.pi - dist[k, 3]) / w
            if ta < zero < best:
                best = zero
    return best


@_jit
def held_noise(dist: np.ndarray, t: float, key: np.uint64, step: np.int64, out: np.ndarray) -> None:
    """White-noise disturbance torque held over control step ``step`` (starting at ``t``)."""
    for j in range(4):
        out[j] = 0.0
    for k in range(dist.shape[0]):
        if int(dist[k, 0]) != DIST_WHITE_NOISE or not dist[k, 4] <= t < dist[k, 5]:
            continue
        for j in range(4):
            if dist[k, 6 + j] != 0.0:
                out[j] += dist[k, 1] * dist[k, 6 + j] * counter_normal(key, step, 4 * k + j)
