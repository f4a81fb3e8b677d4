"""The control laws against the physics: outer-loop kinematics, the reaching law, tracking, the RBF law."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import baselines
import mecanum_gym  # noqa: F401  (registers the env)
from baselines.batch import BatchMemory
from baselines.filters import FilteredDifference
from baselines.rbf import RBFNetwork
from baselines.switching import switching_function
from mecanum_gym.envs.observation import OBS_SIZE, WHEEL_SPEED_SCALE, decode
from mecanum_gym.scenario.robot import (
    RobotParams,
    body_to_world,
    forward_kinematics_matrix,
    inertia_matrix,
    inverse_kinematics_matrix,
)

ROBOT = RobotParams()


def random_observations(rng: np.random.Generator, batch: int, error: float = 0.05) -> np.ndarray:
    """Plausible observations: small pose errors, any heading, circle-like reference, moving wheels."""
    obs = np.zeros((batch, OBS_SIZE))
    obs[:, 0:3] = rng.normal(0.0, error, (batch, 3))
    heading = rng.uniform(-math.pi, math.pi, batch)
    obs[:, 3], obs[:, 4] = np.cos(heading), np.sin(heading)
    obs[:, 5:8] = rng.normal(0.0, [0.5, 0.5, 0.2], (batch, 3))
    obs[:, 8:11] = rng.normal(0.0, [0.1, 0.1, 0.05], (batch, 3))
    obs[:, 11:15] = rng.normal(0.0, 6.0, (batch, 4)) * WHEEL_SPEED_SCALE
    return obs.astype(np.float32)


def position_errors(name: str, scenario: str, **options: object) -> tuple[np.ndarray, np.ndarray]:
    """Times and true position errors (m) of one episode, from the env's info records."""
    env = gym.make("MecanumTrack-v0", scenario=scenario)
    policy = baselines.make(name, env, **options)
    obs, info = env.reset(seed=0)
    times, errors, start, done = [], [], True, False
    while not done:
        action, _ = policy.predict(obs, episode_start=start)
        obs, _, terminated, truncated, info = env.step(action)
        times.append(info["time"])
        errors.append(np.hypot(*(info["reference"][:2] - info["pose"][:2])))
        start, done = False, terminated or truncated
    assert not terminated
    return np.array(times), np.array(errors)


# --- outer loop -----------------------------------------------------------------------------------


def test_outer_loop_references_follow_eq5_and_their_time_derivative() -> None:
    rng = np.random.default_rng(0)
    env = gym.make("MecanumTrack-v0")
    kp, ki = np.array([1.0, 2.0, 3.0]), np.array([0.5, 0.7, 0.9])
    policy = baselines.make("smc", env, outer_kp=kp, outer_ki=ki)
    obs = decode(random_observations(rng, 6))
    policy.reset(6)
    integral = rng.normal(0.0, 0.1, (6, 3))
    policy.memory["pose_error_integral"][:] = integral
    qdot_d, qddot_d = policy.outer.references(obs)

    jacobian, forward = inverse_kinematics_matrix(ROBOT), forward_kinematics_matrix(ROBOT)
    h = 1e-6
    for i in range(6):
        rot = body_to_world(obs.heading[i])
        v_w = obs.ref_velocity[i] + kp * obs.pose_error[i] + ki * integral[i]
        assert np.allclose(qdot_d[i], jacobian @ rot.T @ v_w, rtol=0, atol=1e-12)
        # Advance the world along the robot's measured motion for a short time h.
        pdot = rot @ forward @ obs.wheel_speeds[i]
        e_dot = obs.ref_velocity[i] - pdot
        v_w_later = (
            obs.ref_velocity[i]
            + h * obs.ref_acceleration[i]
            + kp * (obs.pose_error[i] + h * e_dot)
            + ki * (integral[i] + h * obs.pose_error[i])
        )
        later = jacobian @ body_to_world(obs.heading[i] + h * pdot[2]).T @ v_w_later
        assert np.allclose(qddot_d[i], (later - qdot_d[i]) / h, rtol=0, atol=1e-4)


def test_outer_integral_takes_only_the_errors_within_its_band() -> None:
    env = gym.make("MecanumTrack-v0", scenario="nominal")
    policy = baselines.make("smc", env, outer_integral_band=[0.05, 0.05, 0.1])
    obs = np.zeros(OBS_SIZE, dtype=np.float32)
    obs[3] = 1.0
    obs[0:3] = [0.2, -0.04, 0.05]
    for _ in range(3):
        policy.predict(obs)
    dt = env.unwrapped.control_period
    expected = 3 * dt * np.array([0.0, np.float32(-0.04), np.float32(0.05)], dtype=np.float64)
    assert np.allclose(policy.memory["pose_error_integral"][0], expected, rtol=1e-12, atol=0.0)


