"""The sensors' data: how the measured pose and wheel speeds differ from the true ones.

:class:`Sensors` describes the ``latency`` of the measured pose and wheel speeds and the wheel
encoders' ``encoder_counts`` per revolution (every number fixed or ``[low, high]``, drawn at each
reset); :class:`SensorNoise` the standard deviations of the Gaussian noise on the measurements.
The compiled code of the same effects is :mod:`mecanum_gym.physics.sensors` (latency, encoders)
and the kernel's observation (noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from mecanum_gym.specs import Range, check_effect, check_value, make_from, plain_data, sample_ranges

__all__ = ["SensorNoise", "Sensors", "make_sensors"]

Number = float | Range


@dataclass(frozen=True)
class Sensors:
    """How the measured pose and wheel speeds differ from the true ones, besides their noise.

    :param latency: s; the measured pose and wheel speeds in the observation are this old, a
        whole number of control periods (a drawn latency is rounded to the nearest one); the
        reference entries stay current. Before that much time has passed the first measurement
        is repeated.
    :param encoder_counts: counts per wheel revolution, or None for the exact wheel speed; the
        measured speed is then the counted angle change over the control period divided by the
        period (a drawn count is rounded to the nearest whole number).
    """

    latency: Number = 0.0
    encoder_counts: Number | None = None

    def __post_init__(self) -> None:
        check_effect(self, "sensors", optional="encoder_counts")

    def sample(self, rng: np.random.Generator) -> Sensors:
        """The sensors of one episode, drawing the ranges from ``rng`` in field order."""
        return sample_ranges(self, rng)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form."""
        return plain_data(self)


def make_sensors(spec: Any) -> Sensors:
    """From None (exact, current measurements), a mapping of fields or an instance.

    :raises ValueError: unknown field or invalid value.
    """
    return make_from(Sensors, spec, "sensors")


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of the Gaussian noise on the measurements (0: none).

    :param position: on the measured x and y, m.
    :param heading: on the measured heading, rad.
    :param wheel_speed: on each measured wheel speed, rad/s.
    """

    position: float = 0.0
    heading: float = 0.0
    wheel_speed: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = check_value(getattr(self, f.name), f"sensor_noise.{f.name}")
            if isinstance(value, tuple) or not math.isfinite(value):
                raise ValueError(f"sensor_noise.{f.name} must be a finite number >= 0")
            object.__setattr__(self, f.name, value)
