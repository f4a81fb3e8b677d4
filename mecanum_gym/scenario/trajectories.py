"""Reference trajectories with analytic velocity and acceleration.

Every trajectory gives the world-frame reference pose ``(x_d, y_d, phi_d)``; the position and the
heading are independent (the robot is omnidirectional), and the heading is
``phi_d = heading + heading_rate * t`` for all of them.

=================  ============================================================================
name               path
=================  ============================================================================
``circle``         ``x = cx + r sin(w t + phase)``, ``y = cy + r cos(w t + phase)``; the paper's
                   reference is the default, ``r = 2 m``, ``w = 0.25 rad/s``.
``figure_eight``   ``x = cx + a sin(w t)``, ``y = cy + (a / 2) sin(2 w t)``.
``square``         the perimeter of a square of side ``side`` at constant ``speed``,
                   counter-clockwise from the corner ``(cx - side/2, cy - side/2)``; the velocity
                   jumps at the corners (the acceleration given is 0 on the edges).
``line``           ``(x0, y0) + (vx, vy) t``.
``random``         a smooth random curve, per axis a sum of three sinusoids with amplitudes,
                   angular frequencies and phases drawn at each reset, starting at the centre.
=================  ============================================================================

Any number may also be given as ``[low, high]`` to draw it at every reset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mecanum_gym.physics import layout
from mecanum_gym.physics.trajectories import reference_series
from mecanum_gym.specs import Named, Number, build, checked, draw, number_or_range

__all__ = [
    "TRAJECTORIES",
    "CenteredTrajectory",
    "Circle",
    "FigureEight",
    "Line",
    "RandomCurve",
    "Square",
    "Trajectory",
    "evaluate_row",
    "make_trajectory",
]

#: The checks of the fields: any sign, >= 0, > 0 (each a number or a range).
_SIGNED = number_or_range(signed=True)
_SIZE = number_or_range()
_POSITIVE = number_or_range(above=0.0)


@dataclass(frozen=True, kw_only=True)
class Trajectory(Named):
    """Base class: a reference path; :meth:`encode` turns it into a kernel row.

    :param heading: ``phi_d`` at ``t = 0``, rad.
    :param heading_rate: ``dphi_d / dt``, rad/s.
    """

    kind: ClassVar[int]
    #: The fields that give the kernel row's path parameters, in order.
    path_fields: ClassVar[tuple[str, ...]] = ()
    heading: Number = checked(0.0, _SIGNED)
    heading_rate: Number = checked(0.0, _SIGNED)

    def _path_params(self, rng: np.random.Generator) -> list[float]:
        """The path parameters of the kernel row, drawing any ranges from ``rng``."""
        return [draw(getattr(self, name), rng) for name in self.path_fields]

    def encode(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """The kernel row of this trajectory, drawing any ranges from ``rng``."""
        row = np.zeros(layout.TRAJ_COLS)
        path = self._path_params(rng)
        row[0] = self.kind
        row[1] = draw(self.heading, rng)
        row[2] = draw(self.heading_rate, rng)
        row[3 : 3 + len(path)] = path
        return row

    def evaluate(
        self, times: ArrayLike, rng: np.random.Generator | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Pose, velocity and acceleration at ``times``, each of shape ``(len(times), 3)``."""
        return evaluate_row(self.encode(rng or np.random.default_rng(0)), times)


@dataclass(frozen=True, kw_only=True)
class CenteredTrajectory(Trajectory):
    """Base class of the paths about a centre ``(center_x, center_y)``, m."""

    center_x: Number = checked(0.0, _SIGNED)
    center_y: Number = checked(0.0, _SIGNED)


