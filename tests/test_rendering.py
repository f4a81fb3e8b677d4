import math
import os
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pygame
import pytest
from gymnasium.utils.env_checker import check_env

import mecanum_gym  # noqa: F401  (registers MecanumTrack-v0)
from mecanum_gym.envs.rendering import COLOURS, WHEEL_CORNERS, Renderer, import_pygame
from mecanum_gym.envs.simulator import SimulationConfig
from mecanum_gym.scenario.presets import make_scenario
from mecanum_gym.scenario.robot import inverse_kinematics_matrix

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


def test_check_env_with_its_render_check_passes_silently():
    # check_env also makes a "human" env from the spec: the test suite's SDL_VIDEODRIVER=dummy
    # (conftest.py) stands for a display.
    assert os.environ["SDL_VIDEODRIVER"] == "dummy"
    for mode in (None, "rgb_array", "human"):
        env = gym.make("MecanumTrack-v0", render_mode=mode)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped)
        env.close()


def test_same_seed_same_frames_bit_for_bit():
    frames = []
    for _ in range(2):
        env = gym.make("MecanumTrack-v0", scenario="randomized", render_mode="rgb_array")
        env.reset(seed=9)
        actions = np.random.default_rng(0).uniform(-1, 1, (60, 4)).astype(np.float32)
        frames.append([env.render()] + [env.step(a) and env.render() for a in actions])
        env.close()
    for a, b in zip(*frames, strict=True):
        assert np.array_equal(a, b)
    assert not np.array_equal(frames[0][0], frames[0][-1])  # the robot moved in the picture


def test_body_is_where_the_robot_is_and_moves_by_the_scale():
    renderer = Renderer(PAPER, CONFIG)
    a = pixels_of(render_one([0.3, 0.2, 0.0], renderer), "body")
    assert renderer.view == (-3.0, 3.0, -3.0, 3.0)
    assert renderer.scale == pytest.approx(PAPER_SCALE)
    # The body's pixel area is its 2W x 2L rectangle less the wheels, numbers and arrow over it.
    body_area = 4 * ROBOT.half_width * ROBOT.half_length * PAPER_SCALE**2
    assert 0.8 * body_area < len(a) < body_area
    # The arrow covers the front half: the middle of the body's extent is the robot's position.
    middle = 0.5 * (a.min(axis=0) + a.max(axis=0))
    assert np.allclose(middle, paper_pixel(0.3, 0.2), atol=1.0)
    extent = a.max(axis=0) - a.min(axis=0) + 1.0
    assert np.allclose(extent, 2 * np.array([ROBOT.half_width, ROBOT.half_length]) * PAPER_SCALE, atol=2.0)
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


@pytest.mark.parametrize("mode", ["rgb_array", "human"])
def test_a_rendering_env_pickles_and_draws_the_same_frames(mode):
    env = gym.make("MecanumTrack-v0", render_mode=mode)
    env.reset(seed=0)
    action = np.full(4, 0.3, dtype=np.float32)
    env.step(action)
    env.render()
    clone = pickle.loads(pickle.dumps(env))
    env.step(action)
    clone.step(action)
    if mode == "rgb_array":
        assert np.array_equal(env.render(), clone.render())
    else:
        assert env.render() is None and clone.render() is None
    env.close()
    clone.close()


def test_wheel_numbers_are_printed_beside_their_wheels():
    renderer = Renderer(PAPER, CONFIG)
    frame = render_one([0.0, 0.0, 0.0], renderer)
    centre = paper_pixel(0.0, 0.0)
    digits = pixels_of(frame, "digit")
    font = import_pygame().font.Font(None, max(8, round(0.12 * renderer.scale)))
    for number, corner in enumerate(WHEEL_CORNERS, start=1):
        # The quadrant of this corner (rows grow downwards) holds the pixels of its number.
        side = (np.sign(digits[:, 0] - centre[0]) == corner[0]) & (
            np.sign(centre[1] - digits[:, 1]) == corner[1]
        )
        glyph = pygame.surfarray.array3d(font.render(str(number), False, COLOURS["digit"]))
        assert side.sum() == np.all(glyph == COLOURS["digit"], axis=-1).sum() > 0
        # Inboard of the wheel's centre by a wheel radius and 6 cm along the diagonal, on the body.
        wheel = corner * [ROBOT.half_width, ROBOT.half_length]
        label = paper_pixel(*(wheel - corner * (ROBOT.wheel_radius + 0.06)))
        assert np.linalg.norm(digits[side].mean(axis=0) - label) < 2.0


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


def test_human_window_shows_the_frame_and_closes():
    env = gym.make("MecanumTrack-v0", render_mode="human")
    env.reset(seed=0)  # opens the window and draws the first frame
    assert env.render() is None
    window = pygame.display.get_surface()
    assert window.get_size() == (400, 400)
    twin = gym.make("MecanumTrack-v0", render_mode="rgb_array")
    twin.reset(seed=0)
    action = np.array([0.4, -0.2, 0.1, 0.3], dtype=np.float32)
    for _ in range(3):
        env.step(action)  # draws each step in human mode
        twin.step(action)
    shown = np.transpose(pygame.surfarray.array3d(window), (1, 0, 2))
    assert np.array_equal(shown, twin.render())
    env.close()
    assert not pygame.display.get_init()
    env.close()  # a second close is allowed
    with pytest.raises(ValueError, match="fps"):
        Renderer(PAPER, CONFIG).show(0)


NO_DISPLAY = """
import os, gymnasium as gym, mecanum_gym, pygame
for env_id in ("CartPole-v1", "MecanumTrack-v0"):
    env = gym.make(env_id, render_mode="human")
    try:
        env.reset(seed=0)
    except pygame.error as error:
        print(env_id, "pygame.error:", error)
"""


def test_human_mode_without_a_display_raises_pygame_error_as_classic_control():
    environ = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    environ["SDL_VIDEODRIVER"] = "x11"  # a video driver with no display behind it
    result = subprocess.run([sys.executable, "-c", NO_DISPLAY], env=environ, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert [line.split(" ")[0] for line in lines] == ["CartPole-v1", "MecanumTrack-v0"], result.stdout
    assert 'render_mode="human" needs a display' in lines[1] and "SDL_VIDEODRIVER=dummy" in lines[1]


def test_rendering_without_pygame_names_the_extra(monkeypatch):
    env = gym.make("MecanumTrack-v0", render_mode="rgb_array")
    env.reset(seed=0)
    monkeypatch.setitem(sys.modules, "pygame", None)
    with pytest.raises(gym.error.DependencyNotInstalled, match=r"mecanum-track\[render\]"):
        env.render()
