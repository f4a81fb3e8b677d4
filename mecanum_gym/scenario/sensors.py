"""The sensors' data: how the measured pose and wheel speeds differ from the true ones.

:class:`Sensors` describes the ``latency`` of the measured pose and wheel speeds and the wheel
encoders' ``encoder_counts`` per revolution (every number fixed or ``[low, high]``, drawn at each
reset); :class:`SensorNoise` the standard deviations of the Gaussian noise on the measurements.
The compiled code of the same effects is :mod:`mecanum_gym.physics.sensors` (latency, encoders)
and the kernel's observation (noise).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from mecanum_gym.specs import Checked, Number, Sampled, checked, make_from, number_or_range, optional, real

__all__ = ["SensorNoise", "Sensors", "make_sensor_noise", "make_sensors"]


@dataclass(frozen=True)
class Sensors(Sampled):
    """How the measured pose and wheel speeds differ from the true ones, besides their noise.

    :param latency: s; the measured pose and wheel speeds in the observation are this old, a
        whole number of control periods (a drawn latency is rounded to the nearest one); the
        reference entries stay current. Before that much time has passed the first measurement
        is repeated.
    :param encoder_counts: counts per wheel revolution, or None for the exact wheel speed; the
        measured speed is then the counted angle change over the control period divided by the
        period (a drawn count is rounded to the nearest whole number).
    """

    prefix = "sensors"

    latency: Number = checked(0.0, number_or_range())
    encoder_counts: Number | None = checked(None, optional(number_or_range(above=0.0)))


def make_sensors(spec: Any) -> Sensors:
    """From None (exact, current measurements), a mapping of fields or an instance.

    :raises ValueError: unknown field or invalid value.
    """
    return make_from(Sensors, spec, "sensors")


@dataclass(frozen=True)
class SensorNoise(Checked):
    """Standard deviations of the Gaussian noise on the measurements (0: none).

    :param position: on the measured x and y, m.
    :param heading: on the measured heading, rad.
    :param wheel_speed: on each measured wheel speed, rad/s.
    """

    prefix = "sensor_noise"

    position: float = checked(0.0, real(at_least=0.0))
    heading: float = checked(0.0, real(at_least=0.0))
    wheel_speed: float = checked(0.0, real(at_least=0.0))


def make_sensor_noise(spec: Any) -> SensorNoise:
    """From None (no noise), a mapping of standard deviations or an instance.

    :raises ValueError: unknown field or invalid value.
    """
    return make_from(SensorNoise, spec, "sensor_noise")