# --- sliding mode ---------------------------------------------------------------------------------


@pytest.mark.parametrize("switching", ["unit", "sign", "sat", "tanh"])
def test_smc_makes_the_nominal_plant_obey_the_reaching_law(switching: str) -> None:
    """With u of eq. (17), the nominal plant M0 qddot + D0 qdot = u gives sdot = -l1 s - l2 sgn(s)."""
    rng = np.random.default_rng(1)
    env = gym.make("MecanumTrack-v0", scenario="nominal")  # 1000 N m: no saturation here
    lambda1, lambda2, surface = np.array([15.0, 12.0, 9.0, 20.0]), np.array([10.0, 5.0, 8.0, 2.0]), 7.0
    policy = baselines.make(
        "smc", env, lambda1=lambda1, lambda2=lambda2, Lambda=surface, switching=switching, boundary_layer=0.3
    )
    history = random_observations(rng, 5)
    for _ in range(20):
        policy.predict(history + rng.normal(0.0, 0.01, history.shape).astype(np.float32))
    obs = random_observations(rng, 5)
    decoded = decode(obs)
    qdot_d, qddot_d = policy.outer.references(decoded)
    action, _ = policy.predict(obs)
    torque = action.astype(np.float64) * env.unwrapped.torque_limit
    s = policy.sliding_variable
    assert np.abs(torque).max() < env.unwrapped.torque_limit

    qdot = decoded.wheel_speeds
    qddot = np.linalg.solve(inertia_matrix(ROBOT), (torque - ROBOT.friction * qdot).T).T
    s_dot = qddot_d - qddot + surface * (qdot_d - qdot)
    sgn = {
        "unit": s / np.linalg.norm(s, axis=1, keepdims=True),
        "sign": np.sign(s),
        "sat": np.clip(s / 0.3, -1.0, 1.0),
        "tanh": np.tanh(s / 0.3),
    }[switching]
    assert np.allclose(s_dot, -lambda1 * s - lambda2 * sgn, rtol=1e-5, atol=1e-3)


def test_switching_functions() -> None:
    s = np.array([[3.0, -4.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.05, -2.0, 1e-9, -0.1]])
    unit = switching_function("unit", 0.1)(s)
    assert np.allclose(unit[0], [0.6, -0.8, 0.0, 0.0]) and np.array_equal(unit[1], np.zeros(4))
    assert np.allclose(np.linalg.norm(unit[2]), 1.0)
    assert np.array_equal(switching_function("sign", 0.1)(s)[2], [1.0, -1.0, 1.0, -1.0])
    assert np.allclose(switching_function("sat", 0.1)(s)[2], [0.5, -1.0, 1e-8, -1.0])
    assert np.allclose(switching_function("tanh", 0.1)(s)[2], np.tanh(s[2] / 0.1))
    with pytest.raises(ValueError, match="unknown switching function 'abs'"):
        switching_function("abs", 0.1)


def test_nnasmc_with_zero_weights_is_the_smc() -> None:
    rng = np.random.default_rng(2)
    env = gym.make("MecanumTrack-v0", scenario="nominal")
    obs = random_observations(rng, 4)
    smc, _ = baselines.make("smc", env).predict(obs)
    nnasmc, _ = baselines.make("nnasmc", env).predict(obs)
    assert np.array_equal(smc, nnasmc)


def test_full_nnasmc_starts_from_the_reaching_law_alone() -> None:
    rng = np.random.default_rng(4)
    env = gym.make("MecanumTrack-v0", scenario="nominal")
    policy = baselines.make("nnasmc", env, learn="full")
    action, _ = policy.predict(random_observations(rng, 3))
    s = policy.sliding_variable
    expected = (15.0 * s + 10.0 * s / np.linalg.norm(s, axis=1, keepdims=True)) @ inertia_matrix(ROBOT).T
    assert np.allclose(action * env.unwrapped.torque_limit, expected, rtol=1e-6, atol=1e-4)


# --- tracking of the nominal circle ---------------------------------------------------------------


