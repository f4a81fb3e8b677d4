"""Compiled disturbance torques: the deterministic terms, their jumps and the held white noise.

Each function evaluates an encoded disturbance table (rows of layout ``DIST_*`` of
:mod:`mecanum_gym.physics.layout`), which :mod:`mecanum_gym.scenario.disturbances` builds from named
objects; a row of a kind that no object encodes is refused with ``ValueError``. White noise is
drawn from :func:`~mecanum_gym.physics.noise.counter_normal`.
"""

from __future__ import annotations

import math

import numpy as np

from mecanum_gym.physics.jit import inlined, jitted
from mecanum_gym.physics.layout import (
    DIST_KINDS,
    DIST_NONE,
    DIST_RECT,
    DIST_SINE,
    DIST_SQUARE_WAVE,
    DIST_WHITE_NOISE,
    NUM_WHEELS,
)
from mecanum_gym.physics.noise import counter_normal


@inlined
def smooth_disturbance(dist: np.ndarray, t: float, t_piece: float, out: np.ndarray) -> None:
    """Sum of the deterministic disturbance torques at time ``t`` (N m per wheel) into ``out``.

    Which terms are on, and the sign of a square wave, are read at ``t_piece``, a time inside the
    same continuous piece of the disturbance (see :func:`next_edge`), so that a stage on a jump
    takes the value of the piece being integrated.
    """
    for j in range(NUM_WHEELS):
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
        for j in range(NUM_WHEELS):
            out[j] += value * dist[k, 6 + j]


@inlined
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


@jitted
def held_noise(dist: np.ndarray, t: float, key: np.uint64, step: np.int64, out: np.ndarray) -> None:
    """White-noise disturbance torque held over control step ``step`` (starting at ``t``)."""
    for j in range(NUM_WHEELS):
        out[j] = 0.0
    for k in range(dist.shape[0]):
        if int(dist[k, 0]) != DIST_WHITE_NOISE or not dist[k, 4] <= t < dist[k, 5]:
            continue
        for j in range(NUM_WHEELS):
            if dist[k, 6 + j] != 0.0:
                out[j] += dist[k, 1] * dist[k, 6 + j] * counter_normal(key, step, NUM_WHEELS * k + j)
