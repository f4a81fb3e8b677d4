import math
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mecanum_gym  # noqa: F401  (registers MecanumTrack-v0)
from mecanum_gym.rendering import (
    COLOURS,
    DIGIT_GLYPHS,
    WHEEL_CORNERS,
    Renderer,
    draw_polyline,
    fill_convex_polygon,
    fill_disc,
)
from mecanum_gym.robot import inverse_kinematics_matrix
from mecanum_gym.scenarios import make_scenario
from mecanum_gym.simulator import SimulationConfig

PAPER = make_scenario("paper")
CONFIG = SimulationConfig()
ROBOT = PAPER.robot
# The paper's circle (radius 2 m about the origin) plus the robot's half diagonal and 0.3 m, rounded
# out to whole metres, is [-3, 3] on both axes: 400 pixels for 6 m, the origin at the frame centre.
PAPER_SCALE = 400 / 6.0
FAR_REFERENCE = np.array([-2.0, -2.0, 0.0])  # keeps the reference marker off the robot


def paper_pixel(x: float, y: float) -> np.ndarray:
    return np.array([200.0 + x * PAPER_SCALE, 200.0 - y * PAPER_SCALE])


def make_info(pose, reference=FAR_REFERENCE, torque=(0, 0, 0, 0), disturbance=(0, 0, 0, 0)) -> dict:
    return {
        "pose": np.asarray(pose, dtype=float),
        "reference": np.asarray(reference, dtype=float),
        "torque": np.asarray(torque, dtype=float),
        "disturbance": np.asarray(disturbance, dtype=float),
    }


def render_one(pose, renderer: Renderer | None = None, **info) -> np.ndarray:
    renderer = renderer or Renderer(PAPER, CONFIG)
    renderer.reset(make_info(pose, **info))
    return renderer.frame()


def pixels_of(frame: np.ndarray, colour_name: str) -> np.ndarray:
    """(n, 2) column, row of the pixel centres that have exactly this colour."""
    rows, cols = np.nonzero(np.all(frame == COLOURS[colour_name], axis=-1))
    return np.stack([cols + 0.5, rows + 0.5], axis=-1)


def rotation(phi: float) -> np.ndarray:
    return np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])


# --- rasteriser against geometry -----------------------------------------------------------------


def test_polygon_fills_the_pixels_whose_centres_are_inside():
    mask = np.zeros((60, 60), dtype=bool)
    fill_convex_polygon(mask, np.array([[10.0, 20.0], [30.0, 20.0], [30.0, 25.0], [10.0, 25.0]]), True)
    expected = np.zeros_like(mask)
    expected[20:25, 10:30] = True
    assert np.array_equal(mask, expected)
    # Clockwise winding and a rotated square: the count is the area up to the boundary pixels.
    mask[:] = False
    square = np.array([[30.0, 10.0], [50.0, 30.0], [30.0, 50.0], [10.0, 30.0]])  # side 20 sqrt(2)
    fill_convex_polygon(mask, square, True)
    assert abs(mask.sum() - 800.0) <= 4 * 20 * math.sqrt(2) * 0.5


def test_disc_and_ring_areas_and_clipping():
    mask = np.zeros((100, 100), dtype=bool)
    fill_disc(mask, np.array([50.0, 50.0]), 20.0, True)
    assert abs(mask.sum() - math.pi * 400) < 2 * math.pi * 20 * 0.5
    mask[:] = False
    fill_disc(mask, np.array([50.0, 50.0]), 20.0, True, inner_radius=15.0)
    assert abs(mask.sum() - math.pi * (400 - 225)) < 2 * math.pi * 35 * 0.5
    assert not mask[50, 50]
    mask[:] = False
    fill_disc(mask, np.array([0.0, 0.0]), 10.0, True)  # a quarter lies in the frame
    assert abs(mask.sum() - math.pi * 100 / 4) < math.pi * 10 * 0.5 + 20