def pid_circle_lag(kp: float, ki: float, outer_kp: float, outer_ki: float) -> float:
    """Steady position error (m) of the PID cascade on the nominal circle, from linear theory.

    On the nominal robot with heading 0, each translation axis is one wheel mode of inertia
    ``m R^2 / 4 + Iw`` and friction ``D`` under the PI ``kp + ki / s``; the outer loop feeds
    ``pdot_d + Kp e + Ki / s e``. Then ``e / p_d = S s / (s + T (Kp + Ki / s))`` with ``S = 1 - T``
    the inner loop's sensitivity. Both axes see the circle's sinusoids of amplitude ``r``, so the
    error vector turns with the reference at constant length ``r |e / p_d (j w)|``.
    """
    inertia = ROBOT.mass * ROBOT.wheel_radius**2 / 4.0 + ROBOT.wheel_inertia
    assert np.isclose(inertia, np.linalg.eigvalsh(inertia_matrix(ROBOT))[-1])
    s = 1j * 0.25
    sensitivity = (inertia * s + ROBOT.friction) * s / (inertia * s**2 + (ROBOT.friction + kp) * s + ki)
    tracking = 1.0 - sensitivity
    return 2.0 * abs(sensitivity * s / (s + tracking * (outer_kp + outer_ki / s)))


def test_pid_tracks_the_nominal_circle_with_the_lag_linear_theory_predicts() -> None:
    options = baselines.make("pid", gym.make("MecanumTrack-v0")).options
    predicted = pid_circle_lag(
        options["kp"][0], options["ki"][0], options["outer_kp"][0], options["outer_ki"][0]
    )
    times, errors = position_errors("pid", "nominal")
    after = errors[times >= 10.0]
    # Sampling at 10 ms shifts the phases by w dt / 2 ~ 1e-3 rad: a 2 % band is wide for it.
    assert np.sqrt(np.mean(after**2)) == pytest.approx(predicted, rel=0.02)
    assert after.max() == pytest.approx(predicted, rel=0.02)


@pytest.mark.parametrize(
    ("name", "options"), [("smc", {}), ("nnasmc", {}), ("pid", {"feedforward": True}), ("adrc", {})]
)
def test_model_based_laws_track_the_nominal_circle_exactly(name: str, options: dict) -> None:
    """On the exact model the continuous-time laws leave no error; only sampling and integration remain.

    The bound, 1e-5 m, is ten times the integrator's documented accuracy over an episode (1e-6 m)
    and a ninth of the model-free PID's lag (89 micrometres by linear theory, tested above).
    """
    times, errors = position_errors(name, "nominal", **options)
    assert np.sqrt(np.mean(errors[times >= 10.0] ** 2)) < 1e-5


# --- anti-windup ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", baselines.CONTROLLERS)
def test_anti_windup_holds_the_integrators_of_saturated_rows(name: str) -> None:
    env = gym.make("MecanumTrack-v0", scenario="paper")  # 30 N m
    obs, _ = env.reset(seed=0)
    quiet = obs.copy()
    quiet[0:3] = 0.001  # within the outer integral's band
    quiet[5:15] = 0.0
    fast = quiet.copy()
    fast[5] = 5.0  # a reference at 5 m/s: the torque saturates
    batch = np.stack([fast, quiet])
    held = baselines.make(name, env)
    free = baselines.make(name, env, anti_windup=False)
    for _ in range(3):
        action, _ = held.predict(batch)
        free.predict(batch)
    assert np.all(np.abs(action[0]) == 1.0) and np.all(np.abs(action[1]) < 1.0)
    integral = held.memory["pose_error_integral"]
    assert not integral[0].any() and integral[1].all()
    assert free.memory["pose_error_integral"][0].any()
    inner = {"pid": "speed_error_integral", "smc": "wheel_angle_error", "nnasmc": "rbf_weights",
             "adrc": "wheel_angle_error", "mpc": "wheel_angle_error"}[name]  # fmt: skip
    assert not held.memory[inner][0].any() and held.memory[inner][1].any()
    assert free.memory[inner][0].any()


# --- the RBF network, its law and the filter ------------------------------------------------------


