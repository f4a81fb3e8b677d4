"""A filtered difference: the derivative of a sampled signal, smoothed by a first-order low-pass.

``y_k = y_{k-1} + a ((x_k - x_{k-1}) / dt - y_{k-1})`` with ``a = dt / (tau + dt)``, the
backward-Euler discretisation of ``tau ydot + y = xdot``. On a row's first sample (after a reset)
there is no previous value: the raw difference is taken as 0 and the estimate stays 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from baselines.batch import BatchMemory

__all__ = ["FilteredDifference"]


class FilteredDifference:
    """Per-row derivative estimate of an ``n``-vector signal.

    :param name: prefix of the memory slots.
    :param size: the signal's length ``n``.
    :param control_period: the sampling period ``dt``, s.
    :param time_constant: the low-pass time constant ``tau``, s (> 0).
    :param memory: the policy's memory, where the filter declares its state.
    """

    def __init__(
        self, name: str, size: int, control_period: float, time_constant: float, memory: BatchMemory
    ) -> None:
        self.dt = control_period
        self.alpha = control_period / (time_constant + control_period)
        self.memory = memory
        self._previous = f"{name}_previous"
        self._estimate = f"{name}_estimate"
        self._started = f"{name}_started"
        memory.declare(self._previous, (size,))
        memory.declare(self._estimate, (size,))
        memory.declare(self._started, (1,))  # 0 until the row's first sample, then 1

    def update(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Take the sample ``x`` ``(B, n)`` and return the updated estimate ``(B, n)``."""
        started = self.memory[self._started]
        previous = self.memory[self._previous]
        estimate = self.memory[self._estimate]
        raw = (started / self.dt) * (x - previous)
        estimate += self.alpha * (raw - estimate)
        previous[:] = x
        started[:] = 1.0
        return estimate