def test_polyline_is_a_thick_line_and_pieces_draw_the_same_pixels():
    mask = np.zeros((100, 100), dtype=bool)
    draw_polyline(mask, np.array([[10.2, 50.5], [60.7, 50.5]]), 1.0, True)
    expected = np.zeros_like(mask)
    expected[50, 9:62] = True  # the disc of radius 1 is a plus: one pixel beyond each end
    expected[49, 10:61] = expected[51, 10:61] = True
    assert np.array_equal(mask, expected)
    points = np.array([[5.0, 5.0], [40.3, 12.0], [70.0, 80.5], [20.0, 90.0], [20.0, 90.0]])
    whole, pieces = np.zeros_like(mask), np.zeros_like(mask)
    draw_polyline(whole, points, 1.0, True)
    draw_polyline(pieces, points[:3], 1.0, True)
    draw_polyline(pieces, points[2:], 1.0, True)
    assert np.array_equal(whole, pieces)


# --- the frame -----------------------------------------------------------------------------------


def test_env_frame_shape_dtype_and_passive_checker_silent():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("MecanumTrack-v0", render_mode="rgb_array")
        env.reset(seed=3)
        first = env.render()
        env.step(env.action_space.sample())
        frame = env.render()
        env.close()
    for f in (first, frame):
        assert isinstance(f, np.ndarray)
        assert f.shape == (400, 400, 3)
        assert f.dtype == np.uint8
    renderer = Renderer(PAPER, CONFIG, width=300, height=200)
    renderer.reset(make_info([0.0, 0.0, 0.0]))
    assert renderer.frame().shape == (200, 300, 3)


