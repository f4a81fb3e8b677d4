"""The counter-based generator of the random numbers drawn during an episode.

White-noise disturbance torques and sensor noise are ``counter_normal(key, step, channel)``, with a
key drawn per episode from the env's ``np_random``: a row's draws therefore do not depend on the
batch it is simulated in, nor on the order in which the rows are stepped.
"""

from __future__ import annotations

import math

import numpy as np

from mecanum_gym.physics.jit import jitted


@jitted
def _mix64(z: np.uint64) -> np.uint64:
    """SplitMix64 finaliser: a bijective 64-bit hash."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@jitted
def counter_normal(key: np.uint64, step: np.int64, channel: int) -> float:
    """A standard normal draw that depends only on ``(key, step, channel)`` (Box-Muller)."""
    h = _mix64(key ^ _mix64(np.uint64(step) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(channel)))
    g = _mix64(h + np.uint64(0x632BE59BD9B4E019))
    u1 = ((h >> np.uint64(11)) + np.uint64(1)) * (1.0 / 9007199254740993.0)
    u2 = (g >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
