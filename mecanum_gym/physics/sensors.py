"""Compiled sensor effects: wheel encoders and the latency of the measurements.

At every control step :func:`measure` records what the sensors read (before their noise) in a
ring buffer of measurements (layout ``M_*``); the observation is built from the one
:func:`observed_step` names. Both are inert when the plant row's ``P_ENCODER_COUNTS`` and
``P_LATENCY_STEPS`` are 0.
"""

from __future__ import annotations

import math

import numpy as np

from mecanum_gym.physics.jit import jitted
from mecanum_gym.physics.layout import (
    M_POSE,
    M_WHEEL_SPEED,
    NUM_WHEELS,
    P_ENCODER_COUNTS,
    P_LATENCY_STEPS,
    S_PHI,
    S_WHEEL_ANGLE,
    S_WHEEL_SPEED,
    S_X,
    S_Y,
)


@jitted
def encoder_count(angle: float, counts: float) -> float:
    """The count of an encoder of ``counts`` per revolution at wheel ``angle`` (rad).

    The wheel starts midway between two counts, so standing still never toggles the count.
    """
    return math.floor(angle * counts / (2.0 * math.pi) + 0.5)


@jitted
def measure(
    s: np.ndarray, step: np.int64, plant: np.ndarray, dt: float, count: np.ndarray, history: np.ndarray
) -> None:
    """Record the measurement of control step ``step`` into ``history[step % len(history)]``.

    The pose is the true one; a wheel speed is the true one, or with encoders the counted angle
    change over the control period divided by the period, a whole multiple of ``2 pi / (counts
    dt)``. ``count`` (4 values) keeps the encoders' counts of the previous step.
    """
    m = history[step % history.shape[0]]
    m[M_POSE] = s[S_X]
    m[M_POSE + 1] = s[S_Y]
    m[M_POSE + 2] = s[S_PHI]
    counts = plant[P_ENCODER_COUNTS]
    if counts > 0.0:
        quantum = 2.0 * math.pi / (counts * dt)
        for j in range(NUM_WHEELS):
            now = encoder_count(s[S_WHEEL_ANGLE + j], counts)
            m[M_WHEEL_SPEED + j] = (now - count[j]) * quantum
            count[j] = now
    else:
        for j in range(NUM_WHEELS):
            m[M_WHEEL_SPEED + j] = s[S_WHEEL_SPEED + j]


@jitted
def observed_step(step: np.int64, plant: np.ndarray) -> np.int64:
    """The control step whose measurement the observation of step ``step`` shows.

    ``P_LATENCY_STEPS`` steps back, or the reset's measurement before that many steps.
    """
    return max(step - np.int64(plant[P_LATENCY_STEPS]), np.int64(0))