def evaluate_row(
    row: NDArray[np.float64], times: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Evaluate an encoded trajectory row at ``times`` with the kernel's own reference.

    That is :func:`~mecanum_gym.physics.trajectories.reference`, compiled.
    """
    times = np.atleast_1d(np.asarray(times, dtype=np.float64))
    out = np.empty((times.size, 9))
    reference_series(row, times, out)
    return out[:, 0:3], out[:, 3:6], out[:, 6:9]


@dataclass(frozen=True, kw_only=True)
class Circle(CenteredTrajectory):
    """The paper's circle: ``x = cx + r sin(w t + phase)``, ``y = cy + r cos(w t + phase)``."""

    name: ClassVar[str] = "circle"
    kind: ClassVar[int] = layout.TRAJ_CIRCLE
    path_fields: ClassVar[tuple[str, ...]] = ("radius", "angular_speed", "center_x", "center_y", "phase")
    radius: Number = checked(2.0, _SIZE)
    angular_speed: Number = checked(0.25, _SIGNED)
    phase: Number = checked(0.0, _SIGNED)


@dataclass(frozen=True, kw_only=True)
class FigureEight(CenteredTrajectory):
    """A lemniscate of Gerono: ``x = cx + a sin(w t)``, ``y = cy + (a/2) sin(2 w t)``."""

    name: ClassVar[str] = "figure_eight"
    kind: ClassVar[int] = layout.TRAJ_FIGURE_EIGHT
    path_fields: ClassVar[tuple[str, ...]] = ("size", "angular_speed", "center_x", "center_y")
    size: Number = checked(2.0, _SIZE)
    angular_speed: Number = checked(0.25, _SIGNED)


@dataclass(frozen=True, kw_only=True)
class Square(CenteredTrajectory):
    """The perimeter of a square of side ``side`` driven at constant ``speed``, with sharp corners."""

    name: ClassVar[str] = "square"
    kind: ClassVar[int] = layout.TRAJ_SQUARE
    path_fields: ClassVar[tuple[str, ...]] = ("side", "speed", "center_x", "center_y")
    side: Number = checked(2.0, _POSITIVE)
    speed: Number = checked(0.4, _POSITIVE)


@dataclass(frozen=True, kw_only=True)
class Line(Trajectory):
    """A straight line at constant velocity: ``(x0, y0) + (vx, vy) t``."""

    name: ClassVar[str] = "line"
    kind: ClassVar[int] = layout.TRAJ_LINE
    path_fields: ClassVar[tuple[str, ...]] = ("x0", "y0", "vx", "vy")
    x0: Number = checked(0.0, _SIGNED)
    y0: Number = checked(0.0, _SIGNED)
    vx: Number = checked(0.4, _SIGNED)
    vy: Number = checked(0.0, _SIGNED)


@dataclass(frozen=True, kw_only=True)
class RandomCurve(CenteredTrajectory):
    """A smooth random curve: per axis, ``sum_k a_k (sin(w_k t + p_k) - sin(p_k))``.

    The curve starts at the centre. At each reset the three amplitudes are drawn in
    ``[amplitude/6, amplitude/3]``; they sum to at most ``amplitude`` and each term moves by at
    most twice its amplitude, so each coordinate stays within ``2 amplitude`` of the centre. The
    angular frequencies are drawn in ``[min_angular_speed, max_angular_speed]`` and the phases in
    ``[0, 2 pi)``. The speed is at most ``amplitude * max_angular_speed``.
    """

    name: ClassVar[str] = "random"
    kind: ClassVar[int] = layout.TRAJ_RANDOM
    amplitude: Number = checked(1.5, _SIZE)
    min_angular_speed: Number = checked(0.1, _SIZE)
    max_angular_speed: Number = checked(0.4, _SIZE)

    def __post_init__(self) -> None:
        super().__post_init__()
        low, high = self.min_angular_speed, self.max_angular_speed
        if not isinstance(low, tuple) and not isinstance(high, tuple) and low > high:
            raise ValueError("random.min_angular_speed must be <= random.max_angular_speed")

    def _path_params(self, rng: np.random.Generator) -> list[float]:
        amplitude = draw(self.amplitude, rng)
        low, high = draw(self.min_angular_speed, rng), draw(self.max_angular_speed, rng)
        n = layout.RANDOM_HARMONICS
        params: list[float] = []
        for _axis in range(2):
            params += list(rng.uniform(amplitude / (2 * n), amplitude / n, size=n))
            params += list(rng.uniform(low, high, size=n))
            params += list(rng.uniform(0.0, 2.0 * math.pi, size=n))
        return [*params, draw(self.center_x, rng), draw(self.center_y, rng)]


TRAJECTORIES: dict[str, type[Trajectory]] = {
    cls.name: cls for cls in (Circle, FigureEight, Square, Line, RandomCurve)
}


def make_trajectory(spec: Any) -> Trajectory:
    """A trajectory from a name, a mapping or an instance.

    For example ``"circle"`` or ``{"name": "circle", "radius": 3}``.

    :raises ValueError: unknown name or field, or an invalid value.
    """
    return build(spec, TRAJECTORIES, "trajectory")
