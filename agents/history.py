"""The recent past a residual agent observes: the delayed-MDP augmentation, batched.

Under actuation delay, motor lag and sensor latency the current observation no longer determines
what happens next: the commands still in the delay line and the lag, and the measurements that
the latency hides, do. The standard remedy for a delayed MDP is to extend the state with the last
``k`` actions (and, for latency, measurements); :class:`ObservationHistory` keeps them per robot:

- the last ``k`` applied actions (the composed action sent to the env, in ``[-1, 1]``),
- the last ``k`` values of the measured observation entries :data:`MEASURED_ENTRIES` (pose errors
  and wheel speeds; the reference entries are known ahead and the heading's cos/sin repeat the
  heading error's information).

The features are ``(a_{t-1}, ..., a_{t-k}, m_{t-1}, ..., m_{t-k})``, newest first, flattened:
``k * (4 + 7)`` float32 entries. At an episode start a row's memory is zero. Gymnasium's
``FrameStackObservation`` stacks whole observations of one env and knows nothing of the composed
action, so the batched residual path keeps this one implementation instead.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from baselines.batch import BatchMemory
from mecanum_gym.physics.layout import (
    ACTION_SIZE,
    NUM_WHEELS,
    OBS_ERR_PHI,
    OBS_ERR_X,
    OBS_ERR_Y,
    OBS_WHEEL_SPEED,
)

__all__ = ["MEASURED_ENTRIES", "ObservationHistory"]

#: The observation entries that are measurements (``err_x``, ``err_y``, ``err_phi``, ``wheel_1..4``).
MEASURED_ENTRIES = (OBS_ERR_X, OBS_ERR_Y, OBS_ERR_PHI, *range(OBS_WHEEL_SPEED, OBS_WHEEL_SPEED + NUM_WHEELS))


class ObservationHistory:
    """The last ``length`` applied actions and measured entries of each robot of a batch.

    Call :meth:`advance` with every new observation (it also tells the episode starts), and
    :meth:`record` with every applied action; :meth:`features` then gives the history seen with
    the observation passed to :meth:`advance`.

    :param length: ``k``, the number of past steps kept (0: no features), a whole number >= 0 as
        :class:`agents.residual.ResidualSpec` checks it.
    """

    def __init__(self, length: int) -> None:
        self.length = length
        self.memory = BatchMemory()
        self.memory.declare("actions", (self.length, ACTION_SIZE))
        self.memory.declare("measured", (self.length, len(MEASURED_ENTRIES)))
        self.memory.declare("current", (len(MEASURED_ENTRIES),))  # measured entries of the last observation
        self.memory.declare("applied", (ACTION_SIZE,))  # the action applied after it

    @property
    def size(self) -> int:
        """The number of feature entries, ``length * (ACTION_SIZE + len(MEASURED_ENTRIES))``."""
        return self.length * (ACTION_SIZE + len(MEASURED_ENTRIES))

    def space(self, observation_space: spaces.Box) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """The bounds ``(low, high)`` of the features for the env's ``observation_space``."""
        entries = list(MEASURED_ENTRIES)
        low = np.concatenate(
            [np.full(self.length * ACTION_SIZE, -1.0), np.tile(observation_space.low[entries], self.length)]
        )
        high = np.concatenate(
            [np.ones(self.length * ACTION_SIZE), np.tile(observation_space.high[entries], self.length)]
        )
        return low.astype(np.float32), high.astype(np.float32)

    def advance(self, observation: NDArray[np.floating], starts: NDArray[np.bool_]) -> None:
        """Move every row one step on, to ``observation`` ``(B, 15)``.

        The rows where ``starts`` is true start with zero memory; the others push the last
        observation's measured entries and the action applied after it. A new batch size
        allocates zero memory for every row (``starts`` should then be all true).
        """
        memory = self.memory
        if memory.batch_size != observation.shape[0]:
            memory.allocate(observation.shape[0])
        going_on = ~starts
        if self.length and going_on.any():
            for name, newest in (("actions", "applied"), ("measured", "current")):
                past = memory[name]
                past[going_on, 1:] = past[going_on, :-1]
                past[going_on, 0] = memory[newest][going_on]
        memory.clear(starts)
        memory["current"][:] = observation[:, list(MEASURED_ENTRIES)]

    def record(self, applied: NDArray[np.floating]) -> None:
        """Keep ``applied`` ``(B, 4)``, the actions sent to the env after the last observation."""
        self.memory["applied"][:] = applied

    def features(self) -> NDArray[np.float32]:
        """``(B, size)`` float32: the past actions then the past measurements, newest first."""
        memory = self.memory
        batch = memory.batch_size or 0
        return np.concatenate(
            [memory["actions"].reshape(batch, -1), memory["measured"].reshape(batch, -1)], axis=1
        ).astype(np.float32)
