"""Per-row memory of a batched controller, and row-wise products that do not depend on the batch size.

A scripted policy runs on a batch of ``B`` robots and keeps its memory (integrators, filter states,
network weights) as arrays with a leading batch axis. Row ``i`` of a batch must give exactly the
actions that a policy of its own would give on robot ``i``; BLAS matrix products (``numpy.matmul``)
do not guarantee this, as their summation order changes with the shape. :func:`apply_matrix`
therefore multiplies elementwise and sums along the last axis, which numpy does row by row in an
order fixed by the row length alone.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["BatchMemory", "apply_matrix", "sum_last"]

_add_reduce = np.add.reduce

#: From this many sums on, sums of fewer than 8 terms are spelt out (see :func:`sum_last`).
_SPELT_OUT_FROM = 200


def sum_last(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """``values.sum(axis=-1)``, bit for bit, computed the faster way for the shape.

    numpy reduces a last axis of fewer than 8 entries in order, from zero:
    ``((0 + x_0) + x_1) + ...``. For a few sums one call of the reduction (without
    ``ndarray.sum``'s Python wrapper) is cheapest; for many, the reduction's set-up per sum
    dominates, and the same additions spelt out, each over every sum at once, are faster. numpy
    sums longer axes pairwise; they are always reduced.
    """
    n = values.shape[-1]
    if n >= 8 or values.size < _SPELT_OUT_FROM * n:
        return _add_reduce(values, -1)
    total = 0.0 + values[..., 0]
    for j in range(1, n):
        total += values[..., j]
    return total


def apply_matrix(matrix: NDArray[np.float64], vectors: NDArray[np.float64]) -> NDArray[np.float64]:
    """``matrix @ v`` for every row ``v`` of ``vectors``, bit for bit independent of the batch size.

    The products are summed as :func:`sum_last` sums them; many sums are spelt out without
    forming the array of every product.

    :param matrix: shape ``(m, n)``.
    :param vectors: shape ``(B, ..., n)``.
    :return: shape ``(B, ..., m)``.
    """
    rows, n = matrix.shape
    if n >= 8 or vectors.size * rows < _SPELT_OUT_FROM * n:
        return _add_reduce(vectors[..., None, :] * matrix, -1)
    total = 0.0 + vectors[..., 0, None] * matrix[:, 0]
    for j in range(1, n):
        total += vectors[..., j, None] * matrix[:, j]
    return total


class BatchMemory:
    """Named float64 arrays with a leading batch axis, all starting at zero.

    Components declare their arrays once (:meth:`declare`); the policy then allocates them for a
    batch size (:meth:`allocate`) and zeroes chosen rows at episode starts (:meth:`clear`).
    """

    def __init__(self) -> None:
        self._shapes: dict[str, tuple[int, ...]] = {}
        self._arrays: dict[str, NDArray[np.float64]] = {}
        self.batch_size: int | None = None

    def declare(self, name: str, shape: tuple[int, ...]) -> None:
        """Declare an array of per-row shape ``shape``.

        :raises ValueError: the name is already declared.
        """
        if name in self._shapes:
            raise ValueError(f"memory slot {name!r} is declared twice")
        self._shapes[name] = tuple(shape)

    def allocate(self, batch_size: int) -> None:
        """Allocate every array for ``batch_size`` rows, all zero."""
        self._arrays = {name: np.zeros((batch_size, *shape)) for name, shape in self._shapes.items()}
        self.batch_size = batch_size

    def release(self) -> None:
        """Drop the arrays; the next :meth:`allocate` starts afresh."""
        self._arrays = {}
        self.batch_size = None

    def clear(self, rows: NDArray[np.bool_]) -> None:
        """Zero the rows where ``rows`` is true."""
        for array in self._arrays.values():
            array[rows] = 0.0

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        return self._arrays[name]