def test_check_env_silent_with_rgb_array(monkeypatch):
    # check_env also builds a "human" env from the spec; on a machine without a display, let the
    # window code run on matplotlib's Agg canvas by reporting an interactive backend.
    import matplotlib.pyplot as plt

    monkeypatch.setattr(plt, "get_backend", lambda: "tkagg")
    env = gym.make("MecanumTrack-v0", render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


def test_body_is_where_the_robot_is_and_moves_by_the_scale():
    renderer = Renderer(PAPER, CONFIG)
    a = pixels_of(render_one([0.3, 0.2, 0.0], renderer), "body")
    assert renderer.view == (-3.0, 3.0, -3.0, 3.0)
    assert renderer.scale == pytest.approx(PAPER_SCALE)
    # The body's pixel area is its 2W x 2L rectangle less the wheels, numbers and arrow over it.
    body_area = 4 * ROBOT.half_width * ROBOT.half_length * PAPER_SCALE**2
    assert 0.8 * body_area < len(a) < body_area
    assert np.allclose(a.mean(axis=0), paper_pixel(0.3, 0.2), atol=1.5)
    b = pixels_of(render_one([0.3 + 0.6, 0.2 - 0.45, 0.0], renderer), "body")
    assert renderer.view == (-3.0, 3.0, -3.0, 3.0)
    shift = b.mean(axis=0) - a.mean(axis=0)
    assert np.allclose(shift, [0.6 * PAPER_SCALE, 0.45 * PAPER_SCALE], atol=0.5)


def test_equal_axes_in_a_wide_frame():
    renderer = Renderer(PAPER, CONFIG, width=600, height=300)
    a = pixels_of(render_one([0.0, 0.0, 0.0], renderer), "body").mean(axis=0)
    b = pixels_of(render_one([1.0, 1.0, 0.0], renderer), "body").mean(axis=0)
    scale = 300 / 6.0  # the 6 m of height fill the 300 rows
    assert renderer.scale == pytest.approx(scale)
    assert np.allclose(b - a, [scale, -scale], atol=0.5)
    assert np.allclose(a, [300.0, 150.0], atol=1.5)


@pytest.mark.parametrize("phi", [0.0, 0.7, math.pi / 2, 2.5, -2.0, math.pi])
def test_heading_arrow_points_to_the_front_and_rotates_with_phi(phi):
    renderer = Renderer(PAPER, CONFIG)
    frame = render_one([-0.4, 0.5, phi], renderer)
    centre = paper_pixel(-0.4, 0.5)
    arrow = pixels_of(frame, "heading") - centre
    # The front is the body's +y: at world angle phi + pi/2; rows grow downwards.
    mean = arrow.mean(axis=0)
    angle = math.atan2(-mean[1], mean[0])
    error = (angle - (phi + math.pi / 2) + math.pi) % (2 * math.pi) - math.pi
    assert abs(error) < math.radians(3)
    # From the centre forwards, its tip 0.25 m beyond the front edge.
    front = np.array([-math.sin(phi), -math.cos(phi)])  # world (-sin, cos) in (column, row)
    along = arrow @ front
    assert along.min() > -1.5
    assert along.max() == pytest.approx((ROBOT.half_length + 0.25) * PAPER_SCALE, abs=2.5)  # sharp tip


def test_wheel_corners_follow_the_rows_of_eq5():
    # A wheel at (dx, dy) rolls with its contact point, which moves at (vx - w dy, vy + w dx); row i
    # of R J = [a_i, 1, c_i] must then be a_i (vx - w dy) + (vy + w dx) for every body velocity.
    rows = inverse_kinematics_matrix(ROBOT) * ROBOT.wheel_radius
    corners = WHEEL_CORNERS * [ROBOT.half_width, ROBOT.half_length]
    rng = np.random.default_rng(0)
    for row, (dx, dy) in zip(rows, corners, strict=True):
        a, one, _ = row
        assert one == pytest.approx(1.0)
        for vx, vy, w in rng.normal(size=(5, 3)):
            contact = np.array([vx - w * dy, vy + w * dx])
            assert row @ [vx, vy, w] == pytest.approx(a * contact[0] + contact[1])
    # In words, as documented: counter-clockwise from the front right.
    assert WHEEL_CORNERS.tolist() == [[1, 1], [-1, 1], [-1, -1], [1, -1]]


@pytest.mark.parametrize("wheel", [0, 1, 2, 3])
def test_torque_on_one_wheel_lights_that_wheel_in_the_env(wheel):
    env = gym.make("MecanumTrack-v0", render_mode="rgb_array")
    phi = 0.6
    env.reset(seed=0, options={"initial_pose": [0.4, -0.3, phi]})
    for sign, colour in ((1.0, "torque_forward"), (-1.0, "torque_backward")):
        action = np.zeros(4, dtype=np.float32)
        action[wheel] = sign
        _, _, _, _, info = env.step(action)
        assert info["torque"][wheel] == pytest.approx(sign * env.unwrapped.torque_limit)
        frame = env.render()
        lit = pixels_of(frame, colour)
        corner = info["pose"][:2] + rotation(info["pose"][2]) @ (
            WHEEL_CORNERS[wheel] * [ROBOT.half_width, ROBOT.half_length]
        )
        assert len(lit) > 10
        assert np.allclose(lit.mean(axis=0), paper_pixel(*corner), atol=1.0)
        other = "torque_backward" if sign > 0 else "torque_forward"
        assert len(pixels_of(frame, other)) == 0
    env.close()


def test_wheel_numbers_are_printed_beside_their_wheels():
    renderer = Renderer(PAPER, CONFIG)
    frame = render_one([0.0, 0.0, 0.0], renderer)
    centre = paper_pixel(0.0, 0.0)
    digits = pixels_of(frame, "digit")
    for corner, glyph in zip(WHEEL_CORNERS, DIGIT_GLYPHS, strict=True):
        # The quadrant of this corner (rows grow downwards).
        side = (np.sign(digits[:, 0] - centre[0]) == corner[0]) & (
            np.sign(centre[1] - digits[:, 1]) == corner[1]
        )
        cols, rows = np.floor(digits[side]).astype(int).T
        cell = (cols.max() - cols.min() + 1) // 3
        assert cell >= 1
        assert (cols.max() - cols.min() + 1, rows.max() - rows.min() + 1) == (3 * cell, 5 * cell)
        bitmap = np.zeros((5 * cell, 3 * cell), dtype=bool)
        bitmap[rows - rows.min(), cols - cols.min()] = True
        assert np.array_equal(bitmap[::cell, ::cell], glyph)
        assert np.array_equal(bitmap, np.kron(glyph, np.ones((cell, cell), dtype=bool)))


def test_reference_marker_is_at_the_reference():
    renderer = Renderer(PAPER, CONFIG)
    frame = render_one([1.5, 1.5, 0.0], renderer, reference=[-1.0, -0.5, 0.0])
    marker = pixels_of(frame, "reference")
    # A ring plus a tick towards +y: the ring's centre column and, above it, the tick.
    assert np.allclose(np.median(marker[:, 0]), paper_pixel(-1.0, -0.5)[0], atol=1.0)
    assert np.all(np.linalg.norm(marker - paper_pixel(-1.0, -0.5), axis=1) < 0.35 * PAPER_SCALE)
    assert marker[:, 1].mean() < paper_pixel(-1.0, -0.5)[1]


def circle_info(t: float, disturbance: float = 0.0) -> dict:
    reference = [2 * math.sin(0.25 * t), 2 * math.cos(0.25 * t), 0.0]
    pose = [0.9 * reference[0], 0.9 * reference[1], 0.1 * math.sin(t)]
    return make_info(pose, reference=reference, disturbance=[disturbance] * 4)


def test_paths_grow_and_reset_clears_them():
    renderer = Renderer(PAPER, CONFIG)
    renderer.reset(circle_info(0.0))
    first = renderer.frame()
    assert len(pixels_of(first, "robot_path")) == 0  # one point, under the body
    counts = []
    for k in range(1, 601):
        renderer.record(circle_info(0.01 * k))
        if k % 150 == 0:
            frame = renderer.frame()
            counts.append((len(pixels_of(frame, "robot_path")), len(pixels_of(frame, "reference_path"))))
    robot_counts, reference_counts = np.array(counts).T
    assert np.all(np.diff(robot_counts) > 0) and np.all(np.diff(reference_counts) > 0)
    # About 3 pixels wide along the arc length drawn (0.45 m/s for the robot, 0.5 m/s reference).
    assert robot_counts[-1] == pytest.approx(3 * 0.45 * 6.0 * PAPER_SCALE, rel=0.25)
    renderer.reset(circle_info(0.0))
    assert np.array_equal(renderer.frame(), first)


def test_env_reset_clears_the_path_and_is_deterministic():
    env = gym.make("MecanumTrack-v0", render_mode="rgb_array")
    env.reset(seed=5)
    fresh = env.render()
    for _ in range(200):
        env.step(np.array([0.3, 0.3, 0.3, 0.3], dtype=np.float32))
    moved = env.render()
    assert len(pixels_of(moved, "robot_path")) > len(pixels_of(fresh, "robot_path"))
    env.reset(seed=5)
    assert np.array_equal(env.render(), fresh)
    env.close()


def test_a_frame_depends_on_the_records_only():
    every, last = Renderer(PAPER, CONFIG), Renderer(PAPER, CONFIG)
    for renderer in (every, last):
        renderer.reset(circle_info(0.0))
    for k in range(1, 400):
        info = circle_info(0.02 * k)
        if k > 300:  # run off to the right, so that the view grows
            info["pose"][0] += 0.02 * (k - 300)
        for renderer in (every, last):
            renderer.record(info)
        every.frame()
    assert every.view != (-3.0, 3.0, -3.0, 3.0)
    assert np.array_equal(every.frame(), last.frame())


def test_view_grows_to_show_the_robot_and_never_shrinks():
    renderer = Renderer(PAPER, CONFIG)
    renderer.reset(make_info([0.0, 0.0, 0.0], reference=[0.0, 2.0, 0.0]))
    full_body = len(pixels_of(renderer.frame(), "body"))
    renderer.record(make_info([5.2, -4.1, 0.0], reference=[0.0, 2.0, 0.0]))
    frame = renderer.frame()
    view = renderer.view
    assert all(v == round(v) for v in view)  # whole metres
    assert view[1] >= 5.2 + math.hypot(ROBOT.half_width, ROBOT.half_length)
    assert view[2] <= -4.1 - math.hypot(ROBOT.half_width, ROBOT.half_length)
    # The whole body is in the frame: as many body pixels as at the smaller scale's area ratio.
    ratio = (renderer.scale / PAPER_SCALE) ** 2
    assert len(pixels_of(frame, "body")) == pytest.approx(full_body * ratio, rel=0.1)
    renderer.record(make_info([0.0, 0.0, 0.0], reference=[0.0, 2.0, 0.0]))
    renderer.frame()
    assert renderer.view == view


def test_disturbance_border_follows_the_paper_window():
    env = gym.make("MecanumTrack-v0", render_mode="rgb_array")
    env.reset(seed=0, options={"initial_pose": [0.0, 0.0, 0.0]})
    zero = np.zeros(4, dtype=np.float32)
    frames = {}
    for _ in range(1050):
        _, _, terminated, _, info = env.step(zero)
        assert not terminated
        if round(info["time"], 2) in (5.0, 10.5):
            frames[round(info["time"], 2)] = (env.render(), info["disturbance"].copy())
    env.close()
    quiet, quiet_disturbance = frames[5.0]
    active, active_disturbance = frames[10.5]
    assert np.all(quiet_disturbance == 0.0) and np.all(active_disturbance != 0.0)
    assert len(pixels_of(quiet, "disturbance")) == 0
    border = np.zeros((400, 400), dtype=bool)
    border[:4] = border[-4:] = border[:, :4] = border[:, -4:] = True
    assert np.array_equal(np.all(active == COLOURS["disturbance"], axis=-1), border)


# --- bad input and the human window --------------------------------------------------------------


@pytest.mark.parametrize("size", [0, 15, 3.5, True, "400"])
def test_bad_frame_size(size):
    with pytest.raises(ValueError, match="width"):
        Renderer(PAPER, CONFIG, width=size)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"pose": None}, "'pose'"),
        ({"pose": [0.0, 0.0]}, r"shape \(3,\)"),
        ({"reference": [0.0, math.nan, 0.0]}, "finite"),
        ({"torque": ["a", "b", "c", "d"]}, "'torque'"),
        ({"disturbance": np.zeros(3)}, r"shape \(4,\)"),
    ],
)
def test_bad_info(change, message):
    info = make_info([0.0, 0.0, 0.0])
    for key, value in change.items():
        if value is None:
            del info[key]
        else:
            info[key] = value
    renderer = Renderer(PAPER, CONFIG)
    with pytest.raises(ValueError, match=message):
        renderer.reset(info)
    renderer.reset(make_info([0.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match=message):
        renderer.record(info)
    with pytest.raises(ValueError, match="mapping"):
        renderer.record([1, 2, 3])


def test_record_and_frame_need_a_reset():
    renderer = Renderer(PAPER, CONFIG)
    with pytest.raises(gym.error.ResetNeeded):
        renderer.frame()
    with pytest.raises(gym.error.ResetNeeded):
        renderer.record(make_info([0.0, 0.0, 0.0]))


def test_human_window_shows_the_frame_and_closes(monkeypatch):
    import matplotlib.pyplot as plt

    monkeypatch.setattr(plt, "get_backend", lambda: "tkagg")  # Agg canvas, no display needed
    renderer = Renderer(PAPER, CONFIG)
    before = set(plt.get_fignums())
    first = render_one([0.0, 0.0, 0.0], renderer)
    renderer.show(first, 200)
    second = render_one([1.0, 0.0, 0.0], renderer)
    renderer.show(second, 200)
    (number,) = set(plt.get_fignums()) - before  # one window for both frames
    assert np.array_equal(np.asarray(plt.figure(number).axes[0].images[0].get_array()), second)
    renderer.close()
    assert not plt.fignum_exists(number)
    with pytest.raises(ValueError, match="fps"):
        renderer.show(second, 0)


def test_human_mode_names_what_is_missing(monkeypatch):
    import matplotlib.pyplot as plt

    renderer = Renderer(PAPER, CONFIG)
    frame = render_one([0.0, 0.0, 0.0], renderer)
    monkeypatch.setattr(plt, "get_backend", lambda: "agg")
    with pytest.raises(RuntimeError, match="display"):
        renderer.show(frame, 50)
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)
    with pytest.raises(gym.error.DependencyNotInstalled, match="matplotlib"):
        renderer.show(frame, 50)
