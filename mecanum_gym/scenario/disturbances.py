"""External disturbance torques ``tau_d`` on the wheels, as small composable objects.

The plant is ``M qddot + D qdot = u - tau_d``: a positive disturbance opposes a positive torque.
A scenario holds a tuple of disturbances; their torques add up. Each acts on the wheels listed in
``wheels`` (numbered 1 to 4 as in eq. (5); default all four) and only for ``start <= t <= end``.
Every number is finite except ``end``, which may be ``inf`` (the default: until the episode ends);
the window must not be empty (``start < end``; with ranges, no draw of ``start`` after a draw of
``end``).

================  ===============================================================================
name              torque on each listed wheel, N m
================  ===============================================================================
``sine``          ``amplitude * sin(angular_frequency * t + phase)``; the paper's
                  ``delta(t) = 2 sin(t)`` on ``10 <= t <= 16`` is :func:`paper_disturbance`.
``step``          ``amplitude`` from ``start`` on (until ``end``).
``impulse``       ``amplitude`` during ``[time, time + duration]``: a short rectangular pulse.
``square_wave``   ``amplitude * sign(sin(angular_frequency * t + phase))``, a periodic square wave.
``white_noise``   Gaussian, standard deviation ``std``, independent per wheel, drawn once per
                  control period and held (band-limited white noise, as Simulink's block).
================  ===============================================================================

Any number may be given as ``[low, high]`` to draw it at every reset.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.physics import layout
from mecanum_gym.specs import Named, Number, build, checked, draw, number_or_range

__all__ = [
    "DISTURBANCES",
    "Disturbance",
    "Impulse",
    "Sine",
    "SquareWave",
    "Step",
    "WhiteNoise",
    "Windowed",
    "encode_disturbances",
    "make_disturbances",
    "paper_disturbance",
]

#: The checks of the numbers: any sign, >= 0, > 0 (finite, each a number or a range); the end of a
#: window may be infinite.
_SIGNED = number_or_range(signed=True)
_NONNEGATIVE = number_or_range()
_POSITIVE = number_or_range(above=0.0)
_END = number_or_range(finite=False)
_WHEELS = (1, 2, 3, 4)


def check_wheels(wheels: Any, where: str) -> tuple[int, ...]:
    """``wheels`` as a tuple of distinct wheel numbers 1..4 (``"all"``: every wheel).

    :raises ValueError: naming ``where``.
    """
    if isinstance(wheels, str):
        if wheels != "all":
            raise ValueError(f"{where} must be 'all' or a list of 1..4, got {wheels!r}")
        return _WHEELS
    if not isinstance(wheels, Iterable):
        raise ValueError(f"{where} must be 'all' or a list of wheel numbers 1..4, got {wheels!r}")
    wheels = tuple(wheels)
    if (
        not wheels
        or any(
            isinstance(w, (bool, np.bool_)) or not isinstance(w, (int, np.integer)) or w not in _WHEELS
            for w in wheels
        )
        or len(set(wheels)) != len(wheels)
    ):
        raise ValueError(f"{where} must be distinct wheel numbers 1..4, got {wheels!r}")
    return tuple(int(w) for w in wheels)


@dataclass(frozen=True, kw_only=True)
class Disturbance(Named):
    """Base class: one disturbance torque term.

    :param wheels: the wheels it acts on (numbers 1 to 4, or ``"all"``).
    """

    kind: ClassVar[int]
    wheels: Sequence[int] | str = checked("all", check_wheels)

    #: The fields that give the kernel row's ``(amplitude, angular_frequency, phase, start,
    #: end)``, in order; ``None`` stands for 0.
    row_fields: ClassVar[tuple[str | None, ...]] = ("amplitude", "angular_frequency", "phase", "start", "end")

    def _row(self, rng: np.random.Generator) -> list[float]:
        """``(amplitude, angular_frequency, phase, start, end)`` of the kernel row."""
        return [0.0 if name is None else draw(getattr(self, name), rng) for name in self.row_fields]

    def encode(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """The kernel row of this disturbance, drawing any ranges from ``rng``."""
        row = np.zeros(layout.DIST_COLS)
        row[0] = self.kind
        row[1:6] = self._row(rng)
        for wheel in self.wheels:  # a tuple of wheel numbers, once checked
            row[5 + int(wheel)] = 1.0
        return row


@dataclass(frozen=True, kw_only=True)
class Windowed(Disturbance):
    """Base class of the terms that act for ``start <= t <= end`` (s).

    The window must not be empty: the latest start at most the earliest end, and not equal to it
    when both are fixed.
    """

    start: Number = checked(0.0, _NONNEGATIVE)
    end: Number = checked(math.inf, _END)

    def __post_init__(self) -> None:
        super().__post_init__()
        start, end = self.start, self.end
        latest_start, earliest_end = np.max(start), np.min(end)
        fixed = not isinstance(start, tuple) and not isinstance(end, tuple)
        if latest_start > earliest_end or (fixed and latest_start == earliest_end):
            raise ValueError(
                f"{self.name} acts for start <= t <= end and needs start < end "
                f"(every draw of start before every draw of end), got start={start!r}, end={end!r}"
            )


@dataclass(frozen=True, kw_only=True)
class Sine(Windowed):
    """``amplitude * sin(angular_frequency * t + phase)`` for ``start <= t <= end``."""

    name: ClassVar[str] = "sine"
    kind: ClassVar[int] = layout.DIST_SINE
    amplitude: Number = checked(2.0, _SIGNED)
    angular_frequency: Number = checked(1.0, _SIGNED)
    phase: Number = checked(0.0, _SIGNED)


@dataclass(frozen=True, kw_only=True)
class Step(Windowed):
    """A constant ``amplitude`` for ``start <= t <= end``."""

    name: ClassVar[str] = "step"
    kind: ClassVar[int] = layout.DIST_RECT
    row_fields: ClassVar[tuple[str | None, ...]] = ("amplitude", None, None, "start", "end")
    amplitude: Number = checked(2.0, _SIGNED)
    start: Number = checked(10.0, _NONNEGATIVE)


@dataclass(frozen=True, kw_only=True)
class Impulse(Disturbance):
    """A rectangular pulse of ``amplitude`` during ``[time, time + duration]`` (``duration > 0``)."""

    name: ClassVar[str] = "impulse"
    kind: ClassVar[int] = layout.DIST_RECT
    amplitude: Number = checked(20.0, _SIGNED)
    time: Number = checked(10.0, _NONNEGATIVE)
    duration: Number = checked(0.05, _POSITIVE)

    def _row(self, rng: np.random.Generator) -> list[float]:
        """The pulse as a window ``[time, time + duration]``."""
        start = draw(self.time, rng)
        return [draw(self.amplitude, rng), 0.0, 0.0, start, start + draw(self.duration, rng)]


@dataclass(frozen=True, kw_only=True)
class SquareWave(Sine):
    """``amplitude * sign(sin(angular_frequency * t + phase))`` for ``start <= t <= end``.

    The fields of :class:`Sine`, with an amplitude of 1 N m by default.
    """

    name: ClassVar[str] = "square_wave"
    kind: ClassVar[int] = layout.DIST_SQUARE_WAVE
    amplitude: Number = checked(1.0, _SIGNED)


@dataclass(frozen=True, kw_only=True)
class WhiteNoise(Windowed):
    """Gaussian torque of standard deviation ``std``, held over each control period."""

    name: ClassVar[str] = "white_noise"
    kind: ClassVar[int] = layout.DIST_WHITE_NOISE
    row_fields: ClassVar[tuple[str | None, ...]] = ("std", None, None, "start", "end")
    std: Number = checked(0.5, _NONNEGATIVE)


DISTURBANCES: dict[str, type[Disturbance]] = {
    cls.name: cls for cls in (Sine, Step, Impulse, SquareWave, WhiteNoise)
}


def paper_disturbance() -> Sine:
    """The paper's ``delta(t) = 2 sin(t)`` for ``10 <= t <= 16`` s, on every wheel (N m)."""
    return Sine(amplitude=2.0, angular_frequency=1.0, phase=0.0, start=10.0, end=16.0)


def make_disturbances(spec: Any) -> tuple[Disturbance, ...]:
    """Disturbances from a name, a mapping, an instance, or a list of these (their torques add up).

    ``None`` gives none; ``"paper"`` gives :func:`paper_disturbance`.

    :raises ValueError: unknown name or field, or an invalid value.
    """
    if spec is None:
        return ()
    if isinstance(spec, (str, dict, Disturbance)):
        spec = [spec]
    if not isinstance(spec, Iterable):
        raise ValueError(f"disturbances must be a name, a mapping or a list of them, got {spec!r}")
    return tuple(
        paper_disturbance() if item == "paper" else build(item, DISTURBANCES, "disturbance") for item in spec
    )


def encode_disturbances(disturbances: Sequence[Disturbance], rng: np.random.Generator) -> NDArray[np.float64]:
    """The kernel table, shape ``(max(1, len(disturbances)), DIST_COLS)``.

    An empty scenario gets one inert row.
    """
    table = np.zeros((max(1, len(disturbances)), layout.DIST_COLS))
    for k, disturbance in enumerate(disturbances):
        table[k] = disturbance.encode(rng)
    return table
