"""Top-view frames of ``MecanumTrack-v0``, drawn with pygame as Gymnasium's classic-control envs do.

pygame is the optional extra ``render`` (``pip install "mecanum-track[render]"``). The picture is
the world frame seen from above (x to the right, y up, equal axes, metres):

- a light grid (0.5 m, or 1 m, 2 m... when the lines would come closer than 20 pixels);
- the reference points recorded so far (light blue) and the robot's path so far (orange);
- the robot body, a ``2W x 2L`` rectangle (steel blue) rotated by ``phi``, the body's x along
  ``W``, its y along ``L``;
- its four wheels, dark ``R x 2R`` rectangles centred at ``(+-W, +-L)``, each with an inner patch
  tinted by its applied torque (red forward, blue backward, full colour at the torque limit), and
  its number printed beside it on the body;
- a heading arrow (dark red) along the body's ``+y``: the robot's front, the direction it drives
  with every wheel turning forward, at the world angle ``phi + pi/2``;
- the reference pose as a green ring with a tick along the reference front (``phi_d + pi/2``);
- an amber border while a disturbance torque acts on a wheel.

Wheel numbering (:data:`WHEEL_CORNERS`). Row ``i`` of eq. (5), ``R qdot_i = a_i vx + vy + c_i w``,
is the rolling speed of a wheel at ``(dx, dy)`` in the robot frame, whose contact point moves at
``(vx - w dy, vy + w dx)``; so ``R qdot_i = a_i (vx - w dy) + (vy + w dx)`` and
``c_i = dx - a_i dy``. With ``|dx| = W``, ``|dy| = L`` and ``c_i = +-(L + W)``, the sign of the
``k`` term gives ``dx`` and, with the roller sign ``a_i``, ``dy``:

=====  ================  ==================  =====================
wheel  row of ``R J``    position            corner (front is +y)
=====  ================  ==================  =====================
1      ``[-1, 1,  k]``   ``(+W, +L)``        front right
2      ``[ 1, 1, -k]``   ``(-W, +L)``        front left
3      ``[-1, 1, -k]``   ``(-W, -L)``        rear left
4      ``[ 1, 1,  k]``   ``(+W, -L)``        rear right
=====  ================  ==================  =====================

The wheels are numbered counter-clockwise from the front right.

The view holds the scenario's reference path at the env's control instants (for a trajectory with
drawn parameters, that of a fixed draw: a guess of where the episode goes) and every recorded pose
and reference point, with a margin of the robot's half diagonal plus 0.3 m, rounded outwards to
whole metres. It never shrinks within an episode and changes only when a point leaves it; every
frame is drawn anew from the records, so it depends on them alone.

``rgb_array`` frames are drawn on an off-screen surface and need no display. ``human`` opens a
pygame window (``pygame.display``); where no video device can be opened, it raises
``pygame.error`` as pygame does for Gymnasium's classic-control envs, with a message that names
the ways out (a display, ``SDL_VIDEODRIVER=dummy`` for a window nobody sees, ``rgb_array``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled, ResetNeeded
from numpy.typing import ArrayLike, NDArray

from mecanum_gym.envs.simulator import SimulationConfig
from mecanum_gym.scenario.robot import body_to_world
from mecanum_gym.scenario.scenarios import Scenario
from mecanum_gym.specs import check_int, check_real

__all__ = ["COLOURS", "WHEEL_CORNERS", "Renderer", "import_pygame"]

#: Wheel ``i + 1``'s centre in the robot frame, in units of ``(W, L)`` (see the module docstring).
WHEEL_CORNERS: NDArray[np.float64] = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])

#: RGB colour of each element of the picture.
COLOURS: dict[str, tuple[int, int, int]] = {
    "background": (255, 255, 255),
    "grid": (226, 226, 226),
    "reference_path": (150, 185, 235),
    "robot_path": (235, 125, 35),
    "body": (70, 110, 170),
    "wheel": (35, 35, 35),
    "torque_forward": (225, 40, 30),
    "torque_backward": (40, 110, 240),
    "digit": (250, 235, 160),
    "heading": (150, 20, 20),
    "reference": (30, 150, 60),
    "disturbance": (245, 160, 0),
}

_VIEW_MARGIN = 0.3  # m beyond the robot's half diagonal
_VIEW_QUANTUM = 1.0  # m, the view's bounds are multiples of it
_MIN_GRID_PIXELS = 20.0
_TRAIL_WIDTH = 3  # pixels
_BORDER_PIXELS = 4
_BOX = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])


def import_pygame() -> Any:
    """The ``pygame`` module.

    :raises gymnasium.error.DependencyNotInstalled: pygame is not installed.
    """
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
        import pygame.gfxdraw
    except ImportError as error:
        raise DependencyNotInstalled(
            'pygame is not installed, run `pip install "mecanum-track[render]"`'
        ) from error
    return pygame


def _read_info(info: Any) -> tuple[NDArray[np.float64], ...]:
    """``pose``, ``reference``, ``torque`` and ``disturbance`` of an env's ``info``, validated."""
    if not isinstance(info, Mapping):
        raise ValueError(f"info must be a mapping (the env's info dict), got {type(info).__name__}")
    out = []
    for key, size in (("pose", 3), ("reference", 3), ("torque", 4), ("disturbance", 4)):
        if key not in info:
            raise ValueError(
                f"info has no {key!r} entry; the renderer needs pose, reference, torque, disturbance"
            )
        try:
            value = np.array(info[key], dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise ValueError(f"info[{key!r}] must be {size} numbers, got {info[key]!r}") from error
        if value.shape != (size,):
            raise ValueError(f"info[{key!r}] must have shape ({size},), got {value.shape}")
        if not np.all(np.isfinite(value)):
            raise ValueError(f"info[{key!r}] must be finite, got {value.tolist()}")
        out.append(value)
    return tuple(out)


class Renderer:
    """Draws the frames of one env from its ``info`` records (see the module docstring).

    :param scenario: the env's scenario (robot size, torque limit, reference path for the view).
    :param config: the env's simulation config (the control instants of the reference path).
    :param width: frame width, pixels.
    :param height: frame height, pixels.
    :raises ValueError: a frame size that is not a whole number of at least 16 pixels.
    """

    def __init__(
        self, scenario: Scenario, config: SimulationConfig, width: int = 400, height: int = 400
    ) -> None:
        self.width = check_int(width, "width (pixels)", at_least=16)
        self.height = check_int(height, "height (pixels)", at_least=16)
        robot = scenario.robot
        self._half_size = np.array([robot.half_width, robot.half_length])
        self._wheel_radius = robot.wheel_radius
        self._torque_limit = scenario.torque_limit
        self._margin = math.hypot(robot.half_width, robot.half_length) + _VIEW_MARGIN
        times = np.arange(0.0, scenario.duration + 0.5 * config.control_period, config.control_period)
        path = scenario.trajectory.evaluate(times)[0][:, :2]
        self._path_lo, self._path_hi = path.min(axis=0), path.max(axis=0)
        self._robot_xy: list[tuple[float, float]] = []
        self._reference_xy: list[tuple[float, float]] = []
        self._last: tuple[NDArray[np.float64], ...] | None = None
        self._lo = self._hi = np.zeros(2)
        self._view: tuple[float, float, float, float] | None = None  # of the records, made on demand
        self._fonts: dict[int, Any] = {}
        self._window: Any = None
        self._clock: Any = None

    def __getstate__(self) -> dict[str, Any]:
        """The records and settings, without pygame's fonts and window (which do not pickle).

        They are made again for the next frame.
        """
        return {**self.__dict__, "_fonts": {}, "_window": None, "_clock": None}

    def reset(self, info: Mapping[str, Any]) -> None:
        """Start a new episode: forget the paths and record the initial ``info``.

        :raises ValueError: an ``info`` without finite ``pose``, ``reference``, ``torque`` and
            ``disturbance`` of the env's shapes.
        """
        pose, reference, torque, disturbance = _read_info(info)
        self._robot_xy.clear()
        self._reference_xy.clear()
        self._lo = np.minimum(pose[:2], reference[:2])
        self._hi = np.maximum(pose[:2], reference[:2])
        self._append(pose, reference, torque, disturbance)

    def record(self, info: Mapping[str, Any]) -> None:
        """Record the ``info`` of a step.

        :raises ValueError: as :meth:`reset`.
        :raises gymnasium.error.ResetNeeded: before :meth:`reset`.
        """
        if self._last is None:
            raise ResetNeeded("call Renderer.reset(info) before record(info)")
        pose, reference, torque, disturbance = _read_info(info)
        self._lo = np.minimum(self._lo, np.minimum(pose[:2], reference[:2]))
        self._hi = np.maximum(self._hi, np.maximum(pose[:2], reference[:2]))
        self._append(pose, reference, torque, disturbance)

    def _append(self, *last: NDArray[np.float64]) -> None:
        self._last = last
        self._view = None
        self._robot_xy.append((float(last[0][0]), float(last[0][1])))
        self._reference_xy.append((float(last[1][0]), float(last[1][1])))

    @property
    def view(self) -> tuple[float, float, float, float]:
        """The world box ``(x_min, x_max, y_min, y_max)`` that the frame must show, m.

        The frame shows at least this box, centred, at the largest scale that fits it.
        """
        if self._view is None:
            lo = np.minimum(self._path_lo, self._lo) - self._margin
            hi = np.maximum(self._path_hi, self._hi) + self._margin
            lo = np.floor(lo / _VIEW_QUANTUM) * _VIEW_QUANTUM
            hi = np.ceil(hi / _VIEW_QUANTUM) * _VIEW_QUANTUM
            self._view = float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])
        return self._view

    @property
    def scale(self) -> float:
        """Pixels per metre of the current view."""
        x_min, x_max, y_min, y_max = self.view
        return min(self.width / (x_max - x_min), self.height / (y_max - y_min))

    def world_to_pixel(self, points: ArrayLike) -> NDArray[np.float64]:
        """Pixel coordinates (column, row; row 0 at the top) of world points ``(..., 2)`` in m."""
        x_min, x_max, y_min, y_max = self.view
        scale = self.scale
        xy = np.asarray(points, dtype=np.float64)
        col = 0.5 * self.width + (xy[..., 0] - 0.5 * (x_min + x_max)) * scale
        row = 0.5 * self.height - (xy[..., 1] - 0.5 * (y_min + y_max)) * scale
        return np.stack([col, row], axis=-1)

    def _to_pixels(
        self, pose: NDArray[np.float64], body_points: NDArray[np.float64]
    ) -> list[tuple[int, int]]:
        """Whole pixels of points ``(n, 2)`` given in the robot frame at ``pose``, m."""
        rotation = body_to_world(pose[2])[:2, :2]
        pixels = np.round(self.world_to_pixel(body_points @ rotation.T + pose[:2])).astype(int)
        return [(int(c), int(r)) for c, r in pixels]

    def frame(self) -> NDArray[np.uint8]:
        """The current picture, a new ``(height, width, 3)`` uint8 RGB array (``rgb_array``).

        :raises gymnasium.error.ResetNeeded: before :meth:`reset`.
        :raises gymnasium.error.DependencyNotInstalled: pygame is not installed.
        """
        pygame = import_pygame()
        surface = pygame.Surface((self.width, self.height))
        self._draw(pygame, surface)
        return np.transpose(np.array(pygame.surfarray.pixels3d(surface)), axes=(1, 0, 2))

    def show(self, fps: float) -> None:
        """Draw the current picture in a pygame window (``human``).

        It then waits for the next of ``fps`` frames per second, as Gymnasium's classic-control envs.

        :raises ValueError: a non-positive or non-finite ``fps``.
        :raises gymnasium.error.ResetNeeded: before :meth:`reset`.
        :raises gymnasium.error.DependencyNotInstalled: pygame is not installed.
        :raises pygame.error: no window can be opened (no display).
        """
        check_real(fps, "fps", above=0.0)
        pygame = import_pygame()
        if self._last is None:
            raise ResetNeeded("call Renderer.reset(info) before show(fps)")
        if self._window is None:
            try:
                pygame.display.init()
                self._window = pygame.display.set_mode((self.width, self.height))
            except pygame.error as error:
                raise pygame.error(
                    f'render_mode="human" needs a display and pygame cannot open one ({error}); set '
                    "DISPLAY, or SDL_VIDEODRIVER=dummy for a window that is not shown, or use "
                    'render_mode="rgb_array"'
                ) from error
            pygame.display.set_caption("MecanumTrack-v0")
            self._clock = pygame.time.Clock()
        self._draw(pygame, self._window)
        pygame.event.pump()
        self._clock.tick(fps)
        pygame.display.flip()

    def close(self) -> None:
        """Close the window, if one is open."""
        if self._window is not None:
            import_pygame().display.quit()
            self._window = None
            self._clock = None

    def _draw(self, pygame: Any, surface: Any) -> None:
        """Draw the picture of the records on ``surface``."""
        if self._last is None:
            raise ResetNeeded("call Renderer.reset(info) before drawing a frame")
        surface.fill(COLOURS["background"])
        self._draw_grid(pygame, surface)
        for trail, colour in ((self._reference_xy, "reference_path"), (self._robot_xy, "robot_path")):
            if len(trail) > 1:
                points = [tuple(p) for p in np.round(self.world_to_pixel(trail)).astype(int).tolist()]
                pygame.draw.lines(surface, COLOURS[colour], False, points, _TRAIL_WIDTH)
        pose, reference, torque, disturbance = self._last
        self._draw_robot(pygame, surface, pose, torque)
        self._draw_reference(pygame, surface, reference)
        if np.any(disturbance != 0.0):
            rect = pygame.Rect(0, 0, self.width, self.height)
            pygame.draw.rect(surface, COLOURS["disturbance"], rect, _BORDER_PIXELS)

    def _draw_grid(self, pygame: Any, surface: Any) -> None:
        step = 0.5
        while step * self.scale < _MIN_GRID_PIXELS:
            step *= 2.0
        x_min, x_max, y_min, y_max = self.view
        for x in np.arange(math.floor(x_min / step), math.ceil(x_max / step) + 1) * step:
            col = math.floor(self.world_to_pixel([x, 0.0])[0])
            pygame.draw.line(surface, COLOURS["grid"], (col, 0), (col, self.height - 1))
        for y in np.arange(math.floor(y_min / step), math.ceil(y_max / step) + 1) * step:
            row = math.floor(self.world_to_pixel([0.0, y])[1])
            pygame.draw.line(surface, COLOURS["grid"], (0, row), (self.width - 1, row))

    def _polygon(self, pygame: Any, surface: Any, points: list[tuple[int, int]], colour: Any) -> None:
        pygame.gfxdraw.aapolygon(surface, points, colour)
        pygame.gfxdraw.filled_polygon(surface, points, colour)

    def _draw_robot(
        self, pygame: Any, surface: Any, pose: NDArray[np.float64], torque: NDArray[np.float64]
    ) -> None:
        length = self._half_size[1]
        r = self._wheel_radius
        self._polygon(pygame, surface, self._to_pixels(pose, _BOX * self._half_size), COLOURS["body"])
        inner = np.maximum(0.0, np.array([0.5 * r, r]) - 1.0 / self.scale)  # one dark pixel around
        share = np.clip(torque / self._torque_limit, -1.0, 1.0)
        font = self._font(pygame, max(8, round(0.12 * self.scale)))
        wheel = np.array(COLOURS["wheel"], dtype=float)
        for number, (corner, fraction) in enumerate(zip(WHEEL_CORNERS, share, strict=True), start=1):
            centre = corner * self._half_size  # a wheel is R wide and 2R long
            outline = self._to_pixels(pose, centre + _BOX * [0.5 * r, r])
            self._polygon(pygame, surface, outline, COLOURS["wheel"])
            tint = np.array(COLOURS["torque_forward" if fraction > 0.0 else "torque_backward"], dtype=float)
            colour = tuple(int(c) for c in np.round(wheel + abs(fraction) * (tint - wheel)))
            self._polygon(pygame, surface, self._to_pixels(pose, centre + _BOX * inner), colour)
            label = font.render(str(number), False, COLOURS["digit"])
            at = self._to_pixels(pose, (centre - corner * (r + 0.06))[None, :])[0]  # inboard, on the body
            surface.blit(label, label.get_rect(center=at))
        # From the centre to 0.25 m beyond the front edge, 5 cm wide, with a 24 cm wide head.
        shaft = np.array([[0.025, 0.0], [0.025, length], [-0.025, length], [-0.025, 0.0]])
        head = np.array([[0.12, length - 0.05], [0.0, length + 0.25], [-0.12, length - 0.05]])
        for part in (shaft, head):
            self._polygon(pygame, surface, self._to_pixels(pose, part), COLOURS["heading"])

    def _font(self, pygame: Any, size: int) -> Any:
        """The default font of pygame at ``size`` pixels (cached)."""
        if not pygame.font.get_init():
            pygame.font.init()
            self._fonts.clear()
        if size not in self._fonts:
            self._fonts[size] = pygame.font.Font(None, size)
        return self._fonts[size]

    def _draw_reference(self, pygame: Any, surface: Any, reference: NDArray[np.float64]) -> None:
        centre = tuple(int(v) for v in np.round(self.world_to_pixel(reference[:2])))
        radius = max(3, round(0.1 * self.scale))
        pygame.draw.circle(surface, COLOURS["reference"], centre, radius, 2)
        tick = self._to_pixels(reference, np.array([[0.0, 0.0], [0.0, 0.3]]))
        pygame.draw.line(surface, COLOURS["reference"], tick[0], tick[1], 2)