def test_rbf_basis_and_one_step_of_the_weight_law() -> None:
    rng = np.random.default_rng(5)
    memory = BatchMemory()
    centers, widths, scale = (
        rng.normal(size=(5, 3)),
        np.array([0.5, 1.0, 1.5, 2.0, 3.0]),
        np.array([1, 2, 4.0]),
    )
    net = RBFNetwork(centers, widths, scale, 2, 0.01, gamma=20.0, sigma=0.1, weight_bound=None, memory=memory)
    memory.allocate(3)
    z = rng.normal(size=(3, 3))
    z[0] = centers[2] * scale
    h = net.features(z)
    assert h[0, 2] == 1.0 and np.all((h > 0.0) & (h <= 1.0))
    for i, j in np.ndindex(3, 5):
        assert h[i, j] == pytest.approx(
            math.exp(-np.sum((z[i] / scale - centers[j]) ** 2) / (2 * widths[j] ** 2))
        )
    weights = rng.normal(size=(3, 5, 2))
    memory["rbf_weights"][:] = np.swapaxes(weights, 1, 2)
    assert np.allclose(net.output(h), np.einsum("bmp,bm->bp", weights, h))
    s = rng.normal(size=(3, 2))
    net.adapt(h, s, np.array([1.0, 0.0, 1.0]))
    step = 0.01 * 20.0 * (np.einsum("bm,bp->bmp", h, s) - 0.1 * weights)
    assert np.allclose(net.weights, weights + step * np.array([1.0, 0.0, 1.0])[:, None, None])


def test_weight_bound_projects_onto_the_ball() -> None:
    memory = BatchMemory()
    net = RBFNetwork(np.zeros((3, 2)), np.ones(3), np.ones(2), 4, 0.01, 1e4, 0.0, 2.5, memory)
    memory.allocate(2)
    h = net.features(np.zeros((2, 2)))
    net.adapt(h, np.array([[10.0, 0, 0, 0], [1e-3, 0, 0, 0]]), np.ones(2))
    norms = np.linalg.norm(net.weights.reshape(2, -1), axis=1)
    assert norms[0] == pytest.approx(2.5) and norms[1] == pytest.approx(0.01 * 1e4 * 1e-3 * math.sqrt(3))


def test_filtered_difference_of_a_ramp_converges_to_its_slope() -> None:
    memory = BatchMemory()
    derivative = FilteredDifference("x", 2, 0.01, 0.05, memory)
    memory.allocate(1)
    assert np.array_equal(derivative.update(np.array([[4.0, 1.0]])), [[0.0, 0.0]])
    for k in range(1, 200):
        estimate = derivative.update(np.array([[4.0 + 3.0 * 0.01 * k, 1.0 - 0.5 * 0.01 * k]]))
    assert np.allclose(estimate, [[3.0, -0.5]], rtol=1e-6)


# --- NNASMC weights over a long run ---------------------------------------------------------------


def weight_norm_per_lap(sigma: float, laps: int) -> tuple[np.ndarray, float]:
    """Max ``||W_hat||_F`` in each lap of the 5x-friction circle, and max ``||s||`` over the run."""
    lap = 2.0 * math.pi / 0.25
    # Longer than the registered 3000 steps: no TimeLimit, the env's own duration ends the run.
    env = gym.make("MecanumTrack-v0", scenario="high_friction", duration=laps * lap, max_episode_steps=-1)
    policy = baselines.make("nnasmc", env, sigma=sigma)
    obs, info = env.reset(seed=0)
    maxima, sliding, start, done = np.zeros(laps), 0.0, True, False
    while not done:
        lap_index = min(int(info["time"] // lap), laps - 1)
        action, _ = policy.predict(obs, episode_start=start)
        maxima[lap_index] = max(maxima[lap_index], np.linalg.norm(policy.weights))
        sliding = max(sliding, float(np.linalg.norm(policy.sliding_variable)))
        obs, _, terminated, truncated, info = env.step(action)
        start, done = False, terminated or truncated
    assert not terminated
    return maxima, sliding


@pytest.mark.slow
def test_nnasmc_weights_stay_bounded_with_sigma_modification_and_drift_without() -> None:
    """Five laps of a plant the network cannot represent exactly (friction 5x the nominal).

    With the default sigma-modification the weights settle into the lap's periodic regime, and
    never exceed the bound the leak guarantees, ``sqrt(nodes) max ||s|| / sigma``. With the pure
    gradient law (22) they keep growing from lap to lap: the drift the guard is for.
    """
    options = baselines.make("nnasmc", gym.make("MecanumTrack-v0")).options
    guarded, sliding = weight_norm_per_lap(options["sigma"], 5)
    assert np.all(np.isfinite(guarded))
    assert guarded.max() <= math.sqrt(options["nodes"]) * sliding / options["sigma"]
    assert guarded[4] == pytest.approx(guarded[2], rel=0.01)
    assert guarded[3] == pytest.approx(guarded[2], rel=0.01)

    drifting, _ = weight_norm_per_lap(0.0, 5)
    assert np.all(drifting[2:] > 1.03 * drifting[1:-1])
