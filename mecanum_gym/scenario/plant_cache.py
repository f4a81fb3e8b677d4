"""Plant rows by value: each distinct true plant of a batch encoded (and checked) once.

Presets such as ``paper`` start every episode on the same true robot, actuator and sensors; the
plant row of such an episode (matrix inverses and a stability check) would cost more than the
rest of its start if it were made again each time. :class:`PlantRowCache` keeps the rows it has
made, keyed by the exact float64 bits of what a row is made of (:func:`plant_key`), so that an
equal plant gets the same row bit for bit and any other value, even a zero of the other sign,
gets a row of its own. The contact's entries (friction coefficient, slip scale, normal loads,
drawn per episode on a slippery floor) are not part of a kept row: the simulator writes them
for each episode (:func:`~mecanum_gym.scenario.plant.encode_contact`).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import fields
from operator import attrgetter

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.scenario.actuator import Actuator
from mecanum_gym.scenario.robot import RobotParams
from mecanum_gym.scenario.scenarios import EpisodeDraw
from mecanum_gym.scenario.sensors import Sensors

__all__ = ["PlantRowCache", "plant_key"]

_robot_values = attrgetter(*(f.name for f in fields(RobotParams)))
_actuator_values = attrgetter(*(f.name for f in fields(Actuator)))
_sensor_values = attrgetter(*(f.name for f in fields(Sensors)))


def plant_key(draw: EpisodeDraw) -> bytes:
    """The bits of everything of ``draw`` its plant row but the contact is made of: robot, actuator, sensors.

    A ``None`` (no torque-speed line, exact encoders) is NaN, which no valid field holds.
    """
    values = [*_robot_values(draw.robot), *_actuator_values(draw.actuator), *_sensor_values(draw.sensors)]
    return struct.pack(f"{len(values)}d", *(math.nan if v is None else v for v in values))


class PlantRowCache:
    """The plant rows of the last ``size`` distinct plants (the oldest leaves first).

    :param size: how many rows it keeps at most.
    """

    def __init__(self, size: int = 64) -> None:
        self.size = size
        self._rows: dict[bytes, NDArray[np.float64]] = {}

    def __len__(self) -> int:
        return len(self._rows)

    def row(
        self, draw: EpisodeDraw, encode: Callable[[EpisodeDraw], NDArray[np.float64]]
    ) -> NDArray[np.float64]:
        """The plant row of ``draw``: the kept one of an equal plant, else ``encode(draw)``, kept.

        The row returned is the cache's own: copy it, never write to it.

        :param encode: makes (and checks) the row of a draw; what it raises reaches the caller and
            nothing is kept.
        """
        key = plant_key(draw)
        row = self._rows.get(key)
        if row is None:
            row = encode(draw)
            if len(self._rows) >= self.size:
                del self._rows[next(iter(self._rows))]
            self._rows[key] = row
        return row
