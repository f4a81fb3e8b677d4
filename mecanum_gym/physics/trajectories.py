"""Compiled reference trajectories: the pose, velocity and acceleration of an encoded trajectory row.

:mod:`mecanum_gym.scenario.trajectories` builds the rows (layout ``TRAJ_*`` of
:mod:`mecanum_gym.physics.layout`) from named objects; a row of a kind that no object encodes is
refused with ``ValueError``.
"""

from __future__ import annotations

import math

import numpy as np

from mecanum_gym.physics.jit import jitted
from mecanum_gym.physics.layout import (
    RANDOM_HARMONICS,
    TRAJ_CIRCLE,
    TRAJ_FIGURE_EIGHT,
    TRAJ_KINDS,
    TRAJ_LINE,
    TRAJ_RANDOM,
    TRAJ_SQUARE,
)


@jitted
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


@jitted
def reference_series(traj: np.ndarray, times: np.ndarray, out: np.ndarray) -> None:
    """:func:`reference` at each of ``times``, into ``out`` of shape ``(len(times), 9)``."""
    for k in range(times.shape[0]):
        reference(traj, times[k], out[k])
