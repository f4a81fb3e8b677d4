"""The observation vector: its layout, scales and bounds, and its decoding to physical units.

The observation is float32, 15 entries, everything a tracking controller needs and nothing of the
simulator's private state. Errors are "reference minus measured", in the world frame.

===  ==============  ==========================================  ======  =====================
idx  name            meaning                                     unit    bounds
===  ==============  ==========================================  ======  =====================
0    ``err_x``       ``x_d - x``                                 m       ``+-error_bound``
1    ``err_y``       ``y_d - y``                                 m       ``+-error_bound``
2    ``err_phi``     ``phi_d - phi`` wrapped to ``[-pi, pi)``    rad     ``+-pi``
3    ``cos_phi``     cosine of the measured heading              1       ``[-1, 1]``
4    ``sin_phi``     sine of the measured heading                1       ``[-1, 1]``
5    ``ref_vx``      reference world velocity, x                 m/s     f32max
6    ``ref_vy``      reference world velocity, y                 m/s     f32max
7    ``ref_w``       reference heading rate                      rad/s   f32max
8    ``ref_ax``      reference world acceleration, x             m/s^2   f32max
9    ``ref_ay``      reference world acceleration, y             m/s^2   f32max
10   ``ref_alpha``   reference heading acceleration              rad/s^2 f32max
11   ``wheel_1``     measured wheel speed 1 times ``0.05``       rad/s   f32max
12   ``wheel_2``     measured wheel speed 2 times ``0.05``       rad/s   f32max
13   ``wheel_3``     measured wheel speed 3 times ``0.05``       rad/s   f32max
14   ``wheel_4``     measured wheel speed 4 times ``0.05``       rad/s   f32max
===  ==============  ==========================================  ======  =====================

``f32max`` is the largest float32: a finite bound, so that every entry, which the kernel clips to
its bounds, is a finite float32 (Gymnasium's classic-control envs give an unbounded entry the
bound ``inf`` instead). The wheel speeds are scaled by :data:`WHEEL_SPEED_SCALE`
(20 rad/s, 1.8 m/s of rolling, becomes 1.0) so that every entry is of order one for a learning
agent; :func:`decode` undoes it. The indices are named in :mod:`mecanum_gym.physics.layout`
(``OBS_ERR_X``... ``OBS_WHEEL_SPEED``), where the kernel that writes the observation reads them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from mecanum_gym.physics.layout import (
    FLOAT32_MAX,
    NUM_WHEELS,
    OBS_COS_PHI,
    OBS_ERR_PHI,
    OBS_ERR_X,
    OBS_ERR_Y,
    OBS_POSE_ERROR,
    OBS_REF_ACCELERATION,
    OBS_REF_VELOCITY,
    OBS_SIN_PHI,
    OBS_SIZE,
    OBS_WHEEL_SPEED,
    WHEEL_SPEED_SCALE,
)

__all__ = [
    "FLOAT32_MAX",
    "OBSERVATION_NAMES",
    "OBS_SIZE",
    "WHEEL_SPEED_SCALE",
    "DecodedObservation",
    "decode",
    "observation_space",
]

OBSERVATION_NAMES: tuple[str, ...] = (
    "err_x", "err_y", "err_phi", "cos_phi", "sin_phi",
    "ref_vx", "ref_vy", "ref_w", "ref_ax", "ref_ay", "ref_alpha",
    "wheel_1", "wheel_2", "wheel_3", "wheel_4",
)  # fmt: skip


def observation_space(error_bound: float) -> spaces.Box:
    """The float32 Box of the table above."""
    high = np.full(OBS_SIZE, FLOAT32_MAX, dtype=np.float32)
    high[OBS_ERR_X] = high[OBS_ERR_Y] = error_bound
    high[OBS_ERR_PHI] = math.pi
    high[OBS_COS_PHI] = high[OBS_SIN_PHI] = 1.0
    return spaces.Box(-high, high, dtype=np.float32)


@dataclass(frozen=True)
class DecodedObservation:
    """A batch of observations in physical units (float64); each field has a leading batch axis.

    :param pose_error: ``(B, 3)``, ``(x_d - x, y_d - y, phi_d - phi)``, m and rad, world frame.
    :param heading: ``(B,)``, measured heading ``phi``, rad.
    :param ref_velocity: ``(B, 3)``, reference world rates, m/s and rad/s.
    :param ref_acceleration: ``(B, 3)``, reference world accelerations.
    :param wheel_speeds: ``(B, 4)``, rad/s.
    """

    pose_error: NDArray[np.float64]
    heading: NDArray[np.float64]
    ref_velocity: NDArray[np.float64]
    ref_acceleration: NDArray[np.float64]
    wheel_speeds: NDArray[np.float64]


def decode(obs: NDArray[np.floating]) -> DecodedObservation:
    """Physical quantities from observations of shape ``(15,)`` or ``(B, 15)``.

    :raises ValueError: the last axis is not of size 15.
    """
    batch: NDArray[np.float64] = np.atleast_2d(np.asarray(obs, dtype=np.float64))
    if batch.ndim != 2 or batch.shape[-1] != OBS_SIZE:
        raise ValueError(
            f"expected observations of shape (15,) or (B, 15) (MecanumTrack-v0 layout), got {batch.shape}"
        )
    return DecodedObservation(
        pose_error=batch[:, OBS_POSE_ERROR : OBS_POSE_ERROR + 3],
        heading=np.arctan2(batch[:, OBS_SIN_PHI], batch[:, OBS_COS_PHI]),
        ref_velocity=batch[:, OBS_REF_VELOCITY : OBS_REF_VELOCITY + 3],
        ref_acceleration=batch[:, OBS_REF_ACCELERATION : OBS_REF_ACCELERATION + 3],
        wheel_speeds=batch[:, OBS_WHEEL_SPEED : OBS_WHEEL_SPEED + NUM_WHEELS] / WHEEL_SPEED_SCALE,
    )
