"""The observation vector: its layout, scales and bounds, and its decoding to physical units.

The observation is float32, 15 entries, everything a tracking controller needs and nothing of the
simulator's private state. Errors are "reference minus measured", in the world frame.

:data:`OBSERVATION_ENTRIES` names each entry with its meaning and unit, in order;
:func:`observation_space` gives the bounds: ``+-error_bound`` on the position errors, ``+-pi`` on
the heading error, ``[-1, 1]`` on its cosine and sine, ``+-f32max`` on the rest.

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
    "OBSERVATION_ENTRIES",
    "OBSERVATION_NAMES",
    "OBS_SIZE",
    "WHEEL_SPEED_SCALE",
    "DecodedObservation",
    "ObservationEntry",
    "decode",
    "observation_space",
]


@dataclass(frozen=True)
class ObservationEntry:
    """One entry of the observation.

    :param meaning: one line.
    :param unit: its unit (of the physical quantity, before any scaling).
    """

    meaning: str
    unit: str


OBSERVATION_ENTRIES: dict[str, ObservationEntry] = {
    "err_x": ObservationEntry("``x_d - x``", "m"),
    "err_y": ObservationEntry("``y_d - y``", "m"),
    "err_phi": ObservationEntry("``phi_d - phi`` wrapped to ``[-pi, pi)``", "rad"),
    "cos_phi": ObservationEntry("cosine of the measured heading", "1"),
    "sin_phi": ObservationEntry("sine of the measured heading", "1"),
    "ref_vx": ObservationEntry("reference world velocity, x", "m/s"),
    "ref_vy": ObservationEntry("reference world velocity, y", "m/s"),
    "ref_w": ObservationEntry("reference heading rate", "rad/s"),
    "ref_ax": ObservationEntry("reference world acceleration, x", "m/s^2"),
    "ref_ay": ObservationEntry("reference world acceleration, y", "m/s^2"),
    "ref_alpha": ObservationEntry("reference heading acceleration", "rad/s^2"),
    "wheel_1": ObservationEntry("measured wheel speed 1 times ``0.05``", "rad/s"),
    "wheel_2": ObservationEntry("measured wheel speed 2 times ``0.05``", "rad/s"),
    "wheel_3": ObservationEntry("measured wheel speed 3 times ``0.05``", "rad/s"),
    "wheel_4": ObservationEntry("measured wheel speed 4 times ``0.05``", "rad/s"),
}
"""Every entry of the observation, in order: its meaning and unit."""

OBSERVATION_NAMES: tuple[str, ...] = tuple(OBSERVATION_ENTRIES)


def observation_space(error_bound: float) -> spaces.Box:
    """The float32 Box of the observation (bounds in the module docstring)."""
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
