"""The switching term ``sgn(s)`` of the sliding-mode reaching law (15), and its smooth variants.

=========  ===========================================================================
name       ``sgn(s)`` for the sliding variable ``s`` of one robot (4 wheels)
=========  ===========================================================================
``unit``   ``s / ||s||`` (0 at ``s = 0``): the unit vector of eq. (16), the paper's and
           the default. Its norm is 1, so ``lambda2`` bounds the switching effort.
``sign``   element-wise sign, the classical first-order SMC.
``sat``    element-wise ``clip(s / phi, -1, 1)``: a boundary layer of width ``phi``.
``tanh``   element-wise ``tanh(s / phi)``.
=========  ===========================================================================

``sign`` and ``unit`` chatter at the control period; ``sat`` and ``tanh`` trade a residual error
of order ``phi`` for a smooth torque.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from baselines.batch import sum_last

__all__ = ["SWITCHING_FUNCTIONS", "switching_function"]

_TINY = np.finfo(np.float64).tiny


def _unit(s: NDArray[np.float64], width: float) -> NDArray[np.float64]:
    # At s = 0 the quotient is 0 / tiny = 0, the value eq. (16) gives there.
    norm = np.sqrt(sum_last(s * s))[:, None]
    return s / np.maximum(norm, _TINY)


def _sign(s: NDArray[np.float64], width: float) -> NDArray[np.float64]:
    return np.sign(s)


def _sat(s: NDArray[np.float64], width: float) -> NDArray[np.float64]:
    return np.clip(s / width, -1.0, 1.0)


def _tanh(s: NDArray[np.float64], width: float) -> NDArray[np.float64]:
    return np.tanh(s / width)


class SwitchingFunction(Protocol):
    """``sgn(s)`` with a boundary layer ``width`` (which some kinds ignore)."""

    def __call__(self, s: NDArray[np.float64], width: float) -> NDArray[np.float64]:
        """``sgn`` of the sliding variables ``s``, ``(B, 4)``."""
        ...


SWITCHING_FUNCTIONS: dict[str, SwitchingFunction] = {
    "unit": _unit,
    "sign": _sign,
    "sat": _sat,
    "tanh": _tanh,
}


def switching_function(name: str, width: float) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """``sgn`` of the given kind, for sliding variables of shape ``(B, 4)``.

    :param name: one of :data:`SWITCHING_FUNCTIONS`.
    :param width: the boundary layer ``phi`` of ``sat`` and ``tanh`` (unused by the others).
    :raises ValueError: an unknown name.
    """
    if name not in SWITCHING_FUNCTIONS:
        raise ValueError(f"unknown switching function {name!r}; known: {sorted(SWITCHING_FUNCTIONS)}")
    return partial(SWITCHING_FUNCTIONS[name], width=width)
