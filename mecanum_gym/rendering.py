"""Top-view frames of ``MecanumTrack-v0``, drawn with numpy alone.

The picture is the world frame seen from above (x to the right, y up, equal axes, metres):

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
whole metres. It never shrinks within an episode and changes only when a point leaves it, so a
frame depends on the records alone, not on which earlier frames were drawn.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled, ResetNeeded
from numpy.typing import ArrayLike, NDArray

from mecanum_gym.robot import body_to_world
from mecanum_gym.scenarios import Scenario
from mecanum_gym.simulator import SimulationConfig

__all__ = [
    "COLOURS",
    "DIGIT_GLYPHS",
    "WHEEL_CORNERS",
    "Renderer",
    "draw_polyline",
    "fill_convex_polygon",
    "fill_disc",
    "stamp_glyph",
]

#: Wheel ``i + 1``'s centre in the robot frame, in units of ``(W, L)`` (see the module docstring).
WHEEL_CORNERS: NDArray[np.float64] = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])

#: RGB colour of each element of the picture.
COLOURS: dict[str, NDArray[np.uint8]] = {
    name: np.array(rgb, dtype=np.uint8)
    for name, rgb in {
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
    }.items()
}

#: 3 x 5 bitmaps of the wheel numbers 1 to 4 (row 0 at the top).
DIGIT_GLYPHS: NDArray[np.bool_] = np.array(
    [
        [[0, 1, 0], [1, 1, 0], [0, 1, 0], [0, 1, 0], [1, 1, 1]],
        [[1, 1, 1], [0, 0, 1], [1, 1, 1], [1, 0, 0], [1, 1, 1]],
        [[1, 1, 1], [0, 0, 1], [1, 1, 1], [0, 0, 1], [1, 1, 1]],
        [[1, 0, 1], [1, 0, 1], [1, 1, 1], [0, 0, 1], [0, 0, 1]],
    ],
    dtype=bool,
)

_VIEW_MARGIN = 0.3  # m beyond the robot's half diagonal
_VIEW_QUANTUM = 1.0  # m, the view's bounds are multiples of it
_MIN_GRID_PIXELS = 20.0
_TRAIL_RADIUS = 1.0  # pixels: a trail is about 3 pixels wide
_BORDER_PIXELS = 4
_NON_INTERACTIVE_BACKENDS = {"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"}

Target = NDArray[np.uint8] | NDArray[np.bool_]


def _clip_box(target: Target, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> tuple[int, int, int, int]:
    """Pixel index box ``(c0, c1, r0, r1)`` covering ``[lo, hi]`` (col, row), clipped to the target."""
    height, width = target.shape[:2]
    c0, r0 = max(0, math.floor(lo[0])), max(0, math.floor(lo[1]))
    c1, r1 = min(width, math.ceil(hi[0]) + 1), min(height, math.ceil(hi[1]) + 1)
    return c0, c1, r0, r1


def fill_convex_polygon(target: Target, vertices: NDArray[np.float64], value: Any) -> None:
    """Set the pixels whose centres lie in a convex polygon.

    :param target: ``(H, W, 3)`` image or ``(H, W)`` mask, changed in place.
    :param vertices: ``(n, 2)`` corners (column, row) in pixels, in either winding order.
    :param value: the colour (or ``True`` for a mask).
    """
    c0, c1, r0, r1 = _clip_box(target, vertices.min(axis=0), vertices.max(axis=0))
    if c0 >= c1 or r0 >= r1:
        return
    cols = np.arange(c0, c1) + 0.5
    rows = np.arange(r0, r1)[:, None] + 0.5
    following = np.concatenate([vertices[1:], vertices[:1]])
    edges = following - vertices
    twice_area = np.sum(vertices[:, 0] * following[:, 1] - following[:, 0] * vertices[:, 1])
    winding = 1.0 if twice_area >= 0.0 else -1.0
    inside = np.ones((r1 - r0, c1 - c0), dtype=bool)
    for (x0, y0), (ex, ey) in zip(vertices, edges, strict=True):
        inside &= winding * (ex * (rows - y0) - ey * (cols - x0)) >= 0.0
    target[r0:r1, c0:c1][inside] = value


def fill_disc(
    target: Target, centre: NDArray[np.float64], radius: float, value: Any, inner_radius: float = 0.0
) -> None:
    """Set the pixels whose centres lie within ``radius`` of ``centre`` (and beyond ``inner_radius``).

    :param target: ``(H, W, 3)`` image or ``(H, W)`` mask, changed in place.
    :param centre: (column, row) in pixels.
    :param radius: outer radius, pixels.
    :param value: the colour (or ``True`` for a mask).
    :param inner_radius: a ring's inner radius, pixels (0: a full disc).
    """
    c0, c1, r0, r1 = _clip_box(target, centre - radius, centre + radius)
    if c0 >= c1 or r0 >= r1:
        return
    dx = np.arange(c0, c1) + 0.5 - centre[0]
    dy = np.arange(r0, r1)[:, None] + 0.5 - centre[1]
    d2 = dx**2 + dy**2
    target[r0:r1, c0:c1][(d2 <= radius**2) & (d2 >= inner_radius**2)] = value


def draw_polyline(target: Target, points: NDArray[np.float64], radius: float, value: Any) -> None:
    """Draw a thick polyline by stamping a disc every half pixel along it.

    The pixels set depend on each segment alone, so drawing a polyline in pieces that share their
    end points sets the same pixels as drawing it at once.

    :param target: ``(H, W, 3)`` image or ``(H, W)`` mask, changed in place.
    :param points: ``(n, 2)`` vertices (column, row) in pixels, ``n >= 1``.
    :param radius: half the line width, pixels.
    :param value: the colour (or ``True`` for a mask).
    """
    steps = np.diff(points, axis=0)
    counts = np.maximum(1, np.ceil(2.0 * np.hypot(steps[:, 0], steps[:, 1]))).astype(np.int64)
    segment = np.repeat(np.arange(len(steps)), counts)
    fraction = (np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)) / counts[segment]
    samples = np.vstack([points[segment] + fraction[:, None] * steps[segment], points[-1:]])
    span = math.floor(radius)
    offsets = np.array(
        [
            (dc, dr)
            for dr in range(-span, span + 1)
            for dc in range(-span, span + 1)
            if dc * dc + dr * dr <= radius**2
        ]
    )
    pixels = (np.floor(samples).astype(np.int64)[:, None, :] + offsets[None, :, :]).reshape(-1, 2)
    height, width = target.shape[:2]
    keep = (pixels[:, 0] >= 0) & (pixels[:, 0] < width) & (pixels[:, 1] >= 0) & (pixels[:, 1] < height)
    target[pixels[keep, 1], pixels[keep, 0]] = value


def stamp_glyph(
    target: Target, glyph: NDArray[np.bool_], centre: NDArray[np.float64], cell: int, value: Any
) -> None:
    """Draw a bitmap, each of its cells ``cell x cell`` pixels, centred at ``centre`` (column, row)."""
    mask = np.kron(glyph, np.ones((cell, cell), dtype=bool))
    height, width = target.shape[:2]
    top = round(centre[1] - mask.shape[0] / 2)
    left = round(centre[0] - mask.shape[1] / 2)
    r0, r1 = max(0, top), min(height, top + mask.shape[0])
    c0, c1 = max(0, left), min(width, left + mask.shape[1])
    if r0 < r1 and c0 < c1:
        target[r0:r1, c0:c1][mask[r0 - top : r1 - top, c0 - left : c1 - left]] = value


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
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 16:
                raise ValueError(f"{name} must be a whole number of pixels >= 16, got {value!r}")
        self.width, self.height = int(width), int(height)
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
        self._view: tuple[float, float, float, float] | None = None
        self._background = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self._reference_mask = np.zeros((self.height, self.width), dtype=bool)
        self._robot_mask = np.zeros((self.height, self.width), dtype=bool)
        self._drawn = 0
        self._figure: Any = None
        self._image: Any = None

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
        self._view = None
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
        self._robot_xy.append((float(last[0][0]), float(last[0][1])))
        self._reference_xy.append((float(last[1][0]), float(last[1][1])))

    @property
    def view(self) -> tuple[float, float, float, float]:
        """The world box ``(x_min, x_max, y_min, y_max)`` that the frame must show, m.

        The frame shows at least this box, centred, at the largest scale that fits it.
        """
        lo = np.minimum(self._path_lo, self._lo) - self._margin
        hi = np.maximum(self._path_hi, self._hi) + self._margin
        lo = np.floor(lo / _VIEW_QUANTUM) * _VIEW_QUANTUM
        hi = np.ceil(hi / _VIEW_QUANTUM) * _VIEW_QUANTUM
        return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])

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

    def _to_pixels(self, pose: NDArray[np.float64], body_points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Pixels of points ``(n, 2)`` given in the robot frame at ``pose``, m."""
        rotation = body_to_world(pose[2])[:2, :2]
        return self.world_to_pixel(body_points @ rotation.T + pose[:2])

    def _rebuild(self, view: tuple[float, float, float, float]) -> None:
        """Redraw the grid and forget the drawn trails for a new view."""
        self._view = view
        self._background[:] = COLOURS["background"]
        step = 0.5
        while step * self.scale < _MIN_GRID_PIXELS:
            step *= 2.0
        x_min, x_max, y_min, y_max = view
        for x in np.arange(math.floor(x_min / step), math.ceil(x_max / step) + 1) * step:
            col = math.floor(self.world_to_pixel([x, 0.0])[0])
            if 0 <= col < self.width:
                self._background[:, col] = COLOURS["grid"]
        for y in np.arange(math.floor(y_min / step), math.ceil(y_max / step) + 1) * step:
            row = math.floor(self.world_to_pixel([0.0, y])[1])
            if 0 <= row < self.height:
                self._background[row, :] = COLOURS["grid"]
        self._reference_mask[:] = False
        self._robot_mask[:] = False
        self._drawn = 0

    def frame(self) -> NDArray[np.uint8]:
        """The current picture, a new ``(height, width, 3)`` uint8 RGB array.

        :raises gymnasium.error.ResetNeeded: before :meth:`reset`.
        """
        if self._last is None:
            raise ResetNeeded("call Renderer.reset(info) before frame()")
        view = self.view
        if view != self._view:
            self._rebuild(view)
        start = max(0, self._drawn - 1)
        for mask, trail in ((self._reference_mask, self._reference_xy), (self._robot_mask, self._robot_xy)):
            draw_polyline(mask, self.world_to_pixel(trail[start:]), _TRAIL_RADIUS, True)
        self._drawn = len(self._robot_xy)
        image = self._background.copy()
        image[self._reference_mask] = COLOURS["reference_path"]
        image[self._robot_mask] = COLOURS["robot_path"]
        pose, reference, torque, disturbance = self._last
        self._draw_robot(image, pose, torque)
        self._draw_reference(image, reference)
        if np.any(disturbance != 0.0):
            b = _BORDER_PIXELS
            for region in (image[:b], image[-b:], image[:, :b], image[:, -b:]):
                region[:] = COLOURS["disturbance"]
        return image

    def _draw_robot(
        self, image: NDArray[np.uint8], pose: NDArray[np.float64], torque: NDArray[np.float64]
    ) -> None:
        length = self._half_size[1]
        r = self._wheel_radius
        box = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
        fill_convex_polygon(image, self._to_pixels(pose, box * self._half_size), COLOURS["body"])
        cell = max(1, round(0.025 * self.scale))
        inner = np.maximum(0.0, np.array([0.5 * r, r]) - 1.0 / self.scale)  # one dark pixel around
        share = np.clip(torque / self._torque_limit, -1.0, 1.0)
        for corner, glyph, fraction in zip(WHEEL_CORNERS, DIGIT_GLYPHS, share, strict=True):
            centre = corner * self._half_size  # a wheel is R wide and 2R long
            fill_convex_polygon(image, self._to_pixels(pose, centre + box * [0.5 * r, r]), COLOURS["wheel"])
            tint = COLOURS["torque_forward" if fraction > 0.0 else "torque_backward"]
            colour = np.round(COLOURS["wheel"] + abs(fraction) * (tint.astype(float) - COLOURS["wheel"]))
            fill_convex_polygon(image, self._to_pixels(pose, centre + box * inner), colour.astype(np.uint8))
            label = self._to_pixels(pose, (centre - corner * (r + 0.06))[None, :])[0]  # inboard, on the body
            stamp_glyph(image, glyph, label, cell, COLOURS["digit"])
        # From the centre to 0.25 m beyond the front edge, 5 cm wide, with a 24 cm wide head.
        shaft = np.array([[0.025, 0.0], [0.025, length], [-0.025, length], [-0.025, 0.0]])
        head = np.array([[0.12, length - 0.05], [0.0, length + 0.25], [-0.12, length - 0.05]])
        for part in (shaft, head):
            fill_convex_polygon(image, self._to_pixels(pose, part), COLOURS["heading"])

    def _draw_reference(self, image: NDArray[np.uint8], reference: NDArray[np.float64]) -> None:
        centre = self.world_to_pixel(reference[:2])
        radius = max(3.0, 0.1 * self.scale)
        fill_disc(image, centre, radius, COLOURS["reference"], inner_radius=radius - 2.0)
        tick = self._to_pixels(reference, np.array([[0.0, 0.0], [0.0, 0.3]]))
        draw_polyline(image, tick, _TRAIL_RADIUS, COLOURS["reference"])

    def show(self, frame: NDArray[np.uint8], fps: float) -> None:
        """Show ``frame`` in a matplotlib window and wait ``1 / fps`` s (``render_mode="human"``).

        :param frame: the picture of :meth:`frame`.
        :param fps: frames per second, > 0.
        :raises ValueError: a non-positive or non-finite ``fps``.
        :raises gymnasium.error.DependencyNotInstalled: matplotlib is not installed.
        :raises RuntimeError: matplotlib has no interactive backend (no display).
        """
        if not (isinstance(fps, (int, float, np.integer, np.floating)) and 0.0 < fps < math.inf):
            raise ValueError(f"fps must be a finite number > 0, got {fps!r}")
        if self._figure is None or not self._plt().fignum_exists(self._figure.number):
            plt = self._plt()
            backend = str(plt.get_backend()).lower()
            if backend in _NON_INTERACTIVE_BACKENDS:
                raise RuntimeError(
                    f'render_mode="human" needs a display: matplotlib\'s backend is {backend!r}, which '
                    'cannot open a window (is DISPLAY set?); use render_mode="rgb_array" instead'
                )
            self._figure, axes = plt.subplots(figsize=(self.width / 100, self.height / 100), dpi=100)
            axes.set_axis_off()
            self._figure.subplots_adjust(0, 0, 1, 1)
            self._image = axes.imshow(frame, interpolation="nearest")
            if self._figure.canvas.manager is not None:
                self._figure.canvas.manager.set_window_title("MecanumTrack-v0")
        self._image.set_data(frame)
        self._plt().pause(1.0 / fps)

    @staticmethod
    def _plt() -> Any:
        try:
            import matplotlib.pyplot as plt
        except ImportError as error:
            raise DependencyNotInstalled(
                'render_mode="human" needs matplotlib: pip install matplotlib (or mecanum-track[plots])'
            ) from error
        return plt

    def close(self) -> None:
        """Close the window, if one is open."""
        if self._figure is not None:
            self._plt().close(self._figure)
            self._figure = None
            self._image = None
