"""Per-row memory of a batched controller, and row-wise products that do not depend on the batch size.

A scripted policy runs on a batch of ``B`` robots and keeps its memory (integrators, filter states,
network weights) as arrays with a leading batch axis. Row ``i`` of a batch must give exactly the
actions that a policy of its own would give on robot ``i``; BLAS matrix products (``numpy.matmul``)
do not guarantee this, as their summation order changes with the shape. :func:`apply_matrix`
therefore multiplies elementwise and sums along the last axis, which numpy does row by row in an
order fixed by the row length alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["BatchMemory", "apply_matrix"]


def apply_matrix(matrix: NDArray[np.float64], vectors: NDArray[np.float64]) -> NDArray[np.float64]:
    """``matrix @ v`` for every row ``v`` of ``vectors``, bit for bit independent of the batch size.

    :param matrix: shape ``(m, n)``.
    :param vectors: shape ``(B, ..., n)``.
    :return: shape ``(B, ..., m)``.
    """
    return (vectors[..., None, :] * matrix).sum(axis=-1)


@dataclass(frozen=True)
class _Slot:
    shape: tuple[int, ...]
    fill: float | bool
    dtype: type


class BatchMemory:
    """Named arrays with a leading batch axis, each cleared to a fixed initial value.

    Components declare their arrays once (:meth:`declare`); the policy then allocates them for a
    batch size (:meth:`allocate`) and clears chosen rows at episode starts (:meth:`clear`).
    """

    def __init__(self) -> None:
        self._slots: dict[str, _Slot] = {}
        self._arrays: dict[str, NDArray] = {}
        self.batch_size: int | None = None

    def declare(
        self, name: str, shape: tuple[int, ...], fill: float | bool = 0.0, dtype: type = np.float64
    ) -> None:
        """Declare an array of per-row shape ``shape``, initialised to ``fill``.

        :raises ValueError: the name is already declared.
        """
        if name in self._slots:
            raise ValueError(f"memory slot {name!r} is declared twice")
        self._slots[name] = _Slot(tuple(shape), fill, dtype)

    def allocate(self, batch_size: int) -> None:
        """Allocate every array for ``batch_size`` rows, all at their initial values."""
        self._arrays = {
            name: np.full((batch_size, *slot.shape), slot.fill, dtype=slot.dtype)
            for name, slot in self._slots.items()
        }
        self.batch_size = batch_size

    def release(self) -> None:
        """Drop the arrays; the next :meth:`allocate` starts afresh."""
        self._arrays = {}
        self.batch_size = None

    def clear(self, rows: NDArray[np.bool_]) -> None:
        """Reset the rows where ``rows`` is true to their initial values."""
        for name, slot in self._slots.items():
            self._arrays[name][rows] = slot.fill

    def __getitem__(self, name: str) -> NDArray:
        return self._arrays[name]
